"""
Over DDS: the executor under sensor and process faults (issue 7).

Some tests run the real gripper_sim and stop, kill and restart it. The others replace gripper_sim
by :class:`_ScriptedGripper` on the test node: it publishes ``/clock`` and both wrench streams
itself, so that the test decides what the sensors read (a silent sensor, injected noise and spikes,
a clock jump, a second publisher). Every node runs as a subprocess under the harness; waits are
bounded polls of a condition, never fixed sleeps.
"""

from __future__ import annotations

import os
from pathlib import Path
import re
import signal
from typing import Any

import numpy as np
import pytest
from rcerrt_ros.execution.fault_injection import DisturbedForces, SensorDisturbance
from rcerrt_ros.testing import ros_harness
from test_nodes_sim_executor import (_GoalRunner, _latched, _Latest, _plan_message, _pose_args,
                                     _start_sim_and_executor, LEFT_TIP_ON_FLOOR, NEAR_FLOOR)

SENSORS = ('left_fingertip', 'right_fingertip')
#: [s] DDS lease of a gripper_sim the test kills (its announcements come every second).
LEASE = 4
RIGHT_TIP_ON_FLOOR = ('right_fingertip', 'tip', (0.0, 1.0))
ZERO = (0.0, 0.0, 0.0)
#: The scripted gripper's wrench period [s of its simulated time] (gripper_sim's 200 Hz).
PERIOD = 0.005
#: Executor on the scripted gripper's /clock; a generous wall-clock limit, so that only a fault
#: the test injects (not a slow test process) ends a run.
SCRIPTED_EXECUTOR = ('-p', 'use_sim_time:=true', '-p', 'wall_sensor_timeout:=20.0')


@pytest.fixture
def ros_node(commander: Any) -> Any:
    """Return the commander as the test's node: its subscriptions run while it waits for a goal."""
    return commander


class _ScriptedGripper:
    """
    Stands in for gripper_sim on the test node.

    ``/clock`` and both wrenches at 200 Hz of its own time.

    Every tick of a wall-clock timer advances the simulated time by one wrench period, so a slow
    test process slows the executor's clock too. The commanded twist (``/gripper/cmd_vel``) is
    integrated into a descent; a pad is pressed with ``load`` on its tip once the descent reaches
    its touch depth, and stays pressed. The readings get ``disturbance`` (independent per sensor).

    Args:
        node: The test node.
        disturbance: Noise and spikes injected into both sensors.
        touch: Descent [m] at which each pad touches (missing: never).
        load: Force on a touching pad [N].
        seed: Seed of the disturbances.
        start: Simulated time [s] of the first tick.
        running: Whether it ticks from the start; else from when :attr:`running` is set.
    """

    def __init__(self, node: Any, disturbance: SensorDisturbance = SensorDisturbance(),
                 touch: dict[str, float] | None = None, load: float = 3.0, seed: int = 0,
                 start: float = 0.0, running: bool = True) -> None:
        from geometry_msgs.msg import Twist, WrenchStamped
        from rclpy.qos import qos_profile_sensor_data
        from rosgraph_msgs.msg import Clock

        self.node = node
        self.time = start - PERIOD
        self.running = running
        self.descent = 0.0
        self.silent: set[str] = set()
        self.touch = dict(touch or {})
        self.load = load
        rng = np.random.default_rng(seed)
        self._streams = {name: DisturbedForces(disturbance, 1.0 / PERIOD, rng) for name in SENSORS}
        self._wrench_type = WrenchStamped
        self._clock_type = Clock
        self._clock = node.create_publisher(Clock, '/clock', 10)
        self._wrenches = {name: node.create_publisher(WrenchStamped, f'/gripper/{name}/wrench',
                                                      qos_profile_sensor_data)
                          for name in SENSORS}
        self.twists = _Latest(keep=lambda message: (message.linear.x, message.linear.y,
                                                    message.angular.z))
        node.create_subscription(Twist, '/gripper/cmd_vel', self.twists, 100)
        self._timer = node.create_timer(PERIOD, self._tick)

    def jump_clock_back(self) -> None:
        """Continue from time 0, as a restarted gripper_sim does."""
        self.time = 0.0

    def _stamp(self) -> Any:
        from builtin_interfaces.msg import Time

        nanoseconds = int(round(self.time * 1e9))
        return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)

    def _tick(self) -> None:
        if not self.running:
            return
        vy = self.twists.message.linear.y if self.twists.message is not None else 0.0
        self.time += PERIOD
        self.descent -= vy * PERIOD
        stamp = self._stamp()
        self._clock.publish(self._clock_type(clock=stamp))
        for name, publisher in self._wrenches.items():
            if name in self.silent:
                continue
            pressed = self.descent >= self.touch.get(name, np.inf)
            force = self._streams[name].apply(np.array([[0.0, self.load if pressed else 0.0]]))[0]
            message = self._wrench_type()
            message.header.stamp = stamp
            message.header.frame_id = name
            message.wrench.force.x, message.wrench.force.y = float(force[0]), float(force[1])
            publisher.publish(message)


def _statuses(ros_node: Any) -> _Latest:
    from rcerrt_msgs.msg import ExecutorStatus

    statuses = _Latest(keep=lambda message: message)
    ros_node.create_subscription(ExecutorStatus, '/executor/status', statuses, _latched(depth=100))
    return statuses


def _wait_status(ros_node: Any, statuses: _Latest, pattern: str, process: Any, since: int = 0,
                 timeout: float = 20.0) -> Any:
    """Return the first status after ``statuses.history[since]`` that matches ``pattern``."""
    regex = re.compile(pattern)

    def found() -> Any:
        return next((m for m in statuses.history[since:] if regex.search(m.message)), None)

    return ros_harness.spin_until(ros_node, found, timeout=timeout, process=process,
                                  what=f'status {pattern!r}')


def _wait_moving_up(ros_node: Any, twists: _Latest, process: Any) -> None:
    ros_harness.spin_until(ros_node, lambda: any(t[1] > 0.0 for t in twists.history), timeout=20,
                           process=process,
                           what='the goal moving the gripper up')


def _wait_zero_twist(ros_node: Any, twists: _Latest, process: Any) -> None:
    ros_harness.spin_until(ros_node, lambda: twists.history and twists.history[-1] == ZERO,
                           timeout=10,
                           process=process, what='a zero twist on /gripper/cmd_vel')


def _up_plan() -> Any:
    from rcerrt_msgs.msg import PlanAction

    return _plan_message(PlanAction.CONNECT, (0.0, 0.5, 0.0), None)  # 5 s at 0.1 m/s, free space


def _touch_down_plan(descent: float = 0.3) -> Any:
    from rcerrt_msgs.msg import PlanAction

    return _plan_message(PlanAction.GUARDED, (0.0, -descent, 0.0), LEFT_TIP_ON_FLOOR,
                         RIGHT_TIP_ON_FLOOR)


# -------------------------------------------------------------------------------- scripted sensors

def test_a_silent_sensor_on_sim_time_fails_the_run_naming_the_sensor_and_its_age(start_node,
                                                                                 ros_node) -> None:
    from action_msgs.msg import GoalStatus
    from rcerrt_msgs.action import ExecutePlan

    gripper = _ScriptedGripper(ros_node)
    executor = start_node('executor', ros_args=list(SCRIPTED_EXECUTOR))
    statuses = _statuses(ros_node)
    runner = _GoalRunner(ros_node, (executor,), wait_for_sensors=False)
    handle = runner.send(_up_plan())
    _wait_moving_up(ros_node, gripper.twists, executor)
    gripper.silent.add('right_fingertip')  # /clock and the left sensor go on
    silenced = gripper.time
    outcome = runner.result(handle, timeout=20)
    assert outcome.status == GoalStatus.STATUS_ABORTED
    assert outcome.result.error_code == ExecutePlan.Result.STALE_SENSORS, outcome.result.error_msg
    message = outcome.result.error_msg
    age = float(
        re.search(r'the last wrench on /gripper/right_fingertip/wrench is (\d+\.\d+) s old',
                  message)[1])
    # simulated time, not wall
    assert 0.5 <= age < 0.7 and '(sensor_timeout 0.50 s)' in message, message
    assert gripper.time - silenced < 5.0  # stopped long before the 5 s move would have ended
    _wait_zero_twist(ros_node, gripper.twists, executor)
    failed = _wait_status(ros_node, statuses, 'STALE_SENSORS', executor)
    assert failed.state == 'FAILED' and 'right_fingertip' in failed.message


def test_a_goal_sent_before_the_first_clock_starts_when_the_clock_does(start_node,
                                                                       ros_node) -> None:
    # Under use_sim_time the executor's clock reads 0 until the first /clock, which may come at
    # any time of the simulator's (here 5 s): the run's sensor timeouts count from that first
    # control update, not from 0 (that read as sensors silent for 5 s: STALE_SENSORS).
    from action_msgs.msg import GoalStatus

    gripper = _ScriptedGripper(ros_node, start=5.0, running=False)
    executor = start_node('executor', ros_args=list(SCRIPTED_EXECUTOR))
    runner = _GoalRunner(ros_node, (executor,), wait_for_sensors=False)
    handle = runner.send(_up_plan())
    executor.wait_for_output('a plan of 2 nodes', timeout=30.0)  # the run exists, no clock yet
    gripper.running = True
    _wait_moving_up(ros_node, gripper.twists, executor)
    outcome = runner.result(handle, timeout=60)
    assert outcome.status == GoalStatus.STATUS_SUCCEEDED, outcome.result.error_msg
    assert gripper.time > 10.0


def test_the_true_branch_is_taken_under_injected_noise_and_spikes(start_node, ros_node) -> None:
    from action_msgs.msg import GoalStatus
    from rcerrt_msgs.msg import ContactEvent

    # 0.2 N of noise per component and a single-sample spike of 20 N every 0.2 s on each pad: well
    # inside what benchmarks/bench_event_mapping.py finds survived in 100 of 100 trials (0.3 N
    # with 5 random spikes per second; README, Figures). Regular spikes, so that the test is
    # deterministic: random ones now and then come three in a row, which the debounce (rightly)
    # takes for a contact (about once in two minutes at this rate).
    disturbance = SensorDisturbance(noise_std=0.2, spike_rate=5.0, spike_magnitude=20.0,
                                    spike_width=1,
                                    regular_spikes=True)
    gripper = _ScriptedGripper(ros_node, disturbance,
                               touch={'left_fingertip': 0.05, 'right_fingertip': 0.08}, seed=7)
    events = _Latest(keep=lambda message: message)
    ros_node.create_subscription(ContactEvent, '/executor/contact_events', events, 50)
    executor = start_node('executor', ros_args=list(SCRIPTED_EXECUTOR))
    runner = _GoalRunner(ros_node, (executor,), wait_for_sensors=False)
    free_time = gripper.time
    outcome = runner.result(runner.send(_touch_down_plan()), timeout=30)
    assert outcome.status == GoalStatus.STATUS_SUCCEEDED, outcome.result.error_msg
    assert list(outcome.result.visited_nodes) == [0, 1]
    (branch,) = outcome.result.branches_taken
    assert branch.startswith('node 0 -> 1 on left_fingertip.tip'), branch
    # One contact event in all that time: the left tip touching the floor; no spike made one.
    assert gripper.time - free_time > 0.5  # the pads were read free for at least the descent
    assert [(e.sensor, e.side, e.in_contact)
            for e in events.history] == [('left_fingertip', 'tip', True)]
    normal = events.history[0].normal
    assert abs(normal.x) < 0.3 and normal.y > 0.95


def test_a_new_wrench_publisher_or_a_clock_jump_back_stops_the_run_as_a_restart(start_node,
                                                                                ros_node) -> None:
    from action_msgs.msg import GoalStatus
    from geometry_msgs.msg import WrenchStamped
    from rcerrt_msgs.action import ExecutePlan
    from rclpy.qos import qos_profile_sensor_data

    gripper = _ScriptedGripper(ros_node)
    executor = start_node('executor', ros_args=list(SCRIPTED_EXECUTOR))
    statuses = _statuses(ros_node)
    runner = _GoalRunner(ros_node, (executor,), wait_for_sensors=False)
    _wait_status(ros_node, statuses, r'^sensors available: .*right_fingertip', executor)

    handle = runner.send(_up_plan())
    _wait_moving_up(ros_node, gripper.twists, executor)
    second = ros_node.create_publisher(WrenchStamped, '/gripper/left_fingertip/wrench',
                                       qos_profile_sensor_data)
    outcome = runner.result(handle, timeout=20)
    assert outcome.status == GoalStatus.STATUS_ABORTED
    assert (outcome.result.error_code
            == ExecutePlan.Result.SENSORS_RESTARTED), outcome.result.error_msg
    assert outcome.result.error_msg.startswith(
        'new publisher on /gripper/left_fingertip/wrench (/rcerrt_test_')
    _wait_zero_twist(ros_node, gripper.twists, executor)
    ros_node.destroy_publisher(second)

    count = len(statuses.history)
    handle = runner.send(_up_plan())
    gripper.twists.history.clear()
    _wait_moving_up(ros_node, gripper.twists, executor)
    gripper.jump_clock_back()
    outcome = runner.result(handle, timeout=20)
    assert (outcome.result.error_code
            == ExecutePlan.Result.SENSORS_RESTARTED), outcome.result.error_msg
    assert re.match(r'the clock jumped back by \d+\.\d+ s \(from \d+\.\d+ s to 0\.0\d s\)',
                    outcome.result.error_msg)
    _wait_zero_twist(ros_node, gripper.twists, executor)
    failed = _wait_status(ros_node, statuses, '^SENSORS_RESTARTED: the clock jumped back',
                          executor, since=count)
    assert failed.state == 'FAILED'


def test_the_latest_plan_executed_on_request_pre_empts_a_running_goal(start_node,
                                                                      ros_node) -> None:
    from action_msgs.msg import GoalStatus
    from rcerrt_msgs.action import ExecutePlan
    from rcerrt_msgs.msg import ReactivePlan
    from std_srvs.srv import Trigger

    gripper = _ScriptedGripper(ros_node, touch={'left_fingertip': 0.05})
    executor = start_node('executor', ros_args=list(SCRIPTED_EXECUTOR))
    statuses = _statuses(ros_node)
    runner = _GoalRunner(ros_node, (executor,), wait_for_sensors=False)
    trigger = ros_node.create_client(Trigger, '/executor/execute_latest')
    # Warmed up while no plan is there (then the call is safe to repeat and answers 'no plan'):
    # the first response to a new client can be lost with Fast DDS.
    ros_harness.wait_for_service(ros_node, trigger, timeout=30, process=executor,
                                 warm_up=Trigger.Request(),
                                 attempts=4, attempt_timeout=5.0)
    publisher = ros_node.create_publisher(ReactivePlan, '/rcerrt/plan', _latched())
    # reaches the floor from wherever the goal (at most 0.5 m up) is
    publisher.publish(_touch_down_plan(0.6))
    executor.wait_for_output(r'received a plan of 3 nodes', timeout=20)
    handle = runner.send(_up_plan())
    _wait_moving_up(ros_node, gripper.twists, executor)
    response = ros_harness.call_service(ros_node, trigger, Trigger.Request(), process=executor)
    assert response.success, response.message
    outcome = runner.result(handle, timeout=20)
    assert outcome.status == GoalStatus.STATUS_ABORTED
    assert outcome.result.error_code == ExecutePlan.Result.PREEMPTED
    assert outcome.result.error_msg == 'pre-empted by latest plan'
    # The latest plan goes down from where the goal left the pads: the raise plus the 5 cm.
    done = _wait_status(ros_node, statuses, r'^goal node 1 reached$', executor)
    assert done.state == 'SUCCEEDED'
    assert gripper.descent >= 0.05


# ------------------------------------------------------------------------------ gripper_sim faults

def _ground_truth(ros_node: Any) -> _Latest:
    from geometry_msgs.msg import PoseStamped

    truth = _Latest(keep=lambda message: message.pose.position.y)
    ros_node.create_subscription(PoseStamped, '/gripper/ground_truth', truth, 10)
    return truth


#: The simulated time the first gripper_sim reaches before it is stopped [s].
FIRST_SIM_TIME = 4.0


def _wait_sim_time(ros_node: Any, process: Any) -> None:
    """Wait until gripper_sim's /clock passes :data:`FIRST_SIM_TIME`."""
    from rosgraph_msgs.msg import Clock

    clock = _Latest()
    subscription = ros_node.create_subscription(Clock, '/clock', clock, 10)
    ros_harness.spin_until(ros_node,
                           lambda: clock.message and clock.message.clock.sec >= FIRST_SIM_TIME,
                           timeout=30, process=process, what=f'/clock at {FIRST_SIM_TIME} s')
    ros_node.destroy_subscription(subscription)


def _restart_sim(start_node: Any) -> Any:
    """
    Return a new gripper_sim at a quarter of real time.

    Its /clock starts at 0 again and stays below :data:`FIRST_SIM_TIME` for 16 s of wall time, so
    the executor surely sees its clock jump back. The new graph entries can reach the executor
    before the new /clock does; a goal sent in between would fail with SENSORS_RESTARTED on the
    jump, so the tests wait for the jump's report first.
    """
    return start_node('gripper_sim',
                      ros_args=['-p', _pose_args(NEAR_FLOOR), '-p', 'publish_clock:=true',
                                '-p', 'real_time_factor:=0.25'])


def _run_moving_up(start_node: Any, ros_node: Any, sim_env: dict[str, str] | None = None
                   ) -> tuple:
    """
    gripper_sim and an executor running a goal that raises the gripper, seen moving up.

    The executor's wall-clock limit is far beyond the tests: a lost or restarted simulator is
    noticed in the graph, not as silence. ``sim_env`` replaces the simulator's environment.

    Returns:
        The simulator and executor processes, the status and twist recorders, the goal runner and
        the running goal's handle.
    """
    from geometry_msgs.msg import Twist

    sim, executor = _start_sim_and_executor(start_node,
                                            executor_args=('-p', 'wall_sensor_timeout:=30.0'),
                                            sim_env=sim_env)
    statuses = _statuses(ros_node)
    twists = _Latest(keep=lambda message: (message.linear.x, message.linear.y, message.angular.z))
    ros_node.create_subscription(Twist, '/gripper/cmd_vel', twists, 100)
    runner = _GoalRunner(ros_node, (sim, executor))
    _wait_sim_time(ros_node, sim)
    handle = runner.send(_up_plan())
    _wait_moving_up(ros_node, twists, executor)
    return sim, executor, statuses, twists, runner, handle


def _touch_down_succeeds(runner: _GoalRunner) -> None:
    from action_msgs.msg import GoalStatus

    outcome = runner.result(runner.send(_touch_down_plan()), timeout=30)
    assert outcome.status == GoalStatus.STATUS_SUCCEEDED, outcome.result.error_msg
    assert outcome.result.branches_taken[0].startswith('node 0 -> 1 on left_fingertip.tip')


def test_gripper_sim_stopping_fails_the_run_with_sensors_lost_and_a_restart_works_again(
        start_node, ros_node) -> None:
    from action_msgs.msg import GoalStatus
    from rcerrt_msgs.action import ExecutePlan

    sim, executor, statuses, twists, runner, handle = _run_moving_up(start_node, ros_node)
    sim.stop()  # SIGINT: gripper_sim shuts down and leaves the graph
    outcome = runner.result(handle, timeout=15)
    assert outcome.status == GoalStatus.STATUS_ABORTED
    assert outcome.result.error_code == ExecutePlan.Result.SENSORS_LOST, outcome.result.error_msg
    # On a loaded machine the graph may still list the publisher without its node's name (seen once
    # in a fresh-clone run beside other jobs): the message then says so.
    assert re.match(r'/gripper/(left|right)_fingertip/wrench lost its last publisher '
                    r'\((/gripper_sim|a node not discovered yet) left the graph',
                    outcome.result.error_msg), \
        outcome.result.error_msg
    _wait_zero_twist(ros_node, twists, executor)
    failed = _wait_status(ros_node, statuses, '^SENSORS_LOST: ', executor)
    assert failed.state == 'FAILED'
    _wait_status(ros_node, statuses, '^sensors lost: ', executor)

    count = len(statuses.history)
    restarted = _restart_sim(start_node)
    # The node's name follows the graph: '(/gripper_sim)', or '(a node not discovered yet)' that
    # early.
    back = _wait_status(ros_node, statuses,
                        r'^sensors available: /gripper/left_fingertip/wrench \(', executor,
                        since=count, timeout=30)
    assert back.state == 'IDLE'
    _wait_status(ros_node, statuses, r'^the clock jumped back by', executor, since=count)
    runner.process = restarted
    truth = _ground_truth(ros_node)
    _touch_down_succeeds(runner)
    # the new simulator moved down
    assert truth.history and min(truth.history) < NEAR_FLOOR[1] - 0.02


def _short_lease_env(folder: Path) -> dict[str, str]:
    """
    Return the environment of a node whose DDS participant announces a :data:`LEASE` s lease.

    The other participants drop a killed node's publishers when its lease runs out (Fast DDS's
    default: 20 s), so a node the test kills announces a short one.
    """
    profile = folder / 'short_lease.xml'
    profile.write_text(f"""<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="short_lease" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>{LEASE}</sec></leaseDuration>
          <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
""")
    return ros_harness.ros_env(extra={'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile)})


def test_gripper_sim_killed_and_restarted_mid_run_fails_the_run_and_a_new_run_works(
        start_node, ros_node, tmp_path: Path) -> None:
    from action_msgs.msg import GoalStatus
    from rcerrt_msgs.action import ExecutePlan

    sim, executor, _, twists, runner, handle = _run_moving_up(
        start_node, ros_node, sim_env=_short_lease_env(tmp_path))
    # no shutdown: its publishers stay listed until their lease ends
    os.killpg(sim.pid, signal.SIGKILL)
    sim.stop()
    # /clock stopped with it, so the executor's simulated time stands still: no stale-sensor
    # timeout.
    restarted = _restart_sim(start_node)
    outcome = runner.result(handle, timeout=40)
    assert outcome.status == GoalStatus.STATUS_ABORTED
    assert outcome.result.error_code in (ExecutePlan.Result.SENSORS_LOST,
                                         ExecutePlan.Result.SENSORS_RESTARTED), \
        outcome.result.error_msg
    assert re.search(r'lost its last publisher|new publisher on /gripper/|clock jumped back',
                     outcome.result.error_msg)
    _wait_zero_twist(ros_node, twists, executor)
    # The latched status keeps the latest state only: when the killed simulator's lease ends as
    # the new clock arrives, the jump's report is replaced at once, so wait for its log line.
    executor.wait_for_output(r'\[executor\]: the clock jumped back by', timeout=20)
    # The killed simulator's publishers stay listed until their DDS lease runs out, and the new
    # one's can be discovered topic by topic: wait until each wrench topic has just the new one.
    topics = ('/gripper/left_fingertip/wrench', '/gripper/right_fingertip/wrench')
    ros_harness.spin_until(ros_node,
                           lambda: all(len(ros_node.get_publishers_info_by_topic(t)) == 1
                                       for t in topics),
                           timeout=60, process=executor, what='one publisher per wrench topic')
    runner.process = restarted
    # The executor watches the graph on its own; should it see the last change only now, that run
    # fails as a restart, and the next one must work.
    for attempt in range(3):
        outcome = runner.result(runner.send(_touch_down_plan()), timeout=30)
        if outcome.result.error_code not in (ExecutePlan.Result.SENSORS_LOST,
                                             ExecutePlan.Result.SENSORS_RESTARTED):
            break
    assert outcome.status == GoalStatus.STATUS_SUCCEEDED, outcome.result.error_msg
    assert outcome.result.branches_taken[0].startswith('node 0 -> 1 on left_fingertip.tip')


# ----------------------------------------------------------------------------------------- planner

def test_planner_coming_and_going_is_reported_on_the_status(start_node, ros_node) -> None:
    executor = start_node('executor')
    statuses = _statuses(ros_node)
    ros_harness.spin_until(ros_node, lambda: statuses.history, timeout=20, process=executor,
                           what='a status')
    planner = start_node('planner')
    up = _wait_status(ros_node, statuses, r'^planner service /rcerrt/make_plan is available$',
                      executor, timeout=30)
    assert up.state == 'IDLE'
    count = len(statuses.history)
    planner.stop()
    _wait_status(ros_node, statuses, r'^planner service /rcerrt/make_plan went away$', executor,
                 since=count)
