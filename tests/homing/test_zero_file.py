"""The zero file is read by the project's one YAML reader: what it refuses elsewhere it refuses here."""

import os

import pytest

from rig.homing.zerofile import ZeroFile, ZeroFileError, load_zero, write_zero
from rig.loading import load_config


@pytest.fixture
def cfg():
    return load_config()


def _zero(cfg) -> ZeroFile:
    names = [j.name for j in cfg.joints]
    return ZeroFile({n: 1.5 * k for k, n in enumerate(names)}, {"joint1": 3}, (37.7, 32.7, -54.7), "start")


def test_a_written_zero_file_reads_back(tmp_path, cfg):
    path = tmp_path / "zero.yaml"
    write_zero(path, _zero(cfg))
    back = load_zero(path, cfg)
    assert back.offsets_deg == _zero(cfg).offsets_deg and back.boots == {"joint1": 3}


def test_a_duplicate_key_is_refused_naming_both_lines(tmp_path, cfg):
    path = tmp_path / "zero.yaml"
    write_zero(path, _zero(cfg))
    text = path.read_text()
    path.write_text(text + "format: 1\n")  # a second top-level 'format': the last would have won
    with pytest.raises(ZeroFileError, match=r"format: key given twice \(lines 1 and \d+\)"):
        load_zero(path, cfg)


def test_a_fifo_is_refused_without_blocking(tmp_path, cfg):
    path = tmp_path / "zero.fifo"
    os.mkfifo(path)
    with pytest.raises(ZeroFileError, match="not a regular file"):
        load_zero(path, cfg)


def test_a_missing_file_says_to_home(tmp_path, cfg):
    with pytest.raises(ZeroFileError, match=r"rig home --at start"):
        load_zero(tmp_path / "none.yaml", cfg)
