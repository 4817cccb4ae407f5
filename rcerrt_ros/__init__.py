"""Reactive CERRT for ROS 2: contact-reactive planning and execution for a planar gripper."""
