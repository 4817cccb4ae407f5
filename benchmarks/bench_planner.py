"""
Planning time and success of CERRT and R-CERRT on a scenario, over seeds and deltas.

Run: ``.venv/bin/python benchmarks/bench_planner.py --deltas 0.7 --seeds 10 --time-budget 60
[--jobs 2 | --workers 2]`` Prints one line per run (wall and CPU time of the planning) and a
summary per (planner, delta): success rate, median and max time. The budget is wall clock: on a
shared machine compare the CPU times. The full evaluation with executions is ``python -m rcerrt_ros
bench``.
"""

from __future__ import annotations

import argparse
import contextlib
import multiprocessing
import statistics
import time

from rcerrt_ros.planning.parallel import make_parallel_planner
from rcerrt_ros.planning.problem import Problem, Termination
from rcerrt_ros.planning.scenario import BeliefSpec, load_scenario, resolve_scenario_path


def run(job: tuple) -> tuple[str, float, int, bool, float, dict]:
    """Plan once; return (planner, delta, seed, solved, time, statistics)."""
    scenario_name, planner_name, delta, seed, budget, particles, options, workers = job
    scenario = load_scenario(resolve_scenario_path(scenario_name))
    std = scenario.start.std.copy()
    std[2] = delta
    scenario = scenario.with_start(BeliefSpec(scenario.start.mean, std,
                                              particles or scenario.start.particles,
                                              scenario.start.truncation))
    scenario = scenario.with_planner(**options)
    planner = make_parallel_planner(planner_name, Problem(scenario, seed=seed), seed=seed,
                                    workers=workers)
    cpu = time.process_time()
    status = planner.solve(Termination(time_budget=budget))
    statistics_ = planner.statistics.to_dict()
    # With racing workers, their CPU (in the workers' processes) counts too.
    statistics_['cpu'] = time.process_time() - cpu + getattr(planner, 'cpu_time', 0.0)
    return planner_name, delta, seed, bool(status), planner.statistics.planning_time, statistics_


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenario', default='grasp')
    parser.add_argument('--planners', default='rcerrt')
    parser.add_argument('--deltas', default='0.7')
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--time-budget', type=float, default=60.0)
    parser.add_argument('--particles', type=int, default=None)
    parser.add_argument('--jobs', type=int, default=1,
                        help='runs at a time (one when --workers > 1)')
    parser.add_argument('--workers', type=int, default=1,
                        help='racing planner instances per run (rcerrt_ros.planning.parallel)')
    parser.add_argument('--proprioception', action='store_true',
                        help='signatures carry the travelled distance')
    parser.add_argument('--contingent', action='store_true', help='allow contingent branches')
    args = parser.parse_args()
    options = {'proprioception': args.proprioception, 'contingent_branches': args.contingent}
    jobs = [(args.scenario, p, float(d), s, args.time_budget, args.particles, options,
             args.workers)
            for p in args.planners.split(',') for d in args.deltas.split(',')
            for s in range(args.seeds)]
    if args.workers > 1 and args.jobs > 1:
        parser.error('--workers > 1 needs --jobs 1 (the racing instances already use the cores)')
    results = []
    # One job runs in this process: the racing planner's workers cannot start from a pool's
    # daemons.
    with multiprocessing.Pool(args.jobs) if args.jobs > 1 else contextlib.nullcontext() as pool:
        for result in (pool.imap_unordered(run, jobs) if pool is not None else map(run, jobs)):
            planner, delta, seed, solved, seconds, stats = result
            print(f'{planner:7s} delta={delta:<5} seed={seed:<3} solved={solved!s:5s} '
                  f'time={seconds:7.2f} s cpu={stats["cpu"]:7.2f} s '
                  f'iterations={stats["iterations"]} nodes={stats["tree_nodes"]} '
                  f'splits={stats["splits"]} merges={stats["merges"]} '
                  f'branch_points={stats["branch_points"]}', flush=True)
            results.append(result)
    print(f'\nsummary ({args.scenario}, budget {args.time_budget} s, {args.jobs} jobs, '
          f'{args.workers} workers, options {options}):')
    for planner in args.planners.split(','):
        for delta in (float(d) for d in args.deltas.split(',')):
            rows = [r for r in results if r[0] == planner and r[1] == delta]
            solved = [r[4] for r in rows if r[3]]
            times = [r[4] if r[3] else float('inf') for r in rows]
            print(f'  {planner:7s} delta {delta:<5} success {len(solved)}/{len(rows)}  median '
                  f'time {statistics.median(times):.2f} s  solved-time max '
                  f'{max(solved, default=float("nan")):.2f} s')


if __name__ == '__main__':
    main()
