"""Proximity and collision avoidance (issue #11): the safety section, the hashed grid, repulsion, summary."""
