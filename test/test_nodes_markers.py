"""Over DDS: the RViz markers of gripper_sim and the executor.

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


def test_gripper_sim_draws_the_gripper_in_world_and_colours_a_pressed_pad(start_node, ros_node) -> None:
    from geometry_msgs.msg import Twist
    from visualization_msgs.msg import Marker, MarkerArray

    sim = start_node('gripper_sim', ros_args=['-p', 'start_pose:=[' + ', '.join(map(str, NEAR_FLOOR)) + ']'])
    arrays = _Latest()
    ros_node.create_subscription(MarkerArray, '/gripper/markers', arrays, 10)
    publisher = ros_node.create_publisher(Twist, '/gripper/cmd_vel', 10)
    first = ros_harness.spin_until(ros_node, lambda: arrays.message, timeout=20, process=sim,
                                   what='/gripper/markers')
    by_ns = _namespaces(first)
    assert len(by_ns['gripper']) == 5 and len(by_ns['gripper_pads']) == 2  # palm, 2 fingers, 2 pads
    assert all(m.header.frame_id == 'world' and m.action == Marker.ADD for m in first.markers)
    unloaded = [(m.color.r, m.color.g, m.color.b) for m in by_ns['gripper_pads']]
    assert unloaded[0] == unloaded[1]  # free in the air: both pads neutral
    palm = by_ns['gripper'][0].points[:-1]
    assert sum(p.y for p in palm) / len(palm) == pytest.approx(NEAR_FLOOR[1], abs=1e-6)

    ros_harness.spin_until(ros_node, lambda: publisher.get_subscription_count() > 0, timeout=20, process=sim,
                           what='gripper_sim subscribed to /gripper/cmd_vel')
    down = Twist()
    down.linear.y = -0.1  # the left pad is 5 cm above the floor

    def left_pad_pressed() -> bool:
        publisher.publish(down)
        left = _namespaces(arrays.message)['gripper_pads'][0]
        return (left.color.r, left.color.g, left.color.b) != pytest.approx(unloaded[0], abs=0.05)

    ros_harness.spin_until(ros_node, left_pad_pressed, timeout=20, process=sim, what='the left pad coloured')
    publisher.publish(Twist())
    pressed = _namespaces(arrays.message)
    assert sum(p.y for p in pressed['gripper'][0].points[:-1]) / 4 < NEAR_FLOOR[1] - 0.04  # it moved down
