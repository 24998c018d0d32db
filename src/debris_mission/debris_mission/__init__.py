"""Bring-up: graph launcher, rosbag2-compatible MCAP recorder, metrics and plots."""
