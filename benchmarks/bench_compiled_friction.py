"""
Benchmark: the planner's friction solve compiled with numba against its numpy reference.

Run from the repository root::

    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python -P benchmarks/bench_compiled_friction.py \
        [--seeds 0,1,2,3,4] [--iterations 1500] [--calls 300]

Two figures:

1. *one solve*: :meth:`Projection.with_friction
   <rcerrt_ros.planning.projection.Projection.with_friction>` on 30 particles with 4 contact
   slots each, friction 0.3 (microseconds per call, each way);
2. *planning*: R-CERRT on the default scenario (delta 0.7) for each seed within the iteration
   budget, once with the numpy solve and once compiled, in this process one after the other: CPU
   seconds each, their ratio, and whether the two runs made the same plan (statistics counts and
   the plan JSON, timings aside).

The compiled code is loaded from numba's cache (``make install`` fills it) before the timings.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from rcerrt_ros.planning import compiled_friction, projection
from rcerrt_ros.planning.planner import make_planner
from rcerrt_ros.planning.problem import iterations, Problem
from rcerrt_ros.planning.projection import Projection
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path
from rcerrt_ros.testing.contact_rows import random_contact_rows


def time_one_solve(calls: int) -> tuple[float, float]:
    """Return the microseconds per ``with_friction`` call, numpy and compiled."""
    rng = np.random.default_rng(0)
    count, slots = 30, 4
    rows = random_contact_rows(rng, count, slots)
    desired = rng.normal(0.0, 0.01, (count, 3))
    mu = np.full(count, 0.3)
    figures = []
    for compiled in (False, True):
        solver = Projection(0.5, compiled=compiled)
        started = time.perf_counter()
        for _ in range(calls):
            solver.with_friction(desired, rows, rows.gaps, mu, None)
        figures.append((time.perf_counter() - started) / calls * 1e6)
    return figures[0], figures[1]


def plan_once(seed: int, budget: int, compiled: bool) -> tuple[float, dict, str]:
    """Plan ``seed`` within ``budget`` iterations; return CPU seconds, statistics, plan JSON."""
    installed = projection.NUMBA_INSTALLED
    projection.NUMBA_INSTALLED = compiled
    try:
        scenario = load_scenario(resolve_scenario_path('grasp'))
        planner = make_planner('rcerrt', Problem(scenario, seed=seed), seed=seed)
    finally:
        projection.NUMBA_INSTALLED = installed
    started = time.process_time()
    status = planner.solve(iterations(budget))
    cpu = time.process_time() - started
    # The wall-clock statistics (``*_time``) are the only ones two runs of one seed differ in.
    counts = {k: v for k, v in planner.statistics.to_dict().items() if not k.endswith('_time')}
    plan = ''
    if status:
        data = json.loads(planner.plan().to_json())
        data.pop('statistics', None)
        plan = json.dumps(data, sort_keys=True)
    return cpu, counts, plan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seeds', default='0,1,2,3,4', help='planner seeds, comma-separated')
    parser.add_argument('--iterations', type=int, default=1500, help='iteration budget per run')
    parser.add_argument('--calls', type=int, default=300, help='calls of the one-solve figure')
    args = parser.parse_args()
    compiled_friction.warm_up()
    numpy_us, compiled_us = time_one_solve(args.calls)
    print(f'one solve (30 particles, 4 slots): numpy {numpy_us:.0f} us, compiled '
          f'{compiled_us:.0f} us ({numpy_us / compiled_us:.1f} x)')
    print('seed | iterations | numpy CPU [s] | compiled CPU [s] | numpy / compiled | same plan')
    totals = [0.0, 0.0]
    for seed in (int(text) for text in args.seeds.split(',')):
        numpy_cpu, numpy_counts, numpy_plan = plan_once(seed, args.iterations, False)
        compiled_cpu, compiled_counts, compiled_plan = plan_once(seed, args.iterations, True)
        totals[0] += numpy_cpu
        totals[1] += compiled_cpu
        same = numpy_counts == compiled_counts and numpy_plan == compiled_plan
        print(f'{seed} | {numpy_counts["iterations"]} | {numpy_cpu:.1f} | {compiled_cpu:.1f} | '
              f'{numpy_cpu / compiled_cpu:.2f} | {"yes" if same else "NO"}', flush=True)
    print(f'all | | {totals[0]:.1f} | {totals[1]:.1f} | {totals[0] / totals[1]:.2f} |')


if __name__ == '__main__':
    main()
