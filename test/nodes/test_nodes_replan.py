"""
Over DDS: the executor replans through the planner's service when a sensed event matches no branch.

Hand-made plans from ``NEAR_FLOOR``: a connect up and to the right that expects the left tip on
the floor (it senses nothing), and a guarded move down that expects the right pad (the left pad,
2.3 cm lower, lands first). Without replanning both end with ``NO_MATCHING_BRANCH``. Sim time
(gripper_sim publishes /clock), a fixed start and fixed replanning seeds keep it deterministic up
to DDS timing. The rescue uses the connect: its belief (free space, where the connect ends) and
the planner's answer do not depend on DDS timing. After the guarded move the gripper has pressed
on for the detection latency, which over DDS at 3x real time is 2 to 3 cm beyond where the
planner's model stops (the belief's place), and the replanned plan may need further replans.

The rescue runs on the frictionless ``model`` physics. Its replanned connect slides the right
fingertip over the object's top, as the planner's frictionless model lets a connect do; under
friction the pad may stick there or turn the gripper, depending on when the commands arrive, so
whether that run reaches the goal would depend on DDS timing. How plans fare under friction is
measured by the benchmarks, not here.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path
from rcerrt_ros.testing import ros_harness
from test_nodes_sim_executor import (_GoalRunner, _latched, _Latest, _plan_message, _pose_args,
                                     NEAR_FLOOR)

GOAL = load_scenario(resolve_scenario_path('grasp')).goal
RIGHT_TIP_ON_FLOOR = ('right_fingertip', 'tip', (0.0, 1.0))
LEFT_TIP_ON_FLOOR = ('left_fingertip', 'tip', (0.0, 1.0))
GUARDED_DOWN = (0.0, -0.3, 0.0)
UP_RIGHT = (0.3, 0.5, 0.0)
#: The rescue's replan budget in iterations, sent with its 20 s (whichever ends first).
REPLAN_ITERATIONS = 3000


@pytest.fixture
def ros_node(commander: Any) -> Any:
    """Return the commander as the test's node: its subscriptions run while it waits for a goal."""
    return commander


def _wrong_branch_plan() -> Any:
    """Return a guarded move down expecting the right pad (the left one lands first)."""
    from rcerrt_msgs.msg import PlanAction
    return _plan_message(PlanAction.GUARDED, GUARDED_DOWN, RIGHT_TIP_ON_FLOOR)


def _unexpected_free_plan() -> Any:
    """Return a connect into free space expecting the left pad on the floor (nothing is sensed)."""
    from rcerrt_msgs.msg import PlanAction
    return _plan_message(PlanAction.CONNECT, UP_RIGHT, LEFT_TIP_ON_FLOOR)


def _tilted_root_plan() -> Any:
    """
    Return the guarded move down expecting the right pad, from a root turned by -0.06 rad.

    At the root's orientation the right pad is the lower one, so the root's particle does not
    explain the left pad landing first: the replanning belief is a guess around it.
    """
    from rcerrt_msgs.msg import PlanAction
    root = (NEAR_FLOOR[0], NEAR_FLOOR[1], NEAR_FLOOR[2] - 0.06)
    return _plan_message(PlanAction.GUARDED, GUARDED_DOWN, RIGHT_TIP_ON_FLOOR, start=root)


def _send(runner: _GoalRunner, plan: Any, replan: bool) -> Any:
    """Send an ExecutePlan goal with ``replan_on_unexpected`` and return its accepted task."""
    return runner.send(plan, replan=replan)


def _start(start_node, executor_args: tuple[str, ...] = (),
           physics: str = 'realistic') -> tuple[Any, Any]:
    sim = start_node('gripper_sim',
                     ros_args=['-p', _pose_args(NEAR_FLOOR), '-p', 'publish_clock:=true',
                               '-p', 'real_time_factor:=3.0', '-p', 'lockstep:=true',
                               '-p', f'physics:={physics}'])
    # The wall-clock stale-sensor check is tested elsewhere; the planner's CPU use may stall the
    # simulator.
    executor = start_node('executor',
                          ros_args=['-p', 'use_sim_time:=true', '-p', 'wall_sensor_timeout:=15.0',
                                    *executor_args])
    return sim, executor


def test_executor_replans_through_the_planner_and_reaches_the_goal(start_node, ros_node) -> None:
    from action_msgs.msg import GoalStatus
    from geometry_msgs.msg import PoseStamped
    from rcerrt_msgs.msg import ExecutorStatus
    from rcerrt_msgs.srv import ComputePlan

    sim, executor = _start(start_node, ('-p', f'replan_max_iterations:={REPLAN_ITERATIONS}'),
                           physics='model')
    planner = start_node('planner')
    statuses = _Latest(keep=lambda message: message)
    ros_node.create_subscription(ExecutorStatus, '/executor/status', statuses, _latched(depth=200))
    poses = _Latest()
    ros_node.create_subscription(PoseStamped, '/gripper/ground_truth', poses, 10)
    ros_harness.wait_for_service(ros_node,
                                 ros_node.create_client(ComputePlan, '/rcerrt/make_plan'),
                                 timeout=60,
                                 process=planner)
    runner = _GoalRunner(ros_node, (sim, executor))

    outcome = runner.result(_send(runner, _unexpected_free_plan(), replan=True), timeout=300.0)
    assert outcome.status == GoalStatus.STATUS_SUCCEEDED, outcome.result.error_msg
    assert outcome.result.success and outcome.result.error_code == 0
    visited = list(outcome.result.visited_nodes)
    # the old root, then the new plan's nodes
    assert visited[:2] == [0, 0] and len(visited) >= 3, visited
    assert any(f.status.startswith('replanning after node 0 (connect') for f in runner.feedback)
    # The status topic keeps only its latest message (depth 1), and the planner answers this
    # request within a fraction of a second: a burst of entries may reach a subscriber as its last
    # one only.
    ros_harness.spin_until(ros_node,
                           lambda: statuses.history and statuses.history[-1].state == 'SUCCEEDED',
                           timeout=10, process=executor, what='status SUCCEEDED')
    # A terminal state is terminal: the unmatched event before the replan is REPLANNING, not
    # FAILED.
    states = [status.state for status in statuses.history]
    assert [s for s in states if s in ('SUCCEEDED', 'FAILED', 'CANCELED')] == ['SUCCEEDED'], states
    replanning = [status for status in statuses.history
                  if status.state == ExecutorStatus.REPLANNING]
    assert any(s.message.startswith('NO_MATCHING_BRANCH') for s in replanning), states
    assert any(s.message.startswith('replanning after node 0') for s in replanning), states
    # The entries say which plan they belong to: the first, then the replanned one (the entries
    # in a burst right after the new plan came may be lost to the depth-1 history: not checked).
    kinds = [(s.event_kind, s.plan_index) for s in statuses.history if s.event_kind]
    assert ('replan', 0) in kinds and kinds[-1] == ('succeeded', 1), kinds
    log = executor.output()
    assert 'replanning after node 0 (connect, ' in log
    assert 'm): sensed {no contact} from 30 particles in contact free' in log
    assert ('replanning: asked /rcerrt/make_plan' in log
            and 'replanned after node 0 (connect' in log)
    budget = f'20 s or {REPLAN_ITERATIONS} iterations'
    assert f'(budget {budget}, seed ' in log
    # The iteration budget reached the planner with the request.
    assert f'(budget {budget}, seed ' in planner.output()
    ros_harness.spin_until(ros_node, lambda: poses.message is not None, timeout=10, process=sim,
                           what='a pose')
    pose = poses.message.pose
    # The simulator's angle is continuous (6.268 rad, a turn off -0.015, was seen here): wrap it.
    from rcerrt_ros.nodes.conversions import planar_yaw
    final = np.array([pose.position.x, pose.position.y, planar_yaw(pose.orientation)])
    slack = np.array([0.03, 0.03, 0.05])
    assert np.all(final >= GOAL.lower - slack) and np.all(final <= GOAL.upper + slack), final


def test_entry_states_publish_one_terminal_state_at_the_end() -> None:
    from rcerrt_ros.execution.executor import ExecutionState as S
    from rcerrt_ros.execution.log import entry_states

    replan = ['action', 'failed', 'replan']
    assert entry_states(replan, run_ended=False) == [S.EXECUTING, S.REPLANNING, S.REPLANNING]
    assert entry_states(['replanned', 'action', 'succeeded'], run_ended=True) == [
        S.EXECUTING, S.EXECUTING, S.SUCCEEDED]
    assert entry_states([*replan, 'failed'], run_ended=True) == [S.EXECUTING, S.REPLANNING,
                                                                 S.REPLANNING, S.FAILED]
    assert entry_states(['failed'], run_ended=True) == [S.FAILED]
    assert entry_states(['canceled'], run_ended=True) == [S.CANCELED]


def test_executor_reports_replan_failed_when_the_planner_is_absent(start_node, ros_node) -> None:
    from action_msgs.msg import GoalStatus
    from geometry_msgs.msg import Twist
    from rcerrt_msgs.action import ExecutePlan

    sim, executor = _start(start_node, executor_args=('-p', 'replan_timeout:=1.0'))
    twists = _Latest()
    ros_node.create_subscription(Twist, '/gripper/cmd_vel', twists, 10)
    runner = _GoalRunner(ros_node, (sim, executor))

    failed = runner.result(_send(runner, _wrong_branch_plan(), replan=True), timeout=60.0)
    assert failed.status == GoalStatus.STATUS_ABORTED
    assert failed.result.error_code == ExecutePlan.Result.REPLAN_FAILED, failed.result.error_msg
    assert 'the planner service /rcerrt/make_plan is not available' in failed.result.error_msg
    assert ('replan_timeout 1' in failed.result.error_msg
            and 'left_fingertip.tip' in failed.result.error_msg)
    ros_harness.spin_until(ros_node, lambda: twists.message is not None, timeout=10,
                           process=executor,
                           what='a twist')
    last = twists.message
    assert (last.linear.x, last.linear.y, last.angular.z) == (0.0, 0.0, 0.0)

    # Without replan_on_unexpected the same mismatch ends the goal (the gripper now rests on the
    # floor, so the left pad may be sensed already at the start, which no action explains: no
    # replan either way).
    plain = runner.result(runner.send(_wrong_branch_plan()))
    assert plain.status == GoalStatus.STATUS_ABORTED
    assert plain.result.error_code == ExecutePlan.Result.NO_MATCHING_BRANCH
    assert 'left_fingertip.tip' in plain.result.error_msg


def test_executor_refuses_a_guessed_belief_beyond_max_fallbacks(start_node, ros_node) -> None:
    from action_msgs.msg import GoalStatus
    from rcerrt_msgs.action import ExecutePlan

    # No planner runs: a replan that were asked for would fail as "not available" instead.
    sim, executor = _start(start_node, executor_args=('-p', 'max_fallbacks:=0',
                                                      '-p', 'replan_timeout:=1.0'))
    runner = _GoalRunner(ros_node, (sim, executor))

    failed = runner.result(_send(runner, _tilted_root_plan(), replan=True), timeout=60.0)
    assert failed.status == GoalStatus.STATUS_ABORTED
    assert failed.result.error_code == ExecutePlan.Result.REPLAN_FAILED, failed.result.error_msg
    assert ('no replan may start from a guessed belief (max_fallbacks 0), so the gripper is lost'
            in failed.result.error_msg), failed.result.error_msg
    assert 'left_fingertip.tip' in failed.result.error_msg
