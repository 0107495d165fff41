"""meta.yaml's cores say what ran: each estimator method and each controller, run through the experiment,
and the objects the run built compared with the line meta.yaml has for the host kernel (and the HAL and
the safety screen with the objects' own `core`).

What ran is read off the objects themselves (a compiled wrapper or a Python reference, by class), captured
where the runner hands them to the Cycle; what the registry claims is read from the run folder.
"""

from __future__ import annotations

import pytest
import yaml

from firmware_protocol import cores
from rig.control import VARIANTS
from rig.control.compiled import CompiledController
from rig.estimation.compiled import CompiledModelObserver, CompiledSavitzkyGolay
from rig.experiment import runner
from rig.loading import load_config
from rig.runlog import RunFolder

METHODS = ("backward", "butterworth", "savgol", "tracking", "observer", "levant")
COMPILED = (CompiledController, CompiledModelObserver, CompiledSavitzkyGolay)
KERNEL = cores.choose("host") is not None  # the automatic choice of this process runs rig._ckernel


def _run(tmp_path, monkeypatch, method: str, controller: str) -> tuple[dict, dict]:
    """(meta.yaml's cores, the objects the run's Cycle got) for one short run."""
    built: dict = {}

    class Capturing(runner.Cycle):
        def __init__(self, cfg, estimator, controller, supervisor, truth=None):
            built.update(estimator=estimator, controller=controller, supervisor=supervisor)
            super().__init__(cfg, estimator, controller, supervisor, truth)

    monkeypatch.setattr(runner, "Cycle", Capturing)
    cfg = load_config()
    cfg = cfg.model_copy(update={"estimation": cfg.estimation.model_copy(update={"method": method})})
    result = runner.run_experiment(cfg, controller=controller, out=tmp_path, duration=0.02)
    assert result.stop.ok, result.stop.line()
    meta = yaml.safe_load((result.folder / RunFolder.META).read_text())
    return meta["cores"], built


def _check(meta: dict, built: dict) -> None:
    est, ctrl = built["estimator"], built["controller"]
    host = meta["host"]
    compiled = [isinstance(x, COMPILED) for x in (est, ctrl)]
    if all(compiled):
        assert host.startswith("compiled (rig._ckernel"), host
    elif not any(compiled):
        assert host.startswith("python"), host
    else:  # one of the two: the line says which, naming the Python one's class
        python_one = est if not compiled[0] else ctrl
        assert "compiled" in host and type(python_one).__name__ in host, host
    assert "compiled" not in host or any(compiled), host  # never compiled when nothing compiled ran
    assert meta["safety"].startswith(built["supervisor"].core.split(" ")[0]), (meta["safety"], built)


@pytest.mark.parametrize("method", METHODS)
def test_each_estimator_method_is_recorded_as_it_ran(tmp_path, monkeypatch, method):
    meta, built = _run(tmp_path, monkeypatch, method, "nom")
    _check(meta, built)
    # what the kernel models: savgol, and the observer on the rule's eq. (6); the other methods are Python
    assert isinstance(built["estimator"], COMPILED) == (KERNEL and method in ("savgol", "observer"))


@pytest.mark.parametrize("controller", VARIANTS)
def test_each_controller_is_recorded_as_it_ran(tmp_path, monkeypatch, controller):
    meta, built = _run(tmp_path, monkeypatch, "levant", controller)  # a Python estimator beside it
    _check(meta, built)
    assert isinstance(built["controller"], CompiledController) == KERNEL
    if KERNEL:
        assert meta["host"].startswith("compiled controller, python estimator (LevantDifferentiator"), meta


def test_the_host_forced_to_python_is_recorded_so(tmp_path, monkeypatch):
    with cores.forcing("python", "host"):
        meta, built = _run(tmp_path, monkeypatch, "observer", "nn1")
    _check(meta, built)
    assert meta["host"] == cores.ran("host", "python") or not KERNEL
    assert not isinstance(built["estimator"], COMPILED) and not isinstance(built["controller"], COMPILED)


@pytest.mark.parametrize("contact", ["rigid", "compliant"])
def test_the_simulated_rig_is_recorded_as_it_ran(tmp_path, monkeypatch, contact):
    """A compliant contact is a plant the compiled simulator does not model: the SimRig the run built runs
    the Python one, and meta.yaml's sim line is the registry's for that SimRig, the reason included."""
    sims: list = []
    opened = runner.open_backend

    def keep(*args, **kwargs):
        be = opened(*args, **kwargs)

        class Kept:
            def __enter__(self):
                b = be.__enter__()
                sims.append(b.sim.rig)
                return b

            def __exit__(self, *exc):
                return be.__exit__(*exc)

        return Kept()

    monkeypatch.setattr(runner, "open_backend", keep)
    cfg = load_config()
    plant = cfg.plant.model_copy(update={"contact": cfg.plant.contact.model_copy(update={"kind": contact})})
    result = runner.run_experiment(cfg.model_copy(update={"plant": plant}), controller="nom", out=tmp_path,
                                   duration=0.02)
    assert result.stop.ok, result.stop.line()
    meta = yaml.safe_load((result.folder / RunFolder.META).read_text())["cores"]
    (sim,) = sims
    assert meta["sim"] == cores.ran("sim", sim.core)
    if contact == "compliant" or not cores.built("sim"):
        assert sim.core.startswith("python (") and meta["sim"] == sim.core, meta["sim"]
    else:
        assert sim.core == "compiled" and meta["sim"].startswith("compiled (sim_backend._csim"), meta["sim"]


@pytest.mark.parametrize("core", ["compiled", "python"])
def test_a_serial_lines_framing_is_recorded_as_it_ran(tmp_path, monkeypatch, core):
    """A run over the serial framing records the decoder its transport built, not the registry's guess:
    here the transport's decoder is built for `core` whatever the registry would pick (as a decoder that
    declined the compiled core would be). meta.yaml is written before the loop, so the run's end (a
    wall-clock run beside the simulator's thread may overrun here) does not matter to it."""
    import functools

    from firmware_protocol.framing import FrameDecoder
    from rig.transport import serial_port

    serial_attach = pytest.importorskip("sim_backend.attach.serial")
    if core == "compiled" and not cores.built("framing"):
        pytest.skip("the compiled framing is not built here")
    monkeypatch.setattr(serial_port, "FrameDecoder", functools.partial(FrameDecoder, core=core))
    cfg = load_config()
    sim = serial_attach.SerialAttachment(cfg, seed=0)
    sim.start()
    try:
        host = cfg.model_copy(update={"bus": cfg.bus.model_copy(update={
            "kind": "serial", "serial": cfg.bus.serial.model_copy(update={"url": sim.path})})})
        result = runner.run_experiment(host, controller="nom", backend="rig", out=tmp_path, duration=0.02)
    finally:
        sim.stop()
    meta = yaml.safe_load((result.folder / RunFolder.META).read_text())["cores"]
    assert meta["framing"].startswith(core), meta["framing"]
    assert "sim" not in meta  # the rig backend: no simulated rig of the run's own
