"""
Budgets that do not depend on the machine (``bench --budget-kind``).

The grids are tiny: delta 0.01 (a plan in a few iterations) or 0.7 (the iteration budget ends
the search), 20 particles, one execution per plan, an iteration budget of 40. Rows are compared
without their timing columns (:data:`~rcerrt_ros.evaluation.results.TIMING_COLUMNS`). The busy
loops a test starts are ended by it.
"""

from __future__ import annotations

from dataclasses import FrozenInstanceError, replace
import io
import math
import os
from pathlib import Path
import subprocess
import sys
import threading
import time
from typing import Any

import pytest

from rcerrt_ros.evaluation.harness import BenchmarkConfig, run_benchmark, trial_specs
from rcerrt_ros.evaluation.results import read_results, TIMING_COLUMNS, trial_key
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.planning.problem import cancelled, iterations, PlannerStatus, Termination, timed

#: Six trials whose planning ends by iterations: three seeds of both planners at delta 0.01.
GRID = BenchmarkConfig(planners=('cerrt', 'rcerrt'), deltas=(0.01,), seeds=3, executions=1,
                       particles=20, jobs=2, budget_kind='iterations', iterations=40)


def comparable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Return the rows sorted by trial, without the columns that measure time."""
    return sorted(({k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in rows),
                  key=lambda row: repr(trial_key(row)))


def quiet(config: BenchmarkConfig, out: Path, **options: Any) -> Any:
    """run_benchmark with the progress bar into a string."""
    return run_benchmark(config, out, progress_stream=io.StringIO(), **options)


@pytest.fixture(scope='module')
def local_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Run GRID on the local engine; its CSV."""
    out = tmp_path_factory.mktemp('local') / 'results.csv'
    quiet(GRID, out)
    return out


def test_a_cpu_budget_does_not_count_time_spent_waiting() -> None:
    wall, cpu = timed(0.05).start(), timed(0.05, clock='cpu').start()
    time.sleep(0.2)
    assert wall.reached(0) is PlannerStatus.TIMEOUT
    assert cpu.reached(0) is None and cpu.elapsed >= 0.2 > cpu.budget_elapsed


def test_a_termination_describes_its_budgets() -> None:
    assert Termination(time_budget=20.0).describe() == '20 s'
    assert Termination(time_budget=0.5, clock='cpu').describe() == '0.5 s CPU'
    assert Termination(max_iterations=300).describe() == '300 iterations'
    assert Termination(time_budget=20.0, max_iterations=300).describe() == '20 s or 300 iterations'
    assert Termination().describe() == 'no limit'


def test_a_running_termination_says_whether_its_budget_leaves_room() -> None:
    counted = iterations(100).start()
    assert counted.leaves_room(60, 40, 1e9) and not counted.leaves_room(61, 40, 0.0)
    clocked = timed(3600.0).start()
    assert clocked.leaves_room(10 ** 9, 10 ** 9, 3000.0)
    assert not clocked.leaves_room(0, 0, 3600.0)
    assert Termination().start().leaves_room(10 ** 9, 10 ** 9, 1e9)


def test_terminations_compose_to_stop_at_the_first_of_their_limits() -> None:
    flag = threading.Event()
    both = timed(20.0) | iterations(300) | timed(30.0) | cancelled(flag)
    assert (both.time_budget, both.max_iterations, both.cancel) == (20.0, 300, flag)
    assert both.describe() == '20 s or 300 iterations' and not both.cancelled
    other = threading.Event()
    either = both | cancelled(other)
    other.set()
    assert either.cancelled and not both.cancelled
    assert either.start().reached(0) is PlannerStatus.CANCELED
    assert (iterations(5) | timed(1.0, clock='cpu')).clock == 'cpu'
    with pytest.raises(ProblemError, match='clock'):
        timed(1.0) | timed(2.0, clock='cpu')
    with pytest.raises(FrozenInstanceError):
        both.time_budget = 1.0


def test_rows_record_the_budget_kind(local_csv: Path) -> None:
    rows = read_results(local_csv, strict=True).rows
    assert len(rows) == 6
    for row in rows:
        assert row['budget_kind'] == 'iterations' and row['iteration_budget'] == 40
        assert math.isnan(row['time_budget_s'])  # an empty cell: no time budget
        assert 1 <= row['iterations'] <= 40 and row['status'] != 'error'


def test_rows_without_a_budget_kind_read_as_wall_clock_budgets() -> None:
    row = {'scenario': 'grasp', 'planner': 'rcerrt', 'delta': 0.7, 'seed': 1,
           'time_budget_s': 60.0, 'particles': 30, 'proprioception': False, 'contingent': False}
    assert trial_key(row) == trial_key({**row, 'budget_kind': 'wall', 'iteration_budget': 0})
    assert trial_key(row) != trial_key({**row, 'budget_kind': 'cpu'})
    iterations = {**row, 'time_budget_s': float('nan'), 'budget_kind': 'iterations',
                  'iteration_budget': 60}
    assert trial_key(iterations) != trial_key(row)
    assert trial_key(iterations) == trial_key(dict(iterations, time_budget_s=float('nan')))


def test_an_iteration_budget_gives_the_same_rows_on_a_loaded_machine(tmp_path: Path) -> None:
    """
    Run a trial that its budget ends, alone and beside a busy loop on every core.

    Only the timing columns may differ.
    """
    config = replace(GRID, planners=('rcerrt',), deltas=(0.7,), seeds=1, first_seed=1)
    quiet(config, tmp_path / 'alone.csv')
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
            for _ in range(os.cpu_count() or 1)]
    try:
        quiet(config, tmp_path / 'loaded.csv')
    finally:
        for process in busy:
            process.kill()
            process.wait()
    alone = read_results(tmp_path / 'alone.csv').rows
    loaded = read_results(tmp_path / 'loaded.csv').rows
    assert [(row['status'], row['iterations']) for row in alone] == [('timeout', 40)]
    assert comparable(loaded) == comparable(alone)


@pytest.mark.parametrize('changes, option', [
    ({'budget_kind': 'iterations', 'iterations': None}, '--iterations'),
    ({'iterations': 10}, '--iterations'),
    ({'budget_kind': 'minutes'}, '--budget-kind'),
    ({'budget_kind': 'iterations', 'iterations': 10, 'max_replans': 2}, '--replan-iterations'),
    ({'budget_kind': 'cpu', 'max_replans': 2}, '--replan'),
    ({'replan_iterations': 50}, '--replan-iterations'),
    ({'max_replans': 2, 'replan_iterations': 0}, '--replan-iterations'),
])
def test_bad_budget_options_name_the_option(changes: dict[str, Any], option: str) -> None:
    with pytest.raises(ProblemError, match=option):
        trial_specs(replace(BenchmarkConfig(), **changes))


def test_replanning_rows_within_an_iteration_budget_record_the_replans_budget(
        tmp_path: Path) -> None:
    out = tmp_path / 'replan.csv'
    quiet(replace(GRID, planners=('rcerrt',), seeds=1, jobs=1, max_replans=2,
                  replan_iterations=50), out)
    [row] = read_results(out, strict=True).rows
    assert row['replan'] and row['max_replans'] == 2 and row['replan_iteration_budget'] == 50
    assert math.isnan(row['replan_time_budget_s'])  # an empty cell: replans have no time limit
    wall = tmp_path / 'wall.csv'
    quiet(replace(GRID, planners=('rcerrt',), seeds=1, jobs=1, budget_kind='wall',
                  iterations=None, time_budget=5.0, max_replans=2), wall)
    [row] = read_results(wall, strict=True).rows
    # an empty int cell reads as 0: no iteration limit
    assert row['replan_time_budget_s'] == 20.0 and row['replan_iteration_budget'] == 0


def test_a_trial_run_again_gives_the_rows_executions_in_its_physics(local_csv: Path) -> None:
    # What bench --record and benchmarks/replay_trial.py rely on: a trial's spec plans and
    # executes again as the harness did, in the row's physics.
    spec = replace(trial_specs(replace(GRID, planners=('rcerrt',), seeds=1))[0],
                   physics='model')
    scenario = spec.make_scenario()
    planner = spec.make_planner(scenario)
    assert planner.solve(spec.termination())
    plan = planner.plan()
    [first] = spec.run_executions(plan, scenario, count=1)
    [again] = spec.run_executions(plan, scenario, count=1)
    assert first.trace.poses == again.trace.poses
    [row] = [row for row in read_results(local_csv).rows
             if row['planner'] == 'rcerrt' and row['seed'] == spec.seed]
    assert row['iterations'] == planner.statistics.iterations
    [realistic] = replace(spec, physics='realistic').run_executions(plan, scenario, count=1)
    assert realistic.trace.true_start == first.trace.true_start
    assert (first.trace.outcome['physics'], realistic.trace.outcome['physics']) == (
        'model', 'realistic')


def test_the_cli_refuses_a_time_budget_with_an_iteration_budget(tmp_path: Path) -> None:
    from rcerrt_ros.cli import main
    out = tmp_path / 'results.csv'
    assert main(['bench', '--budget-kind', 'iterations', '--iterations', '5',
                 '--time-budget', '3', '--out', str(out)]) == 2
    assert not out.exists()


def test_summary_and_figures_keep_iteration_and_time_budgets_apart(
        local_csv: Path, tmp_path: Path) -> None:
    from rcerrt_ros.evaluation.plots import plot_results
    from rcerrt_ros.evaluation.statistics import format_summary, summarize
    rows = read_results(local_csv).rows
    wall = [{**row, 'budget_kind': 'wall', 'iteration_budget': 0, 'time_budget_s': 60.0}
            for row in rows]
    summaries = summarize(rows + wall)
    assert sorted({s.budget for s in summaries}) == ['40 iterations', '60 s']
    assert all(s.trials == 3 for s in summaries)
    table = format_summary(summaries)
    assert '| 40 iterations |' in table and '| 60 s ' in table
    names = sorted(path.name for path in plot_results(rows + wall, tmp_path))
    assert 'planning_time_grasp_40iterations.png' in names
    assert 'planning_time_grasp_60s.png' in names


def test_a_cpu_budget_is_recorded_and_honoured(tmp_path: Path) -> None:
    config = BenchmarkConfig(planners=('rcerrt',), deltas=(0.7,), seeds=1, executions=0,
                             particles=20, budget_kind='cpu', time_budget=0.5)
    quiet(config, tmp_path / 'results.csv')
    [row] = read_results(tmp_path / 'results.csv', strict=True).rows
    assert (row['budget_kind'], row['time_budget_s'], row['iteration_budget']) == ('cpu', 0.5, 0)
    # A search that timed out stopped on the CPU clock. The CPU time is not compared with the
    # wall-clock time: the process's threads (numpy's among them) can use more CPU than wall time.
    assert row['planning_cpu_s'] > 0.0
    if row['status'] == 'timeout':
        assert row['planning_cpu_s'] >= 0.5


def test_plan_stops_after_its_iteration_budget(capsys) -> None:
    from rcerrt_ros.cli import main
    assert main(['plan', '--delta', '0.7', '--seed', '1', '--max-iterations', '30']) == 1
    printed = capsys.readouterr().out
    assert 'status: TIMEOUT' in printed and 'iterations=30,' in printed


def test_a_cancel_composed_twice_is_one_flat_set_of_flags() -> None:
    first, second = threading.Event(), threading.Event()
    both = cancelled(first) | timed(1.0) | cancelled(second) | cancelled(first)
    assert both.cancel.flags == (first, second) and not both.cancelled
    second.set()
    assert both.cancelled
