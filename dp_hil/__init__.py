"""System level of dp_hil: frames, validation, scenarios, in-process loop, launcher, analysis.

Importing this package must stay cheap and ROS-free; modules that need rclpy import it themselves.
"""
