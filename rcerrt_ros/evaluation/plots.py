"""
The benchmark figures, drawn from result rows (matplotlib, Agg canvas, no pyplot).

Three PNG files per (scenario, time budget) found in the rows:

* ``planning_success.png``: planning success rate per delta, one bar per planner (and option
  variant), with Wilson 95 % intervals and ``solved/trials`` on top: the form of the paper's Fig.
  3;
* ``execution_success.png``: execution success of the found plans per delta: the mean over the
  trials with a plan as a bar, every trial's success fraction as a dot, the plan count on top;
* ``planning_time.png``: planning time per delta and planner on a log axis: a box over the solved
  trials, every solved trial as a dot, the unsolved ones as crosses at the budget with their count;
* ``replanning_gain.png`` (only when some rows replanned, ``bench --replan``): per delta and
  replanning series, the execution success of the same executions without replanning (light) and
  with it (dark), with the executions rescued by replanning on top.

With several (scenario, budget) combinations in one CSV the file names get a
``_<scenario>_<budget>s`` suffix.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
import logging
import math
from pathlib import Path
from typing import Any

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np
from rcerrt_ros.evaluation import BenchmarkError
from rcerrt_ros.evaluation.results import row_budget, series_label
from rcerrt_ros.evaluation.statistics import GroupSummary, summarize

_LOG = logging.getLogger(__name__)

#: Colours of the series; variants beyond these cycle through :data:`EXTRA_COLOURS`.
SERIES_COLOURS = {'cerrt': '#f28e2b', 'rcerrt': '#4e79a7'}
EXTRA_COLOURS = ('#59a14f', '#b07aa1', '#76b7b2', '#edc948', '#e15759', '#9c755f')
#: Figure size [in] and resolution [dpi].
FIGURE_SIZE, DPI = (8.5, 4.5), 120
#: Names of the figures (``replanning_gain`` only for rows that replanned).
FIGURE_NAMES = ('planning_success', 'execution_success', 'planning_time', 'replanning_gain')


def _colours(series: Sequence[str]) -> dict[str, str]:
    colours, extra = {}, iter(EXTRA_COLOURS * 4)
    for name in series:
        colours[name] = SERIES_COLOURS.get(name) or next(extra)
    return colours


def _series_order(series: Iterable[str]) -> list[str]:
    return sorted(set(series),
                  key=lambda s: (s.partition('+')[0] != 'cerrt', s.partition('+')[0], s))


class _Layout:
    """Bar positions of a grouped plot: one group per delta, one bar per series."""

    def __init__(self, deltas: Sequence[float], series: Sequence[str], width: float = 0.8) -> None:
        self.deltas = list(deltas)
        self.series = list(series)
        self.colours = _colours(self.series)
        self.bar = width / max(1, len(series))
        self.width = width

    @classmethod
    def of(cls, summaries: Sequence[GroupSummary]) -> '_Layout':
        """Return the layout of the summaries' deltas and series."""
        return cls(sorted({s.delta for s in summaries}),
                   _series_order(s.series for s in summaries))

    def x(self, delta: float, series: str) -> float:
        index = self.series.index(series)
        return self.deltas.index(delta) - self.width / 2 + self.bar * (index + 0.5)

    def decorate(self, axes: Axes) -> None:
        axes.set_xticks(range(len(self.deltas)))
        axes.set_xticklabels([f'δ = {d:g} rad' for d in self.deltas])
        axes.set_xlim(-0.6, len(self.deltas) - 0.4)
        axes.grid(axis='y', alpha=0.3)
        axes.set_axisbelow(True)


def _figure() -> tuple[Figure, Axes]:
    figure = Figure(figsize=FIGURE_SIZE, dpi=DPI)
    FigureCanvasAgg(figure)
    return figure, figure.add_subplot(1, 1, 1)


def _save(figure: Figure, path: Path) -> Path:
    figure.tight_layout()
    try:
        figure.savefig(path, dpi=DPI)
    except OSError as error:
        raise BenchmarkError(f'cannot write {path}: {error}') from None
    return path


def _legend(axes: Axes) -> None:
    """Place the legend right of the axes, clear of the bars and dots."""
    axes.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)


def _title(summaries: Sequence[GroupSummary], what: str) -> str:
    first = summaries[0]
    trials = sorted({s.trials for s in summaries})
    count = f'{trials[0]}' if len(trials) == 1 else f'{trials[0]}–{trials[-1]}'
    return f'{what} — {first.scenario}, {first.budget} budget, {count} seeds per bar'


def plot_planning_success(summaries: Sequence[GroupSummary], path: Path) -> Path:
    """Planning success per delta and series, with Wilson intervals (the paper's Fig. 3)."""
    layout = _Layout.of(summaries)
    colours = layout.colours
    figure, axes = _figure()
    for series in layout.series:
        members = [s for s in summaries if s.series == series]
        xs = [layout.x(s.delta, series) for s in members]
        heights = [100 * s.planning_success for s in members]
        low = [100 * (s.planning_success - s.planning_ci[0]) for s in members]
        high = [100 * (s.planning_ci[1] - s.planning_success) for s in members]
        axes.bar(xs, heights, layout.bar * 0.92, color=colours[series], label=series, zorder=2)
        axes.errorbar(xs, heights, yerr=[low, high], fmt='none', ecolor='#333333', capsize=3, lw=1,
                      zorder=3)
        for x, s in zip(xs, members):
            axes.text(x, 100 * s.planning_ci[1] + 2, f'{s.solved}/{s.trials}', ha='center',
                      va='bottom', fontsize=8)
    layout.decorate(axes)
    axes.set_ylim(0, 115)
    axes.set_ylabel('planning success [%]')
    axes.set_title(_title(summaries, 'Planning success'), fontsize=10)
    _legend(axes)
    return _save(figure, path)


def plot_execution_success(summaries: Sequence[GroupSummary], rows: Sequence[dict[str, Any]],
                           path: Path) -> Path:
    """Plot the execution success of the found plans per delta and series."""
    layout = _Layout.of(summaries)
    colours = layout.colours
    figure, axes = _figure()
    rng = np.random.default_rng(0)
    for series in layout.series:
        members = [s for s in summaries if s.series == series]
        for s in members:
            x = layout.x(s.delta, series)
            if not s.executed_trials:
                axes.text(x, 2, 'no plan', ha='center', va='bottom', fontsize=7, rotation=90,
                          color='#555555')
                continue
            axes.bar(x, 100 * s.execution_success, layout.bar * 0.92, color=colours[series],
                     zorder=2,
                     label=series if s is next(m for m in members if m.executed_trials) else None)
            rates = [100 * r['execution_successes'] / r['executions'] for r in rows
                     if series_label(r) == series and r['delta'] == s.delta and r['solved']
                     and r['executions']]
            jitter = rng.uniform(-0.25, 0.25, len(rates)) * layout.bar
            axes.scatter(x + jitter, rates, s=10, color='#222222', alpha=0.6, zorder=3,
                         linewidths=0)
            axes.text(x, 105, f'{s.executed_trials} plan{"s" if s.executed_trials != 1 else ""}',
                      ha='center',
                      va='bottom', fontsize=8)
    layout.decorate(axes)
    axes.axhline(95, color='#999999', lw=0.8, ls='--', zorder=1)
    axes.set_ylim(-3, 118)
    executions = sorted({r['executions'] for r in rows if r['solved'] and r['executions']})
    per_plan = '' if not executions else (f', {executions[0]}' if len(executions) == 1
                                          else f', {executions[0]}–{executions[-1]}'
                                          ) + ' executions per plan'
    axes.set_ylabel('execution success [%]')
    axes.set_title(_title(summaries, 'Execution success in pymunk') + per_plan, fontsize=9)
    if any(s.executed_trials for s in summaries):
        _legend(axes)
    return _save(figure, path)


def _time_limit(summary: GroupSummary, rows: Sequence[dict[str, Any]]) -> float:
    """
    Return where the planning-time axis puts unsolved trials [s].

    That is the wall-clock budget; for a CPU or iteration budget, the longest planning time of
    the rows (at least the CPU budget).
    """
    if summary.budget_kind == 'wall':
        return summary.time_budget
    times = [r['planning_time_s'] for r in rows if not math.isnan(r['planning_time_s'])]
    floor = summary.time_budget if summary.budget_kind == 'cpu' else 1e-3
    return max([floor, *times])


def plot_planning_time(summaries: Sequence[GroupSummary], rows: Sequence[dict[str, Any]],
                       path: Path) -> Path:
    """
    Planning time distribution per delta and series (log axis).

    Unsolved trials at the budget.
    """
    layout = _Layout.of(summaries)
    colours = layout.colours
    budget = _time_limit(summaries[0], rows)
    figure, axes = _figure()
    rng = np.random.default_rng(0)
    floor = budget
    for series in layout.series:
        for s in (m for m in summaries if m.series == series):
            x = layout.x(s.delta, series)
            members = [r for r in rows if series_label(r) == series and r['delta'] == s.delta]
            times = [r['planning_time_s'] for r in members if r['solved']
                     and not math.isnan(r['planning_time_s'])]
            unsolved = len(members) - len(times)
            if times:
                floor = min(floor, min(times))
                axes.boxplot([times], positions=[x], widths=layout.bar * 0.7, showfliers=False,
                             patch_artist=True,
                             boxprops={'facecolor': colours[series], 'alpha': 0.35},
                             medianprops={'color': colours[series], 'lw': 2}, manage_ticks=False)
                jitter = rng.uniform(-0.25, 0.25, len(times)) * layout.bar
                axes.scatter(x + jitter, times, s=12, color=colours[series], zorder=3,
                             linewidths=0)
            if unsolved:
                axes.scatter([x], [budget], marker='x', s=40, color='#c62828', zorder=4)
                axes.text(x, budget * 1.25, f'{unsolved} unsolved', ha='center', va='bottom',
                          fontsize=7,
                          color='#c62828')
    for series in layout.series:
        axes.scatter([], [], s=12, color=colours[series], label=f'{series} (solved)')
    axes.scatter([], [], marker='x', color='#c62828', label='unsolved (at the budget)')
    axes.axhline(budget, color='#999999', lw=0.8, ls='--')
    layout.decorate(axes)
    axes.set_yscale('log')
    axes.set_ylim(max(floor / 3, 1e-3), budget * 3)
    axes.set_ylabel('planning time [s]')
    axes.set_title(_title(summaries, 'Planning time'), fontsize=10)
    _legend(axes)
    return _save(figure, path)


def plot_replanning_gain(summaries: Sequence[GroupSummary], path: Path) -> Path:
    """Plot execution success without and with replanning, per delta and replanning series."""
    replanning = [s for s in summaries if s.replan]
    layout = _Layout.of(replanning)
    colours = layout.colours
    figure, axes = _figure()
    for series in layout.series:
        members = [s for s in replanning if s.series == series]
        labelled = False
        for s in members:
            x = layout.x(s.delta, series)
            if not s.executed_trials:
                axes.text(x, 2, 'no plan', ha='center', va='bottom', fontsize=7, rotation=90,
                          color='#555555')
                continue
            half = layout.bar * 0.46
            axes.bar(x - half / 2, 100 * s.execution_success_without_replan, half,
                     color=colours[series], alpha=0.35, zorder=2,
                     label=(None if labelled
                            else f'{series.removesuffix("+replan")} without replanning'))
            axes.bar(x + half / 2, 100 * s.execution_success, half, color=colours[series],
                     zorder=2,
                     label=(None if labelled
                            else f'{series.removesuffix("+replan")} with replanning'))
            labelled = True
            axes.text(x,
                      max(100 * s.execution_success, 100 * s.execution_success_without_replan) + 2,
                      f'+{s.rescued} of {s.executions}\n'
                      f'({s.executed_trials} plan{"s" if s.executed_trials != 1 else ""})',
                      ha='center', va='bottom', fontsize=7)
    layout.decorate(axes)
    axes.set_ylim(0, 125)
    axes.set_ylabel('execution success [%]')
    axes.set_title(_title(replanning, 'Execution success gained by replanning')
                   + '; on top: executions rescued',
                   fontsize=9)
    if any(s.executed_trials for s in replanning):
        _legend(axes)
    return _save(figure, path)


def plot_results(rows: Sequence[dict[str, Any]], out_dir: str | Path) -> list[Path]:
    """
    Draw every figure for the rows (see the module docstring).

    Args:
        rows: Parsed result rows (one per trial; see
            :func:`~rcerrt_ros.evaluation.results.latest_rows`).
        out_dir: Folder of the PNG files (created when missing).

    Returns:
        The files written.

    Raises:
        BenchmarkError: when there are no rows or a file cannot be written.
    """
    if not rows:
        raise BenchmarkError('no result rows to plot')
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise BenchmarkError(f'cannot create {out}: {error}') from None
    summaries = summarize(rows)
    combinations = sorted({(s.scenario, (s.budget_kind, s.time_budget)) for s in summaries})
    written = []
    for scenario, budget in combinations:
        group = [s for s in summaries
                 if (s.scenario, (s.budget_kind, s.time_budget)) == (scenario, budget)]
        members = [r for r in rows if (r['scenario'], row_budget(r)) == (scenario, budget)]
        unit = {'wall': 's', 'cpu': 's_cpu', 'iterations': 'iterations'}.get(budget[0], budget[0])
        suffix = '' if len(combinations) == 1 else f'_{scenario}_{budget[1]:g}{unit}'
        written.append(plot_planning_success(group, out / f'planning_success{suffix}.png'))
        written.append(plot_execution_success(group, members,
                                              out / f'execution_success{suffix}.png'))
        written.append(plot_planning_time(group, members, out / f'planning_time{suffix}.png'))
        if any(s.replan for s in group):
            written.append(plot_replanning_gain(group, out / f'replanning_gain{suffix}.png'))
    _LOG.info('figures written: %s', ', '.join(str(p) for p in written))
    return written
