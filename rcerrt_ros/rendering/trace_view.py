"""
Picture (PNG) and animation (GIF) of one simulated execution, from its :class:`ExecutionTrace`.

The trace is ground truth (:mod:`rcerrt_ros.execution.trace`): the true gripper path, the contact
events with the true pose at which the detector reported them, and the executor's branch decisions.

The picture shows the world and the goal region; the true path of the gripper (palm centre),
coloured by the type of the primitive being executed (connect, guarded, slide, as in the plan
picture); the gripper outline every few samples, faded from the start to the end, with a dashed
outline at the start and a bold one at the end (green on success, red on failure); every contact
event where it happened, on the face of the sensor pad that sensed it (filled: contact made, with
an arrow along the sensed normal; hollow: contact lost); and every branch decision as a label
(branch point, chosen child and the event that chose it) at the pose where it was taken; every
replan (an event no branch matched, then a new plan) as a diamond with the event that caused it.

The animation replays the same execution: the gripper at its true pose, the path so far, the
events so far, and the decisions taken so far in a box in the corner.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path
import textwrap
from typing import Any

from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import FancyArrowPatch, Patch
import numpy as np
from PIL import Image
from rcerrt_ros.execution.trace import ExecutionTrace, TraceFormatError
from rcerrt_ros.planning.forward_model import ActionType
from rcerrt_ros.planning.geometry import rotate_vectors
from rcerrt_ros.planning.scenario import Scenario
from rcerrt_ros.rendering.canvas import (draw_bodies, draw_goal, draw_grippers, fade, GOAL_COLOUR,
                                         LabelLine, LabelPlacer, layout_world_axes, new_figure,
                                         OBJECT_EDGE, OBJECT_FACE, PAD_COLOUR, RenderError,
                                         save_figure, setup_world_axes, signature_label, WALL_EDGE,
                                         WALL_FACE)
from rcerrt_ros.rendering.plan_view import (ACTION_COLOURS, BRANCH_COLOURS, BRANCH_POINT_COLOUR,
                                            BRANCH_TAG_COLOUR)

#: Path colour outside any primitive (before the first, after the last).
IDLE_COLOUR = '#9e9e9e'
OUTLINE_COLOUR = '#37474f'
EVENT_COLOUR = '#d81b60'
FAILURE_COLOUR = '#c62828'
REPLAN_COLOUR = '#6a1b9a'
#: Outlines drawn along the path when no spacing is given.
DEFAULT_OUTLINES = 36
#: Length of the drawn normal arrow of a contact event [m].
NORMAL_LENGTH = 0.12


@dataclass
class TraceDrawing:
    """
    What :func:`draw_trace` drew, for callers and tests.

    Attributes:
        outlines: Number of gripper outlines along the path (start and end included).
        events_made: Contact events with contact made drawn.
        events_lost: Contact events with contact lost drawn.
        decisions: One label per branch decision, e.g. ``node 4 -> 6: left_fingertip.tip``.
        replans: One label per replan, e.g. ``replan 1: new plan: left_fingertip.outer``.
    """

    outlines: int = 0
    events_made: int = 0
    events_lost: int = 0
    decisions: list[str] = field(default_factory=list)
    replans: list[str] = field(default_factory=list)


def as_trace(trace: ExecutionTrace | dict) -> ExecutionTrace:
    """
    Return an :class:`ExecutionTrace` from itself or its JSON document.

    Raises:
        TraceFormatError: for a document that is not a trace.
    """
    return trace if isinstance(trace, ExecutionTrace) else ExecutionTrace.from_dict(trace)


def pose_array(trace: ExecutionTrace) -> np.ndarray:
    """
    ``(M, 4)`` rows ``t, x, y, theta`` of the true poses.

    Raises:
        TraceFormatError: when the trace has no poses or a row is not four finite numbers.
    """
    try:
        poses = np.asarray(trace.poses, dtype=float).reshape(-1, 4)
    except ValueError as error:
        raise TraceFormatError(
            f'execution trace poses must be [t, x, y, theta] rows: {error}') from error
    if len(poses) == 0:
        raise TraceFormatError('execution trace has no poses')
    if not np.all(np.isfinite(poses)):
        raise TraceFormatError('execution trace poses hold non-finite numbers')
    return poses


def _action_colours(trace: ExecutionTrace, times: np.ndarray) -> list[str]:
    """Colour of each sample: the type of the primitive started last at or before it."""
    starts = sorted((float(a['t']), str(a.get('type', ''))) for a in trace.actions)
    end = float(trace.outcome.get('sim_time', times[-1])) if trace.outcome else float(times[-1])
    colours = []
    index = -1
    for t in times:
        while index + 1 < len(starts) and starts[index + 1][0] <= t:
            index += 1
        name = starts[index][1].upper() if index >= 0 and t <= end else ''
        colours.append(ACTION_COLOURS[ActionType[name]] if name in ActionType.__members__
                       else IDLE_COLOUR)
    return colours


def outline_indices(poses: np.ndarray, every: int | None = None,
                    count: int = DEFAULT_OUTLINES) -> np.ndarray:
    """
    Return the samples at which to draw the gripper outline.

    Args:
        poses: ``(M, 4)`` rows ``t, x, y, theta``.
        every: Every this many samples; None spreads ``count`` outlines evenly over the travelled
            distance (translation plus 0.5 m per radian), so that pauses do not pile outlines up.
        count: Outlines wanted when ``every`` is None.

    Returns:
        Sorted sample indices, the first and the last included.
    """
    last = len(poses) - 1
    if every is not None:
        indices = set(range(0, last + 1, max(1, int(every))))
    else:
        steps = np.linalg.norm(np.diff(poses[:, 1:3], axis=0),
                               axis=1) + 0.5 * np.abs(np.diff(poses[:, 3]))
        travel = np.concatenate([[0.0], np.cumsum(steps)])
        marks = np.linspace(0.0, travel[-1], max(2, count))
        indices = set(np.searchsorted(travel, marks, side='left').clip(0, last).tolist())
    return np.array(sorted(indices | {0, last}), dtype=int)


def event_point(scenario: Scenario, event: dict[str, Any]) -> tuple[np.ndarray, np.ndarray] | None:
    """
    Where a contact event happened, and its normal, in the world frame.

    The point is on the face of the event's sensor pad that the sensed force points into (the
    pad's support point opposite to the normal), at the true pose stored with the event.

    Returns:
        ``(point, normal)`` world-frame arrays, or None when the event names no known sensor or
        carries no pose.
    """
    try:
        sensor = scenario.gripper.sensor(str(event['sensor']))
        pose = np.asarray(event['pose'], dtype=float).reshape(3)
        normal = np.asarray(event.get('normal', [0.0, 0.0]), dtype=float).reshape(2)
    except (KeyError, TypeError, ValueError):
        return None
    vertices = sensor.polygon.vertices
    centre = sensor.origin
    length = float(np.linalg.norm(normal))
    if length > 1e-9:
        direction = -normal / length
        reach = float(np.max((vertices - centre) @ direction))
        local = centre + direction * reach
    else:
        local = centre
    world_normal = rotate_vectors(np.array(pose[2]), normal)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    point = pose[:2] + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])
    return point, world_normal


def decision_label(decision: dict[str, Any]) -> tuple[str, str]:
    """
    Header and event text of a branch decision.

    E.g. ``('node 4 -> 6', 'left_fingertip.tip')``.
    """
    keys = decision.get('keys') or []
    return (f'node {decision.get("node", "?")} \u2192 {decision.get("child", "?")}',
            signature_label(keys))


def _title(trace: ExecutionTrace) -> str:
    outcome = trace.outcome or {}
    state = str(outcome.get('state', 'unknown'))
    parts = [
        f'Execution of the {trace.planner.upper()} plan, scenario "{trace.scenario}", seed '
        f'{trace.seed}: {state}']
    if 'sim_time' in outcome:
        parts.append(f'{float(outcome["sim_time"]):.1f} s')
    error = outcome.get('pose_error')
    if error is not None and len(error) == 3:
        parts.append('final error ({:+.3f}, {:+.3f}, {:+.3f})'.format(*(float(v) for v in error)))
    title = ', '.join(parts)
    if not outcome.get('success', False) and outcome.get('error_name') not in (None, 'NONE'):
        lines = textwrap.wrap(f'{outcome["error_name"]}: {outcome.get("error_msg", "")}', 140,
                              max_lines=2, placeholder=' ...')
        title += ''.join(f'\n{line}' for line in lines)
    return title


def replan_label(replan: dict[str, Any], number: int) -> tuple[str, str]:
    """
    Header and event text of a replan.

    E.g. ``('replan 1: new plan', 'left_fingertip.outer')``.
    """
    outcome = 'new plan' if replan.get('status') == 'exact_solution' else 'failed'
    return f'replan {number}: {outcome}', signature_label(replan.get('sensed') or [])


def _legend_handles(replans: bool = False) -> list:
    handles: list = [Line2D([], [], color=ACTION_COLOURS[t], linewidth=2.0,
                            label=f'path: {t.name.lower()}')
                     for t in (ActionType.CONNECT, ActionType.GUARDED, ActionType.SLIDE)]
    handles += [
        Line2D([], [], color=IDLE_COLOUR, linewidth=2.0, label='path: idle'),
        Line2D([], [], color=OUTLINE_COLOUR, linewidth=0.8, alpha=0.7,
               label='gripper (true pose)'),
        Line2D([], [], color='black', linewidth=1.0, linestyle=(0, (3, 2)), label='true start'),
        Line2D([], [], color=GOAL_COLOUR, linewidth=1.6, label='end (success)'),
        Line2D([], [], color=FAILURE_COLOUR, linewidth=1.6, label='end (failure)'),
        Line2D([], [], color=EVENT_COLOUR, marker='o', markersize=7, markeredgecolor='white',
               linestyle='none',
               label='contact made (normal)'),
        Line2D([], [], color='none', marker='o', markersize=10, markeredgecolor=EVENT_COLOUR,
               markeredgewidth=1.5,
               linestyle='none', label='contact lost'),
        Line2D([], [], color='none', marker='o', markersize=12,
               markeredgecolor=BRANCH_POINT_COLOUR,
               markeredgewidth=2.5, linestyle='none', label='branch decision'),
    ]
    if replans:
        handles.append(Line2D([], [], color='none', marker='D', markersize=10,
                              markeredgecolor=REPLAN_COLOUR,
                              markeredgewidth=2.5, linestyle='none', label='replan'))
    handles += [
        Patch(facecolor=GOAL_COLOUR, alpha=0.3, edgecolor=GOAL_COLOUR, linestyle='--',
              label='goal region'),
        Patch(facecolor=PAD_COLOUR, edgecolor='none', label='sensor pad'),
        Patch(facecolor=WALL_FACE, edgecolor=WALL_EDGE, label='wall'),
        Patch(facecolor=OBJECT_FACE, edgecolor=OBJECT_EDGE, label='object'),
    ]
    return handles


def _path_collection(poses: np.ndarray, colours: list[str],
                     linewidth: float = 2.2) -> LineCollection:
    points = poses[:, 1:3]
    segments = np.stack([points[:-1], points[1:]],
                        axis=1) if len(points) > 1 else np.zeros((0, 2, 2))
    return LineCollection(segments, colors=colours[1:] or 'none', linewidths=linewidth, zorder=7,
                          capstyle='round', joinstyle='round')


def _end_colour(trace: ExecutionTrace) -> str:
    return GOAL_COLOUR if (trace.outcome or {}).get('success', False) else FAILURE_COLOUR


def _draw_events(axes: Axes, scenario: Scenario, events: list[dict[str, Any]],
                 drawing: TraceDrawing) -> None:
    for event in events:
        located = event_point(scenario, event)
        if located is None:
            continue
        point, normal = located
        if event.get('in_contact', True):
            axes.plot(*point, marker='o', markersize=7, color=EVENT_COLOUR,
                      markeredgecolor='white',
                      markeredgewidth=0.8, zorder=9)
            if np.linalg.norm(normal) > 1e-9:
                tip = point + NORMAL_LENGTH * normal / np.linalg.norm(normal)
                axes.add_patch(FancyArrowPatch(point, tip, arrowstyle='-|>', mutation_scale=9,
                                               color=EVENT_COLOUR,
                                               linewidth=1.3, shrinkA=0, shrinkB=0, zorder=8.9))
            drawing.events_made += 1
        else:
            axes.plot(*point, marker='o', markersize=11, color='white',
                      markeredgecolor=EVENT_COLOUR,
                      markeredgewidth=1.5, zorder=8.8)
            drawing.events_lost += 1


def draw_trace(axes: Axes, trace: ExecutionTrace, scenario: Scenario,
               outline_every: int | None = None) -> TraceDrawing:
    """
    Draw one execution into ``axes`` (see the module docstring for what is drawn).

    The axes is positioned to fill its figure (title on top, legend below) before the decision
    labels are placed in display coordinates, so add nothing that moves it afterwards.

    Args:
        axes: Target axes; its figure must have a canvas (e.g. from :func:`new_figure`).
        trace: The execution trace.
        scenario: The scenario it ran in.
        outline_every: Draw the gripper every this many samples (None: about 36 outlines spread
            over the travelled distance).

    Returns:
        What was drawn.

    Raises:
        TraceFormatError: when the trace has no usable poses.
    """
    drawing = TraceDrawing()
    poses = pose_array(trace)
    setup_world_axes(axes, scenario)
    draw_bodies(axes, scenario)
    draw_goal(axes, scenario)
    indices = outline_indices(poses, outline_every)
    for rank, index in enumerate(indices[1:-1], start=1):
        draw_grippers(axes, scenario, poses[index, 1:][None, :], OUTLINE_COLOUR,
                      alpha=fade(rank, len(indices), 0.08, 0.45), zorder=3 + 0.001 * rank)
    draw_grippers(axes, scenario, poses[0, 1:][None, :], 'black', alpha=0.8, linewidth=1.0,
                  zorder=4,
                  linestyle=(0, (3, 2)), pad_alpha=0.5)
    draw_grippers(axes, scenario, poses[-1, 1:][None, :], _end_colour(trace), alpha=1.0,
                  linewidth=1.6, zorder=4.1,
                  pad_alpha=0.9)
    drawing.outlines = len(indices)
    axes.add_collection(_path_collection(poses, _action_colours(trace, poses[:, 0])))
    axes.plot(*poses[0, 1:3], marker='o', markersize=9, color='white', markeredgecolor='black',
              markeredgewidth=1.5, zorder=9.5)
    axes.plot(*poses[-1, 1:3], marker='*', markersize=17, color=_end_colour(trace),
              markeredgecolor='white',
              markeredgewidth=1.0, zorder=9.5)
    _draw_events(axes, scenario, trace.contact_events, drawing)
    decision_poses = []
    for decision in trace.branch_decisions:
        pose = decision.get('pose')
        if pose is None or len(pose) < 2:
            continue
        axes.plot(float(pose[0]), float(pose[1]), marker='o', markersize=15, color='none',
                  markeredgecolor=BRANCH_POINT_COLOUR, markeredgewidth=2.8, zorder=9.2)
        decision_poses.append((decision, (float(pose[0]), float(pose[1]))))
    replan_poses = []
    for number, replan in enumerate(trace.replans, start=1):
        pose = replan.get('pose')
        if pose is None or len(pose) < 2:
            continue
        axes.plot(float(pose[0]), float(pose[1]), marker='D', markersize=13, color='none',
                  markeredgecolor=REPLAN_COLOUR, markeredgewidth=2.8, zorder=9.3)
        replan_poses.append((replan_label(replan, number), (float(pose[0]), float(pose[1]))))
    layout_world_axes(axes, scenario, _legend_handles(bool(trace.replans)), _title(trace))
    points = [p for _, p in decision_poses] + [p for _, p in replan_poses]
    obstacles = np.concatenate([poses[[0, -1], 1:3], np.array(points).reshape(-1, 2)])
    placer = LabelPlacer(axes, obstacles)
    for number, (decision, point) in enumerate(decision_poses):
        header, event = decision_label(decision)
        colour = BRANCH_COLOURS[number % len(BRANCH_COLOURS)]
        placer.place(point,
                     [LabelLine(header, BRANCH_TAG_COLOUR, header=True),
                      LabelLine(event, colour, point)])
        drawing.decisions.append(f'{header}: {event}')
    for (header, event), point in replan_poses:
        placer.place(point,
                     [LabelLine(header, REPLAN_COLOUR, header=True),
                      LabelLine(event, REPLAN_COLOUR, point)])
        drawing.replans.append(f'{header}: {event}')
    return drawing


def trace_figure(trace: ExecutionTrace, scenario: Scenario, size: tuple[int, int] = (1200, 1000),
                 outline_every: int | None = None) -> tuple[Figure, TraceDrawing]:
    """
    Return a new figure of exactly ``size`` pixels with the execution drawn in it.

    Raises:
        RenderError: on a bad size.
        TraceFormatError: when the trace has no usable poses.
    """
    figure = new_figure(size)
    drawing = draw_trace(figure.add_subplot(), trace, scenario, outline_every)
    return figure, drawing


class _HoldingPillowWriter(PillowWriter):
    """
    The Pillow GIF writer.

    Showing the last frame for ``hold`` seconds instead of one frame time.
    """

    def __init__(self, fps: float, hold: float) -> None:
        super().__init__(fps=fps)
        self.hold = hold

    def grab_frame(self, **savefig_kwargs: Any) -> None:
        """
        Grab a frame and reduce it to its own 255-colour palette.

        Octree: fast, keeps the style colours.
        """
        super().grab_frame(**savefig_kwargs)
        self._frames[-1] = self._frames[-1].convert('RGB').quantize(
            colors=255, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)

    def finish(self) -> None:
        """Write the GIF (called by :meth:`Animation.save`)."""
        frame_time = int(round(1000 / self.fps))
        durations = [frame_time] * (len(self._frames)
                                    - 1) + [max(frame_time, int(round(1000 * self.hold)))]
        self._frames[0].save(self.outfile, save_all=True, append_images=self._frames[1:],
                             duration=durations,
                             loop=0)


class _Backdrop(Artist):
    """
    Copies a rendered picture of the same size into the renderer's buffer.

    Cheaper than an image.
    """

    def __init__(self, region: Any) -> None:
        super().__init__()
        self.region = region
        self.set_zorder(-10)

    def draw(self, renderer: Any) -> None:
        """Restore the stored pixels."""
        renderer.restore_region(self.region)


def _background(trace: ExecutionTrace, scenario: Scenario, poses: np.ndarray,
                size: tuple[int, int]) -> tuple[Any, Figure, Axes]:
    """Render the static part of every frame once; return it and the layout it was drawn with."""
    figure = new_figure(size)
    axes = figure.add_subplot()
    setup_world_axes(axes, scenario)
    draw_bodies(axes, scenario)
    draw_goal(axes, scenario)
    axes.add_collection(_path_collection(poses, [IDLE_COLOUR] * len(poses),
                                         linewidth=1.0)).set_alpha(0.35)
    layout_world_axes(axes, scenario, _legend_handles(), _title(trace))
    figure.canvas.draw()
    return figure.canvas.copy_from_bbox(figure.bbox), figure, axes


def _overlay_axes(figure: Any, static_axes: Any) -> Any:
    """Return a transparent axes over ``static_axes``: the same position, limits and aspect."""
    axes = figure.add_axes(static_axes.get_position())
    axes.set_xlim(static_axes.get_xlim())
    axes.set_ylim(static_axes.get_ylim())
    axes.set_aspect('equal', adjustable='box')
    axes.set_axis_off()
    axes.patch.set_alpha(0.0)
    return axes


def _timed_marks(trace: ExecutionTrace, scenario: Scenario) -> tuple[list, list, list]:
    """
    Return the marks an animation shows once their time has come.

    Returns:
        The contact events ``(t, made, point)``, the branch decisions ``(t, label)`` in time order
        and the branch points ``(t, (x, y))``.
    """
    located = [(float(e.get('t', 0.0)), bool(e.get('in_contact', True)), event_point(scenario, e))
               for e in trace.contact_events]
    events = [(t, made_contact, where[0]) for t, made_contact,
              where in located if where is not None]
    decisions = sorted(((float(d.get('t', 0.0)), decision_label(d))
                        for d in trace.branch_decisions),
                       key=lambda item: item[0])
    decision_points = [(float(d.get('t', 0.0)), (float(d['pose'][0]), float(d['pose'][1])))
                       for d in trace.branch_decisions if d.get('pose') is not None
                       and len(d['pose']) >= 2]
    return events, decisions, decision_points


def animate_trace(trace: ExecutionTrace, scenario: Scenario, path: str | os.PathLike,
                  size: tuple[int, int] = (1200, 1000), frames: int = 60, fps: float = 12.0,
                  hold: float = 2.0) -> Path:
    """
    Write an animated GIF replaying the execution (matplotlib animation, Pillow writer).

    The static part (world, goal, faint full path, title, legend) is rendered once and copied into
    every frame under a transparent axes of the same position and limits holding the moving parts.

    Args:
        trace: The execution trace.
        scenario: The scenario it ran in.
        path: Output GIF file.
        size: ``(width, height)`` [px] of every frame, honoured exactly.
        frames: Frames spread evenly over the samples (at least 2).
        fps: Frames per second.
        hold: Seconds the last frame is shown.

    Returns:
        The path written.

    Raises:
        RenderError: on a bad size, frame count or rate, or an unwritable path.
        TraceFormatError: when the trace has no usable poses.
    """
    if not 2 <= int(
            frames) <= 2000 or not 0.5 <= float(fps) <= 60.0 or not 0.0 <= float(hold) <= 60.0:
        raise RenderError(f'frames must be in [2, 2000], fps in [0.5, 60] and hold in [0, 60] s, '
                          f'got {frames}, {fps} and {hold}')
    poses = pose_array(trace)
    background, static_figure, static_axes = _background(trace, scenario, poses, size)
    figure = new_figure(size)
    figure.add_artist(_Backdrop(background))
    axes = _overlay_axes(figure, static_axes)
    colours = _action_colours(trace, poses[:, 0])
    path_so_far = axes.add_collection(_path_collection(poses[:1], colours[:1]))
    parts, pads = scenario.gripper.world_polygons(poses[0, 1:])
    body = axes.add_collection(PolyCollection(parts, closed=True, facecolors='none',
                                              edgecolors=OUTLINE_COLOUR,
                                              linewidths=1.4, zorder=8))
    pad_fill = axes.add_collection(PolyCollection(pads, closed=True, facecolors=PAD_COLOUR,
                                                  edgecolors='none',
                                                  zorder=8.1))
    made, = axes.plot([], [], linestyle='none', marker='o', markersize=7, color=EVENT_COLOUR,
                      markeredgecolor='white', zorder=9)
    lost, = axes.plot([], [], linestyle='none', marker='o', markersize=11, color='white',
                      markeredgecolor=EVENT_COLOUR, markeredgewidth=1.5, zorder=8.8)
    rings, = axes.plot([], [], linestyle='none', marker='o', markersize=15, color='none',
                       markeredgecolor=BRANCH_POINT_COLOUR, markeredgewidth=2.8, zorder=9.2)
    status = axes.text(0.01, 0.99, '', transform=axes.transAxes, ha='left', va='top', fontsize=9,
                       zorder=12,
                       family='monospace', bbox={'boxstyle': 'round,pad=0.4', 'facecolor': 'white',
                                                 'edgecolor': '#999999', 'alpha': 0.9})
    events, decisions, decision_points = _timed_marks(trace, scenario)
    samples = np.unique(np.linspace(0, len(poses) - 1, int(frames)).round().astype(int))
    last = len(poses) - 1

    def update(index: int) -> list:
        now = poses[index, 0]
        path_so_far.set_segments(np.stack([poses[:index, 1:3], poses[1:index + 1, 1:3]], axis=1)
                                 if index > 0 else np.zeros((0, 2, 2)))
        path_so_far.set_colors(colours[1:index + 1] or ['none'])
        parts_now, pads_now = scenario.gripper.world_polygons(poses[index, 1:])
        body.set_verts(parts_now)
        pad_fill.set_verts(pads_now)
        body.set_edgecolor(_end_colour(trace) if index == last else OUTLINE_COLOUR)
        for line, wanted in ((made, True), (lost, False)):
            points = np.array([p for t, m, p in events if m is wanted and t <= now]).reshape(-1, 2)
            line.set_data(points[:, 0], points[:, 1])
        passed = np.array([p for t, p in decision_points if t <= now]).reshape(-1, 2)
        rings.set_data(passed[:, 0], passed[:, 1])
        taken = [f'{header}: {event}' for t, (header, event) in decisions if t <= now]
        status.set_text('\n'.join([f't = {now:6.2f} s'] + taken))
        return [path_so_far, body, pad_fill, made, lost, rings, status]

    animation = FuncAnimation(figure, update, frames=[int(i) for i in samples], blit=False,
                              repeat=False)
    target = Path(path)
    try:
        animation.save(target, writer=_HoldingPillowWriter(fps, hold), dpi=figure.dpi)
    except OSError as error:
        raise RenderError(
            f'{target}: cannot write animation: {error.strerror or error}') from error
    return target


def render_trace(trace: ExecutionTrace | dict, scenario: Scenario, path: str | os.PathLike,
                 size: tuple[int, int] = (1200, 1000), gif_path: str | os.PathLike | None = None,
                 outline_every: int | None = None, compact: bool = False, gif_frames: int = 60,
                 gif_fps: float = 12.0) -> Path:
    """
    Write the picture of one execution as PNG, and optionally its animation as GIF.

    Args:
        trace: The execution trace, or its JSON document.
        scenario: The scenario it ran in.
        path: Output PNG file.
        size: ``(width, height)`` [px] of the picture and of every GIF frame, honoured exactly.
        gif_path: Also write the animation here.
        outline_every: Gripper outline every this many samples (None: about 36 by distance).
        compact: Write a 256-colour PNG (about a quarter of the size).
        gif_frames: Frames of the animation.
        gif_fps: Frames per second of the animation.

    Returns:
        The PNG path written.

    Raises:
        RenderError: on a bad size or an unwritable path.
        TraceFormatError: on a malformed trace.
    """
    trace = as_trace(trace)
    figure, _ = trace_figure(trace, scenario, size, outline_every)
    written = save_figure(figure, path, compact)
    if gif_path is not None:
        animate_trace(trace, scenario, gif_path, size, gif_frames, gif_fps)
    return written
