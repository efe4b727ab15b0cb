"""Lifelong ObjectNav benchmark (no ROS): methods as configurations of the in-process
system, a parallel runner over the simulator's datasets, metrics, and the report."""
