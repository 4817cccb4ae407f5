# One contact as the gripper's sensors would report it.

string sensor  # "left_fingertip" | "right_fingertip"
string side    # "inner" | "outer" | "tip"

# Unit contact normal in the gripper frame.
geometry_msgs/Vector3 normal
