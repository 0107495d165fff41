"""The host side of the UARM rig: config, transports, devices, HAL, estimation, model, control, runs.

`rig` never imports `sim_backend` at module level; the CLI's `--backend sim` and the test fixtures are
the only places that wire a simulated rig to the driver. Which compiled cores run: firmware_protocol.cores.
"""
