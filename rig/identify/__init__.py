"""Identification of the arm's dynamics from its own runs (issue 24): excitation, regressor, fit, twin."""
