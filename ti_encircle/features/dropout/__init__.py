"""Follower dropout: agents leaving the swarm at given times and the slot changes that follow."""
