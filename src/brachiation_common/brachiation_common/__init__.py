"""ROS 2 helpers shared by the brachiation nodes.

Parameter declaration from typed specs (with descriptors and ranges that rclpy enforces), QoS
profiles of the control topics, and conversions between messages and numpy arrays. No numerics
live here: the nodes hand converted arrays to the ROS-free cores.
"""
