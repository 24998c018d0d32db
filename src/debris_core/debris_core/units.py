"""Unit constants shared by every package (SI; stamps in integer nanoseconds)."""
NS_PER_S = 1_000_000_000  # ns per s: ROS stamps and simulated time are integer nanoseconds
