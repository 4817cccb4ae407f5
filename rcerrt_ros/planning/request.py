"""
Planning requests in plain values, checked field by field before planning starts (ROS-free).

The ComputePlan service and action of ``rcerrt_msgs`` carry these fields; the planner node copies a
message into a :class:`PlanningRequest` (:mod:`rcerrt_ros.nodes.conversions`) and calls
:func:`resolve_request`. Each problem raises :class:`~rcerrt_ros.exceptions.ProblemError` whose
``field`` is the dotted name of the request field (``start.std.theta``, ``goal.min.x``,
``options.time_budget``) and whose ``code`` is the name of the ComputePlan error constant:

==================== =========================================================================
``INVALID_REQUEST``  a number NaN or infinite (anywhere, even in a field that would be ignored);
                     a negative time budget or one above the maximum; gamma outside [0, 1]; a
                     negative seed; a particle count of 0 (with a mean, std or covariance) or
                     above the maximum; a std <= 0 on any axis; a covariance not symmetric
                     positive definite; a goal fraction outside [0, 1]
``INVALID_START``    the start mean outside the world; then, when planning starts
                     (:meth:`~rcerrt_ros.planning.problem.Problem.check`): an explicit particle
                     outside the world or in collision, or a belief with too few collision-free
                     samples
``INVALID_GOAL``     min above max (empty region), min equal to max (zero volume), the region
                     outside the world; when planning starts: every configuration in it colliding
``UNKNOWN_PLANNER``  ``options.planner`` not ``rcerrt`` or ``cerrt``
``UNKNOWN_SCENARIO`` ``scenario`` neither the node's default nor a shipped scenario name
==================== =========================================================================

Zero values select defaults, as documented in ``ComputePlan.srv``: an all-zero belief or goal the
scenario's, an empty planner or scenario, a zero time budget, seed, gamma or particle count the
node's.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math

import numpy as np
from rcerrt_ros.exceptions import ProblemError, ScenarioError
from rcerrt_ros.planning.planner import PLANNERS
from rcerrt_ros.planning.scenario import (BeliefSpec, check_goal_region, GoalRegion, load_scenario,
                                          MAX_PARTICLES, resolve_scenario_path, Scenario,
                                          shipped_scenario_paths, unknown_scenario_message)

#: Names of the three configuration axes in request fields.
AXES = ('x', 'y', 'theta')
#: The largest iteration budget a request can carry (``PlannerOptions.max_iterations``, uint32).
MAX_ITERATION_BUDGET = 2 ** 32 - 1


@dataclass
class BeliefFields:
    """The start belief of a request (the fields of ``rcerrt_msgs/Belief``)."""

    mean: np.ndarray = field(default_factory=lambda: np.zeros(3))
    std: np.ndarray = field(default_factory=lambda: np.zeros(3))
    covariance: np.ndarray = field(default_factory=lambda: np.zeros(9))
    particle_count: int = 0
    particles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def is_unset(self) -> bool:
        """
        All zero (no particles, no count, zero mean, std and covariance).

        Use the scenario's belief.
        """
        return (self.particle_count == 0 and len(self.particles) == 0 and not np.any(self.mean)
                and not np.any(self.std) and not np.any(self.covariance))


@dataclass
class GoalFields:
    """The goal region of a request (the fields of ``rcerrt_msgs/GoalRegion``)."""

    lower: np.ndarray = field(default_factory=lambda: np.zeros(3))
    upper: np.ndarray = field(default_factory=lambda: np.zeros(3))
    fraction: float = 0.0

    def is_unset(self) -> bool:
        """Min and max all zero: use the scenario's goal."""
        return not np.any(self.lower) and not np.any(self.upper)


@dataclass
class OptionFields:
    """The planner options of a request (the fields of ``rcerrt_msgs/PlannerOptions``)."""

    planner: str = ''
    time_budget: float = 0.0
    seed: int = 0
    gamma: float = 0.0
    particle_count: int = 0
    min_success: float = 0.0
    max_iterations: int = 0


@dataclass
class PlanningRequest:
    """A ComputePlan request (service or action goal) in plain values."""

    scenario: str = ''
    start: BeliefFields = field(default_factory=BeliefFields)
    goal: GoalFields = field(default_factory=GoalFields)
    options: OptionFields = field(default_factory=OptionFields)


@dataclass(frozen=True)
class RequestDefaults:
    """
    What zero fields of a request select, and the largest values a request may ask for.

    Attributes:
        planner: Default planner name.
        time_budget: Default planning time [s].
        seed: Default seed (>= 0).
        particle_count: Default particle count; 0 = the scenario's.
        max_time_budget: Largest time budget a request may ask for [s].
        max_particles: Largest particle count (sampled or explicit) a request may ask for.
    """

    planner: str = 'rcerrt'
    time_budget: float = 60.0
    seed: int = 0
    particle_count: int = 0
    max_time_budget: float = 600.0
    max_particles: int = MAX_PARTICLES

    def check(self) -> None:
        """
        Check the defaults themselves (node parameters), naming the parameter.

        Raises:
            ProblemError: naming the bad parameter.
        """
        if self.planner not in PLANNERS:
            raise ProblemError('planner',
                               f'unknown planner {self.planner!r} (known: {", ".join(PLANNERS)})',
                               'UNKNOWN_PLANNER')
        if not (math.isfinite(self.max_time_budget) and self.max_time_budget > 0.0):
            raise ProblemError('max_time_budget',
                               f'must be a positive number, got {self.max_time_budget}')
        if not (math.isfinite(self.time_budget)
                and 0.0 < self.time_budget <= self.max_time_budget):
            raise ProblemError('time_budget',
                               f'must be in (0, max_time_budget = {self.max_time_budget}], got '
                               f'{self.time_budget}')
        if self.seed < 0:
            raise ProblemError('seed', f'must be >= 0, got {self.seed}')
        if self.max_particles < 1:
            raise ProblemError('max_particles', f'must be >= 1, got {self.max_particles}')
        if not 0 <= self.particle_count <= self.max_particles:
            raise ProblemError('particle_count',
                               f'must be in 0..max_particles = {self.max_particles}, got '
                               f'{self.particle_count}')


@dataclass
class ResolvedRequest:
    """
    A checked request in core types, ready for :class:`~rcerrt_ros.planning.problem.Problem`.

    Attributes:
        scenario: The scenario, its start belief and goal replaced by the request's.
        planner: Planner name.
        start: ``(N, 3)`` explicit start particles, or None to sample ``scenario.start``.
        time_budget: Planning time [s].
        seed: Seed of the planner and of the start sampling.
        max_iterations: Extension attempts, repairs included; None for no limit.
    """

    scenario: Scenario
    planner: str
    start: np.ndarray | None
    time_budget: float
    seed: int
    max_iterations: int | None = None


class ScenarioCatalog:
    """
    The scenarios a request may name, each loaded once.

    A request names the node's default scenario (empty, or the default's own name or path) or a
    shipped scenario by name (:func:`~rcerrt_ros.planning.scenario.shipped_scenario_paths`);
    paths are not accepted from requests.

    Args:
        default: The default scenario: a shipped name or a YAML path. Loaded at once.

    Raises:
        ScenarioError: when the default does not load.
    """

    def __init__(self, default: str) -> None:
        self.default = default
        self._loaded: dict[str, Scenario] = {
            default: load_scenario(resolve_scenario_path(default))}
        self._shipped: dict | None = None

    def names(self) -> list[str]:
        """Return the names a request may give: the default's and the shipped ones."""
        if self._shipped is None:
            self._shipped = shipped_scenario_paths()
        return sorted({self._loaded[self.default].name, *self._shipped})

    def get(self, name: str, field_name: str = 'scenario') -> Scenario:
        """
        Return the scenario a request names ('' = the default).

        Raises:
            ProblemError: (``UNKNOWN_SCENARIO``) for any other name, or a shipped file that does
                not load.
        """
        name = name or self.default
        if name in self._loaded:
            return self._loaded[name]
        if name == self._loaded[self.default].name:
            return self._loaded[self.default]
        known = self.names()
        if name not in (self._shipped or {}):
            raise ProblemError(field_name, unknown_scenario_message(name, known),
                               'UNKNOWN_SCENARIO')
        try:
            scenario = load_scenario(self._shipped[name])
        except ScenarioError as error:
            raise ProblemError(field_name, f'scenario {name!r} does not load: {error}',
                               'UNKNOWN_SCENARIO') from error
        self._loaded[name] = scenario
        return scenario


def _numbers(request: PlanningRequest) -> list[tuple[str, np.ndarray]]:
    """Every floating-point field of a request with its name (arrays named per element below)."""
    start, goal, options = request.start, request.goal, request.options
    return [('start.mean', start.mean), ('start.std', start.std),
            ('start.covariance', start.covariance),
            ('start.particles', start.particles), ('goal.min', goal.lower),
            ('goal.max', goal.upper), ('goal.fraction', np.asarray(goal.fraction)),
            ('options.time_budget', np.asarray(options.time_budget)),
            ('options.gamma', np.asarray(options.gamma)),
            ('options.min_success', np.asarray(options.min_success))]


def _element_name(name: str, values: np.ndarray, index: tuple[int, ...]) -> str:
    if values.ndim == 0:
        return name
    if name == 'start.covariance':
        return f'{name}[{index[0]}]'
    if values.ndim == 2:
        return f'{name}[{index[0]}].{AXES[index[1]]}'
    return f'{name}.{AXES[index[0]]}'


def check_finite(request: PlanningRequest) -> None:
    """
    Every number of the request finite, even in fields that would be ignored.

    Raises:
        ProblemError: (``INVALID_REQUEST``) naming the first non-finite number.
    """
    for name, values in _numbers(request):
        values = np.asarray(values, dtype=float)
        bad = ~np.isfinite(values)
        if np.any(bad):
            index = tuple(int(i) for i in np.argwhere(bad)[0]) if values.ndim else ()
            raise ProblemError(_element_name(name, values, index),
                               f'must be a finite number, got {values[index]}')


def _check_count(count: int, name: str, maximum: int) -> None:
    if count > maximum:
        raise ProblemError(name,
                           f"at most {maximum} particles (the node's max_particles), got {count}")


def _resolve_start(start: BeliefFields, scenario: Scenario,
                   maximum: int) -> tuple[np.ndarray | None, Scenario]:
    """
    Return the explicit start particles (or None) and the scenario with the request's belief.

    None means: sample the start particles.

    The fields are checked in the order of ``rcerrt_msgs/Belief`` (mean, covariance, std,
    particle_count), so that the first bad field a user reads is the one named.
    """
    if start.is_unset():
        return None, scenario
    if len(start.particles):
        _check_count(len(start.particles), 'start.particles', maximum)
        return np.array(start.particles, dtype=float).reshape(-1, 3), scenario
    world = scenario.world
    mean = np.asarray(start.mean, dtype=float)
    for index, axis in enumerate(AXES[:2]):
        if not world.bounds_min[index] <= mean[index] <= world.bounds_max[index]:
            raise ProblemError(f'start.mean.{axis}',
                               f'{mean[index]} lies outside the world, which spans '
                               f'{world.bounds_min[index]}..{world.bounds_max[index]} on this '
                               'axis', 'INVALID_START')
    covariance = np.asarray(start.covariance, dtype=float)
    spread = _covariance_axes(covariance) if np.any(covariance != 0.0) else None
    if spread is None:
        _check_std(np.asarray(start.std, dtype=float))
    if start.particle_count == 0:
        raise ProblemError('start.particle_count',
                           'must be at least 1 when the start belief gives a mean, std or '
                           "covariance (0 particles and all-zero fields select the scenario's "
                           'belief)')
    _check_count(start.particle_count, 'start.particle_count', maximum)
    count, truncation = int(start.particle_count), scenario.start.truncation
    if spread is not None:
        return None, scenario.with_start(BeliefSpec(mean, spread[0], count, truncation, spread[1]))
    return None, scenario.with_start(BeliefSpec(mean, np.asarray(start.std, dtype=float), count,
                                                truncation))


def _covariance_axes(covariance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the standard deviations along the principal axes of a start covariance, and the axes.

    Raises:
        ProblemError: (``INVALID_REQUEST``) for a covariance not symmetric positive definite.
    """
    matrix = covariance.reshape(3, 3)
    if not np.allclose(matrix, matrix.T, rtol=0.0, atol=1e-12):
        raise ProblemError('start.covariance', f'must be symmetric, got {matrix.tolist()}')
    eigenvalues, axes = np.linalg.eigh(matrix)
    if np.any(eigenvalues <= 0.0):
        raise ProblemError('start.covariance',
                           f'must be positive definite, has eigenvalues {eigenvalues.tolist()}')
    return np.sqrt(eigenvalues), axes


def _check_std(std: np.ndarray) -> None:
    """
    Every start std > 0; a negative one (a value given wrong) is named before one left at zero.

    Raises:
        ProblemError: (``INVALID_REQUEST``) naming the axis.
    """
    for bad in (std < 0.0, std == 0.0):
        for index in np.flatnonzero(bad):
            raise ProblemError(f'start.std.{AXES[index]}',
                               f'must be > 0, got {std[index]} (every axis needs a std; for an '
                               'exactly known pose give start.particles)')


def _resolve_goal(goal: GoalFields, scenario: Scenario) -> Scenario:
    """Return the scenario with the request's goal region (unset: the scenario's)."""
    if goal.is_unset():
        return scenario
    if not 0.0 <= goal.fraction <= 1.0:
        raise ProblemError('goal.fraction',
                           f"must be in (0, 1] (0 = the scenario's), got {goal.fraction}")
    region = GoalRegion(np.array(goal.lower, dtype=float), np.array(goal.upper, dtype=float),
                        goal.fraction or scenario.goal.fraction)
    check_goal_region(region, scenario.world)
    return scenario.with_goal(region)


def resolve_request(request: PlanningRequest, defaults: RequestDefaults,
                    catalog: ScenarioCatalog) -> ResolvedRequest:
    """
    Check a request and translate it into core types (what needs no contact model).

    Args:
        request: The request.
        defaults: What zero fields select, and the maxima.
        catalog: The scenarios the request may name.

    The fields are checked in the order of the message (scenario, start, goal, options), each
    message's fields in their order too: the error names the first bad field a user reads.

    Returns:
        The resolved request; the start and goal are checked against the contact model when
        planning starts (:meth:`~rcerrt_ros.planning.problem.Problem.check`).

    Raises:
        ProblemError: naming the bad field, with the error constant's name as ``code``.
    """
    check_finite(request)
    scenario = catalog.get(request.scenario)
    start, scenario = _resolve_start(request.start, scenario, defaults.max_particles)
    scenario = _resolve_goal(request.goal, scenario)
    options = request.options
    planner = options.planner or defaults.planner
    if planner not in PLANNERS:
        raise ProblemError('options.planner',
                           f'unknown planner {planner!r} (known: {", ".join(PLANNERS)})',
                           'UNKNOWN_PLANNER')
    if options.time_budget < 0.0 or options.time_budget > defaults.max_time_budget:
        raise ProblemError('options.time_budget',
                           f'must be in (0, {defaults.max_time_budget}] s (0 = the default '
                           f'{defaults.time_budget} s), got {options.time_budget}')
    if not 0.0 <= options.gamma <= 1.0:
        raise ProblemError('options.gamma',
                           f"must be in (0, 1] (0 = the scenario's), got {options.gamma}")
    if options.seed < 0:
        raise ProblemError('options.seed',
                           f'must be >= 0 (0 = the default {defaults.seed}), got {options.seed}')
    _check_count(options.particle_count, 'options.particle_count', defaults.max_particles)
    if options.max_iterations < 0:
        raise ProblemError('options.max_iterations',
                           f'must be >= 0 (0 = no limit), got {options.max_iterations}')
    if not 0.0 <= options.min_success <= 1.0:
        raise ProblemError('options.min_success',
                           f"must be in (0, 1] (0 = the scenario's), got {options.min_success}")
    if options.gamma > 0.0:
        scenario = scenario.with_planner(gamma=float(options.gamma))
    if options.min_success > 0.0:
        scenario = scenario.with_planner(min_success=float(options.min_success))
    sampled_here = start is None and not request.start.is_unset()
    count = options.particle_count or defaults.particle_count
    if start is None and not sampled_here and count:
        scenario = scenario.with_start(replace(scenario.start, particles=int(count)))
    return ResolvedRequest(scenario, planner, start,
                           float(options.time_budget or defaults.time_budget),
                           int(options.seed or defaults.seed),
                           int(options.max_iterations) or None)
