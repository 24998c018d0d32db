"""Bring-up: the mission launcher (parameters, processes, supervision), the launch file and the
installed config.
"""
