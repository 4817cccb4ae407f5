"""
Several copies of one planner racing on separate cores, with a deterministic winner.

As OMPL's ``ParallelPlan``: ``workers`` instances of the same planner, each with its own seed,
solve the same problem in separate processes. Unlike a plain race, the winner does not depend on
which process happens to be scheduled first: it is the instance that solved in the **fewest
iterations** (ties: the lower instance index). When an instance solves after ``n`` iterations,
every other one is told to stop once it has completed ``n`` iterations itself, so waiting for that
rule costs only the difference in iteration speed. The same seed, scenario and worker count give
the same plan.

The instances validate their plans but do not repair them (``max_repairs`` 0): a repair runs
until the wall clock or its round limit stops it, which would make an instance's iteration count,
and so the winner, depend on the machine's load.

Instance 0 plans with the given seed itself; instance ``i > 0`` with
:func:`worker_seed` ``(seed, i)``. So with one worker (:func:`make_parallel_planner` then returns
the plain planner) the plan is the single-process one.

Usage::

    planner = make_parallel_planner('rcerrt', Problem(scenario, seed=3), seed=3, workers=2)
    status = planner.solve(Termination(time_budget=60.0))
    if status:
        plan = planner.plan()

The processes are started with the ``forkserver`` method (safe from a threaded process such as a
ROS node): the first race of a process starts the server (a fresh interpreter that imports the
planner, a few hundred milliseconds); later races fork from it. The start is counted in the
planning time.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import logging
import multiprocessing
import pickle
import queue
import time
from typing import Any

import numpy as np
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.planning.planner import CerrtPlanner, make_planner
from rcerrt_ros.planning.problem import (PlannerStatistics, PlannerStatus, Problem, Progress,
                                         Termination, TerminationClock)
from rcerrt_ros.planning.scenario import PlannerSettings

LOGGER = logging.getLogger(__name__)

#: Largest number of racing instances.
MAX_WORKERS = 16
#: Seconds a finished race waits for a worker process to exit before it is terminated.
_JOIN_TIMEOUT = 5.0
#: Seconds between checks of the cancel flag and of dead workers while waiting for messages.
_POLL = 0.05
_NO_CAP = 2 ** 62


def worker_seed(seed: int, index: int) -> int:
    """
    Seed of racing instance ``index``.

    ``seed`` itself for instance 0, else one derived from both.
    """
    if index == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


@dataclass(frozen=True)
class _RaceTermination(Termination):
    """A worker's termination: the caller's limits, plus the shared iteration cap of the race."""

    cap: Any = None

    def start(self) -> TerminationClock:
        """Start the clocks; the cap stops the worker once another has solved in fewer."""
        return _RaceClock(self)


class _RaceClock(TerminationClock):
    """A worker's running termination: its limits, or the race's cap (``TIMEOUT``)."""

    def reached(self, iterations_done: int) -> PlannerStatus | None:
        status = super().reached(iterations_done)
        cap = self.termination.cap
        if status is None and cap is not None and iterations_done >= cap.value:
            return PlannerStatus.TIMEOUT
        return status


def _race_worker(index: int, name: str, problem: Problem, settings: PlannerSettings | None,
                 seed: int,
                 time_budget: float | None, max_iterations: int | None, cancel: Any, cap: Any,
                 messages: Any, clock: str = 'wall') -> None:
    """Body of one racing process: solve, then send the status and the pickled planner."""
    try:
        planner = make_planner(name, problem, settings, seed)

        def progress(iterations: int, nodes: int, elapsed: float) -> None:
            messages.put(('progress', index, iterations, nodes, elapsed))

        termination = _RaceTermination(time_budget=time_budget, max_iterations=max_iterations,
                                       cancel=cancel, clock=clock, cap=cap)
        started = time.process_time()
        status = planner.solve(termination, progress)
        messages.put(('done', index, status.value, planner.statistics.iterations,
                      time.process_time() - started,
                      pickle.dumps(planner)))
    except BaseException as error:  # noqa: BLE001 - reported to the parent, which raises it
        messages.put(('error', index, f'{type(error).__name__}: {error}'))


@dataclass
class RaceResult:
    """
    How one racing instance ended.

    Attributes:
        index: Instance index.
        seed: Its seed.
        status: Its status.
        iterations: Iterations it completed.
        cpu_time: CPU seconds its solve took in its process.
    """

    index: int
    seed: int
    status: PlannerStatus
    iterations: int
    cpu_time: float = 0.0


@dataclass
class _Race:
    """Bookkeeping of one :meth:`ParallelPlanner.solve` call."""

    processes: list = field(default_factory=list)
    cancels: list = field(default_factory=list)
    blobs: dict = field(default_factory=dict)
    results: dict = field(default_factory=dict)
    errors: dict = field(default_factory=dict)


class ParallelPlanner:
    """
    ``workers`` instances of one planner racing in separate processes (see the module docstring).

    It offers the planner API the package uses: :meth:`solve`, :meth:`plan`, :meth:`solution_path`
    and the attributes read by :func:`~rcerrt_ros.planning.plan.planner_data` (``nodes``,
    ``solution``, ``model``, ``problem``, ``name``), all those of the winning instance after
    :meth:`solve`; :attr:`statistics` are the winner's with ``planning_time`` the race's wall time.

    Args:
        name: Planner name (``cerrt`` or ``rcerrt``).
        problem: The planning problem.
        settings: Planner settings; None for the scenario's.
        seed: Seed of instance 0; None for the settings' seed.
        workers: Number of instances, 2 to :data:`MAX_WORKERS`.

    Raises:
        ProblemError: (``UNKNOWN_PLANNER``) for an unknown name; (``INVALID_REQUEST``) for a bad
            worker count.
    """

    def __init__(self, name: str, problem: Problem, settings: PlannerSettings | None = None,
                 seed: int | None = None, workers: int = 2) -> None:
        if not 2 <= int(workers) <= MAX_WORKERS:
            raise ProblemError('workers', f'must be in [2, {MAX_WORKERS}], got {workers}',
                               'INVALID_REQUEST')
        # Without repairs, an instance's iteration count does not depend on the wall clock.
        settings = replace(settings if settings is not None else problem.scenario.planner,
                           max_repairs=0)
        # The local instance is the fallback when no worker reports, and checks the name at once.
        self._local = make_planner(name, problem, settings, seed)
        self.name = self._local.name
        self.problem = problem
        self.model = self._local.model
        self.settings = settings
        self.seed = self._local.seed
        self.workers = int(workers)
        self.seeds = [worker_seed(self.seed, i) for i in range(self.workers)]
        self.winner: CerrtPlanner = self._local
        self._winner_index = 0
        self.race: list[RaceResult] = []
        self.statistics = PlannerStatistics()

    # ------------------------------------------------------------------ the winner's state
    @property
    def nodes(self) -> list:
        """Return the winner's tree nodes."""
        return self.winner.nodes

    @property
    def solution(self) -> int | None:
        """Return the winner's goal node id, or None."""
        return self.winner.solution

    @property
    def error(self) -> ProblemError | None:
        """Why the start or goal is invalid (every instance sees the same problem)."""
        return self.winner.error

    @property
    def cpu_time(self) -> float:
        """CPU seconds of every instance's solve in the last race (the workers' processes)."""
        return float(sum(result.cpu_time for result in self.race))

    @property
    def winner_index(self) -> int:
        """
        Index of the instance whose tree and plan this planner reports.

        0 before :meth:`solve`.
        """
        return self._winner_index

    def solution_path(self) -> list:
        """Return the winner's nodes from the root to the goal."""
        return self.winner.solution_path()

    def plan(self):
        """Return the winner's solution as a :class:`~rcerrt_ros.planning.plan.Plan`."""
        return self.winner.plan()

    def planner_data(self) -> dict:
        """Return the winner's search tree (:meth:`CerrtPlanner.planner_data`)."""
        return self.winner.planner_data()

    @property
    def validation(self):
        """Return the winner's plan validation, None before a solution."""
        return self.winner.validation

    # ------------------------------------------------------------------ solve
    def solve(self, termination: Termination, progress: Progress | None = None) -> PlannerStatus:
        """
        Race the instances until one solves (the rule picks the winner) or ``termination`` stops.

        ``progress`` is called with the most advanced instance's (iterations, tree nodes) and the
        race's elapsed seconds.

        Returns:
            ``EXACT_SOLUTION`` when an instance solved; else ``CANCELED`` when the cancel flag was
            set, or instance 0's status (``TIMEOUT``, ``INVALID_START``, ``INVALID_GOAL``).

        Raises:
            RuntimeError: when a worker process failed (its error is in the message).
        """
        clock = termination.start()
        self.winner = self._local
        self._winner_index = 0
        self.race = []
        context = multiprocessing.get_context('forkserver')
        # The server process imports the planner once; each race then forks from it (tens of
        # milliseconds instead of a fresh interpreter per instance).
        context.set_forkserver_preload(['rcerrt_ros.planning.parallel'])
        messages = context.Queue()
        cap = context.Value('q', _NO_CAP)
        race = _Race()
        try:
            for index, seed in enumerate(self.seeds):
                cancel = context.Event()
                budget = None if termination.time_budget is None else max(
                    termination.time_budget - clock.budget_elapsed, 0.0)
                process = context.Process(
                    target=_race_worker, name=f'rcerrt-race-{index}', daemon=True,
                    args=(index, self.name, self.problem, self.settings, seed, budget,
                          termination.max_iterations, cancel, cap, messages, termination.clock))
                process.start()
                race.processes.append(process)
                race.cancels.append(cancel)
            self._wait(race, messages, cap, clock, progress)
        finally:
            for cancel in race.cancels:
                cancel.set()
            for process in race.processes:
                process.join(_JOIN_TIMEOUT)
                if process.is_alive():
                    process.terminate()
                    process.join()
            messages.close()
        if race.errors:
            index = min(race.errors)
            raise RuntimeError(f'planner instance {index} failed: {race.errors[index]}')
        self.race = [RaceResult(i, self.seeds[i], *race.results[i]) for i in sorted(race.results)]
        solved = [r for r in self.race if r.status is PlannerStatus.EXACT_SOLUTION]
        if solved:
            best = min(solved, key=lambda r: (r.iterations, r.index))
            status = PlannerStatus.EXACT_SOLUTION
        else:
            best = self.race[0]
            status = PlannerStatus.CANCELED if termination.cancelled else best.status
        self.winner = pickle.loads(race.blobs[best.index])
        self._winner_index = best.index
        self.statistics = self.winner.statistics
        self.statistics.planning_time = clock.elapsed
        LOGGER.debug('race of %d instances: %s; winner %d', self.workers,
                     ', '.join(f'{r.index}: {r.status.name} after {r.iterations}'
                               for r in self.race), best.index)
        return status

    def _wait(self, race: _Race, messages: Any, cap: Any, clock: TerminationClock,
              progress: Progress | None) -> None:
        """Collect every worker's end, lowering the cap when one solves and passing cancels on."""
        progress_seen = 0
        while len(race.results) + len(race.errors) < self.workers:
            if clock.termination.cancelled:
                for cancel in race.cancels:
                    cancel.set()
            try:
                message = messages.get(timeout=_POLL)
            except queue.Empty:
                for index, process in enumerate(race.processes):
                    if (not process.is_alive() and index not in race.results
                        and index not in race.errors
                            and process.exitcode not in (0, None)):
                        race.errors[index] = f'process exited with code {process.exitcode}'
                continue
            kind, index = message[0], message[1]
            if kind == 'progress':
                iterations, nodes, elapsed = message[2:]
                if progress is not None and iterations > progress_seen:
                    progress_seen = iterations
                    progress(iterations, nodes, clock.elapsed)
            elif kind == 'done':
                status, iterations, cpu_time, blob = (PlannerStatus(message[2]), message[3],
                                                      message[4], message[5])
                race.results[index] = (status, iterations, cpu_time)
                race.blobs[index] = blob
                if status is PlannerStatus.EXACT_SOLUTION:
                    with cap.get_lock():
                        cap.value = min(cap.value, iterations)
            else:
                race.errors[index] = message[2]
                for cancel in race.cancels:
                    cancel.set()


def make_parallel_planner(name: str, problem: Problem, settings: PlannerSettings | None = None,
                          seed: int | None = None,
                          workers: int = 1) -> CerrtPlanner | ParallelPlanner:
    """
    Return the plain planner for one worker.

    Else a :class:`ParallelPlanner` of ``workers`` instances.

    Raises:
        ProblemError: for an unknown planner name or a worker count outside [1,
            :data:`MAX_WORKERS`].
    """
    if int(workers) == 1:
        return make_planner(name, problem, settings, seed)
    if not 1 <= int(workers) <= MAX_WORKERS:
        raise ProblemError('workers', f'must be in [1, {MAX_WORKERS}], got {workers}',
                           'INVALID_REQUEST')
    return ParallelPlanner(name, problem, settings, seed, workers)
