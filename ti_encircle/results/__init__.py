"""A run's results: the field lists, the single-run and ensemble results, their files, metrics and tables."""
