"""The experiment of Section 7: one run of one controller, and the comparison of all five (Table 4)."""
