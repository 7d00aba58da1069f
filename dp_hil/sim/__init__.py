"""In-process simulation: the cores wired in one process, no ROS.

The reference the node graph reproduces.
"""
