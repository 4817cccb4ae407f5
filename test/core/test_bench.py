"""
Tests of the benchmark harness (``python -m rcerrt_ros bench``, :mod:`rcerrt_ros.evaluation`).

The harness runs on a tiny grid (both planners, delta 0.01 where planning takes about a
second, two seeds, two executions per plan) once per module; the tests share its CSV. Its 30 s
budget is never used up (planning ends with a validated plan well before), so that a starved
machine passes too. Resume is checked without timing: by counting the trials the harness starts
(its ``on_trial`` hook) and by comparing file contents.
"""

from __future__ import annotations

import csv
from dataclasses import replace
import io
import math
from pathlib import Path

import numpy as np
import pytest
from rcerrt_ros.cli import main
from rcerrt_ros.cli.bench import run_bench
from rcerrt_ros.evaluation import BenchmarkError
from rcerrt_ros.evaluation.harness import BenchmarkConfig, run_benchmark, run_trials, trial_specs
from rcerrt_ros.evaluation.progress import format_duration, ProgressBar
from rcerrt_ros.evaluation.results import (COLUMN_NAMES, COLUMNS, finished_keys, format_row,
                                           latest_rows, read_results, ResultsWriter, series_label,
                                           trial_key)
from rcerrt_ros.evaluation.statistics import (format_summary, mean_or_nan, median_with_failures,
                                              pooled_fraction, success_rate, summarize,
                                              wilson_interval)
from rcerrt_ros.evaluation.trial import execution_streams, trial_scenario, TrialSpec
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path

#: The columns the issue asks for at least.
ISSUE_COLUMNS = ('planner', 'delta', 'seed', 'solved', 'status', 'planning_time_s', 'iterations',
                 'tree_nodes',
                 'splits', 'merges', 'branch_points', 'executions', 'execution_successes',
                 'model_agreement')
TINY = ['--planners', 'cerrt,rcerrt', '--deltas', '0.01', '--seeds', '2', '--time-budget', '30',
        '--executions', '2', '--jobs', '2']
TINY_CONFIG = BenchmarkConfig(planners=('cerrt', 'rcerrt'), deltas=(0.01,), seeds=2,
                              time_budget=30.0, executions=2,
                              jobs=2)
RESULTS_README = Path(__file__).resolve().parents[2] / 'benchmarks' / 'results' / 'README.md'


def run_cli(*args: str) -> int:
    """``python -m rcerrt_ros bench ARGS`` in-process; the exit code (argparse's included)."""
    try:
        return main(['bench', *args])
    except SystemExit as exit_:
        return int(exit_.code)


@pytest.fixture(scope='module')
def tiny_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Return the CSV of one run of the tiny grid."""
    out = tmp_path_factory.mktemp('bench') / 'results.csv'
    assert run_cli(*TINY, '--out', str(out)) == 0
    return out


def rows_of(path: Path) -> list[dict[str, str]]:
    with path.open(encoding='utf-8', newline='') as stream:
        return list(csv.DictReader(stream))


# -------------------------------------------------------------------------- the harness end to end

def test_csv_has_the_documented_columns_and_one_row_per_trial(tiny_csv: Path) -> None:
    with tiny_csv.open(encoding='utf-8', newline='') as stream:
        header = next(csv.reader(stream))
    assert tuple(header) == COLUMN_NAMES
    assert set(ISSUE_COLUMNS) <= set(header)
    rows = rows_of(tiny_csv)
    assert sorted((r['planner'], r['seed']) for r in rows) == [('cerrt', '0'), ('cerrt', '1'),
                                                               ('rcerrt', '0'),
                                                               ('rcerrt', '1')]
    for row in rows:
        assert row['status'] == 'exact_solution' and row['solved'] == 'true'
        assert row['delta'] == '0.01' and row['time_budget_s'] == '30.0'
        assert row['proprioception'] == 'false' and row['contingent'] == 'false'
        assert int(row['executions']) == 2
        assert 0 <= int(row['execution_successes']) <= 2
        # Seconds (the budget's unit), whatever the load: timing figures belong in benchmarks.
        assert 0.0 < float(row['planning_time_s']) < 60.0
        assert int(row['iterations']) >= 1 and int(row['tree_nodes']) >= 2
        assert 0.0 < float(row['first_solution_time_s']) <= float(row['planning_time_s'])
        assert 1 <= int(row['first_solution_iterations']) <= int(row['iterations'])
        assert 0.0 <= float(row['first_predicted_success']) <= 1.0
        assert int(row['kept_round']) <= int(row['repairs'])
        checked, agreeing = int(row['primitives_checked']), int(row['primitives_agreeing'])
        assert checked >= 2 and 0 <= agreeing <= checked
        assert float(row['model_agreement']) == pytest.approx(agreeing / checked)
        assert row['error'] == ''


def test_rows_are_parsed_back_with_their_types(tiny_csv: Path) -> None:
    content = read_results(tiny_csv, strict=True)
    assert not content.malformed and content.ends_with_newline
    row = content.rows[0]
    assert isinstance(row['solved'], bool) and isinstance(row['seed'],
                                                          int) and isinstance(row['delta'], float)
    assert isinstance(row['branches_taken'], dict) and isinstance(row['execution_failures'], dict)


def test_the_same_seed_gives_the_same_plans_and_executions(tiny_csv: Path, tmp_path: Path) -> None:
    """
    Planning at delta 0.01 ends by iterations, not by the clock.

    A rerun reproduces every count.
    """
    out = tmp_path / 'again.csv'
    run_benchmark(replace(TINY_CONFIG, planners=('rcerrt',), first_seed=1, seeds=1), out,
                  progress_stream=io.StringIO())
    counts = ('iterations', 'tree_nodes', 'plan_nodes', 'execution_successes',
              'primitives_checked',
              'primitives_agreeing', 'branches_taken')
    first = [[r[c] for c in counts] for r in rows_of(tiny_csv)
             if (r['planner'], r['seed']) == ('rcerrt', '1')]
    second = [[r[c] for c in counts] for r in rows_of(out)]
    assert first == second and len(second) == 1


def test_resume_skips_finished_trials(tiny_csv: Path, tmp_path: Path) -> None:
    out = tmp_path / 'results.csv'
    out.write_bytes(tiny_csv.read_bytes())
    started: list[str] = []
    run = run_benchmark(TINY_CONFIG, out, resume=True, progress_stream=io.StringIO(),
                        on_trial=lambda spec, row: started.append(spec.label))
    assert started == [] and run.skipped == 4 and len(run.rows) == 4
    assert out.read_bytes() == tiny_csv.read_bytes()
    assert run_cli(*TINY, '--out', str(out), '--resume') == 0
    assert out.read_bytes() == tiny_csv.read_bytes()


def test_resume_runs_only_the_missing_and_crashed_trials(tiny_csv: Path, tmp_path: Path) -> None:
    lines = tiny_csv.read_text(encoding='utf-8').splitlines(keepends=True)
    header, first, second, third, fourth = lines
    crashed = format_row({**read_results(tiny_csv).rows[1], 'status': 'error', 'solved': False,
                          'error': 'boom'})
    crashed_line = io.StringIO()
    csv.DictWriter(crashed_line, fieldnames=COLUMN_NAMES, lineterminator='\n').writerow(crashed)
    out = tmp_path / 'results.csv'
    # The third trial is missing, the second crashed, and the file ends in a line cut by an
    # interruption.
    out.write_text(header + first + crashed_line.getvalue() + fourth + third[:20],
                   encoding='utf-8')
    started: list[tuple[str, int]] = []
    run = run_benchmark(TINY_CONFIG, out, resume=True, progress_stream=io.StringIO(),
                        on_trial=lambda spec, row: started.append((spec.planner, spec.seed)))
    expected = {(r['planner'], r['seed']) for r in read_results(tiny_csv).rows[1:3]}
    assert set(started) == expected and len(started) == 2
    content = read_results(out, strict=True)
    assert not content.malformed
    assert len(latest_rows(content.rows)) == 4 and len(finished_keys(content.rows)) == 4
    assert run.skipped == 2 and len(run.rows) == 4


def test_an_existing_csv_needs_resume_or_overwrite(tiny_csv: Path, tmp_path: Path) -> None:
    out = tmp_path / 'results.csv'
    out.write_bytes(tiny_csv.read_bytes())
    with pytest.raises(BenchmarkError, match='--resume'):
        run_benchmark(TINY_CONFIG, out, progress_stream=io.StringIO())
    assert run_cli(*TINY, '--out', str(out)) == 2
    assert out.read_bytes() == tiny_csv.read_bytes()


def test_plot_writes_the_figures(tiny_csv: Path, tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    figures = tmp_path / 'figures'
    assert run_cli('--plot', '--out', str(tiny_csv), '--plot-dir', str(figures)) == 0
    for name in ('planning_success', 'execution_success', 'planning_time'):
        data = (figures / f'{name}.png').read_bytes()
        assert data.startswith(b'\x89PNG\r\n\x1a\n') and len(data) > 5000
    output = capsys.readouterr().out
    assert '| cerrt' in output and '| rcerrt' in output and 'figure written to' in output


def test_plot_defaults_to_the_folder_of_the_csv(tiny_csv: Path, tmp_path: Path) -> None:
    out = tmp_path / 'results.csv'
    out.write_bytes(tiny_csv.read_bytes())
    assert run_cli('--plot', '--out', str(out)) == 0
    assert (tmp_path / 'planning_success.png').stat().st_size > 0


def test_the_summary_is_printed_at_the_end(tiny_csv: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'results.csv'
    out.write_bytes(tiny_csv.read_bytes())
    assert run_cli(*TINY, '--out', str(out), '--resume') == 0
    output = capsys.readouterr().out
    assert '4 trials: 4 already in' in output
    assert ('| cerrt   | 0.01 | 2/2 = 100 %' in output
            and '| rcerrt  | 0.01 | 2/2 = 100 %' in output)


def test_a_crashing_trial_becomes_an_error_row(tmp_path: Path) -> None:
    spec = TrialSpec(scenario_path=str(tmp_path / 'missing.yaml'), scenario_name='missing',
                     planner='rcerrt',
                     delta=0.01, seed=0, time_budget=1.0, executions=0, particles=5, log_level=50)
    rows = []
    run_trials([spec], 1, lambda s, row: rows.append(row))
    assert len(rows) == 1
    assert rows[0]['status'] == 'error' and not rows[0]['solved']
    assert 'ScenarioError' in rows[0]['error']


def test_every_column_is_documented_in_the_results_readme() -> None:
    if not RESULTS_README.exists():
        pytest.skip('benchmarks/results/README.md is not next to this test (installed tests)')
    text = RESULTS_README.read_text(encoding='utf-8')
    assert [c.name for c in COLUMNS if f'`{c.name}`' not in text] == []


# --------------------------------------------------------------------------------------- bad input

@pytest.mark.parametrize('args', [
    ['--planners', 'cerrt,rrt'],
    ['--planners', 'rcerrt,rcerrt'],
    ['--deltas', '0.7,-1'],
    ['--deltas', 'big'],
    ['--deltas', ''],
    ['--seeds', '0'],
    ['--time-budget', '0'],
    ['--executions', '-1'],
    ['--jobs', '0'],
    ['--resume', '--overwrite'],
    ['--scenario', 'no_such_scenario'],
    ['--particles', '5000'],
    ['--motion-noise', '0.03,0.03'],
    ['--motion-noise', 'some'],
    ['--motion-noise', '0.03,-0.01,0.0'],
    ['--motion-noise', '1.5'],
])
def test_bad_input_exits_2(args: list[str], tmp_path: Path) -> None:
    out = tmp_path / 'results.csv'
    assert run_cli(*args, '--out', str(out)) == 2
    assert not out.exists()


def test_plot_of_a_missing_or_foreign_csv_exits_2(tmp_path: Path) -> None:
    assert run_cli('--plot', '--out', str(tmp_path / 'missing.csv')) == 2
    foreign = tmp_path / 'foreign.csv'
    foreign.write_text('a,b\n1,2\n', encoding='utf-8')
    assert run_cli('--plot', '--out', str(foreign)) == 2


def test_resume_refuses_a_csv_with_other_columns(tmp_path: Path) -> None:
    out = tmp_path / 'results.csv'
    out.write_text(','.join(COLUMN_NAMES[:-1]) + '\n', encoding='utf-8')
    assert run_cli(*TINY, '--out', str(out), '--resume') == 2


def test_run_bench_is_the_registered_subcommand() -> None:
    from rcerrt_ros.cli.bench import SUBCOMMANDS
    help_text, configure, run = SUBCOMMANDS['bench']
    assert run is run_bench and callable(configure) and help_text


# ------------------------------------------------------------------------------ statistics helpers

def test_success_rate() -> None:
    assert success_rate([True, False, True, True]) == 0.75
    assert math.isnan(success_rate([]))


def test_wilson_interval_known_values() -> None:
    low, high = wilson_interval(0, 10)
    assert low == 0.0 and high == pytest.approx(0.2775, abs=1e-4)
    low, high = wilson_interval(10, 10)
    assert low == pytest.approx(0.7225, abs=1e-4) and high == 1.0
    low, high = wilson_interval(5, 10)
    assert (low, high) == (pytest.approx(0.2366, abs=1e-4), pytest.approx(0.7634, abs=1e-4))
    narrow = wilson_interval(5, 10, confidence=0.5)
    assert low < narrow[0] < 0.5 < narrow[1] < high
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    with pytest.raises(ValueError):
        wilson_interval(3, 2)
    with pytest.raises(ValueError):
        wilson_interval(1, 2, confidence=1.0)


def test_median_with_failures() -> None:
    assert median_with_failures([1.0, 3.0, 60.0], [True, True, False]) == 3.0
    assert median_with_failures([1.0, 3.0, 60.0, 60.0], [True, True, False, False]) == math.inf
    assert median_with_failures([1.0, 3.0, 5.0, 60.0], [True, True, True, False]) == 4.0
    assert median_with_failures([60.0], [False]) == math.inf
    assert math.isnan(median_with_failures([], []))
    with pytest.raises(ValueError):
        median_with_failures([1.0], [True, False])


def test_mean_and_pooled_fraction() -> None:
    assert mean_or_nan([0.5, float('nan'), 1.0]) == 0.75
    assert math.isnan(mean_or_nan([]))
    assert pooled_fraction([1, 9], [2, 10]) == pytest.approx(10 / 12)
    assert math.isnan(pooled_fraction([0], [0]))


def _row(planner: str, delta: float, seed: int, solved: bool, time: float, executions: int = 0,
         successes: int = 0,
         checked: int = 0, agreeing: int = 0, status: str | None = None, **options: bool) -> dict:
    return {'scenario': 'grasp', 'planner': planner, 'delta': delta, 'seed': seed,
            'time_budget_s': 60.0,
            'particles': 30, 'proprioception': options.get('proprioception', False),
            'contingent': options.get('contingent', False), 'solved': solved,
            'status': status or ('exact_solution' if solved else 'timeout'),
            'planning_time_s': time, 'executions': executions, 'execution_successes': successes,
            'primitives_checked': checked,
            'primitives_agreeing': agreeing}


def test_summarize_groups_and_averages() -> None:
    rows = [_row('rcerrt', 0.7, 0, True, 5.0, 10, 10, 20, 19),
            _row('rcerrt', 0.7, 1, True, 7.0, 10, 5, 30, 30),
            _row('rcerrt', 0.7, 2, False, 60.0), _row('cerrt', 0.7, 0, False, 60.0),
            _row('cerrt', 0.7, 1, False, float('nan'), status='error'),
            _row('rcerrt', 0.7, 0, True, 2.0, 4, 4, 8, 8, proprioception=True)]
    summaries = {(s.series, s.delta): s for s in summarize(rows)}
    assert list(summaries) == [('cerrt', 0.7), ('rcerrt', 0.7), ('rcerrt+proprioception', 0.7)]
    reactive = summaries[('rcerrt', 0.7)]
    assert (reactive.trials, reactive.solved) == (3, 2)
    assert reactive.planning_success == pytest.approx(2 / 3)
    assert reactive.median_time == 7.0 and reactive.median_solved_time == 6.0
    assert reactive.executed_trials == 2 and reactive.execution_success == pytest.approx(0.75)
    assert reactive.execution_min == 0.5 and (reactive.executions,
                                              reactive.execution_successes) == (20, 15)
    assert reactive.model_agreement == pytest.approx(49 / 50) and reactive.primitives_checked == 50
    baseline = summaries[('cerrt', 0.7)]
    assert (baseline.solved, baseline.errors) == (0, 1) and baseline.median_time == math.inf
    assert math.isnan(baseline.execution_success) and math.isnan(baseline.model_agreement)
    table = format_summary(list(summaries.values()))
    assert '> 60 s' in table and '0/2 = 0 % (1 crashed)' in table and '75.0 % (2, 50 %)' in table
    assert '98.0 % (50)' in table
    # Rows without the time to the first plan (files written before it) leave it out.
    assert math.isnan(reactive.median_first_solution_time)
    assert 'first plan' not in table


def test_summary_gives_the_median_time_to_the_first_plan_of_the_solved_trials() -> None:
    rows = [{**_row('rcerrt', 0.7, 0, True, 50.0), 'first_solution_time_s': 4.0},
            {**_row('rcerrt', 0.7, 1, True, 50.0), 'first_solution_time_s': 9.0},
            {**_row('rcerrt', 0.7, 2, True, 50.0), 'first_solution_time_s': 30.0},
            {**_row('rcerrt', 0.7, 3, False, 50.0), 'first_solution_time_s': math.nan}]
    summary, = summarize(rows)
    assert summary.median_first_solution_time == 9.0 and summary.median_solved_time == 50.0
    table = format_summary([summary])
    assert 'median time to the first plan' in table and '| 9.0 s' in table


def test_series_label_and_trial_key() -> None:
    row = _row('rcerrt', 1.5, 3, True, 1.0, proprioception=True, contingent=True)
    assert series_label(row) == 'rcerrt+proprioception+contingent'
    assert trial_key(row) == ('grasp', 'rcerrt', 1.5, 3, 60.0, 30, True, True, False, 'model',
                              'wall', '')
    assert trial_key(row) != trial_key({**row, 'contingent': False})
    # A row written before the replan column keys as not replanning; a replanning row is another
    # trial.
    assert trial_key({**row, 'replan': False}) == trial_key(row)
    assert trial_key({**row, 'replan': True}) != trial_key(row)
    assert series_label({**row, 'replan': True}) == 'rcerrt+proprioception+contingent+replan'
    # A row written before the motion_noise column keys as the scenario's own noise.
    noisy = {**row, 'motion_noise': '0.03;0.03;0.03'}
    assert trial_key({**row, 'motion_noise': ''}) == trial_key(row) != trial_key(noisy)
    assert series_label(noisy) == 'rcerrt+proprioception+contingent+noise=0.03;0.03;0.03'


def test_summary_of_replanning_rows_gives_the_success_without_and_the_rescued_executions(
        tmp_path: Path) -> None:
    replanning = [{**_row('rcerrt', 0.7, 0, True, 5.0, 10, 8, 20, 19), 'replan': True,
                   'execution_successes_without_replan': 5, 'replanned_executions': 4,
                   'replans': 5,
                   'replans_succeeded': 4},
                  {**_row('rcerrt', 0.7, 1, True, 5.0, 10, 10, 20, 20), 'replan': True,
                   'execution_successes_without_replan': 10}]
    rows = replanning + [_row('rcerrt', 0.7, 0, True, 5.0, 10, 5, 20, 19)]
    summaries = {s.series: s for s in summarize(rows)}
    gain = summaries['rcerrt+replan']
    assert gain.replan and not summaries['rcerrt'].replan
    assert gain.execution_success == pytest.approx(
        0.9) and gain.execution_success_without_replan == pytest.approx(0.75)
    assert (
        gain.rescued, gain.replanned_executions, gain.replans, gain.replans_succeeded) == (3, 4, 5,
                                                                                           4)
    assert summaries['rcerrt'].execution_success_without_replan == pytest.approx(0.5)
    table = format_summary(list(summaries.values()))
    assert 'without replanning' in table and '75.0 %' in table and '3/20 (4/5)' in table
    path = tmp_path / 'gain.png'
    from rcerrt_ros.evaluation.plots import plot_replanning_gain
    assert plot_replanning_gain(list(summaries.values()), path) == path
    assert path.read_bytes().startswith(b'\x89PNG') and path.stat().st_size > 5000


def test_replanning_executions_count_the_rescues(tmp_path: Path) -> None:
    """
    Check the rescue counts of a plan whose guarded move down expects the wrong pad.

    The plan is the hand-made one of test_replan.py, executed from starts drawn around NEAR_FLOOR:
    every execution needs a replan.
    """
    from rcerrt_ros.evaluation.trial import execute_plan
    from rcerrt_ros.planning.scenario import BeliefSpec
    from test_replan import _wrong_branch_plan, NEAR_FLOOR
    base = load_scenario(resolve_scenario_path('grasp'))
    scenario = base.with_start(BeliefSpec(NEAR_FLOOR, np.array([0.002, 0.002, 0.002]), 30, 2.0))
    plain = execute_plan(_wrong_branch_plan(), scenario, trial_seed=0, count=2)
    assert plain.successes == 0 and plain.replans == 0 and plain.failures == {
        'NO_MATCHING_BRANCH': 2}
    summary = execute_plan(_wrong_branch_plan(), scenario, trial_seed=0, count=2, max_replans=1,
                           replan_time_budget=60.0)
    assert summary.successes_without_replan == 0 and summary.replanned_executions == 2
    assert (summary.replans == 2 and summary.replans_succeeded == 2
            and summary.replan_planning_time > 0.0)
    assert summary.successes >= 1, summary.failures
    # the original plan has no branch point; the new plans' are not counted
    assert summary.branches == {}


def test_the_replan_option_is_recorded_per_row(tiny_csv: Path, tmp_path: Path) -> None:
    out = tmp_path / 'replan.csv'
    out.write_bytes(tiny_csv.read_bytes())
    assert run_cli('--planners', 'rcerrt', '--deltas', '0.01', '--seeds', '1', '--time-budget',
                   '30', '--executions', '1', '--replan', '--replan-budget', '5', '--out',
                   str(out), '--resume') == 0
    rows = read_results(out, strict=True).rows
    assert len(rows) == 5 and [r['replan'] for r in rows] == [False] * 4 + [True]
    row = rows[-1]
    assert row['max_replans'] == 2 and row['replan_time_budget_s'] == 5.0
    assert row['execution_successes_without_replan'] <= row['execution_successes']
    if row['replans'] == 0:
        assert row['execution_successes_without_replan'] == row['execution_successes']
    first = rows[0]
    assert (first['max_replans'] == 0
            and first['execution_successes_without_replan'] == first['execution_successes'])


def test_the_motion_noise_is_planned_and_executed_with_and_recorded_per_row(
        tiny_csv: Path, tmp_path: Path) -> None:
    out = tmp_path / 'noise.csv'
    out.write_bytes(tiny_csv.read_bytes())
    assert run_cli('--planners', 'rcerrt', '--deltas', '0.01', '--seeds', '1', '--time-budget',
                   '30', '--executions', '2', '--motion-noise', '0.05', '--out', str(out),
                   '--resume') == 0
    rows = read_results(out, strict=True).rows
    assert len(rows) == 5 and [r['motion_noise'] for r in rows] == [''] * 4 + ['0.05;0.05;0.05']
    noisy, = (r for r in rows if r['motion_noise'])
    quiet_row, = (r for r in rows[:4] if r['planner'] == 'rcerrt' and r['seed'] == 0)
    assert noisy['solved'] and noisy['executions'] == 2
    # The same seed without noise plans and executes otherwise: the noise reached both.
    compared = ('iterations', 'path_length_m', 'predicted_success')
    assert [noisy[k] for k in compared] != [quiet_row[k] for k in compared]
    specs = trial_specs(replace(TINY_CONFIG, motion_noise=(0.05, 0.05, 0.02)))
    assert all(np.array_equal(spec.make_scenario().motion_noise, [0.05, 0.05, 0.02])
               for spec in specs)
    assert 'noise=0.05;0.05;0.02' in specs[0].label


# ------------------------------------------------------------------------------------ results file

def test_rows_round_trip_through_the_csv(tmp_path: Path) -> None:
    row = {**_row('rcerrt', 0.7, 4, True, 12.25, 3, 2, 9, 8), 'model_agreement': 8 / 9,
           'plan_nodes': 17, 'branches_taken': {'4': {'5': 2, '6': 1}},
           'execution_failures': {'NO_MATCHING_BRANCH': 1},
           'execution_success_rate': float('nan')}
    path = tmp_path / 'r.csv'
    with ResultsWriter(path) as writer:
        writer.write(row)
    parsed = read_results(path, strict=True).rows[0]
    assert parsed['branches_taken'] == {'4': {'5': 2, '6': 1}}
    assert parsed['model_agreement'] == 8 / 9 and parsed['planning_time_s'] == 12.25
    assert math.isnan(parsed['execution_success_rate']) and parsed['solved'] is True
    assert trial_key(parsed) == trial_key(row)


# ------------------------------------------------------------------------------------ trial pieces

def test_execution_streams_are_deterministic_and_independent() -> None:
    rng_a, seed_a = execution_streams(3, 0)
    rng_b, seed_b = execution_streams(3, 0)
    assert seed_a == seed_b and np.array_equal(rng_a.standard_normal(4), rng_b.standard_normal(4))
    seeds = {execution_streams(trial, index)[1] for trial in range(3) for index in range(5)}
    assert len(seeds) == 15
    rng, seed = execution_streams(3, 0)
    assert not np.array_equal(rng.standard_normal(3),
                              np.random.default_rng(seed).standard_normal(3))


def test_trial_scenario_sets_delta_particles_and_options() -> None:
    base = load_scenario(resolve_scenario_path('grasp'))
    assert np.array_equal(trial_scenario(base, 1.5, 12, 7, 3.0).motion_noise, base.motion_noise)
    noisy = trial_scenario(base, 1.5, 12, 7, 3.0, motion_noise=(0.03, 0.02, 0.01))
    assert np.array_equal(noisy.motion_noise, [0.03, 0.02, 0.01])
    scenario = trial_scenario(base, 1.5, 12, 7, 3.0, proprioception=True, contingent=True)
    assert scenario.start.std[2] == 1.5 and scenario.start.std[0] == base.start.std[0]
    assert scenario.start.particles == 12
    settings = scenario.planner
    assert (settings.seed, settings.time_budget, settings.proprioception,
            settings.contingent_branches) == \
        (7, 3.0, True, True)


# ---------------------------------------------------------------------------------------- progress

class _Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_progress_prints_one_line_per_trial_when_not_a_terminal() -> None:
    stream, clock = io.StringIO(), _Clock()
    bar = ProgressBar(4, stream, interactive=False, clock=clock)
    bar.start_trial()
    bar.refresh()
    assert stream.getvalue() == ''
    clock.now = 30.0
    bar.finish_trial('rcerrt δ=0.7 seed=0: done')
    clock.now = 60.0
    bar.finish_trial('cerrt δ=0.7 seed=0: done')
    bar.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2 and '\r' not in stream.getvalue()
    assert '1/4' in lines[0] and 'ETA 1:30' in lines[0] and lines[0].endswith(
        'rcerrt δ=0.7 seed=0: done')
    assert ('2/4' in lines[1] and ' 50%' in lines[1] and 'elapsed 1:00' in lines[1]
            and 'ETA 1:00' in lines[1])


def test_progress_redraws_in_place_on_a_terminal() -> None:
    stream, clock = io.StringIO(), _Clock()
    bar = ProgressBar(2, stream, interactive=True, clock=clock, columns=200)
    bar.start_trial()
    assert 'ETA ?' in stream.getvalue()
    clock.now = 10.0
    bar.finish_trial('first')
    bar.close()
    text = stream.getvalue()
    assert text.count('\r') == 2 and text.endswith('\n') and text.count('\n') == 1
    assert 'last: first' in text and 'ETA 0:10' in text


def test_format_duration() -> None:
    assert format_duration(
        5) == '0:05' and format_duration(125) == '2:05' and format_duration(3725) == '1:02:05'
