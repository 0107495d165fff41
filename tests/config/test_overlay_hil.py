"""The two-line overlay a `rig sim-serve` hands its host runs HIL as written (issue 25 item 2): real
processes, the serial link over TCP on 127.0.0.1, the host's config nothing but `base:` and `bus:`.

Every wait is for a state (a line printed, a process ended), each bounded by WAIT_S; the host's run may
stop on a loop-timing check on a loaded machine (a real-time loop beside other work), which still shows what
this test is about: the host reached the served rig through the overlay and ran cycles against it."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time

import yaml

from rig.config import DEFAULT_CONFIG
from rig.loading import config_from_dict, load_config

CLI = "import sys; from rig.cli import main; sys.exit(main(sys.argv[1:]))"
WAIT_S = 120.0  # bound on each wait for another process (imports, configure, on a loaded 2-core machine)


def _read_until(proc: subprocess.Popen, lines: list[str], prefix: str) -> str:
    buf = b""
    deadline = time.monotonic() + WAIT_S
    while True:
        for line in lines:
            if line.startswith(prefix):
                return line
        while b"\n" not in buf:
            left = deadline - time.monotonic()
            assert left > 0 and proc.poll() is None, f"no {prefix!r} line: {lines} {proc.poll()}"
            if select.select([proc.stdout], [], [], left)[0]:
                chunk = os.read(proc.stdout.fileno(), 4096)
                assert chunk or proc.poll() is None, f"sim-serve closed its output: {lines}"
                buf += chunk
        *done, buf = buf.split(b"\n")
        lines += [d.decode() for d in done]


def test_the_overlay_sim_serve_writes_runs_hil_as_written(tmp_path):
    overlay = tmp_path / "overlay.yaml"
    serve = ["sim-serve", "--attach", "serial", "--line", "tcp", "--write-config", str(overlay)]
    server = subprocess.Popen([sys.executable, "-c", CLI, *serve], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, cwd=tmp_path)
    lines: list[str] = []
    try:
        _read_until(server, lines, "# running")
        written = yaml.safe_load(overlay.read_text())
        assert list(written) == ["base", "bus"] and written["base"] == str(DEFAULT_CONFIG.resolve())
        assert written["bus"]["kind"] == "serial", written
        printed = lines[lines.index(f"base: {written['base']}"):-1]  # as printed, up to '# running'
        assert yaml.safe_load("\n".join(printed)) == written, printed

        host = subprocess.run([sys.executable, "-c", CLI, "run", "--backend", "rig", "--config", str(overlay),
                               "--controller", "nom", "--duration", "0.3", "--out", "runs"],
                              capture_output=True, text=True, timeout=WAIT_S, cwd=tmp_path)
        assert host.returncode in (0, 1), host.stderr  # 1: a check stopped it (see the module's note)
        _read_until(server, lines, "sim-serve: host 1 connected")
        folder, = (tmp_path / "runs").iterdir()
        stop = json.loads((folder / "stop.json").read_text())
        assert stop["ok"] or stop["cycle"] >= 1, stop  # cycles answered by the served rig
        meta = yaml.safe_load((folder / "meta.yaml").read_text())
        ran = config_from_dict(meta["config"])
        assert ran.control.controller == "nom"  # --controller
        assert ran.model_copy(update={"control": ran.control.model_copy(update={"controller": "fs1"})}) \
            == load_config(overlay)  # what ran is the base with the overlay's bus
        assert meta["config"]["bus"]["serial"]["url"] == written["bus"]["serial"]["url"]
    finally:
        server.send_signal(signal.SIGTERM)
        try:
            _, err = server.communicate(timeout=WAIT_S)
        except subprocess.TimeoutExpired:
            server.kill()
            server.communicate(timeout=WAIT_S)
            raise AssertionError("sim-serve did not stop on SIGTERM") from None
    assert server.returncode == 0, err
