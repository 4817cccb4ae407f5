"""
Over DDS: RcerrtCommander against the real planner, executor and gripper_sim nodes.

Every node runs as a subprocess under the harness (own domain, localhost discovery, reaped at
teardown); the commander's waits are bounded spins of its own node, never fixed sleeps.
"""

from __future__ import annotations

import time
from typing import Any

import pytest
from test_nodes_sim_executor import _plan_message, _start_sim_and_executor, LEFT_TIP_ON_FLOOR
from test_planner_node import long_goal, quick_request


def _ready_executor(start_node: Any, commander: Any) -> tuple[Any, Any]:
    """
    gripper_sim and the executor, the executor receiving both pads' wrenches.

    The commander ready.
    """
    sim, executor = _start_sim_and_executor(start_node)
    for pad in ('left_fingertip', 'right_fingertip'):
        executor.wait_for_output(rf'receiving wrenches on /gripper/{pad}/wrench', timeout=30.0)

    def alive() -> None:
        sim.check_running()
        executor.check_running()

    commander.check = alive
    commander.wait_until_ready(30.0, planner=False)
    return sim, executor


def test_commander_executes_a_plan_with_feedback_and_reports_a_failed_one(start_node,
                                                                          commander) -> None:
    from action_msgs.msg import GoalStatus
    from rcerrt_msgs.action import ExecutePlan
    from rcerrt_msgs.msg import PlanAction, ReactivePlan
    from rcerrt_ros.commander import TaskResult

    _ready_executor(start_node, commander)
    empty = commander.execute_plan(ReactivePlan())
    assert empty.accepted
    assert commander.wait_for_task(empty, 30.0) is TaskResult.FAILED
    assert empty.status == GoalStatus.STATUS_ABORTED
    assert (empty.result.error_code == ExecutePlan.Result.INVALID_PLAN
            and 'no nodes' in empty.result.error_msg)

    seen: list[Any] = []
    task = commander.execute_plan(_plan_message(PlanAction.GUARDED, (0.0, -0.3, 0.0),
                                                LEFT_TIP_ON_FLOOR),
                                  feedback_callback=seen.append)
    assert commander.get_result() is TaskResult.UNKNOWN  # the latest task, still running
    deadline = time.monotonic() + 30.0
    while not commander.is_task_complete():
        assert time.monotonic() < deadline, 'the guarded move did not end within 30 s'
    assert commander.get_result(task) is TaskResult.SUCCEEDED, task.result.error_msg
    assert task.status == GoalStatus.STATUS_SUCCEEDED
    assert task.result.success and list(task.result.visited_nodes) == [0, 1]
    assert seen and seen == task.feedback and commander.get_feedback() is seen[-1]
    assert seen[-1].current_node in (0, 1)
    assert task.result_requests == 1


def test_commander_cancels_an_execution_and_a_second_cancel_is_refused(start_node,
                                                                       commander) -> None:
    from rcerrt_msgs.action import ExecutePlan
    from rcerrt_msgs.msg import PlanAction
    from rcerrt_ros.commander import TaskResult

    _ready_executor(start_node, commander)
    # 5 s up
    task = commander.execute_plan(_plan_message(PlanAction.CONNECT, (0.0, 0.5, 0.0), None))
    commander.spin_until(lambda: task.feedback, 20.0, 'feedback of the running goal')
    assert commander.cancel_task(task)
    assert commander.wait_for_task(task, 20.0) is TaskResult.CANCELED
    assert task.result.error_code == ExecutePlan.Result.CANCELED
    assert task.result.error_msg == 'canceled by the client'
    assert not commander.cancel_task(task)  # the goal has ended: the executor refuses


def test_commander_asks_again_for_a_result_whose_response_went_missing(start_node,
                                                                       commander) -> None:
    from rcerrt_msgs.msg import PlanAction
    from rcerrt_ros.commander import TaskResult

    _ready_executor(start_node, commander)
    commander.attempt_timeout = 1.0
    task = commander.execute_plan(_plan_message(PlanAction.GUARDED, (0.0, -0.3, 0.0),
                                                LEFT_TIP_ON_FLOOR))
    # The client forgets its pending result request, as it never hears of one whose response was
    # dropped: the status topic's terminal state must make the commander ask again.
    task._result_future.cancel()
    assert commander.wait_for_task(task, 40.0) is TaskResult.SUCCEEDED
    assert task.result is not None and task.result.success
    assert task.result_requests == 2


def test_commander_plans_refuses_a_bad_request_and_cancels_planning(start_node, commander) -> None:
    from rcerrt_msgs.srv import ComputePlan
    from rcerrt_ros.commander import TaskResult

    planner = start_node('planner')
    commander.check = planner.check_running
    commander.wait_until_ready(30.0, executor=False)

    bad = commander.compute_plan(planner='nope')
    assert commander.wait_for_task(bad, 30.0) is TaskResult.FAILED
    assert bad.result.error_code == ComputePlan.Response.UNKNOWN_PLANNER, bad.result.error_msg

    quick = quick_request()
    planning = commander.compute_plan(start=quick.start, options=quick.options)
    assert commander.wait_for_task(planning,
                                   90.0) is TaskResult.SUCCEEDED, planning.result.error_msg
    assert planning.result.plan.nodes and planning.result.error_code == ComputePlan.Response.NONE

    goal = long_goal(time_budget=120.0)
    running = commander.compute_plan(options=goal.options)
    commander.spin_until(lambda: running.feedback, 30.0, 'planning feedback')
    assert running.feedback[-1].iterations >= 0
    assert commander.cancel_task(running)
    assert commander.wait_for_task(running, 30.0) is TaskResult.CANCELED
    assert running.result.error_code == ComputePlan.Response.CANCELED


def test_commander_names_the_missing_server_and_needs_a_task(ros_context) -> None:
    from rcerrt_ros.commander import RcerrtCommander
    from rcerrt_ros.exceptions import CommanderError

    # Actions no node serves: a planner the previous test stopped can stay in this process's
    # view of the graph for a moment after it exited.
    commander = RcerrtCommander('rcerrt_test_missing_servers', context=ros_context,
                                planner_action='/rcerrt_test_missing/compute_plan',
                                executor_action='/rcerrt_test_missing/execute_plan')
    try:
        with pytest.raises(CommanderError, match=r'action server '
                           r'/rcerrt_test_missing/compute_plan is not available'):
            commander.wait_until_ready(0.5)
        with pytest.raises(CommanderError, match=r'action server '
                           r'/rcerrt_test_missing/execute_plan is not available'):
            commander.wait_until_ready(0.5, planner=False)
        with pytest.raises(CommanderError, match='no task was sent yet'):
            commander.get_result()
    finally:
        commander.destroy_node()


def test_commander_sets_the_simulator_s_real_time_factor_and_names_a_refusal(
        start_node, commander) -> None:
    from rcerrt_ros.exceptions import CommanderError
    from rosgraph_msgs.msg import Clock

    with pytest.raises(CommanderError, match=r'/gripper_sim/set_parameters did not appear'):
        commander.set_real_time_factor(2.0, timeout=0.5)
    sim = start_node('gripper_sim', ros_args=['-p', 'publish_clock:=true'])
    commander.check = sim.check_running
    commander.set_real_time_factor(8.0)
    # At 8 x the simulated clock gains seconds over a wall-clock second.
    clocks: list[float] = []

    def on_clock(message: Clock) -> None:
        clocks.append(time.monotonic() - message.clock.sec - message.clock.nanosec * 1e-9)

    commander.create_subscription(Clock, '/clock', on_clock, 10)
    commander.spin_until(lambda: len(clocks) > 1 and clocks[0] - clocks[-1] > 3.0, 10.0,
                         'the simulated clock running ahead of the wall clock')
    with pytest.raises(CommanderError, match=r'refused real_time_factor 100.*real_time_factor'):
        commander.set_real_time_factor(100.0)
