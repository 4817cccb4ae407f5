"""
How often the planner's contact model predicts the signature that pymunk execution senses.

For one start configuration and one action, two answers are compared:

* the **model**: :class:`~rcerrt_ros.planning.forward_model.ForwardSimulator` (the planner's
  compliant damper model) simulates the action; its predicted signature is the set of
  ``sensor.side`` keys of :meth:`ContactModel.sensed_sides
  <rcerrt_ros.planning.contact.ContactModel.sensed_sides>` at the end;
* **execution**: the pymunk :class:`~rcerrt_ros.sim.gripper_world.GripperWorld` (``'damper'``
  tracking, 1 kHz) starts from the same configuration and runs the same primitive with the
  executor's own :class:`~rcerrt_ros.execution.executor.PrimitiveController` (same termination
  rules, driven by the :class:`~rcerrt_ros.execution.events.ContactEventDetector`); its signature
  is what the controller read.

They agree when the key sets are equal. Every disagreement gets a *kind* (``missed``: the model
predicts a contact execution did not sense; ``extra``: the reverse; ``wrong_side``: the same pads
with different sides; ``mixed``) and a *cause*, found from ground truth:

* ``stopped_differently``: the end poses differ and the two stopped for different reasons;
* ``path_diverged``: the end poses differ (more than ``pose_tolerance``, 1 cm or 0.03 rad), same
  stop reason;
* ``unloaded_contact``: the poses agree and the model's geometry at pymunk's end pose gives the
  model's answer, so the pad touches geometrically but was not sensed: it carried no force (a
  motion that leaves or slides along the contact) or less than the detector's threshold;
* ``force_without_touch``: the poses agree and execution sensed a contact the model's geometry does
  not see at that pose (gap above the model's 1 mm tolerance, or a pad face classified
  differently);
* ``near_contact``: the poses agree but the model's geometry at pymunk's end pose differs from the
  model's own end (within the tolerance of a touch).

Samples come from three sources: :func:`sample_actions` (starts from the scenario's start belief,
actions like the planner's generator; slides start from where a guarded move first touched),
:func:`plan_samples` (every action of a plan from the particles of its parent node), and the
executed primitives of :func:`~rcerrt_ros.execution.run.execute_in_simulation` with
``check_agreement=True``. :func:`measure_agreement` runs either of the first two.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
import logging
import math
from typing import Any

import numpy as np
from rcerrt_ros.execution.executor import ExecutorConfig
from rcerrt_ros.execution.run import sample_true_start, SimulatedGripper
from rcerrt_ros.planning.contact import classify_side, ContactModel
from rcerrt_ros.planning.forward_model import Action, ActionType, ForwardSimulator, StopReason
from rcerrt_ros.planning.geometry import rotate_vectors, wrap_angle
from rcerrt_ros.planning.plan import Plan
from rcerrt_ros.planning.scenario import Scenario

_LOG = logging.getLogger(__name__)

#: Longest seating move [m]: twice the model's contact tolerance.
SEAT_LENGTH = 0.002
#: Action types in the order of the default mix weights.
ACTION_TYPES = (ActionType.GUARDED, ActionType.SLIDE, ActionType.CONNECT)


@dataclass(frozen=True)
class AgreementCase:
    """
    One start and action to compare.

    Attributes:
        source: Where it came from (``belief`` or ``plan``).
        start: Start configuration ``(x, y, theta)``.
        action: The action.
        start_keys: Keys believed in contact at the start (the model's signature there; after
            ``approach`` when there is one).
        node: Plan node the action leaves (-1 when not from a plan).
        approach: A guarded move both sides run first from ``start``; the compared action then
            starts where each side's approach ended, as in execution (None: start at ``start``).
        seat: pymunk only: before the action, close the model's contact gap (up to its 1 mm
            tolerance) with a short guarded move along the contact normal, so that the pads touch
            as they do when execution arrives at a contact (None: no seating).
    """

    source: str
    start: np.ndarray
    action: Action
    start_keys: frozenset[str]
    node: int = -1
    approach: Action | None = None
    seat: np.ndarray | None = None


@dataclass(frozen=True)
class AgreementSample:
    """
    The comparison of one :class:`AgreementCase`.

    Attributes:
        case: The start and action.
        predicted: The model's signature keys.
        observed: The keys execution sensed.
        predicted_reason: Why the model's motion ended.
        observed_reason: Why execution's motion ended.
        predicted_end: The model's end configuration.
        observed_end: pymunk's pose when the motion stopped.
        geometric: The model's signature evaluated at ``observed_end`` (ground-truth geometry).
        touching: Pads pymunk's ground truth had touching when the motion stopped.
        predicted_travel: The model's travelled distance [m].
        observed_travel: Execution's commanded distance until it stopped [m].
        timed_out: Execution did not finish the primitive within its timeout.
        force_predicted: The model's end configuration read with force-based sensing
            (:func:`force_signature`: only pads the command presses with at least the detector's
            threshold), a proposed change of the model's signature.
        pose_tolerance: End poses closer than (metres, radians) count as the same pose.
    """

    case: AgreementCase
    predicted: frozenset[str]
    observed: frozenset[str]
    predicted_reason: StopReason
    observed_reason: StopReason
    predicted_end: np.ndarray
    observed_end: np.ndarray
    geometric: frozenset[str]
    touching: frozenset[str]
    predicted_travel: float
    observed_travel: float
    timed_out: bool = False
    force_predicted: frozenset[str] = frozenset()
    pose_tolerance: tuple[float, float] = (0.01, 0.03)

    @property
    def agrees(self) -> bool:
        """Whether the signatures are equal."""
        return self.predicted == self.observed

    @property
    def force_agrees(self) -> bool:
        """Whether force-based sensing of the model's end configuration matches execution."""
        return self.force_predicted == self.observed

    @property
    def end_error(self) -> tuple[float, float]:
        """Position [m] and orientation [rad] difference of the end poses."""
        delta = self.observed_end - self.predicted_end
        return float(np.hypot(delta[0], delta[1])), abs(float(wrap_angle(delta[2])))

    @property
    def kind(self) -> str:
        """``agree``, ``missed``, ``extra``, ``wrong_side`` or ``mixed``."""
        if self.agrees:
            return 'agree'
        if self.observed < self.predicted:
            return 'missed'
        if self.predicted < self.observed:
            return 'extra'
        pads = {k.split('.', 1)[0] for k in self.predicted}
        if pads == {k.split('.', 1)[0] for k in self.observed}:
            return 'wrong_side'
        return 'mixed'

    @property
    def cause(self) -> str:
        """Return the likely cause of a disagreement (see the module docstring), else ``agree``."""
        if self.agrees:
            return 'agree'
        if self.timed_out:
            return 'timed_out'
        position, angle = self.end_error
        if position > self.pose_tolerance[0] or angle > self.pose_tolerance[1]:
            if self.predicted_reason != self.observed_reason:
                return 'stopped_differently'
            return 'path_diverged'
        if self.geometric != self.predicted:
            return 'near_contact'
        if self.predicted - self.observed and not self.observed - self.predicted:
            return 'unloaded_contact'
        return 'force_without_touch'

    def describe(self) -> str:
        """One readable line."""
        position, angle = self.end_error
        motion = self.case.action.motion
        return (f'{self.case.action.type.name.lower():8s} from ({self.case.start[0]:+.3f}, '
                f'{self.case.start[1]:+.3f}, {self.case.start[2]:+.3f}) by ({motion[0]:+.3f}, '
                f'{motion[1]:+.3f}, {motion[2]:+.3f}) start {sorted(self.case.start_keys)}: model '
                f'{sorted(self.predicted)} ({self.predicted_reason.name.lower()}), pymunk '
                f'{sorted(self.observed)} ({self.observed_reason.name.lower()}), end poses '
                f'{position * 1000:.1f} mm / {angle:.3f} rad apart, geometry at pymunk end '
                f'{sorted(self.geometric)}, pads touching {sorted(self.touching)} -> '
                f'{self.kind}/{self.cause}')

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        return {'source': self.case.source, 'node': self.case.node,
                'start': [float(v) for v in self.case.start],
                'action': self.case.action.to_dict(), 'start_keys': sorted(self.case.start_keys),
                'predicted': sorted(self.predicted), 'observed': sorted(self.observed),
                'predicted_reason': self.predicted_reason.name,
                'observed_reason': self.observed_reason.name,
                'predicted_end': [float(v) for v in self.predicted_end],
                'observed_end': [float(v) for v in self.observed_end],
                'geometric': sorted(self.geometric),
                'touching': sorted(self.touching), 'predicted_travel': self.predicted_travel,
                'observed_travel': self.observed_travel, 'timed_out': self.timed_out,
                'force_predicted': sorted(self.force_predicted),
                'agrees': self.agrees, 'kind': self.kind, 'cause': self.cause}


@dataclass
class AgreementReport:
    """
    Agreement over many samples.

    Attributes:
        samples: Every comparison.
        config: The executor parameters execution used.
        skipped: Cases left out because their approach move already disagreed.
    """

    samples: list[AgreementSample] = field(default_factory=list)
    config: ExecutorConfig | None = None
    skipped: int = 0

    @property
    def total(self) -> int:
        """Return the number of samples."""
        return len(self.samples)

    @property
    def agreeing(self) -> int:
        """Return the number of samples whose signatures agree."""
        return sum(s.agrees for s in self.samples)

    @property
    def fraction(self) -> float:
        """Fraction that agree (nan without samples)."""
        return self.agreeing / self.total if self.samples else math.nan

    @property
    def force_fraction(self) -> float:
        """
        Fraction that would agree with force-based sensing in the model.

        NaN without samples.
        """
        return sum(s.force_agrees for s in self.samples) / self.total if self.samples else math.nan

    @property
    def disagreements(self) -> list[AgreementSample]:
        """Return the samples that disagree."""
        return [s for s in self.samples if not s.agrees]

    def by_action(self) -> dict[str, tuple[int, int]]:
        """Return ``{action type: (agreeing, total)}``."""
        result: dict[str, list[int]] = {}
        for sample in self.samples:
            entry = result.setdefault(sample.case.action.type.name.lower(), [0, 0])
            entry[0] += sample.agrees
            entry[1] += 1
        return {k: (v[0], v[1]) for k, v in result.items()}

    def by_cause(self) -> dict[str, int]:
        """Disagreements counted by ``kind/cause``."""
        return dict(Counter(f'{s.kind}/{s.cause}' for s in self.disagreements).most_common())

    def merged(self, other: 'AgreementReport') -> 'AgreementReport':
        """Both reports' samples together."""
        return AgreementReport(self.samples + other.samples, self.config or other.config,
                               self.skipped + other.skipped)

    def summary(self, details: int = 10) -> str:
        """
        Readable figures.

        The fraction, per action type, per cause, and the first disagreements.
        """
        if not self.samples:
            return 'model agreement: no samples'
        lines = [f'model agreement: {self.agreeing}/{self.total} = {100.0 * self.fraction:.1f} %'
                 + (f' ({self.skipped} cases skipped: their approach disagreed)' if self.skipped
                    else '')]
        for name, (good, count) in sorted(self.by_action().items()):
            lines.append(f'  {name:8s} {good}/{count} = {100.0 * good / count:.1f} %')
        lines.append(
            "  with force-based sensing of the model's end state: "
            f'{100.0 * self.force_fraction:.1f} %')
        causes = self.by_cause()
        if causes:
            lines.append('  disagreements by kind/cause: '
                         + ', '.join(f'{k} {v}' for k, v in causes.items()))
        for sample in self.disagreements[:details]:
            lines.append('    ' + sample.describe())
        return '\n'.join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        return {'total': self.total, 'agreeing': self.agreeing, 'fraction': self.fraction,
                'skipped': self.skipped,
                'force_fraction': self.force_fraction,
                'by_action': {k: list(v) for k, v in self.by_action().items()},
                'by_cause': self.by_cause(),
                'samples': [s.to_dict() for s in self.samples]}


class AgreementChecker:
    """
    Compares model and pymunk on :class:`AgreementCase` objects.

    Args:
        scenario: The scenario (geometry for both).
        config: Executor parameters of the pymunk side (default: from the scenario).
        control_rate: Controller update rate [Hz].
        sim_options: Keyword arguments of :class:`~rcerrt_ros.execution.run.SimulatedGripper`
            (``tracking``, ``friction``, ``sensor_noise``, ``detector_options``,
            ``world_options``).
    """

    def __init__(self, scenario: Scenario, config: ExecutorConfig | None = None,
                 control_rate: float = 200.0,
                 sim_options: dict[str, Any] | None = None) -> None:
        self.scenario = scenario
        self.config = config if config is not None else ExecutorConfig.from_scenario(scenario)
        self.control_rate = control_rate
        self.model = ContactModel(scenario)
        self.simulator = ForwardSimulator.for_scenario(self.model)
        self.gripper = SimulatedGripper(scenario, **(sim_options or {}))

    def keys(self, sensed_row: np.ndarray) -> frozenset[str]:
        """Return the ``sensor.side`` keys of one row of ``Outcome.sensed``."""
        return frozenset(self.model.robot_surfaces[i] for i in np.nonzero(sensed_row)[0])

    def mask(self, keys: frozenset[str]) -> np.ndarray:
        """``(NR,)`` sensed-sides row of ``keys``, the inverse of :meth:`keys`."""
        return np.array([surface in keys for surface in self.model.robot_surfaces])

    def signature_at(self, config: np.ndarray) -> frozenset[str]:
        """Return the model's signature keys at one configuration."""
        summary = self.model.summarize(np.asarray(config, dtype=float)[None, :])
        return self.keys(self.model.sensed_sides(summary.bits, summary.normals)[0])

    def compare(self, case: AgreementCase) -> AgreementSample | None:
        """
        Run the model and pymunk on one case.

        Returns:
            The sample, or None when the case has an approach whose signatures already disagree
            (then the compared action starts from different contact states).
        """
        start = case.start[None, :]
        self.gripper.reset(case.start)
        if case.approach is not None:
            approach = self.simulator.simulate(start, case.approach)
            start = approach.configs
            run = self.gripper.execute_primitive(case.approach, frozenset(), self.config,
                                                 self.control_rate)
            expected = self.keys(approach.sensed[0])
            if run.result is None or run.result.keys != expected or expected != case.start_keys:
                return None
        if case.seat is not None:
            self.gripper.execute_primitive(Action(ActionType.GUARDED, case.seat), frozenset(),
                                           self.config,
                                           self.control_rate)
        # The model starts from the signature the executor believes, as the planner simulates an
        # action from its node's signature.
        outcome = self.simulator.simulate(start, case.action,
                                          start_sensed=self.mask(case.start_keys))
        run = self.gripper.execute_primitive(case.action, case.start_keys, self.config,
                                             self.control_rate)
        result = run.result
        motion = np.asarray(case.action.motion, dtype=float)
        twist = motion * (self.config.speed / max(self.config.length(motion), 1e-12))
        forced = force_signature(self.model, outcome.configs[0], twist, self.gripper.world.damping,
                                 self.config.rotation_radius, self.gripper.detector.on_threshold)
        observed = result.keys if result is not None else self.gripper.sensed().sides
        return AgreementSample(
            case=case, predicted=self.keys(outcome.sensed[0]), observed=observed,
            predicted_reason=StopReason(int(outcome.reason[0])),
            observed_reason=result.reason if result is not None else StopReason.STEP_LIMIT,
            predicted_end=outcome.configs[0].copy(), observed_end=run.stop_pose.copy(),
            geometric=self.signature_at(run.stop_pose), touching=run.touching,
            predicted_travel=float(outcome.travel[0]),
            observed_travel=result.travel if result is not None else math.nan,
            timed_out=run.timed_out,
            force_predicted=forced)

    def run(self, cases: list[AgreementCase]) -> AgreementReport:
        """Compare every case (cases whose approach already disagrees are counted as skipped)."""
        report = AgreementReport(config=self.config)
        for index, case in enumerate(cases):
            sample = self.compare(case)
            if sample is None:
                report.skipped += 1
                continue
            report.samples.append(sample)
            if not sample.agrees:
                _LOG.info('agreement case %d disagrees: %s', index, sample.describe())
        return report


# ----------------------------------------------------------------------------- force-based sensing

def quasi_static_forces(model: ContactModel, config: np.ndarray, twist: np.ndarray, damping: float,
                        rotation_radius: float, iterations: int = 100) -> dict[str, np.ndarray]:
    """
    Contact forces on each sensor pad while the damper presses with ``twist`` at ``config``.

    The damper's generalised force ``b W (v_cmd - v)`` (``W = diag(1, 1, rho^2)``) balances the
    contact forces ``sum_i J_i^T f_i``, so ``v = v_cmd + W^-1 J^T f / b``: the velocity is the
    planner's projection of the command and ``f = b lambda`` with ``lambda`` the projection's
    multipliers (``J_i = [n, r x n]`` over the touching pairs, gaps taken as closed).

    Args:
        model: Contact geometry.
        config: ``(x, y, theta)``.
        twist: Commanded ``(vx, vy, omega)`` [m/s, rad/s].
        damping: ``b`` of the damper [N s/m].
        rotation_radius: ``rho`` [m/rad].
        iterations: Projected Gauss-Seidel sweeps.

    Returns:
        Net force (gripper frame) per sensor name that touches; absent sensors touch nothing.
    """
    configs = np.asarray(config, dtype=float)[None, :]
    dist_a, along_a, dist_b, along_b = model.pair_distances(configs)
    touch_a = model.touching(dist_a, along_a, model.world_edge_length)[0]
    touch_b = model.touching(dist_b, along_b, model.robot_edge_length)[0]
    theta = float(configs[0, 2])
    c, s = math.cos(theta), math.sin(theta)
    rows: list[tuple[np.ndarray, int, np.ndarray]] = []
    for vertex, edge in zip(*np.nonzero(touch_a)):
        local = model.robot_vertices[vertex]
        lever = np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])
        normal = model.world_edge_normal[edge]
        rows.append((np.array([normal[0], normal[1], lever[0] * normal[1] - lever[1] * normal[0]]),
                     int(model.robot_vertex_shape[vertex]), normal))
    for vertex, edge in zip(*np.nonzero(touch_b)):
        edge_normal = model.robot_edge_normal[edge]
        normal = -np.array([c * edge_normal[0] - s * edge_normal[1],
                            s * edge_normal[0] + c * edge_normal[1]])
        lever = model.world_vertices[vertex] - configs[0, :2]
        rows.append((np.array([normal[0], normal[1], lever[0] * normal[1] - lever[1] * normal[0]]),
                     int(model.robot_edge_shape[edge]), normal))
    inverse = np.array([1.0, 1.0, 1.0 / rotation_radius ** 2])
    velocity = np.asarray(twist, dtype=float).copy()
    impulse = np.zeros(len(rows))
    for _ in range(iterations):
        largest = 0.0
        for k, (jacobian, _, _) in enumerate(rows):
            mass = float(jacobian @ (inverse * jacobian))
            updated = max(impulse[k] - float(jacobian @ velocity) / mass, 0.0)
            velocity += inverse * jacobian * (updated - impulse[k])
            largest = max(largest, abs(updated - impulse[k]))
            impulse[k] = updated
        if largest < 1e-12:
            break
    sensors = model.scenario.gripper.sensors
    forces: dict[str, np.ndarray] = {}
    for (_, shape, normal), value in zip(rows, impulse):
        index = int(model.shape_sensor[shape])
        if index < 0:
            continue
        gripper_normal = rotate_vectors(-theta, normal)
        name = sensors[index].name
        forces[name] = forces.get(name, np.zeros(2)) + damping * value * gripper_normal
    return forces


def force_signature(model: ContactModel, config: np.ndarray, twist: np.ndarray, damping: float,
                    rotation_radius: float, threshold: float) -> frozenset[str]:
    """
    Keys of the pads whose quasi-static force reaches ``threshold``, sided by the force direction.

    A pad that touches without load (the motion leaves or slides along it) is not sensed, as by the
    detector. The side is that of the net force's direction: the rule of a force-only sensor, kept
    as a reference independent of the model's contact points. The detector itself reads the whole
    wrench (:mod:`rcerrt_ros.planning.observation`), which this reference does not compute.
    """
    keys = set()
    forces = quasi_static_forces(model, config, twist, damping, rotation_radius)
    for sensor in model.scenario.gripper.sensors:
        force = forces.get(sensor.name)
        if force is None:
            continue
        magnitude = float(np.linalg.norm(force))
        if magnitude < threshold:
            continue
        side = list(sensor.sides)[int(classify_side(sensor, force / magnitude))]
        keys.add(f'{sensor.name}.{side}')
    return frozenset(keys)


# ---------------------------------------------------------------------------------------- sampling

def _direction(start: np.ndarray, target: np.ndarray,
               metric: np.ndarray) -> tuple[np.ndarray, float]:
    delta = np.asarray(target, dtype=float) - start
    delta[2] = float(wrap_angle(delta[2]))
    return delta, float(np.linalg.norm(delta * metric))


def _cap_rotation(motion: np.ndarray, cap: float) -> np.ndarray:
    if abs(motion[2]) > cap:
        motion = motion.copy()
        motion[2] = math.copysign(cap, motion[2])
    return motion


def _world_normal(model: ContactModel, config: np.ndarray) -> np.ndarray:
    """Mean contact normal at ``config`` in the world frame (zero in free space)."""
    summary = model.summarize(config[None, :])
    present = np.any(summary.bits[0], axis=1)
    if not np.any(present):
        return np.zeros(2)
    normals = summary.normals[0][present]
    norms = np.linalg.norm(normals, axis=1, keepdims=True)
    total = (normals / np.maximum(norms, 1e-12)).sum(axis=0)
    normal = rotate_vectors(config[2], total)
    length = float(np.linalg.norm(normal))
    return normal / length if length > 1e-9 else np.zeros(2)


class ActionSampler:
    """
    Random actions shaped like the planner's generator (CERRT's guarded, slide and connect).

    Args:
        scenario: Planner settings (lengths, rotation cap, rotation radius) and world bounds.
        rng: Random generator.
    """

    def __init__(self, scenario: Scenario, rng: np.random.Generator) -> None:
        self.scenario = scenario
        self.settings = scenario.planner
        self.rng = rng
        self.metric = np.array([1.0, 1.0, self.settings.rotation_radius])

    def target(self) -> np.ndarray:
        """
        Return a uniform configuration in the world bounds.

        The goal region with the goal bias.
        """
        goal = self.scenario.goal
        if self.rng.random() < self.settings.goal_bias:
            return self.rng.uniform(goal.lower, goal.upper)
        world = self.scenario.world
        return self.rng.uniform([world.bounds_min[0], world.bounds_min[1], -math.pi],
                                [world.bounds_max[0], world.bounds_max[1], math.pi])

    def guarded(self, start: np.ndarray) -> Action:
        """Towards a random target, scaled to the guarded length, rotation capped."""
        delta, length = _direction(start, self.target(), self.metric)
        return Action(ActionType.GUARDED,
                      _cap_rotation(delta / max(length, 1e-9) * self.settings.guarded_length,
                                    self.settings.max_action_rotation))

    def connect(self, start: np.ndarray) -> Action:
        """Towards a random target, at most the connect length."""
        delta, length = _direction(start, self.target(), self.metric)
        if length > self.settings.connect_length:
            delta = delta * (self.settings.connect_length / length)
        return Action(ActionType.CONNECT, delta)

    def slide(self, start: np.ndarray, normal: np.ndarray) -> Action:
        """Towards a random target while pressing along ``-normal`` (world) with a random press."""
        delta, length = _direction(start, self.target(), self.metric)
        direction = delta / max(length, 1e-9)
        press = float(self.rng.uniform(0.2, 1.5))
        direction = direction + np.array([-normal[0], -normal[1], 0.0]) * press
        norm = float(np.linalg.norm(direction * self.metric))
        return Action(ActionType.SLIDE,
                      _cap_rotation(direction / max(norm, 1e-9) * self.settings.slide_length,
                                    self.settings.max_action_rotation))


def sample_actions(scenario: Scenario, samples: int, seed: int,
                   weights: tuple[float, float, float] = (0.4, 0.4, 0.2),
                   max_attempts: int = 50) -> list[AgreementCase]:
    """
    Cases from true starts drawn from the start belief, with generator-like actions.

    Guarded and connect actions start at the drawn start. A slide starts where a guarded move
    from the drawn start first touches in the model (a sensed contact without silent contacts),
    pressing into that contact, as the planner's slides do.

    Args:
        scenario: The scenario.
        samples: Number of cases.
        seed: Random seed.
        weights: Probabilities of guarded, slide and connect.
        max_attempts: Draws per slide case before giving up on finding a contact start.

    Returns:
        The cases.
    """
    rng = np.random.default_rng(seed)
    model = ContactModel(scenario)
    simulator = ForwardSimulator.for_scenario(model)
    sampler = ActionSampler(scenario, rng)
    probabilities = np.asarray(weights, dtype=float) / float(np.sum(weights))
    cases: list[AgreementCase] = []
    while len(cases) < samples:
        kind = ACTION_TYPES[int(rng.choice(len(ACTION_TYPES), p=probabilities))]
        start = sample_true_start(scenario, rng, model)
        if kind is ActionType.GUARDED:
            cases.append(AgreementCase('belief', start, sampler.guarded(start), frozenset()))
        elif kind is ActionType.CONNECT:
            cases.append(AgreementCase('belief', start, sampler.connect(start), frozenset()))
        else:
            case = _contact_slide_case(model, simulator, sampler, start, max_attempts)
            if case is not None:
                cases.append(case)
    return cases


def _contact_slide_case(model: ContactModel, simulator: ForwardSimulator, sampler: ActionSampler,
                        start: np.ndarray, attempts: int) -> AgreementCase | None:
    for _ in range(attempts):
        approach = sampler.guarded(start)
        outcome = simulator.simulate(start[None, :], approach)
        sensed = outcome.sensed[0]
        if (outcome.reason[0] != StopReason.SENSED_CONTACT
                or bool(model.has_silent_contact(outcome.bits)[0])):
            continue
        if outcome.penetration[0] > model.tolerance:
            continue
        contact = outcome.configs[0].copy()
        keys = frozenset(model.robot_surfaces[i] for i in np.nonzero(sensed)[0])
        return AgreementCase('belief', start,
                             sampler.slide(contact, _world_normal(model, contact)), keys,
                             approach=approach)
    return None


def plan_samples(plan: Plan, scenario: Scenario, particles_per_action: int | None = None,
                 seed: int = 0) -> list[AgreementCase]:
    """
    Every action of a plan, from (a subset of) the particles of the node it leaves.

    Args:
        plan: The plan.
        scenario: Its scenario.
        particles_per_action: Particles used per action (all when None).
        seed: Seed of the particle subset.

    Returns:
        The cases (``start_keys`` = the parent node's expected signature).
    """
    rng = np.random.default_rng(seed)
    model = ContactModel(scenario)
    cases = []
    for node in plan.nodes:
        if not node.children:
            continue
        action = plan.nodes[node.children[0]].action
        particles = node.particles
        if particles_per_action is not None and len(particles) > particles_per_action:
            particles = particles[rng.choice(len(particles), particles_per_action, replace=False)]
        for particle in particles:
            normal = _world_normal(model, particle)
            seat = (np.array([-normal[0], -normal[1], 0.0]) * SEAT_LENGTH
                    if node.expected_signature.keys and np.any(normal) else None)
            cases.append(AgreementCase('plan', particle.copy(), action,
                                       node.expected_signature.keys, node.id,
                                       seat=seat))
    return cases


def measure_agreement(scenario: Scenario, samples: int, seed: int, *, plan: Plan | None = None,
                      config: ExecutorConfig | None = None, control_rate: float = 200.0,
                      sim_options: dict[str, Any] | None = None,
                      weights: tuple[float, float, float] = (0.4, 0.4, 0.2)) -> AgreementReport:
    """
    Model-versus-pymunk signature agreement on sampled starts and actions.

    Args:
        scenario: The scenario.
        samples: Number of cases; with ``plan``, the number of particles per plan action (use
            :func:`plan_samples` and :class:`AgreementChecker` directly for all particles).
        seed: Random seed.
        plan: Take the actions of this plan from its nodes' particles instead of sampling.
        config: Executor parameters of the pymunk side.
        control_rate: Controller update rate [Hz].
        sim_options: Keyword arguments of :class:`~rcerrt_ros.execution.run.SimulatedGripper`.
        weights: Probabilities of guarded, slide and connect when sampling.

    Returns:
        The :class:`AgreementReport`.
    """
    if plan is not None:
        cases = plan_samples(plan, scenario, samples, seed)
    else:
        cases = sample_actions(scenario, samples, seed, weights)
    checker = AgreementChecker(scenario, config, control_rate, sim_options)
    report = checker.run(cases)
    _LOG.info('model agreement %d/%d', report.agreeing, report.total)
    return report
