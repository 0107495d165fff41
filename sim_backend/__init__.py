"""A simulated UARM behind the same bus as the real one: the true plant and simulated firmware nodes."""
