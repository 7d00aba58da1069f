"""ROS-free shared math of every dp_* subsystem.

Frames, validation, the vessel model, thrusters and B, parameter specs.
"""
