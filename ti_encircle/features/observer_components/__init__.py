"""The observer components feature (its registry entry: feature.py)."""
