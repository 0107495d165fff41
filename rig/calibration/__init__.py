"""`rig calibrate`: the force/moment sensor's 6x6 matrix and bias by least squares over known loads.

plan (YAML) -> checks (range, rank) -> session (tare, steps; a recording) -> analysis (fit, quality,
validation, nominal comparison) -> output (the YAML rig.devices.calibration loads).
"""
