"""Devices of the rig as the host sees them: conversions between wire values and SI quantities."""
