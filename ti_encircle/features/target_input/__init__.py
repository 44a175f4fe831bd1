"""A maneuvering target: its input u_T(t) of (2), its exact step, the sign-gain margins, both backends."""
