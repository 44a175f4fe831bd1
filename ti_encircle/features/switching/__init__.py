"""Switching topologies: the graph sequence a run switches through, in both backends."""
