"""
Start the planner, the simulated gripper and the executor with their parameter files.

    ros2 launch rcerrt_ros sim.launch.py
    ros2 launch rcerrt_ros sim.launch.py scenario:=corner real_time_factor:=1.0
    ros2 launch rcerrt_ros sim.launch.py rviz:=true

Arguments:
    scenario: scenario of all three nodes (shipped name or YAML path); default ``grasp``.
    seed: gripper_sim's seed of the true start draws; default ``0``.
    real_time_factor: gripper_sim's simulated seconds per wall-clock second; default ``4.0`` (as
        ``config/gripper_sim.yaml`` and the demo): one execution of a plan takes 2.5 to 3.5
        minutes of simulated time, so a user sees it end within about a minute. ``lockstep``
        (on with ``sim_time``) holds simulated time to the executor's twists, so its reaction
        times in simulated time do not depend on the factor or the machine's load.
    sim_time: ``true`` (the default) makes gripper_sim publish ``/clock`` and the planner and
        executor run on it (``use_sim_time``): needed for a real_time_factor other than 1, and
        it keeps the executor's timing exact when the simulator is starved of the CPU.
    rviz: ``true`` also starts rviz2 with ``config/rcerrt.rviz`` (world, plan, gripper and active
        node markers in the fixed frame ``world``); default ``false``. Needs rviz2 installed
        (``ros-jazzy-rviz2``, part of ``ros-jazzy-desktop``).

Parameters come from ``config/{planner,gripper_sim,executor}.yaml`` of the installed package; the
arguments override theirs. Importing this file has no side effects.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'rcerrt_ros'


def generate_launch_description() -> LaunchDescription:
    """
    Return the three nodes of rcerrt_ros, each with its parameter file and the launch arguments.

    RViz 2 starts on request.
    """
    config = PathJoinSubstitution([FindPackageShare(PACKAGE), 'config'])
    scenario = ParameterValue(LaunchConfiguration('scenario'), value_type=str)
    sim_time = ParameterValue(LaunchConfiguration('sim_time'), value_type=bool)
    seed = ParameterValue(LaunchConfiguration('seed'), value_type=int)
    real_time_factor = ParameterValue(LaunchConfiguration('real_time_factor'), value_type=float)
    arguments = [
        DeclareLaunchArgument('scenario', default_value='grasp',
                              description='scenario of all nodes: shipped name or YAML path'),
        DeclareLaunchArgument('seed', default_value='0',
                              description="gripper_sim's seed of the start draws"),
        DeclareLaunchArgument('real_time_factor', default_value='4.0',
                              description='simulated seconds per wall-clock second'),
        DeclareLaunchArgument('sim_time', default_value='true', choices=['true', 'false'],
                              description='gripper_sim publishes /clock and the other nodes use '
                                          'it'),
        DeclareLaunchArgument('rviz', default_value='false', choices=['true', 'false'],
                              description='also start rviz2 with config/rcerrt.rviz'),
    ]
    nodes = [
        Node(package=PACKAGE, executable='planner', name='planner', output='screen',
             parameters=[PathJoinSubstitution([config, 'planner.yaml']),
                         {'scenario': scenario, 'use_sim_time': sim_time}]),
        Node(package=PACKAGE, executable='gripper_sim', name='gripper_sim', output='screen',
             parameters=[PathJoinSubstitution([config, 'gripper_sim.yaml']),
                         {'scenario': scenario, 'seed': seed, 'real_time_factor': real_time_factor,
                          'publish_clock': sim_time, 'lockstep': sim_time}]),
        Node(package=PACKAGE, executable='executor', name='executor', output='screen',
             parameters=[PathJoinSubstitution([config, 'executor.yaml']),
                         {'scenario': scenario, 'use_sim_time': sim_time}]),
        Node(package='rviz2', executable='rviz2', name='rviz2', output='screen',
             arguments=['-d', PathJoinSubstitution([config, 'rcerrt.rviz'])],
             parameters=[{'use_sim_time': sim_time}],
             condition=IfCondition(LaunchConfiguration('rviz'))),
    ]
    return LaunchDescription(arguments + nodes)
