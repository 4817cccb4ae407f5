"""
RViz markers (visualization_msgs/MarkerArray).

They show the world, plans, the simulated gripper and execution.

Plain functions from core objects to marker messages (no node, no clock: the caller passes the
stamp); the nodes only publish what they return. All markers are in the one fixed frame ``world``
(:data:`rcerrt_ros.nodes.WORLD_FRAME`). Topics and namespaces:

``/rcerrt/markers`` (planner, latched; :func:`marker_array`, a DELETEALL first):

* ``world``: one closed line strip per world body (the object red, walls grey);
* ``goal``: the goal region's x/y box;
* ``plan_edges``: one line list per action type (connect grey, guarded orange, slide purple);
* ``plan_joins``: from the end of every merge branch to the node where execution continues (cyan);
* ``plan_nodes``: spheres at the belief means (branch points gold, siblings teal, goal green);
* ``branch_points``: a gold ring around every branch point;
* ``plan_particles``: the particles of every node as points;
* ``plan_covariance``: the 2-sigma x/y ellipse of every node;
* ``branch_labels``: the contact event that selects each sibling, at the sibling;
* ``search_tree``: every edge of the search tree (only with the planner's ``publish_tree``).

``/gripper/markers`` (gripper_sim; :func:`gripper_markers`):

* ``gripper``: the outline of every gripper polygon (palm, fingers, pads) at the true pose;
* ``gripper_pads``: every sensor pad filled with the colour of its measured force
  (:func:`force_colour`: grey unloaded, through yellow to red at the full-scale force).

``/executor/markers`` (executor, latched; :func:`active_node_markers`, a DELETEALL first; a
DELETEALL alone, :func:`clear_markers`, when no execution runs):

* ``active_node``: a sphere at the belief mean of the node execution has reached;
* ``active_particles``, ``active_covariance``: that node's particles and 2-sigma ellipse;
* ``active_label``: the node id, the running action, its target nodes and the contact event
  each target expects.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from geometry_msgs.msg import Point
import numpy as np
from rcerrt_ros.planning.forward_model import ActionType
from rcerrt_ros.planning.plan import Plan, PlanNode
from rcerrt_ros.planning.scenario import Scenario, WORLD_FRAME
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

RGB = tuple[float, float, float]

ACTION_COLOURS = {ActionType.CONNECT: (0.35, 0.35, 0.35), ActionType.GUARDED: (0.9, 0.45, 0.0),
                  ActionType.SLIDE: (0.5, 0.2, 0.7)}
BRANCH_POINT_COLOUR = (0.95, 0.75, 0.1)
SIBLING_COLOUR = (0.0, 0.55, 0.55)
GOAL_NODE_COLOUR = (0.1, 0.7, 0.2)
NODE_COLOUR = (0.9, 0.9, 0.9)
JOIN_COLOUR = (0.0, 0.75, 0.85)
BELIEF_COLOUR = (0.2, 0.4, 0.9)
ACTIVE_COLOUR = (1.0, 0.2, 0.6)
GRIPPER_COLOUR = (0.15, 0.15, 0.15)
#: The pad colour ramp: (fraction of the full-scale force, colour); unloaded pads are grey.
PAD_FORCE_RAMP = ((0.0, (0.7, 0.7, 0.7)), (0.5, (1.0, 0.85, 0.0)), (1.0, (0.85, 0.0, 0.0)))
NODE_HEIGHT = 0.0


def _colour(rgb: RGB, alpha: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]), a=float(alpha))


def _point(x: float, y: float, z: float = NODE_HEIGHT) -> Point:
    return Point(x=float(x), y=float(y), z=float(z))


def _marker(namespace: str, identifier: int, kind: int, frame_id: str, stamp) -> Marker:
    marker = Marker(ns=namespace, id=identifier, type=kind, action=Marker.ADD)
    marker.header.frame_id = frame_id
    if stamp is not None:
        marker.header.stamp = stamp
    marker.pose.orientation.w = 1.0
    return marker


def _outline(namespace: str, identifier: int, vertices: np.ndarray, rgb: RGB, width: float,
             frame_id: str, stamp,
             z: float = NODE_HEIGHT) -> Marker:
    """Return a closed line strip around a polygon's ``(V, 2)`` vertices."""
    marker = _marker(namespace, identifier, Marker.LINE_STRIP, frame_id, stamp)
    marker.scale.x = width
    marker.color = _colour(rgb)
    marker.points = [_point(x, y, z) for x, y in np.vstack([vertices, vertices[:1]])]
    return marker


def _ring(mean: np.ndarray, radius: float, segments: int = 24) -> list[Point]:
    angles = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    return [_point(mean[0] + radius * np.cos(a), mean[1] + radius * np.sin(a)) for a in angles]


def _ellipse(mean: np.ndarray, covariance: np.ndarray, sigmas: float = 2.0,
             segments: int = 24) -> list[Point]:
    values, vectors = np.linalg.eigh(covariance[:2, :2])
    radii = sigmas * np.sqrt(np.maximum(values, 0.0))
    angles = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    circle = np.stack([np.cos(angles) * radii[0], np.sin(angles) * radii[1]], axis=1) @ vectors.T
    return [_point(mean[0] + x, mean[1] + y) for x, y in circle]


def _belief_markers(prefix: str, node: PlanNode, identifier: int, rgb: RGB, frame_id: str,
                    stamp) -> list[Marker]:
    """
    Return a node's particles (``<prefix>_particles``) and 2-sigma x/y ellipse.

    ``<prefix>_covariance``.
    """
    particles = _marker(f'{prefix}_particles', identifier, Marker.POINTS, frame_id, stamp)
    particles.scale.x = particles.scale.y = 0.01
    particles.color = _colour(rgb, 0.6)
    particles.points = [_point(p[0], p[1]) for p in node.particles]
    ellipse = _marker(f'{prefix}_covariance', identifier, Marker.LINE_STRIP, frame_id, stamp)
    ellipse.scale.x = 0.004
    ellipse.color = _colour(rgb, 0.8)
    ellipse.points = _ellipse(node.mean, node.covariance)
    return [particles, ellipse]


def _text(namespace: str, identifier: int, text: str, x: float, y: float, frame_id: str, stamp,
          rgb: RGB = (1.0, 1.0, 1.0), height: float = 0.05) -> Marker:
    label = _marker(namespace, identifier, Marker.TEXT_VIEW_FACING, frame_id, stamp)
    label.pose.position = _point(x, y, 0.05)
    label.scale.z = height
    label.color = _colour(rgb)
    label.text = text
    return label


def clear_markers(frame_id: str = WORLD_FRAME) -> MarkerArray:
    """Return a DELETEALL alone: removes every marker the topic's display shows."""
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame_id
    return MarkerArray(markers=[clear])


# ----------------------------------------------------------------------------------------- planner

def world_markers(scenario: Scenario, frame_id: str = WORLD_FRAME, stamp=None) -> list[Marker]:
    """Return the world bodies and the goal region."""
    markers = []
    for index, body in enumerate(scenario.world.bodies):
        is_object = not any(name in body.name for name in ('wall', 'floor', 'ceiling'))
        markers.append(_outline('world', index, body.vertices,
                                (0.85, 0.15, 0.1) if is_object else (0.5, 0.5, 0.5),
                                0.01, frame_id, stamp))
    (x0, y0), (x1, y1) = scenario.goal.lower[:2], scenario.goal.upper[:2]
    markers.append(_outline('goal', 0, np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]),
                            (0.1, 0.6, 0.2), 0.008,
                            frame_id, stamp))
    return markers


def _node_colour(node: PlanNode) -> RGB:
    if node.is_goal:
        return GOAL_NODE_COLOUR
    if node.is_branch_point:
        return BRANCH_POINT_COLOUR
    if node.is_sibling:
        return SIBLING_COLOUR
    return NODE_COLOUR


def plan_markers(plan: Plan, frame_id: str = WORLD_FRAME, stamp=None) -> list[Marker]:
    """
    Return the plan as a graph.

    Edges by action type, merge joins, nodes, particles, ellipses and branch labels.
    """
    markers = []
    edges = {kind: _marker('plan_edges', int(kind), Marker.LINE_LIST, frame_id, stamp)
             for kind in ActionType}
    for kind, marker in edges.items():
        marker.scale.x = 0.012
        marker.color = _colour(ACTION_COLOURS[kind])
    joins = _marker('plan_joins', 0, Marker.LINE_LIST, frame_id, stamp)
    joins.scale.x = 0.006
    joins.color = _colour(JOIN_COLOUR, 0.9)
    nodes = _marker('plan_nodes', 0, Marker.SPHERE_LIST, frame_id, stamp)
    nodes.scale.x = nodes.scale.y = nodes.scale.z = 0.04
    means = [node.mean for node in plan.nodes]
    for node, mean in zip(plan.nodes, means):
        if node.parent >= 0 and node.action is not None:
            parent = means[node.parent]
            edges[node.action.type].points += [_point(parent[0], parent[1]),
                                               _point(mean[0], mean[1])]
        if node.join >= 0:
            target = means[node.join]
            joins.points += [_point(mean[0], mean[1]), _point(target[0], target[1])]
        nodes.points.append(_point(mean[0], mean[1]))
        nodes.colors.append(_colour(_node_colour(node)))
        if node.is_branch_point:
            ring = _marker('branch_points', node.id, Marker.LINE_STRIP, frame_id, stamp)
            ring.scale.x = 0.008
            ring.color = _colour(BRANCH_POINT_COLOUR)
            ring.points = _ring(mean, 0.045)
            markers.append(ring)
        markers += _belief_markers('plan', node, node.id, BELIEF_COLOUR, frame_id, stamp)
        if node.is_sibling:
            markers.append(_text('branch_labels', node.id, node.expected_signature.describe(),
                                 mean[0], mean[1] + 0.06,
                                 frame_id, stamp))
    markers.extend(m for m in edges.values() if m.points)
    if joins.points:
        markers.append(joins)
    markers.append(nodes)
    return markers


def tree_markers(tree: dict, frame_id: str = WORLD_FRAME, stamp=None) -> list[Marker]:
    """
    Return every edge of the search tree as one line list.

    The tree is :func:`rcerrt_ros.planning.plan.planner_data`.
    """
    marker = _marker('search_tree', 0, Marker.LINE_LIST, frame_id, stamp)
    marker.scale.x = 0.003
    marker.color = _colour((0.7, 0.7, 0.7), 0.5)
    means = {node['id']: node['mean'] for node in tree['nodes']}
    for node in tree['nodes']:
        if node['parent'] >= 0:
            parent = means[node['parent']]
            marker.points += [_point(parent[0], parent[1], -0.01),
                              _point(node['mean'][0], node['mean'][1], -0.01)]
    return [marker] if marker.points else []


def marker_array(scenario: Scenario, plan: Plan | None = None, tree: dict | None = None,
                 frame_id: str = WORLD_FRAME,
                 stamp=None) -> MarkerArray:
    """Everything in one array, after a DELETEALL that clears the previous plan's markers."""
    markers = clear_markers(frame_id).markers + world_markers(scenario, frame_id, stamp)
    if plan is not None:
        markers += plan_markers(plan, frame_id, stamp)
    if tree is not None:
        markers += tree_markers(tree, frame_id, stamp)
    return MarkerArray(markers=markers)


# ------------------------------------------------------------------------------------- gripper_sim

def force_colour(force: float, full_scale: float) -> RGB:
    """
    Colour of a pad loaded with ``force`` [N] on :data:`PAD_FORCE_RAMP`.

    Grey at 0 N (unloaded), yellow at half ``full_scale``, red at ``full_scale`` and above; linear
    in between. The sign is ignored; a non-finite force is drawn red (as out of range).

    Raises:
        ValueError: when ``full_scale`` is not a positive number.
    """
    if not full_scale > 0.0:
        raise ValueError(f'full_scale must be a force > 0 N, got {full_scale!r}')
    fraction = float(np.clip(abs(force) / full_scale, 0.0, 1.0)) if np.isfinite(force) else 1.0
    stops = np.array([stop for stop, _ in PAD_FORCE_RAMP])
    colours = np.array([rgb for _, rgb in PAD_FORCE_RAMP])
    return tuple(float(np.interp(fraction, stops, colours[:, channel])) for channel in range(3))


def gripper_markers(scenario: Scenario, pose: Sequence[float], pad_forces: Mapping[str, float],
                    full_scale: float,
                    frame_id: str = WORLD_FRAME, stamp=None) -> MarkerArray:
    """
    Return the gripper at ``pose``: outlines of palm, fingers and pads, and pads filled by force.

    Args:
        scenario: Provides the gripper polygons (gripper frame).
        pose: ``(x, y, theta)`` of the gripper in ``frame_id``.
        pad_forces: Measured force magnitude per sensor name [N]; a missing sensor counts as
            unloaded.
        full_scale: Force drawn red [N] (:func:`force_colour`).
        frame_id: Frame of ``pose``.
        stamp: Header stamp, or None.

    Returns:
        One ``gripper`` outline per polygon (parts, then pads) and one ``gripper_pads`` triangle
        list per sensor; the ids are fixed, so each array replaces the previous one.
    """
    gripper = scenario.gripper
    parts, pads = gripper.world_polygons(np.asarray(pose, dtype=float))
    markers = [_outline('gripper', index, vertices, GRIPPER_COLOUR, 0.008, frame_id, stamp,
                        z=0.002)
               for index, vertices in enumerate(parts + pads)]
    for index, (sensor, vertices) in enumerate(zip(gripper.sensors, pads)):
        fill = _marker('gripper_pads', index, Marker.TRIANGLE_LIST, frame_id, stamp)
        fill.scale.x = fill.scale.y = fill.scale.z = 1.0
        fill.color = _colour(force_colour(float(pad_forces.get(sensor.name, 0.0)), full_scale))
        for corner in range(1, len(vertices) - 1):  # a fan: the pads are convex
            fill.points += [_point(*vertices[0], 0.001), _point(*vertices[corner], 0.001),
                            _point(*vertices[corner + 1], 0.001)]
        markers.append(fill)
    return MarkerArray(markers=markers)


# ---------------------------------------------------------------------------------------- executor

def active_node_text(plan: Plan, node_id: int, targets: Sequence[int] = (),
                     action: ActionType | None = None) -> str:
    """
    Return the label of the active node.

    E.g. ``node 0 -> 1|2 (guarded)`` and one expected event per target.
    """
    lines = [f'node {node_id}']
    if targets:
        lines[0] += ' -> ' + '|'.join(str(t) for t in targets)
        if action is not None:
            lines[0] += f' ({action.name.lower()})'
        lines += [f'{t}: expects {plan.nodes[t].expected_signature.describe()}' for t in targets]
    else:
        lines.append(f'expected {plan.nodes[node_id].expected_signature.describe()}')
    return '\n'.join(lines)


def active_node_markers(plan: Plan, node_id: int, targets: Sequence[int] = (),
                        action: ActionType | None = None,
                        frame_id: str = WORLD_FRAME, stamp=None) -> MarkerArray:
    """
    Return the node execution has reached.

    Sphere at its mean, its belief and a label (after a DELETEALL).

    Args:
        plan: The plan being executed.
        node_id: The active node (the one the running primitive leaves).
        targets: The nodes the running primitive may arrive at (several at a branch point).
        action: Type of the running primitive, if any.
        frame_id: Frame of the plan.
        stamp: Header stamp, or None.
    """
    node = plan.nodes[node_id]
    sphere = _marker('active_node', 0, Marker.SPHERE, frame_id, stamp)
    sphere.pose.position = _point(node.mean[0], node.mean[1], 0.01)
    sphere.scale.x = sphere.scale.y = sphere.scale.z = 0.07
    sphere.color = _colour(ACTIVE_COLOUR, 0.9)
    label = _text('active_label', 0, active_node_text(plan, node_id, targets, action),
                  node.mean[0],
                  node.mean[1] + 0.12, frame_id, stamp, ACTIVE_COLOUR, 0.045)
    markers = [sphere, *_belief_markers('active', node, 0, ACTIVE_COLOUR, frame_id, stamp), label]
    return MarkerArray(markers=clear_markers(frame_id).markers + markers)
