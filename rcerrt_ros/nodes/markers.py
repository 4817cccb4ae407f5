"""RViz markers (visualization_msgs/MarkerArray) of the world, a plan and the search tree.

All markers are in one fixed frame (``world`` by default). Namespaces:

* ``world``: one closed line strip per world body (the object red, walls grey);
* ``goal``: the goal region's x/y box;
* ``plan_edges``: one line list per action type (connect grey, guarded orange, slide purple);
* ``plan_nodes``: spheres at the belief means (branch points gold, siblings teal, goal green);
* ``plan_particles``: the particles of every node as points;
* ``plan_covariance``: the 2-sigma x/y ellipse of every node;
* ``branch_labels``: the contact event that selects each sibling, at the sibling;
* ``search_tree``: every edge of the search tree (only when asked for).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from rcerrt_ros.planning.plan import Plan
from rcerrt_ros.planning.scenario import Scenario
from rcerrt_ros.planning.simulation import ActionType

ACTION_COLOURS = {ActionType.CONNECT: (0.35, 0.35, 0.35), ActionType.GUARDED: (0.9, 0.45, 0.0),
                  ActionType.SLIDE: (0.5, 0.2, 0.7)}
NODE_HEIGHT = 0.0


def _colour(rgb: tuple[float, float, float], alpha: float = 1.0) -> ColorRGBA:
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


def world_markers(scenario: Scenario, frame_id: str = 'world', stamp=None) -> list[Marker]:
    """The world bodies and the goal region."""
    markers = []
    for index, body in enumerate(scenario.world.bodies):
        marker = _marker('world', index, Marker.LINE_STRIP, frame_id, stamp)
        marker.scale.x = 0.01
        is_object = not any(name in body.name for name in ('wall', 'floor', 'ceiling'))
        marker.color = _colour((0.85, 0.15, 0.1) if is_object else (0.5, 0.5, 0.5))
        marker.points = [_point(x, y) for x, y in np.vstack([body.vertices, body.vertices[:1]])]
        markers.append(marker)
    goal = scenario.goal
    marker = _marker('goal', 0, Marker.LINE_STRIP, frame_id, stamp)
    marker.scale.x = 0.008
    marker.color = _colour((0.1, 0.6, 0.2))
    (x0, y0), (x1, y1) = goal.lower[:2], goal.upper[:2]
    marker.points = [_point(x0, y0), _point(x1, y0), _point(x1, y1), _point(x0, y1), _point(x0, y0)]
    markers.append(marker)
    return markers


def _ellipse(mean: np.ndarray, covariance: np.ndarray, sigmas: float = 2.0, segments: int = 24) -> list[Point]:
    values, vectors = np.linalg.eigh(covariance[:2, :2])
    radii = sigmas * np.sqrt(np.maximum(values, 0.0))
    angles = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    circle = np.stack([np.cos(angles) * radii[0], np.sin(angles) * radii[1]], axis=1) @ vectors.T
    return [_point(mean[0] + x, mean[1] + y) for x, y in circle]


def plan_markers(plan: Plan, frame_id: str = 'world', stamp=None) -> list[Marker]:
    """The plan as a graph: edges by action type, nodes, particles, ellipses and branch labels."""
    markers = []
    edges = {kind: _marker('plan_edges', int(kind), Marker.LINE_LIST, frame_id, stamp) for kind in ActionType}
    for kind, marker in edges.items():
        marker.scale.x = 0.012
        marker.color = _colour(ACTION_COLOURS[kind])
    nodes = _marker('plan_nodes', 0, Marker.SPHERE_LIST, frame_id, stamp)
    nodes.scale.x = nodes.scale.y = nodes.scale.z = 0.04
    means = [node.mean for node in plan.nodes]
    for node, mean in zip(plan.nodes, means):
        if node.parent >= 0 and node.action is not None:
            parent = means[node.parent]
            edges[node.action.type].points += [_point(parent[0], parent[1]), _point(mean[0], mean[1])]
        nodes.points.append(_point(mean[0], mean[1]))
        if node.is_goal:
            rgb = (0.1, 0.7, 0.2)
        elif node.is_branch_point:
            rgb = (0.95, 0.75, 0.1)
        elif node.is_sibling:
            rgb = (0.0, 0.55, 0.55)
        else:
            rgb = (0.9, 0.9, 0.9)
        nodes.colors.append(_colour(rgb))
        particles = _marker('plan_particles', node.id, Marker.POINTS, frame_id, stamp)
        particles.scale.x = particles.scale.y = 0.01
        particles.color = _colour((0.2, 0.4, 0.9), 0.6)
        particles.points = [_point(p[0], p[1]) for p in node.particles]
        markers.append(particles)
        ellipse = _marker('plan_covariance', node.id, Marker.LINE_STRIP, frame_id, stamp)
        ellipse.scale.x = 0.004
        ellipse.color = _colour((0.2, 0.4, 0.9), 0.8)
        ellipse.points = _ellipse(mean, node.covariance)
        markers.append(ellipse)
        if node.is_sibling:
            label = _marker('branch_labels', node.id, Marker.TEXT_VIEW_FACING, frame_id, stamp)
            label.pose.position = _point(mean[0], mean[1] + 0.06, 0.05)
            label.scale.z = 0.05
            label.color = _colour((1.0, 1.0, 1.0))
            label.text = node.expected_signature.describe()
            markers.append(label)
    markers.extend(m for m in edges.values() if m.points)
    markers.append(nodes)
    return markers


def tree_markers(tree: dict, frame_id: str = 'world', stamp=None) -> list[Marker]:
    """Every edge of the search tree (:func:`rcerrt_ros.planning.plan.planner_data`) as one line list."""
    marker = _marker('search_tree', 0, Marker.LINE_LIST, frame_id, stamp)
    marker.scale.x = 0.003
    marker.color = _colour((0.7, 0.7, 0.7), 0.5)
    means = {node['id']: node['mean'] for node in tree['nodes']}
    for node in tree['nodes']:
        if node['parent'] >= 0:
            parent = means[node['parent']]
            marker.points += [_point(parent[0], parent[1], -0.01), _point(node['mean'][0], node['mean'][1], -0.01)]
    return [marker] if marker.points else []


def marker_array(scenario: Scenario, plan: Plan | None = None, tree: dict | None = None, frame_id: str = 'world',
                 stamp=None) -> MarkerArray:
    """Everything in one array, after a DELETEALL that clears the previous plan's markers."""
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame_id
    markers = [clear] + world_markers(scenario, frame_id, stamp)
    if plan is not None:
        markers += plan_markers(plan, frame_id, stamp)
    if tree is not None:
        markers += tree_markers(tree, frame_id, stamp)
    return MarkerArray(markers=markers)
