r"""
The executor's ``accept_unloaded`` against its strict default, on the same plans and starts.

For every seed the trial's plan is made within an iteration budget (the same plan under any
load), and each execution runs twice from the same true start with the same noise: with the
executor's defaults and with ``accept_unloaded`` (a signature that lacks expected contacts of
pads sensing nothing at all is accepted). Prints one line per execution and the totals; with
``--out`` also a CSV.

Run from the repository root::

    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/bench_accept_unloaded.py \
        --seeds 8 --iterations 4000 --executions 4 [--scenario grasp] [--physics realistic]
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import replace
from pathlib import Path

from rcerrt_ros.evaluation.trial import trial_executions, TrialSpec
from rcerrt_ros.execution.executor import ExecutorConfig
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path
from rcerrt_ros.sim.physics import DEFAULT_PHYSICS

FIELDS = ('seed', 'iterations', 'status', 'plan_nodes', 'predicted_success', 'execution',
          'accept_unloaded', 'success', 'error_code', 'silent_failure')


def compare_seed(spec: TrialSpec) -> list[dict]:
    """Plan ``spec``'s trial and run its executions strict and with accept_unloaded."""
    scenario = spec.make_scenario()
    planner = spec.make_planner(scenario)
    status = planner.solve(spec.termination())
    row = {'seed': spec.seed, 'iterations': planner.statistics.iterations,
           'status': status.value}
    if not status:
        return [row]
    plan = planner.plan()
    row.update(plan_nodes=len(plan.nodes),
               predicted_success=planner.statistics.predicted_success)
    rows = []
    for accept in (False, True):
        config = replace(ExecutorConfig.from_scenario(scenario), accept_unloaded=accept)
        for index, result in enumerate(trial_executions(
                plan, scenario, spec.seed, spec.executions, physics=spec.physics,
                config=config)):
            rows.append(dict(row, execution=index, accept_unloaded=accept,
                             success=result.success, error_code=result.error_code.name,
                             silent_failure=not result.success and not result.error_code.value))
    return sorted(rows, key=lambda r: (r['execution'], r['accept_unloaded']))


def main() -> None:
    """Run the comparison and print it."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenario', default='grasp')
    parser.add_argument('--seeds', type=int, default=8)
    parser.add_argument('--first-seed', type=int, default=0)
    parser.add_argument('--delta', type=float, default=0.7)
    parser.add_argument('--iterations', type=int, default=4000)
    parser.add_argument('--executions', type=int, default=4)
    parser.add_argument('--physics', default=DEFAULT_PHYSICS)
    parser.add_argument('--out', type=Path, default=None, help='also write the rows as CSV')
    args = parser.parse_args()
    path = str(resolve_scenario_path(args.scenario).resolve())
    base = load_scenario(path)
    rows: list[dict] = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        spec = TrialSpec(path, base.name, 'rcerrt', args.delta, seed, None, args.executions,
                         base.start.particles, physics=args.physics, budget_kind='iterations',
                         iteration_budget=args.iterations)
        for row in compare_seed(spec):
            rows.append(row)
            print(', '.join(f'{key} {row[key]}' for key in FIELDS if key in row), flush=True)
    for accept in (False, True):
        runs = [r for r in rows if r.get('accept_unloaded') is accept]
        print(f'accept_unloaded {accept}: {sum(r["success"] for r in runs)}/{len(runs)} '
              f'succeeded, {sum(r["silent_failure"] for r in runs)} silent failures')
    if args.out is not None:
        with open(args.out, 'w', newline='', encoding='utf-8') as stream:
            writer = csv.DictWriter(stream, fieldnames=FIELDS)
            writer.writeheader()
            writer.writerows(rows)


if __name__ == '__main__':
    main()
