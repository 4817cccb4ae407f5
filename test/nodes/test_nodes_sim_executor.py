"""
Over DDS: the gripper_sim and executor nodes as installed executables, and the launch file.

Every node runs as a subprocess under the harness (own domain, localhost discovery, reaped at
teardown); waits are bounded polls of a condition, never fixed sleeps.
"""

from __future__ import annotations

from collections.abc import Callable
import math
import time
from typing import Any

import pytest
from rcerrt_ros.testing import ros_harness

#: A start with the left pad 5 cm above the floor (pad bottoms at y - 0.757 and y - 0.734),
#: clear of the walls and of the object.
NEAR_FLOOR = (-0.9, -1.693, 0.0)


def _pose_args(pose: tuple[float, float, float]) -> str:
    return 'start_pose:=[' + ', '.join(f'{v:.6f}' for v in pose) + ']'


def _yaw(message: Any) -> float:
    from rcerrt_ros.nodes.conversions import planar_yaw
    return planar_yaw(message.pose.orientation)


def _pose(message: Any) -> tuple[float, float, float]:
    return (message.pose.position.x, message.pose.position.y, _yaw(message))


class _Latest:
    """
    A subscription callback keeping the latest message, a count and optionally a history.

    Args:
        keep: Extracts the value of a message to append to :attr:`history`; None keeps none.
    """

    def __init__(self, keep: Callable[[Any], Any] | None = None) -> None:
        self.message: Any = None
        self.count = 0
        self.history: list[Any] = []
        self._keep = keep

    def __call__(self, message: Any) -> None:
        self.message = message
        self.count += 1
        if self._keep is not None:
            self.history.append(self._keep(message))


def _spin_for(node: Any, seconds: float, process: Any) -> None:
    """Spin ``node`` for a measured interval of wall time (not a wait for discovery)."""
    end = time.monotonic() + seconds
    ros_harness.spin_until(node, lambda: time.monotonic() >= end, timeout=seconds + 5.0,
                           process=process,
                           what='the end of the interval')


def _call(node: Any, client: Any, request: Any, process: Any, attempts: int = 4,
          timeout: float = 5.0) -> Any:
    """
    Call a service, asking again when no response comes (for calls that are safe to repeat).

    With Fast DDS the first response of a service can be lost when the server sees the request
    before its response writer has matched the client ("failed to send response (timeout)").
    """
    for attempt in range(attempts):
        try:
            return ros_harness.call_service(node, client, request, timeout=timeout,
                                            process=process)
        except TimeoutError:
            if attempt == attempts - 1:
                raise
    raise AssertionError('unreachable')


# ------------------------------------------------------------------------------------- gripper_sim

def test_gripper_sim_publishes_both_wrenches_at_least_at_100_hz(start_node, ros_node,
                                                                record_property) -> None:
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import qos_profile_sensor_data

    sim = start_node('gripper_sim', ros_args=['-p', _pose_args(NEAR_FLOOR)])
    latest = {side: _Latest() for side in ('left', 'right')}
    for side, callback in latest.items():
        ros_node.create_subscription(WrenchStamped, f'/gripper/{side}_fingertip/wrench', callback,
                                     qos_profile_sensor_data)
    ros_harness.spin_until(ros_node, lambda: all(c.count > 10 for c in latest.values()),
                           timeout=20,
                           process=sim, what='wrench messages on both sensors')
    counts = {side: c.count for side, c in latest.items()}
    started = time.monotonic()
    ros_harness.spin_until(ros_node, lambda: time.monotonic() - started >= 1.0, timeout=5,
                           process=sim,
                           what='a 1 s measuring window')
    elapsed = time.monotonic() - started
    rates = {side: (c.count - counts[side]) / elapsed for side, c in latest.items()}
    record_property('wrench_rates_hz', rates)
    assert all(100.0 <= rate <= 260.0 for rate in rates.values()), rates  # 200 Hz configured
    for side, c in latest.items():
        assert c.message.header.frame_id == f'{side}_fingertip'
        assert c.message.wrench.force.z == 0.0 and c.message.wrench.torque.x == 0.0
    # Free in the air: no force on the pads beyond the default physics' sensor noise (0.05 N std).
    assert all(abs(c.message.wrench.force.x) + abs(c.message.wrench.force.y) < 0.5
               for c in latest.values())


def test_gripper_sim_moves_on_cmd_vel_and_stops_after_the_command_timeout(start_node,
                                                                          ros_node) -> None:
    from geometry_msgs.msg import PoseStamped, Twist
    from rosgraph_msgs.msg import Clock

    # 4x faster than real time: the command timeout and the motion are in simulated time.
    sim = start_node('gripper_sim',
                     ros_args=['-p', _pose_args(NEAR_FLOOR), '-p', 'command_timeout:=0.2',
                               '-p', 'real_time_factor:=4.0', '-p', 'publish_clock:=true'])
    truth = _Latest(keep=lambda message: message.pose.position.x)
    clock = _Latest()
    ros_node.create_subscription(Clock, '/clock', clock, 10)
    ros_node.create_subscription(PoseStamped, '/gripper/ground_truth', truth, 10)
    publisher = ros_node.create_publisher(Twist, '/gripper/cmd_vel', 10)
    start = ros_harness.spin_until(ros_node, lambda: truth.message, timeout=20, process=sim,
                                   what='ground truth')
    assert start.header.frame_id == 'world'
    assert _pose(start) == pytest.approx(NEAR_FLOOR, abs=1e-9)
    ros_harness.spin_until(ros_node, lambda: publisher.get_subscription_count() > 0, timeout=20,
                           process=sim,
                           what='gripper_sim subscribed to /gripper/cmd_vel')
    twist = Twist()
    twist.linear.x = 0.1
    publisher.publish(twist)  # one command only: the 0.2 s timeout must stop it
    ros_harness.spin_until(ros_node, lambda: truth.message.pose.position.x > NEAR_FLOOR[0] + 0.01,
                           timeout=10,
                           process=sim, what='the gripper moving along +x')

    def stopped() -> bool:
        recent = truth.history[-5:]
        return len(recent) == 5 and max(recent) - min(recent) < 1e-6

    ros_harness.spin_until(ros_node, stopped, timeout=10, process=sim, what='the gripper stopping')
    nan = Twist()
    nan.linear.y = math.nan

    def rejected() -> bool:
        publisher.publish(nan)  # rejected with an error; the gripper stays stopped, the node runs
        return 'rejected non-finite twist' in sim.output()

    ros_harness.spin_until(ros_node, rejected, timeout=10, process=sim,
                           what='the NaN twist rejected')
    moved = truth.message.pose.position.x - NEAR_FLOOR[0]
    assert 0.01 < moved < 0.05  # 0.2 s at 0.1 m/s, plus the tracking lag: about 2 cm
    assert truth.message.pose.position.y == pytest.approx(NEAR_FLOOR[1], abs=1e-3)
    # Stamps are the simulated time published on /clock (which starts at 0).
    stamp = truth.message.header.stamp.sec + truth.message.header.stamp.nanosec * 1e-9
    assert clock.count > 0 and 0.0 < stamp < 1000.0


def test_gripper_sim_in_lockstep_waits_for_the_next_twist_while_twists_come(start_node,
                                                                            ros_node) -> None:
    from geometry_msgs.msg import Twist
    from rosgraph_msgs.msg import Clock

    # 3x real time, but twists only every 0.2 s of wall time: in lockstep simulated time may run
    # at most lockstep_lead (0.02 s) past each twist, moving or not, until none comes for
    # lockstep_timeout.
    sim = start_node('gripper_sim',
                     ros_args=['-p', _pose_args(NEAR_FLOOR), '-p', 'real_time_factor:=3.0',
                               '-p', 'publish_clock:=true', '-p', 'lockstep:=true',
                               '-p', 'lockstep_timeout:=1.0'])
    clock = _Latest(keep=lambda message: message.clock.sec + message.clock.nanosec * 1e-9)
    ros_node.create_subscription(Clock, '/clock', clock, 100)
    publisher = ros_node.create_publisher(Twist, '/gripper/cmd_vel', 10)
    ros_harness.spin_until(ros_node,
                           lambda: publisher.get_subscription_count() > 0 and clock.history,
                           timeout=20, process=sim,
                           what='gripper_sim subscribed to /gripper/cmd_vel')
    twist = Twist()
    twist.linear.y = 0.05
    publisher.publish(twist)
    _spin_for(ros_node, 0.5, sim)  # the first twist arrives; the simulation waits for the next
    begin = clock.history[-1]
    for _ in range(10):
        publisher.publish(twist)
        _spin_for(ros_node, 0.2, sim)
    moving = clock.history[-1] - begin
    # 2 s of wall time: 6 s of simulated time free running, about 10 x 0.02 s in lockstep.
    assert 0.05 < moving < 0.6, moving
    for _ in range(10):
        # zero twists (an executor settling or replanning) hold it as well
        publisher.publish(Twist())
        _spin_for(ros_node, 0.2, sim)
    still = clock.history[-1] - begin - moving
    assert 0.05 < still < 0.6, still
    # No twist for lockstep_timeout (an idle executor publishes none): it runs free after 1 s.
    _spin_for(ros_node, 2.5, sim)
    free = clock.history[-1] - begin - moving - still
    assert free > 1.5, free


def test_gripper_sim_reset_draws_successive_starts_and_start_pose_teleports(start_node,
                                                                            ros_node) -> None:
    from geometry_msgs.msg import PoseStamped
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import Trigger

    sim = start_node('gripper_sim', ros_args=['-p', 'seed:=7'])
    truth = _Latest()
    ros_node.create_subscription(PoseStamped, '/gripper/ground_truth', truth, 10)
    reset = ros_node.create_client(Trigger, '/gripper/reset')
    ros_harness.wait_for_service(ros_node, reset, timeout=20, process=sim)
    poses = [_pose(ros_harness.spin_until(ros_node, lambda: truth.message, timeout=20,
                                          process=sim))]
    for _ in range(2):
        response = _call(ros_node, reset, Trigger.Request(), sim)  # a repeat is one more draw
        assert response.success, response.message
        assert 'drawn from the belief' in response.message
        # Periodic ground truth keeps coming: wait for the teleported pose, not merely a new
        # message.
        previous = poses[-1]
        ros_harness.spin_until(ros_node,
                               lambda: _pose(truth.message) != pytest.approx(previous, abs=1e-9),
                               timeout=10, process=sim, what='ground truth at the new draw')
        poses.append(_pose(truth.message))
    # Grasp belief: mean (0, -0.55, 0), std (0.01, 0.01, 0.7), truncated at 2 std.
    for x, y, theta in poses:
        assert abs(x) <= 0.02 + 1e-9 and abs(y + 0.55) <= 0.02 + 1e-9 and abs(theta) <= 1.4 + 1e-9
    assert len({round(p[2], 9) for p in poses}) == 3, poses  # successive draws differ

    set_parameters = ros_node.create_client(SetParameters, '/gripper_sim/set_parameters')
    ros_harness.wait_for_service(ros_node, set_parameters, timeout=20, process=sim)

    def set_start(pose: tuple[float, float, float]) -> Any:
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                               double_array_value=list(pose))
        request = SetParameters.Request(parameters=[Parameter(name='start_pose', value=value)])
        return _call(ros_node, set_parameters, request, sim).results[0]

    in_floor = (0.9, -2.3, 0.0)
    result = set_start(in_floor)
    assert not result.successful and 'collision' in result.reason
    result = set_start(NEAR_FLOOR)
    assert result.successful, result.reason
    ros_harness.spin_until(ros_node,
                           lambda: _pose(truth.message) == pytest.approx(NEAR_FLOOR, abs=1e-9),
                           timeout=10, process=sim, what='ground truth at start_pose')
    response = _call(ros_node, reset, Trigger.Request(), sim)
    assert response.success and '(start_pose)' in response.message, response.message


# ---------------------------------------------------------------------------------------- executor

#: The left pad's tip on the floor, as the executor should sense it (gripper frame normal).
LEFT_TIP_ON_FLOOR = ('left_fingertip', 'tip', (0.0, 1.0))


Expected = tuple[str, str, tuple[float, float]]


def _plan_message(action_type: int, motion: tuple[float, float, float], *expected: Expected | None,
                  start: tuple[float, float, float] = NEAR_FLOOR, scenario: str = 'grasp',
                  at_start: Expected | None = None) -> Any:
    """
    Return a hand-made plan: the root at ``start`` and one action to goal nodes, one per outcome.

    Args:
        action_type: ``PlanAction.CONNECT``, ``GUARDED`` or ``SLIDE``.
        motion: Commanded displacement (world frame) [m, m, rad].
        expected: Per goal node, the (sensor, side, normal) sensed there, or None for no contact;
            several make the root a branch point with sibling children ``1, 2, ...``.
        start: The root's (single-particle) belief.
        scenario: The plan's scenario name.
        at_start: The contact sensed at the root, None for none.
    """
    from geometry_msgs.msg import Vector3
    from rcerrt_msgs.msg import Configuration2D, PlanAction, PlanNode, ReactivePlan, SensedContact

    def node(node_id: int, parent: int, pose: tuple[float, float, float],
             sensed: Expected | None) -> PlanNode:
        config = Configuration2D(x=pose[0], y=pose[1], theta=pose[2])
        item = PlanNode(id=node_id, parent=parent, mean=config, particle_count=1,
                        particles=[config])
        item.expected_signature.travel = math.nan
        if sensed is not None:
            sensor, side, normal = sensed
            item.expected_signature.contacts = [SensedContact(sensor=sensor, side=side,
                                                              normal=Vector3(x=normal[0],
                                                                             y=normal[1], z=0.0))]
        return item

    root = node(0, -1, start, at_start)
    root.children = list(range(1, len(expected) + 1))
    root.is_branch_point = len(expected) > 1
    nodes = [root]
    for node_id, outcome in enumerate(expected, start=1):
        goal = node(node_id, 0, tuple(s + m for s, m in zip(start, motion)), outcome)
        goal.is_goal = True
        goal.is_sibling = root.is_branch_point
        goal.action = PlanAction(type=action_type,
                                 motion=Configuration2D(x=motion[0], y=motion[1], theta=motion[2]),
                                 max_length=math.hypot(motion[0], motion[1]) + abs(motion[2]),
                                 speed=0.1)
        nodes.append(goal)
    return ReactivePlan(planner='rcerrt', scenario=scenario, nodes=nodes, root=0)


def _start_sim_and_executor(start_node, *, sim_args: tuple[str, ...] = (),
                            executor_args: tuple[str, ...] = (),
                            sim_env: dict[str, str] | None = None):
    """
    gripper_sim at NEAR_FLOOR publishing /clock, and the executor on it (use_sim_time).

    On simulated time a simulator starved of the CPU (half a second happens on a loaded machine)
    pauses the executor's clock too, so the default sensor timeouts hold. ``sim_env`` replaces
    the simulator's environment.
    """
    sim = start_node('gripper_sim',
                     ros_args=['-p', _pose_args(NEAR_FLOOR), '-p', 'publish_clock:=true',
                               '-p', 'lockstep:=true', *sim_args], env=sim_env)
    executor = start_node('executor', ros_args=['-p', 'use_sim_time:=true', *executor_args])
    return sim, executor


class _GoalRunner:
    """
    Sends ExecutePlan goals through the test's commander and waits for their outcome.

    The commander (:class:`rcerrt_ros.commander.RcerrtCommander`, the test's ``ros_node``) never
    takes a lost first response for a refusal: it confirms a goal on the action's status topic
    and asks again for a result or a cancel whose answer went missing (Fast DDS can drop the
    first responses of a server to a new client). While it waits it checks that ``process`` is
    alive.

    With ``wait_for_sensors`` (the default) it first waits until the executor (the last of
    ``processes``) has logged that it receives both pads' wrenches: a goal sent before that can
    fail with ``STALE_SENSORS`` when discovery is slow (seen in a fresh-clone CI run at 3x real
    time, where the 0.5 s simulated sensor timeout is 0.17 s of wall time). The topics' being
    listed as available is not enough: discovery names a publisher before its samples flow (a
    goal sent then failed the same way, 1.3 s of simulated time without a wrench).
    """

    def __init__(self, node: Any, processes: tuple[Any, ...],
                 wait_for_sensors: bool = True) -> None:
        self.node = node
        self.process = processes[-1]
        if wait_for_sensors:
            for pad in ('left_fingertip', 'right_fingertip'):
                self.process.wait_for_output(rf'receiving wrenches on /gripper/{pad}/wrench',
                                             timeout=30.0)
        self.feedback: list[Any] = []
        node.check = lambda: self.process.check_running()
        node.wait_until_ready(30.0, planner=False)

    def send(self, plan: Any, replan: bool = False) -> Any:
        """Send a goal (``replan_on_unexpected`` = ``replan``) and return its accepted task."""
        task = self.node.execute_plan(plan, replan_on_unexpected=replan,
                                      feedback_callback=self.feedback.append)
        assert task.accepted
        return task

    def result(self, task: Any, timeout: float = 30.0) -> Any:
        """Wait for a goal's end; the task then holds its ``status`` and ``result`` message."""
        self.node.wait_for_task(task, timeout)
        assert task.result is not None, f'no result message (status {task.status})'
        return task

    def cancel(self, task: Any) -> Any:
        """Ask to cancel a goal and return the cancel response."""
        self.node.cancel_task(task)
        assert task.cancel_response is not None, 'no cancel response'
        return task.cancel_response


def test_executor_refuses_bad_input_then_branches_on_the_contact_of_a_guarded_move(
        start_node, ros_node) -> None:
    from action_msgs.msg import GoalStatus
    from geometry_msgs.msg import WrenchStamped
    from rcerrt_msgs.action import ExecutePlan
    from rcerrt_msgs.msg import ContactEvent, ExecutorStatus, PlanAction, ReactivePlan

    sim, executor = _start_sim_and_executor(start_node)
    events = _Latest(keep=lambda message: message)
    ros_node.create_subscription(ContactEvent, '/executor/contact_events', events, 10)
    statuses = _Latest(keep=lambda message: message)
    ros_node.create_subscription(ExecutorStatus, '/executor/status', statuses, _latched(depth=50))
    runner = _GoalRunner(ros_node, (sim, executor))

    # Malformed wrench readings are rejected with an error, the node goes on.
    wrench = ros_node.create_publisher(WrenchStamped, '/gripper/left_fingertip/wrench', 10)
    ros_harness.spin_until(ros_node, lambda: wrench.get_subscription_count() > 0, timeout=20,
                           process=executor,
                           what='the executor subscribed to the wrench')
    bad = WrenchStamped()
    bad.header.frame_id = 'left_fingertip'
    bad.wrench.force.x = math.nan

    def rejected() -> bool:
        wrench.publish(bad)  # again until it is seen: the subscription is best effort
        return ('left_fingertip/wrench' in executor.output()
                and 'reading rejected' in executor.output())

    ros_harness.spin_until(ros_node, rejected, timeout=10, process=executor,
                           what='the NaN wrench rejected')

    empty = runner.result(runner.send(ReactivePlan()))
    assert empty.status == GoalStatus.STATUS_ABORTED
    assert (empty.result.error_code == ExecutePlan.Result.INVALID_PLAN
            and 'no nodes' in empty.result.error_msg)
    broken = _plan_message(PlanAction.GUARDED, (0.0, -0.3, 0.0), LEFT_TIP_ON_FLOOR)
    broken.nodes[1].parent = 5
    outcome = runner.result(runner.send(broken))
    assert (outcome.result.error_code == ExecutePlan.Result.INVALID_PLAN
            and 'parent' in outcome.result.error_msg)
    other = runner.result(runner.send(_plan_message(PlanAction.GUARDED, (0.0, -0.3, 0.0),
                                                    LEFT_TIP_ON_FLOOR,
                                                    scenario='slot')))
    assert (other.result.error_code == ExecutePlan.Result.INVALID_PLAN
            and "'slot'" in other.result.error_msg)

    # A branch point: the guarded move down ends on the left tip (node 1) or the right tip
    # (node 2). From NEAR_FLOOR the left pad is 2.3 cm lower, so the executor must take node 1.
    right_tip = ('right_fingertip', 'tip', (0.0, 1.0))
    plan = _plan_message(PlanAction.GUARDED, (0.0, -0.3, 0.0), LEFT_TIP_ON_FLOOR, right_tip)
    guarded = runner.result(runner.send(plan))
    assert guarded.status == GoalStatus.STATUS_SUCCEEDED, guarded.result.error_msg
    assert guarded.result.success and guarded.result.error_code == ExecutePlan.Result.NONE
    assert list(guarded.result.visited_nodes) == [0, 1]
    assert len(guarded.result.branches_taken) == 1
    branch = guarded.result.branches_taken[0]
    assert branch.startswith('node 0 -> 1 on left_fingertip.tip'), branch
    made = [e for e in events.history if e.in_contact]
    assert made, 'no contact event published'
    first = made[0]
    assert (first.sensor, first.side, first.header.frame_id) == ('left_fingertip', 'tip',
                                                                 'left_fingertip')
    # Up from the floor, turned at most by the default physics' friction (0.3: 0.29 rad).
    assert first.normal.y > 0.0 and math.atan2(abs(first.normal.x),
                                               first.normal.y) <= math.atan(0.3) + 0.05
    assert first.force > 1.0
    assert runner.feedback and runner.feedback[-1].current_node in (0, 1)
    ros_harness.spin_until(ros_node,
                           lambda: statuses.history and statuses.history[-1].state == 'SUCCEEDED',
                           timeout=10, process=executor, what='status SUCCEEDED')
    assert any(m.message == branch for m in statuses.history), [m.message
                                                                for m in statuses.history]
    assert statuses.history[-1].current_node == 1
    # The entry's fields, so that no client parses the text (all of them are checked in-process:
    # test_executor.py; an entry of a burst may be lost to the depth-1 history, not this one).
    chosen = next(m for m in statuses.history if m.message == branch)
    assert (chosen.event_kind, chosen.event_node, chosen.chosen_child) == ('branch', 0, 1)
    assert list(chosen.sensed) == ['left_fingertip.tip'] and chosen.plan_index == 0
    assert statuses.history[-1].event_kind == 'succeeded'


@pytest.fixture
def ros_node(commander: Any) -> Any:
    """Return the commander as the test's node: its subscriptions run while it waits for a goal."""
    return commander


def _latched(depth: int = 1) -> Any:
    """Return the QoS of a subscription to (or publisher of) a latched topic."""
    from rclpy.qos import DurabilityPolicy, QoSProfile

    return QoSProfile(depth=depth, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def test_executor_preemption_and_cancel_stop_the_gripper_in_between(start_node, ros_node) -> None:
    import re

    from action_msgs.msg import GoalStatus
    from geometry_msgs.msg import PoseStamped, Twist
    from rcerrt_msgs.action import ExecutePlan
    from rcerrt_msgs.msg import ExecutorStatus, PlanAction

    sim, executor = _start_sim_and_executor(start_node)
    twists = _Latest(keep=lambda message: (message.linear.x, message.linear.y, message.angular.z))
    ros_node.create_subscription(Twist, '/gripper/cmd_vel', twists, 100)
    truth = _Latest(keep=lambda message: message.pose.position.y)
    ros_node.create_subscription(PoseStamped, '/gripper/ground_truth', truth, 10)
    statuses = _Latest(keep=lambda message: message)
    ros_node.create_subscription(ExecutorStatus, '/executor/status', statuses, _latched(depth=100))
    runner = _GoalRunner(ros_node, (sim, executor))
    up = _plan_message(PlanAction.CONNECT, (0.0, 0.5, 0.0), None)  # 5 s at 0.1 m/s, free space

    first = runner.send(up)
    ros_harness.spin_until(ros_node, lambda: truth.message
                           and truth.message.pose.position.y > NEAR_FLOOR[1] + 0.03,
                           timeout=20, process=executor,
                           what='the first goal raising the gripper by 3 cm')
    # Down until the floor, from wherever the first goal has taken the gripper (at most 0.5 m up).
    second = runner.send(_plan_message(PlanAction.GUARDED, (0.0, -0.6, 0.0), LEFT_TIP_ON_FLOOR))
    preempted = runner.result(first)
    assert preempted.status == GoalStatus.STATUS_ABORTED
    assert preempted.result.error_code == ExecutePlan.Result.PREEMPTED, preempted.result.error_msg
    assert re.fullmatch(r'pre-empted by goal [0-9a-f]{8}',
                        preempted.result.error_msg), preempted.result.error_msg
    assert not preempted.result.success
    done = runner.result(second)
    assert done.result.success, done.result.error_msg
    # The gripper was stopped between the two goals: a zero twist after the last upward one and
    # before the first downward one.
    history = twists.history
    last_up = max(i for i, t in enumerate(history) if t[1] > 0.0)
    first_down = min(i for i, t in enumerate(history) if t[1] < 0.0)
    assert last_up < first_down and (0.0, 0.0, 0.0) in history[last_up + 1:first_down]
    # The new plan ran from where the old one left the gripper: its guarded move went down the
    # raised height plus the 5 cm from the start to the floor, plus the debounce and the hold
    # (about 5 mm at 0.1 m/s). The old goal left the gripper at the top of its path. The travel is
    # dead-reckoned by the executor, which on a loaded machine reacts a little late in simulated
    # time; from the start pose it would have been about 5.5 cm. (0.164 m against raised + 0.095 m
    # was seen when gripper_sim ran on a MultiThreadedExecutor at a third of its real-time factor.)
    raised = max(truth.history) - NEAR_FLOOR[1]
    travel = next(float(m[1])
                  for m in (re.search(r'guarded stopped \(sensed_contact\) after (\d+\.\d+) m',
                                      s.message)
                            for s in statuses.history) if m)
    assert raised > 0.03 and raised + 0.04 < travel < raised + 0.055 + 0.04, (raised, travel)
    assert any(s.state == 'CANCELED' and 'PREEMPTED: pre-empted by goal' in s.message
               for s in statuses.history)

    # Now the left pad rests on the floor: the plan starts there.
    third = runner.send(_plan_message(PlanAction.CONNECT, (0.0, 0.5, 0.0), None,
                                      at_start=LEFT_TIP_ON_FLOOR))
    count = len(twists.history)
    ros_harness.spin_until(ros_node, lambda: any(t[1] > 0.0 for t in twists.history[count:]),
                           timeout=10,
                           process=executor, what='the third goal moving the gripper up')
    asked = time.monotonic()
    assert runner.cancel(third).return_code == 0  # ERROR_NONE: accepted
    canceled = runner.result(third)
    assert canceled.status == GoalStatus.STATUS_CANCELED
    assert canceled.result.error_code == ExecutePlan.Result.CANCELED
    assert canceled.result.error_msg == 'canceled by the client'
    ros_harness.spin_until(ros_node, lambda: twists.history[-1] == (0.0, 0.0, 0.0), timeout=10,
                           process=executor, what='a zero twist after the cancel')
    # A loose sanity bound only (measured: tens of milliseconds, benchmarks/bench_cancel.py).
    assert time.monotonic() - asked < 5.0
    # The simulated gripper stops (ground truth at 50 Hz: 10 samples within 0.1 mm), well before
    # the 5 s move would have ended, and the status says CANCELED.
    count = len(truth.history)

    def stopped() -> bool:
        recent = truth.history[count:][-10:]
        return len(recent) == 10 and max(recent) - min(recent) < 1e-4

    ros_harness.spin_until(ros_node, stopped, timeout=10, process=sim,
                           what='the gripper standing still')
    # the whole move would end 0.45 m higher
    assert truth.message.pose.position.y < NEAR_FLOOR[1] + 0.3
    assert any(s.state == 'CANCELED' and s.message == 'CANCELED: canceled by the client'
               for s in statuses.history)


def test_executor_fails_with_stale_sensors_when_the_simulator_hangs(start_node, ros_node) -> None:
    import os
    import re
    import signal

    from action_msgs.msg import GoalStatus
    from rcerrt_msgs.action import ExecutePlan
    from rcerrt_msgs.msg import PlanAction

    sim, executor = _start_sim_and_executor(start_node,
                                            executor_args=('-p', 'wall_sensor_timeout:=1.0'))
    runner = _GoalRunner(ros_node, (sim, executor))
    handle = runner.send(_plan_message(PlanAction.CONNECT, (0.0, 0.5, 0.0), None))
    ros_harness.spin_until(ros_node, lambda: runner.feedback, timeout=10, process=executor,
                           what='feedback')
    # Hung, not gone: its publishers stay in the graph, but no more wrenches, and /clock stops:
    # the wall-clock check has to notice.
    os.killpg(sim.pid, signal.SIGSTOP)
    try:
        outcome = runner.result(handle, timeout=10)
    finally:
        os.killpg(sim.pid, signal.SIGCONT)
    assert outcome.status == GoalStatus.STATUS_ABORTED
    assert outcome.result.error_code == ExecutePlan.Result.STALE_SENSORS, outcome.result.error_msg
    assert re.search(
        r'the last wrench on /gripper/(left|right)_fingertip/wrench is \d+\.\d+ s old '
        r'\(wall_sensor_timeout, wall clock 1\.00 s\)',
        outcome.result.error_msg), outcome.result.error_msg


def test_executor_executes_the_latest_plan_on_request(start_node, ros_node) -> None:
    from rcerrt_msgs.msg import ExecutorStatus, PlanAction, ReactivePlan
    from std_srvs.srv import Trigger

    sim, executor = _start_sim_and_executor(start_node)
    trigger = ros_node.create_client(Trigger, '/executor/execute_latest')
    ros_harness.wait_for_service(ros_node, trigger, timeout=30, process=executor)
    # safe to repeat without a plan
    response = _call(ros_node, trigger, Trigger.Request(), executor)
    assert not response.success and 'no plan' in response.message
    statuses = _Latest(keep=lambda message: message)
    ros_node.create_subscription(ExecutorStatus, '/executor/status', statuses, _latched(depth=50))
    publisher = ros_node.create_publisher(ReactivePlan, '/rcerrt/plan', _latched())
    publisher.publish(_plan_message(PlanAction.GUARDED, (0.0, -0.3, 0.0), LEFT_TIP_ON_FLOOR))

    executor.wait_for_output(r'received a plan of 2 nodes', timeout=20)
    response = ros_harness.call_service(ros_node, trigger, Trigger.Request(), process=executor)
    assert response.success, response.message
    ros_harness.spin_until(ros_node,
                           lambda: any(m.state == ExecutorStatus.SUCCEEDED
                                       for m in statuses.history),
                           timeout=60, process=executor, what='the latest plan succeeding')
    assert any('guarded' in m.message for m in statuses.history)


def test_launch_file_compiles_and_starts_the_three_nodes_with_their_parameter_files() -> None:
    import ast

    path = ros_harness.package_share('launch/sim.launch.py')
    source = path.read_text()
    tree = ast.parse(compile(source, str(path), 'exec', flags=ast.PyCF_ONLY_AST))
    functions = [n.name for n in tree.body if isinstance(n, ast.FunctionDef)]
    assert 'generate_launch_description' in functions
    # No statement at module level besides the docstring, imports, constants and functions.
    assert all(isinstance(n, (ast.Expr, ast.Import, ast.ImportFrom, ast.Assign, ast.FunctionDef))
               for n in tree.body)
    strings = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
               and isinstance(n.value, str)}
    for name in ('planner', 'gripper_sim', 'executor'):
        assert name in strings and f'{name}.yaml' in strings
        assert ros_harness.package_share(f'config/{name}.yaml').is_file()
