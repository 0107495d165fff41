"""A drive fault or an e-stop ends `rig run` with exactly one line on stderr, the stop line (issue 12, 11)."""

import subprocess
import sys

import pytest

CODE = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"


@pytest.mark.parametrize(("fault", "check"), [("drive_fault:node=joint2,after=0.05", "node_fault"),
                                              ("estop:node=joint1,after=0.05", "estop_frame")])
def test_a_drive_fault_or_estop_is_one_stderr_line(tmp_path, fault, check):
    # A process of its own: the logging of the rig package is as a user's shell sees it, no pytest capture.
    done = subprocess.run([sys.executable, "-c", CODE, "run", "--controller", "nom", "--duration", "0.1",
                           "--out", str(tmp_path), "--fault", fault], capture_output=True, text=True,
                          timeout=180, stdin=subprocess.DEVNULL)
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("rig run: stopped: ") and f"check {check}" in lines[0]


def test_an_error_of_the_rig_package_is_still_printed():
    """Warnings are dropped (the stop line says it), an error is one line, on the stderr of the moment."""
    import contextlib
    import io
    import logging

    from rig.cli.args import one_line_stderr

    one_line_stderr()
    one_line_stderr()  # installed once
    assert sum(type(h).__name__ == "_Stderr" for h in logging.getLogger("rig").handlers) == 1
    stream = io.StringIO()
    with contextlib.redirect_stderr(stream):
        logging.getLogger("rig.hal.driver").warning("a FAULT frame, already in the stop line")
        logging.getLogger("rig.hal.driver").error("safe state after %r failed", "X")
    assert stream.getvalue() == "rig: error: safe state after 'X' failed\n"
