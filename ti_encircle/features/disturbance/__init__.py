"""The disturbance feature: a bounded input disturbance on every agent (its registry entry: feature.py)."""
