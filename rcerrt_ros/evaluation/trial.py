"""
One benchmark trial.

Plan once with a planner, seed and delta, then execute the plan K times in pymunk.

Planning: the scenario's start belief with orientation std ``delta`` (and the trial's particle
count), planner seed and start-particle seed both the trial seed, a wall-clock time budget.

Executions (only when a plan was found): execution ``i`` draws its true start from the scenario's
start belief (the truncated Gaussian, not the planner's particles) and runs
:func:`~rcerrt_ros.execution.run.execute_in_simulation` with the scenario's motion noise and
``check_agreement=True``. Its random streams come from ``SeedSequence([salt, trial seed, i])``:
one child seeds the true start, the other the execution (motion and sensor noise), so that they
are independent, reproducible, and the same for both planners at one seed and delta.

Replanning (``max_replans > 0``): every execution replans on a signature that matches no branch
(:func:`~rcerrt_ros.execution.run.execute_in_simulation` with ``max_replans``). An execution is the
same as without replanning until its first replan (the simulation is deterministic and the replans
draw from streams of their own), so one run gives both figures: the executions that succeeded
without replanning are those that succeeded and never replanned; the others that succeeded were
*rescued* by replanning.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
import logging
import math
from multiprocessing.connection import Connection
import time
import traceback
from typing import Any, Iterator, Sequence, TYPE_CHECKING

import numpy as np
from rcerrt_ros.planning.plan import Plan
from rcerrt_ros.planning.planner import make_planner
from rcerrt_ros.planning.problem import Problem, Termination
from rcerrt_ros.planning.scenario import BeliefSpec, load_scenario, Scenario
from rcerrt_ros.sim.physics import DEFAULT_PHYSICS

if TYPE_CHECKING:
    from rcerrt_ros.execution.executor import ExecutorConfig
    from rcerrt_ros.execution.run import ExecutionResult

_LOG = logging.getLogger(__name__)

#: Mixed into every execution seed so that execution streams differ from the planner's (seeded by
#: the trial seed).
EXECUTION_SALT = 0x5EC5
#: Failure reason of an execution whose executor succeeded but whose true final pose is outside the
#: goal.
NOT_IN_GOAL = 'NOT_IN_GOAL'


def replan_time_limit(budget_kind: str, replan_time_budget: float) -> float | None:
    """
    Return the wall-clock limit of one replan [s] in a grid of ``budget_kind``.

    None within an iteration budget: the replans then stop on their iteration budget alone, so
    that the whole trial, replans included, is the same under any load.
    """
    return None if budget_kind == 'iterations' else replan_time_budget


@dataclass(frozen=True)
class TrialSpec:
    """
    What one trial runs.

    Attributes:
        scenario_path: The scenario YAML (absolute path; trials run in fresh processes).
        scenario_name: The scenario's name (recorded in the CSV).
        planner: ``cerrt`` or ``rcerrt``.
        delta: Orientation std of the start belief [rad].
        seed: Trial seed (>= 0).
        time_budget: Planning time budget [s of ``budget_kind``'s clock]; None with an
            iteration budget.
        executions: Executions of a found plan.
        particles: Start belief particles.
        proprioception: Signatures also carry the travelled distance.
        contingent: Contingent branches allowed.
        max_replans: Replans per execution on an event that matches no branch (0: none).
        replan_time_budget: Planning time of one replan [s, wall clock]; not applied within an
            iteration budget (:attr:`replan_time_limit`).
        replan_iterations: Planning iterations of one replan at most (None: no limit).
        physics: The physics the plan is executed in (a
            :func:`~rcerrt_ros.sim.physics.parse_physics` text).
        log_level: Logging level inside the trial's process.
        budget_kind: What the planning budget counts: ``wall``, ``cpu`` or ``iterations``.
        iteration_budget: Planning iterations, repairs included (``budget_kind`` iterations).
        motion_noise: Relative motion noise std per axis (x, y, theta) planned and executed
            with, in place of the scenario's (None: the scenario's).
    """

    scenario_path: str
    scenario_name: str
    planner: str
    delta: float
    seed: int
    time_budget: float | None
    executions: int
    particles: int
    proprioception: bool = False
    contingent: bool = False
    max_replans: int = 0
    replan_time_budget: float = 20.0
    replan_iterations: int | None = None
    physics: str = DEFAULT_PHYSICS
    log_level: int = logging.ERROR
    budget_kind: str = 'wall'
    iteration_budget: int | None = None
    motion_noise: tuple[float, float, float] | None = None

    @property
    def replan(self) -> bool:
        """Whether executions replan."""
        return self.max_replans > 0

    @property
    def replan_time_limit(self) -> float | None:
        """Return the wall-clock limit of one replan [s] (:func:`replan_time_limit`)."""
        return replan_time_limit(self.budget_kind, self.replan_time_budget)

    @property
    def label(self) -> str:
        """Short readable name, e.g. ``rcerrt δ=0.7 seed=3``."""
        options = ''.join(('+proprioception' if self.proprioception else '',
                           '+contingent' if self.contingent else '',
                           '+replan' if self.replan else '',
                           f'+noise={motion_noise_text(self.motion_noise)}'
                           if self.motion_noise is not None else ''))
        return f'{self.planner}{options} δ={self.delta:g} seed={self.seed} physics={self.physics}'

    def key_fields(self) -> dict[str, Any]:
        """Return the CSV key columns of this trial."""
        return {'scenario': self.scenario_name, 'planner': self.planner, 'delta': self.delta,
                'seed': self.seed,
                'time_budget_s': self.time_budget, 'particles': self.particles,
                'proprioception': self.proprioception, 'contingent': self.contingent,
                'replan': self.replan,
                'physics': self.physics, 'budget_kind': self.budget_kind,
                'iteration_budget': self.iteration_budget,
                'motion_noise': motion_noise_text(self.motion_noise)}

    def make_scenario(self) -> Scenario:
        """Return the trial's scenario: the YAML's with the trial's belief and options."""
        return trial_scenario(load_scenario(self.scenario_path), self.delta, self.particles,
                              self.seed, self.time_budget, self.proprioception, self.contingent,
                              self.motion_noise)

    def make_planner(self, scenario: Scenario) -> Any:
        """Return the trial's planner for ``scenario`` (:meth:`make_scenario`), seeded."""
        return make_planner(self.planner, Problem(scenario, seed=self.seed), seed=self.seed)

    def run_executions(self, plan: Plan, scenario: Scenario,
                       count: int | None = None) -> Iterator[ExecutionResult]:
        """Yield the trial's executions of ``plan`` (its first ``count``; None: all)."""
        return trial_executions(plan, scenario, self.seed,
                                self.executions if count is None else count, self.max_replans,
                                self.replan_time_limit, self.physics, self.replan_iterations)

    def termination(self) -> Termination:
        """Return the planning termination of this trial's budget."""
        if self.budget_kind == 'iterations':
            return Termination(max_iterations=self.iteration_budget)
        return Termination(time_budget=self.time_budget, clock=self.budget_kind)


def motion_noise_text(std: Sequence[float] | None) -> str:
    """
    Return a motion noise override as its CSV cell, e.g. ``0.03;0.03;0.03``.

    Empty for None (the scenario's own noise).
    """
    return '' if std is None else ';'.join(f'{value:g}' for value in std)


def trial_scenario(base: Scenario, delta: float, particles: int, seed: int,
                   time_budget: float | None, proprioception: bool = False,
                   contingent: bool = False,
                   motion_noise: Sequence[float] | None = None) -> Scenario:
    """
    Return the scenario of a trial.

    ``base`` with orientation std ``delta``, the ``motion_noise`` given (None: its own) and the
    trial's planner settings. A ``time_budget`` of None (an iteration budget) keeps the
    scenario's own time budget setting.
    """
    start = base.start
    std = start.std.copy()
    std[2] = delta
    scenario = base.with_start(BeliefSpec(start.mean, std, particles, start.truncation))
    if motion_noise is not None:
        scenario = scenario.with_motion_noise(motion_noise)
    if time_budget is not None:
        scenario = scenario.with_planner(time_budget=time_budget)
    return scenario.with_planner(seed=seed, proprioception=proprioception,
                                 contingent_branches=contingent)


def execution_streams(trial_seed: int, index: int) -> tuple[np.random.Generator, int]:
    """
    Return the random streams of execution ``index`` of a trial.

    Args:
        trial_seed: The trial seed (>= 0).
        index: Execution index (>= 0).

    Returns:
        ``(rng, seed)``: the generator that draws the true start, and the seed of
        :func:`~rcerrt_ros.execution.run.execute_in_simulation` (motion and sensor noise).
    """
    start_sequence, noise_sequence = np.random.SeedSequence([EXECUTION_SALT, trial_seed,
                                                             index]).spawn(2)
    return np.random.default_rng(start_sequence), int(noise_sequence.generate_state(1,
                                                                                    np.uint32)[0])


@dataclass
class ExecutionSummary:
    """
    The K executions of one plan.

    Attributes:
        executions: Executions run.
        successes: Executions that ended with the object between the fingers.
        checked: Executed primitives compared with the planner model.
        agreeing: Those whose predicted signature equals the sensed one.
        branches: Branch point node -> child node -> executions that took it (JSON keys); the
            original plan's branch points only.
        failures: Failure reason -> count (the final one, after any replans).
        wall_time: Wall-clock seconds of all executions.
        successes_without_replan: Executions that succeeded without replanning.
        replans: Replans made.
        silent_failures: Executions the executor reported as succeeded whose true end pose is
            outside the goal (also counted under ``NOT_IN_GOAL`` in ``failures``).
        replans_succeeded: Replans that found a plan.
        replanned_executions: Executions that replanned at least once.
        replan_planning_time: Wall-clock seconds spent replanning.
    """

    executions: int = 0
    successes: int = 0
    checked: int = 0
    agreeing: int = 0
    branches: dict[str, dict[str, int]] = field(default_factory=dict)
    failures: dict[str, int] = field(default_factory=dict)
    wall_time: float = 0.0
    successes_without_replan: int = 0
    replans: int = 0
    silent_failures: int = 0
    replans_succeeded: int = 0
    replanned_executions: int = 0
    replan_planning_time: float = 0.0

    @property
    def success_rate(self) -> float:
        """``successes / executions`` (nan for none)."""
        return self.successes / self.executions if self.executions else math.nan

    @property
    def agreement(self) -> float:
        """``agreeing / checked`` (nan for none)."""
        return self.agreeing / self.checked if self.checked else math.nan

    @property
    def success_rate_without_replan(self) -> float:
        """``successes_without_replan / executions`` (nan for none)."""
        return self.successes_without_replan / self.executions if self.executions else math.nan


def trial_executions(plan: Plan, scenario: Scenario, trial_seed: int, count: int,
                     max_replans: int = 0, replan_time_budget: float | None = 20.0,
                     physics: str = DEFAULT_PHYSICS,
                     replan_iterations: int | None = None,
                     config: ExecutorConfig | None = None) -> Iterator[ExecutionResult]:
    """
    Yield the executions of a trial's plan, one by one (arguments as :func:`execute_plan`).

    Execution ``index`` starts from the true start drawn with :func:`execution_streams`, so
    that a trial's executions are the same wherever they are run again. ``config``: the
    executor's parameters (None: :meth:`ExecutorConfig.from_scenario`).
    """
    from rcerrt_ros.execution.run import execute_in_simulation, ExecutionOptions, sample_true_start
    from rcerrt_ros.planning.contact import ContactModel

    model = ContactModel(scenario)
    for index in range(count):
        rng, seed = execution_streams(trial_seed, index)
        true_start = sample_true_start(scenario, rng, model)
        yield execute_in_simulation(plan, scenario, true_start, seed, ExecutionOptions(
            config=config, check_agreement=True, physics=physics, max_replans=max_replans,
            replan_time_budget=replan_time_budget, replan_iterations=replan_iterations))


def execute_plan(plan: Plan, scenario: Scenario, trial_seed: int, count: int, max_replans: int = 0,
                 replan_time_budget: float | None = 20.0,
                 physics: str = DEFAULT_PHYSICS,
                 replan_iterations: int | None = None) -> ExecutionSummary:
    """
    Execute ``plan`` ``count`` times in pymunk from starts drawn from the start belief.

    Args:
        plan: The plan.
        scenario: The trial's scenario (start belief, motion noise, goal).
        trial_seed: The trial seed (see :func:`execution_streams`).
        count: Executions.
        max_replans: Replans per execution (0: none).
        replan_time_budget: Planning time of one replan [s]; None for no time limit.
        physics: The physics of the executions.
        replan_iterations: Planning iterations of one replan at most (None: no limit).

    Returns:
        The :class:`ExecutionSummary`.
    """
    summary = ExecutionSummary()
    branches: dict[int, Counter] = {}
    failures: Counter = Counter()
    started = time.perf_counter()
    for result in trial_executions(plan, scenario, trial_seed, count, max_replans,
                                   replan_time_budget, physics, replan_iterations):
        summary.executions += 1
        summary.successes += int(result.success)
        summary.successes_without_replan += int(result.success and not result.replans)
        summary.replans += len(result.replans)
        summary.replans_succeeded += sum(1 for record in result.replans if record.succeeded)
        summary.replanned_executions += int(bool(result.replans))
        summary.replan_planning_time += sum(record.planning_time for record in result.replans)
        if not result.success:
            failures[result.error_code.name if result.error_code.value else NOT_IN_GOAL] += 1
            summary.silent_failures += int(not result.error_code.value)
        checked = [p for p in result.primitives if not np.isnan(p.predicted_end[0])]
        summary.checked += len(checked)
        summary.agreeing += sum(1 for p in checked if p.agrees)
        for decision in (d for d in result.trace.branch_decisions if d.get('plan', 0) == 0):
            branches.setdefault(int(decision['node']), Counter())[int(decision['child'])] += 1
    summary.wall_time = time.perf_counter() - started
    summary.branches = {str(node): {str(child): n for child, n in sorted(counts.items())}
                        for node, counts in sorted(branches.items())}
    summary.failures = dict(sorted(failures.items()))
    return summary


def run_trial(spec: TrialSpec) -> dict[str, Any]:
    """
    Plan once and execute the plan.

    The trial's CSV row (see :data:`~rcerrt_ros.evaluation.results.COLUMNS`).

    Raises:
        rcerrt_ros.exceptions.RcerrtError: for a bad scenario or planner (the harness checks both
            before starting trials).
    """
    started = time.perf_counter()
    scenario = spec.make_scenario()
    planner = spec.make_planner(scenario)
    cpu_started = time.process_time()
    status = planner.solve(spec.termination())
    cpu = time.process_time() - cpu_started
    statistics = planner.statistics
    row: dict[str, Any] = spec.key_fields()
    row.update(solved=bool(status), status=status.value, planning_time_s=statistics.planning_time,
               planning_cpu_s=cpu, iterations=statistics.iterations,
               tree_nodes=statistics.tree_nodes,
               splits=statistics.splits, merges=statistics.merges,
               failed_merges=statistics.failed_merges, branch_points=statistics.branch_points,
               contingent_branches=statistics.contingent_branches,
               rejected_inconsistent=statistics.rejected_inconsistent,
               rejected_indistinguishable=statistics.rejected_indistinguishable,
               predicted_success=statistics.predicted_success, repairs=statistics.repairs,
               first_solution_time_s=statistics.first_solution_time,
               first_solution_iterations=statistics.first_solution_iterations,
               first_predicted_success=statistics.first_predicted_success,
               kept_round=statistics.kept_round,
               shortcuts=statistics.shortcuts, plan_actions_before=statistics.plan_actions_before,
               plan_actions=statistics.plan_actions,
               path_length_before_m=statistics.path_length_before,
               path_length_m=statistics.path_length, executions=0, execution_successes=0,
               primitives_checked=0, primitives_agreeing=0, branches_taken={},
               execution_failures={},
               execution_wall_s=0.0, max_replans=spec.max_replans,
               replan_time_budget_s=spec.replan_time_limit if spec.replan else None,
               replan_iteration_budget=spec.replan_iterations if spec.replan else None)
    if planner.error is not None:
        row['error'] = str(planner.error)
    _LOG.info('%s: %s in %.2f s (%d iterations, %d nodes)', spec.label, status.value,
              statistics.planning_time,
              statistics.iterations, statistics.tree_nodes)
    if status:
        plan = planner.plan()
        row['plan_nodes'] = len(plan.nodes)
        if spec.executions > 0:
            summary = execute_plan(plan, scenario, spec.seed, spec.executions, spec.max_replans,
                                   spec.replan_time_limit, spec.physics, spec.replan_iterations)
            row.update(executions=summary.executions, execution_successes=summary.successes,
                       execution_success_rate=summary.success_rate,
                       model_agreement=summary.agreement,
                       primitives_checked=summary.checked, primitives_agreeing=summary.agreeing,
                       branches_taken=summary.branches, execution_failures=summary.failures,
                       execution_wall_s=summary.wall_time,
                       execution_successes_without_replan=summary.successes_without_replan,
                       execution_success_rate_without_replan=summary.success_rate_without_replan,
                       replans=summary.replans, replans_succeeded=summary.replans_succeeded,
                       silent_failures=summary.silent_failures,
                       replanned_executions=summary.replanned_executions,
                       replan_planning_s=summary.replan_planning_time)
            _LOG.info('%s: %d/%d executions succeeded (%d without replanning), agreement %d/%d',
                      spec.label,
                      summary.successes, summary.executions, summary.successes_without_replan,
                      summary.agreeing,
                      summary.checked)
    row['trial_wall_s'] = time.perf_counter() - started
    return row


def error_row(spec: TrialSpec, message: str, wall_time: float = math.nan) -> dict[str, Any]:
    """Return the row of a trial that crashed (status ``error``; resumed runs retry it)."""
    row = spec.key_fields()
    row.update(solved=False, status='error', planning_time_s=math.nan, executions=0,
               execution_successes=0,
               primitives_checked=0, primitives_agreeing=0, trial_wall_s=wall_time,
               max_replans=spec.max_replans,
               error=message)
    return row


def guarded_trial(spec: TrialSpec) -> dict[str, Any]:
    """
    Run the trial; any exception becomes an ``error`` row (the traceback is logged).

    This is also the task a distributed engine runs for one trial
    (:mod:`rcerrt_ros.evaluation.engine`).
    """
    started = time.perf_counter()
    try:
        return run_trial(spec)
    except Exception as error:  # a crashed trial is data, not the end of the benchmark
        _LOG.error('trial %s failed:\n%s', spec.label, traceback.format_exc())
        return error_row(spec, f'{type(error).__name__}: {error}', time.perf_counter() - started)


def trial_process(spec: TrialSpec, connection: Connection) -> None:
    """
    Entry point of a trial's process: run the trial and send its row through ``connection``.

    Any exception becomes an ``error`` row (with the exception's text); the traceback is logged.
    """
    logging.basicConfig(level=spec.log_level,
                        format=f'%(levelname)s %(name)s [{spec.label}]: %(message)s')
    row = guarded_trial(spec)
    try:
        connection.send(row)
    finally:
        connection.close()
