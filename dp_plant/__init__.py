"""Vessel side: CyberShip II model (eq 1-6), thrusters (eq 4, 22), disturbance, RK4 plant."""
