"""Errors of the simulated rig; a RigError so the CLI prints them as one line."""

from rig.errors import RigError


class SimError(RigError):
    """The simulated rig could not start, or one of its threads failed (the message says which and why)."""
