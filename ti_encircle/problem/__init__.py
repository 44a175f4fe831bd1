"""From a validated configuration to the arrays a backend runs: the problem, its scheme, memory and time estimates."""
