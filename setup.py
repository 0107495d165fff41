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
}


def _extensions() -> list[Extension]:
    out = []
    for name, folder in _CORES.items():
        sources = sorted(glob(f"{folder}/*.c"))
        if sources:
            flags = ["-O2", "-std=c99", "-fno-fast-math", "-ffp-contract=off"]  # the Python's float order
            out.append(Extension(name, sources=sources, include_dirs=[folder], optional=True,
                                 extra_compile_args=flags))
    return out


setup(ext_modules=_extensions())
