"""
Figures of an exact pixel size, and the drawing shared by every picture: world, gripper, goal.

Figures are plain :class:`matplotlib.figure.Figure` objects on an Agg canvas: no pyplot, no
display, no global backend switch. The picture is laid out for 1200 x 1000 pixels and scaled as a
whole (fonts, line widths, markers) to the requested size, so that a small picture looks like a
shrunk large one.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
import os
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, Polygon as PolygonPatch, Rectangle
from matplotlib.patheffects import Normal, Stroke
from matplotlib.text import Text
from matplotlib.transforms import Bbox
import numpy as np
from PIL import Image
from rcerrt_ros.exceptions import RcerrtError
from rcerrt_ros.planning.scenario import Scenario

#: The size the layout is designed for [px]; other sizes scale it.
BASE_SIZE = (1200, 1000)
#: Dots per inch at the base size.
BASE_DPI = 100.0
#: Smallest and largest accepted picture side [px].
MIN_SIDE, MAX_SIDE = 64, 8000

WALL_FACE, WALL_EDGE = '#b4b4b4', '#7a7a7a'
OBJECT_FACE, OBJECT_EDGE = '#e53935', '#8e0000'
PAD_COLOUR = '#1e63d6'
GOAL_COLOUR = '#2e7d32'
#: Bodies with this name are drawn as the object to grasp, all others as walls.
OBJECT_NAME = 'object'


class RenderError(RcerrtError):
    """A picture cannot be made: bad size, unreadable input, unwritable output."""


def check_size(size: tuple[int, int]) -> tuple[int, int]:
    """
    Validate a picture size.

    Args:
        size: ``(width, height)`` in pixels.

    Returns:
        The size as two ints.

    Raises:
        RenderError: when a side is not an integer in ``[MIN_SIDE, MAX_SIDE]``.
    """
    try:
        width, height = (int(v) for v in size)
    except (TypeError, ValueError):
        raise RenderError(f'size must be (width, height) in pixels, got {size!r}') from None
    for name, value, raw in (('width', width, size[0]), ('height', height, size[1])):
        if value != raw or not MIN_SIDE <= value <= MAX_SIDE:
            raise RenderError(
                f'{name} must be an integer between {MIN_SIDE} and {MAX_SIDE} pixels, got {raw}')
    return width, height


def new_figure(size: tuple[int, int]) -> Figure:
    """
    Return a figure on an Agg canvas that renders to exactly ``size`` pixels (no layout engine).

    Args:
        size: ``(width, height)`` in pixels.

    Raises:
        RenderError: on a bad size.
    """
    width, height = check_size(size)
    scale = min(width / BASE_SIZE[0], height / BASE_SIZE[1])
    dpi = BASE_DPI * scale
    # Agg truncates figsize * dpi to whole pixels: a quarter pixel more keeps the exact size.
    figure = Figure(figsize=((width + 0.25) / dpi, (height + 0.25) / dpi), dpi=dpi)
    FigureCanvasAgg(figure)
    return figure


def save_figure(figure: Figure, path: str | os.PathLike, compact: bool = False) -> Path:
    """
    Write a figure as PNG at its own dpi (hence at its exact pixel size).

    Args:
        figure: The figure.
        path: Output file.
        compact: Reduce to 256 colours (octree, no dithering): about a quarter of the size, with
            the style colours kept.

    Raises:
        RenderError: when the file cannot be written.
    """
    target = Path(path)
    try:
        if not compact:
            figure.savefig(target, dpi=figure.dpi, format='png', facecolor='white')
            return target
        figure.canvas.draw()
        image = Image.frombuffer('RGBA', figure.canvas.get_width_height(),
                                 figure.canvas.buffer_rgba(), 'raw',
                                 'RGBA', 0, 1).convert('RGB')
        image.quantize(colors=256, method=Image.Quantize.FASTOCTREE,
                       dither=Image.Dither.NONE).save(target, format='PNG', optimize=True)
    except OSError as error:
        raise RenderError(f'{target}: cannot write picture: {error.strerror or error}') from error
    return target


def world_limits(scenario: Scenario, margin: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box of all world bodies and the configuration bounds, plus ``margin`` [m]."""
    points = [body.vertices for body in scenario.world.bodies]
    points.append(np.array([scenario.world.bounds_min, scenario.world.bounds_max]))
    stacked = np.concatenate(points)
    return stacked.min(axis=0) - margin, stacked.max(axis=0) + margin


def setup_world_axes(axes: Axes, scenario: Scenario) -> None:
    """
    Equal aspect, the world's extent, light grid, axis labels in metres.

    :func:`layout_world_axes` positions the axes and fixes the limits once the content is known.
    """
    lower, upper = world_limits(scenario)
    axes.set_xlim(lower[0], upper[0])
    axes.set_ylim(lower[1], upper[1])
    axes.set_aspect('equal', adjustable='box')
    axes.set_xlabel('x [m]')
    axes.set_ylabel('y [m]')
    axes.grid(True, color='#ececec', linewidth=0.6, zorder=0)
    axes.set_axisbelow(True)
    axes.tick_params(labelsize=8, colors='#555555')
    for spine in axes.spines.values():
        spine.set_color('#bbbbbb')


def layout_world_axes(axes: Axes, scenario: Scenario, legend_handles: list, title: str) -> None:
    """
    Title on top, legend below, and the equal-aspect world view filling the rest of the figure.

    The margins are fixed in points (so they scale with the picture); the legend's columns are
    reduced until it fits the width. The x or y limits are widened beyond the world's extent so
    that the view fills its box exactly; afterwards they are fixed, so artists added later
    (labels) do not move the view.
    """
    figure = axes.get_figure(root=True)
    renderer = figure.canvas.get_renderer()
    points = figure.dpi / 72.0
    width, height = figure.bbox.width, figure.bbox.height
    legend = None
    for columns in (8, 6, 5, 4, 3, 2, 1):
        if legend is not None:
            legend.remove()
        legend = figure.legend(handles=legend_handles, loc='lower center',
                               bbox_to_anchor=(0.5, 0.0),
                               ncol=columns, fontsize=8.5, frameon=False, handlelength=2.2,
                               columnspacing=1.4,
                               borderaxespad=0.3)
        if legend.get_window_extent(renderer).width <= width - 8 * points:
            break
    left, right, top = 50 * points, 10 * points, (12 + 14 * (title.count('\n') + 1)) * points
    bottom = legend.get_window_extent(renderer).height + 36 * points
    box_width, box_height = max(width - left - right, 10.0), max(height - top - bottom, 10.0)
    axes.set_position((left / width, bottom / height, box_width / width, box_height / height))
    axes.set_title(title, fontsize=11)
    (x0, y0), (x1, y1) = world_limits(scenario)
    ratio = box_height / box_width
    if (y1 - y0) / (x1 - x0) < ratio:
        middle, half = (y0 + y1) / 2.0, (x1 - x0) * ratio / 2.0
        y0, y1 = middle - half, middle + half
    else:
        middle, half = (x0 + x1) / 2.0, (y1 - y0) / ratio / 2.0
        x0, x1 = middle - half, middle + half
    axes.set_xlim(x0, x1)
    axes.set_ylim(y0, y1)


def draw_bodies(axes: Axes, scenario: Scenario) -> None:
    """World polygons: walls grey, the object red."""
    for body in scenario.world.bodies:
        is_object = body.name == OBJECT_NAME
        axes.add_patch(PolygonPatch(body.vertices, closed=True, zorder=2,
                                    facecolor=OBJECT_FACE if is_object else WALL_FACE,
                                    edgecolor=OBJECT_EDGE if is_object else WALL_EDGE,
                                    linewidth=1.0, alpha=0.9 if is_object else 1.0))


def draw_grippers(axes: Axes, scenario: Scenario, configs: np.ndarray, colour: str, alpha: float,
                  linewidth: float = 0.6, zorder: float = 3.0, linestyle: str = 'solid',
                  pad_alpha: float | None = None) -> list[PolyCollection]:
    """
    Gripper outlines (parts unfilled in ``colour``, sensor pads filled blue) at ``configs``.

    Returns:
        The two collections added (parts, pads).
    """
    parts, pads = scenario.gripper.world_polygons(configs)
    outline = PolyCollection(parts, closed=True, facecolors='none', edgecolors=colour,
                             linewidths=linewidth,
                             linestyles=linestyle, alpha=alpha, zorder=zorder)
    pad_fill = PolyCollection(pads, closed=True, facecolors=PAD_COLOUR, edgecolors='none',
                              alpha=min(1.0, pad_alpha if pad_alpha is not None else 0.6 * alpha),
                              zorder=zorder + 0.1)
    axes.add_collection(outline)
    axes.add_collection(pad_fill)
    return [outline, pad_fill]


def draw_goal(axes: Axes, scenario: Scenario) -> None:
    """Draw the goal region: a dashed box of its x/y extent, the gripper outline at its centre."""
    goal = scenario.goal
    axes.add_patch(Rectangle((goal.lower[0], goal.lower[1]), goal.upper[0] - goal.lower[0],
                             goal.upper[1] - goal.lower[1], facecolor=GOAL_COLOUR, alpha=0.08,
                             edgecolor='none', zorder=1.5))
    axes.add_patch(Rectangle((goal.lower[0], goal.lower[1]), goal.upper[0] - goal.lower[0],
                             goal.upper[1] - goal.lower[1], facecolor='none',
                             edgecolor=GOAL_COLOUR,
                             linestyle=(0, (5, 3)), linewidth=1.6, zorder=6))
    draw_grippers(axes, scenario, goal.center[None, :], GOAL_COLOUR, alpha=0.9, linewidth=1.0,
                  zorder=1.6, linestyle=(0, (3, 2)), pad_alpha=0.35)


def subsample(items: np.ndarray, count: int) -> np.ndarray:
    """At most ``count`` rows of ``items``, evenly spread over its order (all when fewer)."""
    if count <= 0 or len(items) <= count:
        return items
    return items[np.linspace(0, len(items) - 1, count).round().astype(int)]


def fade(index: int, count: int, lowest: float, highest: float) -> float:
    """Alpha rising linearly from ``lowest`` (first of ``count``) to ``highest`` (last)."""
    if count <= 1:
        return highest
    return lowest + (highest - lowest) * index / (count - 1)


def signature_label(keys: Iterable[str], travel_bin: int = -1) -> str:
    """Readable event label: ``left_fingertip.tip``, ``a + b``, or ``no contact``."""
    text = ' + '.join(sorted(keys)) or 'no contact'
    return text if travel_bin < 0 else f'{text} (travel bin {travel_bin})'


@dataclass(frozen=True)
class LabelLine:
    """
    One line of a label block.

    Attributes:
        text: The text.
        colour: Text (and box edge) colour.
        target: ``(x, y)`` in data coordinates to draw a leader line to, or None.
        header: A bold header line without a box.
    """

    text: str
    colour: str
    target: tuple[float, float] | None = None
    header: bool = False


def _overlap(box: Bbox, others: Sequence[Bbox]) -> float:
    total = 0.0
    for other in others:
        width = min(box.x1, other.x1) - max(box.x0, other.x0)
        height = min(box.y1, other.y1) - max(box.y0, other.y0)
        if width > 0 and height > 0:
            total += width * height
    return total


class LabelPlacer:
    """
    Places blocks of text lines near anchors where they overlap least, with leader lines.

    Works in display coordinates, so create it after :func:`layout_world_axes` (the view and the
    axes position must be final). Candidate places lie on rings around the anchor; the score adds
    overlap with blocks placed before, with the obstacles (e.g. markers), the part outside the
    axes, and the distance.
    """

    RADII = (45.0, 90.0, 150.0, 220.0)
    ANGLES = (0, 180, 30, 150, -30, -150, 60, 120, -60, -120, 90, -90)

    def __init__(self, axes: Axes, obstacles: np.ndarray | None = None,
                 obstacle_size: float = 9.0) -> None:
        """
        Start an empty layout.

        Args:
            axes: The axes to draw into.
            obstacles: ``(K, 2)`` data points labels should not cover.
            obstacle_size: Side of the square kept free around each obstacle [pt].
        """
        self.axes = axes
        figure = axes.get_figure(root=True)
        self.renderer = figure.canvas.get_renderer()
        self.points = figure.dpi / 72.0
        self.frame = axes.get_window_extent(self.renderer)
        self.placed: list[Bbox] = []
        side = obstacle_size * self.points
        self.obstacles = [] if obstacles is None or len(obstacles) == 0 else [
            Bbox.from_bounds(p[0] - side / 2, p[1] - side / 2, side, side)
            for p in axes.transData.transform(np.asarray(obstacles, dtype=float).reshape(-1, 2))]

    def place(self, anchor: Sequence[float], lines: Sequence[LabelLine],
              fontsize: float = 9.0) -> list[Text]:
        """
        Draw ``lines`` as one block near ``anchor`` (data coordinates).

        Returns:
            The text artists, one per line.
        """
        axes, gap = self.axes, 3 * self.points
        artists = []
        for line in lines:
            artist = axes.text(0, 0, line.text,
                               fontsize=fontsize - 0.5 if line.header else fontsize,
                               color=line.colour, zorder=11,
                               fontweight='bold' if line.header else 'normal',
                               ha='left', va='bottom',
                               bbox=None if line.header else {'boxstyle': 'round,pad=0.25',
                                                              'facecolor': 'white',
                                                              'edgecolor': line.colour,
                                                              'linewidth': 1.0,
                                                              'alpha': 0.92})
            if line.header:
                artist.set_path_effects([Stroke(linewidth=2.5, foreground='white', alpha=0.85),
                                         Normal()])
            artists.append(artist)
        sizes = [a.get_window_extent(self.renderer) for a in artists]
        width = max(s.width for s in sizes) + 2 * gap
        height = sum(s.height + gap for s in sizes)
        centre = axes.transData.transform(np.asarray(anchor, dtype=float)[:2])
        candidates = []
        for radius in self.RADII:
            for angle in self.ANGLES:
                dx = radius * self.points * np.cos(np.radians(angle))
                dy = radius * self.points * np.sin(np.radians(angle))
                x0 = centre[0] + dx - (width if dx < -1e-6 else width / 2 if abs(dx) <= 1e-6
                                       else 0.0)
                y0 = centre[1] + dy - (height if dy < -1e-6 else height / 2 if abs(dy) <= 1e-6
                                       else 0.0)
                box = Bbox.from_bounds(x0, y0, width, height)
                outside = width * height - _overlap(box, [self.frame])
                score = (4.0 * _overlap(box, self.placed) + 2.0 * outside
                         + _overlap(box, self.obstacles)
                         + 2.0 * radius * self.points)
                candidates.append((score, len(candidates), box))
        box = min(candidates)[2]
        self.placed.append(box)
        to_data = axes.transData.inverted().transform
        top = box.y1
        for artist, size, line in zip(artists, sizes, lines):
            top -= size.height + gap
            artist.set_position(to_data((box.x0 + gap, top)))
            if line.target is None:
                continue
            target = axes.transData.transform(np.asarray(line.target, dtype=float))
            if target[0] < box.x0:
                x = box.x0 + gap
            elif target[0] > box.x1:
                x = box.x0 + gap + size.width
            else:
                x = box.x0 + gap + size.width / 2
            axes.add_patch(FancyArrowPatch(to_data((x, top + size.height / 2)), tuple(line.target),
                                           arrowstyle='-',
                                           color=line.colour, linewidth=0.9, shrinkA=0, shrinkB=4,
                                           zorder=10.5,
                                           alpha=0.9))
        return artists
