"""Experiments: runs of the system scored against the simulator's ground truth (evaluation only)."""
