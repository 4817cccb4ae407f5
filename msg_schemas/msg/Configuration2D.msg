# A configuration of the planar gripper in C-space (SE(2)), in the world frame.
# Replaces geometry_msgs/Pose2D, which is deprecated.

float64 x      # [m]
float64 y      # [m]
float64 theta  # [rad]
