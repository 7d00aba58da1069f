"""Nonlinear disturbance observer, eq (7)-(8) and its saturated variant eq (24)."""
