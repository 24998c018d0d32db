"""Chaser simulator node: exact dynamics with saturation, odometry and /clock."""
