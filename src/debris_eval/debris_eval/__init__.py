"""Evaluation without ROS: mission parameters, the headless mission loop, baselines, bounds and
campaigns.
"""
