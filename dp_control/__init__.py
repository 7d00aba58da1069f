"""Backstepping DP control law, eq (12)-(15), with the stability conditions of eq (18)-(19)."""
