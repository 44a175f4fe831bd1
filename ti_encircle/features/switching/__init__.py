"""The switching feature (its registry entry: feature.py)."""
