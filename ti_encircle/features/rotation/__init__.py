"""A rotating formation: the turning slots of (18), their feed-forward of (21) and their figure."""
