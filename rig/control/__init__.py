"""The five adaptive nonlinear H∞ controllers of Section 5 (eqs. (13)-(14)): one law, five configurations.

    controller = make_controller(cfg)            # cfg.control.controller, or a name: nom nn1 nn2 fs1 fs2
    out = controller.update(t, q, dq, wrench, dt)  # -> ControlOutput (out.tau to the drives)
"""

from .law import ControlError, Controller, ControlOutput
from .variants import VARIANTS, make_controller

__all__ = ["VARIANTS", "ControlError", "ControlOutput", "Controller", "make_controller"]
