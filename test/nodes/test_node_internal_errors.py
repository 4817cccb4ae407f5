"""
What the planner and executor nodes do with a defect, in this process (no DDS round trip).

An unexpected error must reach the client as ``INTERNAL_ERROR`` with the error named, and must
not take the node down: the planner's next request plans, the executor stops the gripper and
ends the run.
"""

from __future__ import annotations

from typing import Any

import pytest
from rcerrt_msgs.srv import ComputePlan
from rclpy.context import Context
from test_conversions import BRANCHING_PLAN
from test_planner_node import quick_request

Response = ComputePlan.Response


def test_an_error_while_planning_is_an_internal_error_and_the_node_serves_on(
        ros_context: Context, monkeypatch: pytest.MonkeyPatch) -> None:
    from rcerrt_ros.nodes import planner_node

    make_planner = planner_node.make_parallel_planner

    def planner_whose_solve_fails(*args: Any, **kwargs: Any):
        planner = make_planner(*args, **kwargs)

        def solve(termination, progress=None):
            raise RuntimeError('cannot cache function: no locator available')

        planner.solve = solve
        return planner

    node = planner_node.PlannerNode(context=ros_context)
    try:
        monkeypatch.setattr(planner_node, 'make_parallel_planner', planner_whose_solve_fails)
        response = node._on_service(quick_request(), Response())
        assert response.error_code == Response.INTERNAL_ERROR
        assert response.error_msg == ('planning failed: RuntimeError: cannot cache function: '
                                      'no locator available')
        assert not response.plan.nodes
        assert response.planning_time > 0.0

        monkeypatch.undo()
        response = node._on_service(quick_request(), Response())
        assert response.error_code == Response.NONE, response.error_msg
        assert response.plan.nodes
    finally:
        node.destroy_node()


def test_an_error_while_executing_stops_the_gripper_with_internal_error(
        ros_context: Context) -> None:
    from rcerrt_ros.execution.executor import (ExecutionErrorCode, ExecutionState, Twist,
                                               ZERO_TWIST)
    from rcerrt_ros.nodes import executor_node
    from rcerrt_ros.nodes.conversions import plan_to_message
    from rcerrt_ros.planning.plan import Plan

    node = executor_node.ExecutorNode(context=ros_context)
    twists: list[Twist] = []
    node._publish_twist = twists.append
    try:
        message = plan_to_message(Plan.load(BRANCHING_PLAN), node.get_clock().now().to_msg(),
                                  'world')
        run = node._make_run(message, 'test run', None)
        node._begin(run)
        node._on_control()   # starts the run: the first primitive's twist
        assert twists and twists[-1] != ZERO_TWIST

        def update(now, sensed):
            raise RuntimeError('a defect')

        run.executor.update = update
        node._on_control()
        assert run.finished.done()
        assert run.executor.state is ExecutionState.FAILED
        assert run.executor.error_code is ExecutionErrorCode.INTERNAL_ERROR
        assert run.executor.error_msg == 'execution failed: RuntimeError: a defect'
        assert twists[-1] == ZERO_TWIST
        assert node._run is None

        again = node._make_run(message, 'the next run', None)
        node._begin(again)
        node._on_control()
        assert node._run is again and again.executor.state is ExecutionState.EXECUTING
    finally:
        node.destroy_node()
