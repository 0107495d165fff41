"""A run folder in formats other tools open: MCAP for Foxglove and the robotics viewers."""
