"""
Statistics of benchmark trials.

Success rates with Wilson intervals, medians with failures, the summary table.

The summary groups trials by scenario, time budget, series (the planner with its options, e.g.
``rcerrt+proprioception``) and delta. Per group:

* planning success: solved trials / trials, with a Wilson score interval (95 % by default);
* median planning time with failures: an unsolved trial counts as an infinite time, so the median
  is infinite ("more than the budget") when at most half of the trials were solved;
* execution success: the per-trial success fraction of the K executions, averaged over the trials
  that found a plan and executed it (trials without a plan have nothing to execute and are left
  out);
* model agreement: executed primitives whose planner-predicted signature equals pymunk's, pooled
  over every execution of the group;
* with replanning (a ``+replan`` series): the execution success the same executions have without
  replanning (averaged like the execution success), the executions rescued by replanning (succeeded
  after a replan) and the replans made.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
import math
import statistics as _statistics
from typing import Any

from rcerrt_ros.evaluation.results import (budget_label, LEGACY_BUDGET_KIND, LEGACY_PHYSICS,
                                           row_budget, row_physics, series_label)


def success_rate(flags: Iterable[bool]) -> float:
    """Fraction of true values (nan when there are none)."""
    values = [bool(flag) for flag in flags]
    return sum(values) / len(values) if values else math.nan


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """
    Wilson score interval of a binomial proportion.

    Args:
        successes: Number of successes, ``0 <= successes <= trials``.
        trials: Number of trials.
        confidence: Two-sided confidence level in ``(0, 1)``.

    Returns:
        ``(low, high)`` in ``[0, 1]``; ``(nan, nan)`` for zero trials.

    Raises:
        ValueError: for counts or a confidence level out of range.
    """
    if trials < 0 or not 0 <= successes <= max(trials, 0):
        raise ValueError(f'need 0 <= successes <= trials, got {successes} of {trials}')
    if not 0.0 < confidence < 1.0:
        raise ValueError(f'confidence must be in (0, 1), got {confidence}')
    if trials == 0:
        return math.nan, math.nan
    z = _statistics.NormalDist().inv_cdf(0.5 + confidence / 2.0)
    proportion = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (proportion + z * z / (2.0 * trials)) / denominator
    half = z * math.sqrt(proportion * (1.0 - proportion) / trials
                         + z * z / (4.0 * trials * trials)) / denominator
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high


def median_with_failures(times: Sequence[float], solved: Sequence[bool]) -> float:
    """
    Median planning time counting every failure as an infinite time.

    Args:
        times: Planning time of each trial [s].
        solved: Whether each trial found a plan.

    Returns:
        The median; ``inf`` when the middle falls on a failure; nan for no trials.

    Raises:
        ValueError: when the sequences differ in length.
    """
    if len(times) != len(solved):
        raise ValueError(f'{len(times)} times but {len(solved)} solved flags')
    if not times:
        return math.nan
    values = sorted(float(t) if ok else math.inf for t, ok in zip(times, solved))
    middle = len(values) // 2
    if len(values) % 2:
        return values[middle]
    low, high = values[middle - 1], values[middle]
    return math.inf if math.isinf(high) else (low + high) / 2.0


def mean_or_nan(values: Iterable[float]) -> float:
    """Arithmetic mean of the finite values (nan when there are none)."""
    finite = [float(v) for v in values if not math.isnan(float(v))]
    return sum(finite) / len(finite) if finite else math.nan


def pooled_fraction(numerators: Iterable[int], denominators: Iterable[int]) -> float:
    """``sum(numerators) / sum(denominators)`` (nan when the denominators sum to zero)."""
    top, bottom = sum(int(n) for n in numerators), sum(int(d) for d in denominators)
    return top / bottom if bottom else math.nan


@dataclass(frozen=True)
class GroupSummary:
    """
    The statistics of the trials of one (scenario, time budget, series, physics, delta).

    Attributes:
        scenario: Scenario name.
        time_budget: Planning budget in ``budget_kind``'s unit (seconds, or iterations).
        series: Planner with its options (``rcerrt``, ``rcerrt+contingent``, ...).
        delta: Orientation std of the start belief [rad].
        trials: Trials (crashed ones included, as failures).
        solved: Trials that found a plan.
        planning_success: ``solved / trials``.
        planning_ci: Wilson 95 % interval of ``planning_success``.
        median_time: Median planning time with failures as infinite [s].
        median_solved_time: Median planning time of the solved trials [s] (nan if none).
        executed_trials: Trials whose plan was executed at least once.
        execution_success: Execution success fraction averaged over ``executed_trials``.
        execution_min: The lowest per-trial execution success fraction.
        executions: Executions of the group.
        execution_successes: Successful executions of the group.
        model_agreement: Agreeing / checked executed primitives, pooled.
        primitives_checked: Executed primitives compared with the model.
        errors: Trials that crashed (status ``error``).
        replan: The executions replanned on events that matched no branch.
        execution_success_without_replan: ``execution_success`` of the same executions without
            replanning (equal to it for a series without replanning).
        execution_successes_without_replan: Successful executions of the group without replanning.
        replanned_executions: Executions that replanned at least once.
        replans: Replans made.
        replans_succeeded: Replans that found a plan.
        physics: The physics the plans were executed in.
        silent_failures: Executions reported as succeeded by the executor with the true end pose
            outside the goal.
        budget_kind: What the planning budget counts (``wall``, ``cpu`` or ``iterations``).
        median_first_solution_time: Median time of the solved trials to their first plan, before
            its validation and repairs [s] (nan if none, or for files without the column).
    """

    scenario: str
    time_budget: float
    series: str
    delta: float
    trials: int
    solved: int
    planning_success: float
    planning_ci: tuple[float, float]
    median_time: float
    median_solved_time: float
    executed_trials: int
    execution_success: float
    execution_min: float
    executions: int
    execution_successes: int
    model_agreement: float
    primitives_checked: int
    errors: int
    replan: bool = False
    execution_success_without_replan: float = math.nan
    execution_successes_without_replan: int = 0
    replanned_executions: int = 0
    replans: int = 0
    replans_succeeded: int = 0
    physics: str = LEGACY_PHYSICS
    silent_failures: int = 0
    budget_kind: str = LEGACY_BUDGET_KIND
    median_first_solution_time: float = math.nan

    @property
    def budget(self) -> str:
        """Describe the planning budget for people, e.g. ``60 s`` or ``3000 iterations``."""
        return budget_label(self.budget_kind, self.time_budget)

    @property
    def rescued(self) -> int:
        """Return the executions that succeeded only thanks to replanning."""
        return self.execution_successes - self.execution_successes_without_replan

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        data = dict(self.__dict__)
        data['planning_ci'] = list(self.planning_ci)
        return data


def summarize(rows: Iterable[dict[str, Any]]) -> list[GroupSummary]:
    """
    Group parsed result rows and compute their statistics.

    Args:
        rows: Rows as parsed by :func:`rcerrt_ros.evaluation.results.read_results`.

    Returns:
        One :class:`GroupSummary` per group, sorted by scenario, budget, series and delta.
    """
    groups: dict[tuple[str, tuple[str, float], str, str, float], list[dict[str, Any]]] = {}
    for row in rows:
        key = (row['scenario'], row_budget(row), series_label(row), row_physics(row),
               row['delta'])
        groups.setdefault(key, []).append(row)
    result = []
    for (scenario, (kind, budget), series, physics, delta), members in sorted(
            groups.items(), key=lambda item: _group_order(item[0])):
        solved = [bool(r['solved']) for r in members]
        executed = [r for r in members if r['solved'] and r['executions'] > 0]
        rates = [r['execution_successes'] / r['executions'] for r in executed]
        replan = any(r.get('replan') for r in members)
        plain = [_successes_without_replan(r) for r in executed]
        solved_times = [r['planning_time_s'] for r in members if r['solved']]
        first_times = [r.get('first_solution_time_s', math.nan) for r in members if r['solved']]
        first_times = [t for t in first_times if not math.isnan(t)]
        result.append(GroupSummary(
            scenario=scenario, time_budget=budget, series=series, delta=delta, trials=len(members),
            solved=sum(solved), planning_success=success_rate(solved),
            planning_ci=wilson_interval(sum(solved), len(members)),
            median_time=median_with_failures([r['planning_time_s'] for r in members], solved),
            median_solved_time=_statistics.median(solved_times) if solved_times else math.nan,
            executed_trials=len(executed), execution_success=mean_or_nan(rates),
            execution_min=min(rates) if rates else math.nan,
            executions=sum(r['executions'] for r in executed),
            execution_successes=sum(r['execution_successes'] for r in executed),
            model_agreement=pooled_fraction((r['primitives_agreeing'] for r in executed),
                                            (r['primitives_checked'] for r in executed)),
            primitives_checked=sum(r['primitives_checked'] for r in executed),
            errors=sum(1 for r in members if r['status'] == 'error'), replan=replan,
            execution_success_without_replan=mean_or_nan(n / r['executions'] for n,
                                                         r in zip(plain, executed)),
            execution_successes_without_replan=sum(plain),
            replanned_executions=sum(int(r.get('replanned_executions', 0)) for r in executed),
            replans=sum(int(r.get('replans', 0)) for r in executed),
            replans_succeeded=sum(int(r.get('replans_succeeded', 0)) for r in executed),
            physics=physics,
            silent_failures=sum(int(r.get('silent_failures') or 0) for r in executed),
            budget_kind=kind,
            median_first_solution_time=(_statistics.median(first_times) if first_times
                                        else math.nan)))
    return result


def _successes_without_replan(row: dict[str, Any]) -> int:
    """
    Return a row's successful executions without replanning.

    All of them for a row that did not replan.
    """
    return (int(row['execution_successes_without_replan']) if row.get('replan')
            else int(row['execution_successes']))


def _group_order(key: tuple[str, tuple[str, float], str, str, float]) -> tuple:
    scenario, budget, series, physics, delta = key
    planner, _, options = series.partition('+')
    return scenario, budget, delta, planner != 'cerrt', planner, options, physics


def _percent(value: float) -> str:
    return '–' if math.isnan(value) else f'{100.0 * value:.0f} %'


def _seconds(value: float, budget: str) -> str:
    if math.isnan(value):
        return '–'
    if math.isinf(value):
        return f'> {budget}'
    return f'{value:.1f} s' if value >= 1.0 else f'{value:.2f} s'


def format_summary(summaries: Sequence[GroupSummary]) -> str:
    """
    Return the summary as a Markdown table (readable as plain text too).

    Columns: scenario (only when several), planner, physics (only when several), delta, planning
    success with its Wilson 95 % interval, median planning time with failures (and of the solved
    trials), execution success averaged over the trials with a plan (their count and the worst
    trial), model agreement; when a series replanned also the execution success of the same
    executions without replanning and the rescued executions (of the executions, with the replans
    made and found); when any, the silent failures (executor success, true pose outside the goal);
    when known, the median time of the solved trials to their first plan.
    """
    several = len({(s.scenario, s.budget) for s in summaries}) > 1
    first = any(not math.isnan(s.median_first_solution_time) for s in summaries)
    replanning = any(s.replan for s in summaries)
    physics = len({s.physics for s in summaries}) > 1
    silent = any(s.silent_failures for s in summaries)
    header = (['scenario', 'budget'] if several else []) + [
        'planner'] + (['physics'] if physics else []) + [
        'δ', 'planning success', '95 % CI', 'median planning time (solved only)'] + (
        ['median time to the first plan'] if first else []) + [
        'execution success (plans, worst)', 'model agreement (primitives)'] + (
        ['without replanning', 'rescued by replanning (replans found/made)']
        if replanning else []) + (
        ['silent failures'] if silent else [])
    lines = []
    for s in summaries:
        low, high = s.planning_ci
        ci = '–' if math.isnan(low) else f'{100 * low:.0f}–{100 * high:.0f} %'
        execution = ('–' if not s.executed_trials else
                     f'{100 * s.execution_success:.1f} % ({s.executed_trials}, '
                     f'{_percent(s.execution_min)})')
        agreement = ('–' if not s.primitives_checked
                     else f'{100 * s.model_agreement:.1f} % ({s.primitives_checked})')
        solved = f'{s.solved}/{s.trials} = {_percent(s.planning_success)}'
        if s.errors:
            solved += f' ({s.errors} crashed)'
        lines.append(([s.scenario, s.budget] if several else []) + [
            s.series] + ([s.physics] if physics else []) + [
            f'{s.delta:g}', solved, ci, f'{_seconds(s.median_time, s.budget)} '
            f'({_seconds(s.median_solved_time, s.budget)})'] + (
            [_seconds(s.median_first_solution_time, s.budget)] if first else []) + [
            execution, agreement] + (_replan_cells(s) if replanning else []) + (
            [f'{s.silent_failures}/{s.executions}'] if silent else []))
    widths = [max(len(header[i]), *(len(line[i]) for line in lines)) if lines else len(header[i])
              for i in range(len(header))]

    def render(cells: list[str]) -> str:
        return '| ' + ' | '.join(cell.ljust(width) for cell, width in zip(cells, widths)) + ' |'

    table = [render(header), '|' + '|'.join('-' * (width + 2) for width in widths) + '|']
    table.extend(render(line) for line in lines)
    return '\n'.join(table)


def _replan_cells(summary: GroupSummary) -> list[str]:
    """Return the two replanning cells of a summary line."""
    if not summary.replan or not summary.executed_trials:
        return ['–', '–']
    return [f'{100 * summary.execution_success_without_replan:.1f} %',
            f'{summary.rescued}/{summary.executions} '
            f'({summary.replans_succeeded}/{summary.replans})']
