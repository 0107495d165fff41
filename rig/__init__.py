"""The host side of the UARM rig: config, transports, devices, HAL, estimation, model, control, runs.

`rig` never imports `sim_backend` at module level; the CLI's `--backend sim` and the test fixtures are
the only places that wire a simulated rig to the driver.
"""


def kernel_core() -> str:
    """Which host kernel (estimator and controller) runs: the compiled one or the Python reference."""
    try:
        from rig.kernel import describe
    except ImportError:
        return "python"
    return describe()
