"""ti_encircle: distributed target encirclement of leader-follower quadrotor swarms on Taichi."""

__version__ = "0.1.0"
