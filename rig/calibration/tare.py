"""rig tare: zero the force sensor's wrench with the tip free of load, in the calibration file.

The rig is activated sensor only (drives disabled, brakes on: the brakes carry the arm, the sensor only
its own offsets). The mean of the differential forces over the samples, F̄, is what the calibrated map
must send to zero: bias = −matrix · F̄ (wrench = matrix · F + bias, rig.devices.calibration). The matrix
is the file's own (or the nominal one of eqs. (15)-(26) when the config names no file and --out does);
every other key of the file is kept.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from rig.config import ConfigError, RigConfig
from rig.devices.calibration import load_calibration
from rig.errors import RigError
from rig.sensor.equations import nominal_matrix
from rig.yamlfile import read_yaml, write_atomically

MISS_LIMIT = 10  # consecutive cycles without a complete, unsaturated DAQ sample before tare gives up


@dataclass(frozen=True)
class Tared:
    path: str
    bias: tuple[float, ...]
    before: tuple[float, ...]  # the mean wrench at rest with the old bias
    noise: tuple[float, ...]  # the wrench's standard deviation over the samples
    samples: int


def tare(cfg: RigConfig, *, samples: int = 500, out: str | None = None, backend: str = "rig",
         seed: int | None = None) -> Tared:
    """Sample the sensor at rest, write the bias that zeroes its mean wrench; the rig safe on every exit."""
    from rig.experiment.backend import open_backend
    from rig.hal import Rig

    target = out or cfg.sensor.calibration
    if target is None:
        raise ConfigError("rig tare: sensor.calibration names no file: give --out FILE (and name it there)")
    if cfg.sensor.calibration is not None:
        calibration = load_calibration(cfg.sensor.calibration)
        matrix, bias = np.asarray(calibration.matrix), np.asarray(calibration.bias)
        source = Path(cfg.sensor.calibration)
        data = read_yaml(source, "sensor calibration", RigError)
    else:
        matrix, bias, data = nominal_matrix(cfg.sensor.d1, cfg.sensor.d2), np.zeros(6), {}
    forces: list[np.ndarray] = []
    with contextlib.ExitStack() as stack:
        be = stack.enter_context(open_backend(cfg, backend, seed=cfg.seed if seed is None else seed))
        rig = stack.enter_context(Rig(be.cfg, be.transport, clock=be.clock))
        rig.configure()
        rig.activate(drives=False)
        misses = 0
        while len(forces) < samples:
            state = rig.cycle()
            if not state.wrench_valid:
                misses += 1
                if misses > MISS_LIMIT:
                    raise RigError(f"rig tare: {misses} cycles in a row without a complete, unsaturated DAQ "
                                   f"sample (missing {', '.join(state.missing) or 'none'}); check the sensor")
                continue
            misses = 0
            forces.append(np.asarray(state.forces, dtype=float))
        rig.deactivate()
    f = np.array(forces)
    mean = f.mean(axis=0)
    new_bias = -matrix @ mean
    wrench = f @ matrix.T + bias
    data = dict(data or {})
    data["matrix"] = [[float(v) for v in row] for row in np.asarray(matrix)]
    data["bias"] = [float(v) for v in new_bias]
    stamp = _dt.datetime.now().astimezone().isoformat(timespec="seconds")
    data["note"] = f"tared {stamp}: bias from {samples} samples at rest (rig tare)"
    p = Path(target)
    try:
        write_atomically(p, yaml.safe_dump(data, sort_keys=False))
    except OSError as exc:
        raise RigError(f"rig tare: cannot write {p}: {exc.strerror or exc}") from None
    return Tared(str(p), tuple(new_bias.tolist()), tuple(wrench.mean(axis=0).tolist()),
                 tuple(wrench.std(axis=0).tolist()), samples)
