"""The ROS 2 side of the shared core: the topic contract and message conversions.

This is the only part of ``debris_core`` that imports rclpy and message packages; the
algorithm modules (``debris_core.dynamics``, ``debris_core.world``) stay free of ROS.
"""
