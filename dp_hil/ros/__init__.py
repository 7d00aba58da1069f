"""ROS runtime shared by every node.

Lifecycle node base, parameter bridge, conversions, QoS, the topic table.
"""
