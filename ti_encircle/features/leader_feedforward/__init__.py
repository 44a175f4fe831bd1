"""The leader feedforward feature (its registry entry: feature.py)."""
