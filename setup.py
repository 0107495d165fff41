"""The compiled cores: optional C extensions, built by `pip install .` with nothing but a C compiler.

Each extension is built from the C files in its folder, if there are any; a build that fails (no compiler,
no Python headers) is skipped with a warning, and the Python reference implementation runs instead
(`rig --version` and each run's meta.yaml say which one ran).
"""

from glob import glob

from setuptools import Extension, setup

_CORES = {
    "sim_backend._csim": "sim_backend/csrc",  # the simulated nodes and plant: the reference firmware
    "rig._ckernel": "rig/csrc",  # the host's estimator and controller kernel
    "firmware_protocol._cframing": "firmware_protocol/csrc",  # the serial framing: COBS, CRC-16, frames
}
# Files of a folder that are an extension of their own: the run folder's text (samples.csv, bus.log)
# the HAL's host data path (state frames, encoders, DAQ conversion) and the supervisor's all-clear screen
_OWN = {"rig._ctext": "rig/csrc/text.c", "rig._chal": "rig/csrc/hal.c", "rig._csafety": "rig/csrc/safety.c"}


_FLAGS = ["-O2", "-std=c99", "-fno-fast-math", "-ffp-contract=off"]  # the Python's float order


def _extensions() -> list[Extension]:
    out = []
    for name, folder in _CORES.items():
        sources = sorted(set(glob(f"{folder}/*.c")) - set(_OWN.values()))
        if sources:
            out.append(Extension(name, sources=sources, include_dirs=[folder], optional=True,
                                 extra_compile_args=_FLAGS))
    for name, source in _OWN.items():
        if glob(source):
            out.append(Extension(name, sources=[source], optional=True, extra_compile_args=_FLAGS))
    return out


setup(ext_modules=_extensions())
