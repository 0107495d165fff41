"""The five adaptive nonlinear H∞ controllers of Section 5 (eqs. (13)-(14)): one law, five configurations."""
