"""Message conversions of the nodes (rcerrt_ros.nodes.conversions) that need no running node."""

from __future__ import annotations

from dataclasses import replace
import math
from pathlib import Path

from geometry_msgs.msg import Quaternion
import numpy as np
import pytest
from rcerrt_ros.execution.run import execute_in_simulation
from rcerrt_ros.nodes.conversions import array_to_configuration, configuration_values, planar_yaw
from rcerrt_ros.planning.plan import Plan
from rcerrt_ros.planning.scenario import Scenario

#: The stored branching plan of test_executor.py (delta 0.7, 3 branch points), and a true start
#: that takes branches at nodes 4, 12 and 13.
BRANCHING_PLAN = Path(__file__).resolve().parents[2] / 'test' / 'data' / 'plan_grasp_d07_s1.json'
BRANCHING_START = (-0.010217323059579484, -0.5512056376369172, -0.9973379531948137)


@pytest.mark.parametrize('theta',
                         [0.0, 0.3, -0.3, 3.0, -3.0, 2.0 * math.pi - 0.015, -2.0 * math.pi + 0.2,
                          4.0 * math.pi + 1.0, 7.5])
def test_planar_yaw_wraps_a_continuous_angle(theta: float) -> None:
    # As gripper_sim writes its (continuous) angle: z = sin(theta / 2), w = cos(theta / 2).
    yaw = planar_yaw(Quaternion(z=math.sin(theta / 2.0), w=math.cos(theta / 2.0)))
    assert -math.pi <= yaw <= math.pi
    assert math.cos(yaw) == pytest.approx(math.cos(theta), abs=1e-12)
    assert math.sin(yaw) == pytest.approx(math.sin(theta), abs=1e-12)


def test_planar_yaw_of_a_turned_pose_near_zero_is_near_zero() -> None:
    # 6.268 rad (a turn off -0.015) was read back as 6.268 by 2 atan2(z, w) and missed the goal's
    # angle.
    theta = 6.268
    quaternion = Quaternion(z=math.sin(theta / 2.0), w=math.cos(theta / 2.0))
    assert planar_yaw(quaternion) == pytest.approx(theta - 2.0 * math.pi, abs=1e-12)


def test_configuration_round_trip() -> None:
    values = np.array([0.25, -1.5, 2.75])
    assert configuration_values(array_to_configuration(values)) == pytest.approx(list(values))


def test_the_demo_records_the_in_process_trace_from_the_executor_messages(
        scenario: Scenario) -> None:
    # The demo sees the executor's log only as /executor/status messages; from their event fields
    # (no text) the one trace recorder must recover what the in-process trace records directly.
    from rcerrt_ros.execution.log import ExecutorEvent, TraceRecorder
    from rcerrt_ros.nodes.conversions import record_status, status_to_message

    plan = Plan.load(BRANCHING_PLAN)
    result = execute_in_simulation(plan, scenario, np.array(BRANCHING_START), seed=0)
    recorder = TraceRecorder()
    for entry in result.trace.executor_log:
        event = ExecutorEvent.from_dict(entry)
        assert ExecutorEvent.from_dict(event.to_dict()) == event
        message = status_to_message('EXECUTING', event.node, event.message, event, entry['plan'])
        message.header.stamp.sec = int(event.time)
        message.header.stamp.nanosec = int(round((event.time - int(event.time)) * 1e9))
        pose = next(a['pose'] for a in result.trace.actions + result.trace.branch_decisions
                    if a['t'] == event.time) if event.kind in ('action', 'branch') else None
        record_status(recorder, message, pose)
    assert len(recorder.actions) == len(result.trace.actions) > 3
    assert recorder.branch_decisions and len(recorder.branch_decisions) == len(
        result.trace.branch_decisions)
    for read, recorded in zip(recorder.actions + recorder.branch_decisions,
                              result.trace.actions + result.trace.branch_decisions):
        assert read['t'] == pytest.approx(recorded['t'], abs=1e-9)
        assert dict(read, t=0.0) == dict(recorded, t=0.0)


def test_a_plan_message_keeps_every_node_and_its_pressed_travel() -> None:
    from rcerrt_ros.nodes.conversions import plan_from_message, plan_to_message
    stored = Plan.load(BRANCHING_PLAN)
    plan = stored.with_pressed_travel({node.id: 0.01 * node.id for node in stored.nodes[2:]})
    again = plan_from_message(plan_to_message(plan))
    assert [n.to_dict() for n in again.nodes] == [n.to_dict() for n in plan.nodes]
    assert math.isnan(again.nodes[1].pressed_travel)
    assert again.nodes[5].pressed_travel == pytest.approx(0.05)


def test_a_plan_message_keeps_when_the_first_plan_was_found() -> None:
    from rcerrt_ros.nodes.conversions import plan_from_message, plan_to_message
    stored = Plan.load(BRANCHING_PLAN)
    # A plan saved without the figures: not known.
    assert 'first_solution_time' not in stored.statistics
    again = plan_from_message(plan_to_message(stored))
    assert math.isnan(again.statistics['first_solution_time'])
    assert again.statistics['first_solution_iterations'] == 0
    plan = replace(stored, statistics={**stored.statistics, 'first_solution_time': 12.5,
                                       'first_solution_iterations': 321})
    again = plan_from_message(plan_to_message(plan))
    assert again.statistics['first_solution_time'] == 12.5
    assert again.statistics['first_solution_iterations'] == 321
    assert again.statistics['planning_time'] == stored.statistics['planning_time']
