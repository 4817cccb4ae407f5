"""
Which side of a fingertip pad is touched, from the pad's whole planar wrench (no ROS).

This is intrinsic contact sensing (Bicchi, Salisbury and Brock, IJRR 1993) in the plane. A single
contact at point ``p`` of the pad (sensor frame: origin at the pad centroid, gripper-frame axes)
with contact force ``f`` gives the wrench ``(fx, fy, tz)`` with ``tz = px fy - py fx``. From the
wrench alone ``p`` lies on the force's line of action

    p(t) = p0 + t f / |f|,   p0 = tz (fy, -fx) / |f|^2,

and it is the point where that line enters the pad's outline: there the force pushes into the pad
(``f . n < 0`` for the face's outward normal ``n``). Friction turns ``f`` by up to ``atan(mu)`` but
does not move the line off the contact point, so the face holding the located point is a side that
friction cannot fool, where the force direction alone (the rule :func:`classify_side` implements)
crosses a 45 degree face boundary at a friction angle from it.

At a pad corner the location cannot tell the two faces apart: within
:attr:`ObservationModel.corner_band` of a corner between two sensing faces, the force direction
decides between those two faces only (a tie-break). A single contact on a face off its corners
pushes within the friction cone of the face's normal, so a reading located there with its force
farther than :attr:`ObservationModel.face_force_angle` from that normal is not one: its line grazes
the face (a corner pressed along the neighbouring face's normal, where a little torque noise moves
the entry point far along the face) or several contacts load the pad. Such a reading, and one whose
line misses the pad (several contacts on different faces, whose resultant's line runs outside, or a
noisy reading), is decided by the force direction alone.

One function, :meth:`ObservationModel.sides`, serves both users: the executor's detector applies it
to measured wrenches, the planner to the wrenches its model predicts, so that both read a contact
the same way. :meth:`ObservationModel.candidates` is the margin both share: the sides a reading may
be read as when its contact point moves by ``location_margin`` along the outline or its force turns
by ``angle_margin``. The planner does not split a belief into siblings that a reading within the
margin would confuse, and the executor accepts, where only one child can follow, a reading whose
candidates hold the side that child expects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import functools
import math

import numpy as np
from rcerrt_ros.planning.scenario import PlannerSettings, Sensor

_DEFAULTS = PlannerSettings()
#: Two normals closer than this (cosine) name the same face.
_SAME_DIRECTION = 0.99


@dataclass(frozen=True)
class PadOutline:
    """
    A sensor pad's outline in its sensor frame, with the side of each edge.

    Attributes:
        vertices: ``(V, 2)`` counter-clockwise vertices, sensor frame.
        normals: ``(V, 2)`` outward unit normal of edge ``i`` (vertex ``i`` to ``i + 1``).
        offsets: ``(V,)`` ``normals[i] . vertices[i]``: the outline is ``{p : normals p <=
            offsets}``.
        lengths: ``(V,)`` edge lengths [m].
        edge_side: ``(V,)`` index into the sensor's sides of each edge, -1 for a non-sensing edge.
        side_inward: ``(K, 2)`` inward normals of the sensor's sides (for the direction rule).
    """

    vertices: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    lengths: np.ndarray
    edge_side: np.ndarray
    side_inward: np.ndarray

    @classmethod
    def of(cls, sensor: Sensor) -> 'PadOutline':
        """
        Return the outline of ``sensor``'s pad.

        Each edge takes the side whose outward normal it has.
        """
        vertices = sensor.polygon.vertices - sensor.origin
        normals = sensor.polygon.normals
        outward = np.stack(list(sensor.sides.values()))
        outward = outward / np.linalg.norm(outward, axis=1, keepdims=True)
        scores = normals @ outward.T
        edge_side = np.where(scores.max(axis=1) > _SAME_DIRECTION, scores.argmax(axis=1), -1)
        lengths = np.linalg.norm(np.roll(vertices, -1, axis=0) - vertices, axis=1)
        return cls(vertices, normals, np.sum(normals * vertices, axis=1), lengths, edge_side,
                   -outward)

    @functools.cached_property
    def plain(self) -> '_PlainOutline':
        """
        Return the outline as plain floats, for the one-reading rule.

        The rule is :meth:`ObservationModel.side_of`.
        """
        ends = np.roll(self.vertices, -1, axis=0)
        tangents = (ends - self.vertices) / self.lengths[:, None]
        return _PlainOutline([tuple(map(float, n)) for n in self.normals],
                             [float(v) for v in self.offsets],
                             [tuple(map(float, v)) for v in self.vertices],
                             [float(v) for v in self.lengths],
                             [tuple(map(float, t)) for t in tangents])


@dataclass(frozen=True)
class _PlainOutline:
    """
    :class:`PadOutline`'s edges as lists of floats.

    Normals, offsets, start vertices, lengths and unit directions.
    """

    normals: list[tuple[float, float]]
    offsets: list[float]
    vertices: list[tuple[float, float]]
    lengths: list[float]
    tangents: list[tuple[float, float]]


@dataclass(frozen=True)
class ContactLocation:
    """
    Where readings locate their contacts on one pad.

    Attributes:
        point: ``(N, 2)`` contact point, sensor frame [m] (where the line of action enters the
            pad).
        edge: ``(N,)`` outline edge holding the point.
        along: ``(N,)`` distance of the point from the edge's start vertex [m].
        on_pad: ``(N,)`` whether the line of action meets the pad at all.
    """

    point: np.ndarray
    edge: np.ndarray
    along: np.ndarray
    on_pad: np.ndarray


def locate_contact(outline: PadOutline, forces: np.ndarray,
                   torques: np.ndarray) -> ContactLocation:
    """
    Locate the contact of each reading on the pad from its force and torque.

    Args:
        outline: The pad.
        forces: ``(N, 2)`` forces [N] of the world on the pad, sensor frame (non-zero).
        torques: ``(N,)`` torques [N m] about the sensor origin.

    Returns:
        The located points. A line that misses the pad gets the point of its entry edge nearest to
        the line, with ``on_pad`` False.
    """
    forces = np.asarray(forces, dtype=float).reshape(-1, 2)
    torques = np.asarray(torques, dtype=float).reshape(-1)
    magnitude_sq = np.maximum(np.einsum('ij,ij->i', forces, forces), 1e-300)
    direction = forces / np.sqrt(magnitude_sq)[:, None]
    foot = torques[:, None] * np.stack([forces[:, 1], -forces[:, 0]],
                                       axis=1) / magnitude_sq[:, None]
    rate = direction @ outline.normals.T                                      # (N, V)
    gap = outline.offsets[None, :] - foot @ outline.normals.T                 # (N, V)
    entering = rate < -1e-12
    exiting = rate > 1e-12
    with np.errstate(divide='ignore', invalid='ignore'):
        crossing = gap / rate
    t_enter = np.where(entering, crossing, -np.inf)
    t_exit = np.where(exiting, crossing, np.inf)
    edge = np.argmax(t_enter, axis=1)
    rows = np.arange(len(forces))
    enter = t_enter[rows, edge]
    on_pad = (enter <= t_exit.min(axis=1) + 1e-9) & np.all(entering | exiting | (gap >= 0.0),
                                                           axis=1)
    point = foot + enter[:, None] * direction
    start = outline.vertices[edge]
    tangent = np.roll(outline.vertices, -1, axis=0)[edge] - start
    length = outline.lengths[edge]
    along = np.clip(np.einsum('ij,ij->i', point - start, tangent) / length, 0.0, length)
    point = start + (along / length)[:, None] * tangent
    return ContactLocation(point, edge, along, on_pad)


@dataclass(frozen=True)
class ObservationModel:
    """
    The rule that turns a pad wrench into a sensed side, shared by the planner and the executor.

    Attributes:
        corner_band: Within this distance [m] of a corner between two sensing faces, the force
            direction decides between those two faces.
        location_margin: How far [m] the located point may be off at run time (planner margin).
        angle_margin: How far [rad] the force may turn at run time (planner margin).
        face_force_angle: The widest angle [rad] between the force of a single contact on a face
            and the face's inward normal (``atan`` of the largest friction coefficient). A reading
            located on a face off its corners, with its force farther from that face's normal,
            is not a single contact there, and its force direction decides.
    """

    corner_band: float = _DEFAULTS.corner_band
    location_margin: float = _DEFAULTS.location_margin
    angle_margin: float = _DEFAULTS.angle_margin
    face_force_angle: float = _DEFAULTS.face_force_angle
    _outlines: dict = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_settings(cls, settings: PlannerSettings) -> 'ObservationModel':
        """Return the rule with a scenario's (or a request's) planner settings."""
        return cls(settings.corner_band, settings.location_margin, settings.angle_margin,
                   settings.face_force_angle)

    def outline(self, sensor: Sensor) -> PadOutline:
        """Return the (cached) outline of a sensor's pad."""
        outline = self._outlines.get(sensor.name)
        if outline is None:
            outline = self._outlines[sensor.name] = PadOutline.of(sensor)
        return outline

    def sides(self, sensor: Sensor, forces: np.ndarray, torques: np.ndarray) -> np.ndarray:
        """
        Return the sensed side of each reading.

        Index into ``list(sensor.sides)``, shape ``(N,)``.
        """
        outline = self.outline(sensor)
        location = locate_contact(outline, forces, torques)
        return self._classify(outline, location, np.asarray(forces, dtype=float).reshape(-1, 2))

    def candidates(self, sensor: Sensor, forces: np.ndarray, torques: np.ndarray) -> np.ndarray:
        """
        Return the sides each reading may be read as at run time.

        ``(N, K)`` booleans over ``list(sensor.sides)``, for its contact point moved by up to
        ``location_margin`` along the outline and its force turned by up to ``angle_margin`` (its
        own side included).
        """
        outline = self.outline(sensor)
        forces = np.asarray(forces, dtype=float).reshape(-1, 2)
        location = locate_contact(outline, forces, torques)
        rows = np.arange(len(forces))
        possible = np.zeros((len(forces), len(outline.side_inward)), dtype=bool)
        for moved in (location, _moved_along(outline, location, -self.location_margin),
                      _moved_along(outline, location, self.location_margin)):
            for turn in (-self.angle_margin, 0.0, self.angle_margin):
                possible[rows, self._classify(outline, moved, _turned(forces, turn))] = True
        return possible

    def robust(self, sensor: Sensor, forces: np.ndarray, torques: np.ndarray) -> np.ndarray:
        """
        Whether each reading is read as one side only within the margins.

        :meth:`candidates`.
        """
        return self.candidates(sensor, forces, torques).sum(axis=1) == 1

    def side_of(self, sensor: Sensor, fx: float, fy: float, torque: float) -> int:
        """
        Return the side of one reading.

        As :meth:`sides` reads it (plain floats: the detector calls it at the sensor rate, where
        numpy's per-call cost would dominate).
        """
        outline = self.outline(sensor)
        edge, along, on_pad = _locate_one(outline, fx, fy, torque)
        return self._classify_one(outline, edge, along, on_pad, fx, fy)

    def candidates_of(self, sensor: Sensor, fx: float, fy: float, torque: float) -> frozenset[int]:
        """
        Return the sides one reading may be read as within the margins.

        As :meth:`candidates` gives them.
        """
        outline = self.outline(sensor)
        edge, along, on_pad = _locate_one(outline, fx, fy, torque)
        possible = set()
        for shift in (0.0, -self.location_margin, self.location_margin):
            moved_edge, moved_along = _moved_one(outline, edge, along, shift)
            for turn in (-self.angle_margin, 0.0, self.angle_margin):
                c, s = math.cos(turn), math.sin(turn)
                possible.add(self._classify_one(outline, moved_edge, moved_along, on_pad,
                                                c * fx - s * fy, s * fx + c * fy))
        return frozenset(possible)

    def _classify_one(self, outline: PadOutline, edge: int, along: float, on_pad: bool, fx: float,
                      fy: float) -> int:
        """:meth:`_classify` of one located reading."""
        inward = outline.side_inward
        scores = [fx * inward[k, 0] + fy * inward[k, 1] for k in range(len(inward))]
        by_direction = max(range(len(inward)), key=scores.__getitem__)
        side = int(outline.edge_side[edge])
        if not on_pad or side < 0:
            return by_direction
        count = len(outline.vertices)
        neighbour = -1
        if along < self.corner_band:
            neighbour = int(outline.edge_side[(edge - 1) % count])
        elif along > outline.lengths[edge] - self.corner_band:
            neighbour = int(outline.edge_side[(edge + 1) % count])
        if neighbour < 0 or neighbour == side:
            inside_cone = scores[side] >= math.cos(self.face_force_angle) * math.hypot(fx, fy)
            return side if inside_cone else by_direction
        return side if scores[side] >= scores[neighbour] else neighbour

    def _classify(self, outline: PadOutline, location: ContactLocation,
                  forces: np.ndarray) -> np.ndarray:
        by_direction = np.argmax(forces @ outline.side_inward.T, axis=1)
        side = outline.edge_side[location.edge]
        count = len(outline.vertices)
        before = outline.edge_side[(location.edge - 1) % count]
        after = outline.edge_side[(location.edge + 1) % count]
        near_start = location.along < self.corner_band
        near_end = location.along > outline.lengths[location.edge] - self.corner_band
        neighbour = np.where(near_start, before, np.where(near_end, after, -1))
        at_corner = (neighbour >= 0) & (neighbour != side) & (side >= 0)
        on_face = (side >= 0) & ~at_corner
        if on_face.any():
            along_normal = np.einsum('ij,ij->i', forces, outline.side_inward[np.maximum(side, 0)])
            outside_cone = on_face & (along_normal < math.cos(self.face_force_angle)
                                      * np.linalg.norm(forces, axis=1))
            side = np.where(outside_cone, by_direction, side)
        if at_corner.any():
            scores = forces[at_corner] @ outline.side_inward.T
            pair = np.stack([side[at_corner], neighbour[at_corner]], axis=1)
            pick = np.argmax(np.take_along_axis(scores, pair, axis=1), axis=1)
            side = side.copy()
            side[at_corner] = pair[np.arange(len(pair)), pick]
        return np.where(location.on_pad & (side >= 0), side, by_direction)


def _locate_one(outline: PadOutline, fx: float, fy: float,
                torque: float) -> tuple[int, float, bool]:
    """:func:`locate_contact` of one reading: ``(edge, along, on_pad)``."""
    magnitude_sq = max(fx * fx + fy * fy, 1e-300)
    norm = math.sqrt(magnitude_sq)
    dx, dy = fx / norm, fy / norm
    px, py = torque * fy / magnitude_sq, -torque * fx / magnitude_sq
    enter, exit_, edge, inside = -math.inf, math.inf, 0, True
    plain = outline.plain
    for k, (nx, ny) in enumerate(plain.normals):
        rate = dx * nx + dy * ny
        gap = plain.offsets[k] - (px * nx + py * ny)
        if rate < -1e-12:
            if gap / rate > enter:
                enter, edge = gap / rate, k
        elif rate > 1e-12:
            exit_ = min(exit_, gap / rate)
        elif gap < 0.0:
            inside = False
    on_pad = inside and enter <= exit_ + 1e-9
    sx, sy = plain.vertices[edge]
    tx, ty = plain.tangents[edge]
    length = plain.lengths[edge]
    along = (px + enter * dx - sx) * tx + (py + enter * dy - sy) * ty
    return edge, min(max(along, 0.0), length), on_pad


def _moved_one(outline: PadOutline, edge: int, along: float, shift: float) -> tuple[int, float]:
    """:func:`_moved_along` of one located point: ``(edge, along)``."""
    count = len(outline.vertices)
    lengths = outline.plain.lengths
    along += shift
    if along > lengths[edge]:
        along -= lengths[edge]
        edge = (edge + 1) % count
    if along < 0.0:
        edge = (edge - 1) % count
        along += lengths[edge]
    return edge, min(max(along, 0.0), lengths[edge])


def _moved_along(outline: PadOutline, location: ContactLocation, shift: float) -> ContactLocation:
    """
    ``location`` moved by ``shift`` [m] along the outline (counter-clockwise when positive).

    Onto the next edge where it passes an edge's end.
    """
    count = len(outline.vertices)
    along = location.along + shift
    edge = location.edge.copy()
    past_end = along > outline.lengths[edge]
    along = np.where(past_end, along - outline.lengths[edge], along)
    edge = np.where(past_end, (edge + 1) % count, edge)
    before_start = along < 0.0
    edge = np.where(before_start, (edge - 1) % count, edge)
    along = np.where(before_start, along + outline.lengths[edge], along)
    along = np.clip(along, 0.0, outline.lengths[edge])
    start = outline.vertices[edge]
    tangent = (np.roll(outline.vertices, -1, axis=0)[edge]
               - start) / outline.lengths[edge][:, None]
    return ContactLocation(start + along[:, None] * tangent, edge, along, location.on_pad)


def _turned(forces: np.ndarray, angle: float) -> np.ndarray:
    """Return ``forces`` rotated by ``angle`` [rad]."""
    if angle == 0.0:
        return forces
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * forces[:, 0] - s * forces[:, 1], s * forces[:, 0] + c * forces[:, 1]],
                    axis=1)


def pad_torque(points: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """
    Return the torque [N m] about the sensor origin of forces ``(..., 2)``.

    The forces apply at points ``(..., 2)`` (sensor frame): ``px fy - py fx``.
    """
    return points[..., 0] * forces[..., 1] - points[..., 1] * forces[..., 0]
