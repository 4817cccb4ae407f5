"""Over DDS: the RViz markers of the executor.

Reuses the plan builder, node start-up and goal runner of ``test_nodes_sim_executor.py``; waits are
bounded polls of a condition, never fixed sleeps.
"""

from __future__ import annotations

from typing import Any

import pytest

import ros_harness
from test_nodes_sim_executor import (LEFT_TIP_ON_FLOOR, NEAR_FLOOR, _GoalRunner, _Latest, _latched, _plan_message,
                                     _start_sim_and_executor)


def _namespaces(array: Any) -> dict[str, list[Any]]:
    grouped: dict[str, list[Any]] = {}
    for marker in array.markers:
        grouped.setdefault(marker.ns, []).append(marker)
    return grouped


def _is_clear(array: Any) -> bool:
    from visualization_msgs.msg import Marker

    return len(array.markers) == 1 and array.markers[0].action == Marker.DELETEALL


def test_executor_draws_the_active_node_during_an_execution_and_clears_it_after(start_node, ros_node) -> None:
    from action_msgs.msg import GoalStatus
    from rcerrt_msgs.msg import PlanAction
    from visualization_msgs.msg import MarkerArray

    sim, executor = _start_sim_and_executor(start_node)
    arrays = _Latest(keep=lambda message: message)
    ros_node.create_subscription(MarkerArray, '/executor/markers', arrays, _latched(depth=20))
    runner = _GoalRunner(ros_node, (sim, executor))
    # Latched: the idle executor's DELETEALL reaches a late subscriber.
    ros_harness.spin_until(ros_node, lambda: arrays.history, timeout=20, process=executor,
                           what='the latched /executor/markers')
    assert all(_is_clear(a) for a in arrays.history)
    seen = len(arrays.history)

    right_tip = ('right_fingertip', 'tip', (0.0, 1.0))
    plan = _plan_message(PlanAction.GUARDED, (0.0, -0.3, 0.0), LEFT_TIP_ON_FLOOR, right_tip)
    outcome = runner.result(runner.send(plan))
    assert outcome.status == GoalStatus.STATUS_SUCCEEDED, outcome.result.error_msg
    ros_harness.spin_until(ros_node, lambda: len(arrays.history) >= seen + 2 and _is_clear(arrays.history[-1]),
                           timeout=10, process=executor, what='the active node drawn, then cleared')
    drawn = [a for a in arrays.history[seen:] if not _is_clear(a)]
    assert len(drawn) == 1  # node 0 until the goal node is reached, then nothing
    by_ns = _namespaces(drawn[0])
    assert {'active_node', 'active_particles', 'active_covariance', 'active_label'} <= set(by_ns)
    assert all(m.header.frame_id == 'world' for m in drawn[0].markers)
    sphere = by_ns['active_node'][0]
    assert (sphere.pose.position.x, sphere.pose.position.y) == pytest.approx(NEAR_FLOOR[:2])
    label = by_ns['active_label'][0].text
    assert label.startswith('node 0 -> 1|2 (guarded)'), label
    assert '1: expects {left_fingertip.tip (0.00, 1.00)}' in label and '2: expects {right_fingertip.tip' in label

