"""The planning problem, termination conditions and solve status (shaped like OMPL's)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
import math
import time
from typing import Any, Callable

import numpy as np
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.planning.belief import sample_start_particles, validate_particles
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.scenario import check_goal_region, GoalRegion, Scenario


class PlannerStatus(Enum):
    """Outcome of :meth:`Planner.solve`."""

    EXACT_SOLUTION = 'exact_solution'
    TIMEOUT = 'timeout'
    INVALID_START = 'invalid_start'
    INVALID_GOAL = 'invalid_goal'
    CANCELED = 'canceled'

    def __bool__(self) -> bool:
        return self is PlannerStatus.EXACT_SOLUTION


class Problem:
    """
    A planning problem: scenario, start belief particles and goal region, apart from any planner.

    Args:
        scenario: World, gripper, noise and planner defaults.
        start: ``(N, 3)`` explicit start particles; None samples ``scenario.start`` with ``seed``.
        goal: Goal region; None uses ``scenario.goal``.
        seed: Seed for sampling the start particles.
        particle_count: Number of particles to sample (``scenario.start.particles`` when None).

    The constructor never raises for a bad start or goal: :meth:`check` does, and planners report
    it as ``INVALID_START`` / ``INVALID_GOAL`` from ``solve``.
    """

    def __init__(self, scenario: Scenario, start: np.ndarray | None = None,
                 goal: GoalRegion | None = None,
                 seed: int = 0, particle_count: int | None = None) -> None:
        self.scenario = scenario
        self.model = ContactModel(scenario)
        self.goal = goal if goal is not None else scenario.goal
        self.seed = seed
        self._explicit_start = None if start is None else np.asarray(start, dtype=float)
        self._particle_count = particle_count
        self._start: np.ndarray | None = None

    @property
    def start_is_sampled(self) -> bool:
        """Whether the start particles are drawn from the scenario's start belief (not given)."""
        return self._explicit_start is None

    def with_start(self, start: np.ndarray) -> 'Problem':
        """Return the same problem with explicit start particles."""
        return Problem(self.scenario, start=start, goal=self.goal, seed=self.seed)

    @property
    def start(self) -> np.ndarray:
        """
        ``(N, 3)`` start particles (sampled on first use).

        Raises:
            ProblemError: when the start belief is invalid.
        """
        if self._start is None:
            if self._explicit_start is not None:
                validate_particles(self.model, self.scenario.world, self._explicit_start)
                self._start = self._explicit_start.copy()
            else:
                rng = np.random.default_rng(self.seed)
                self._start = sample_start_particles(self.model, self.scenario.start, rng,
                                                     self._particle_count)
        return self._start

    def check(self) -> None:
        """
        Validate start and goal.

        The start: explicit particles finite, inside the world and collision-free; a sampled belief
        with enough collision-free samples inside the world. The goal: as
        :func:`~rcerrt_ros.planning.scenario.check_goal_region`, and not entirely in collision
        (a 7 x 7 x 7 grid over the region, all colliding).

        Raises:
            ProblemError: with code ``INVALID_START`` or ``INVALID_GOAL`` naming the field.
        """
        _ = self.start
        goal = self.goal
        check_goal_region(goal, self.scenario.world)
        grid = np.stack(np.meshgrid(*[np.linspace(lo, hi, 7) for lo,
                                      hi in zip(goal.lower, goal.upper)]),
                        axis=-1).reshape(-1, 3)
        if np.all(self.model.in_collision(grid, margin=self.model.tolerance)):
            raise ProblemError('goal', 'every configuration of the goal region is in collision '
                               '(unreachable)',
                               'INVALID_GOAL')


#: The clocks a time budget can count: wall-clock time, or the CPU time of the planning process.
BUDGET_CLOCKS = ('wall', 'cpu')


class AnySet:
    """
    A cancel flag that is set when any of its flags is (the cancel of composed terminations).

    Args:
        flags: Objects with ``is_set()``: :class:`threading.Event`, a multiprocessing event.
    """

    def __init__(self, flags: tuple) -> None:
        self.flags = tuple(flags)

    def is_set(self) -> bool:
        """Tell whether any of the flags is set."""
        return any(flag.is_set() for flag in self.flags)


@dataclass(frozen=True)
class Termination:
    """
    When ``solve`` must stop: a time budget, an iteration budget, a cancel flag, whichever first.

    Immutable; compose with ``|`` (``timed(60) | iterations(3000) | cancelled(flag)``), which
    stops at the first of both. ``solve`` starts its clocks with :meth:`start`. An iteration budget
    alone makes a seeded solve (repairs included) independent of the machine and its load; a
    CPU-time budget (``clock='cpu'``) is independent of the load of other processes, but not of
    the machine's speed.

    Attributes:
        time_budget: Seconds of the ``clock``; None for no limit.
        max_iterations: Extension attempts; None for no limit.
        cancel: An object with ``is_set()`` (a :class:`threading.Event`); set it from any thread
            to stop the planner promptly with status ``CANCELED``. None: not cancellable.
        clock: What ``time_budget`` counts: ``wall`` (monotonic wall-clock time) or ``cpu``
            (:func:`time.process_time`, the CPU time of this process's threads).
    """

    time_budget: float | None = None
    max_iterations: int | None = None
    cancel: Any = None
    clock: str = 'wall'

    def __post_init__(self) -> None:
        if self.clock not in BUDGET_CLOCKS:
            raise ProblemError('clock', f'must be one of {", ".join(BUDGET_CLOCKS)}, got '
                               f'{self.clock!r}', 'INVALID_REQUEST')

    def __or__(self, other: 'Termination') -> 'Termination':
        """Return the termination that stops at the first of both."""
        if (self.time_budget is not None and other.time_budget is not None
                and self.clock != other.clock):
            raise ProblemError('clock', f'cannot compose a {self.clock} and a {other.clock} '
                               'time budget', 'INVALID_REQUEST')
        flags = tuple(dict.fromkeys(
            inner for flag in (self.cancel, other.cancel) if flag is not None
            for inner in (flag.flags if isinstance(flag, AnySet) else (flag,))))
        return Termination(time_budget=_first(self.time_budget, other.time_budget),
                           max_iterations=_first(self.max_iterations, other.max_iterations),
                           cancel=flags[0] if len(flags) == 1 else AnySet(flags) if flags
                           else None,
                           clock=self.clock if self.time_budget is not None else other.clock)

    @property
    def cancelled(self) -> bool:
        """Tell whether the cancel flag is set."""
        return self.cancel is not None and self.cancel.is_set()

    def start(self) -> 'TerminationClock':
        """Start the clocks of one ``solve``."""
        return TerminationClock(self)

    def describe(self) -> str:
        """Describe the budget, e.g. ``20 s``, ``60 s CPU``, ``20 s or 300 iterations``."""
        parts = [] if self.time_budget is None else [
            f'{self.time_budget:g} s' + (' CPU' if self.clock == 'cpu' else '')]
        if self.max_iterations is not None:
            parts.append(f'{self.max_iterations} iterations')
        return ' or '.join(parts) or 'no limit'

    def describe_timeout(self, iterations: int) -> str:
        """Describe a search that ran out of budget after ``iterations``, for error messages."""
        return f'no plan within {self.describe()} ({iterations} iterations)'


def _first(a: float | None, b: float | None) -> float | None:
    """Return the smaller of two limits, None meaning no limit."""
    return b if a is None else a if b is None else min(a, b)


def timed(seconds: float, clock: str = 'wall') -> Termination:
    """Return a termination after ``seconds`` of the ``clock`` (``wall`` or ``cpu``)."""
    return Termination(time_budget=float(seconds), clock=clock)


def iterations(count: int) -> Termination:
    """Return a termination after ``count`` extension attempts."""
    return Termination(max_iterations=int(count))


def cancelled(flag: Any) -> Termination:
    """Return a termination when ``flag`` (an object with ``is_set()``) is set."""
    return Termination(cancel=flag)


class TerminationClock:
    """
    A :class:`Termination` running: its clocks started by ``solve``.

    Args:
        termination: The limits.
    """

    def __init__(self, termination: Termination) -> None:
        self.termination = termination
        self._started = time.monotonic()
        self._cpu_started = time.process_time()

    @property
    def elapsed(self) -> float:
        """Wall-clock seconds since the start."""
        return time.monotonic() - self._started

    @property
    def budget_elapsed(self) -> float:
        """Seconds of the budget's ``clock`` since the start."""
        if self.termination.clock == 'cpu':
            return time.process_time() - self._cpu_started
        return self.elapsed

    def reached(self, iterations_done: int) -> PlannerStatus | None:
        """Return the status to stop with after ``iterations_done`` iterations, or None."""
        limits = self.termination
        if limits.cancelled:
            return PlannerStatus.CANCELED
        if limits.time_budget is not None and self.budget_elapsed >= limits.time_budget:
            return PlannerStatus.TIMEOUT
        if limits.max_iterations is not None and iterations_done >= limits.max_iterations:
            return PlannerStatus.TIMEOUT
        return None

    def leaves_room(self, iterations_done: int, iterations: int, seconds: float) -> bool:
        """
        Whether the budget leaves ``iterations`` more iterations and ``seconds`` more of its clock.

        Args:
            iterations_done: Iterations done so far.
            iterations: Iterations wanted on top of them.
            seconds: Seconds of the budget's ``clock`` wanted on top of those spent.
        """
        limits = self.termination
        if limits.time_budget is not None and limits.time_budget - self.budget_elapsed < seconds:
            return False
        return (limits.max_iterations is None
                or limits.max_iterations - iterations_done >= iterations)


#: Called now and then while planning with (iterations, tree nodes, elapsed wall seconds).
Progress = Callable[[int, int, float], None]


@dataclass
class PlannerStatistics:
    """Counters of one ``solve`` call."""

    iterations: int = 0
    tree_nodes: int = 0
    splits: int = 0
    merges: int = 0
    branch_points: int = 0
    planning_time: float = 0.0
    rejected_inconsistent: int = 0
    rejected_indistinguishable: int = 0
    rejected_other: int = 0
    rejected_fragile_side: int = 0
    rejected_thin_sibling: int = 0
    rejected_close_pad: int = 0
    rejected_handover: int = 0
    rejected_deflected_connect: int = 0
    refills: int = 0
    failed_refills: int = 0
    refill_candidates: int = 0
    repairs: int = 0
    predicted_success: float = float('nan')
    #: Wall-clock time [s] and iterations to the first plan found, before its validation and
    #: repairs (NaN and 0 without one).
    first_solution_time: float = float('nan')
    first_solution_iterations: int = 0
    #: Predicted success of the first plan found (NaN when not validated).
    first_predicted_success: float = float('nan')
    #: Which round's plan is kept: 0 for the first plan found, ``k`` for the ``k``-th repair's.
    kept_round: int = 0
    validation_time: float = 0.0
    shortcuts: int = 0
    plan_actions_before: int = 0
    plan_actions: int = 0
    path_length_before: float = 0.0
    path_length: float = 0.0
    failed_merges: int = 0
    contingent_branches: int = 0

    def to_dict(self) -> dict:
        """JSON-friendly form (a figure not computed, NaN, as None)."""
        return {key: None if isinstance(value, float) and math.isnan(value) else value
                for key, value in self.__dict__.items()}
