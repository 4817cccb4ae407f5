# One contact between a robot surface and a world surface.

string robot_surface  # a sensing side "left_fingertip.tip" or a silent part "left_finger", "palm"
string world_surface  # e.g. "floor", "object.top"

# Unit contact normal in the world frame, pointing from the world surface towards the robot.
geometry_msgs/Vector3 normal
