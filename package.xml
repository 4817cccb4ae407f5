<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rcerrt_ros</name>
  <version>0.1.0</version>
  <description>
    Reactive CERRT for ROS 2: plans motions of a planar gripper under pose uncertainty that
    branch on sensed contact events, and executes them in a pymunk simulation with fingertip
    force-torque sensors.
  </description>
  <maintainer email="rcerrt@example.com">rcerrt_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>unique_identifier_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcerrt_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- pymunk (2D physics of the simulated gripper) has no rosdep key: install it with pip,
       e.g. `pip install pymunk==7.4.0` (the version pinned in requirements.txt). -->
  <!-- numba compiles the friction solve of the planner's model; it is optional (without it the
       same numpy code runs, slower): `pip install numba==0.68.0`. -->
  <!-- mcap and mcap-ros2-support (recording runs as MCAP) have no rosdep keys either:
       `pip install mcap==1.6.0 mcap-ros2-support==0.6.0`. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
