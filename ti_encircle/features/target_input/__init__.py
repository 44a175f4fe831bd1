"""The target input feature (its registry entry: feature.py)."""
