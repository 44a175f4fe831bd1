"""A validated configuration as the arrays a backend runs: problem, scheme, memory and time estimates."""
