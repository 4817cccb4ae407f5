"""
``python -m rcerrt_ros bench``.

CERRT versus Reactive CERRT over deltas and seeds, with executions in pymunk.

Usage::

    python -m rcerrt_ros bench [--scenario grasp] [--planners cerrt,rcerrt] [--deltas 0.01,0.7,1.5]
        [--seeds 10] [--time-budget 60] [--executions 50] [--jobs 2] [--out results.csv] [--resume]
        [--replan [--max-replans 2] [--replan-budget 20] [--replan-iterations N]]
        [--budget-kind wall|cpu [--time-budget 60] | --budget-kind iterations --iterations 3000]
        [--engine local|dask [--address tcp://HOST:8786]]
    python -m rcerrt_ros bench --plot [--out results.csv] [--plot-dir DIR]
    python -m rcerrt_ros bench ... --record run.mcap

Every trial plans once (planner, delta, seed, time budget) and executes a found plan K times in
pymunk from true starts drawn from the start belief; one CSV row per trial is written as it
finishes (columns: :data:`rcerrt_ros.evaluation.results.COLUMNS`), a progress bar with an ETA goes
to stderr, and a summary table per planner and delta to stdout at the end. ``--plot`` draws the
figures from an existing CSV instead of running trials (into ``--plot-dir``, by default the CSV's
folder). With ``--replan`` every execution replans (up to ``--max-replans`` times) on a contact
event that matches no branch; its rows carry both the execution success with replanning and the
success the same executions have without it. The harness itself lives in
:mod:`rcerrt_ros.evaluation`. The planning budget is ``--time-budget`` seconds of wall-clock time
by default (as in the paper); ``--budget-kind cpu`` counts the trial process's CPU time instead
(independent of the load of other processes), and ``--budget-kind iterations --iterations N``
stops after N iterations, repairs included, so that a seed gives the same plan on any machine and
under any load; its replans then need ``--replan-iterations`` and have no time limit, so that
the whole trial is the same under any load. ``--engine dask`` runs every trial as one task of a
Dask cluster: a local one of ``--jobs`` worker processes, or the scheduler at ``--address`` (see
:mod:`rcerrt_ros.evaluation.engine`). ``--record FILE`` writes the grid's first execution (first
planner, delta and seed, execution 0: the same plan and true start, planned and executed again in
this process) as MCAP with the topics the nodes publish (:mod:`rcerrt_ros.recording.from_trace`,
``docs/recording.md``).

Exit codes: 0 the harness ran (whether or not trials found plans), 2 bad input (an option, the
scenario, an existing ``--out`` without ``--resume`` or ``--overwrite``, an unreadable CSV),
130 interrupted (the rows written so far stay; ``--resume`` continues).
"""

from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path
import sys
from typing import Callable

from rcerrt_ros.cli.arguments import int_at_least, parse_number, positive_float
from rcerrt_ros.evaluation.harness import BenchmarkConfig, ENGINES, PAPER_DELTAS, run_benchmark
from rcerrt_ros.evaluation.results import BUDGET_KINDS, budget_label, latest_rows, read_results
from rcerrt_ros.evaluation.statistics import format_summary, summarize
from rcerrt_ros.evaluation.trial import motion_noise_text, replan_time_limit
from rcerrt_ros.exceptions import ProblemError, RcerrtError
from rcerrt_ros.planning.planner import PLANNERS
from rcerrt_ros.planning.problem import Termination
from rcerrt_ros.sim.physics import DEFAULT_PHYSICS, PRESETS

EXIT_OK, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 2, 130
#: Default results file (relative to the working directory).
DEFAULT_OUT = Path('benchmarks') / 'results' / 'results.csv'


def planner_list(text: str) -> tuple[str, ...]:
    """Parse comma-separated planner names, each known, none twice (an argparse type)."""
    names = tuple(name.strip() for name in text.split(',') if name.strip())
    if not names:
        raise argparse.ArgumentTypeError('no planner given')
    unknown = [name for name in names if name not in PLANNERS]
    if unknown:
        raise argparse.ArgumentTypeError(
            f'unknown planner {unknown[0]!r} (known: {", ".join(PLANNERS)})')
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f'a planner is listed twice in {text!r}')
    return names


def delta_list(text: str) -> tuple[float, ...]:
    """Parse comma-separated orientation stds, finite, >= 0, none twice (an argparse type)."""
    values = []
    for item in (part.strip() for part in text.split(',')):
        if not item:
            continue
        value = parse_number(item)
        if not math.isfinite(value) or value < 0.0:
            raise argparse.ArgumentTypeError(f'deltas must be finite and >= 0, got {item}')
        values.append(value)
    if not values:
        raise argparse.ArgumentTypeError('no delta given')
    if len(set(values)) != len(values):
        raise argparse.ArgumentTypeError(f'a delta is listed twice in {text!r}')
    return tuple(values)


def motion_noise_stds(text: str) -> tuple[float, float, float]:
    """
    Parse a relative motion noise std for every axis, or three (x, y, theta) (an argparse type).

    Their range is checked with the grid (:func:`~rcerrt_ros.evaluation.harness.check_config`).
    """
    values = tuple(parse_number(part.strip()) for part in text.split(','))
    if len(values) == 1:
        values = values * 3
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f'give one std or three (x,y,theta), got {text!r}')
    return values


def configure_bench_parser(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``bench``, in groups: the grid, the budget, execution, where, output."""
    defaults = BenchmarkConfig()
    for add in (_add_grid_arguments, _add_budget_arguments, _add_execution_arguments,
                _add_engine_arguments, _add_output_arguments):
        add(parser, defaults)


def _add_grid_arguments(parser: argparse.ArgumentParser,
                        defaults: BenchmarkConfig) -> None:
    """Add the arguments of the scenario, planners, deltas, seeds and what the planner may use."""
    group = parser.add_argument_group('the grid')
    group.add_argument('--scenario', default=defaults.scenario,
                       help='scenario YAML file or shipped name (default: %(default)s)')
    group.add_argument('--planners', type=planner_list, default=defaults.planners, metavar='LIST',
                       help='comma-separated planners (default: cerrt,rcerrt)')
    group.add_argument('--deltas', type=delta_list, default=defaults.deltas, metavar='LIST',
                       help='comma-separated orientation stds of the start belief [rad] '
                            '(default: '
                            + ','.join(f'{d:g}' for d in PAPER_DELTAS) + ')')
    group.add_argument('--seeds', type=int_at_least(1), default=defaults.seeds, metavar='N',
                       help='seeds per planner and delta (default: %(default)s)')
    group.add_argument('--first-seed', type=int_at_least(0), default=defaults.first_seed,
                       metavar='S',
                       help='first seed; seeds are S..S+N-1 (default: %(default)s)')
    group.add_argument('--particles', type=int_at_least(1), default=None,
                       help="start belief particles (default: the scenario's)")
    group.add_argument('--proprioception', action='store_true',
                       help='signatures also carry the travelled distance (beyond the paper; '
                            'recorded per row)')
    group.add_argument('--contingent', action='store_true',
                       help='allow contingent branches (beyond the paper; recorded per row)')
    group.add_argument('--motion-noise', type=motion_noise_stds, default=None,
                       metavar='STD|SX,SY,STHETA',
                       help="relative motion noise std per axis (CERRT's model), planned and "
                            "executed with in place of the scenario's, e.g. 0.03 (recorded per "
                            "row; default: the scenario's)")


def _add_budget_arguments(parser: argparse.ArgumentParser,
                          defaults: BenchmarkConfig) -> None:
    """Add the arguments of what a trial may spend on planning."""
    group = parser.add_argument_group('planning budget')
    group.add_argument('--time-budget', type=positive_float, default=None, metavar='SECONDS',
                       help='planning time budget per trial [s of wall-clock or CPU time, by '
                            f'--budget-kind] (default: {defaults.time_budget:g})')
    group.add_argument('--budget-kind', choices=BUDGET_KINDS, default=defaults.budget_kind,
                       help="what the planning budget counts: wall-clock time, the trial's CPU "
                            'time, or iterations (--iterations; the same plan on any machine) '
                            '(default: %(default)s)')
    group.add_argument('--iterations', type=int_at_least(1), default=None, metavar='N',
                       help='with --budget-kind iterations: planning iterations per trial, '
                            'repairs included')


def _add_execution_arguments(parser: argparse.ArgumentParser,
                             defaults: BenchmarkConfig) -> None:
    """Add the arguments of executions of the plans found and their replans."""
    group = parser.add_argument_group('execution')
    group.add_argument('--executions', type=int_at_least(0), default=defaults.executions,
                       metavar='K',
                       help='pymunk executions of every plan found (default: %(default)s)')
    group.add_argument('--replan', action='store_true',
                       help='executions replan on a contact event that matches no branch '
                            '(recorded per row, with the success the same executions have '
                            'without replanning)')
    group.add_argument('--max-replans', type=int_at_least(1), default=2, metavar='N',
                       help='with --replan: replans per execution (default: %(default)s)')
    group.add_argument('--replan-budget', type=positive_float,
                       default=defaults.replan_time_budget, metavar='SECONDS',
                       help='with --replan: planning time of one replan [s] (default: '
                            '%(default)s; not with --budget-kind iterations)')
    group.add_argument('--replan-iterations', type=int_at_least(1), default=None, metavar='N',
                       help='with --replan: planning iterations of one replan at most (needed '
                            'with --budget-kind iterations: the replans are then the same under '
                            'any load)')
    group.add_argument('--physics', action='append', default=None, metavar='NAME|key=value,...',
                       help='physics the plans are executed in: a preset (' + ', '.join(
                           PRESETS) + ') with optional overrides, e.g. rough,friction=0.4; '
                                      f'repeat for several (default: {DEFAULT_PHYSICS})')


def _add_engine_arguments(parser: argparse.ArgumentParser,
                          defaults: BenchmarkConfig) -> None:
    """Add the arguments of processes or a Dask cluster."""
    group = parser.add_argument_group('where trials run')
    group.add_argument('--jobs', type=int_at_least(1), default=defaults.jobs, metavar='J',
                       help='trials run in parallel processes; with --engine dask the workers of '
                            'the local cluster (default: %(default)s)')
    group.add_argument('--engine', choices=ENGINES, default=defaults.engine,
                       help='where trials run: local processes, or one Dask task each '
                            '(default: %(default)s)')
    group.add_argument('--address', default=None, metavar='tcp://HOST:PORT',
                       help='with --engine dask: join this scheduler instead of starting a local '
                            'cluster')


def _add_output_arguments(parser: argparse.ArgumentParser,
                          defaults: BenchmarkConfig) -> None:
    """Add the arguments of the CSV, figures and a recording."""
    group = parser.add_argument_group('output')
    group.add_argument('--out', type=Path, default=DEFAULT_OUT,
                       help='results CSV (default: %(default)s)')
    mode = group.add_mutually_exclusive_group()
    mode.add_argument('--resume', action='store_true',
                      help='keep --out and skip the trials it already has')
    mode.add_argument('--overwrite', action='store_true', help='start --out afresh when it exists')
    mode.add_argument('--plot', action='store_true',
                      help='only draw the figures (and the summary) from --out')
    group.add_argument('--plot-dir', type=Path, default=None,
                       help='folder of the figures (default: the folder of --out)')
    group.add_argument('--record', type=Path, default=None, metavar='FILE',
                       help='write the first execution of the grid as MCAP (Foxglove, ros2 bag)')
    group.add_argument('-v', '--verbose', action='count', default=0,
                       help='log more inside the trials (-v warnings, e.g. failed executions; '
                            '-vv info)')


def _config(args: argparse.Namespace) -> BenchmarkConfig:
    """
    Build the grid of the options.

    Raises:
        ProblemError: for ``--time-budget`` with an iteration budget.
    """
    levels = {0: logging.ERROR, 1: logging.WARNING}
    time_budget = args.time_budget
    if args.budget_kind == 'iterations' and time_budget is not None:
        raise ProblemError('--time-budget',
                           'not with --budget-kind iterations (give --iterations)')
    if time_budget is None:
        time_budget = BenchmarkConfig.time_budget
    return BenchmarkConfig(scenario=args.scenario, planners=tuple(args.planners),
                           deltas=tuple(args.deltas), seeds=args.seeds, first_seed=args.first_seed,
                           time_budget=time_budget,
                           executions=args.executions, jobs=args.jobs, particles=args.particles,
                           proprioception=args.proprioception, contingent=args.contingent,
                           max_replans=args.max_replans if args.replan else 0,
                           replan_time_budget=args.replan_budget,
                           replan_iterations=args.replan_iterations if args.replan else None,
                           physics=tuple(args.physics or (DEFAULT_PHYSICS,)),
                           log_level=levels.get(args.verbose, logging.INFO),
                           budget_kind=args.budget_kind, iterations=args.iterations,
                           engine=args.engine, address=args.address,
                           motion_noise=args.motion_noise)


def _plot(args: argparse.Namespace) -> int:
    from rcerrt_ros.evaluation.plots import plot_results

    rows = latest_rows(read_results(args.out).rows)
    print(format_summary(summarize(rows)))
    for path in plot_results(rows,
                             args.plot_dir if args.plot_dir is not None else args.out.parent):
        print(f'figure written to {path}')
    return EXIT_OK


def _budget_text(config: BenchmarkConfig) -> str:
    """Describe the planning budget of the grid, e.g. ``60 s`` or ``3000 iterations``."""
    if config.budget_kind == 'iterations':
        return budget_label('iterations', float(config.iterations or 0))
    return budget_label(config.budget_kind, config.time_budget)


def _replan_budget(config: BenchmarkConfig) -> Termination:
    """Return one replan's budget (no time limit within an iteration budget)."""
    limit = replan_time_limit(config.budget_kind, config.replan_time_budget)
    return Termination(time_budget=limit, max_iterations=config.replan_iterations)


def _engine_text(config: BenchmarkConfig) -> str:
    """Describe where the trials run, e.g. ``2 job(s)`` or ``dask at tcp://host:8786``."""
    if config.engine == 'local':
        return f'{config.jobs} job(s)'
    if config.address is not None:
        return f'dask at {config.address}'
    return f'dask, local cluster of {config.jobs} worker(s)'


def run_bench(args: argparse.Namespace) -> int:
    """``bench``: run the grid (or ``--plot`` it); print the summary table."""
    if args.plot:
        return _plot(args)
    config = _config(args)
    if args.record is not None:
        try:
            import mcap_ros2  # noqa: F401  (checked before the grid runs, not after it)
        except ModuleNotFoundError as error:
            raise RcerrtError(
                f'--record needs {error.name} (pip install -r requirements.txt)') from None
    seeds = f'{config.first_seed}..{config.first_seed + config.seeds - 1}'
    print(
        f'bench: {",".join(config.planners)} x delta {",".join(f"{d:g}" for d in config.deltas)} '
        f'x seeds {seeds} '
        f'on {config.scenario}; budget {_budget_text(config)}, {config.executions} executions '
        'per plan, '
        f'{_engine_text(config)}, physics {"; ".join(config.physics)}'
        + ''.join((', proprioception' if config.proprioception else '',
                   ', contingent' if config.contingent else '',
                   f', motion noise {motion_noise_text(config.motion_noise)}'
                   if config.motion_noise is not None else '',
                   f', up to {config.max_replans} replans of {_replan_budget(config).describe()}'
                   if config.max_replans else '')), flush=True)
    try:
        run = run_benchmark(config, args.out, resume=args.resume, overwrite=args.overwrite)
    except KeyboardInterrupt:
        print(f'\ninterrupted: finished trials are in {args.out}; continue with --resume',
              file=sys.stderr)
        return EXIT_INTERRUPTED
    errors = sum(1 for row in run.new_rows if row['status'] == 'error')
    print(f'{len(run.specs)} trials: {run.skipped} already in {args.out}, {len(run.new_rows)} run '
          f'in {run.wall_time / 60:.1f} '
          'min' + (f', {errors} crashed (see the error column)' if errors else ''))
    if run.rows:
        print(format_summary(summarize(run.rows)))
    print(f'results: {args.out}')
    if args.record is not None:
        _record_first_execution(config, args.record)
    return EXIT_OK


def _record_first_execution(config: BenchmarkConfig, path: Path) -> None:
    """Plan and execute the grid's first trial's execution 0 again, and record it as MCAP."""
    from rcerrt_ros.evaluation.harness import trial_specs
    from rcerrt_ros.recording.from_trace import record_trace

    spec = trial_specs(config)[0]
    scenario = spec.make_scenario()
    planner = spec.make_planner(scenario)
    if not planner.solve(spec.termination()):
        print(f'record: {spec.label} found no plan; nothing recorded')
        return
    plan = planner.plan()
    [result] = spec.run_executions(plan, scenario, count=1)
    counts = record_trace(result.trace, plan, scenario, path)
    print(f'record: {spec.label}, execution 0 ({"success" if result.success else "failure"}): '
          f'{sum(counts.values())} messages on {len(counts)} topics in {path}')


#: name -> (help, configure parser, run)
SUBCOMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None],
                             Callable[[argparse.Namespace], int]]] = {
    'bench': ('CERRT vs R-CERRT over deltas and seeds: planning success, pymunk execution '
              'success, model agreement (CSV, summary, --plot figures)',
              configure_bench_parser, run_bench),
}
