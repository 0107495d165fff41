"""The catalogue's specs cached on disk (issue 25 item 4): a start reads them without cantools, and a
changed DBC, a foreign or broken entry is never used."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from firmware_protocol import speccache
from firmware_protocol.catalogue import DBC_PATH, load_catalogue

ROOT = Path(__file__).resolve().parents[2]
load = load_catalogue.__wrapped__  # past the in-process cache: each call reads the disk


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("UARM_RIG_CACHE", str(folder))
    return folder


def _copy(tmp_path, old: str = "", new: str = "") -> Path:
    text = DBC_PATH.read_text(encoding="utf-8")
    assert old in text
    p = tmp_path / "uarm.dbc"
    p.write_text(text.replace(old, new), encoding="utf-8")
    return p


def _entries(folder: Path) -> list[Path]:
    return sorted(folder.glob("catalogue-*.json"))


def test_a_cached_catalogue_equals_the_parsed_one_and_skips_cantools(cache, tmp_path):
    dbc = _copy(tmp_path)
    parsed = load(dbc)
    assert parsed._database is not None  # parsed with cantools, then stored
    assert len(_entries(cache)) == 1
    cached = load(dbc)
    assert cached._database is None  # read from the entry, no cantools database made
    assert dict(cached.messages) == dict(parsed.messages)
    assert {n: [(m.name, m.value) for m in e] for n, e in cached.enums.items()} == \
           {n: [(m.name, m.value) for m in e] for n, e in parsed.enums.items()}
    assert cached.frame_ids().keys() == parsed.frame_ids().keys()
    assert cached.database.get_message_by_name("TORQUE_CMD").length == 7  # cantools still there on demand


def test_a_changed_dbc_is_a_miss(cache, tmp_path):
    dbc = _copy(tmp_path)
    load(dbc)
    changed = _copy(tmp_path, '"SYNC from the host:', '"The SYNC from the host:')  # one comment's word
    got = load(changed)
    assert got._database is not None  # parsed again, not the old entry
    assert got.spec("SYNC").comment.startswith("The SYNC")
    assert len(_entries(cache)) == 2


@pytest.mark.parametrize("content", [b"{not json", b'{"format": 1, "key": "another", "data": {}}',
                                     b'{"format": 1, "key": "KEY", "data": {"messages": 3}}'])
def test_a_broken_or_foreign_entry_is_parsed_again_and_replaced(cache, tmp_path, content):
    dbc = _copy(tmp_path)
    load(dbc)
    [entry] = _entries(cache)
    key = json.loads(entry.read_bytes())["key"]
    entry.write_bytes(content.replace(b"KEY", key.encode()))
    got = load(dbc)
    assert got._database is not None
    assert got.spec("ENC_STATE").node_addressed
    assert json.loads(entry.read_bytes())["key"] == key  # rewritten whole


def test_an_entry_others_could_write_is_ignored(cache, tmp_path):
    dbc = _copy(tmp_path)
    load(dbc)
    [entry] = _entries(cache)
    os.chmod(entry, 0o666)
    assert load(dbc)._database is not None


def test_an_unwritable_cache_folder_is_no_cache(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("UARM_RIG_CACHE", str(blocker / "cache"))  # under a file: mkdir fails
    assert load(_copy(tmp_path)).spec("SYNC").base_id == 0x080
    assert speccache.load("catalogue", "x" * 64) is None


def test_a_warm_start_imports_no_cantools(cache):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "UARM_RIG_CACHE": str(cache)}
    probe = "import sys, firmware_protocol.codec; print('cantools' in sys.modules)"
    runs = [subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True,
                           timeout=60, check=True).stdout.strip() for _ in range(2)]
    assert runs == ["True", "False"]  # the first start parses and stores, the second reads the entry


def test_the_expanded_dbc_is_cached_per_catalogue_and_topology(cache, tmp_path):
    from firmware_protocol.expand import _expanded_dbc

    build = _expanded_dbc.__wrapped__  # past the in-process cache
    cat = load(_copy(tmp_path))
    two = (("DAQ", (4,)), ("HOST", (0,)), ("JOINT", (1, 2)))
    three = (("DAQ", (4,)), ("HOST", (0,)), ("JOINT", (1, 2, 3)))
    fresh = build(two, cat)
    assert "ENC_STATE_2" in fresh and "ENC_STATE_3" not in fresh
    assert len(sorted(cache.glob("expanded-*.json"))) == 1
    assert build(two, cat) == fresh  # the entry
    assert "ENC_STATE_3" in build(three, cat)  # another topology: another key
    changed = load(_copy(tmp_path, '"SYNC from the host:', '"The SYNC from the host:'))
    assert "The SYNC from the host" in build(two, changed)  # another catalogue: another key
