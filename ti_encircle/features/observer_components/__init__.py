"""The observer components recorded per step (the observers' terms), in both backends, and their figures."""
