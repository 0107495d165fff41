"""Watching a run: the terminal dashboard (`rig monitor`), the bus listener, and the live Foxglove server.

Everything here runs beside the control loop, never inside it: the dashboard is its own process reading
the run folder as it grows, and the Foxglove publisher costs the loop one counter test a cycle.
"""
