"""
Replanning after a contact event that matches no branch (ROS-free).

When the executor senses a signature that none of the plan's children expects, or a contact that
blocks a connect, it stops (``NO_MATCHING_BRANCH``). What it knows then is an
:class:`Observation`: the plan node the primitive left, the action (a blocked connect's as far as
it was commanded), the contacts believed at its start, the sensed signature and the dead-reckoned
commanded travel. :func:`observed_belief` turns that into a start belief consistent
with it:

1. The node's particles are forward-simulated through the action with the planner's model
   (:class:`~rcerrt_ros.planning.forward_model.ForwardSimulator`, the scenario's motion noise); the
   particles whose predicted signature equals the sensed one *explain* the event (with
   proprioception also their travel, within one travel bin of the dead-reckoned one).
2. Re-sampling: configurations are drawn *before the action* around the explaining particles
   (their mean and covariance, the spread inflated by :attr:`ReplanSettings.inflation` plus a
   floor :attr:`ReplanSettings.min_std`, truncated at :attr:`ReplanSettings.truncation` sigma,
   collision-free), simulated through the same action, and kept when they explain the event too.
   The belief is made of the end configurations, so every particle is where the action ends (in
   contact when a contact was sensed: touching, not penetrating), not a Gaussian blur around it.
3. Fallback: when no node particle explains the event (the true pose lies outside the particles'
   support, or the model disagrees with the world there), the same re-sampling runs around the
   whole node belief with its spread inflated by each of :attr:`ReplanSettings.fallback_inflations`
   in turn; the result says so (:attr:`ObservedBelief.fallback`). A thin node (a sibling that a
   few particles reached, :attr:`ReplanSettings.thin_particles`) has no spread of its own: its
   fallback draws with at least the spread of the belief its action split
   (:func:`thin_node_spread`). When nothing explains it either, :class:`ReplanError` is raised.
   Such a belief is a guess: :class:`ReplanningExecutor` plans from at most
   :attr:`ReplanSettings.max_fallbacks` (1) of them in one execution, and fails the run when the
   next event is not explained either.
4. The kept end configurations are grouped by contact state and the largest group is the belief
   (the planner needs one contact state at its root), at most the scenario's particle count, with
   no particle overlapping the world by more than the contact tolerance.

A planner started from such a belief treats the root's contacts as sensed (see
``CerrtPlanner._start_state``), as the executor does with the new plan's root signature.

:class:`ReplanningExecutor` wraps the plan executor with it: on such a stop it offers a
:class:`ReplanRequest` and goes on with the plan it is given. :func:`answer_in_process` plans for
it with the same planner in this process (the in-process simulation and the benchmark); the
executor node sends the belief to the planner's ``/rcerrt/make_plan`` service instead.
"""

from __future__ import annotations

from dataclasses import dataclass
import logging
import math
import time

import numpy as np
from rcerrt_ros.exceptions import ExecutionError, ProblemError
from rcerrt_ros.execution.events import SensedContacts
from rcerrt_ros.execution.executor import (ExecutionErrorCode, ExecutionState, ExecutorConfig,
                                           PlanExecutor, PrimitiveController, PrimitiveResult,
                                           Twist, ZERO_TWIST)
from rcerrt_ros.execution.log import (describe_events, EventKind, ExecutorEvent, ReplanAsked,
                                      Replanned, RunEnded)
from rcerrt_ros.planning.belief import belief_covariance, belief_mean, sample_gaussian
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.forward_model import Action, ForwardSimulator, StopReason
from rcerrt_ros.planning.plan import Plan
from rcerrt_ros.planning.planner import make_planner
from rcerrt_ros.planning.problem import PlannerStatus, Problem, Termination
from rcerrt_ros.planning.scenario import Scenario

_LOG = logging.getLogger(__name__)


class ReplanError(ExecutionError):
    """No start belief consistent with the observation could be built, or replanning failed."""


@dataclass(frozen=True)
class Observation:
    """
    What the executor knows when a sensed signature matched no child.

    Attributes:
        node: The plan node the primitive left.
        action: The primitive executed from it.
        start_keys: The ``sensor.side`` keys believed in contact at its start.
        keys: The sensed signature's keys at its end.
        travel: Dead-reckoned commanded travel until the motion stopped [m, C-space metric].
        time: When the signature was read [s, executor clock].
    """

    node: int
    action: Action
    start_keys: frozenset[str]
    keys: frozenset[str]
    travel: float
    time: float

    def describe(self) -> str:
        """Readable form, e.g. ``after node 4 (guarded, 0.231 m): sensed {left_fingertip.tip}``."""
        sensed = '{' + ', '.join(sorted(self.keys)) + '}' if self.keys else '{no contact}'
        return (
            f'after node {self.node} ({self.action.type.name.lower()}, {self.travel:.3f} m): '
            f'sensed {sensed}')


def observation_from_executor(executor: PlanExecutor) -> Observation | None:
    """
    Return the observation of an executor that stopped on a signature after a primitive, else None.

    A connect stopped as blocked is observed as the connect commanded until it stopped.
    None when the executor did not fail with ``NO_MATCHING_BRANCH``, or failed so before any
    primitive of the current plan ended (an unexpected contact at the start, where no action
    tells where the gripper is).
    """
    if (executor.state is not ExecutionState.FAILED
            or executor.error_code is not ExecutionErrorCode.NO_MATCHING_BRANCH):
        return None
    if not executor.primitive_results:
        return None
    node = executor.plan.nodes[executor.current_node]
    if not node.children:
        return None
    result = executor.primitive_results[-1]
    action = executor.plan.nodes[node.children[0]].action
    if result.reason is StopReason.BLOCKED:
        # The gripper stopped part-way: what it did is the connect commanded so far.
        action = Action(action.type, np.asarray(result.displacement, dtype=float).copy())
    return Observation(node=node.id, action=action,
                       start_keys=node.expected_signature.keys, keys=result.keys,
                       travel=result.travel,
                       time=result.finished)


@dataclass(frozen=True)
class ReplanSettings:
    """
    How :func:`observed_belief` re-samples and how replanning is bounded.

    Attributes:
        inflation: Spread of the proposal around the explaining particles, times their std.
        fallback_inflations: Spreads tried in turn around the whole node belief when no node
            particle explains the observation.
        min_std: Floor of the proposal's std per axis ``(x, y, theta)`` [m, m, rad] (a single
            explaining particle has no spread of its own).
        truncation: Proposal truncation [standard deviations].
        candidates: Proposals simulated per round.
        rounds: Rounds per spread before giving up on it (or stopping with fewer particles).
        particles: Particles of the belief (None: the scenario's ``start.particles``).
        thin_particles: A plan node with fewer particles is thin (a sibling that few particles
            reached): its spread says nothing about where the gripper is, so the fallback draws
            with at least the spread of the belief the node's action left
            (:func:`thin_node_spread`).
        max_fallbacks: Replans from a fallback belief in one execution. A fallback belief is a
            guess (nothing the plan knew explained the event); a further event that nothing
            explains shows the guess wrong, and a guess made from it has no ground. It fails the
            run with ``REPLAN_FAILED`` instead: a plan from a wrong guess can reach its goal node
            far from the goal, where the executor would report success.
    """

    inflation: float = 1.5
    fallback_inflations: tuple[float, ...] = (3.0, 6.0)
    min_std: tuple[float, float, float] = (0.005, 0.005, 0.02)
    truncation: float = 2.0
    candidates: int = 120
    rounds: int = 5
    particles: int | None = None
    thin_particles: int = 5
    max_fallbacks: int = 1

    def __post_init__(self) -> None:
        checks = (('inflation', self.inflation > 0.0), ('truncation', self.truncation > 0.0))
        for name, valid in checks:
            value = getattr(self, name)
            if not (math.isfinite(value) and valid):
                raise ProblemError(f'replan.{name}', f'must be a finite number > 0, got {value!r}')
        if any(not math.isfinite(v) or v <= 0.0 for v in self.fallback_inflations):
            raise ProblemError('replan.fallback_inflations',
                               f'must be finite numbers > 0, got {self.fallback_inflations!r}')
        if len(self.min_std) != 3 or any(not math.isfinite(v) or v < 0.0 for v in self.min_std):
            raise ProblemError('replan.min_std',
                               f'must be 3 finite numbers >= 0, got {self.min_std!r}')
        for name in ('candidates', 'rounds', 'thin_particles'):
            if getattr(self, name) < 1:
                raise ProblemError(f'replan.{name}', f'must be >= 1, got {getattr(self, name)!r}')
        if self.particles is not None and self.particles < 1:
            raise ProblemError('replan.particles', f'must be >= 1, got {self.particles!r}')
        if self.max_fallbacks < 0:
            raise ProblemError('replan.max_fallbacks',
                               f'must be >= 0, got {self.max_fallbacks!r}')


@dataclass(frozen=True)
class ObservedBelief:
    """
    A start belief consistent with an observation (:func:`observed_belief`).

    Attributes:
        particles: ``(N, 3)`` configurations after the action, one contact state.
        contact_state: Its ``(robot surface, world surface)`` pairs.
        explained: Node particles whose prediction explains the observation.
        node_particles: Particles of the node.
        fallback: No node particle explained it: re-sampled around the whole node belief.
        inflation: The proposal spread that produced the belief (times the std).
        simulated: Proposals simulated.
        consistent: Proposals (and node particles) that explained the observation.
        refined: With the fallback: how many proposals of the wide spread explained it, around
            which it re-sampled again with :attr:`ReplanSettings.inflation` (0: not needed).
        spread_floor: With the fallback around a thin node: the least std per axis it drew with.
    """

    particles: np.ndarray
    contact_state: tuple[tuple[str, str], ...]
    explained: int
    node_particles: int
    fallback: bool
    inflation: float
    simulated: int
    consistent: int
    refined: int = 0
    spread_floor: tuple[float, float, float] | None = None

    @property
    def mean(self) -> np.ndarray:
        """Mean configuration."""
        return belief_mean(self.particles)

    @property
    def std(self) -> np.ndarray:
        """Per-axis standard deviation."""
        return np.sqrt(np.maximum(np.diag(belief_covariance(self.particles)), 0.0))

    def describe(self) -> str:
        """One readable line on where the belief comes from."""
        mean, std = self.mean, self.std
        contacts = ', '.join(f'{r}/{w}' for r, w in self.contact_state) or 'free'
        if self.fallback:
            source = ('no node particle explains it: re-sampled around the node belief with its '
                      f'spread x{self.inflation:g}')
            if self.spread_floor is not None:
                floor = ', '.join(f'{v:.3f}' for v in self.spread_floor)
                source += f' (at least ({floor}): a thin node)'
            if self.refined:
                source += f', then around the {self.refined} found'
        else:
            source = (f'{self.explained} of {self.node_particles} node particles explain it, '
                      f're-sampled around them with their spread x{self.inflation:g}')
        return (f'{len(self.particles)} particles in contact {contacts} at ({mean[0]:.3f}, '
                f'{mean[1]:.3f}, {mean[2]:.3f}) std ({std[0]:.3f}, {std[1]:.3f}, {std[2]:.3f}); '
                f'{source} ({self.consistent} of {self.simulated} proposals consistent)')


def thin_node_spread(plan: Plan, node: int, settings: ReplanSettings) -> np.ndarray | None:
    """
    Return the std per axis a replan after ``node`` draws with at least, or None.

    None unless the node is thin (fewer than ``settings.thin_particles`` particles) and has a
    parent: then the std of the parent's belief, which the action into the node split. A sibling
    that one particle reached carries no spread, and a fallback around it would search millimetres
    where the gripper may be centimetres away.
    """
    current = plan.nodes[node]
    if len(current.particles) >= settings.thin_particles or current.parent < 0:
        return None
    parent = plan.nodes[current.parent].particles
    return np.sqrt(np.maximum(np.diag(belief_covariance(parent)), 0.0))


def keys_mask(model: ContactModel, keys: frozenset[str], field_name: str = 'keys') -> np.ndarray:
    """
    ``(NR,)`` booleans over the model's robot surfaces for ``sensor.side`` keys.

    Raises:
        ReplanError: for a key that is not a sensing side of the scenario's gripper.
    """
    unknown = sorted(set(keys) - set(model.robot_surfaces))
    if unknown:
        raise ReplanError(f'{field_name}: {unknown[0]!r} is not a sensing side of the gripper')
    return np.array([name in keys for name in model.robot_surfaces])


class _Explainer:
    """Simulates configurations through the observed action; tells which explain it."""

    def __init__(self, scenario: Scenario, observation: Observation,
                 travel_tolerance: float | None,
                 rng: np.random.Generator) -> None:
        self.model = ContactModel(scenario)
        self.scenario = scenario
        self.simulator = ForwardSimulator.for_scenario(self.model)
        self.observation = observation
        self.start_sensed = keys_mask(self.model, observation.start_keys, 'start_keys')
        self.sensed = keys_mask(self.model, observation.keys)
        self.travel_tolerance = travel_tolerance
        self.rng = rng
        self.noise_std = np.asarray(scenario.motion_noise, dtype=float)

    def explain(self, configs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """End configurations, their contact bits and which of them explain the observation."""
        noise = None
        if np.any(self.noise_std > 0.0):
            noise = self.rng.standard_normal(configs.shape) * self.noise_std
        outcome = self.simulator.simulate(configs, self.observation.action, noise,
                                          self.start_sensed)
        model = self.model
        ok = np.all(outcome.sensed == self.sensed, axis=1)
        ok &= outcome.reason != StopReason.STEP_LIMIT
        ok &= ~model.in_collision(outcome.configs, margin=model.tolerance)
        world = self.scenario.world
        ok &= np.all((outcome.configs[:, :2] >= world.bounds_min)
                     & (outcome.configs[:, :2] <= world.bounds_max),
                     axis=1)
        if self.travel_tolerance is not None:
            ok &= np.abs(outcome.travel - self.observation.travel) <= self.travel_tolerance
        return outcome.configs, outcome.bits, ok

    def proposals(self, centre: np.ndarray, inflation: float, settings: ReplanSettings,
                  floor: np.ndarray) -> np.ndarray:
        """
        Collision-free configurations drawn around ``centre`` (before the action).

        The centre's covariance and a floor of ``floor`` std per axis, both times ``inflation``.
        """
        covariance = (belief_covariance(centre) + np.diag(np.square(floor))) * inflation ** 2
        samples = sample_gaussian(belief_mean(centre), covariance, settings.candidates,
                                  settings.truncation, self.rng)
        world = self.scenario.world
        inside = np.all((samples[:, :2] >= world.bounds_min)
                        & (samples[:, :2] <= world.bounds_max), axis=1)
        return samples[inside & ~self.model.in_collision(samples)]


def observed_belief(scenario: Scenario, node_particles: np.ndarray, observation: Observation,
                    rng: np.random.Generator, settings: ReplanSettings | None = None,
                    proprioception: bool = False, travel_resolution: float = 0.1,
                    spread_floor: np.ndarray | None = None) -> ObservedBelief:
    """
    Return a start belief consistent with ``observation`` (see the module docstring).

    Args:
        scenario: The scenario (world, gripper, motion noise, planner model settings).
        node_particles: ``(N, 3)`` particles of the plan node the primitive left.
        observation: What was sensed.
        rng: Random generator of the re-sampling (and of the model's motion noise).
        settings: Re-sampling settings.
        proprioception: The plan's signatures carry the travel: keep only particles whose
            predicted travel is within ``travel_resolution`` of the dead-reckoned one.
        travel_resolution: The plan's travel bin width [m].
        spread_floor: ``(3,)`` std per axis the fallback draws with at least (a thin node's:
            :func:`thin_node_spread`); None: ``settings.min_std``.

    Returns:
        The :class:`ObservedBelief`.

    Raises:
        ReplanError: when no configuration explains the observation, or a key is unknown.
    """
    settings = settings if settings is not None else ReplanSettings()
    wanted = settings.particles if settings.particles is not None else scenario.start.particles
    particles = np.asarray(node_particles, dtype=float).reshape(-1, 3)
    if len(particles) == 0 or not np.all(np.isfinite(particles)):
        raise ReplanError('node particles: expected a non-empty array of finite (x, y, theta)')
    explainer = _Explainer(scenario, observation, travel_resolution if proprioception else None,
                           rng)
    pool = _Pool()
    pool.add(particles, *explainer.explain(particles))
    explained = pool.consistent
    floor = np.asarray(settings.min_std, dtype=float)
    if explained:
        stages, centre, fallback = (settings.inflation,), pool.starts(), False
    else:
        stages, centre, fallback = settings.fallback_inflations, particles, True
        if spread_floor is not None:
            floor = np.maximum(floor, spread_floor)
    inflation = _resample(explainer, pool, centre, stages, settings, wanted, floor)
    if pool.consistent == 0:
        spreads = ', '.join(f'x{v:g}' for v in stages)
        raise ReplanError(f'no configuration explains the observation {observation.describe()}: '
                          f"none of the node's {len(particles)} particles, nor {pool.simulated} "
                          f'proposals around the node belief (spread {spreads})')
    refined = 0
    if fallback and pool.largest().size < wanted:
        # Few proposals of the wide spread explain it: re-sample around those, as around explaining
        # particles.
        refined = pool.consistent
        _resample(explainer, pool, pool.starts(), (settings.inflation,), settings, wanted,
                  np.asarray(settings.min_std, dtype=float))
    members = pool.largest()
    if len(members) > wanted:
        members = np.sort(rng.choice(members, size=wanted, replace=False))
    belief = ObservedBelief(particles=pool.ends()[members].copy(),
                            contact_state=tuple(
                                explainer.model.describe_pairs(pool.bits()[members[0]])),
                            explained=explained, node_particles=len(particles), fallback=fallback,
                            inflation=inflation, simulated=pool.simulated,
                            consistent=pool.consistent, refined=refined,
                            spread_floor=tuple(floor) if fallback and spread_floor is not None
                            else None)
    _LOG.info('replanning belief %s: %s', observation.describe(), belief.describe())
    return belief


class _Pool:
    """
    Configurations that explain the observation.

    Where they started (before the action) and ended.
    """

    def __init__(self) -> None:
        self._starts: list[np.ndarray] = []
        self._ends: list[np.ndarray] = []
        self._bits: list[np.ndarray] = []
        self.simulated = 0
        self.consistent = 0

    def add(self, starts: np.ndarray, ends: np.ndarray, bits: np.ndarray, ok: np.ndarray) -> None:
        """Keep the configurations (before and after the action) flagged ``ok``."""
        self._starts.append(starts[ok])
        self._ends.append(ends[ok])
        self._bits.append(bits[ok])
        self.consistent += int(ok.sum())

    def starts(self) -> np.ndarray:
        """``(K, 3)`` configurations before the action."""
        return np.concatenate(self._starts)

    def ends(self) -> np.ndarray:
        """``(K, 3)`` configurations after it."""
        return np.concatenate(self._ends)

    def bits(self) -> np.ndarray:
        """``(K, NR, NW)`` contact states after it."""
        return np.concatenate(self._bits)

    def largest(self) -> np.ndarray:
        """Return the indices of the members in the most common contact state."""
        return _largest_group(self.bits())


def _resample(explainer: _Explainer, pool: _Pool, centre: np.ndarray,
              inflations: tuple[float, ...],
              settings: ReplanSettings, wanted: int, floor: np.ndarray) -> float:
    """
    Propose around ``centre`` with each spread in turn (``floor``: the proposals' least std).

    The rounds stop when the pool's largest contact state has ``wanted`` members or none are left;
    the next spread is tried only while nothing explained the observation.

    Returns:
        The last spread used.
    """
    inflation = inflations[0]
    for inflation in inflations:
        for _ in range(settings.rounds):
            candidates = explainer.proposals(centre, inflation, settings, floor)
            if len(candidates) == 0:
                continue
            pool.simulated += len(candidates)
            pool.add(candidates, *explainer.explain(candidates))
            if pool.largest().size >= wanted:
                return inflation
        if pool.consistent:
            return inflation
    return inflation


def _largest_group(bits: np.ndarray) -> np.ndarray:
    """
    Return the indices of the most common contact state among ``(P, NR, NW)`` bits.

    First found on a tie.
    """
    if len(bits) == 0:
        return np.zeros(0, dtype=int)
    keys = bits.reshape(len(bits), -1)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    best = max(range(len(counts)), key=lambda g: (counts[g], -int(np.argmax(inverse == g))))
    return np.nonzero(inverse == best)[0]


@dataclass
class ReplanRecord:
    """
    One replan of an execution.

    Attributes:
        time: When the observation was made [s].
        plan_index: Index of the plan that failed (0: the original plan).
        observation: What was sensed.
        belief: The belief planned from (None when it could not be built).
        status: Planner status value (``exact_solution``, ``timeout``, ...), ``no_belief``, or
            ``lost`` (a fallback belief beyond :attr:`ReplanSettings.max_fallbacks`: not planned).
        planning_time: Wall-clock planning time [s].
        plan_nodes: Nodes of the new plan (0 without one).
        message: Readable outcome.
    """

    time: float
    plan_index: int
    observation: Observation
    belief: ObservedBelief | None
    status: str
    planning_time: float
    plan_nodes: int
    message: str

    @property
    def succeeded(self) -> bool:
        """Whether a new plan was found."""
        return self.status == PlannerStatus.EXACT_SOLUTION.value

    def to_dict(self) -> dict:
        """JSON-friendly form (for the execution trace)."""
        belief = self.belief
        return {'t': self.time, 'plan_index': self.plan_index, 'node': self.observation.node,
                'sensed': sorted(self.observation.keys), 'travel': self.observation.travel,
                'status': self.status, 'planning_time': self.planning_time,
                'plan_nodes': self.plan_nodes,
                'message': self.message,
                'belief': None if belief is None else {
                    'mean': [float(v) for v in belief.mean], 'std': [float(v) for v in belief.std],
                    'particles': len(belief.particles), 'explained': belief.explained,
                    'fallback': belief.fallback,
                    'contact_state': [list(p) for p in belief.contact_state]}}


# ---------------------------------------------------------------------------------------- executor

@dataclass(frozen=True)
class ReplanRequest:
    """
    A plan wanted by a :class:`ReplanningExecutor`: plan from ``belief`` and hand the result back.

    Attributes:
        observation: What was sensed.
        belief: The start belief to plan from.
        plan_index: Index of the plan that failed (0: the original).
        seed: Seed for the planner (reproducible replans).
        time: When it was asked for [s, executor clock].
    """

    observation: Observation
    belief: ObservedBelief
    plan_index: int
    seed: int
    time: float


#: Mixed into the seeds of replans, so that their streams differ from every other one.
REPLAN_SALT = 0x7E91


class ReplanningExecutor:
    """
    A :class:`~rcerrt_ros.execution.executor.PlanExecutor` that replans when no branch matches.

    It runs the plan with a ``PlanExecutor``. When that one stops with ``NO_MATCHING_BRANCH`` after
    a primitive and fewer than ``max_replans`` replans were made, it builds the belief consistent
    with the sensed signature (:func:`observed_belief`), stays ``EXECUTING`` with a zero twist and
    offers a :class:`ReplanRequest` (:attr:`request`); the caller plans (in-process, or through
    the planner's service) and hands back the new plan with :meth:`provide_plan`, which is then
    executed from where the gripper stands, or the reason with :meth:`fail_replan`
    (``REPLAN_FAILED``). Cancel and abort work while it waits. With ``max_replans`` 0 it behaves
    exactly as the ``PlanExecutor``.

    The log (:attr:`events`) is every plan's log in turn with ``replan`` entries (the request, with
    the belief) and ``replanned`` entries (the new plan) between them; :attr:`visited_nodes` and
    :attr:`branches_taken` run through the plans in order (node ids of each plan).

    Args:
        plan: The plan.
        config: Executor parameters.
        scenario: The scenario (the replanning belief's world, gripper, model and particle count).
        max_replans: Replans allowed (>= 0).
        seed: Seed of the re-sampling and of the replans' planner seeds.
        settings: Re-sampling settings.
    """

    def __init__(self, plan: Plan, config: ExecutorConfig | None, scenario: Scenario,
                 max_replans: int,
                 seed: int = 0, settings: ReplanSettings | None = None) -> None:
        if max_replans < 0:
            raise ProblemError('max_replans', f'must be >= 0, got {max_replans!r}')
        self.config = config
        self.scenario = scenario
        self.max_replans = int(max_replans)
        self.settings = settings if settings is not None else ReplanSettings()
        self.seed = int(seed)
        self.executors: list[PlanExecutor] = [PlanExecutor(plan, config)]
        self.records: list[ReplanRecord] = []
        self._request: ReplanRequest | None = None
        self._final: tuple[ExecutionState, ExecutionErrorCode, str] | None = None
        self._done_events: list[ExecutorEvent] = []
        self._live: PlanExecutor | None = self.executors[0]
        self._last_now = math.nan

    # ------------------------------------------------------------------ the PlanExecutor interface
    @property
    def current(self) -> PlanExecutor:
        """Return the executor of the current plan."""
        return self.executors[-1]

    @property
    def plan(self) -> Plan:
        """Return the current plan."""
        return self.current.plan

    @property
    def request(self) -> ReplanRequest | None:
        """Return the plan wanted now, or None."""
        return self._request

    @property
    def state(self) -> ExecutionState:
        """As :attr:`PlanExecutor.state`; ``EXECUTING`` while a plan is wanted."""
        if self._final is not None:
            return self._final[0]
        if self._request is not None:
            return ExecutionState.EXECUTING
        return self.current.state

    @property
    def error_code(self) -> ExecutionErrorCode:
        """``NONE`` unless execution failed or was canceled."""
        return self._final[1] if self._final is not None else self.current.error_code

    @property
    def error_msg(self) -> str:
        """Readable reason of the failure, empty otherwise."""
        return self._final[2] if self._final is not None else self.current.error_msg

    @property
    def current_node(self) -> int:
        """Return the node of the current plan execution has reached last."""
        return self.current.current_node

    @property
    def target_nodes(self) -> list[int]:
        """
        Return the nodes of the current plan the running primitive may arrive at.

        None while a plan is wanted.
        """
        return [] if self._request is not None else self.current.target_nodes

    @property
    def primitive(self) -> PrimitiveController | None:
        """Return the primitive being executed, if any (see :attr:`PlanExecutor.primitive`)."""
        return (None if self._request is not None or self._final is not None
                else self.current.primitive)

    @property
    def last_twist(self) -> Twist:
        """Return the twist returned by the last update."""
        return (ZERO_TWIST if self._request is not None or self._final is not None
                else self.current.last_twist)

    @property
    def primitive_results(self) -> list[PrimitiveResult]:
        """Return what every primitive ended with, through every plan in turn."""
        return [result for executor in self.executors for result in executor.primitive_results]

    @property
    def events(self) -> list[ExecutorEvent]:
        """Return the log of every plan with the replans between them (append-only)."""
        return self._done_events + (self._live.events if self._live is not None else [])

    @property
    def visited_nodes(self) -> list[int]:
        """Nodes reached, through every plan in turn."""
        return [node for executor in self.executors for node in executor.visited_nodes]

    @property
    def branches_taken(self) -> list[str]:
        """Branch decisions, through every plan in turn."""
        return [text for executor in self.executors for text in executor.branches_taken]

    @property
    def status_text(self) -> str:
        """One line of progress."""
        if self._request is not None:
            return (f'replanning {self._request.observation.describe()} (plan '
                    f'{self._request.plan_index + 1}, replan {len(self.records) + 1} of '
                    f'{self.max_replans})')
        return self.current.status_text

    def start(self, now: float) -> ExecutionState:
        """Validate the plan and begin (see :meth:`PlanExecutor.start`)."""
        self._last_now = float(now)
        return self.current.start(now)

    def update(self, now: float, sensed: SensedContacts) -> Twist:
        """
        Advance execution (see :meth:`PlanExecutor.update`).

        Zero twist while a plan is wanted.
        """
        self._last_now = float(now)
        if self._final is not None or self._request is not None:
            return ZERO_TWIST
        twist = self.current.update(now, sensed)
        if self.current.state is ExecutionState.FAILED:
            self._on_failure(float(now))
            return ZERO_TWIST
        return twist

    def cancel(self, now: float | None = None,
               code: ExecutionErrorCode = ExecutionErrorCode.CANCELED,
               message: str = 'canceled') -> Twist:
        """Stop (see :meth:`PlanExecutor.cancel`), also while a plan is wanted."""
        if self._request is not None:
            self._end_waiting(self._last_now if now is None else float(now),
                              ExecutionState.CANCELED, code, message)
            return ZERO_TWIST
        return self.current.cancel(now, code, message)

    def abort(self, now: float, code: ExecutionErrorCode, message: str) -> Twist:
        """Fail from outside (see :meth:`PlanExecutor.abort`), also while a plan is wanted."""
        if self._request is not None:
            self._end_waiting(float(now), ExecutionState.FAILED, code, message)
            return ZERO_TWIST
        return self.current.abort(now, code, message)

    def describe_events(self) -> str:
        """Return the log as readable lines."""
        return describe_events(self.events)

    # ------------------------------------------------------------------ replanning
    def provide_plan(self, plan: Plan, now: float,
                     planning_time: float = math.nan) -> ExecutionState:
        """
        Go on with ``plan``, the answer to :attr:`request`, from the gripper's pose now.

        Returns:
            The state after starting it (``FAILED`` with ``REPLAN_FAILED`` for a plan that cannot
            be executed).
        """
        request = self._require_request()
        executor = PlanExecutor(plan, self.config)
        record = ReplanRecord(request.time, request.plan_index, request.observation,
                              request.belief,
                              PlannerStatus.EXACT_SOLUTION.value, planning_time, len(plan.nodes),
                              f'replanned {request.observation.describe()}: a plan of '
                              f'{len(plan.nodes)} nodes ({len(plan.branch_points)} branch points)'
                              + ('' if math.isnan(planning_time)
                                 else f' in {planning_time:.2f} s'))
        self.records.append(record)
        self._request = None
        self._done_events.append(ExecutorEvent(float(now), EventKind.REPLANNED,
                                               request.observation.node, record.message,
                                               Replanned(len(self.executors), len(plan.nodes))))
        _LOG.info('[%.3f s] %s', now, record.message)
        self.executors.append(executor)
        self._live = executor
        state = executor.start(now)
        if state is ExecutionState.FAILED:
            self._finish(float(now), ExecutionErrorCode.REPLAN_FAILED,
                         f'the new plan cannot be executed: {executor.error_msg}')
        return self.state

    def fail_replan(self, now: float, status: str, message: str,
                    planning_time: float = math.nan) -> None:
        """
        No plan came for :attr:`request`.

        Fail with ``REPLAN_FAILED`` and ``message`` (the planner's error).
        """
        request = self._require_request()
        self.records.append(ReplanRecord(request.time, request.plan_index, request.observation,
                                         request.belief,
                                         status, planning_time, 0, message))
        self._request = None
        failed = self.current.error_msg
        self._finish(float(now), ExecutionErrorCode.REPLAN_FAILED,
                     f'replanning {request.observation.describe()} failed: {message} (the plan '
                     f'had stopped: {failed})')

    def _require_request(self) -> ReplanRequest:
        if self._request is None:
            raise ReplanError('no plan was asked for')
        return self._request

    def _on_failure(self, now: float) -> None:
        """
        Handle a failed plan.

        Ask for a new one when it is an unmatched signature and replans remain.
        """
        executor = self.current
        if (executor.error_code is not ExecutionErrorCode.NO_MATCHING_BRANCH
                or self.max_replans == 0):
            return
        observation = observation_from_executor(executor)
        if observation is None:
            return
        if len(self.records) >= self.max_replans:
            self._final = (ExecutionState.FAILED, ExecutionErrorCode.NO_MATCHING_BRANCH,
                           f'{executor.error_msg} (no replan left: {len(self.records)} of '
                           f'max_replans {self.max_replans} made)')
            return
        index = len(self.records)
        rng = np.random.default_rng(np.random.SeedSequence([REPLAN_SALT, self.seed, index, 0]))
        plan = executor.plan
        self._done_events.extend(executor.events)
        self._live = None
        try:
            belief = observed_belief(self.scenario, plan.nodes[observation.node].particles,
                                     observation, rng, self.settings, plan.proprioception,
                                     plan.travel_resolution,
                                     thin_node_spread(plan, observation.node, self.settings))
        except ReplanError as error:
            self.records.append(ReplanRecord(now, len(self.executors) - 1, observation, None,
                                             'no_belief', 0.0, 0,
                                             str(error)))
            self._finish(now, ExecutionErrorCode.REPLAN_FAILED,
                         f'{error} (the plan had stopped: {executor.error_msg})')
            return
        guessed = self._fallbacks()
        if belief.fallback and guessed >= self.settings.max_fallbacks:
            message = (f'{observation.describe()}: nothing explains it '
                       + (f'again after {guessed} replan(s) from a guessed belief' if guessed
                          else 'and no replan may start from a guessed belief')
                       + f' (max_fallbacks {self.settings.max_fallbacks}), so the gripper is lost')
            self.records.append(ReplanRecord(now, len(self.executors) - 1, observation, belief,
                                             'lost', 0.0, 0, message))
            self._finish(now, ExecutionErrorCode.REPLAN_FAILED,
                         f'{message} (the plan had stopped: {executor.error_msg})')
            return
        seed = int(
            np.random.SeedSequence(
                [REPLAN_SALT, self.seed, index, 1]).generate_state(1, np.uint32)[0]) or 1
        self._request = ReplanRequest(observation, belief, len(self.executors) - 1, seed, now)
        message = f'replanning {observation.describe()} from {belief.describe()}'
        self._done_events.append(ExecutorEvent(now, EventKind.REPLAN, observation.node, message,
                                               ReplanAsked(len(self.executors) - 1,
                                                           tuple(sorted(observation.keys)),
                                                           observation.travel, belief.fallback,
                                                           belief.explained)))
        _LOG.info('[%.3f s] %s', now, message)

    def _fallbacks(self) -> int:
        """Return the replans of this execution that planned from a fallback belief."""
        return sum(1 for record in self.records
                   if record.belief is not None and record.belief.fallback
                   and record.status != 'lost')

    def _end_waiting(self, now: float, state: ExecutionState, code: ExecutionErrorCode,
                     message: str) -> None:
        """Cancel or abort while a plan is wanted."""
        request = self._require_request()
        self.records.append(ReplanRecord(request.time, request.plan_index, request.observation,
                                         request.belief,
                                         'canceled', math.nan, 0, f'{code.name}: {message}'))
        self._request = None
        self._final = (state, code, message)
        kind = EventKind.CANCELED if state is ExecutionState.CANCELED else EventKind.FAILED
        self._done_events.append(ExecutorEvent(now, kind, self.current.current_node,
                                               f'{code.name}: {message}', RunEnded(int(code))))

    def _finish(self, now: float, code: ExecutionErrorCode, message: str) -> None:
        self._final = (ExecutionState.FAILED, code, message)
        if self._live is not None:
            self._done_events.extend(self._live.events)
            self._live = None
        self._done_events.append(ExecutorEvent(now, EventKind.FAILED, self.current.current_node,
                                               f'{code.name}: {message}', RunEnded(int(code))))
        _LOG.warning('[%.3f s] %s: %s', now, code.name, message)


def answer_in_process(executor: ReplanningExecutor, time_budget: float | None,
                      now: float, max_iterations: int | None = None) -> ReplanRecord:
    """
    Plan for ``executor``'s request with the current plan's planner and hand the answer over.

    The planning runs in this process, until the first of its two budgets ends.

    Args:
        executor: An executor with a :attr:`~ReplanningExecutor.request`.
        time_budget: Planning time budget [s, wall clock]; None for no time limit.
        now: The executor's time [s] (the new plan starts then).
        max_iterations: Planning iterations at most, repairs included; None for no limit. A
            replan within an iteration budget alone finds the same plan under any load.

    Returns:
        The record of the replan (:attr:`ReplanRecord.succeeded` tells whether a plan came).

    Raises:
        ReplanError: when the executor wants no plan.
    """
    request = executor.request
    if request is None:
        raise ReplanError('the executor wants no plan')
    planner = make_planner(executor.plan.planner,
                           Problem(executor.scenario, start=request.belief.particles,
                                   seed=request.seed), seed=request.seed)
    started = time.perf_counter()
    termination = Termination(time_budget=time_budget, max_iterations=max_iterations)
    status = planner.solve(termination)
    elapsed = time.perf_counter() - started
    if status:
        executor.provide_plan(planner.plan(), now, elapsed)
    else:
        reason = (str(planner.error) if planner.error is not None
                  else termination.describe_timeout(planner.statistics.iterations))
        executor.fail_replan(now, status.value, f'{status.value}: {reason}', elapsed)
    return executor.records[-1]
