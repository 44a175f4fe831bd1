"""Imperfect communication: noise, delay, loss and hold over the links, in both backends, and its report."""
