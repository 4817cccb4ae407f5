"""
Scenarios as data.

World polygons, the gripper, start belief, motion noise, goal and planner defaults.

A scenario is a YAML mapping (schema in ``docs/scenarios.md``). :func:`load_scenario` validates it
completely and raises :class:`~rcerrt_ros.exceptions.ScenarioError` naming the file, the dotted key
and the reason on the first problem found.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
import os
from pathlib import Path
import sys
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from rcerrt_ros.exceptions import GeometryError, ProblemError, ScenarioError, UnknownScenarioError
from rcerrt_ros.planning.geometry import BOX_EDGE_NAMES, Polygon, transform_points, wrap_angle
import yaml

#: Sensing faces a fingertip pad may declare.
SENSOR_SIDES = ('inner', 'outer', 'tip')
#: Roles a gripper part may have.
PART_ROLES = ('palm', 'finger')
#: Name of the frame of a scenario's world: the one fixed frame of every pose, twist, plan and
#: marker the nodes publish, and of recordings.
WORLD_FRAME = 'world'


@dataclass(frozen=True)
class GripperPart:
    """A rigid, non-sensing part of the gripper (palm or finger body), in the gripper frame."""

    polygon: Polygon
    role: str

    @property
    def name(self) -> str:
        """Return the part's name."""
        return self.polygon.name


@dataclass(frozen=True)
class Sensor:
    """
    A fingertip force-torque sensor pad.

    Attributes:
        polygon: The pad, in the gripper frame; its centre is the sensor frame origin and the
            sensor frame axes are those of the gripper frame.
        attached_to: Name of the finger the pad is mounted on.
        sides: Outward unit normal (gripper frame) of each sensing face, keyed by side name.
    """

    polygon: Polygon
    attached_to: str
    sides: dict[str, np.ndarray]

    @property
    def name(self) -> str:
        """Return the sensor's name, e.g. ``left_fingertip``."""
        return self.polygon.name

    @property
    def origin(self) -> np.ndarray:
        """Sensor frame origin in the gripper frame (the pad's centroid)."""
        return self.polygon.vertices.mean(axis=0)


@dataclass(frozen=True)
class Gripper:
    """The planar gripper: silent parts plus sensor pads, all in the gripper frame."""

    parts: tuple[GripperPart, ...]
    sensors: tuple[Sensor, ...]
    max_force: float
    max_torque: float
    damping: float = 80.0

    @property
    def shapes(self) -> tuple[Polygon, ...]:
        """All robot polygons: parts first, then sensors."""
        return tuple(p.polygon for p in self.parts) + tuple(s.polygon for s in self.sensors)

    def world_polygons(self, configs: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """
        World polygons of the gripper at many configurations (for pictures and RViz markers).

        Args:
            configs: ``(P, 3)`` configurations (one ``(3,)`` pose is taken as ``P = 1``).

        Returns:
            ``(parts, pads)``: lists of ``(V, 2)`` vertex arrays; parts in :attr:`parts` order and
            pads in :attr:`sensors` order, each repeated for the configurations in turn.
        """
        configs = np.asarray(configs, dtype=float).reshape(-1, 3)
        parts = [points for part in self.parts
                 for points in transform_points(configs, part.polygon.vertices)]
        pads = [points for sensor in self.sensors
                for points in transform_points(configs, sensor.polygon.vertices)]
        return parts, pads

    def sensor(self, name: str) -> Sensor:
        """Return the sensor called ``name``."""
        for sensor in self.sensors:
            if sensor.name == name:
                return sensor
        raise KeyError(name)


@dataclass(frozen=True)
class World:
    """Static world polygons with named surfaces (one per edge)."""

    bodies: tuple[Polygon, ...]
    bounds_min: np.ndarray
    bounds_max: np.ndarray

    @property
    def surfaces(self) -> tuple[str, ...]:
        """Every surface name, in body and edge order (duplicates kept once)."""
        names: list[str] = []
        for body in self.bodies:
            for name in body.edge_names:
                if name not in names:
                    names.append(name)
        return tuple(names)


@dataclass(frozen=True)
class BeliefSpec:
    """
    How to sample the start belief: truncated Gaussian, collision-free particles only.

    Attributes:
        mean: Mean configuration ``(3,)``.
        std: Standard deviation along each of the principal axes ``(3,)``.
        particles: Number of particles.
        truncation: Samples beyond this many standard deviations (per axis) are redrawn.
        axes: ``(3, 3)`` orthonormal matrix whose columns are the principal axes (a full
            covariance ``axes @ diag(std**2) @ axes.T``); None for the coordinate axes.
    """

    mean: np.ndarray
    std: np.ndarray
    particles: int
    truncation: float = 2.0
    axes: np.ndarray | None = None


@dataclass(frozen=True)
class GoalRegion:
    """Axis-aligned box in configuration space and the fraction of particles to bring in."""

    lower: np.ndarray
    upper: np.ndarray
    fraction: float = 1.0

    @property
    def center(self) -> np.ndarray:
        """Centre of the box."""
        return (self.lower + self.upper) / 2.0

    def contains(self, configs: np.ndarray) -> np.ndarray:
        """
        Whether each configuration ``(P, 3)`` is in the region.

        Theta compared after wrapping.
        """
        delta = configs - self.center
        delta[:, 2] = wrap_angle(delta[:, 2])
        half = (self.upper - self.lower) / 2.0
        return np.all(np.abs(delta) <= half + 1e-12, axis=1)

    def shrunk(self, margin: np.ndarray) -> 'GoalRegion':
        """
        Return the region less ``margin`` ``(3,)`` on every side.

        Keeping at least a quarter of each extent.
        """
        half = (self.upper - self.lower) / 2.0
        inner = np.maximum(half - np.asarray(margin, dtype=float), 0.25 * half)
        return GoalRegion(self.center - inner, self.center + inner, self.fraction)


@dataclass(frozen=True)
class PlannerSettings:
    """
    Planner settings of a scenario.

    A ComputePlan request may override gamma, the time budget, the seed and min_success; the core
    API any of them with :meth:`Scenario.with_planner`.

    Attributes:
        gamma: Weight of uncertainty versus distance in node choice, and the probability of a
            contact action (guarded from free space, slide from contact) over connect.
        goal_bias: Probability of sampling the goal instead of a uniform configuration.
        nearest: How many nearest nodes compete in node choice.
        max_failures: Failed extensions after which a node is no longer extended.
        connect_length: Longest connect motion [m, C-space metric].
        guarded_length: Longest guarded motion before it ends with no contact [m].
        slide_length: Longest slide motion [m].
        max_action_rotation: Largest commanded rotation of a guarded or slide action [rad].
        min_motion: An extension that moves the belief mean less than this is rejected [m].
        rotation_radius: Metres one radian counts as in the C-space metric [m/rad].
        time_budget: Default planning time [s].
        seed: Default random seed.
        merge_attempts: Actions tried per secondary sibling when merging.
        allow_silent_contacts: Accept end states in which palm or finger bodies touch the world.
        reject_silent_touches: Also reject an extension in which a palm or finger body touches the
            world on the way, where the touch ends before the motion does; its simulation stops at
            the touch. The executor would push on a contact it cannot sense (without
            ``allow_silent_contacts`` only).
        contingent_branches: Let a secondary sibling that cannot be merged reach the goal on its
            own (a contingent plan, beyond the paper).
        proprioception: Add the travelled distance to the observable signature.
        travel_resolution: Bin width of the travelled distance in the signature [m].
        execution_speed: Speed the executor commands [m/s, C-space metric]; with the gripper's
            damping it sets the contact forces the model predicts (keep equal to the executor's).
        contact_force_threshold: Force [N] at which the executor's detector reports a contact
            (keep equal to the executor's ``on_threshold``).
        force_margin: Outcomes with a pad force within this factor of the threshold (either
            side) are rejected: the executor may or may not report such a contact.
        handover_margin: A guarded or slide outcome in which the sensed set changes while a pad
            stays sensed is rejected where that pad's force is below this factor of the threshold
            (1: no check). The new contact takes the load from it, and the executor, which stops
            a little later than the model, may find it unloaded.
        corner_band: Within this distance [m] of a pad corner between two sensing faces, the
            sensed side is decided by the force direction (the location cannot tell the faces
            apart there); elsewhere by the face the wrench locates the contact on (keep equal to
            the executor's).
        face_force_angle: The widest angle [rad] between the force of a single contact on a
            pad face and the face's inward normal: ``atan`` of the largest friction coefficient
            expected. A reading located on a face off its corners with its force farther from
            the face's normal is not one contact there (a line of action grazing the face, which
            places the point far along it for a little sensor noise, or several contacts), and
            its force direction decides (keep equal to the executor's); pi: no limit.
        location_margin: How far [m] a located contact may be off at run time: a predicted
            reading whose side changes within it is rejected (with ``angle_margin``).
        angle_margin: How far [rad] the measured force may turn from the model's (friction turns
            it by up to ``atan(mu)``): a predicted reading whose side changes within it is
            rejected.
        goal_margin: The planner's goal test takes the goal region less this much [m] on every
            side (rotations: this over the rotation radius, in rad), so that a plan reaches the
            goal with room for the execution's error; success is judged in the full region.
        clearance_margin: An outcome with a pad that senses nothing within this distance [m] of
            the world is rejected: the executor stops a motion only after its event has held, the
            tracking lags, and friction pivots the gripper about a touching pad, so such a pad may
            well touch at run time.
        max_connect_deflection: A connect whose particles contacts turned off its line by more
            than this [m, summed over the motion] is rejected (default: no limit). The model lets
            a connect slide along what it touches, but the executor runs a connect open-loop, and
            friction may stop or turn it there.
        model_error: Relative motion noise std [per unit of commanded motion] the planner adds to
            the scenario's motion noise (root sum of squares) in its simulations and validation
            of actions that start in contact: a margin for the model's own error, which comes
            from the contacts (friction, tracking against them), kept apart from the true motion
            noise; it also keeps particles from collapsing to a point. Free motion follows its
            command in the model as in the simulator.
        model_friction: Coulomb friction coefficient the planner's model assumes between the
            gripper and the world (0: frictionless contacts). Friction slows slides, turns the
            pad forces and pivots the gripper about a pressed pad, as a real gripper's contacts
            do.
        friction_spread: Relative spread of ``model_friction`` over the particles: they run
            evenly from ``model_friction * (1 - spread)`` to ``model_friction * (1 + spread)``, so
            that a plan holds for a range of frictions, not for one guess.
        validation_friction: Friction coefficient of the model a found plan is validated (and
            repaired, and its shortcuts checked) in; 0: the planning model's ``model_friction``.
            A plan searched in the fast frictionless model is then judged, and the best of its
            repairs chosen, by how it fares in contacts that stick and turn the forces.
        validation_friction_spread: Relative spread of ``validation_friction`` over the
            validation particles (as ``friction_spread``).
        min_sibling_particles: A split whose smallest sibling has fewer particles (after the
            refill) is rejected: a sibling of one or two particles says nothing about the starts
            that reach it.
        sibling_refill: A sibling with fewer particles is refilled to this many with start
            configurations drawn around those that reached it and simulated through the action
            (0: no refill); the refilled sibling's later checks then carry a margin.
        refill_std: Floor of the spread [m] those start configurations are drawn with (rotations:
            this over the rotation radius, in rad).
        validation_particles: Fresh start particles the found plan is run for in the model to
            predict its success (0: no validation).
        max_repairs: Repairs at most per solve: each plans anew from a larger belief, so they bound
            the planning time to about ``max_repairs + 1`` solves where the budget is generous.
        simplify: Merge the found plan's free-space chains of connect actions where the merged
            motion ends every particle alike (:mod:`rcerrt_ros.planning.simplify`), keeping the
            shorter plan when its predicted success is not lower.
        min_success: Predicted success below which the planner repairs the plan while its budget
            lasts (plans again with the failing start particles added to its belief): a repair
            starts only while the budget leaves what the first solve took.
    """

    gamma: float = 0.7
    goal_bias: float = 0.1
    nearest: int = 10
    max_failures: int = 10
    connect_length: float = 0.6
    guarded_length: float = 2.0
    slide_length: float = 0.8
    max_action_rotation: float = 0.8
    min_motion: float = 0.01
    rotation_radius: float = 0.5
    time_budget: float = 60.0
    seed: int = 0
    merge_attempts: int = 8
    allow_silent_contacts: bool = False
    reject_silent_touches: bool = False
    contingent_branches: bool = False
    proprioception: bool = False
    travel_resolution: float = 0.1
    execution_speed: float = 0.1
    contact_force_threshold: float = 1.0
    force_margin: float = 1.0
    handover_margin: float = 1.0
    corner_band: float = 0.012
    location_margin: float = 0.006
    angle_margin: float = 0.35
    face_force_angle: float = math.pi / 3.0
    goal_margin: float = 0.01
    clearance_margin: float = 0.005
    max_connect_deflection: float = math.inf
    model_error: float = 0.0
    model_friction: float = 0.0
    friction_spread: float = 0.0
    validation_friction: float = 0.0
    validation_friction_spread: float = 0.0
    min_sibling_particles: int = 1
    sibling_refill: int = 0
    refill_std: float = 0.005
    validation_particles: int = 200
    min_success: float = 0.95
    max_repairs: int = 2
    simplify: bool = True


@dataclass(frozen=True)
class Scenario:
    """A complete planning scenario."""

    name: str
    source: str
    description: str
    world: World
    gripper: Gripper
    start: BeliefSpec
    motion_noise: np.ndarray
    goal: GoalRegion
    planner: PlannerSettings = field(default_factory=PlannerSettings)

    def with_start(self, start: BeliefSpec) -> 'Scenario':
        """Return a copy with another start belief."""
        return replace(self, start=start)

    def with_goal(self, goal: GoalRegion) -> 'Scenario':
        """Return a copy with another goal region."""
        return replace(self, goal=goal)

    def with_motion_noise(self, std: Sequence[float]) -> 'Scenario':
        """Return a copy with another relative motion noise std per axis (x, y, theta)."""
        return replace(self, motion_noise=np.array(std, dtype=float))

    def with_planner(self, **settings: Any) -> 'Scenario':
        """Return a copy with some planner settings replaced."""
        return replace(self, planner=replace(self.planner, **settings))


class _Reader:
    """Walks a YAML mapping, remembering the dotted path for error messages."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, reason: str) -> ScenarioError:
        return ScenarioError(self.source, key, reason)

    def mapping(self, value: Any, key: str, allowed: tuple[str, ...],
                required: tuple[str, ...] = ()) -> dict:
        if not isinstance(value, Mapping):
            raise self.fail(key or '<top level>',
                            f'expected a mapping, got {type(value).__name__} {value!r}')
        for name in value:
            if name not in allowed:
                raise self.fail(f'{key}.{name}' if key else str(name),
                                f'unknown key (allowed: {", ".join(allowed)})')
        for name in required:
            if name not in value:
                raise self.fail(f'{key}.{name}' if key else name, 'missing required key')
        return dict(value)

    def number(self, value: Any, key: str, minimum: float | None = None, exclusive: bool = False,
               maximum: float | None = None) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f'expected a number, got {type(value).__name__} {value!r}')
        number = float(value)
        if not math.isfinite(number):
            raise self.fail(key, f'must be finite, got {value!r}')
        if minimum is not None and (number < minimum or (exclusive and number == minimum)):
            relation = '>' if exclusive else '>='
            raise self.fail(key, f'must be {relation} {minimum}, got {value!r}')
        if maximum is not None and number > maximum:
            raise self.fail(key, f'must be <= {maximum}, got {value!r}')
        return number

    def integer(self, value: Any, key: str, minimum: int, maximum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f'expected an integer, got {type(value).__name__} {value!r}')
        if value < minimum or (maximum is not None and value > maximum):
            bound = f'between {minimum} and {maximum}' if maximum is not None else f'>= {minimum}'
            raise self.fail(key, f'must be {bound}, got {value!r}')
        return int(value)

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, f'expected true or false, got {value!r}')
        return value

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f'expected a non-empty string, got {value!r}')
        return value

    def vector(self, value: Any, key: str, length: int, minimum: float | None = None,
               exclusive: bool = False) -> np.ndarray:
        if not isinstance(value, (list, tuple)) or len(value) != length:
            raise self.fail(key, f'expected a list of {length} numbers, got {value!r}')
        return np.array([self.number(v, f'{key}[{i}]', minimum, exclusive) for i,
                         v in enumerate(value)])

    def polygon(self, value: Mapping, key: str, name: str) -> Polygon:
        """Return a ``box`` or ``polygon`` entry with optional ``surfaces`` (edge names)."""
        has_box, has_polygon = 'box' in value, 'polygon' in value
        if has_box == has_polygon:
            raise self.fail(key, 'give exactly one of box or polygon')
        surfaces = value.get('surfaces')
        try:
            if has_box:
                box = self.mapping(value['box'], f'{key}.box', ('center', 'size', 'angle'),
                                   ('center', 'size'))
                center = self.vector(box['center'], f'{key}.box.center', 2)
                size = self.vector(box['size'], f'{key}.box.size', 2, 0.0, exclusive=True)
                angle = self.number(box.get('angle', 0.0), f'{key}.box.angle')
                names = self._box_surface_names(surfaces, f'{key}.surfaces', name)
                return Polygon.box(name, tuple(center), tuple(size), angle, names)
            points = value['polygon']
            if not isinstance(points, list) or not points:
                raise self.fail(f'{key}.polygon',
                                f'expected a list of [x, y] vertices, got {points!r}')
            vertices = np.array([self.vector(p, f'{key}.polygon[{i}]', 2) for i,
                                 p in enumerate(points)])
            names = self._polygon_surface_names(surfaces, f'{key}.surfaces', name, len(vertices))
            return Polygon(name, vertices, names)
        except GeometryError as error:
            raise self.fail(f'{key}.{"box" if has_box else "polygon"}', str(error)) from error

    def _box_surface_names(self, surfaces: Any, key: str, name: str) -> tuple[str, ...]:
        renames: dict[str, str] = {}
        if surfaces is not None:
            renames = self.mapping(surfaces, key, BOX_EDGE_NAMES)
            for edge, surface in renames.items():
                self.string(surface, f'{key}.{edge}')
        return tuple(renames.get(edge, f'{name}.{edge}') for edge in BOX_EDGE_NAMES)

    def _polygon_surface_names(self, surfaces: Any, key: str, name: str,
                               count: int) -> tuple[str, ...]:
        if surfaces is None:
            return tuple(f'{name}.edge{i}' for i in range(count))
        if not isinstance(surfaces, list) or len(surfaces) != count:
            raise self.fail(key, f'expected a list of {count} surface names (one per edge), got '
                            f'{surfaces!r}')
        return tuple(self.string(s, f'{key}[{i}]') for i, s in enumerate(surfaces))


def _read_world(reader: _Reader, raw: Any) -> World:
    world = reader.mapping(raw, 'world', ('bounds', 'bodies'), ('bodies',))
    bodies_raw = world['bodies']
    if not isinstance(bodies_raw, list) or not bodies_raw:
        raise reader.fail('world.bodies', 'expected a non-empty list of bodies')
    bodies = []
    names: set[str] = set()
    for i, body_raw in enumerate(bodies_raw):
        key = f'world.bodies[{i}]'
        body = reader.mapping(body_raw, key, ('name', 'box', 'polygon', 'surfaces'), ('name',))
        name = reader.string(body['name'], f'{key}.name')
        if name in names:
            raise reader.fail(f'{key}.name', f'duplicate body name {name!r}')
        names.add(name)
        bodies.append(reader.polygon(body, key, name))
    lows = np.min([b.bounds()[0] for b in bodies], axis=0)
    highs = np.max([b.bounds()[1] for b in bodies], axis=0)
    if 'bounds' in world:
        bounds = reader.mapping(world['bounds'], 'world.bounds', ('min', 'max'), ('min', 'max'))
        lower = reader.vector(bounds['min'], 'world.bounds.min', 2)
        upper = reader.vector(bounds['max'], 'world.bounds.max', 2)
        if np.any(upper <= lower):
            raise reader.fail('world.bounds',
                              f'max {upper.tolist()} must exceed min {lower.tolist()}')
    else:
        lower, upper = lows, highs
    return World(tuple(bodies), lower, upper)


def _read_gripper(reader: _Reader, raw: Any) -> Gripper:
    gripper = reader.mapping(raw, 'gripper',
                             ('parts', 'sensors', 'max_force', 'max_torque', 'damping'),
                             ('parts', 'sensors'))
    parts_raw, sensors_raw = gripper['parts'], gripper['sensors']
    if not isinstance(parts_raw, list) or not parts_raw:
        raise reader.fail('gripper.parts', 'expected a non-empty list of parts')
    if not isinstance(sensors_raw, list) or not sensors_raw:
        raise reader.fail('gripper.sensors', 'expected a non-empty list of sensor pads')
    names: set[str] = set()
    parts = [_read_part(reader, part_raw, f'gripper.parts[{i}]', names)
             for i, part_raw in enumerate(parts_raw)]
    fingers = {p.name: p for p in parts if p.role == 'finger'}
    sensors = [_read_sensor(reader, sensor_raw, f'gripper.sensors[{i}]', names, fingers)
               for i, sensor_raw in enumerate(sensors_raw)]
    max_force = reader.number(gripper.get('max_force', 20.0), 'gripper.max_force', 0.0,
                              exclusive=True)
    max_torque = reader.number(gripper.get('max_torque', 2.0), 'gripper.max_torque', 0.0,
                               exclusive=True)
    damping = reader.number(gripper.get('damping', 80.0), 'gripper.damping', 0.0, exclusive=True)
    return Gripper(tuple(parts), tuple(sensors), max_force, max_torque, damping)


def _read_part(reader: _Reader, raw: Any, key: str, names: set[str]) -> GripperPart:
    """Read one gripper part at ``key``; its name joins ``names`` (which must not hold it)."""
    part = reader.mapping(raw, key, ('name', 'role', 'box', 'polygon'), ('name', 'role'))
    name = reader.string(part['name'], f'{key}.name')
    role = reader.string(part['role'], f'{key}.role')
    if role not in PART_ROLES:
        raise reader.fail(f'{key}.role', f'must be one of {", ".join(PART_ROLES)}, got {role!r}')
    if name in names:
        raise reader.fail(f'{key}.name', f'duplicate part name {name!r}')
    names.add(name)
    part_fields = {k: v for k, v in part.items() if k in ('box', 'polygon')}
    return GripperPart(reader.polygon(part_fields, key, name), role)


def _read_sensor(reader: _Reader, raw: Any, key: str, names: set[str],
                 fingers: dict[str, GripperPart]) -> Sensor:
    """Read one sensor pad at ``key``: a polygon touching its finger, its sensing sides."""
    sensor = reader.mapping(raw, key, ('name', 'attached_to', 'box', 'polygon', 'sides'),
                            ('name', 'attached_to', 'sides'))
    name = reader.string(sensor['name'], f'{key}.name')
    if name in names:
        raise reader.fail(f'{key}.name', f'duplicate name {name!r}')
    names.add(name)
    attached = reader.string(sensor['attached_to'], f'{key}.attached_to')
    if attached not in fingers:
        raise reader.fail(f'{key}.attached_to', f'{attached!r} is not a finger (fingers: '
                          f'{", ".join(sorted(fingers)) or "none"})')
    polygon = reader.polygon({k: v for k, v in sensor.items() if k in ('box', 'polygon')}, key,
                             name)
    if not _polygons_overlap(polygon, fingers[attached].polygon):
        raise reader.fail(f'{key}.attached_to', f'pad {name!r} does not touch finger {attached!r}')
    sides_raw = reader.mapping(sensor['sides'], f'{key}.sides', SENSOR_SIDES)
    if not sides_raw:
        raise reader.fail(f'{key}.sides', 'a sensor needs at least one sensing side')
    sides = {}
    for side, normal in sides_raw.items():
        vector = reader.vector(normal, f'{key}.sides.{side}', 2)
        norm = float(np.linalg.norm(vector))
        if norm < 1e-9:
            raise reader.fail(f'{key}.sides.{side}', 'normal must not be zero')
        sides[side] = vector / norm
    return Sensor(polygon, attached, sides)


def _polygons_overlap(a: Polygon, b: Polygon) -> bool:
    """Separating-axis test for two convex polygons (touching counts as overlapping)."""
    for polygon, other in ((a, b), (b, a)):
        for start, normal in zip(polygon.edge_starts, polygon.normals):
            if np.all((other.vertices - start) @ normal > 1e-9):
                return False
    return True


def _read_start(reader: _Reader, raw: Any, world: World) -> BeliefSpec:
    start = reader.mapping(raw, 'start', ('mean', 'std', 'particles', 'truncation'),
                           ('mean', 'std'))
    mean = reader.vector(start['mean'], 'start.mean', 3)
    std = reader.vector(start['std'], 'start.std', 3, 0.0)
    if np.any(mean[:2] < world.bounds_min) or np.any(mean[:2] > world.bounds_max):
        raise reader.fail('start.mean', f'{mean[:2].tolist()} lies outside the world bounds '
                          f'{world.bounds_min.tolist()}..{world.bounds_max.tolist()}')
    particles = reader.integer(start.get('particles', 20), 'start.particles', 1, MAX_PARTICLES)
    truncation = reader.number(start.get('truncation', 2.0), 'start.truncation', 0.0,
                               exclusive=True)
    return BeliefSpec(mean, std, particles, truncation)


#: Largest particle count a scenario or request may ask for.
MAX_PARTICLES = 2000


def _read_goal(reader: _Reader, raw: Any, world: World) -> GoalRegion:
    goal = reader.mapping(raw, 'goal', ('min', 'max', 'fraction'), ('min', 'max'))
    lower = reader.vector(goal['min'], 'goal.min', 3)
    upper = reader.vector(goal['max'], 'goal.max', 3)
    fraction = reader.number(goal.get('fraction', 1.0), 'goal.fraction', 0.0, exclusive=True,
                             maximum=1.0)
    region = GoalRegion(lower, upper, fraction)
    try:
        check_goal_region(region, world, 'goal', INDEX_AXIS_NAMES)
    except ProblemError as error:
        raise reader.fail(error.field, error.reason) from error
    return region


#: How :func:`check_goal_region` names the axes of a request (``goal.min.x``) ...
FIELD_AXIS_NAMES = ('.x', '.y', '.theta')
#: ... and of a scenario file (``goal.min[0]``).
INDEX_AXIS_NAMES = ('[0]', '[1]', '[2]')


def check_goal_region(goal: GoalRegion, world: World, field: str = 'goal',
                      axis_names: tuple[str, str, str] = FIELD_AXIS_NAMES) -> None:
    """
    Check that a goal region can contain particles: what needs no contact model.

    Every bound finite; ``min <= max`` on every axis (else the region is empty) and ``min < max``
    (else it has zero volume, and no particle of a spread belief ends exactly on it); the x-y box
    overlapping the world bounds; the fraction in (0, 1]. A region entirely in collision is found
    by
    :meth:`rcerrt_ros.planning.problem.Problem.check`.

    Args:
        goal: The region.
        world: The world whose bounds it must overlap.
        field: Name of the region in error messages.
        axis_names: Suffixes naming the axes after ``<field>.min`` / ``<field>.max``.

    Raises:
        ProblemError: (``INVALID_GOAL``) naming the bad bound, e.g. ``goal.max.theta``.
    """
    for index, axis in enumerate(axis_names):
        low, high = float(goal.lower[index]), float(goal.upper[index])
        low_name, high_name = f'{field}.min{axis}', f'{field}.max{axis}'
        for name, value in ((low_name, low), (high_name, high)):
            if not math.isfinite(value):
                raise ProblemError(name, f'must be a finite number, got {value}', 'INVALID_GOAL')
        if high < low:
            raise ProblemError(high_name, f'{high} is below {low_name} {low}: the region is empty',
                               'INVALID_GOAL')
        if high == low:
            raise ProblemError(high_name, f'equals {low_name} ({low}): the region has zero volume',
                               'INVALID_GOAL')
    for index, axis in enumerate(axis_names[:2]):
        low, high = float(goal.lower[index]), float(goal.upper[index])
        world_low, world_high = float(world.bounds_min[index]), float(world.bounds_max[index])
        extent = (
            f'the world spans {world_low}..{world_high} on this axis: the region lies outside the '
            'world')
        if high < world_low:
            raise ProblemError(f'{field}.max{axis}', f'{high} is below {extent}', 'INVALID_GOAL')
        if low > world_high:
            raise ProblemError(f'{field}.min{axis}', f'{low} is above {extent}', 'INVALID_GOAL')
    if not 0.0 < goal.fraction <= 1.0:
        raise ProblemError(f'{field}.fraction', f'must be in (0, 1], got {goal.fraction}',
                           'INVALID_GOAL')


def _read_planner(reader: _Reader, raw: Any) -> PlannerSettings:
    defaults = PlannerSettings()
    names = tuple(PlannerSettings.__dataclass_fields__)
    planner = reader.mapping(raw or {}, 'planner', names)
    values: dict[str, Any] = {}
    for name, value in planner.items():
        key = f'planner.{name}'
        default = getattr(defaults, name)
        if isinstance(default, bool):
            values[name] = reader.boolean(value, key)
        elif isinstance(default, int):
            values[name] = reader.integer(
                value, key,
                0 if name in ('seed', 'validation_particles', 'max_repairs', 'sibling_refill')
                else 1)
        elif name in ('gamma', 'goal_bias', 'min_success', 'friction_spread',
                      'validation_friction_spread'):
            values[name] = reader.number(value, key, 0.0, maximum=1.0)
        elif name == 'face_force_angle':
            values[name] = reader.number(value, key, 0.0, exclusive=True, maximum=math.pi)
        elif name in ('location_margin', 'angle_margin', 'clearance_margin', 'model_error',
                      'goal_margin', 'model_friction', 'validation_friction',
                      'max_connect_deflection'):
            values[name] = reader.number(value, key, 0.0)
        else:
            values[name] = reader.number(value, key, 0.0, exclusive=True)
    return replace(defaults, **values)


def scenario_from_mapping(raw: Any, source: str = '<mapping>') -> Scenario:
    """
    Build and validate a scenario from a parsed YAML mapping.

    Raises:
        ScenarioError: naming ``source``, the key and the reason.
    """
    reader = _Reader(source)
    top = reader.mapping(raw, '',
                         ('name', 'description', 'world', 'gripper', 'start', 'motion_noise',
                          'goal', 'planner'), ('name', 'world', 'gripper', 'start', 'goal'))
    name = reader.string(top['name'], 'name')
    description = top.get('description', '')
    if not isinstance(description, str):
        raise reader.fail('description',
                          f'expected a string, got {type(description).__name__} {description!r}')
    world = _read_world(reader, top['world'])
    gripper = _read_gripper(reader, top['gripper'])
    start = _read_start(reader, top['start'], world)
    noise_raw = reader.mapping(top.get('motion_noise', {'std': [0.0, 0.0, 0.0]}), 'motion_noise',
                               ('std',), ('std',))
    motion_noise = reader.vector(noise_raw['std'], 'motion_noise.std', 3, 0.0)
    goal = _read_goal(reader, top['goal'], world)
    planner = _read_planner(reader, top.get('planner'))
    return Scenario(name, source, description, world, gripper, start, motion_noise, goal, planner)


def load_scenario(path: str | os.PathLike) -> Scenario:
    """
    Load and validate a scenario YAML file.

    Raises:
        ScenarioError: when the file is missing, not YAML, or invalid.
    """
    source = str(path)
    try:
        text = Path(path).read_text(encoding='utf-8')
    except OSError as error:
        raise ScenarioError(source, '<file>', f'cannot read: {error.strerror}') from error
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ScenarioError(source, '<file>', f'not valid YAML: {error}') from error
    return scenario_from_mapping(raw, source)


def scenario_dirs() -> list[Path]:
    """
    Folders searched for shipped scenarios, in order.

    The package's ament share folder (``share/rcerrt_ros/config``, found through the ament index
    or below ``sys.prefix`` for a pip install), then the source tree's ``config/``.
    """
    folders: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
        try:
            folders.append(Path(get_package_share_directory('rcerrt_ros')) / 'config')
        except (PackageNotFoundError, ValueError, LookupError, OSError):
            pass
    except ImportError:
        pass
    folders.append(Path(sys.prefix) / 'share' / 'rcerrt_ros' / 'config')
    folders.append(Path(__file__).resolve().parents[2] / 'config')
    return [f for f in folders if f.is_dir()]


def shipped_scenario_paths() -> dict[str, Path]:
    """
    Return the shipped scenario files by name (``grasp``, ...).

    First folder of :func:`scenario_dirs` first.

    Every YAML file in those folders that is not a ROS parameter file (whose top-level keys hold
    ``ros__parameters``) counts; it is not loaded here.
    """
    found: dict[str, Path] = {}
    for folder in scenario_dirs():
        for path in sorted(folder.glob('*.yaml')):
            if path.stem in found:
                continue
            try:
                raw = yaml.safe_load(path.read_text(encoding='utf-8'))
            except (OSError, yaml.YAMLError):
                continue
            if isinstance(raw,
                          Mapping) and not any(isinstance(v, Mapping) and 'ros__parameters' in v
                                               for v in raw.values()):
                found[path.stem] = path
    return found


def unknown_scenario_message(name: str, known: Iterable[str]) -> str:
    """
    Return the one message of an unknown scenario, at start-up, on the command line or in requests.

    Args:
        name: The name (or path) given.
        known: The names that would have been accepted.
    """
    return f'unknown scenario {name!r} (known: {", ".join(sorted(known))})'


def resolve_scenario_path(name_or_path: str) -> Path:
    """
    Turn a scenario name (``grasp``) or a path into a path to a YAML file.

    Raises:
        UnknownScenarioError: when no such file exists (the message lists the shipped names).
    """
    candidate = Path(name_or_path)
    if candidate.suffix in ('.yaml', '.yml') and candidate.is_file():
        return candidate
    for folder in scenario_dirs():
        for suffix in ('', '.yaml', '.yml'):
            path = folder / f'{name_or_path}{suffix}'
            if path.is_file():
                return path
    raise UnknownScenarioError(name_or_path,
                               unknown_scenario_message(name_or_path, shipped_scenario_paths()))
