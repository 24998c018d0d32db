"""APF planner node: plans each leg between queued targets around spherical debris."""
