# A change of contact detected by the executor from a fingertip force-torque sensor.

std_msgs/Header header  # frame_id = the sensor frame

string sensor  # "left_fingertip" | "right_fingertip"
string side    # "inner" | "outer" | "tip"

# Unit contact normal in the gripper frame.
geometry_msgs/Vector3 normal

float64 force  # [N] magnitude of the sensed force

bool in_contact  # true on contact made, false on contact lost
