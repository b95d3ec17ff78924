"""Offline analysis: what no deployable agent can know (the clairvoyant planner)."""
