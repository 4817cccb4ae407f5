"""
Conversions between rcerrt_msgs messages and the ROS-free core.

A ComputePlan request (service request or action goal) becomes a
:class:`~rcerrt_ros.planning.request.PlanningRequest` field by field, with nothing checked here:
:func:`~rcerrt_ros.planning.request.resolve_request` checks it and names the offending field.
"""

from __future__ import annotations

import math
from typing import Any

from geometry_msgs.msg import Vector3
import numpy as np
from rcerrt_msgs.msg import (Configuration2D, ContactPair, ContactSignature, ExecutorStatus,
                             PlanAction, PlanNode as PlanNodeMsg, PlanStatistics, ReactivePlan,
                             SensedContact as SensedContactMsg)
from rcerrt_ros.execution.log import (ActionStarted, BranchChosen, EventKind, ExecutorEvent,
                                      MarginAccepted, SignatureRead, TraceRecorder)
from rcerrt_ros.planning.forward_model import Action, ActionType
from rcerrt_ros.planning.plan import ContactPairInfo, Plan, PlanNode, SensedContact, Signature
from rcerrt_ros.planning.request import BeliefFields, GoalFields, OptionFields, PlanningRequest
from rcerrt_ros.planning.scenario import WORLD_FRAME


def planar_yaw(orientation) -> float:
    """
    Yaw of a quaternion about z (geometry_msgs/Quaternion) in (-pi, pi].

    gripper_sim's angle is continuous (it may have turned by a full turn); ``2 atan2(z, w)`` alone
    lies in (-2 pi, 2 pi], so a pose one turn off the goal's angle would miss it.
    """
    return math.remainder(2.0 * math.atan2(orientation.z, orientation.w), 2.0 * math.pi)


def configuration_values(message: Configuration2D) -> list[float]:
    """``Configuration2D`` to ``[x, y, theta]``."""
    return [message.x, message.y, message.theta]


def array_to_configuration(values: np.ndarray) -> Configuration2D:
    """``(3,)`` to ``Configuration2D``."""
    return Configuration2D(x=float(values[0]), y=float(values[1]), theta=float(values[2]))


def _vector(values) -> Vector3:
    return Vector3(x=float(values[0]), y=float(values[1]), z=0.0)


def request_from_message(request) -> PlanningRequest:
    """Return a ``ComputePlan`` service request or action goal in plain values (unchecked)."""
    start, goal, options = request.start, request.goal, request.options
    particles = np.array([configuration_values(p) for p in start.particles],
                         dtype=float).reshape(-1, 3)
    return PlanningRequest(
        scenario=request.scenario,
        start=BeliefFields(np.array(configuration_values(start.mean)),
                           np.array(configuration_values(start.std)),
                           np.array(start.covariance, dtype=float), int(start.particle_count),
                           particles),
        goal=GoalFields(np.array(configuration_values(goal.min)),
                        np.array(configuration_values(goal.max)),
                        float(goal.fraction)),
        options=OptionFields(options.planner, float(options.time_budget), int(options.seed),
                             float(options.gamma),
                             int(options.particle_count), float(options.min_success),
                             int(options.max_iterations)))


# ---------------------------------------------------------------------- plans
def signature_to_message(signature: Signature) -> ContactSignature:
    """Core signature to message."""
    return ContactSignature(
        contacts=[SensedContactMsg(sensor=c.sensor, side=c.side, normal=_vector(c.normal))
                  for c in signature.contacts],
        travel=float('nan'), travel_bin=int(signature.travel_bin) + 1)


def signature_from_message(message: ContactSignature) -> Signature:
    """Message to core signature."""
    contacts = tuple(sorted((SensedContact(c.sensor, c.side, (c.normal.x, c.normal.y))
                             for c in message.contacts),
                            key=lambda c: c.key))
    return Signature(contacts, int(message.travel_bin) - 1)


def _figure(value) -> float:
    """Return a statistic as a float: NaN where it was not computed (None)."""
    return math.nan if value is None else float(value)


def plan_to_message(plan: Plan, stamp=None, frame_id: str = WORLD_FRAME) -> ReactivePlan:
    """Core plan to ``ReactivePlan`` (lossless: particles included)."""
    message = ReactivePlan(planner=plan.planner, scenario=plan.scenario, root=plan.root,
                           proprioception=plan.proprioception,
                           travel_resolution=float(plan.travel_resolution))
    message.header.frame_id = frame_id
    if stamp is not None:
        message.header.stamp = stamp
    stats = plan.statistics
    message.statistics = PlanStatistics(iterations=int(stats.get('iterations', 0)),
                                        tree_nodes=int(stats.get('tree_nodes', 0)),
                                        splits=int(stats.get('splits', 0)),
                                        merges=int(stats.get('merges', 0)),
                                        branch_points=int(stats.get('branch_points', 0)),
                                        planning_time=float(stats.get('planning_time', 0.0)),
                                        predicted_success=_figure(stats.get('predicted_success')),
                                        repairs=int(stats.get('repairs', 0)),
                                        first_solution_time=_figure(
                                            stats.get('first_solution_time')),
                                        first_solution_iterations=int(
                                            stats.get('first_solution_iterations') or 0))
    for node in plan.nodes:
        item = PlanNodeMsg(id=node.id, parent=node.parent, mean=array_to_configuration(node.mean),
                           covariance=[float(v) for v in node.covariance.ravel()],
                           particle_count=len(node.particles),
                           particles=[array_to_configuration(p) for p in node.particles],
                           expected_signature=signature_to_message(node.expected_signature),
                           children=list(node.children), is_branch_point=node.is_branch_point,
                           is_sibling=node.is_sibling, is_goal=node.is_goal,
                           join=max(node.join, 0), pressed_travel=float(node.pressed_travel))
        if node.action is not None:
            motion = node.action.motion
            item.action = PlanAction(type=int(node.action.type),
                                     motion=array_to_configuration(motion),
                                     max_length=float(np.linalg.norm(motion[:2]) + abs(motion[2])))
        item.contact_state.pairs = [ContactPair(robot_surface=c.robot_surface,
                                                world_surface=c.world_surface,
                                                normal=_vector(c.normal))
                                    for c in node.contact_state]
        message.nodes.append(item)
    return message


def plan_from_message(message: ReactivePlan) -> Plan:
    """
    ``ReactivePlan`` to core plan.

    Raises:
        PlanFormatError: when the message is not a consistent plan.
    """
    nodes = []
    for item in message.nodes:
        action = None
        if item.parent >= 0:
            action = Action(ActionType(item.action.type),
                            np.array([item.action.motion.x, item.action.motion.y,
                                      item.action.motion.theta]))
        particles = np.array([[p.x, p.y, p.theta] for p in item.particles]).reshape(-1, 3)
        if len(particles) == 0:
            particles = np.array([[item.mean.x, item.mean.y, item.mean.theta]])
        nodes.append(PlanNode(
            id=int(item.id), parent=int(item.parent), action=action, particles=particles,
            contact_state=tuple(ContactPairInfo(c.robot_surface, c.world_surface,
                                                (c.normal.x, c.normal.y))
                                for c in item.contact_state.pairs),
            expected_signature=signature_from_message(item.expected_signature),
            children=[int(c) for c in item.children],
            is_branch_point=bool(item.is_branch_point), is_sibling=bool(item.is_sibling),
            is_goal=bool(item.is_goal),
            join=int(item.join) if item.join > 0 else -1,
            pressed_travel=float(item.pressed_travel)))
    stats = message.statistics
    plan = Plan(message.planner, message.scenario, nodes, int(message.root),
                {'iterations': stats.iterations, 'tree_nodes': stats.tree_nodes,
                 'splits': stats.splits,
                 'merges': stats.merges, 'branch_points': stats.branch_points,
                 'planning_time': stats.planning_time,
                 'predicted_success': stats.predicted_success,
                 'repairs': stats.repairs,
                 'first_solution_time': stats.first_solution_time,
                 'first_solution_iterations': stats.first_solution_iterations},
                bool(message.proprioception), float(message.travel_resolution) or 0.1)
    plan.validate()
    return plan


def statistics_to_message(statistics) -> PlanStatistics:
    """Planner statistics to message."""
    return PlanStatistics(iterations=statistics.iterations, tree_nodes=statistics.tree_nodes,
                          splits=statistics.splits,
                          merges=statistics.merges, branch_points=statistics.branch_points,
                          planning_time=float(statistics.planning_time),
                          predicted_success=float(statistics.predicted_success),
                          repairs=statistics.repairs,
                          first_solution_time=float(statistics.first_solution_time),
                          first_solution_iterations=statistics.first_solution_iterations)


def status_to_message(state: str, current_node: int, text: str,
                      event: ExecutorEvent | None = None, plan_index: int = 0) -> ExecutorStatus:
    """
    Return an ``/executor/status`` message, with the fields of the log entry it reports.

    Args:
        state: The ``ExecutionState`` name (``EXECUTING``...).
        current_node: The node being executed towards (negative: none, sent as 0).
        text: The message text (the entry's message, or an availability report).
        event: The log entry reported, None for a status that is none.
        plan_index: The plan of the run the entry belongs to.
    """
    message = ExecutorStatus(state=state, current_node=max(int(current_node), 0), message=text)
    if event is None:
        return message
    message.event_kind, message.event_node = str(event.kind), int(event.node)
    message.plan_index = int(plan_index)
    payload = event.payload
    if isinstance(payload, ActionStarted):
        message.targets = [int(target) for target in payload.targets]
        message.action_type = payload.type
        message.motion = array_to_configuration(np.asarray(payload.motion, dtype=float))
    elif isinstance(payload, BranchChosen):
        message.chosen_child = int(payload.child)
    if isinstance(payload, (BranchChosen, SignatureRead, MarginAccepted)):
        message.sensed = list(payload.keys)
    return message


def stamp_seconds(stamp: Any) -> float:
    """Return a ``builtin_interfaces/Time`` (a header's stamp) in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9


def record_status(recorder: TraceRecorder, message: ExecutorStatus,
                  pose: list[float] | None) -> None:
    """
    Record an ``/executor/status`` message's action start or branch decision in a trace recorder.

    The time is the message's stamp (the executor's clock); the other statuses add nothing.
    """
    stamp = stamp_seconds(message.header.stamp)
    if message.event_kind == EventKind.ACTION:
        recorder.record_action(stamp, message.event_node, list(message.targets),
                               message.action_type, configuration_values(message.motion), pose,
                               message.plan_index)
    elif message.event_kind == EventKind.BRANCH:
        recorder.record_branch(stamp, message.event_node, message.chosen_child,
                               list(message.sensed), message.message, pose, message.plan_index)
