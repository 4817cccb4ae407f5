"""
What a ROS user meets at the edges of the three node executables, driven as subprocesses.

A bad start-up override ends a node with one FATAL line and exit code 1 (no traceback), and
SIGINT (Ctrl-C on a launch) ends it with exit code 0 and no traceback or "never retrieved"
message, idle and while planning. gripper_sim refuses a start pose outside the world or in
collision, and a reset or teleport while an execution commands the gripper; it publishes TF
where tf2_msgs is installed. The launch and config defaults show a whole execution within about
a minute.
"""

from __future__ import annotations

import time
from typing import Any

import pytest
from rcerrt_ros.testing import ros_harness
from test_nodes_sim_executor import _call, NEAR_FLOOR

#: What a Python traceback or an unretrieved asyncio error leaves in a node's output.
_TRACEBACK_MARKS = ('Traceback (most recent call last)', 'never retrieved', 'Exception ignored')


def _wait_exit(process: ros_harness.NodeProcess, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while process.is_running() and time.monotonic() < deadline:  # it exits on its own
        time.sleep(0.05)


@pytest.mark.parametrize('executable, override, reason', [
    ('planner', 'workers:=0', 'workers'),
    ('planner', 'time_budget:=4000.0', 'time_budget'),
    ('planner', 'seed:=abc', 'seed'),
    ('executor', 'control_rate:=1.0', 'control_rate'),
    ('gripper_sim', 'real_time_factor:=100.0', 'real_time_factor'),
    ('gripper_sim', 'start_pose:=[5.0,5.0,0.0]', 'outside the world'),
    ('gripper_sim', 'start_pose:=[1.4,-1.0,0.0]', 'in collision'),
])
def test_a_bad_start_up_override_ends_the_node_with_one_fatal_line(start_node, executable,
                                                                   override, reason):
    bad = start_node(executable, ros_args=['-p', override], name=f'bad_{executable}')
    bad.wait_for_output('cannot start', timeout=30.0)
    _wait_exit(bad)
    assert bad.stop() == 1 and bad.stopped_by == 'exited'
    output = bad.output()
    fatal = [line for line in output.splitlines() if 'cannot start' in line]
    assert len(fatal) == 1 and 'FATAL' in fatal[0] and reason in fatal[0], output
    assert not any(mark in output for mark in _TRACEBACK_MARKS), output


def test_start_pose_problems_are_named() -> None:
    from rcerrt_ros.nodes.gripper_sim_node import start_pose_problem

    def check(pose):
        return start_pose_problem(pose, (-1.45, -2.5), (1.45, 0.34), lambda p: p[0] > 1.0)

    assert check([0.0, -0.55, 0.0]) == ''
    assert 'x = 5.0 is not in -1.45..1.45' in check([5.0, 5.0, 0.0])
    assert 'y = 0.5 is not in -2.5..0.34' in check([0.0, 0.5, 0.0])
    assert 'in collision' in check([1.2, -1.0, 0.0])
    assert '3 finite numbers' in check([0.0, float('nan'),
                                        0.0]) and '3 finite numbers' in check([0.0, 0.0])


def test_gripper_sim_refuses_bad_start_poses_and_teleports_while_commanded(start_node,
                                                                           ros_node) -> None:
    from geometry_msgs.msg import Twist
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import Trigger

    sim = start_node('gripper_sim')
    reset = ros_node.create_client(Trigger, '/gripper/reset')
    set_parameters = ros_node.create_client(SetParameters, '/gripper_sim/set_parameters')
    ros_harness.wait_for_service(ros_node, reset, timeout=20, process=sim)
    ros_harness.wait_for_service(ros_node, set_parameters, timeout=20, process=sim)

    def set_start(pose: tuple[float, float, float]) -> Any:
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                               double_array_value=list(pose))
        request = SetParameters.Request(parameters=[Parameter(name='start_pose', value=value)])
        return _call(ros_node, set_parameters, request, sim).results[0]

    outside = set_start((5.0, 5.0, 0.0))  # ros2 param set /gripper_sim start_pose [5.0,5.0,0.0]
    assert (not outside.successful and 'outside the world' in outside.reason
            and 'x = 5.0' in outside.reason)
    colliding = set_start((1.4, -1.0, 0.0))
    assert not colliding.successful and 'in collision' in colliding.reason

    # An executor's control loop: zero twists at 100 Hz (it sends them while it settles, too).
    publisher = ros_node.create_publisher(Twist, '/gripper/cmd_vel', 10)
    timer = ros_node.create_timer(0.01, lambda: publisher.publish(Twist()))
    refused = ros_harness.spin_until(
        ros_node,
        lambda: (lambda r: r if not r.success
                 else None)(_call(ros_node, reset, Trigger.Request(), sim)),
        timeout=20, process=sim, what='a reset refused while twists come')
    assert refused.message.startswith(
        'reset refused: a twist came on /gripper/cmd_vel'), refused.message
    assert 'cancel it' in refused.message
    teleport = set_start(NEAR_FLOOR)
    assert not teleport.successful and 'an execution is commanding the gripper' in teleport.reason

    # Once the twists stop (the execution has ended), both work again.
    timer.cancel()
    ros_node.destroy_timer(timer)
    accepted = ros_harness.spin_until(
        ros_node,
        lambda: (lambda r: r if r.success
                 else None)(_call(ros_node, reset, Trigger.Request(), sim)),
        timeout=20, process=sim, what='a reset accepted after the twists stopped')
    assert 'drawn from the belief' in accepted.message
    assert set_start(NEAR_FLOOR).successful


def _assert_clean_sigint(process: ros_harness.NodeProcess) -> None:
    assert process.stop() == 0 and process.stopped_by == 'SIGINT', process.describe()
    output = process.output()
    assert not any(mark in output for mark in _TRACEBACK_MARKS), output


@pytest.mark.parametrize('executable', ['planner', 'executor', 'gripper_sim'])
def test_sigint_ends_an_idle_node_cleanly_on_sim_time(start_node, ros_node, executable) -> None:
    from rosgraph_msgs.msg import Clock

    # The launch's setting: /clock from gripper_sim, the others on it, the planner beside the
    # executor (whose action status it watches): their callbacks run until the end. The planner's
    # message came in about one Ctrl-C of twenty, so it is stopped three times.
    sim = start_node('gripper_sim', ros_args=['-p', 'publish_clock:=true', '-p', 'lockstep:=true'])
    assert ros_harness.wait_for_message(ros_node, Clock, '/clock', timeout=20,
                                        process=sim) is not None
    if executable == 'gripper_sim':
        _assert_clean_sigint(sim)
        return
    if executable == 'planner':
        start_node('executor', ros_args=['-p', 'use_sim_time:=true'])
    for attempt in range(3 if executable == 'planner' else 1):
        node = start_node(executable, ros_args=['-p', 'use_sim_time:=true'],
                          name=f'{executable}-{attempt}')
        node.wait_for_output(f'{executable} ready', timeout=30)
        ros_harness.spin_until(ros_node, lambda: executable in ros_node.get_node_names(),
                               timeout=20,
                               process=node, what=f'{executable} in the graph')
        _assert_clean_sigint(node)


def test_finish_callbacks_waits_for_a_callback_running_on_a_thread() -> None:
    from rcerrt_ros.nodes import finish_callbacks
    import rclpy
    from rclpy.executors import MultiThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('finish_callbacks_test', context=context)
        ended = []
        timer = node.create_timer(0.01, lambda: (time.sleep(0.3), ended.append(True)))
        executor = MultiThreadedExecutor(num_threads=2, context=context)
        executor.add_node(node)
        executor.spin_once(timeout_sec=2.0)  # hands the timer's callback to a thread and returns
        timer.cancel()
        assert not ended
        finish_callbacks(executor, timeout=5.0)
        assert ended
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_sigint_ends_the_planner_cleanly_while_it_plans(start_node, commander) -> None:
    planner = start_node('planner')
    commander.check = planner.check_running
    commander.wait_until_ready(30.0, executor=False)
    # The commander asks again for a goal whose request or response went missing.
    task = commander.compute_plan(planner='cerrt', time_budget=60.0)  # plans until its budget ends
    assert task.accepted
    commander.spin_until(lambda: task.feedback, 30.0, 'planning feedback')
    commander.check = None
    started = time.monotonic()
    _assert_clean_sigint(planner)
    # planning stopped at once, not at the end of its budget
    assert time.monotonic() - started < 10.0


#: [s, simulated] the longest execution of a shipped plan at the launch defaults (2.5 to 3.5 min).
LONGEST_EXECUTION = 210.0


def test_launch_and_config_defaults_show_a_whole_execution_within_about_a_minute() -> None:
    import ast

    import yaml

    tree = ast.parse(ros_harness.package_share('launch/sim.launch.py').read_text())
    defaults = {call.args[0].value: next(k.value.value for k in call.keywords
                                         if k.arg == 'default_value')
                for call in ast.walk(tree) if isinstance(call, ast.Call)
                and getattr(call.func, 'id', '') == 'DeclareLaunchArgument'}

    def parameters(name: str) -> dict:
        return yaml.safe_load(
            ros_harness.package_share(f'config/{name}.yaml').read_text())[name]['ros__parameters']

    sim, executor = parameters('gripper_sim'), parameters('executor')
    factor = float(defaults['real_time_factor'])
    assert factor == sim['real_time_factor'] and LONGEST_EXECUTION / factor <= 60.0, factor
    # Faster than real time needs /clock with lockstep, and the executor on it; the launch does the
    # same.
    assert (defaults['sim_time'] == 'true' and sim['publish_clock'] and sim['lockstep']
            and executor['use_sim_time'])


def test_gripper_sim_publishes_tf_where_tf2_msgs_is_installed_and_says_so_where_not(
        start_node, ros_node) -> None:
    sim = start_node('gripper_sim', ros_args=['-p', 'publish_clock:=true'])
    sim.wait_for_output('gripper_sim ready', timeout=30)
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:
        notes = [line for line in sim.output().splitlines() if 'tf2_msgs is not installed' in line]
        assert len(notes) == 1 and '[INFO]' in notes[0], sim.output()
        assert sim.is_running()
        return
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         reliability=ReliabilityPolicy.RELIABLE)
    static = ros_harness.wait_for_message(ros_node, TFMessage, '/tf_static', timeout=20,
                                          process=sim, qos=latched)
    assert {(t.header.frame_id, t.child_frame_id) for t in static.transforms} == {
        ('gripper', 'left_fingertip'), ('gripper', 'right_fingertip')}
    moving = ros_harness.wait_for_message(ros_node, TFMessage, '/tf', timeout=20, process=sim)
    assert [(t.header.frame_id, t.child_frame_id)
            for t in moving.transforms] == [('world', 'gripper')]
