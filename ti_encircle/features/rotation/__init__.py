"""The rotation feature (its registry entry: feature.py)."""
