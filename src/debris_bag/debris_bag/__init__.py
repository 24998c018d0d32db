"""rosbag2-compatible recording and playback: MCAP bag writer, recorder node, replay node,
repair.
"""
