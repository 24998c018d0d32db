"""Chaser spacecraft simulator node: integrates the shared dynamics exactly, publishes odometry and /clock."""
