"""The linear baseline law: linear consensus observers and a PD tracking law (``controller.law: linear``; its registry entry: feature.py)."""
