"""
A ROS-free pymunk simulation of the planar gripper with fingertip force-torque sensors.

The world of a :class:`~rcerrt_ros.planning.scenario.Scenario` becomes static pymunk polygons; the
gripper is one dynamic body carrying a polygon per part and per sensor pad, its body frame being
the gripper frame (palm centre, fingers to -y). No gravity: the scene is a top-down planar view.

Tracking the commanded twist (compliant, with bounded force and torque), two modes:

* ``'joints'`` (default): a kinematic control body moves with the commanded twist and drags the
  gripper through a :class:`pymunk.PivotJoint` (``max_force = gripper.max_force``) and a
  :class:`pymunk.GearJoint` (``max_force = gripper.max_torque``), both with ``max_bias = 0``: pure
  velocity constraints, no position correction and so no wind-up after the gripper was held back.
  In contact, whichever bound saturates first yields: a contact whose lever arm about the palm
  centre exceeds ``max_torque / max_force`` (0.1 m for the grasp scenario) lets the gripper pivot
  while the palm centre keeps the commanded velocity; a shorter one lets it translate.
* ``'damper'``: a generalised damper, the planner's own contact model. Each step the body gets the
  force ``b (v_cmd - v)`` and the torque ``b r**2 (omega_cmd - omega)`` (``r`` = the scenario's
  ``planner.rotation_radius``), discretised implicitly and clamped to the same bounds. Contacts
  then leave exactly the velocity that is closest to the command in the planner's metric
  (frictionless; exact while the bounds are not reached), at the price of a first-order lag of
  ``mass / b`` in free space.

How close each mode comes to the planner's model (grasp scenario, tilted at 0.3 rad, pushed down
at 0.1 m/s onto the floor with one pad corner): both pivot about the corner until the second pad
touches, along the same path (the palm centre keeps its x, the corner slides), and end at the same
pose (theta = -0.031, both pads down). ``'damper'`` follows the planner's projected velocity to
within 2 mm/s, and the end poses of connect motions into contact of the planner's
:class:`~rcerrt_ros.planning.forward_model.ForwardSimulator` to within about 6 mm and 0.03 rad;
``'joints'`` rotates about twice as fast (the palm centre keeps the full commanded speed), so the
same commanded displacement ends up to 0.2 rad further round, and with a lateral command component
its path differs (the damper splits the blocked motion between translation and rotation,
``'joints'`` gives it all to one). ``'damper'`` stays linear while ``b |v_cmd - v|`` stays below
``max_force`` and ``b r**2 |omega_cmd - omega|`` below ``max_torque``: commands up to about 0.1 m/s
with the defaults. Friction drags the compliant ``'damper'`` gripper sideways while a corner slides
(0.1 gives about 3 cm over a 0.3 rad pivot), hence its default of 0; the stiff ``'joints'``
tracking hardly notices it.

In both modes the centre of gravity is the palm centre (the actuated point) and the moment of
inertia is ``mass * rotation_radius**2``: impacts, which pymunk resolves in the kinetic-energy
metric, then also project the velocity in the planner's C-space metric.

Speed (one core of an AMD EPYC, pymunk 7.4, 1 kHz steps, ``benchmarks/bench_event_mapping.py``):
real-time factor about 150 (``'joints'``) and 70 to 100 (``'damper'``) in free space, 17 to 29
while pushing with both pads on the floor (the Python contact callbacks dominate).

Wrenches: every step, a post-solve callback sums the contact impulses that world bodies apply to
each sensor pad (palm and finger shapes never contribute) and their moments about the pad's centre;
divided by the step they are the force and torque of that step, in the sensor frame (the gripper
frame axes, origin at the pad centroid). pymunk reports one total impulse per shape pair, so its
moment is taken at the centroid of that pair's contact points: exact for a vertex contact, the
centre of a flat edge contact otherwise. Levels on the grasp scenario at 0.1 m/s: one step of about
``mass * v_n / dt`` (100 N) at impact, then 6 to 20 N while pushing (``'joints'``: up to
``max_force``; ``'damper'``: about ``b * v``, 8 N when blocked).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import logging
import math
from typing import Any

import numpy as np
import pymunk
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.planning.scenario import Scenario

_LOG = logging.getLogger(__name__)

#: Collision types of the pymunk shapes.
_PART_TYPE = 1
_PAD_TYPE = 2
_WORLD_TYPE = 3
#: Tracking modes of :class:`GripperWorld`.
TRACKING_MODES = ('joints', 'damper')
#: Friction coefficient per tracking mode when none is given.
DEFAULT_FRICTION = {'joints': 0.1, 'damper': 0.0}


@dataclass(frozen=True, eq=False)
class Wrench:
    """
    A planar wrench measured by a fingertip sensor, in the sensor frame.

    Compared by identity (it holds an array); compare fields with ``np.allclose`` instead.

    Attributes:
        force: ``(fx, fy)`` [N], the force the world applies to the pad.
        torque: ``tz`` [N m] about the sensor origin (the pad centroid).
    """

    force: np.ndarray
    torque: float


def _finite_vector(value: Any, length: int, field: str,
                   code: str = 'INVALID_REQUEST') -> np.ndarray:
    """``value`` as a float vector of ``length`` finite numbers, or a :class:`ProblemError`."""
    try:
        vector = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as error:
        raise ProblemError(field, f'expected {length} numbers, got {value!r}', code) from error
    if vector.size != length:
        raise ProblemError(field, f'expected {length} numbers, got {vector.size}', code)
    if not np.all(np.isfinite(vector)):
        raise ProblemError(field, f'must be finite, got {vector.tolist()}', code)
    return vector


def _positive(value: float, field: str) -> float:
    """``value`` as a finite float > 0, or a :class:`ProblemError`."""
    number = float(value)
    if not math.isfinite(number) or number <= 0.0:
        raise ProblemError(field, f'must be a finite number > 0, got {value!r}')
    return number


class GripperWorld:
    """
    The gripper in its world, stepped at a fixed rate, with fingertip force-torque sensing.

    Args:
        scenario: The scenario (world bodies, gripper, start belief).
        dt: Fixed step [s] of :meth:`step`.
        substeps: pymunk steps per :meth:`step` (``dt / substeps`` each).
        friction: Coulomb friction coefficient between the gripper and the world; ``None`` picks
            the mode's default: 0.1 with ``'joints'`` (the planner models contacts as
            frictionless; a little friction keeps sliding realistic without sticking: a pad pushed
            with the full tracking force needs only 2 N of the 20 N bound to slide) and 0 with
            ``'damper'`` (whose compliance friction would drag sideways, see above).
        tracking: ``'joints'`` or ``'damper'`` (see the module docstring).
        damping: Translational damping ``b`` [N s/m] of the ``'damper'`` mode; the rotational one
            is ``b * rotation_radius**2``.
        mass: Gripper mass [kg]; the moment of inertia is ``mass * rotation_radius**2``.
        noise_std: Gaussian sensor noise std per component ``(fx [N], fy [N], tz [N m])``.
        bias: Sensor bias ``(fx, fy, tz)``, the same for every sensor, or a mapping from sensor
            name to its bias (sensors not named have none).
        seed: Seed of the sensor-noise generator.
        iterations: pymunk solver iterations.
        collision_slop: Penetration [m] pymunk allows before pushing bodies apart.

    Raises:
        ProblemError: when a parameter is out of range.
    """

    def __init__(self, scenario: Scenario, dt: float = 1e-3, substeps: int = 1,
                 friction: float | None = None, tracking: str = 'joints', damping: float = 80.0,
                 mass: float = 1.0, noise_std: Sequence[float] = (0.0, 0.0, 0.0),
                 bias: Sequence[float] | Mapping[str, Sequence[float]] = (0.0, 0.0, 0.0),
                 seed: int = 0, iterations: int = 20, collision_slop: float = 1e-4) -> None:
        self.scenario = scenario
        self.dt = _positive(dt, 'dt')
        if int(substeps) != substeps or substeps < 1:
            raise ProblemError('substeps', f'must be an integer >= 1, got {substeps!r}')
        self.substeps = int(substeps)
        if tracking not in TRACKING_MODES:
            raise ProblemError('tracking',
                               f'must be one of {", ".join(TRACKING_MODES)}, got {tracking!r}')
        self.tracking = tracking
        if friction is None:
            friction = DEFAULT_FRICTION[tracking]
        if not math.isfinite(friction) or friction < 0.0:
            raise ProblemError('friction', f'must be a finite number >= 0, got {friction!r}')
        self.friction = float(friction)
        self.damping = _positive(damping, 'damping')
        self.mass = _positive(mass, 'mass')
        self.rotation_radius = float(scenario.planner.rotation_radius)
        self.moment = self.mass * self.rotation_radius ** 2
        self.noise_std = _finite_vector(noise_std, 3, 'noise_std')
        if np.any(self.noise_std < 0.0):
            raise ProblemError('noise_std', f'must be >= 0, got {self.noise_std.tolist()}')
        self._noisy = bool(np.any(self.noise_std > 0.0))
        gripper = scenario.gripper
        self.sensor_names: tuple[str, ...] = tuple(sensor.name for sensor in gripper.sensors)
        self._bias = self._read_bias(bias)
        self._rng = np.random.default_rng(seed)
        self._origins = {sensor.name: np.asarray(sensor.origin, dtype=float)
                         for sensor in gripper.sensors}

        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.space.iterations = int(iterations)
        self.space.collision_slop = _positive(collision_slop, 'collision_slop')
        self._build_world()
        self._build_gripper()
        self.space.on_collision(_PAD_TYPE, _WORLD_TYPE, post_solve=self._on_pad_contact)
        self.space.on_collision(_PART_TYPE, _WORLD_TYPE, post_solve=self._on_part_contact)

        self._command = np.zeros(3)
        self._time = 0.0
        self._impulse = {name: np.zeros(3) for name in self.sensor_names}
        self._last = {name: np.zeros(3) for name in self.sensor_names}
        self._sum = {name: np.zeros(3) for name in self.sensor_names}
        self._summed_steps = 0
        self._touching: set[tuple[str, str]] = set()
        self._contacts: set[tuple[str, str]] = set()
        self.reset(scenario.start.mean, check_collision=False)

    # ------------------------------------------------------------------ construction
    def _read_bias(self,
                   bias: Sequence[float] | Mapping[str, Sequence[float]]) -> dict[str, np.ndarray]:
        if isinstance(bias, Mapping):
            unknown = sorted(set(bias) - set(self.sensor_names))
            if unknown:
                raise ProblemError('bias', f'unknown sensors {unknown} (sensors: '
                                   f'{list(self.sensor_names)})')
            return {name: _finite_vector(bias.get(name, (0.0, 0.0, 0.0)), 3, f'bias.{name}')
                    for name in self.sensor_names}
        vector = _finite_vector(bias, 3, 'bias')
        return {name: vector.copy() for name in self.sensor_names}

    def _build_world(self) -> None:
        static = self.space.static_body
        self._world_shapes: list[pymunk.Poly] = []
        for polygon in self.scenario.world.bodies:
            shape = pymunk.Poly(static, [tuple(v) for v in polygon.vertices])
            shape.friction = 1.0
            shape.elasticity = 0.0
            shape.collision_type = _WORLD_TYPE
            self._world_shapes.append(shape)
            self.space.add(shape)
        self._world_name = {shape: polygon.name for shape, polygon
                            in zip(self._world_shapes, self.scenario.world.bodies)}

    def _build_gripper(self) -> None:
        gripper = self.scenario.gripper
        self.body = pymunk.Body(self.mass, self.moment, body_type=pymunk.Body.DYNAMIC)
        self.body.center_of_gravity = (0.0, 0.0)
        self._robot_name: dict[pymunk.Shape, str] = {}
        self._pad_name: dict[pymunk.Shape, str] = {}
        self._robot_shapes: list[pymunk.Poly] = []
        polygons = [(part.polygon, _PART_TYPE) for part in gripper.parts]
        polygons += [(sensor.polygon, _PAD_TYPE) for sensor in gripper.sensors]
        for polygon, collision_type in polygons:
            shape = pymunk.Poly(self.body, [tuple(v) for v in polygon.vertices])
            shape.friction = self.friction
            shape.elasticity = 0.0
            shape.collision_type = collision_type
            self._robot_name[shape] = polygon.name
            if collision_type == _PAD_TYPE:
                self._pad_name[shape] = polygon.name
            self._robot_shapes.append(shape)
        self.space.add(self.body, *self._robot_shapes)
        self.control: pymunk.Body | None = None
        if self.tracking == 'joints':
            self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            pivot = pymunk.PivotJoint(self.control, self.body, (0.0, 0.0), (0.0, 0.0))
            pivot.max_bias = 0.0
            pivot.max_force = gripper.max_force
            gear = pymunk.GearJoint(self.control, self.body, 0.0, 1.0)
            gear.max_bias = 0.0
            gear.max_force = gripper.max_torque
            self.space.add(self.control, pivot, gear)

    # ------------------------------------------------------------------ collision callbacks
    def _on_pad_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        pad, other = arbiter.shapes
        name = self._pad_name[pad]
        impulse = arbiter.total_impulse
        points = arbiter.contact_point_set.points
        self._touching.add((name, self._world_name[other]))
        if not points:
            return
        px = sum(p.point_a.x + p.point_b.x for p in points) / (2.0 * len(points))
        py = sum(p.point_a.y + p.point_b.y for p in points) / (2.0 * len(points))
        local = self.body.world_to_local((px, py))
        origin = self._origins[name]
        rx, ry = local.x - origin[0], local.y - origin[1]
        c, s = math.cos(self.body.angle), math.sin(self.body.angle)
        fx = c * impulse.x + s * impulse.y
        fy = -s * impulse.x + c * impulse.y
        accumulated = self._impulse[name]
        accumulated[0] += fx
        accumulated[1] += fy
        accumulated[2] += rx * fy - ry * fx

    def _on_part_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        part, other = arbiter.shapes
        self._touching.add((self._robot_name[part], self._world_name[other]))

    # ------------------------------------------------------------------ stepping
    @property
    def time(self) -> float:
        """Return the simulated time [s] since construction."""
        return self._time

    def set_command(self, vx: float, vy: float, omega: float) -> None:
        """
        Set the commanded twist of the gripper frame, in the world frame.

        Args:
            vx: Linear velocity of the palm centre along world x [m/s].
            vy: Linear velocity along world y [m/s].
            omega: Angular velocity [rad/s].

        Raises:
            ProblemError: when a component is not finite.
        """
        self._command = _finite_vector((vx, vy, omega), 3, 'command')
        self._command_tuple = (float(self._command[0]), float(self._command[1]),
                               float(self._command[2]))
        if self.control is not None:
            self.control.velocity = (self._command[0], self._command[1])
            self.control.angular_velocity = self._command[2]

    def command(self) -> np.ndarray:
        """Return the commanded twist ``(vx, vy, omega)`` in the world frame."""
        return self._command.copy()

    def step(self) -> None:
        """Advance the simulation by one fixed step :attr:`dt`."""
        for name in self.sensor_names:
            self._impulse[name][:] = 0.0
        self._touching = set()
        h = self.dt / self.substeps
        for _ in range(self.substeps):
            if self.tracking == 'damper':
                self._apply_damper(h)
            self.space.step(h)
        self._time += self.dt
        self._contacts = self._touching
        for name in self.sensor_names:
            self._last[name] = self._impulse[name] / self.dt
            self._sum[name] += self._last[name]
        self._summed_steps += 1

    def advance(self, duration: float) -> int:
        """
        Step for ``duration`` seconds (rounded to whole steps).

        Returns:
            The number of steps taken.
        """
        if not math.isfinite(duration) or duration < 0.0:
            raise ProblemError('duration', f'must be a finite number >= 0, got {duration!r}')
        steps = int(round(duration / self.dt))
        for _ in range(steps):
            self.step()
        return steps

    def _apply_damper(self, h: float) -> None:
        """Set this substep's damper force and torque (implicit Euler, clamped to the bounds)."""
        gripper = self.scenario.gripper
        cmd = self._command_tuple
        b = self.damping
        gain = b * self.mass / (self.mass + h * b)
        velocity = self.body.velocity
        fx = gain * (cmd[0] - velocity.x)
        fy = gain * (cmd[1] - velocity.y)
        norm = math.hypot(fx, fy)
        if norm > gripper.max_force:
            fx, fy = fx * gripper.max_force / norm, fy * gripper.max_force / norm
        b_rot = b * self.rotation_radius ** 2
        gain_rot = b_rot * self.moment / (self.moment + h * b_rot)
        torque = gain_rot * (cmd[2] - self.body.angular_velocity)
        self.body.force = (fx, fy)
        self.body.torque = min(max(torque, -gripper.max_torque), gripper.max_torque)

    # ------------------------------------------------------------------ state
    def pose(self) -> np.ndarray:
        """Return the gripper frame ``(x, y, theta)`` in the world; theta is not wrapped."""
        position = self.body.position
        return np.array([position.x, position.y, self.body.angle])

    def velocity(self) -> np.ndarray:
        """Twist ``(vx, vy, omega)`` of the gripper frame (palm centre), world frame."""
        velocity = self.body.velocity_at_local_point((0.0, 0.0))
        return np.array([velocity.x, velocity.y, self.body.angular_velocity])

    def reset(self, pose: Sequence[float], check_collision: bool = True) -> None:
        """
        Teleport the gripper to ``pose``, with zero velocity, zero command and no wrench.

        Args:
            pose: ``(x, y, theta)`` of the gripper frame.
            check_collision: Refuse a pose in which the gripper penetrates the world.

        Raises:
            ProblemError: (code ``INVALID_START``) when the pose is not finite or in collision.
        """
        target = _finite_vector(pose, 3, 'pose', 'INVALID_START')
        if check_collision and self.collides(target):
            raise ProblemError('pose', f'{target.tolist()} is in collision with the world',
                               'INVALID_START')
        self._place(target)
        self.set_command(0.0, 0.0, 0.0)
        for name in self.sensor_names:
            self._impulse[name][:] = 0.0
            self._last[name] = np.zeros(3)
        self.clear_wrench_average()
        self._touching = set()
        self._contacts = set()

    def _place(self, pose: np.ndarray) -> None:
        bodies = [self.body] + ([self.control] if self.control is not None else [])
        for body in bodies:
            body.position = (float(pose[0]), float(pose[1]))
            body.angle = float(pose[2])
            body.velocity = (0.0, 0.0)
            body.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(self.body)

    def collides(self, pose: Sequence[float], margin: float = 0.0) -> bool:
        """
        Whether the gripper at ``pose`` penetrates the world deeper than ``margin`` [m].

        The gripper is put back where it was afterwards.
        """
        target = _finite_vector(pose, 3, 'pose')
        saved = (self.body.position, self.body.angle, self.body.velocity,
                 self.body.angular_velocity)
        self.body.position = (float(target[0]), float(target[1]))
        self.body.angle = float(target[2])
        self.space.reindex_shapes_for_body(self.body)
        try:
            for shape in self._robot_shapes:
                for info in self.space.shape_query(shape):
                    if info.shape in self._world_name and any(
                            p.distance < -margin for p in info.contact_point_set.points):
                        return True
            return False
        finally:
            self.body.position, self.body.angle = saved[0], saved[1]
            self.body.velocity, self.body.angular_velocity = saved[2], saved[3]
            self.space.reindex_shapes_for_body(self.body)

    def sample_start(self, rng: np.random.Generator, max_attempts: int = 10000) -> np.ndarray:
        """
        Draw a true start from the scenario's start belief and reset the gripper there.

        The belief is a Gaussian truncated at ``start.truncation`` standard deviations per axis
        (samples beyond are redrawn); samples in collision are rejected, as for the planner's
        particles.

        Args:
            rng: Random generator (seed it for a reproducible start).
            max_attempts: Draws before giving up.

        Returns:
            The pose ``(x, y, theta)``.

        Raises:
            ProblemError: (code ``INVALID_START``) when no collision-free sample was found.
        """
        start = self.scenario.start
        for _ in range(max_attempts):
            z = rng.standard_normal(3)
            if np.any(np.abs(z) > start.truncation):
                continue
            pose = start.mean + start.std * z
            if not self.collides(pose):
                self.reset(pose, check_collision=False)
                _LOG.debug('sampled start %s', pose.tolist())
                return pose
        raise ProblemError('start', f'no collision-free start in {max_attempts} draws',
                           'INVALID_START')

    # ------------------------------------------------------------------ sensing
    def _reading(self, name: str, true: np.ndarray) -> Wrench:
        value = true + self._bias[name]
        if self._noisy:
            value = value + self.noise_std * self._rng.standard_normal(3)
        return Wrench(force=value[:2].copy(), torque=float(value[2]))

    def wrenches(self) -> dict[str, Wrench]:
        """Sensor readings of the last step, per sensor name (noise drawn per call, plus bias)."""
        return {name: self._reading(name, self._last[name]) for name in self.sensor_names}

    def true_wrenches(self) -> dict[str, Wrench]:
        """Noise- and bias-free wrenches of the last step, per sensor name."""
        return {name: Wrench(force=self._last[name][:2].copy(), torque=float(self._last[name][2]))
                for name in self.sensor_names}

    def average_wrenches(self) -> dict[str, Wrench]:
        """
        Return the readings averaged over the steps since the last call or reset; clear them.

        This is what a sensor sampled slower than the physics reports (e.g. a 100 Hz publisher
        over 1 kHz steps). Noise and bias are added once to the average. Without a step since the
        last call, it is the last step's reading.
        """
        if self._summed_steps == 0:
            return self.wrenches()
        readings = {name: self._reading(name, self._sum[name] / self._summed_steps)
                    for name in self.sensor_names}
        self.clear_wrench_average()
        return readings

    def clear_wrench_average(self) -> None:
        """Restart the average of :meth:`average_wrenches`."""
        for name in self.sensor_names:
            self._sum[name] = np.zeros(3)
        self._summed_steps = 0

    def true_contacts(self) -> set[tuple[str, str]]:
        """Ground truth: the (robot shape, world body) pairs that touched during the last step."""
        return set(self._contacts)
