"""The simulated firmware nodes: joint drives with encoders, and the force sensor's DAQ."""
