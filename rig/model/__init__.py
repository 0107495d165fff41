"""The rig's model: planar arm dynamics, the rule of Section 7.1, the reduced model of eq. (6), the
reference, the disturbance, the contact-force map and the indices of Section 7.2.

Import the submodules themselves (`from rig.model.dynamics import PlanarArm`); this package imports nothing
so that `rig.config` can reach `rig.model.task` without pulling numpy-heavy modules it does not need.
"""
