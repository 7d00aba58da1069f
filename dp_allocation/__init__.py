"""Thrust allocation: generalized force -> thruster forces, B of eq (4), limits of eq (21-22)."""
