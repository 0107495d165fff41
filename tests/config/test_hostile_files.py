"""A hostile or broken file is one short line naming the file and what is wrong, never a traceback, a hang or
a 35 MB message (issue 12, item 4). Through the reader every YAML file goes through, and `rig run`."""

import os
from pathlib import Path

import pytest

from rig.config import ConfigError
from rig.loading import load_config
from rig.yamlfile import MAX_BYTES, MAX_SHOWN

BOMB = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n' + "".join(
    f"{c}: &{c} [" + ",".join(["*" + p] * 9) + "]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True)
)  # 9**9 = 387 million strings from 600 bytes


def _cases(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    files = {
        "binary": (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256)), "is not UTF-8 text"),
        "latin1": ("name: Müller\n".encode("latin-1"), "is not UTF-8 text (byte 0xfc at offset 7)"),
        "nul": (b"name: a\x00b\n", "is not text (a NUL byte"),
        "deep": (b"[" * 100_000, "nested more than"),
        "bomb": (BOMB.encode(), "expands to more than"),
        "huge": (b"# " + b"x" * MAX_BYTES + b"\n", "is larger than 1024 KiB"),
        "long_value": (b"name: " + b"y" * 50_000 + b"\n", "name: String should have at most 64 characters"),
    }
    out = {}
    for name, (data, expect) in files.items():
        path = tmp_path / f"{name}.yaml"
        path.write_bytes(data)
        out[name] = (path, expect)
    out["dev_zero"] = (Path("/dev/zero"), "config is a character device, not a regular file")
    out["directory"] = (tmp_path, "config is a directory, not a regular file")
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)  # no writer ever comes: opening it for reading would block for good
    out["fifo"] = (fifo, "config is a FIFO, not a regular file")
    return out


@pytest.mark.parametrize("case", ["binary", "latin1", "nul", "deep", "bomb", "huge", "long_value", "dev_zero",
                                  "directory", "fifo"])
def test_a_hostile_file_is_one_clear_error(tmp_path, case):
    path, expect = _cases(tmp_path)[case]
    with pytest.raises(ConfigError) as info:
        load_config(path)
    msg = str(info.value)
    assert expect in msg and str(path) in msg, msg
    assert len(msg) < 1000  # the whole message: a value is quoted in at most MAX_SHOWN characters
    if case == "long_value":
        assert "(49922 more characters)" in msg and msg.count("y") < MAX_SHOWN + 5


def test_the_cli_prints_one_line_and_exits_2_for_each(tmp_path, capsys):
    from rig.cli import main

    for case, (path, expect) in _cases(tmp_path).items():
        assert main(["bus-load", "--config", str(path)]) == 2, case
        err = capsys.readouterr().err
        assert "Traceback" not in err and expect in err, (case, err)
        assert err.startswith("rig bus-load: error: ") and len(err) < 2000, (case, err)


def test_an_alias_within_bounds_still_works(tmp_path, raw):
    """Anchors and aliases are YAML: a config may use them, within the bound."""
    import yaml

    text = yaml.safe_dump(raw).replace("motor:\n", "motor: &motor\n", 1)
    path = tmp_path / "alias.yaml"
    path.write_text(text)
    assert load_config(path).joints[0].motor.torque_limit == 2.0


def test_exponent_floats_as_people_write_them_are_numbers():
    """PyYAML (YAML 1.1) reads 1e5 and 1.0e5 as strings; the config reader reads them as YAML 1.2 does,
    and a quoted one stays a string (which the strict schema then refuses by key path)."""
    from rig.yamlfile import parse_yaml

    got = parse_yaml("a: 1.0e5\nb: 1e-3\nc: -2E+2\nd: '1e5'\ne: 12\n")
    assert got == {"a": 100000.0, "b": 0.001, "c": -200.0, "d": "1e5", "e": 12}
    assert type(got["e"]) is int
