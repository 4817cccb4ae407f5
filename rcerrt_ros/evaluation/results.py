"""
The benchmark's CSV: one row per trial, its columns, and reading, appending and resuming it.

A trial is identified by its *key*: scenario name, planner, delta, seed, budget (its kind and
value: seconds of wall-clock or CPU time, or iterations), particle count, the two beyond-paper
options (proprioception, contingent branches), whether executions replan, the physics and a
motion noise override (older files without the ``replan``, ``physics``, ``budget_kind`` or
``motion_noise`` columns read as ``false``, :data:`LEGACY_PHYSICS`, :data:`LEGACY_BUDGET_KIND`
and no override). ``--resume`` skips
every trial whose key already has a finished row; rows with status ``error`` (the trial's process
crashed) are run again, and when a key has several rows the last one counts. The number of
executions is not part of the key: resuming with another ``--executions`` keeps the finished
trials as they are.

Values: booleans are ``true``/``false`` (a missing one ``false``), a missing number (no plan,
nothing executed) is an empty cell, ``branches_taken`` and ``execution_failures`` are compact JSON
objects.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
import csv
from dataclasses import dataclass
import io
import json
import logging
import math
import os
from pathlib import Path
from typing import Any

from rcerrt_ros.evaluation import BenchmarkError

_LOG = logging.getLogger(__name__)


@dataclass(frozen=True)
class Column:
    """
    One CSV column.

    Attributes:
        name: Header name.
        kind: ``str``, ``int``, ``float``, ``bool`` or ``json``.
        description: What it holds (documented in ``benchmarks/results/README.md``).
    """

    name: str
    kind: str
    description: str


#: Every column, in file order.
COLUMNS: tuple[Column, ...] = (
    Column('scenario', 'str', 'scenario name (from its YAML)'),
    Column('planner', 'str', 'cerrt or rcerrt'),
    Column('delta', 'float', 'orientation std of the start belief [rad]'),
    Column('seed', 'int', 'trial seed (planner, start particles, executions)'),
    Column('time_budget_s', 'float',
           'planning time budget [s; wall clock or CPU time by budget_kind; empty for '
           'iterations]'),
    Column('budget_kind', 'str',
           'what the planning budget counts: wall, cpu or iterations (--budget-kind)'),
    Column('iteration_budget', 'int',
           'planning budget in iterations, repairs included (budget_kind iterations; else empty)'),
    Column('particles', 'int', 'start belief particles'),
    Column('proprioception', 'bool',
           'signatures also carry the travelled distance (beyond the paper)'),
    Column('contingent', 'bool', 'contingent branches allowed (beyond the paper)'),
    Column('replan', 'bool', 'executions replan on an event that matches no branch (--replan)'),
    Column('physics', 'str',
           'physics the plan was executed in (a preset, with its overrides; --physics)'),
    Column('motion_noise', 'str',
           'relative motion noise std per axis, x;y;theta, planned and executed with in place '
           "of the scenario's (--motion-noise); empty: the scenario's own"),
    Column('solved', 'bool', 'a plan was found within the budget'),
    Column('status', 'str',
           'planner status (exact_solution, timeout, invalid_start, ...) or error'),
    Column('planning_time_s', 'float', 'wall-clock planning time [s]'),
    Column('planning_cpu_s', 'float', 'CPU time of the planning process during planning [s]'),
    Column('iterations', 'int', 'extension attempts'),
    Column('tree_nodes', 'int', 'nodes of the search tree'),
    Column('splits', 'int', 'inconsistent outcomes split into sibling states (R-CERRT)'),
    Column('merges', 'int', 'sibling merge actions found (R-CERRT)'),
    Column('failed_merges', 'int', 'splits whose siblings could not be merged'),
    Column('branch_points', 'int', 'branch points on the solution path'),
    Column('contingent_branches', 'int', 'contingent branches found'),
    Column('rejected_inconsistent', 'int',
           'extensions rejected for inconsistent contact states (CERRT)'),
    Column('rejected_indistinguishable', 'int',
           'splits rejected: siblings the sensors cannot tell apart'),
    Column('plan_nodes', 'int', 'nodes of the extracted plan'),
    Column('predicted_success', 'float',
           "fraction of fresh start particles the plan brings into the goal in the planner's "
           'model (validation)'),
    Column('repairs', 'int',
           'times the planner planned again because the predicted success was below min_success'),
    Column('first_solution_time_s', 'float',
           'wall-clock time to the first plan found, before its validation and repairs [s]'),
    Column('first_solution_iterations', 'int', 'iterations to the first plan found'),
    Column('first_predicted_success', 'float', 'predicted success of the first plan found'),
    Column('kept_round', 'int',
           "whose plan is returned: 0 for the first plan found, k for the k-th repair's"),
    Column('shortcuts', 'int', 'free-space connect chains merged in the found plan'),
    Column('plan_actions_before', 'int', 'actions of the found plan before the shortcuts'),
    Column('plan_actions', 'int', 'actions of the returned plan'),
    Column('path_length_before_m', 'float',
           "C-space length of the found plan's motions before the shortcuts [m]"),
    Column('path_length_m', 'float', "C-space length of the returned plan's motions [m]"),
    Column('executions', 'int', 'executions of the plan in pymunk (0 without a plan)'),
    Column('execution_successes', 'int', 'executions ending with the object between the fingers'),
    Column('execution_success_rate', 'float', 'execution_successes / executions'),
    Column('model_agreement', 'float', 'primitives_agreeing / primitives_checked'),
    Column('primitives_checked', 'int', 'executed primitives compared with the planner model'),
    Column('primitives_agreeing', 'int',
           'executed primitives whose predicted signature equals the sensed one'),
    Column('branches_taken', 'json', 'branch point node -> {child node: executions that took it}'),
    Column('execution_failures', 'json',
           'failure reason (executor error code or NOT_IN_GOAL) -> count'),
    Column('execution_wall_s', 'float', 'wall-clock time of all executions [s]'),
    Column('max_replans', 'int', 'replans allowed per execution (0 without --replan)'),
    Column('replan_time_budget_s', 'float', 'planning time budget of one replan [s, wall clock]; '
           'empty within an iteration budget'),
    Column('replan_iteration_budget', 'int',
           'planning iterations of one replan at most (--replan-iterations); empty: no limit'),
    Column('execution_successes_without_replan', 'int',
           'executions that succeeded without replanning (= the execution_successes of the same '
           'executions without --replan)'),
    Column('execution_success_rate_without_replan', 'float',
           'execution_successes_without_replan / executions'),
    Column('replanned_executions', 'int', 'executions that replanned at least once'),
    Column('replans', 'int', 'replans made over all executions'),
    Column('replans_succeeded', 'int', 'replans that found a plan'),
    Column('silent_failures', 'int',
           'executions the executor reported as succeeded with the true end pose outside the '
           'goal'),
    Column('replan_planning_s', 'float',
           'wall-clock time spent replanning over all executions [s]'),
    Column('trial_wall_s', 'float', 'wall-clock time of the whole trial [s]'),
    Column('error', 'str', 'the exception of a crashed trial'),
)
COLUMN_NAMES: tuple[str, ...] = tuple(column.name for column in COLUMNS)
_KINDS = {column.name: column.kind for column in COLUMNS}
#: The columns that identify a trial.
KEY_COLUMNS: tuple[str, ...] = ('scenario', 'planner', 'delta', 'seed', 'time_budget_s',
                                'particles', 'proprioception', 'contingent', 'replan', 'physics',
                                'budget_kind', 'iteration_budget', 'motion_noise')
#: Physics of the rows of files without the ``physics`` column: their executions ran in the
#: frictionless damper, the ``model`` preset.
LEGACY_PHYSICS = 'model'
#: What the planning budget counts (``--budget-kind``).
BUDGET_KINDS: tuple[str, ...] = ('wall', 'cpu', 'iterations')
#: Budget kind of the rows of files without the ``budget_kind`` column: they planned within
#: wall-clock time.
LEGACY_BUDGET_KIND = 'wall'
#: Columns that measure time: with an iteration budget, the only ones in which two runs of the
#: same trials differ.
TIMING_COLUMNS: tuple[str, ...] = ('planning_time_s', 'planning_cpu_s', 'first_solution_time_s',
                                   'execution_wall_s', 'replan_planning_s', 'trial_wall_s')
#: The columns the plots and the summary need (``replan``, ``physics``, ``budget_kind`` and
#: ``iteration_budget`` may be missing: files written before them).
REQUIRED_COLUMNS: tuple[str, ...] = (
    'scenario', 'planner', 'delta', 'seed', 'time_budget_s', 'particles', 'proprioception',
    'contingent', 'solved', 'status', 'planning_time_s', 'executions', 'execution_successes',
    'primitives_checked', 'primitives_agreeing')

TrialKey = tuple[str, str, float, int, float, int, bool, bool, bool, str, str, str]


def row_budget(row: dict[str, Any]) -> tuple[str, float]:
    """
    Return a row's planning budget as (kind, value).

    The value is in the kind's unit: seconds for ``wall`` and ``cpu``, iterations for
    ``iterations``.
    """
    kind = str(row.get('budget_kind') or LEGACY_BUDGET_KIND)
    if kind == 'iterations':
        return kind, float(int(row.get('iteration_budget') or 0))
    return kind, float(row['time_budget_s'])


def budget_label(kind: str, value: float) -> str:
    """Format a budget for people, e.g. ``60 s``, ``60 s CPU`` or ``2000 iterations``."""
    if kind == 'iterations':
        return f'{value:g} iterations'
    return f'{value:g} s' + (' CPU' if kind == 'cpu' else '')


def trial_key(row: dict[str, Any]) -> TrialKey:
    """
    Return the key of a parsed row (or of a trial's planned row).

    The budget is keyed by its value in its kind's unit (:func:`row_budget`) at the place of the
    time budget, and by its kind last.
    """
    kind, budget = row_budget(row)
    return (str(row['scenario']), str(row['planner']), float(row['delta']), int(row['seed']),
            budget, int(row['particles']), bool(row['proprioception']),
            bool(row['contingent']), bool(row.get('replan', False)),
            str(row.get('physics') or LEGACY_PHYSICS), kind, str(row.get('motion_noise') or ''))


def series_label(row: dict[str, Any]) -> str:
    """Return the planner with its options, e.g. ``rcerrt+proprioception+contingent+replan``."""
    label = str(row['planner'])
    if row.get('proprioception'):
        label += '+proprioception'
    if row.get('contingent'):
        label += '+contingent'
    if row.get('replan'):
        label += '+replan'
    if row.get('motion_noise'):
        label += f'+noise={row["motion_noise"]}'
    return label


def row_physics(row: dict[str, Any]) -> str:
    """Return the physics a row's executions ran in."""
    return str(row.get('physics') or LEGACY_PHYSICS)


def format_value(kind: str, value: Any) -> str:
    """One cell's text."""
    if kind == 'bool':
        return 'true' if value else 'false'
    if value is None:
        return ''
    if kind == 'float':
        number = float(value)
        return '' if math.isnan(number) else repr(number)
    if kind == 'int':
        return str(int(value))
    if kind == 'json':
        return json.dumps(value, separators=(',', ':'), sort_keys=True)
    return str(value)


def parse_value(kind: str, text: str) -> Any:
    """
    One cell's value.

    Raises:
        ValueError: when the text does not fit the kind.
    """
    if kind == 'bool':
        if text.lower() not in ('true', 'false'):
            raise ValueError(f'expected true or false, got {text!r}')
        return text.lower() == 'true'
    if kind == 'float':
        return math.nan if text == '' else float(text)
    if kind == 'int':
        return 0 if text == '' else int(text)
    if kind == 'json':
        return {} if text == '' else json.loads(text)
    return text


def format_row(row: dict[str, Any]) -> dict[str, str]:
    """Return a result row as CSV cells (missing columns empty)."""
    return {name: format_value(_KINDS[name], row.get(name)) for name in COLUMN_NAMES}


@dataclass
class ResultsFile:
    """
    The parsed content of a results CSV.

    Attributes:
        header: The header as found.
        rows: Well-formed rows, parsed, in file order.
        malformed: Line numbers of rows that could not be parsed (e.g. cut by an interruption).
        ends_with_newline: Whether the file ends with a line break.
    """

    header: list[str]
    rows: list[dict[str, Any]]
    malformed: list[int]
    ends_with_newline: bool


def read_results(path: str | os.PathLike, strict: bool = False) -> ResultsFile:
    """
    Read a results CSV.

    Args:
        path: The file.
        strict: Require exactly the current columns (to append to it); otherwise only
            :data:`REQUIRED_COLUMNS` (to plot or summarise it).

    Returns:
        The :class:`ResultsFile`.

    Raises:
        BenchmarkError: when the file cannot be read or its header does not fit.
    """
    try:
        text = Path(path).read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as error:
        raise BenchmarkError(f'cannot read results file {path}: {error}') from None
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if header is None:
        raise BenchmarkError(f'{path}: empty results file (no header)')
    if strict and tuple(header) != COLUMN_NAMES:
        raise BenchmarkError(f"{path}: its columns differ from this harness's ({len(header)} vs "
                             f'{len(COLUMN_NAMES)}; first difference at '
                             f'{_first_difference(header, COLUMN_NAMES)!r}); write to another '
                             '--out')
    missing = [name for name in REQUIRED_COLUMNS if name not in header]
    if missing:
        raise BenchmarkError(
            f'{path}: not a benchmark results file (missing columns: {", ".join(missing)})')
    rows, malformed = [], []
    for cells in reader:
        line = reader.line_num
        if not cells:
            continue
        if len(cells) != len(header):
            malformed.append(line)
            continue
        try:
            rows.append({name: parse_value(_KINDS.get(name, 'str'), cell) for name,
                         cell in zip(header, cells)})
        except ValueError as error:
            _LOG.debug('%s:%d: %s', path, line, error)
            malformed.append(line)
    if malformed:
        _LOG.warning('%s: %d malformed row(s) ignored (lines %s)', path, len(malformed),
                     ', '.join(str(n) for n in malformed[:10]))
    return ResultsFile(header, rows, malformed, text.endswith('\n'))


def _first_difference(found: Sequence[str], expected: Sequence[str]) -> str:
    for a, b in zip(found, expected):
        if a != b:
            return a
    return found[len(expected)] if len(found) > len(expected) else expected[len(found)]


def latest_rows(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per trial key, the last one written, in order of first appearance."""
    latest: dict[TrialKey, dict[str, Any]] = {}
    for row in rows:
        latest[trial_key(row)] = row
    return list(latest.values())


def finished_keys(rows: Iterable[dict[str, Any]]) -> set[TrialKey]:
    """Keys whose last row is a finished trial (not a crash)."""
    return {trial_key(row) for row in latest_rows(rows) if row['status'] != 'error'}


class ResultsWriter:
    """
    Appends result rows to a CSV, one flushed (and fsynced) line per row.

    Args:
        path: The CSV file; created with a header when it does not exist or is empty.
        rows: With ``rewrite``, the well-formed rows to keep.
        rewrite: Rewrite the file first with the header and ``rows`` (drops malformed lines,
            or starts a fresh file when ``rows`` is empty).

    Raises:
        BenchmarkError: when the file cannot be written.
    """

    def __init__(self, path: str | os.PathLike, rows: Sequence[dict[str, Any]] = (),
                 rewrite: bool = False) -> None:
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if rewrite or not self.path.exists() or self.path.stat().st_size == 0:
                temporary = self.path.with_name(self.path.name + '.tmp')
                with temporary.open('w', encoding='utf-8', newline='') as stream:
                    writer = csv.DictWriter(stream, fieldnames=COLUMN_NAMES, lineterminator='\n')
                    writer.writeheader()
                    for row in rows:
                        writer.writerow(format_row(row))
                os.replace(temporary, self.path)
            self._stream = self.path.open('a', encoding='utf-8', newline='')
        except OSError as error:
            raise BenchmarkError(f'cannot write results file {self.path}: {error}') from None
        self._writer = csv.DictWriter(self._stream, fieldnames=COLUMN_NAMES, lineterminator='\n')

    def write(self, row: dict[str, Any]) -> None:
        """Append one row and push it to the disk."""
        self._writer.writerow(format_row(row))
        self._stream.flush()
        os.fsync(self._stream.fileno())

    def close(self) -> None:
        """Close the file."""
        self._stream.close()

    def __enter__(self) -> 'ResultsWriter':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
