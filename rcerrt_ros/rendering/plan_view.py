"""
Picture of a branching plan: world, belief particles as gripper outlines, branches and events.

What is drawn (bottom to top): the optional search tree in light grey; the world (walls grey, the
object red); the goal region (dashed box of its x/y extent and the gripper at its centre); the
gripper outline at the particles of every plan node, faded from the root to the deepest node and
coloured by branch (sensor pads blue); the belief means joined by edges coloured by action type
(connect, guarded, slide) with arrowheads; dotted arcs from the end of each merge branch to the
node where execution continues; markers for the start, branch points, siblings, merge ends and goal
nodes; and, per branch point, a block of event labels (the sibling's expected signature, one per
sibling, in the sibling's colour) with leader lines to the siblings.

Each sibling opens a branch with a colour of its own; a node takes the colour of its nearest
ancestor-or-self sibling (the nodes before the first branch point are slate grey), so the primary
sibling's colour runs on along the plan up to the next branch point.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import os
from pathlib import Path
from typing import Any

from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import FancyArrowPatch, Patch
from matplotlib.patheffects import Normal, Stroke
import numpy as np
from rcerrt_ros.exceptions import PlanFormatError
from rcerrt_ros.planning.forward_model import ActionType
from rcerrt_ros.planning.plan import Plan, PlanNode
from rcerrt_ros.planning.scenario import Scenario
from rcerrt_ros.rendering.canvas import (draw_bodies, draw_goal, draw_grippers, fade, GOAL_COLOUR,
                                         LabelLine, LabelPlacer, layout_world_axes, new_figure,
                                         OBJECT_EDGE, OBJECT_FACE, PAD_COLOUR, save_figure,
                                         setup_world_axes, signature_label, subsample, WALL_EDGE,
                                         WALL_FACE)

#: Edge colour per action type.
ACTION_COLOURS = {ActionType.CONNECT: '#1a1a1a', ActionType.GUARDED: '#e65100',
                  ActionType.SLIDE: '#7b1fa2'}
#: Colours of the branches opened by siblings, used in turn.
BRANCH_COLOURS = ('#00897b', '#d81b60', '#3949ab', '#9e9d24', '#6d4c41', '#0097a7', '#546e7a',
                  '#ad1457',
                  '#5c6bc0', '#827717')
#: Colour of the nodes before the first branch point.
TRUNK_COLOUR = '#455a64'
BRANCH_POINT_COLOUR = '#ffb300'
BRANCH_TAG_COLOUR = '#7a5200'
TREE_COLOUR = '#c9c9c9'


@dataclass(frozen=True)
class BranchLabel:
    """
    One drawn event label.

    Attributes:
        branch_point: Id of the branch point.
        sibling: Id of the sibling the event selects.
        text: The label, e.g. ``left_fingertip.tip``.
        colour: The branch colour.
    """

    branch_point: int
    sibling: int
    text: str
    colour: str


@dataclass
class PlanDrawing:
    """
    What :func:`draw_plan` drew, for callers and tests.

    Attributes:
        branch_labels: One entry per sibling of every branch point, in plan order.
        node_colours: Branch colour of every plan node, indexed by node id.
        outlines: Number of gripper outlines drawn for plan nodes.
        tree_edges: Number of search-tree edges drawn.
    """

    branch_labels: list[BranchLabel] = field(default_factory=list)
    node_colours: list[str] = field(default_factory=list)
    outlines: int = 0
    tree_edges: int = 0


@dataclass(frozen=True)
class SearchTree:
    """
    The search tree of a planner run, as written by ``plan --tree`` (JSON).

    Attributes:
        means: ``(N, 3)`` node means.
        parents: ``(N,)`` parent index per node, -1 for roots.
        action_types: Incoming action type name per node (``''`` for roots).
    """

    means: np.ndarray
    parents: np.ndarray
    action_types: tuple[str, ...]

    @classmethod
    def from_dict(cls, data: Any, source: str = '<tree>') -> 'SearchTree':
        """
        Read the output of :func:`rcerrt_ros.planning.plan.planner_data`.

        Raises:
            PlanFormatError: when the data is not such a tree.
        """
        if not isinstance(data, dict) or not isinstance(data.get('nodes'), list):
            raise PlanFormatError(
                f'{source}: not a search tree (expected an object with a "nodes" list)')
        try:
            ids = {int(node['id']): index for index, node in enumerate(data['nodes'])}
            means = np.array([[float(v) for v in node['mean']]
                              for node in data['nodes']]).reshape(-1, 3)
            parents = np.array([ids.get(int(node['parent']), -1) for node in data['nodes']],
                               dtype=int)
            types = tuple('' if node.get('action') is None else str(node['action']['type'])
                          for node in data['nodes'])
        except (KeyError, TypeError, ValueError) as error:
            raise PlanFormatError(f'{source}: malformed search tree: {error!r}') from error
        return cls(means, parents, types)

    @classmethod
    def load(cls, path: str | os.PathLike) -> 'SearchTree':
        """
        Read a search tree JSON file.

        Raises:
            PlanFormatError: when the file is missing, not JSON (GraphML is not read) or not a
                tree.
        """
        try:
            data = json.loads(Path(path).read_text(encoding='utf-8'))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise PlanFormatError(
                f'{path}: cannot read search tree (JSON expected): {error}') from error
        return cls.from_dict(data, str(path))


def node_depths(plan: Plan) -> list[int]:
    """Return the number of actions from the root to every node."""
    depths = [0] * len(plan.nodes)
    for node in plan.nodes:
        depth, current = 0, node
        while current.parent >= 0:
            depth += 1
            current = plan.nodes[current.parent]
        depths[node.id] = depth
    return depths


def branch_colours(plan: Plan) -> list[str]:
    """Colour of every node: that of its nearest ancestor-or-self sibling, or the trunk colour."""
    sibling_colour: dict[int, str] = {}
    for branch_point in sorted(plan.branch_points, key=lambda n: n.id):
        for child in branch_point.children:
            sibling_colour[child] = BRANCH_COLOURS[len(sibling_colour) % len(BRANCH_COLOURS)]
    colours = []
    for node in plan.nodes:
        current: PlanNode | None = node
        colour = TRUNK_COLOUR
        while current is not None:
            if current.id in sibling_colour:
                colour = sibling_colour[current.id]
                break
            current = plan.nodes[current.parent] if current.parent >= 0 else None
        colours.append(colour)
    return colours


def _halo(width: float) -> list:
    return [Stroke(linewidth=width, foreground='white', alpha=0.85), Normal()]


def _draw_tree(axes: Axes, tree: SearchTree) -> int:
    segments = [(tree.means[tree.parents[i], :2], tree.means[i, :2])
                for i in range(len(tree.means)) if tree.parents[i] >= 0]
    axes.add_collection(LineCollection(segments, colors=TREE_COLOUR, linewidths=0.8, zorder=1.2))
    axes.plot(tree.means[:, 0], tree.means[:, 1], linestyle='none', marker='o', markersize=2.0,
              color=TREE_COLOUR, zorder=1.25)
    return len(segments)


def _draw_edges(axes: Axes, plan: Plan) -> None:
    for node in plan.nodes:
        if node.parent < 0 or node.action is None:
            continue
        start, end = plan.nodes[node.parent].mean[:2], node.mean[:2]
        if np.linalg.norm(end - start) < 1e-9:
            continue
        axes.add_patch(FancyArrowPatch(start, end, arrowstyle='-|>', mutation_scale=11, shrinkA=2,
                                       shrinkB=4,
                                       color=ACTION_COLOURS[node.action.type], linewidth=2.0,
                                       zorder=7,
                                       path_effects=_halo(4.0)))


def _draw_joins(axes: Axes, plan: Plan, colours: list[str]) -> None:
    for node in plan.nodes:
        if node.join < 0:
            continue
        start, end = node.mean[:2], plan.nodes[node.join].mean[:2]
        if np.linalg.norm(end - start) < 1e-9:
            continue
        axes.add_patch(FancyArrowPatch(start, end, arrowstyle='->', mutation_scale=10, shrinkA=3,
                                       shrinkB=5,
                                       connectionstyle='arc3,rad=0.35', color=colours[node.id],
                                       linewidth=1.4,
                                       linestyle=(0, (1.5, 1.5)), zorder=7.5))


def _draw_markers(axes: Axes, plan: Plan, colours: list[str], node_ids: bool) -> None:
    root = plan.nodes[plan.root]
    axes.plot(*root.mean[:2], marker='o', markersize=9, color='white', markeredgecolor='black',
              markeredgewidth=1.5, zorder=9)
    axes.annotate('start', root.mean[:2], xytext=(8, 6), textcoords='offset points', fontsize=9,
                  fontweight='bold', color='#222222', zorder=10)
    for node in plan.nodes:
        x, y = node.mean[:2]
        colour = colours[node.id]
        if node.id != plan.root:
            axes.plot(x, y, marker='o', markersize=4.5, color=colour, markeredgecolor='white',
                      markeredgewidth=0.8, zorder=8)
        if node.is_sibling:
            axes.plot(x, y, marker='D', markersize=7, color=colour, markeredgecolor='black',
                      markeredgewidth=0.8, zorder=9)
        if node.join >= 0:
            axes.plot(x, y, marker='s', markersize=6.5, color='white', markeredgecolor=colour,
                      markeredgewidth=1.6, zorder=9)
        if node.is_goal:
            axes.plot(x, y, marker='*', markersize=17, color=GOAL_COLOUR, markeredgecolor='white',
                      markeredgewidth=1.0, zorder=9.5)
        if node_ids:
            axes.annotate(f'{node.id}', (x, y), xytext=(-4, -10), textcoords='offset points',
                          fontsize=7,
                          color='#333333', zorder=10, ha='right')
    for number, branch_point in enumerate(sorted(plan.branch_points, key=lambda n: n.id), start=1):
        x, y = branch_point.mean[:2]
        axes.plot(x, y, marker='o', markersize=15, color='none',
                  markeredgecolor=BRANCH_POINT_COLOUR,
                  markeredgewidth=2.8, zorder=9.2)
        axes.annotate(f'B{number}', (x, y), xytext=(7, 7), textcoords='offset points', fontsize=9,
                      fontweight='bold', color=BRANCH_TAG_COLOUR, zorder=10,
                      path_effects=_halo(2.5))


def _legend_handles(tree: SearchTree | None) -> list:
    handles: list = [Line2D([], [], color=ACTION_COLOURS[t], linewidth=2.0, label=t.name.lower())
                     for t in (ActionType.CONNECT, ActionType.GUARDED, ActionType.SLIDE)]
    handles += [
        Line2D([], [], color=TRUNK_COLOUR, linewidth=1.4, linestyle=(0, (1.5, 1.5)),
               label='merge: continue at'),
        Line2D([], [], color='white', marker='o', markersize=9, markeredgecolor='black',
               linestyle='none',
               label='start'),
        Line2D([], [], color='none', marker='o', markersize=12,
               markeredgecolor=BRANCH_POINT_COLOUR,
               markeredgewidth=2.5, linestyle='none', label='branch point'),
        Line2D([], [], color=BRANCH_COLOURS[0], marker='D', markersize=7, markeredgecolor='black',
               linestyle='none', label='sibling (branch)'),
        Line2D([], [], color='white', marker='s', markersize=6.5,
               markeredgecolor=BRANCH_COLOURS[1],
               markeredgewidth=1.6, linestyle='none', label='merge end'),
        Line2D([], [], color=GOAL_COLOUR, marker='*', markersize=13, linestyle='none',
               label='goal node'),
        Patch(facecolor=GOAL_COLOUR, alpha=0.3, edgecolor=GOAL_COLOUR, linestyle='--',
              label='goal region'),
        Line2D([], [], color=TRUNK_COLOUR, linewidth=0.8, alpha=0.7, label='gripper at particles'),
        Patch(facecolor=PAD_COLOUR, edgecolor='none', label='sensor pad'),
        Patch(facecolor=WALL_FACE, edgecolor=WALL_EDGE, label='wall'),
        Patch(facecolor=OBJECT_FACE, edgecolor=OBJECT_EDGE, label='object'),
    ]
    if tree is not None:
        handles.append(Line2D([], [], color=TREE_COLOUR, linewidth=1.2, label='search tree'))
    return handles


def _place_labels(axes: Axes, plan: Plan, colours: list[str]) -> list[BranchLabel]:
    """
    Per branch point.

    A block of event labels (one per sibling) with leader lines to the siblings.
    """
    placer = LabelPlacer(axes, np.array([n.mean[:2] for n in plan.nodes]))
    labels: list[BranchLabel] = []
    for number, branch_point in enumerate(sorted(plan.branch_points, key=lambda n: n.id), start=1):
        lines = [LabelLine(f'B{number} senses', BRANCH_TAG_COLOUR, header=True)]
        for child_id in branch_point.children:
            child = plan.nodes[child_id]
            text = signature_label(child.expected_signature.keys,
                                   child.expected_signature.travel_bin)
            lines.append(LabelLine(text, colours[child_id],
                                   (float(child.mean[0]), float(child.mean[1]))))
            labels.append(BranchLabel(branch_point.id, child_id, text, colours[child_id]))
        placer.place(branch_point.mean[:2], lines)
    return labels


def draw_plan(axes: Axes, plan: Plan, scenario: Scenario, tree: SearchTree | None = None,
              max_outlines: int = 8, node_ids: bool = False) -> PlanDrawing:
    """
    Draw a plan into ``axes`` (see the module docstring for what is drawn).

    The axes is positioned to fill its figure (title on top, legend below) before the labels are
    placed in display coordinates, so add nothing that moves it afterwards.

    Args:
        axes: Target axes; its figure must have a canvas (e.g. from :func:`new_figure`).
        plan: The plan.
        scenario: Its scenario (world, gripper, goal).
        tree: Optional search tree to draw underneath.
        max_outlines: Gripper outlines per node at most (particles subsampled evenly).
        node_ids: Write each node's id beside its mean.

    Returns:
        What was drawn, among it one :class:`BranchLabel` per sibling.
    """
    drawing = PlanDrawing()
    setup_world_axes(axes, scenario)
    if tree is not None:
        drawing.tree_edges = _draw_tree(axes, tree)
    draw_bodies(axes, scenario)
    draw_goal(axes, scenario)
    colours = branch_colours(plan)
    drawing.node_colours = colours
    depths = node_depths(plan)
    deepest = max(depths)
    for node in sorted(plan.nodes, key=lambda n: depths[n.id]):
        configs = subsample(node.particles, max_outlines)
        alpha = fade(depths[node.id], deepest + 1, 0.08, 0.35)
        draw_grippers(axes, scenario, configs, colours[node.id], alpha=alpha,
                      zorder=3 + 0.01 * depths[node.id])
        drawing.outlines += len(configs)
    _draw_edges(axes, plan)
    _draw_joins(axes, plan, colours)
    _draw_markers(axes, plan, colours, node_ids)
    siblings = sum(len(b.children) for b in plan.branch_points)
    theta_std = float(np.sqrt(max(plan.nodes[plan.root].covariance[2, 2], 0.0)))
    title = (f'{plan.planner.upper()} plan, scenario "{scenario.name}": {len(plan.nodes)} nodes, '
             f'{len(plan.branch_points)} branch points, {siblings} branches '
             f'(start orientation std {theta_std:.2f} rad)')
    layout_world_axes(axes, scenario, _legend_handles(tree), title)
    drawing.branch_labels = _place_labels(axes, plan, colours)
    return drawing


def plan_figure(plan: Plan, scenario: Scenario, size: tuple[int, int] = (1200, 1000),
                tree: SearchTree | None = None, max_outlines: int = 8,
                node_ids: bool = False) -> tuple[Figure, PlanDrawing]:
    """
    Return a new figure of exactly ``size`` pixels with the plan drawn in it.

    Args:
        plan: The plan.
        scenario: Its scenario.
        size: ``(width, height)`` [px].
        tree: Optional search tree.
        max_outlines: Gripper outlines per node at most.
        node_ids: Write each node's id beside its mean.

    Raises:
        RenderError: on a bad size.
    """
    figure = new_figure(size)
    drawing = draw_plan(figure.add_subplot(), plan, scenario, tree, max_outlines, node_ids)
    return figure, drawing


def render_plan(plan: Plan, scenario: Scenario, path: str | os.PathLike,
                size: tuple[int, int] = (1200, 1000),
                tree: SearchTree | dict | None = None, max_outlines: int = 8,
                node_ids: bool = False,
                compact: bool = False) -> Path:
    """
    Write the picture of a plan as PNG.

    Args:
        plan: The plan.
        scenario: Its scenario.
        path: Output PNG file.
        size: ``(width, height)`` [px], honoured exactly.
        tree: Optional search tree, as :class:`SearchTree` or the dict of ``planner_data``.
        max_outlines: Gripper outlines per node at most (particles subsampled evenly).
        node_ids: Write each node's id beside its mean.
        compact: Write a 256-colour PNG (about a quarter of the size).

    Returns:
        The path written.

    Raises:
        RenderError: on a bad size or an unwritable path.
        PlanFormatError: on a malformed tree.
    """
    if isinstance(tree, dict):
        tree = SearchTree.from_dict(tree)
    figure, _ = plan_figure(plan, scenario, size, tree, max_outlines, node_ids)
    return save_figure(figure, path, compact)
