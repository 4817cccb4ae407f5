"""ROS-free simulation of the planar gripper (pymunk)."""

from rcerrt_ros.sim.gripper_world import GripperWorld, Wrench

__all__ = ['GripperWorld', 'Wrench']
