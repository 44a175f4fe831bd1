"""The dropout feature (its registry entry: feature.py)."""
