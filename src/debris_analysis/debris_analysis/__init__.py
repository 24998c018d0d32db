"""Mission analysis without ROS: recording loader, metrics, report tables, plots, analyze and
regress.
"""
