"""The proximity feature (its registry entry: feature.py)."""
