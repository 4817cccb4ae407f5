"""
Forward simulation of connect, guarded and slide actions for all particles at once.

The model is compliant, quasi-static motion (a generalised damper): at every sub-step the commanded
C-space displacement is projected onto the set allowed by the touching contacts,

    minimise (d - u)^T W (d - u)   subject to   J_i d >= -g_i
                                   (may leave a contact, never penetrate)

with ``W = diag(1, 1, rho^2)`` (``rho`` = rotation radius), ``J_i = [n, r x n]`` for a contact with
normal ``n`` (world into robot) at lever arm ``r`` from the gripper origin and ``g_i`` its gap. The
projection rotates the gripper when it pushes against an off-centre contact, so a fingertip pressed
on a flat surface pivots until the other side lands. A slide keeps its contact the way the executor
does, by commanding a motion that presses into it; it ends when the contact state changes. The
projected step is then swept against every vertex-edge pair that is not yet touching; the earliest
crossing ends the sub-step exactly at the new contact (within half the contact tolerance, well
under 1 mm).

With a friction coefficient ``mu`` (``model_friction``), every contact also carries a tangential
impulse ``|f_i| <= mu l_i`` along ``[t, r x t]`` that opposes its slip (Coulomb friction of the
damper's quasi-static motion), so that a slide is slowed, a pad's force leans back by up to
``atan(mu)`` and a pressed pad holds the gripper as a pivot. A particle pressing on one touching
pair is solved exactly (stick, slide either way, or separate); with more, by projected
Gauss-Seidel. The projection is :mod:`rcerrt_ros.planning.projection`; this module packs the
contacts, sweeps and senses.

Everything is vectorised over particles; the Python loop runs over sub-steps (one for a straight
translation in free space, more while rotating) and over the few constraint slots of the solver.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
import math
import threading

import numpy as np
from rcerrt_ros.planning.contact import ContactModel, FLAT_ANGLE
from rcerrt_ros.planning.geometry import rotate_vectors
from rcerrt_ros.planning.observation import ObservationModel
from rcerrt_ros.planning.projection import ContactRows, Projection

#: Rotation [rad] of a sub-step below which it is treated as a translation: distances are then
#: interpolated and the projection is not corrected to second order. The gripper's farthest point
#: is 0.87 m from its origin, so the error is below r a^2 / 2 = 0.5 um.
LINEAR_ROTATION = 1e-3

#: Share of a sub-step's command that contacts must turn away for the sub-step to count as
#: pressed (:func:`pressed_share`). Far below any sensed load (the damper pushes with ``damping``
#: times the blocked share of the speed: 8 mN per 0.1 % at 0.1 m/s), so that the model's pressed
#: length bounds what a force sensor can report.
PRESS_TOLERANCE = 1e-3


class ActionType(IntEnum):
    """Action types, numbered as in ``rcerrt_msgs/PlanAction``."""

    CONNECT = 1
    GUARDED = 2
    SLIDE = 3


class StopReason(IntEnum):
    """Why the simulation of one particle ended."""

    LENGTH_REACHED = 0
    SENSED_CONTACT = 1
    CONTACT_CHANGED = 2
    STEP_LIMIT = 3
    #: Still moving when the caller's ``stop_early`` check ended the simulation.
    STOPPED_EARLY = 4
    #: Executor only: a connect sensed in contact for longer than its plan allows.
    BLOCKED = 5
    #: Touched the world with a surface that senses nothing (``stop_on_silent_contact``).
    SILENT_CONTACT = 6


#: The reasons of particles whose simulation was cut short before their motion ended.
EARLY_STOPS = (StopReason.STOPPED_EARLY, StopReason.SILENT_CONTACT)


@dataclass(frozen=True)
class Action:
    """
    A commanded motion.

    Attributes:
        type: connect, guarded or slide.
        motion: ``(3,)`` commanded C-space displacement in the world frame [m, m, rad]. For guarded
            and slide actions it is the direction scaled by the maximum length: the motion ends
            earlier on a sensed contact (guarded) or a contact change (slide).
    """

    type: ActionType  # noqa: A003  (the action type of rcerrt_msgs/PlanAction)
    motion: np.ndarray

    def to_dict(self) -> dict:
        """JSON-friendly form."""
        return {'type': self.type.name.lower(), 'motion': [float(v) for v in self.motion]}

    @classmethod
    def from_dict(cls, data: dict) -> 'Action':
        """Inverse of :meth:`to_dict`."""
        return cls(ActionType[str(data['type']).upper()], np.asarray(data['motion'], dtype=float))


@dataclass(frozen=True)
class MotionNoise:
    """
    The relative motion noise of the planner's simulations, by where an action starts.

    An action is commanded ``motion * (1 + noise)`` with ``noise`` drawn per particle and axis
    (CERRT's model). The planner's model error (``planner.model_error``) is added only to actions
    that start in contact: free motion follows its command in the model as in the simulator, and
    the model's errors come from the contacts (friction that sticks or turns the gripper, a
    tracking that lags against them).

    Attributes:
        free: ``(3,)`` std of an action that starts with nothing sensed.
        contact: ``(3,)`` std of an action that starts in contact.
    """

    free: np.ndarray
    contact: np.ndarray

    @classmethod
    def of(cls, motion_noise: np.ndarray, model_error: float = 0.0) -> 'MotionNoise':
        """Return the scenario's ``motion_noise``, with ``model_error`` in contact (RSS)."""
        free = np.asarray(motion_noise, dtype=float)
        return cls(free, np.hypot(free, model_error))

    @classmethod
    def coerce(cls, noise: 'MotionNoise | np.ndarray') -> 'MotionNoise':
        """Return ``noise``; a ``(3,)`` array as the same std everywhere."""
        return noise if isinstance(noise, MotionNoise) else cls.of(noise)

    def draw(self, rng: np.random.Generator, shape: tuple[int, ...],
             in_contact: bool) -> np.ndarray | None:
        """
        Return the relative errors of ``shape[0]`` particles, or None where the std is 0.

        Nothing is drawn from ``rng`` where the std is 0.
        """
        scale = self.contact if in_contact else self.free
        if not np.any(scale > 0.0):
            return None
        return rng.normal(0.0, 1.0, shape) * scale


@dataclass
class Outcome:
    """
    Result of simulating one action for every particle.

    Attributes:
        configs: ``(P, 3)`` end configurations.
        bits: ``(P, NR, NW)`` contact state at the end.
        normals: ``(P, NR, 2)`` summed gripper-frame contact normals per robot surface.
        sensed: ``(P, NR)`` sensed sides at the end (the observable signature): pads loaded by the
            command beyond the force threshold.
        travel: ``(P,)`` distance actually moved, translation plus ``rho`` times rotation [m].
        reason: ``(P,)`` :class:`StopReason` values.
        penetration: ``(P,)`` deepest penetration at the end [m].
        forces: ``(P, S, 2)`` quasi-static force on each sensor pad at the end, gripper frame [N].
        torques: ``(P, S)`` quasi-static torque on each sensor pad about its sensor origin [N m].
        deflection: ``(P,)`` how far contacts turned the motion off its command, summed over
            sub-steps, translation plus ``rho`` times rotation [m]: 0 for a motion through free
            space or away from its start contacts.
        pressed: ``(P,)`` the commanded length of the sub-steps in which contacts turned the
            motion (:func:`pressed_share`) [m]: how long a pad pushed on the world during the
            action. The executor compares it with the time a pad is sensed during a connect.
    """

    def ambiguous(self, threshold: float, margin: float) -> np.ndarray:
        """
        Particles with a pad force within a factor ``margin`` of ``threshold`` (either side).

        Such a contact may or may not be reported at run time: a plan must not rely on it.
        """
        magnitude = np.linalg.norm(self.forces, axis=2)
        return ((magnitude > threshold / margin) & (magnitude < threshold * margin)).any(axis=1)

    configs: np.ndarray
    bits: np.ndarray
    normals: np.ndarray
    sensed: np.ndarray
    travel: np.ndarray
    reason: np.ndarray
    penetration: np.ndarray
    forces: np.ndarray
    torques: np.ndarray
    deflection: np.ndarray
    pressed: np.ndarray

    @classmethod
    def not_simulated(cls, configs: np.ndarray, like: 'Outcome') -> 'Outcome':
        """
        Return placeholders for particles whose simulation was skipped.

        They stay at their start, ``STOPPED_EARLY``.
        """
        count = len(configs)
        return cls(np.array(configs, dtype=float),
                   np.zeros((count,) + like.bits.shape[1:], dtype=bool),
                   np.zeros((count,) + like.normals.shape[1:]),
                   np.zeros((count,) + like.sensed.shape[1:], dtype=bool),
                   np.zeros(count), np.full(count, StopReason.STOPPED_EARLY, dtype=int),
                   np.zeros(count), np.zeros((count,) + like.forces.shape[1:]),
                   np.zeros((count,) + like.torques.shape[1:]), np.zeros(count),
                   np.zeros(count))

    def stopped(self) -> np.ndarray:
        """``(P,)`` which particles' simulation was cut short (:data:`EARLY_STOPS`)."""
        return np.isin(self.reason, EARLY_STOPS)

    def take(self, index: np.ndarray) -> 'Outcome':
        """Return the outcome of the particles ``index`` only."""
        return Outcome(**{name: getattr(self, name)[index] for name in _OUTCOME_FIELDS})

    @classmethod
    def combine(cls, parts: list[tuple[np.ndarray, 'Outcome']]) -> 'Outcome':
        """One outcome from outcomes of disjoint particle subsets, given with their indices."""
        index = np.concatenate([i for i, _ in parts])
        order = np.argsort(index, kind='stable')
        fields = {}
        for name in _OUTCOME_FIELDS:
            fields[name] = np.concatenate([getattr(o, name) for _, o in parts])[order]
        return cls(**fields)


_OUTCOME_FIELDS = tuple(Outcome.__dataclass_fields__)


@dataclass
class MotionState:
    """
    Every particle's state of motion during one simulation of an action.

    Attributes:
        command: ``(P, 3)`` each particle's commanded motion (noise applied).
        configs: ``(P, 3)`` configurations now.
        values: ``(2, P, N)`` their :meth:`ContactModel.pair_values
            <rcerrt_ros.planning.contact.ContactModel.pair_values>`, as the model keeps them:
            interpolated along a sub-step in which no particle turns by more than
            :data:`LINEAR_ROTATION` (an error below 0.5 um), computed otherwise.
        remaining: ``(P,)`` the share of the command still to go.
        travel, deflection, pressed: ``(P,)`` as in :class:`Outcome` [m], so far.
        reason: ``(P,)`` :class:`StopReason` values.
        running: ``(P,)`` whether the particle still moves.
        friction: ``(P,)`` Coulomb coefficients, None when frictionless.
    """

    command: np.ndarray
    configs: np.ndarray
    values: np.ndarray
    remaining: np.ndarray
    travel: np.ndarray
    deflection: np.ndarray
    pressed: np.ndarray
    reason: np.ndarray
    running: np.ndarray
    friction: np.ndarray | None

    def friction_of(self, index: np.ndarray) -> np.ndarray | None:
        """Return the friction coefficients of the particles ``index`` (None when frictionless)."""
        return _subset(self.friction, index)


@dataclass
class _Sweep(MotionState):
    """
    The state of one :meth:`ForwardSimulator.simulate` call, every particle's and the kernel's.

    Besides the :class:`MotionState`: the action, command lengths, the pad forces and sensed
    sides at the start and now, the contact state of finished particles and the depth of
    penetration (NaN: not computed since it moved), and with ``stop_on_silent_contact`` which
    particles touched the world silently at the start (``silent_at_start``, exempt) and which of
    the last sub-step's particles touched it at that sub-step's start (``silent_now``). The
    kernel's reuse state: the touching pairs packed at the end of the last sub-step (``packed``
    for the particles ``packed_for``), the touching pairs at every particle's current
    configuration (``final_contacts``) and the first projection of the next sub-step, solved with
    the pad forces (``speculative``).
    """

    action: 'Action'
    length: np.ndarray
    packed_for: np.ndarray | None
    packed: tuple | None
    final_contacts: tuple | None
    depth: np.ndarray
    speculative: tuple | None = None
    end_forces: np.ndarray | None = None
    start_sensed: np.ndarray | None = None
    end_sensed: np.ndarray | None = None
    finished_bits: np.ndarray | None = None
    silent_at_start: np.ndarray | None = None
    silent_now: np.ndarray | None = None


class SimulationInterrupted(Exception):
    """:attr:`ForwardSimulator.interrupt` was set during :meth:`ForwardSimulator.simulate`."""


class ForwardSimulator:
    """
    Simulates actions on particle sets with the compliant contact model.

    Attributes:
        interrupt: When set (from any thread), :meth:`simulate` stops before its next sub-step and
            raises :class:`SimulationInterrupted`; None (the default) for never. A planner points
            it at its cancel flag: one action can take hundreds of sub-steps.

    Args:
        model: Contact geometry of the scenario.
        rotation_radius: ``rho`` of the C-space metric [m/rad].
        max_rotation_step: Largest rotation per sub-step [rad] near and in contact. Far from
            obstacles the step grows with the clearance, up to 0.5 rad; steps that turn out to
            penetrate are halved.
        solver_iterations: Projected Gauss-Seidel sweeps of the contact projection.
        max_constraints: Most touching pairs used per particle (deepest first).
        max_substeps: Safety bound on sub-steps per action.
        damping: Damping of the executed twist tracking [N s/m] (the simulator's damper gain).
        speed: Commanded speed of the executor [m/s, C-space metric].
        force_threshold: Force [N] at which the executor's detector reports a contact.
        friction: Coulomb friction coefficient the model assumes at every gripper contact (0 for
            frictionless contacts).
        friction_spread: Relative spread of the friction over the particles of one simulation:
            their coefficients run evenly from ``friction * (1 - spread)`` to ``friction * (1 +
            spread)`` in particle order, so that a belief covers a range of frictions.
    """

    def __init__(self, model: ContactModel, rotation_radius: float = 0.5,
                 max_rotation_step: float = 0.1,
                 solver_iterations: int = 12, max_constraints: int = 8, max_substeps: int = 150,
                 damping: float = 80.0, speed: float = 0.1, force_threshold: float = 1.0,
                 observation: ObservationModel | None = None, friction: float = 0.0,
                 friction_spread: float = 0.0) -> None:
        self.model = model
        self.friction = friction
        self.friction_spread = friction_spread
        self.observation = observation or ObservationModel()
        self.rotation_radius = rotation_radius
        self.max_rotation_step = max_rotation_step
        self.max_constraints = max_constraints
        self.max_substeps = max_substeps
        self.damping = damping
        self.speed = speed
        self.force_threshold = force_threshold
        self.max_free_rotation_step = 0.5
        self._robot_radius = float(np.max(np.linalg.norm(model.robot_vertices, axis=1)))
        #: The projection of commanded steps onto the touching contacts.
        self.projection = Projection(rotation_radius, solver_iterations)
        self._metric = np.array([1.0, 1.0, rotation_radius])
        #: ``(3,)`` the C-space metric's scale per axis (rotations in metres at the rotation
        #: radius).
        self.metric = self._metric
        self.interrupt: threading.Event | None = None

    @classmethod
    def for_scenario(cls, model: ContactModel) -> 'ForwardSimulator':
        """
        Return the planner's simulator for ``model``'s scenario.

        It has the scenario's rotation radius, the gripper's damping, and the executor's speed and
        force threshold (``planner.execution_speed``, ``planner.contact_force_threshold``).
        """
        scenario = model.scenario
        settings = scenario.planner
        return cls(model, settings.rotation_radius, damping=scenario.gripper.damping,
                   speed=settings.execution_speed,
                   force_threshold=settings.contact_force_threshold,
                   observation=ObservationModel.from_settings(settings),
                   friction=settings.model_friction, friction_spread=settings.friction_spread)

    def particle_friction(self, count: int) -> np.ndarray | None:
        """
        Return the friction coefficient of each of ``count`` particles (None when frictionless).

        See ``friction_spread``.
        """
        if self.friction <= 0.0 or count == 0:
            return None
        position = (np.arange(count) + 0.5) / count if count > 1 else np.full(1, 0.5)
        return self.friction * (1.0 + self.friction_spread * (2.0 * position - 1.0))

    def simulate(self, particles: np.ndarray, action: Action, noise: np.ndarray | None = None,
                 start_sensed: np.ndarray | None = None,
                 stop_early: Callable[[np.ndarray, np.ndarray, np.ndarray], bool]
                 | None = None, stop_on_silent_contact: bool = False) -> Outcome:
        """
        Simulate ``action`` from every particle.

        What is *sensed* is what the executor's detector reports: the pads whose quasi-static
        force (:meth:`pad_forces`) reaches the force threshold while the command pushes, on the
        side the net force points at. A guarded move ends when a side is sensed that was not
        sensed at its start; a slide ends when the sensed set changes. A pad on another side that
        the observation margins cannot tell from its start side counts as on its start side
        (:meth:`read_as_start`, the executor's rule).

        Args:
            particles: ``(P, 3)`` start configurations.
            action: The commanded motion.
            noise: ``(P, 3)`` relative motion errors; particle ``i`` is commanded
                ``motion * (1 + noise[i])`` (CERRT's model). ``None`` for none.
            start_sensed: ``(P, NR)`` or ``(NR,)`` sides sensed at the start (the signature the
                executor expects there); None to take the pads loaded by this command.
            stop_early: Called whenever particles have finished, with the final contact state
                ``(F, NR, NW)``, sensed sides ``(F, NR)`` and travel ``(F,)`` of every finished
                particle so far (a finished particle's end state is final). Returning True ends
                the simulation at once: the particles still moving get reason ``STOPPED_EARLY``.
                The planner uses it to stop simulating an outcome it will reject anyway.
            stop_on_silent_contact: End the simulation at once when a particle touches the world
                with a surface that senses nothing (a palm or finger body), found at the start of
                a sub-step: it gets reason ``SILENT_CONTACT``, the particles still moving
                ``STOPPED_EARLY``. Particles touching so at their start are exempt. The planner
                rejects such an outcome with ``reject_silent_touches``: the executor would push on
                an unsensed contact.

        Returns:
            The :class:`Outcome` for every particle.

        Raises:
            SimulationInterrupted: when :attr:`interrupt` is set before a sub-step.
        """
        sweep = self._start_sweep(particles, action, noise, start_sensed, stop_early is not None)
        if stop_on_silent_contact:
            sweep.silent_at_start = self.touching_silently(sweep.packed[0], len(particles))
        for _ in range(self.max_substeps):
            index = sweep.running.nonzero()[0]
            if index.size == 0:
                break
            if self.interrupt is not None and self.interrupt.is_set():
                raise SimulationInterrupted
            done, end_values = self._substep(sweep, index)
            sweep.running[index[done]] = False
            if sweep.silent_now is not None and sweep.silent_now.any():
                silent = index[sweep.silent_now]
                sweep.reason[silent] = StopReason.SILENT_CONTACT
                sweep.running[silent] = False
                sweep.reason[sweep.running] = StopReason.STOPPED_EARLY
                break
            if (stop_early is not None and done.any()
                    and self._stops_early(sweep, index, done, end_values, stop_early)):
                sweep.reason[sweep.running] = StopReason.STOPPED_EARLY
                break
        else:
            sweep.reason[sweep.running] = StopReason.STEP_LIMIT
        return self._outcome(sweep)

    def _start_sweep(self, particles: np.ndarray, action: Action, noise: np.ndarray | None,
                     start_sensed: np.ndarray | None, early: bool) -> '_Sweep':
        """Return the state before the first sub-step, with the start's sensed sides."""
        model = self.model
        count = len(particles)
        # (An F-ordered array: the solver's products sum differently on another layout, so keep
        # it.)
        command = np.broadcast_to(action.motion, (count, 3)).astype(float)
        if noise is not None:
            command = command * (1.0 + noise)
        configs = np.array(particles, dtype=float)
        length = _norms(command * self._metric)
        friction = self.particle_friction(count)
        values = model.pair_values(configs)
        # The touching pairs at the end of one sub-step are those at the start of the next one:
        # packed once, for the pad forces there and the projection here (while no particle stops).
        packed = self.constraints(configs, values, command)
        sweep = _Sweep(action=action, command=command, configs=configs, values=values,
                       remaining=np.ones(count), travel=np.zeros(count),
                       deflection=np.zeros(count), pressed=np.zeros(count),
                       reason=np.full(count, int(StopReason.LENGTH_REACHED)), length=length,
                       running=length > 1e-12, friction=friction, packed_for=np.arange(count),
                       packed=packed,
                       final_contacts=packed[0] if action.type != ActionType.CONNECT else None,
                       # Deepest penetration at the current configuration where known (NaN: not
                       # computed since it moved).
                       depth=np.full(count, np.nan))
        if start_sensed is None:
            sweep.end_forces, sweep.speculative = self._pad_forces(
                configs, packed[1], command, project=sweep.remaining, length=length,
                friction=friction)
            start_sensed = self.sensed_from_forces(sweep.end_forces)
        else:
            # Only particles that do not move keep their start forces: the others' are replaced
            # after their first sub-step (or at the end of a connect).
            sweep.end_forces = np.zeros((count, len(model.sensor_surface_ids), 3))
            still = (~sweep.running).nonzero()[0]
            if still.size:
                sweep.end_forces[still] = self.pad_forces(configs[still],
                                                          values.take(still, axis=1),
                                                          command[still], _subset(friction, still))
        start_sensed = np.asarray(start_sensed)
        if start_sensed.shape != (count, len(model.robot_surfaces)):
            start_sensed = np.broadcast_to(start_sensed, (count, len(model.robot_surfaces)))
        sweep.start_sensed, sweep.end_sensed = start_sensed, start_sensed.copy()
        if early:
            sweep.finished_bits = np.zeros((count,) + model.bits_shape, dtype=bool)
        return sweep

    def _substep(self, sweep: '_Sweep', index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Move the running particles ``index`` one sub-step, to their first contact event at most.

        Returns:
            Which of them are done, and their pair values at the new configurations.
        """
        count = len(sweep.configs)
        everyone = index.size == count
        # Gathered with take: a C-ordered copy, so that its distance and along-edge blocks are
        # contiguous.
        sub_values = sweep.values if everyone else sweep.values.take(index, axis=1)
        sub_configs = sweep.configs if everyone else sweep.configs[index]
        command = sweep.command[index]
        fraction = sweep.remaining[index].copy()
        moved, hit, end_values = self._step(sweep, index, sub_configs, sub_values, fraction)
        new_configs = sub_configs + moved
        if everyone:
            sweep.configs, sweep.values = new_configs, end_values
        else:
            sweep.configs[index] = new_configs
            sweep.values[:, index] = end_values
        sweep.remaining[index] = np.maximum(sweep.remaining[index] - fraction * hit, 0.0)
        sweep.travel[index] += _norms(moved * self._metric)
        consumed = command * (fraction * hit)[:, None]
        turned = _norms((moved - consumed) * self._metric)
        sweep.deflection[index] += turned
        sweep.pressed[index] += pressed_share(_norms(consumed * self._metric), turned)
        done = sweep.remaining[index] <= 1e-9
        if sweep.action.type != ActionType.CONNECT:
            done |= self._sense(sweep, index, new_configs, end_values, everyone)
        return done, end_values

    def _step(self, sweep: '_Sweep', index: np.ndarray, sub_configs: np.ndarray,
              sub_values: np.ndarray,
              fraction: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return the motion of one sub-step, the share of it taken and the pair values after it.

        The command (``fraction`` of what remains; shortened in place where the rotation would
        exceed its allowance) is projected onto the touching pairs and swept to the first new
        contact; a rotating step is backtracked out of any penetration.
        """
        allowance = self.rotation_allowance(sub_values)
        command = sweep.command[index]
        touch, rows = (self.constraints(sub_configs, sub_values, command)
                       if sweep.packed_for is None
                       else self._packed_subset(sweep.packed_for, sweep.packed, index))
        if sweep.silent_at_start is not None:
            sweep.silent_now = (self.touching_silently(touch, index.size)
                                & ~sweep.silent_at_start[index])
        first = self._speculative_step(sweep.speculative, sweep.packed_for, index, rows)
        sweep.packed_for = sweep.speculative = None
        sub_friction = sweep.friction_of(index)
        step = self.project(sub_configs, command * fraction[:, None], rows, first, sub_friction)
        rotation = np.abs(step[:, 2])
        scale = np.where(rotation > allowance, allowance / np.maximum(rotation, 1e-12), 1.0)
        if (scale < 1.0).any():
            # Project the shorter command again, so that the step still closes the contact gaps.
            fraction *= scale
            step = self.project(sub_configs, command * fraction[:, None], rows,
                                friction=sub_friction)
            rotation = np.abs(step[:, 2])
            step *= np.where(rotation > allowance, allowance / np.maximum(rotation, 1e-12),
                             1.0)[:, None]
        rotating = (np.abs(step[:, 2]) > LINEAR_ROTATION).any()
        model = self.model
        end_values = model.pair_values(sub_configs + step)
        hit = self.first_hit(sub_values, end_values, touch)
        moved = step * hit[:, None]
        if (hit < 1.0).any():
            if rotating:
                end_values = model.pair_values(sub_configs + moved)
            else:
                # Distances are linear in a translation: interpolate instead of recomputing.
                end_values = sub_values + hit[None, :, None] * (end_values - sub_values)
        if rotating:
            planned = _norms(moved * self._metric)
            moved, _, end_values, sweep.depth[index] = self.backtrack(
                sub_configs, moved, sub_values, end_values, sweep.depth[index])
            # A halved step consumed only its share of the command.
            hit = hit * np.where(planned > 1e-12, _norms(moved * self._metric)
                                 / np.maximum(planned, 1e-12), 1.0)
        else:
            sweep.depth[index] = np.nan
        return moved, hit, end_values

    def touching_silently(self, contacts: tuple[np.ndarray, np.ndarray],
                          count: int) -> np.ndarray:
        """``(count,)`` which particles touch the world with a silent surface in ``contacts``."""
        silent = np.zeros(count, dtype=bool)
        particle, pair = contacts
        silent[particle[self.model.pair_silent[pair]]] = True
        return silent

    def _sense(self, sweep: '_Sweep', index: np.ndarray, new_configs: np.ndarray,
               end_values: np.ndarray, everyone: bool) -> np.ndarray:
        """
        Pack the touching pairs after a guarded or slide sub-step and read what is sensed there.

        Returns:
            Which particles' contact event ends their motion.
        """
        command = sweep.command[index]
        sweep.packed_for, sweep.packed = index, self.constraints(new_configs, end_values,
                                                                 command)
        sweep.final_contacts = (sweep.packed[0] if everyone
                                else _merged_contacts(sweep.final_contacts, len(sweep.configs),
                                                      index, sweep.packed[0]))
        forces, sweep.speculative = self._pad_forces(new_configs, sweep.packed[1], command,
                                                     project=sweep.remaining[index],
                                                     length=sweep.length[index],
                                                     friction=sweep.friction_of(index))
        sensed = self.sensed_from_forces(forces)
        sweep.end_forces[index] = forces
        sweep.end_sensed[index] = sensed
        start = sweep.start_sensed[index]
        events = self.read_as_start(sensed, start, forces)
        if sweep.action.type == ActionType.GUARDED:
            changed = (events & ~start).any(axis=1)
            sweep.reason[index[changed]] = StopReason.SENSED_CONTACT
        else:
            changed = (events != start).any(axis=1)
            sweep.reason[index[changed]] = StopReason.CONTACT_CHANGED
        return changed

    def _stops_early(self, sweep: '_Sweep', index: np.ndarray, done: np.ndarray,
                     end_values: np.ndarray,
                     stop_early: Callable[[np.ndarray, np.ndarray, np.ndarray], bool]) -> bool:
        """Record the end states of the particles just done; ask ``stop_early`` about them all."""
        connect = sweep.action.type == ActionType.CONNECT
        done_positions = done.nonzero()[0]
        ended = index[done_positions]
        ended_values = end_values.take(done_positions, axis=1)
        ended_contacts = (None if connect
                          else _contacts_subset(sweep.packed[0], index.size, done_positions))
        sweep.finished_bits[ended] = self.model.summarize(sweep.configs[ended], ended_values,
                                                          with_penetration=False,
                                                          contacts=ended_contacts).bits
        if connect:
            forces = self.pad_forces(sweep.configs[ended], ended_values, sweep.command[ended],
                                     sweep.friction_of(ended))
            sweep.end_forces[ended] = forces
            sweep.end_sensed[ended] = self.sensed_from_forces(forces)
        finished = ~sweep.running
        return bool(stop_early(sweep.finished_bits[finished], sweep.end_sensed[finished],
                               sweep.travel[finished]))

    def _outcome(self, sweep: '_Sweep') -> 'Outcome':
        """Return the outcome of the sweep: the final contacts, what is sensed, the depths."""
        model = self.model
        depth = sweep.depth
        unknown = np.isnan(depth).nonzero()[0]
        if unknown.size:
            depth[unknown] = model.distance_penetration(sweep.values[0], unknown)
        final = model.summarize(sweep.configs, sweep.values, with_penetration=False,
                                contacts=sweep.final_contacts)
        end_forces, end_sensed = sweep.end_forces, sweep.end_sensed
        if sweep.action.type == ActionType.CONNECT:
            end_forces = self.pad_forces(sweep.configs, sweep.values, sweep.command,
                                         sweep.friction)
            end_sensed = self.sensed_from_forces(end_forces)
        return Outcome(sweep.configs, final.bits, final.normals, end_sensed, sweep.travel,
                       sweep.reason, depth, end_forces[..., :2].copy(),
                       end_forces[..., 2].copy(), sweep.deflection, sweep.pressed)

    def pad_forces(self, configs: np.ndarray, values: np.ndarray,
                   command: np.ndarray, friction: np.ndarray | None = None) -> np.ndarray:
        """
        Quasi-static force [N] on every sensor pad while pushing along ``command``.

        The damper tracking the commanded twist at ``speed`` pushes with ``damping`` times the part
        of the commanded velocity the contacts take away; a contact's share is its impulse in the
        velocity-level projection (gaps ignored).

        Args:
            configs: ``(P, 3)`` configurations.
            values: Their :meth:`ContactModel.pair_values`.
            command: ``(P, 3)`` commanded motions.
            friction: ``(P,)`` Coulomb coefficients (None for frictionless contacts): a sliding
                contact's force then turns against its slip.

        Returns:
            ``(P, S, 3)`` net wrench per sensor: force ``(fx, fy)`` in the gripper frame and torque
            ``tz`` about the sensor origin (the pad centroid), as the pad's sensor measures it.
        """
        return self._pad_forces(configs, self.constraints(configs, values, command)[1],
                                command, friction=friction)[0]

    def _pad_forces(self, configs: np.ndarray, rows: 'ContactRows | None', command: np.ndarray,
                    project: np.ndarray | None = None, length: np.ndarray | None = None,
                    friction: np.ndarray | None = None
                    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, int] | None]:
        """
        :meth:`pad_forces` from the touching pairs already packed by :meth:`constraints`.

        Args:
            project: ``(P,)`` fractions of ``command`` the next sub-step starts from: its first
                projection (:meth:`project`) is then solved in the same batch as the forces.
            length: ``(P,)`` the commands' lengths in the C-space metric, when already known.
            friction: As :meth:`pad_forces`; with friction no projection is solved ahead.

        Returns:
            The forces, and with ``project`` (and any touching pair) the first projection's steps,
            a mask of the particles whose solve fell back to projected Gauss-Seidel, and the slot
            count.
        """
        forces = np.zeros((len(configs), len(self.model.sensor_surface_ids), 3))
        if length is None:
            length = _norms(command * self._metric)
        if rows is None or not (length > 1e-12).any():
            return forces, None
        unit = command / np.maximum(length, 1e-12)[:, None]
        speculative = None
        projection = self.projection
        factor = projection.factor_of(rows)
        tangential = None
        if friction is not None and (friction > 0.0).any():
            _, impulse, tangential = projection.with_friction(unit, rows, np.zeros_like(rows.gaps),
                                                              friction, factor)
        elif project is None:
            _, impulse = projection.solve(unit, rows.jac, np.zeros_like(rows.gaps), rows.active,
                                          with_impulse=True, factor=factor)
        else:
            count = len(configs)
            fell_back = np.zeros(2 * count, dtype=bool)
            steps, impulse = self.projection.solve(
                np.concatenate([unit, command * project[:, None]]),
                np.concatenate([rows.jac, rows.jac]),
                np.concatenate([np.zeros_like(rows.gaps), rows.gaps]),
                np.concatenate([rows.active, rows.active]),
                with_impulse=True, split=count, fell_back=fell_back, factor=factor)
            impulse = impulse[:count]
            speculative = (steps[count:], fell_back[count:], rows.jac.shape[1])
        sensor = self.model.shape_sensor[rows.shape]
        on_pad = sensor >= 0
        if not on_pad.any():
            return forces, speculative
        particle, slot = rows.particle[on_pad], rows.slot[on_pad]
        # A row's force is its impulse times [n, r x n]: the torque about the gripper origin comes
        # with it; the pad's sensor measures it about the pad centroid.
        push = (impulse[particle, slot] * self.damping
                * self.speed)[:, None] * rows.jac[particle, slot]
        if tangential is not None:
            push += ((tangential[particle, slot] * self.damping * self.speed)[:, None]
                     * rows.tangent[particle, slot])
        np.add.at(forces, (particle, sensor[on_pad]), push)
        theta = configs[:, 2][:, None]
        force = forces[..., :2]
        origin = rotate_vectors(theta, self.model.sensor_origins[None, :, :])
        forces[..., 2] -= origin[..., 0] * force[..., 1] - origin[..., 1] * force[..., 0]
        forces[..., :2] = rotate_vectors(-theta, force)
        return forces, speculative

    @staticmethod
    def _speculative_step(speculative: tuple[np.ndarray, np.ndarray, int] | None,
                          solved_for: np.ndarray | None,
                          index: np.ndarray, rows: 'ContactRows | None') -> np.ndarray | None:
        """
        Return the first projection steps of the particles ``index``, solved ahead with pad forces.

        ``index`` is a subset of ``solved_for``. The steps are returned when they are exactly what
        :meth:`project` would compute: no particle on the fallback (whose result depends on its
        batch), and one slot in both or in neither (one slot has a solver of its own).
        """
        if speculative is None or rows is None or solved_for is None:
            return None
        steps, fell_back, slots = speculative
        if len(index) < len(solved_for):
            positions = np.searchsorted(solved_for, index)
            steps, fell_back = steps[positions], fell_back[positions]
        if fell_back.any() or (slots == 1) != (rows.jac.shape[1] == 1):
            return None
        return steps

    def sensed_from_forces(self, wrenches: np.ndarray) -> np.ndarray:
        """
        ``(P, NR)`` sensed sides.

        Pads whose force reaches the threshold, on the side their wrench locates the contact at
        (:meth:`ObservationModel.sides`, the executor's rule).
        """
        model = self.model
        sensed = np.zeros((wrenches.shape[0], len(model.robot_surfaces)), dtype=bool)
        magnitude = _norms(wrenches[..., :2])
        for index, ids in enumerate(model.sensor_surface_ids):
            loaded = (magnitude[:, index] >= self.force_threshold).nonzero()[0]
            if loaded.size:
                sensor = model.scenario.gripper.sensors[index]
                sides = self.observation.sides(sensor, wrenches[loaded, index, :2],
                                               wrenches[loaded, index, 2])
                sensed[loaded, ids[sides]] = True
        return sensed

    def read_as_start(self, sensed: np.ndarray, start_sensed: np.ndarray,
                      wrenches: np.ndarray) -> np.ndarray:
        """
        Read each pad that moved to another side on its start side, within the margins.

        ``sensed`` with each pad whose reading may be read on its start side within the
        observation margins put back on it. A motion ends on a contact event, and the executor
        does not take a side change that the margins cannot tell from the start side for one
        (friction turns a dragged pad's force, so a reading near a class boundary flips): the
        model ends its motions by the same rule.

        Args:
            sensed: ``(P, NR)`` sensed sides now.
            start_sensed: ``(P, NR)`` sides sensed at the motion's start.
            wrenches: ``(P, S, 3)`` pad wrenches now (force, torque about the sensor origin).

        Returns:
            ``(P, NR)`` the sides the motion's events are judged on.
        """
        events = sensed
        for index, ids in enumerate(self.model.sensor_surface_ids):
            now, before = sensed[:, ids], start_sensed[:, ids]
            moved = now.any(axis=1) & before.any(axis=1) & (now != before).any(axis=1)
            rows = moved.nonzero()[0]
            if rows.size == 0:
                continue
            sensor = self.model.scenario.gripper.sensors[index]
            possible = self.observation.candidates(sensor, wrenches[rows, index, :2],
                                                   wrenches[rows, index, 2])
            same = rows[(possible & before[rows]).any(axis=1)]
            if same.size:
                events = events.copy() if events is sensed else events
                events[same[:, None], ids[None, :]] = before[same]
        return events

    def backtrack(self, configs: np.ndarray, moved: np.ndarray, start_values: np.ndarray,
                  values: np.ndarray,
                  start_depth: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                    np.ndarray]:
        """
        Halve large rotating steps that ended deeper than they started.

        The chord sweep missed an arc.

        Every step rotating by more than ``LINEAR_ROTATION`` is checked. A particle that started
        slightly beneath an edge (within the model's depth limit) is halved only if the step took
        it deeper.

        Args:
            configs: ``(P, 3)`` start configurations; ``moved`` ``(P, 3)`` the steps.
            start_values: :meth:`ContactModel.pair_values` at ``configs``; ``values`` at ``configs
                + moved``.
            start_depth: ``(P,)`` penetration at ``configs`` where known, NaN where not.

        Returns:
            The corrected steps, end configurations, pair values and penetration at the end (NaN
            for the steps that were not checked).
        """
        model = self.model
        candidates = (np.abs(moved[:, 2]) > LINEAR_ROTATION).nonzero()[0]
        end_depth = np.full(len(configs), np.nan)
        limit = start_depth[candidates]
        unknown = np.isnan(limit)
        if unknown.any():
            rows = candidates[unknown]
            limit[unknown] = model.distance_penetration(start_values[0], rows)
        limit = np.maximum(limit, 0.0) + model.tolerance
        copied = False
        for _ in range(8):
            if candidates.size == 0:
                break
            depth = model.distance_penetration(values[0], candidates)
            end_depth[candidates] = depth
            deeper = depth > limit
            candidates, limit = candidates[deeper], limit[deeper]
            if candidates.size == 0:
                break
            if not copied:
                # Copies only when some step is halved (most sub-steps keep every step).
                values, moved, copied = values.copy(), moved.copy(), True
            moved[candidates] *= 0.5
            values[:, candidates] = model.pair_values(configs[candidates] + moved[candidates])
        else:
            end_depth[candidates] = np.nan
        return moved, configs + moved, values, end_depth

    @staticmethod
    def _packed_subset(packed_for: np.ndarray,
                       packed: tuple[tuple[np.ndarray, np.ndarray], 'ContactRows | None'],
                       index: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray],
                                                   'ContactRows | None']:
        """
        Return the packed touching pairs of the particles ``index`` (a subset of ``packed_for``).

        The rows :meth:`constraints` would pack for them, in the same order.
        """
        if len(index) == len(packed_for):
            return packed
        contacts, rows = packed
        positions = np.searchsorted(packed_for, index)
        renumber = np.full(len(packed_for), -1)
        renumber[positions] = np.arange(len(index))
        touch = _contacts_subset(contacts, len(packed_for), positions, renumber)
        if rows is None:
            return touch, None
        particle = renumber[rows.particle]
        keep = (particle >= 0).nonzero()[0]
        if keep.size == 0:
            return touch, None
        slot = rows.slot[keep]
        slots = int(slot.max()) + 1
        factor = rows.factor.take(positions,
                                  slots) if rows.factor is not None and slots > 1 else None
        return touch, ContactRows(rows.jac[positions, :slots], rows.gaps[positions, :slots],
                                  rows.active[positions, :slots], particle[keep], slot,
                                  rows.kind_b[keep],
                                  rows.vertex[keep], rows.edge[keep], rows.shape[keep],
                                  rows.tangent[positions, :slots], factor)

    def rotation_allowance(self, values: np.ndarray) -> np.ndarray:
        """
        Largest rotation per sub-step [rad] for each particle, from its clearance.

        The sweep treats vertex paths as straight chords; an arc of radius ``r`` turned by ``a``
        bulges ``r a^2 / 8`` beyond its chord. Allowing at most half the clearance keeps the sweep
        conservative far from obstacles, where large rotation steps are then safe, and falls back
        to ``max_rotation_step`` near and in contact.

        Args:
            values: ``(2, P, N)`` :meth:`ContactModel.pair_values`.
        """
        model = self.model
        # Clearances beyond ``far`` all allow the largest step: only pairs closer than that are
        # gathered.
        far = self._robot_radius * self.max_free_rotation_step ** 2 / 4.0 * (1.0 + 1e-9)
        dist, along = values
        clearance = np.full(len(dist), far)
        flat = np.flatnonzero((dist < far) & (dist > -model.depth_limit))
        if flat.size:
            particle, pair = np.divmod(flat, model.pair_count)
            gathered = along.take(flat)
            within = ((gathered >= 0.0) & (gathered <= model.pair_edge_length[pair])).nonzero()[0]
            np.minimum.at(clearance, particle[within], dist.take(flat[within]))
        allowed = np.sqrt(4.0 * clearance.clip(0.0, 1.0)
                          / self._robot_radius).clip(self.max_rotation_step,
                                                     self.max_free_rotation_step)
        # Near and in contact the step is bounded; the second-order projection keeps touching
        # contacts on their edges over such steps.
        return np.where(clearance <= 2.0 * model.tolerance, self.max_rotation_step, allowed)

    def constraints(self, configs: np.ndarray, values: np.ndarray,
                    command: np.ndarray | None = None
                    ) -> tuple[tuple[np.ndarray, np.ndarray], 'ContactRows | None']:
        """
        Return the touching pairs of each particle as solver rows (None when nothing touches).

        Args:
            configs: ``(P, 3)`` configurations.
            values: Their :meth:`ContactModel.pair_values`.
            command: ``(P, 3)`` the commanded motions, which pick the row of each corner contact
                (:meth:`_corner_rows`); None to keep every row.

        Returns:
            The touching pairs (:meth:`ContactModel.touching_pairs`: particles and flat pair
            numbers) and the packed constraints.
        """
        model = self.model
        touching_particle, touching_pair, at_ends = model.touching_pairs(values, at_ends=True)
        contacts = (touching_particle, touching_pair)
        if touching_particle.size == 0:
            return contacts, None
        # Contact A: gripper vertex on a world edge; contact B: world vertex on a gripper edge.
        # Rows [normal_x, normal_y, lever x normal] are written in place, A rows first (each kind
        # in the order of the touching pairs).
        kind_b = contacts[1] >= model.pair_count_a
        by_kind = np.argsort(kind_b, kind='stable')
        particle, pair, kind_b, at_ends = (contacts[0][by_kind], contacts[1][by_kind],
                                           kind_b[by_kind], at_ends[by_kind])
        count_a = particle.size - int(np.count_nonzero(kind_b))
        vertex, edge = model.pair_vertex[pair], model.pair_edge[pair]
        lever, jacobian = self._contact_rows(configs, particle, vertex, edge, count_a)
        gap = values[0][particle, pair]
        # Corners meet only at the ends of edges.
        corners = at_ends.nonzero()[0] if command is not None else ()
        if len(corners) > 1:
            kept = self._corner_rows(particle[corners], kind_b[corners], vertex[corners],
                                     edge[corners],
                                     jacobian[corners], command)
            if kept is not None and not kept.all():
                kept_rows = np.ones(particle.size, dtype=bool)
                kept_rows[corners[~kept]] = False
                particle, pair, kind_b, vertex, edge = (particle[kept_rows], pair[kept_rows],
                                                        kind_b[kept_rows],
                                                        vertex[kept_rows], edge[kept_rows])
                jacobian, gap, lever = jacobian[kept_rows], gap[kept_rows], lever[kept_rows]

        return contacts, self._packed_rows(len(configs), particle, pair, kind_b, vertex, edge,
                                           jacobian, gap, lever)

    def _contact_rows(self, configs: np.ndarray, particle: np.ndarray, vertex: np.ndarray,
                      edge: np.ndarray, count_a: int) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the levers ``(C, 2)`` and rows ``(C, 3)`` of the touching pairs, A pairs first.

        Contact A: gripper vertex on a world edge; contact B: world vertex on a gripper edge. A
        row is ``[normal_x, normal_y, lever x normal]``, the first ``count_a`` of kind A.
        """
        model = self.model
        p_a, v_a, e_a = particle[:count_a], vertex[:count_a], edge[:count_a]
        p_b, w_b, e_b = particle[count_a:], vertex[count_a:], edge[count_a:]
        theta = configs[:, 2]
        lever = np.empty((particle.size, 2))
        jacobian = np.empty((particle.size, 3))
        local = model.robot_vertices[v_a]
        c, s = np.cos(theta[p_a]), np.sin(theta[p_a])
        lever[:count_a, 0] = c * local[:, 0] - s * local[:, 1]
        lever[:count_a, 1] = s * local[:, 0] + c * local[:, 1]
        jacobian[:count_a, :2] = model.world_edge_normal[e_a]
        edge_normal = model.robot_edge_normal[e_b]
        c, s = np.cos(theta[p_b]), np.sin(theta[p_b])
        jacobian[count_a:, 0] = -(c * edge_normal[:, 0] - s * edge_normal[:, 1])
        jacobian[count_a:, 1] = -(s * edge_normal[:, 0] + c * edge_normal[:, 1])
        lever[count_a:] = model.world_vertices[w_b] - configs[p_b, :2]
        jacobian[:, 2] = lever[:, 0] * jacobian[:, 1] - lever[:, 1] * jacobian[:, 0]
        return lever, jacobian

    def _packed_rows(self, count: int, particle: np.ndarray, pair: np.ndarray,
                     kind_b: np.ndarray, vertex: np.ndarray, edge: np.ndarray,
                     jacobian: np.ndarray, gap: np.ndarray, lever: np.ndarray) -> 'ContactRows':
        """Pack the rows of ``count`` particles into ``(P, K)`` slots, deepest contacts first."""
        order = np.lexsort((gap, particle))
        counts = np.bincount(particle, minlength=count)
        slot = np.arange(particle.size) - (np.cumsum(counts) - counts)[particle[order]]
        used = slot < self.max_constraints
        keep, slot = order[used], slot[used]
        slots = int(slot.max()) + 1
        jac = np.zeros((count, slots, 3))
        gaps = np.zeros((count, slots))
        active = np.zeros((count, slots), dtype=bool)
        tangent = np.zeros((count, slots, 3))
        jac[particle[keep], slot] = jacobian[keep]
        gaps[particle[keep], slot] = gap[keep]
        active[particle[keep], slot] = True
        # t = (-n_y, n_x), and r x t = r . n.
        kept_lever, kept_row = lever[keep], jacobian[keep]
        tangent[particle[keep], slot] = np.stack(
            [-kept_row[:, 1], kept_row[:, 0],
             kept_lever[:, 0] * kept_row[:, 0] + kept_lever[:, 1] * kept_row[:, 1]], axis=1)
        return ContactRows(jac, gaps, active, particle[keep], slot, kind_b[keep], vertex[keep],
                           edge[keep], self.model.pair_shape[pair[keep]], tangent)

    def _corner_rows(self, particle: np.ndarray, kind_b: np.ndarray, vertex: np.ndarray,
                     edge: np.ndarray,
                     jacobian: np.ndarray, command: np.ndarray) -> np.ndarray | None:
        """
        Which touching pairs to keep as rows where a gripper corner meets a world corner.

        Two pairs meet at a corner when each one's vertex is an end of the other's edge, or when
        one vertex touches both edges of the other polygon's corner. Unless their lines coincide
        (edges lying on each other), the polygons stay apart there if the vertex stays outside
        *either* line: the free motions are the union of the half-planes, not their intersection,
        which would hold the corner fast (or, where the corners overlap, push it out both ways at
        once). The command picks the half-plane: the row it violates least in the metric the
        projection uses, or every row it does not violate at all.

        Args:
            particle, kind_b, vertex, edge: The touching pairs near an end of their edges, as
                :meth:`constraints` splits them.
            jacobian: ``(C, 3)`` their rows.
            command: ``(P, 3)`` the commanded motions.

        Returns:
            A mask of the pairs to keep, or None to keep all.
        """
        model = self.model
        # Each pair's two corners: its vertex with either end of its edge (edge i starts at vertex
        # i; each kind's edges are numbered on their own, so each is looked up in its own table).
        end = np.empty_like(edge)
        end[~kind_b] = model.world_edge_end[edge[~kind_b]]
        end[kind_b] = model.robot_edge_end[edge[kind_b]]
        ends = np.stack([edge, end], axis=1)
        own = np.broadcast_to(vertex[:, None], ends.shape)
        robot_vertex = np.where(kind_b[:, None], ends, own)
        world_vertex = np.where(kind_b[:, None], own, ends)
        key = ((particle[:, None] * len(model.robot_vertices) + robot_vertex)
               * len(model.world_vertices)
               + world_vertex).ravel()
        _, group, counts = np.unique(key, return_inverse=True, return_counts=True)
        shared = (counts[group] > 1).nonzero()[0]
        if shared.size == 0:
            return None
        rows, group = shared // 2, group[shared]
        normal = jacobian[rows, :2]
        # Rows whose lines (nearly) coincide are one contact along both edges: they are kept
        # together.
        member = np.zeros(counts.size, dtype=int)
        np.maximum.at(member, group, rows)
        reference = jacobian[member[group], :2]
        turn = np.zeros(counts.size)
        np.maximum.at(turn, group,
                      np.abs(normal[:, 0] * reference[:, 1] - normal[:, 1] * reference[:, 0]))
        corner = (turn[group] > math.sin(FLAT_ANGLE)).nonzero()[0]
        if corner.size == 0:
            return None
        rows, group = rows[corner], group[corner]
        row = jacobian[rows]
        violation = (np.maximum(-np.sum(row * command[particle[rows]], axis=1), 0.0)
                     / np.sqrt(np.sum(row * row * self.projection.weight_inverse, axis=1)))
        least = np.full(counts.size, np.inf)
        np.minimum.at(least, group, violation)
        kept = np.ones(particle.size, dtype=bool)
        kept[rows[violation > least[group]]] = False
        return kept

    def project(self, configs: np.ndarray, desired: np.ndarray, rows: 'ContactRows | None',
                first: np.ndarray | None = None,
                friction: np.ndarray | None = None) -> np.ndarray:
        """
        Project desired steps onto the contact constraints, to second order in the rotation.

        The first solve uses the linearised gaps (``first``: its result, when already known). Their
        exact values at the predicted step differ by the curvature of the rotating contacts; the
        second solve adds that difference, so that touching contacts stay touching (and do not sink
        in) over rotation steps of 0.1 rad. With ``friction`` (``(P,)`` Coulomb coefficients) both
        solves include the contacts' friction (:meth:`Projection.with_friction
        <rcerrt_ros.planning.projection.Projection.with_friction>`), and ``first`` is unused.
        """
        if rows is None:
            return desired.copy()
        factor = self.projection.factor_of(rows)
        if friction is not None and (friction > 0.0).any():
            def solve(gaps: np.ndarray) -> np.ndarray:
                return self.projection.with_friction(desired, rows, gaps, friction, factor)[0]
        else:
            def solve(gaps: np.ndarray) -> np.ndarray:
                return self.projection.solve(desired, rows.jac, gaps, rows.active, factor=factor)
        step = solve(rows.gaps) if first is None or friction is not None else first
        if not (np.abs(step[:, 2]) > LINEAR_ROTATION).any():
            return step
        predicted = configs + step
        exact = self._exact_gaps(predicted, rows)
        linear = rows.gaps[rows.particle, rows.slot] + np.sum(rows.jac[rows.particle, rows.slot]
                                                              * step[rows.particle], axis=1)
        corrected = rows.gaps.copy()
        corrected[rows.particle, rows.slot] += exact - linear
        return solve(corrected)

    def _exact_gaps(self, configs: np.ndarray, rows: 'ContactRows') -> np.ndarray:
        """Exact gap of every constraint row at ``configs`` (one per particle)."""
        model = self.model
        theta = configs[rows.particle, 2]
        c, s = np.cos(theta), np.sin(theta)
        gaps = np.empty(rows.particle.size)
        a = ~rows.kind_b
        if a.any():
            local = model.robot_vertices[rows.vertex[a]]
            position = configs[rows.particle[a]]
            ca, sa = c[a], s[a]
            px = position[:, 0] + ca * local[:, 0] - sa * local[:, 1]
            py = position[:, 1] + sa * local[:, 0] + ca * local[:, 1]
            e = rows.edge[a]
            normal = model.world_edge_normal[e]
            gaps[a] = px * normal[:, 0] + py * normal[:, 1] - model.world_offset_normal[e]
        b = rows.kind_b
        if b.any():
            world = model.world_vertices[rows.vertex[b]]
            position = configs[rows.particle[b]]
            cb, sb = c[b], s[b]
            dx = world[:, 0] - position[:, 0]
            dy = world[:, 1] - position[:, 1]
            lx, ly = cb * dx + sb * dy, -sb * dx + cb * dy
            e = rows.edge[b]
            normal = model.robot_edge_normal[e]
            gaps[b] = lx * normal[:, 0] + ly * normal[:, 1] - model.robot_offset_normal[e]
        return gaps

    def first_hit(self, start: np.ndarray, end: np.ndarray,
                  contacts: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """
        Fraction of the step at which the contact set first changes.

        A pair that is not touching changes when its vertex crosses the edge within its extent (the
        step ends with the vertex half a tolerance short of the edge); a touching pair changes when
        its vertex slides past an end of the edge or lifts off (the step ends just beyond). Only
        the pairs that cross the edge's line and the touching pairs (``contacts``, as
        :meth:`ContactModel.touching_pairs` gives them at the start) are gathered: a few of
        thousands.

        Args:
            start: ``(2, P, N)`` :meth:`ContactModel.pair_values` at the start of the step.
            end: The same at its end.
            contacts: The touching pairs at the start.
        """
        model = self.model
        tol = model.tolerance
        level = tol / 2.0
        (dist0, along0), (dist1, along1) = start, end
        hit = np.ones(len(dist0))
        flat = np.flatnonzero((dist1 < level) & (dist0 > level))
        if flat.size:
            particle, pair = np.divmod(flat, model.pair_count)
            d0, a0 = dist0.take(flat), along0.take(flat)
            length = model.pair_edge_length[pair]
            fraction = (d0 - level) / (d0 - dist1.take(flat))
            along = a0 + fraction * (along1.take(flat) - a0)
            # A pair touching at the start does not cross.
            within = (along >= -tol) & (along <= length + tol) & ~model.touching(d0, a0, length)
            np.minimum.at(hit, particle[within], fraction[within].clip(0.0, 1.0))
        particle, pair = contacts
        if particle.size == 0:
            return hit
        flat = particle * model.pair_count + pair
        a0, a1, d0, d1 = along0.take(flat), along1.take(flat), dist0.take(flat), dist1.take(flat)
        length = model.pair_edge_length[pair]
        for mask, fraction in ((a1 < -tol, lambda m: (-1.5 * tol - a0[m]) / (a1[m] - a0[m])),
                               (a1 > length + tol,
                                lambda m: (length[m] + 1.5 * tol - a0[m]) / (a1[m] - a0[m])),
                               (d1 > tol, lambda m: (1.5 * tol - d0[m]) / (d1[m] - d0[m]))):
            if mask.any():
                np.minimum.at(hit, particle[mask], fraction(mask).clip(0.0, 1.0))
        return hit


def _contacts_subset(contacts: tuple[np.ndarray, np.ndarray], count: int, positions: np.ndarray,
                     renumber: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the touching pairs of ``count`` particles restricted to the particles ``positions``.

    The pairs are those of :meth:`ContactModel.touching_pairs`; ``positions`` is increasing, and
    the particles are numbered by their place in it (``renumber``: that numbering of every
    particle, -1 for the others, when already built).
    """
    if renumber is None:
        renumber = np.full(count, -1)
        renumber[positions] = np.arange(len(positions))
    particle = renumber[contacts[0]]
    kept = (particle >= 0).nonzero()[0]
    return particle[kept], contacts[1][kept]


def _merged_contacts(contacts: tuple[np.ndarray, np.ndarray], count: int, index: np.ndarray,
                     replacement: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the touching pairs of ``count`` particles, those of the particles ``index`` replaced.

    ``replacement`` numbers them by their place in ``index``; the pairs are in
    :meth:`ContactModel.touching_pairs` order.
    """
    replaced = np.zeros(count, dtype=bool)
    replaced[index] = True
    kept = (~replaced[contacts[0]]).nonzero()[0]
    particle = np.concatenate([contacts[0][kept], index[replacement[0]]])
    pair = np.concatenate([contacts[1][kept], replacement[1]])
    # A stable sort by particle keeps each particle's pairs (all from one of the two lists) in
    # order.
    order = np.argsort(particle, kind='stable')
    return particle[order], pair[order]


def _subset(values: np.ndarray | None, index: np.ndarray) -> np.ndarray | None:
    """Return ``values[index]``, or None for None."""
    return None if values is None else values[index]


def pressed_share(consumed: np.ndarray, turned: np.ndarray) -> np.ndarray:
    """
    Return the commanded length of sub-steps that a contact pressed: ``consumed`` where it turned.

    A sub-step in which contacts turned the motion off its command by more than
    :data:`PRESS_TOLERANCE` (relative to the command consumed) pushed a pad on the world for its
    whole length: sub-steps end at the first new contact, so a contact does not start within one.

    Args:
        consumed: ``(P,)`` the commanded length each sub-step consumed [m, C-space metric].
        turned: ``(P,)`` how far contacts turned each one off its command [m].
    """
    return np.where(turned > PRESS_TOLERANCE * consumed + 1e-12, consumed, 0.0)


def _norms(vectors: np.ndarray) -> np.ndarray:
    """
    Euclidean norms over the last axis.

    Computed as ``np.linalg.norm(vectors, axis=-1)`` does (the same bits) without its argument
    handling.
    """
    return np.sqrt(np.add.reduce(vectors * vectors, axis=-1))
