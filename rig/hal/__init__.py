"""The hardware abstraction layer: the rig as one object with a ros2_control-style lifecycle."""

from .driver import Lifecycle, Rig
from .state import FrameCounts, NodeStatus, RigState

__all__ = ["FrameCounts", "Lifecycle", "NodeStatus", "Rig", "RigState"]
