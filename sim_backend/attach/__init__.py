"""Attachments: the same simulated rig reachable over python-can virtual, SLCAN and serial ptys, socketcand."""
