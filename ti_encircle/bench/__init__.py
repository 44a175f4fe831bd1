"""Benchmarks of the engine: the bench cases, the calibration of the time estimate and the peer implementations."""
