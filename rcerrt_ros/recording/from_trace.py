"""
The topics of an in-process execution, rebuilt from its trace.

As the nodes would have published them.

:func:`~rcerrt_ros.execution.run.execute_in_simulation` runs without ROS; its
:class:`~rcerrt_ros.execution.trace.ExecutionTrace` holds what the nodes publish in a run over DDS.
:func:`trace_messages` turns it into the same message types on the same topics (see
:func:`~rcerrt_ros.recording.topics.recorded_topics`), stamped and logged at the trace's simulated
time (0 at the start), so that an in-process run opens in Foxglove like a recorded one:

* ``/rcerrt/plan`` and ``/rcerrt/markers``: the plan, at the start;
* ``/clock``, ``/gripper/ground_truth``: every pose sample; ``/gripper/markers`` at
  ``marker_rate``;
* ``/gripper/<sensor>/wrench``: the trace's wrench samples (true wrenches, sensor frame);
* ``/gripper/cmd_vel``: every change of the executor's command;
* ``/executor/contact_events``: every detector event;
* ``/executor/status``: every entry of the executor's log (contact entries are on the events
  topic instead, as the executor node does), with the state the node publishes;
* ``/executor/markers``: the active node at every action of the original plan.
"""

from __future__ import annotations

from collections.abc import Iterator
import math
import os
from typing import Any

from rcerrt_ros.execution.log import entry_states, ExecutorEvent
from rcerrt_ros.execution.trace import ExecutionTrace
from rcerrt_ros.planning.forward_model import ActionType
from rcerrt_ros.planning.plan import Plan
from rcerrt_ros.planning.scenario import Scenario, WORLD_FRAME
from rcerrt_ros.recording.topics import recorded_topics
from rcerrt_ros.recording.writer import McapRecorder


def _stamp(seconds: float) -> Any:
    from builtin_interfaces.msg import Time

    nanoseconds = max(0, int(round(seconds * 1e9)))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def _pose_messages(trace: ExecutionTrace, scenario: Scenario, marker_rate: float,
                   full_scale: float) -> Iterator[tuple[float, str, Any]]:
    from geometry_msgs.msg import PoseStamped
    from rcerrt_ros.nodes.markers import gripper_markers
    from rosgraph_msgs.msg import Clock

    forces = {name: {round(row[0], 9): math.hypot(row[1], row[2]) for row in rows}
              for name, rows in trace.wrenches.items()}
    next_marker = 0.0
    for t, x, y, theta in trace.poses:
        stamp = _stamp(t)
        yield t, '/clock', Clock(clock=stamp)
        pose = PoseStamped()
        pose.header.stamp, pose.header.frame_id = stamp, WORLD_FRAME
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.orientation.z, pose.pose.orientation.w = math.sin(theta / 2.0), math.cos(theta
                                                                                           / 2.0)
        yield t, '/gripper/ground_truth', pose
        if marker_rate > 0.0 and t >= next_marker - 1e-9:
            next_marker = t + 1.0 / marker_rate
            pad_forces = {name: values.get(round(t, 9), 0.0) for name, values in forces.items()}
            yield t, '/gripper/markers', gripper_markers(scenario, (x, y, theta), pad_forces,
                                                         full_scale,
                                                         WORLD_FRAME, stamp)


def _wrench_messages(trace: ExecutionTrace) -> Iterator[tuple[float, str, Any]]:
    from geometry_msgs.msg import WrenchStamped

    for name, rows in trace.wrenches.items():
        for t, fx, fy, tz in rows:
            message = WrenchStamped()
            message.header.stamp, message.header.frame_id = _stamp(t), name
            message.wrench.force.x, message.wrench.force.y, message.wrench.torque.z = fx, fy, tz
            yield t, f'/gripper/{name}/wrench', message


def _executor_messages(trace: ExecutionTrace, plan: Plan) -> Iterator[tuple[float, str, Any]]:
    from geometry_msgs.msg import Twist, Vector3
    from rcerrt_msgs.msg import ContactEvent
    from rcerrt_ros.nodes.conversions import status_to_message
    from rcerrt_ros.nodes.markers import active_node_markers

    for t, vx, vy, omega in trace.twists:
        yield t, '/gripper/cmd_vel', Twist(linear=Vector3(x=vx, y=vy), angular=Vector3(z=omega))
    for event in trace.contact_events:
        message = ContactEvent(sensor=event['sensor'], side=event['side'],
                               force=float(event['force']),
                               in_contact=bool(event['in_contact']),
                               normal=Vector3(x=float(event['normal'][0]),
                                              y=float(event['normal'][1])))
        message.header.stamp, message.header.frame_id = _stamp(event['t']), event['sensor']
        yield event['t'], '/executor/contact_events', message
    entries = [(ExecutorEvent.from_dict(entry), int(entry.get('plan', 0)))
               for entry in trace.executor_log]
    entries = [(event, plan_index) for event, plan_index in entries if not event.kind.quiet]
    states = entry_states([event.kind for event, _plan in entries], run_ended=True)
    for (event, plan_index), state in zip(entries, states):
        message = status_to_message(state, event.node, event.message, event, plan_index)
        message.header.stamp, message.header.frame_id = _stamp(event.time), WORLD_FRAME
        yield event.time, '/executor/status', message
    for action in trace.actions:
        if action.get('plan', 0) == 0:
            yield action['t'], '/executor/markers', active_node_markers(
                plan, int(action['node']), [int(t) for t in action['targets']],
                ActionType[action['type'].upper()],
                WORLD_FRAME, _stamp(action['t']))


def trace_messages(trace: ExecutionTrace, plan: Plan, scenario: Scenario,
                   marker_rate: float = 10.0,
                   full_scale: float = 10.0) -> list[tuple[float, str, Any]]:
    """
    Return the messages of an in-process execution, in time order (see the module docstring).

    Args:
        trace: The execution's trace.
        plan: The plan it executed (first).
        scenario: Its scenario (the gripper outline and the world markers).
        marker_rate: [Hz, simulated] of ``/gripper/markers``; 0 = none.
        full_scale: [N] pad force drawn red in the gripper markers.

    Returns:
        ``(t, topic, message)`` with ``t`` in simulated seconds, sorted by ``t`` (stable).
    """
    from rcerrt_ros.nodes.conversions import plan_to_message
    from rcerrt_ros.nodes.markers import marker_array

    start = _stamp(0.0)
    messages = [(0.0, '/rcerrt/plan', plan_to_message(plan, start, WORLD_FRAME)),
                (0.0, '/rcerrt/markers', marker_array(scenario, plan, None, WORLD_FRAME, start))]
    messages += _pose_messages(trace, scenario, marker_rate, full_scale)
    messages += _wrench_messages(trace)
    messages += _executor_messages(trace, plan)
    return sorted(messages, key=lambda item: item[0])


def record_trace(trace: ExecutionTrace, plan: Plan, scenario: Scenario,
                 path: str | os.PathLike) -> dict[str, int]:
    """
    Write the messages of an in-process execution to an MCAP file (see :func:`trace_messages`).

    Returns:
        Messages written per topic.
    """
    from rclpy.serialization import serialize_message

    topics = {topic.name: topic
              for topic in recorded_topics([s.name for s in scenario.gripper.sensors])}
    with McapRecorder(path) as recorder:
        for t, topic, message in trace_messages(trace, plan, scenario):
            recorder.register(topic, topics[topic].type_name, topics[topic].metadata())
            nanoseconds = max(0, int(round(t * 1e9)))
            recorder.write(topic, serialize_message(message), nanoseconds)
        return dict(recorder.counts)
