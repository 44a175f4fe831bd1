"""Benchmarks of the engine: its cases, the time estimate's calibration, the Numba peer."""
