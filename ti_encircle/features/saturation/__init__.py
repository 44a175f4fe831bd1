"""Actuator saturation: ``vehicle.max_accel``, |u_i| <= u_max on the input the plant gets (its registry entry: feature.py)."""
