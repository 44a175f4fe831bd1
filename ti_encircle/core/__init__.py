"""What every layer shares: the fixed-time gains, the paper's theory, message wording and seeded streams."""
