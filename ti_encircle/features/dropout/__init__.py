"""Follower dropout (issue 13): who stops communicating when, the slots after it, and its report."""
