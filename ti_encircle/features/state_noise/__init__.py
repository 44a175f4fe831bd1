"""Noise on each agent's own state: its law acts on a measured p, v, a (``vehicle.state_noise``; its registry entry: feature.py)."""
