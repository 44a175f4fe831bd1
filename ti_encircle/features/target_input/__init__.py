"""A maneuvering target: its input u_T(t) of (2), exact step, gain margins; the step code of both backends."""
