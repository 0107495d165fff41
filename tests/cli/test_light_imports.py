"""`rig --help` and each command's --help load no heavy library (issue 25 item 4): the help answers at
once because argument parsing imports neither pydantic, cantools nor numpy. Checked in a fresh interpreter
through sys.modules, not by timing."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rig.cli import COMMANDS

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("pydantic", "cantools", "numpy", "scipy", "can", "yaml")

_PROBE = """
import contextlib, io, json, sys
from rig.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    code = main(sys.argv[1:])
print(json.dumps({"code": code, "modules": sorted(m.split(".")[0] for m in sys.modules)}))
"""


def _loaded(argv: list[str]) -> dict:
    out = subprocess.run([sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True, timeout=60,
                         cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}, check=True)
    return json.loads(out.stdout.splitlines()[-1])


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], []])
def test_help_imports_no_heavy_library(argv):
    got = _loaded(argv)
    assert got["code"] == 0
    assert not set(HEAVY) & set(got["modules"]), argv


def test_every_command_help_skips_pydantic_cantools_numpy():
    """A command's own --help may import what its options need, but never the config's schema or the
    codec: those are for running it."""
    for name in COMMANDS:
        got = _loaded([name, "--help"])
        assert got["code"] == 0, name
        assert not {"pydantic", "cantools", "numpy"} & set(got["modules"]), name


def test_a_bad_argument_is_refused_before_the_config_loads():
    got = _loaded(["run", "--controller", "nope"])
    assert got["code"] == 2
    assert "pydantic" not in got["modules"]
