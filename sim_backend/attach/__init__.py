"""Attachments: one simulated rig reachable over python-can virtual, SLCAN or serial on a pty, socketcand."""
