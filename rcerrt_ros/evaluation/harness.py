"""
The benchmark grid (planners x deltas x seeds), run in parallel processes.

One CSV row per finished trial.

Trials run on one of two engines: ``local`` (below) or ``dask``, a Dask cluster
(:mod:`rcerrt_ros.evaluation.engine`); the CSV, its resume and the progress bar are the same.

Every trial runs in a fresh process of the ``spawn`` start method (no state shared with the
parent or other trials; numpy and pymunk are initialised in the child), at most ``jobs`` at a time.
The parent alone writes the CSV: a row is appended and flushed as soon as its trial finishes, so an
interrupted run loses only the trials in flight and ``resume`` continues it. A trial whose process
dies without a row (a crash, a kill) gets an ``error`` row, which a resumed run retries.

Trials are ordered seed by seed (every delta and planner of seed 0, then seed 1, ...), so that a
partial run covers the whole grid with fewer seeds and the ETA sees every kind of trial early.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
import logging
import math
import multiprocessing
from multiprocessing.connection import Connection, wait
from pathlib import Path
import time
from typing import Any, TextIO

from rcerrt_ros.evaluation import BenchmarkError
from rcerrt_ros.evaluation.progress import ProgressBar
from rcerrt_ros.evaluation.results import (BUDGET_KINDS, finished_keys, latest_rows, read_results,
                                           ResultsWriter, trial_key)
from rcerrt_ros.evaluation.trial import error_row, trial_process, trial_scenario, TrialSpec
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.planning.planner import PLANNERS
from rcerrt_ros.planning.problem import Problem
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path
from rcerrt_ros.sim.physics import DEFAULT_PHYSICS, parse_physics

_LOG = logging.getLogger(__name__)

#: The paper's deltas (orientation std of the start belief) [rad].
PAPER_DELTAS = (0.01, 0.7, 1.5)
#: Seconds a finished trial's process may take to exit before it is terminated.
EXIT_GRACE = 30.0
#: Where trials run: ``local`` processes of this machine, or a Dask cluster.
ENGINES = ('local', 'dask')


@dataclass(frozen=True)
class BenchmarkConfig:
    """
    The trial grid and how to run it.

    Attributes:
        scenario: Scenario YAML path or shipped name.
        planners: Planner names.
        deltas: Orientation stds of the start belief [rad].
        seeds: Seeds per (planner, delta).
        first_seed: The first seed (seeds are ``first_seed .. first_seed + seeds - 1``).
        time_budget: Planning time budget per trial [s]; wall-clock or CPU time by ``budget_kind``,
            unused with an iteration budget.
        executions: Executions per found plan.
        jobs: Trials run at once (``local``), or the workers of the local Dask cluster (``dask``
            without ``address``).
        particles: Start belief particles (None: the scenario's).
        proprioception: Signatures also carry the travelled distance (beyond the paper).
        contingent: Contingent branches allowed (beyond the paper).
        max_replans: Replans per execution on an event that matches no branch (0: no replanning).
        replan_time_budget: Planning time of one replan [s, wall clock]; not applied within an
            iteration budget.
        replan_iterations: Planning iterations of one replan at most (None: no limit); needed
            with replanning within an iteration budget, so that replans too are load-independent.
        physics: The physics settings the plans are executed in
            (:func:`~rcerrt_ros.sim.physics.parse_physics` texts); each is a trial of its own (the
            same seed plans the same way).
        log_level: Logging level inside the trial processes.
        budget_kind: What the planning budget counts: ``wall``, ``cpu`` or ``iterations``.
        iterations: The iteration budget per trial (with ``budget_kind`` iterations only).
        engine: Where trials run (:data:`ENGINES`).
        address: With ``engine`` dask, the scheduler to join (None: start a local cluster).
        motion_noise: Relative motion noise std per axis (x, y, theta), CERRT's model, planned
            and executed with in place of the scenario's (None: the scenario's).
    """

    scenario: str = 'grasp'
    planners: tuple[str, ...] = ('cerrt', 'rcerrt')
    deltas: tuple[float, ...] = PAPER_DELTAS
    seeds: int = 10
    first_seed: int = 0
    time_budget: float = 60.0
    executions: int = 50
    jobs: int = 1
    particles: int | None = None
    proprioception: bool = False
    contingent: bool = False
    max_replans: int = 0
    replan_time_budget: float = 20.0
    replan_iterations: int | None = None
    physics: tuple[str, ...] = (DEFAULT_PHYSICS,)
    log_level: int = logging.ERROR
    budget_kind: str = 'wall'
    iterations: int | None = None
    engine: str = 'local'
    address: str | None = None
    motion_noise: tuple[float, float, float] | None = None


def _check_budget_and_engine(config: BenchmarkConfig) -> None:
    """
    Validate the budget kind with its value, and the engine with its address.

    Raises:
        ProblemError: naming the offending option.
    """
    if config.budget_kind not in BUDGET_KINDS:
        raise ProblemError('--budget-kind', f'must be one of {", ".join(BUDGET_KINDS)}, got '
                           f'{config.budget_kind!r}')
    if config.budget_kind == 'iterations':
        if config.iterations is None or config.iterations < 1:
            raise ProblemError('--iterations', 'an iteration budget needs a count >= 1')
        if config.max_replans and config.replan_iterations is None:
            raise ProblemError('--replan-iterations', 'replans within an iteration budget need '
                               'one of their own (or use --budget-kind wall with --replan)')
    elif config.iterations is not None:
        raise ProblemError('--iterations', 'only with --budget-kind iterations')
    elif config.budget_kind == 'cpu' and config.max_replans:
        raise ProblemError('--replan', 'replans plan within wall-clock time (--replan-budget); '
                           'use --budget-kind wall or iterations with --replan')
    if config.replan_iterations is not None:
        if not config.max_replans:
            raise ProblemError('--replan-iterations', 'only with --replan')
        if config.replan_iterations < 1:
            raise ProblemError('--replan-iterations', 'must be >= 1')
    if config.engine not in ENGINES:
        raise ProblemError('--engine',
                           f'must be one of {", ".join(ENGINES)}, got {config.engine!r}')
    if config.address is not None and config.engine != 'dask':
        raise ProblemError('--address', 'only with --engine dask')


def check_config(config: BenchmarkConfig) -> None:
    """
    Validate the options that do not need the scenario.

    Raises:
        ProblemError: naming the offending option.
    """
    if not config.planners:
        raise ProblemError('--planners', 'no planner given')
    for name in config.planners:
        if name not in PLANNERS:
            raise ProblemError('--planners',
                               f'unknown planner {name!r} (known: {", ".join(PLANNERS)})',
                               'UNKNOWN_PLANNER')
    if len(set(config.planners)) != len(config.planners):
        raise ProblemError('--planners', f'a planner is listed twice: {",".join(config.planners)}')
    if not config.deltas:
        raise ProblemError('--deltas', 'no delta given')
    for delta in config.deltas:
        if not math.isfinite(delta) or delta < 0.0:
            raise ProblemError('--deltas', f'must be finite numbers >= 0, got {delta}')
    if len(set(config.deltas)) != len(config.deltas):
        raise ProblemError('--deltas', 'a delta is listed twice')
    checks = (('--seeds', config.seeds >= 1, 'must be >= 1'),
              ('--first-seed', config.first_seed >= 0, 'must be >= 0'),
              ('--time-budget', math.isfinite(config.time_budget) and config.time_budget > 0.0,
               'must be > 0'), ('--executions', config.executions >= 0, 'must be >= 0'),
              ('--jobs', config.jobs >= 1, 'must be >= 1'),
              ('--particles', config.particles is None or 1 <= config.particles <= 2000,
               'must be in 1..2000'),
              ('--max-replans', config.max_replans >= 0, 'must be >= 0'),
              ('--replan-budget',
               math.isfinite(config.replan_time_budget) and config.replan_time_budget > 0.0,
               'must be > 0'))
    for option, valid, reason in checks:
        if not valid:
            raise ProblemError(option, reason)
    _check_motion_noise(config.motion_noise)
    _check_budget_and_engine(config)
    if not config.physics:
        raise ProblemError('--physics', 'no physics given')
    specs = [parse_physics(text, '--physics').spec for text in config.physics]
    if len(set(specs)) != len(specs):
        raise ProblemError('--physics', f'a setting is listed twice: {"; ".join(specs)}')


def _check_motion_noise(std: tuple[float, ...] | None) -> None:
    """
    Validate a motion noise override: three relative stds in [0, 1).

    Raises:
        ProblemError: naming ``--motion-noise``.
    """
    if std is None:
        return
    if len(std) != 3:
        raise ProblemError('--motion-noise', f'needs 3 stds (x, y, theta), got {len(std)}')
    for value in std:
        if not (math.isfinite(value) and 0.0 <= value < 1.0):
            raise ProblemError('--motion-noise', f'every std must be in [0, 1), got {value}')


def trial_specs(config: BenchmarkConfig) -> list[TrialSpec]:
    """
    Return every trial of the grid, seed by seed.

    The options, the scenario and each start belief are checked first.

    Raises:
        ProblemError: for a bad option or a start belief that cannot be sampled at some delta.
        rcerrt_ros.exceptions.ScenarioError: for a missing or invalid scenario.
    """
    check_config(config)
    path = resolve_scenario_path(config.scenario).resolve()
    base = load_scenario(path)
    particles = config.particles if config.particles is not None else base.start.particles
    iterations = config.budget_kind == 'iterations'
    time_budget = None if iterations else float(config.time_budget)
    for delta in config.deltas:
        scenario = trial_scenario(base, delta, particles, config.first_seed, time_budget,
                                  config.proprioception, config.contingent, config.motion_noise)
        try:
            Problem(scenario, seed=config.first_seed).check()
        except ProblemError as error:
            raise ProblemError(f'--deltas {delta:g}: {error.field}', str(error).split(': ', 1)[-1],
                               error.code) from None
    return [TrialSpec(scenario_path=str(path), scenario_name=base.name, planner=planner,
                      delta=float(delta), seed=seed, time_budget=time_budget,
                      executions=config.executions,
                      particles=particles, proprioception=config.proprioception,
                      contingent=config.contingent, max_replans=config.max_replans,
                      replan_time_budget=float(config.replan_time_budget),
                      replan_iterations=config.replan_iterations,
                      physics=parse_physics(physics).spec, log_level=config.log_level,
                      budget_kind=config.budget_kind,
                      iteration_budget=config.iterations if iterations else None,
                      motion_noise=config.motion_noise)
            for seed in range(config.first_seed, config.first_seed + config.seeds)
            for delta in config.deltas for planner in config.planners
            for physics in config.physics]


@dataclass
class _Running:
    spec: TrialSpec
    process: multiprocessing.process.BaseProcess
    reader: Connection
    started: float


def run_trials(specs: Sequence[TrialSpec], jobs: int,
               on_row: Callable[[TrialSpec, dict[str, Any]], None],
               on_start: Callable[[TrialSpec], None] | None = None,
               tick: Callable[[], None] | None = None,
               tick_interval: float = 1.0) -> None:
    """
    Run trials in fresh ``spawn`` processes, at most ``jobs`` at a time.

    Args:
        specs: The trials, in order of start.
        jobs: Processes at once.
        on_row: Called in the parent with each finished trial and its row, in order of finishing.
        on_start: Called when a trial's process has started.
        tick: Called about every ``tick_interval`` seconds while trials run (progress redraw).
        tick_interval: Seconds between ticks.

    On any exception in the parent (e.g. KeyboardInterrupt) the running trial processes are
    terminated and the exception propagates.
    """
    context = multiprocessing.get_context('spawn')
    pending = list(reversed(specs))
    running: list[_Running] = []
    try:
        while pending or running:
            while pending and len(running) < jobs:
                spec = pending.pop()
                reader, writer = context.Pipe(duplex=False)
                process = context.Process(target=trial_process, args=(spec, writer),
                                          name=spec.label, daemon=True)
                process.start()
                writer.close()
                running.append(_Running(spec, process, reader, time.monotonic()))
                if on_start is not None:
                    on_start(spec)
            handles = [item.reader for item in running] + [item.process.sentinel
                                                           for item in running]
            ready = set(wait(handles, timeout=tick_interval))
            for item in list(running):
                if item.reader not in ready and item.process.sentinel not in ready:
                    continue
                row = _receive(item)
                running.remove(item)
                on_row(item.spec, row)
            if tick is not None:
                tick()
    except BaseException:
        for item in running:
            _stop(item.process)
        raise


def _receive(item: _Running) -> dict[str, Any]:
    """Return the row a finished trial sent, or an ``error`` row when its process sent none."""
    row = None
    try:
        if item.reader.poll(EXIT_GRACE if item.process.is_alive() else 0.0):
            row = item.reader.recv()
    except (EOFError, OSError):
        row = None
    finally:
        item.reader.close()
    item.process.join(EXIT_GRACE)
    if item.process.is_alive():
        _stop(item.process)
    if row is None:
        message = f'trial process exited with code {item.process.exitcode} without a result'
        _LOG.error('%s: %s', item.spec.label, message)
        row = error_row(item.spec, message, time.monotonic() - item.started)
    return row


def _stop(process: multiprocessing.process.BaseProcess) -> None:
    process.terminate()
    process.join(5.0)
    if process.is_alive():
        process.kill()
        process.join()


def describe_row(spec: TrialSpec, row: dict[str, Any]) -> str:
    """One line on how a trial ended, for the progress output."""
    if row['status'] == 'error':
        return f'{spec.label}: ERROR {row.get("error", "")}'
    text = (
        f'{spec.label}: {row["status"]} in {row["planning_time_s"]:.1f} s ({row["iterations"]} '
        'iterations)')
    if row['solved'] and row['executions']:
        text += f', {row["execution_successes"]}/{row["executions"]} executions succeeded'
        if row.get('max_replans'):
            text += (f' ({row["execution_successes_without_replan"]} without replanning, '
                     f'{row["replans"]} replans)')
        text += f', agreement {row["primitives_agreeing"]}/{row["primitives_checked"]}'
    return text


@dataclass
class BenchmarkRun:
    """
    What :func:`run_benchmark` did.

    Attributes:
        specs: Every trial of the grid.
        skipped: Trials skipped because the CSV already had them (``resume``).
        new_rows: Rows of the trials run now, in order of finishing.
        rows: The grid's rows in the CSV after the run (resumed and new; the latest per trial).
        wall_time: Seconds the run took.
    """

    specs: list[TrialSpec]
    skipped: int
    new_rows: list[dict[str, Any]] = field(default_factory=list)
    rows: list[dict[str, Any]] = field(default_factory=list)
    wall_time: float = 0.0


def run_benchmark(config: BenchmarkConfig, out: str | Path, resume: bool = False,
                  overwrite: bool = False,
                  progress_stream: TextIO | None = None, interactive: bool | None = None,
                  on_trial: Callable[[TrialSpec, dict[str, Any]], None]
                  | None = None) -> BenchmarkRun:
    """
    Run the grid, appending a row per finished trial to ``out``.

    Args:
        config: The grid.
        out: The results CSV.
        resume: Keep ``out`` and skip its finished trials (same key; see
            :mod:`rcerrt_ros.evaluation.results`).
        overwrite: Start ``out`` afresh when it exists.
        progress_stream: Where the progress bar goes (stderr by default).
        interactive: Redraw the bar in place (None: when the stream is a terminal).
        on_trial: Called with each trial and its row once the row is written.

    Returns:
        The :class:`BenchmarkRun`.

    Raises:
        BenchmarkError: when ``out`` exists and neither ``resume`` nor ``overwrite`` is set, or it
            cannot be read or written.
        ProblemError: for a bad option (see :func:`trial_specs`).
        rcerrt_ros.exceptions.ScenarioError: for a bad scenario.
    """
    started = time.monotonic()
    specs = trial_specs(config)
    out = Path(out)
    existing: list[dict[str, Any]] = []
    rewrite = False
    if out.exists() and out.stat().st_size > 0:
        if resume:
            content = read_results(out, strict=True)
            existing = content.rows
            rewrite = bool(content.malformed) or not content.ends_with_newline
        elif overwrite:
            rewrite = True
        else:
            raise BenchmarkError(
                f'{out} exists: pass --resume to continue it or --overwrite to start afresh')
    done = finished_keys(existing)
    todo = [spec for spec in specs if trial_key(spec.key_fields()) not in done]
    run = BenchmarkRun(specs=specs, skipped=len(specs) - len(todo))
    _LOG.info('%d trials, %d already in %s, %d to run', len(specs), run.skipped, out, len(todo))
    progress = ProgressBar(len(todo), progress_stream, interactive)
    with ResultsWriter(out, existing, rewrite) as writer:

        def finished(spec: TrialSpec, row: dict[str, Any]) -> None:
            writer.write(row)
            run.new_rows.append(row)
            progress.finish_trial(describe_row(spec, row))
            if on_trial is not None:
                on_trial(spec, row)

        try:
            if todo and config.engine == 'dask':
                from rcerrt_ros.evaluation.engine import run_trials_dask

                run_trials_dask(todo, config.jobs, finished, address=config.address,
                                tick=progress.set_running)
            elif todo:
                run_trials(todo, config.jobs, finished, on_start=lambda _: progress.start_trial(),
                           tick=progress.refresh)
        finally:
            progress.close()
    keys = {trial_key(spec.key_fields()) for spec in specs}
    run.rows = [row for row in latest_rows(existing + run.new_rows) if trial_key(row) in keys]
    run.wall_time = time.monotonic() - started
    return run
