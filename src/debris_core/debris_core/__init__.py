"""Shared GNC core with no ROS dependency: dynamics models (defined once for controller and simulator), world files and their validation."""
