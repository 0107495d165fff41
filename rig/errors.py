"""Errors a user can expect: the CLI prints them as one line, never as a traceback."""


class RigError(Exception):
    """Base of every expected failure of the host side (bad config, silent node, tripped check...)."""
