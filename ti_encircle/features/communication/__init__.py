"""The communication feature (its registry entry: feature.py)."""
