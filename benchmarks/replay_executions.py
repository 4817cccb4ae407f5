r"""
Record planning runs and in-process executions, and replay them: a check that a change keeps both.

Within iteration budgets a trial's plan, replans and executions are the same wherever they run
(see ``replay_trial.py``), so a change meant to keep the planner's trees and the executions (a
refactoring) must reproduce a recording made before it. Run from the repository root::

    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/replay_executions.py \
        record cases.json [--seeds 10] [--first-seed 0] [--iterations 800] [--executions 3]
    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/replay_executions.py replay cases.json

``record`` plans the default scenario with R-CERRT at delta 0.7 for each planner seed (``--seeds``
of them from ``--first-seed``) within
``--iterations`` (one case per seed: status, iterations, tree size and the plan's JSON), then runs
``--executions`` executions of every plan found in each of the physics ``realistic`` (with up to
one replan within 300 iterations), ``model`` and ``rough`` (one case per execution: its whole
trace without the wall-clock and planning times). ``replay`` does the same again and prints how
many cases differ; floats are compared within 1e-9. Exit status 1 when any case differs.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import json
import math
from pathlib import Path
import re
import sys
import time
from typing import Any, Iterator

from rcerrt_ros.evaluation.trial import TrialSpec
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path

#: The physics of the executions, and the replans allowed in each.
PHYSICS = (('realistic', 1), ('model', 0), ('rough', 0))
#: Iteration budget of one replan.
REPLAN_ITERATIONS = 300
#: Largest difference of two floats taken as the same.
TOLERANCE = 1e-9


#: The wall-clock planning time at the end of a replan's message.
_PLANNING_TIME = re.compile(r' in \d+\.\d+ s$')


def _without_wall_times(trace: dict[str, Any]) -> dict[str, Any]:
    """Return a trace's dict without what depends on the machine: wall and planning times."""
    trace = json.loads(json.dumps(trace))
    trace['outcome'].pop('wall_time', None)
    for entry in trace.get('replans', []):
        entry.pop('planning_time', None)
        entry['message'] = _PLANNING_TIME.sub('', entry['message'])
    for entry in trace.get('executor_log', []):
        if entry['kind'] == 'replanned':
            entry['message'] = _PLANNING_TIME.sub('', entry['message'])
    return trace


def _plan_without_times(case: dict[str, Any]) -> dict[str, Any]:
    """Return a planning case without its plan's wall-clock times (``*_time`` statistics)."""
    case = json.loads(json.dumps(case))
    if case['plan'] is not None:
        statistics = case['plan']['statistics']
        for key in [key for key in statistics if key.endswith('_time')]:
            del statistics[key]
    return case


def cases(seeds: int, iterations: int, executions: int,
          first_seed: int = 0) -> Iterator[tuple[str, dict[str, Any]]]:
    """Yield (case name, recorded outcome) for every planning run and execution, in order."""
    path = str(resolve_scenario_path('grasp').resolve())
    base = load_scenario(path)
    for seed in range(first_seed, first_seed + seeds):
        spec = TrialSpec(path, base.name, 'rcerrt', 0.7, seed, None, executions,
                         base.start.particles, budget_kind='iterations',
                         iteration_budget=iterations)
        scenario = spec.make_scenario()
        planner = spec.make_planner(scenario)
        status = planner.solve(spec.termination())
        plan = planner.plan() if status else None
        yield f'plan seed {seed}', _plan_without_times({
            'status': status.value, 'iterations': planner.statistics.iterations,
            'tree_nodes': planner.statistics.tree_nodes,
            'plan': plan.to_dict() if plan is not None else None})
        if plan is None:
            continue
        for physics, max_replans in PHYSICS:
            variant = replace(spec, physics=physics, max_replans=max_replans,
                              replan_iterations=REPLAN_ITERATIONS if max_replans else None)
            for index, result in enumerate(variant.run_executions(plan, scenario, executions)):
                yield (f'execution seed {seed} {physics} {index}',
                       _without_wall_times(result.trace.to_dict()))


def differences(recorded: Any, replayed: Any, where: str = '') -> list[str]:
    """Return where two JSON values differ (floats within :data:`TOLERANCE`)."""
    if isinstance(recorded, dict) and isinstance(replayed, dict):
        if recorded.keys() != replayed.keys():
            return [f'{where}: keys {sorted(recorded.keys() ^ replayed.keys())}']
        return [d for key in recorded for d in differences(recorded[key], replayed[key],
                                                           f'{where}.{key}')]
    if isinstance(recorded, list) and isinstance(replayed, list):
        if len(recorded) != len(replayed):
            return [f'{where}: {len(recorded)} items, replayed {len(replayed)}']
        return [d for index, (a, b) in enumerate(zip(recorded, replayed))
                for d in differences(a, b, f'{where}[{index}]')]
    if isinstance(recorded, float) or isinstance(replayed, float):
        same = (isinstance(replayed, (int, float)) and isinstance(recorded, (int, float))
                and (math.isclose(recorded, replayed, rel_tol=0.0, abs_tol=TOLERANCE)
                     or (math.isnan(recorded) and math.isnan(replayed))))
        return [] if same else [f'{where}: {recorded!r}, replayed {replayed!r}']
    return [] if recorded == replayed else [f'{where}: {recorded!r}, replayed {replayed!r}']


def main() -> int:
    """Record or replay; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('mode', choices=('record', 'replay'))
    parser.add_argument('path', type=Path)
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--first-seed', type=int, default=0)
    parser.add_argument('--iterations', type=int, default=800)
    parser.add_argument('--executions', type=int, default=3)
    args = parser.parse_args()
    started = time.perf_counter()
    if args.mode == 'record':
        recorded = {'seeds': args.seeds, 'first_seed': args.first_seed,
                    'iterations': args.iterations, 'executions': args.executions, 'cases': {}}
        for name, outcome in cases(args.seeds, args.iterations, args.executions,
                                   args.first_seed):
            recorded['cases'][name] = outcome
            print(f'recorded {name}', flush=True)
        args.path.write_text(json.dumps(recorded), encoding='utf-8')
        print(f'{len(recorded["cases"])} cases in {time.perf_counter() - started:.0f} s')
        return 0
    recorded = json.loads(args.path.read_text(encoding='utf-8'))
    differing, count = 0, 0
    replayed = cases(recorded['seeds'], recorded['iterations'], recorded['executions'],
                     recorded.get('first_seed', 0))
    for name, outcome in replayed:
        count += 1
        expected = recorded['cases'].get(name)
        if expected is not None:
            expected = (_without_wall_times(expected) if name.startswith('execution')
                        else _plan_without_times(expected))
        found = differences(expected, outcome, name)
        if found:
            differing += 1
            print(f'{name} differs: {"; ".join(found[:3])}', flush=True)
    missing = len(recorded['cases']) - count
    print(f'{count} cases replayed: {differing} differ, {missing} recorded cases not replayed '
          f'({time.perf_counter() - started:.0f} s)')
    return 1 if differing or missing else 0


if __name__ == '__main__':
    sys.exit(main())
