"""The wire between the host and the rig's microcontrollers.

The message catalogue (`uarm.dbc`) is the one source of truth for frame layouts; everything here is
derived from it. This package imports nothing else of the project.
"""
