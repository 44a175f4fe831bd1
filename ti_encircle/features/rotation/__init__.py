"""A rotating formation: the rotating offset d(t) of (18), its feed-forward and its figures."""
