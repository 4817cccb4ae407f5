"""
The branching plan: nodes, actions, branch points keyed by observable signatures; JSON and text.

A plan is a tree of :class:`PlanNode` (single parent, incoming action), plus *join* links: the end
node of a secondary sibling's merge action names the node where execution continues (the primary).
Execution starts at the root; at a node whose children are siblings (a branch point) the children
share one incoming action, and the sensed signature at its end picks the child. See
``docs/plan-format.md`` for the JSON schema.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
import json
import math
import os
from pathlib import Path
from typing import Any, TYPE_CHECKING
import xml.etree.ElementTree as ET

import numpy as np
from rcerrt_ros.exceptions import PlanFormatError
from rcerrt_ros.planning.belief import ParticleStatistics
from rcerrt_ros.planning.forward_model import Action
from rcerrt_ros.planning.geometry import rotate_vectors

if TYPE_CHECKING:
    from rcerrt_ros.planning.contact import ContactModel
    from rcerrt_ros.planning.planner import BeliefState, CerrtPlanner

PLAN_FORMAT = 'rcerrt_plan'
PLAN_VERSION = 1


@dataclass(frozen=True)
class SensedContact:
    """One sensing side in contact, with its normal in the gripper frame."""

    sensor: str
    side: str
    normal: tuple[float, float]

    @property
    def key(self) -> str:
        """``sensor.side``."""
        return f'{self.sensor}.{self.side}'


def describe_contacts(contacts: Sequence[tuple[str, Sequence[float] | None]],
                      travel_bin: int = -1, braces: bool = False) -> str:
    """
    Return the one readable form of sensed contacts: expected (a plan's) or sensed (a reading's).

    Args:
        contacts: ``(sensor.side, normal or None)`` pairs, in the order to write them.
        travel_bin: The travel bin, written after the contacts when >= 0.
        braces: Enclose the contacts in braces (a plan's expected signature).

    Returns:
        E.g. ``left_fingertip.tip (0.00, 1.00)``, ``{left_fingertip.tip (0.00, 1.00)}`` or
        ``{no contact}``.
    """
    parts = [key if normal is None else f'{key} ({normal[0]:.2f}, {normal[1]:.2f})'
             for key, normal in contacts]
    if not parts:
        text = '{no contact}'
    else:
        text = '{' + ', '.join(parts) + '}' if braces else ', '.join(parts)
    return text if travel_bin < 0 else f'{text} travel bin {travel_bin}'


@dataclass(frozen=True)
class Signature:
    """
    What the executor senses at the end of an action.

    Attributes:
        contacts: Sensing sides in contact (empty: no sensed contact), sorted by key.
        travel_bin: Bin of the travelled distance when the plan uses proprioception, else -1.
    """

    contacts: tuple[SensedContact, ...] = ()
    travel_bin: int = -1

    @property
    def keys(self) -> frozenset[str]:
        """Return the ``sensor.side`` keys."""
        return frozenset(c.key for c in self.contacts)

    def describe(self) -> str:
        """Return the readable form, e.g. ``{left_fingertip.tip (0.00, 1.00)}``."""
        return describe_contacts([(c.key, c.normal) for c in self.contacts], self.travel_bin,
                                 braces=True)

    def to_dict(self) -> dict:
        """JSON-friendly form."""
        return {'contacts': [{'sensor': c.sensor, 'side': c.side, 'normal': list(c.normal)}
                             for c in self.contacts],
                'travel_bin': self.travel_bin}

    @classmethod
    def from_dict(cls, data: dict) -> 'Signature':
        """Inverse of :meth:`to_dict`."""
        contacts = tuple(SensedContact(str(c['sensor']), str(c['side']),
                                       (float(c['normal'][0]), float(c['normal'][1])))
                         for c in data.get('contacts', []))
        return cls(contacts, int(data.get('travel_bin', -1)))


@dataclass(frozen=True)
class ContactPairInfo:
    """
    A (robot surface, world surface, normal) triple of a contact state.

    Normal in the world frame.
    """

    robot_surface: str
    world_surface: str
    normal: tuple[float, float]


@dataclass
class PlanNode(ParticleStatistics):
    """
    A node of the branching plan.

    Attributes:
        id: Index in :attr:`Plan.nodes`.
        parent: Parent id, -1 for the root.
        action: Incoming action (None for the root).
        particles: ``(N, 3)`` belief particles on arrival.
        contact_state: The contact state on arrival.
        expected_signature: What the executor should sense on arrival.
        children: Child ids.
        is_branch_point: The children are siblings, chosen by the sensed signature.
        is_sibling: This node is one sibling of a split.
        is_goal: The belief satisfies the goal.
        join: After arriving here, continue at this node (-1: none); ends a merge branch.
        pressed_travel: The longest a pad pressed on the world during the incoming action, in the
            planner's model, among the validation particles that succeed [m, C-space metric]
            (:mod:`rcerrt_ros.planning.validation`); NaN where the plan was not validated. The
            executor stops a connect pressed much longer (``ExecutorConfig.pressed_margin``).
    """

    id: int  # noqa: A003  (the node id of rcerrt_msgs/PlanNode and the plan file)
    parent: int
    action: Action | None
    particles: np.ndarray
    contact_state: tuple[ContactPairInfo, ...]
    expected_signature: Signature
    children: list[int] = field(default_factory=list)
    is_branch_point: bool = False
    is_sibling: bool = False
    is_goal: bool = False
    join: int = -1
    pressed_travel: float = math.nan

    def to_dict(self) -> dict:
        """JSON-friendly form."""
        return {
            'id': self.id, 'parent': self.parent,
            'action': None if self.action is None else self.action.to_dict(),
            'mean': [float(v) for v in self.mean],
            'covariance': [[float(v) for v in row] for row in self.covariance],
            'particles': [[float(v) for v in p] for p in self.particles],
            'contact_state': [{'robot_surface': c.robot_surface, 'world_surface': c.world_surface,
                               'normal': list(c.normal)} for c in self.contact_state],
            'expected_signature': self.expected_signature.to_dict(),
            'children': list(self.children), 'is_branch_point': self.is_branch_point,
            'is_sibling': self.is_sibling, 'is_goal': self.is_goal, 'join': self.join,
            'pressed_travel': (float(self.pressed_travel) if math.isfinite(self.pressed_travel)
                               else None),
        }

    @classmethod
    def from_dict(cls, data: dict) -> 'PlanNode':
        """Inverse of :meth:`to_dict` (mean and covariance are recomputed from the particles)."""
        return cls(
            id=int(data['id']), parent=int(data['parent']),
            action=None if data.get('action') is None else Action.from_dict(data['action']),
            particles=np.asarray(data['particles'], dtype=float).reshape(-1, 3),
            contact_state=tuple(ContactPairInfo(str(c['robot_surface']), str(c['world_surface']),
                                                (float(c['normal'][0]), float(c['normal'][1])))
                                for c in data.get('contact_state', [])),
            expected_signature=Signature.from_dict(data.get('expected_signature', {})),
            children=[int(c) for c in data.get('children', [])],
            is_branch_point=bool(data.get('is_branch_point', False)),
            is_sibling=bool(data.get('is_sibling', False)),
            is_goal=bool(data.get('is_goal', False)),
            join=int(data.get('join', -1)),
            pressed_travel=(math.nan if data.get('pressed_travel') is None
                            else float(data['pressed_travel'])))


@dataclass
class Plan:
    """
    A branching plan.

    Attributes:
        planner: ``cerrt`` or ``rcerrt``.
        scenario: Scenario name.
        nodes: All nodes; ``nodes[i].id == i``.
        root: Id of the start node.
        statistics: Planner statistics (iterations, tree nodes, splits, merges, branch points,
            time).
        proprioception: Whether signatures carry the travelled-distance bin.
        travel_resolution: Bin width of the travelled distance [m].
    """

    planner: str
    scenario: str
    nodes: list[PlanNode]
    root: int = 0
    statistics: dict[str, Any] = field(default_factory=dict)
    proprioception: bool = False
    travel_resolution: float = 0.1

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_planner(cls, planner: 'CerrtPlanner') -> 'Plan':
        """
        Extract the plan from a solved planner.

        The path, with every sibling and merge branch.
        """
        model = planner.model
        nodes: list[PlanNode] = []

        def add(parent: int, action: Action | None, state: 'BeliefState', sibling: bool = False,
                goal: bool = False, join: int = -1) -> int:
            node = PlanNode(len(nodes), parent, action, state.particles.copy(),
                            contact_pairs(model, state),
                            signature_of(model, state), is_sibling=sibling, is_goal=goal,
                            join=join)
            nodes.append(node)
            if parent >= 0:
                nodes[parent].children.append(node.id)
            return node.id

        path = planner.solution_path()
        current = add(-1, None, path[0].state, goal=path[0].is_goal)
        for tree_node in path[1:]:
            if not tree_node.siblings:
                current = add(current, tree_node.action, tree_node.state, goal=tree_node.is_goal)
                continue
            nodes[current].is_branch_point = True
            branches = tree_node.siblings
            if tree_node.strategy == 'existing':
                primary = add(current, tree_node.action, tree_node.state, sibling=True,
                              goal=tree_node.is_goal)
                for branch in branches[1:]:
                    sibling = add(current, tree_node.action, branch.state, sibling=True)
                    if branch.reaches_goal:
                        add(sibling, branch.merge_action, branch.merged, goal=True)
                    else:
                        add(sibling, branch.merge_action, branch.merged, join=primary)
            else:
                first = add(current, tree_node.action, branches[0].state, sibling=True)
                primary = add(first, branches[0].merge_action, tree_node.state,
                              goal=tree_node.is_goal)
                for branch in branches[1:]:
                    sibling = add(current, tree_node.action, branch.state, sibling=True)
                    add(sibling, branch.merge_action, branch.merged, join=primary)
            current = primary
        statistics = planner.statistics.to_dict()
        return cls(planner.name, planner.problem.scenario.name, nodes, 0, statistics,
                   planner.settings.proprioception, planner.settings.travel_resolution)

    def with_pressed_travel(self, pressed_travel: dict[int, float]) -> 'Plan':
        """
        Return a copy whose nodes carry these pressed lengths (node id -> [m]; NaN elsewhere).

        See :attr:`PlanNode.pressed_travel` and
        :attr:`~rcerrt_ros.planning.validation.PlanValidation.pressed_travel`.
        """
        nodes = [replace(node, children=list(node.children),
                         pressed_travel=float(pressed_travel.get(node.id, math.nan)))
                 for node in self.nodes]
        return replace(self, nodes=nodes)

    # ------------------------------------------------------------------ queries
    @property
    def branch_points(self) -> list[PlanNode]:
        """Nodes whose children are chosen by the sensed signature."""
        return [n for n in self.nodes if n.is_branch_point]

    @property
    def goal_nodes(self) -> list[PlanNode]:
        """Nodes that satisfy the goal."""
        return [n for n in self.nodes if n.is_goal]

    def validate(self) -> None:
        """
        Check structural consistency.

        Raises:
            PlanFormatError: naming the first inconsistency.
        """
        if not self.nodes:
            raise PlanFormatError('plan has no nodes')
        count = len(self.nodes)
        for index, node in enumerate(self.nodes):
            if node.id != index:
                raise PlanFormatError(f'nodes[{index}].id is {node.id}, expected {index}')
            if node.parent >= count or (node.parent < 0 and index != self.root):
                raise PlanFormatError(f'nodes[{index}].parent {node.parent} is not a node')
            if node.parent >= 0 and index not in self.nodes[node.parent].children:
                raise PlanFormatError(
                    f'nodes[{index}] is not among the children of its parent {node.parent}')
            if index != self.root and node.action is None:
                raise PlanFormatError(f'nodes[{index}] has no incoming action')
            if node.join >= count:
                raise PlanFormatError(f'nodes[{index}].join {node.join} is not a node')
            for child in node.children:
                if not 0 <= child < count or self.nodes[child].parent != index:
                    raise PlanFormatError(
                        f'nodes[{index}].children names {child}, whose parent is not {index}')
            if node.is_branch_point and len({self.nodes[c].expected_signature
                                             for c in node.children}) \
                    != len(node.children):
                raise PlanFormatError(
                    f'nodes[{index}] is a branch point with two children of one signature')
        if not self.goal_nodes:
            raise PlanFormatError('plan has no goal node')

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict:
        """Lossless JSON-friendly form (see ``docs/plan-format.md``)."""
        return {'format': PLAN_FORMAT, 'version': PLAN_VERSION, 'planner': self.planner,
                'scenario': self.scenario,
                'root': self.root, 'proprioception': self.proprioception,
                'travel_resolution': self.travel_resolution, 'statistics': dict(self.statistics),
                'nodes': [n.to_dict() for n in self.nodes]}

    @classmethod
    def from_dict(cls, data: Any) -> 'Plan':
        """
        Inverse of :meth:`to_dict`.

        Raises:
            PlanFormatError: when the data does not follow the schema.
        """
        if not isinstance(data, dict) or data.get('format') != PLAN_FORMAT:
            raise PlanFormatError(f'not an {PLAN_FORMAT} document')
        if data.get('version') != PLAN_VERSION:
            raise PlanFormatError(
                f'unsupported plan version {data.get("version")!r} (expected {PLAN_VERSION})')
        try:
            plan = cls(str(data['planner']), str(data['scenario']),
                       [PlanNode.from_dict(n) for n in data['nodes']],
                       int(data.get('root', 0)), dict(data.get('statistics', {})),
                       bool(data.get('proprioception', False)),
                       float(data.get('travel_resolution', 0.1)))
        except (KeyError, TypeError, ValueError) as error:
            raise PlanFormatError(f'malformed plan: {error!r}') from error
        plan.validate()
        return plan

    def to_json(self) -> str:
        """JSON text."""
        return json.dumps(self.to_dict(), indent=1)

    def save(self, path: str | os.PathLike) -> None:
        """Write the plan as JSON."""
        Path(path).write_text(self.to_json(), encoding='utf-8')

    @classmethod
    def load(cls, path: str | os.PathLike) -> 'Plan':
        """
        Read a plan written by :meth:`save`.

        Raises:
            PlanFormatError: when the file is not a valid plan.
        """
        try:
            data = json.loads(Path(path).read_text(encoding='utf-8'))
        except (OSError, json.JSONDecodeError) as error:
            raise PlanFormatError(f'{path}: cannot read plan: {error}') from error
        return cls.from_dict(data)

    def summary(self) -> str:
        """Readable, indented text of the whole plan."""
        stats = self.statistics
        lines = [f'Plan ({self.planner}, scenario {self.scenario}): {len(self.nodes)} nodes, '
                 f'{len(self.branch_points)} branch points, planned in '
                 f'{stats.get("planning_time", 0.0):.2f} s ({stats.get("iterations", 0)} '
                 f'iterations, {stats.get("tree_nodes", 0)} tree nodes, {stats.get("splits", 0)} '
                 f'splits, {stats.get("merges", 0)} merges)']

        def describe(node: PlanNode) -> str:
            mean, std = node.mean, np.sqrt(np.maximum(np.diag(node.covariance), 0.0))
            contacts = ', '.join(f'{c.robot_surface}/{c.world_surface}'
                                 for c in node.contact_state) or 'free'
            flags = ''.join([' GOAL' if node.is_goal else '',
                             f' -> continue at [{node.join}]' if node.join >= 0 else ''])
            return (f'[{node.id}] mean ({mean[0]:.3f}, {mean[1]:.3f}, {mean[2]:.3f}) std '
                    f'({std[0]:.3f}, {std[1]:.3f}, {std[2]:.3f}) n={len(node.particles)} contact: '
                    f'{contacts}{flags}')

        def walk(index: int, depth: int) -> None:
            node = self.nodes[index]
            if node.is_branch_point:
                action = self.nodes[node.children[0]].action
                lines.append('  ' * depth
                             + f'{_action_text(action)}, then branch on the sensed event:')
                for child in node.children:
                    lines.append('  ' * (depth + 1)
                                 + f'if {self.nodes[child].expected_signature.describe()}: '
                                 + describe(self.nodes[child]))
                    walk(child, depth + 2)
                return
            for child in node.children:
                lines.append('  ' * depth + _action_text(self.nodes[child].action) + ' -> '
                             + describe(self.nodes[child]))
                walk(child, depth)

        lines.append(describe(self.nodes[self.root]))
        walk(self.root, 0)
        return '\n'.join(lines)


def _action_text(action: Action | None) -> str:
    if action is None:
        return 'start'
    m = action.motion
    return f'{action.type.name.lower()} ({m[0]:+.3f}, {m[1]:+.3f}, {m[2]:+.3f})'


def contact_pairs(model: 'ContactModel', state: 'BeliefState') -> tuple[ContactPairInfo, ...]:
    """Return the contact state of a belief as named pairs with world-frame normals."""
    theta = float(state.mean[2])
    pairs = []
    for robot, world in zip(*np.nonzero(state.bits)):
        normal = rotate_vectors(theta, state.normals[robot])
        pairs.append(ContactPairInfo(model.robot_surfaces[robot], model.world_surfaces[world],
                                     (float(normal[0]), float(normal[1]))))
    return tuple(pairs)


def signature_of(model: 'ContactModel', state: 'BeliefState') -> Signature:
    """Return the observable signature of a belief."""
    contacts = []
    for robot in np.nonzero(state.sensed)[0]:
        sensor, side = model.robot_surfaces[robot].split('.', 1)
        index = next(i for i, ids in enumerate(model.sensor_surface_ids) if robot in ids)
        force = None if state.forces is None else state.forces[index]
        if force is not None and np.linalg.norm(force) > 1e-9:
            normal = force / np.linalg.norm(force)
        else:
            normal = model.sensor_normal(index, state.normals)
        contacts.append(SensedContact(sensor, side, (float(normal[0]), float(normal[1]))))
    contacts.sort(key=lambda c: c.key)
    return Signature(tuple(contacts), state.travel_bin)


def planner_data(planner: 'CerrtPlanner') -> dict:
    """Return the whole search tree, for pictures and analysis (JSON-friendly)."""
    solution = {n.id for n in planner.solution_path()} if planner.solution is not None else set()
    nodes = []
    for node in planner.nodes:
        nodes.append({
            'id': node.id, 'parent': node.parent,
            'action': None if node.action is None else node.action.to_dict(),
            'mean': [float(v) for v in node.state.mean],
            'covariance': [[float(v) for v in row] for row in node.state.covariance],
            'particles': [[float(v) for v in p] for p in node.state.particles],
            'contact_state': [f'{r}/{w}' for r,
                              w in planner.model.describe_pairs(node.state.bits)],
            'siblings': len(node.siblings), 'strategy': node.strategy, 'is_goal': node.is_goal,
            'on_solution': node.id in solution,
        })
    return {'planner': planner.name, 'scenario': planner.problem.scenario.name,
            'statistics': planner.statistics.to_dict(), 'nodes': nodes}


def planner_data_graphml(data: dict) -> str:
    """
    Return the GraphML text of :func:`planner_data`.

    Nodes with mean and flags, edges with the action type.
    """
    root = ET.Element('graphml', xmlns='http://graphml.graphdrawing.org/xmlns')
    for key, target, kind in (('x', 'node', 'double'), ('y', 'node', 'double'),
                              ('theta', 'node', 'double'),
                              ('contact', 'node', 'string'), ('siblings', 'node', 'int'),
                              ('goal', 'node', 'boolean'), ('solution', 'node', 'boolean'),
                              ('action', 'edge', 'string')):
        ET.SubElement(root, 'key', id=key,
                      attrib={'for': target, 'attr.name': key, 'attr.type': kind})
    graph = ET.SubElement(root, 'graph', id='tree', edgedefault='directed')
    for node in data['nodes']:
        element = ET.SubElement(graph, 'node', id=f'n{node["id"]}')
        for key, value in (('x', node['mean'][0]), ('y', node['mean'][1]),
                           ('theta', node['mean'][2]),
                           ('contact', ';'.join(node['contact_state'])),
                           ('siblings', node['siblings']), ('goal', str(node['is_goal']).lower()),
                           ('solution', str(node['on_solution']).lower())):
            ET.SubElement(element, 'data', key=key).text = str(value)
        if node['parent'] >= 0:
            edge = ET.SubElement(graph, 'edge', source=f'n{node["parent"]}',
                                 target=f'n{node["id"]}')
            ET.SubElement(edge, 'data', key='action').text = node['action']['type']
    return ET.tostring(root, encoding='unicode')
