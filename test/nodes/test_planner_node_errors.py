"""
The planner node's answer to a defect in planning, in this process (no DDS round trip).

An unexpected error while planning must reach the client as ``INTERNAL_ERROR`` with the error
named, and must not keep the planning lock: the next request plans.
"""

from __future__ import annotations

from typing import Any

import pytest
from rcerrt_msgs.msg import Belief, Configuration2D
from rcerrt_msgs.srv import ComputePlan
from rclpy.context import Context

Response = ComputePlan.Response


def _small_request() -> ComputePlan.Request:
    """Return a request that plans within seconds: almost no uncertainty, 20 particles."""
    request = ComputePlan.Request()
    request.start = Belief(mean=Configuration2D(x=0.0, y=-0.55, theta=0.0),
                           std=Configuration2D(x=0.01, y=0.01, theta=0.01), particle_count=20)
    request.options.time_budget = 60.0
    return request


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
        response = node._on_service(_small_request(), Response())
        assert response.error_code == Response.INTERNAL_ERROR
        assert response.error_msg == ('planning failed: RuntimeError: cannot cache function: '
                                      'no locator available')
        assert not response.plan.nodes
        assert response.planning_time > 0.0

        monkeypatch.undo()
        response = node._on_service(_small_request(), Response())
        assert response.error_code == Response.NONE, response.error_msg
        assert response.plan.nodes
    finally:
        node.destroy_node()
