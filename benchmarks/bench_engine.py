"""
The Dask engine of ``bench`` against its local process pool, on the same grid.

Run: ``AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/bench_engine.py [--repeat 2]
[--iterations 40] [--out benchmarks/results/core-engine.txt]``

The grid is 12 trials (cerrt and rcerrt, deltas 0.01 and 0.7, seeds 0 to 2, 20 particles, one
execution per plan) with an iteration budget, so every run does the same work and the rows of
all runs are checked to be equal (timing columns aside). Each repetition runs, back to back:
``--jobs 2`` (local pool), ``--engine dask`` with 2 local workers, and with 1 worker. Printed:

* the wall time of each run, and its median per setting; the ratio engine / local pool;
* the per-trial overhead of each run: ``(slots x wall time - sum of trial_wall_s) / trials``,
  the time a slot (a process or a worker) spends on anything but running a trial (starting a
  process, importing, scheduling, waiting at the end);
* the start of a local cluster of 2 workers, and the round trip of a no-op task on a warm
  cluster (one task at a time, then 200 at once);
* the speed-up of the engine from 1 to 2 workers.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import io
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

from rcerrt_ros.evaluation.engine import dask_client
from rcerrt_ros.evaluation.harness import BenchmarkConfig, run_benchmark
from rcerrt_ros.evaluation.results import read_results, TIMING_COLUMNS, trial_key

GRID = BenchmarkConfig(planners=('cerrt', 'rcerrt'), deltas=(0.01, 0.7), seeds=3, executions=1,
                       particles=20, jobs=2, budget_kind='iterations', iterations=40)
SETTINGS = (('local pool, --jobs 2', 'local', 2), ('dask, 2 local workers', 'dask', 2),
            ('dask, 1 local worker', 'dask', 1))


def noop(value: int) -> int:
    """Return ``value``: a task that does nothing."""
    return value


def comparable(path: Path) -> list[tuple]:
    """Return the rows of a CSV without their timing columns, sorted by trial."""
    rows = read_results(path, strict=True).rows
    return sorted((repr(trial_key(row)),
                   repr(sorted((k, repr(v)) for k, v in row.items() if k not in TIMING_COLUMNS)))
                  for row in rows)


def run_grid(config: BenchmarkConfig, folder: Path, name: str) -> tuple[float, float, Path]:
    """Run the grid; (wall time [s], per-trial overhead [s], the CSV)."""
    out = folder / f'{name}.csv'
    run = run_benchmark(config, out, overwrite=True, progress_stream=io.StringIO())
    busy = sum(row['trial_wall_s'] for row in run.new_rows)
    overhead = (config.jobs * run.wall_time - busy) / len(run.new_rows)
    return run.wall_time, overhead, out


def task_round_trips(count: int = 200) -> tuple[float, float, float]:
    """(cluster start [s], one no-op task at a time [ms, median], 200 at once [ms per task])."""
    started = time.perf_counter()
    with dask_client(2) as client:
        start = time.perf_counter() - started
        client.submit(noop, -1, pure=False).result()  # the workers import the function once
        single = []
        for index in range(50):
            begun = time.perf_counter()
            client.submit(noop, index, pure=False).result()
            single.append(time.perf_counter() - begun)
        begun = time.perf_counter()
        client.gather([client.submit(noop, index, pure=False) for index in range(count)])
        batch = (time.perf_counter() - begun) / count
    return start, 1000 * statistics.median(single), 1000 * batch


def header(command: str) -> str:
    """Return the first line of a record: when, where, under which load, at which commit."""
    commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True,
                            text=True, check=False).stdout.strip() or 'unknown'
    load = ', '.join(f'{value:.1f}' for value in os.getloadavg())
    return (f'# {time.strftime("%Y-%m-%d %H:%M", time.gmtime())} UTC {os.uname().machine}, '
            f'{os.cpu_count()} cores, load average {load}, commit {commit}; command: {command}')


def main() -> None:
    """Run the settings back to back, print and record the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=2, help='runs of every setting')
    parser.add_argument('--iterations', type=int, default=40, help='iteration budget per trial')
    parser.add_argument('--out', type=Path, default=None, help='append the record to this file')
    args = parser.parse_args()
    grid = replace(GRID, iterations=args.iterations)
    lines = [header(' '.join(['.venv/bin/python', *sys.argv]))]
    walls: dict[str, list[float]] = {name: [] for name, _, _ in SETTINGS}
    reference = None
    with tempfile.TemporaryDirectory() as folder:
        for repetition in range(args.repeat):
            for name, engine, jobs in SETTINGS:
                wall, overhead, out = run_grid(replace(grid, engine=engine, jobs=jobs),
                                               Path(folder), f'{engine}{jobs}-{repetition}')
                rows = comparable(out)
                reference = rows if reference is None else reference
                walls[name].append(wall)
                lines.append(f'run {repetition}  {name:22s} wall {wall:6.1f} s  per-trial '
                             f'overhead {1000 * overhead:6.0f} ms  rows equal to the first run: '
                             f'{rows == reference}')
                print(lines[-1], flush=True)
    median = {name: statistics.median(values) for name, values in walls.items()}
    local, two, one = (median[name] for name, _, _ in SETTINGS)
    start, single, batch = task_round_trips()
    medians = ', '.join(f'{name} {value:.1f} s' for name, value in median.items())
    lines += [f'median wall time: {medians}',
              f'engine / local pool (2 workers against --jobs 2): {two / local:.2f}',
              f'speed-up of the engine from 1 to 2 workers: {one / two:.2f}',
              f'local cluster of 2 workers: start {start:.1f} s; no-op task round trip '
              f'{single:.1f} ms one at a time, {batch:.2f} ms per task 200 at once']
    for line in lines[-4:]:
        print(line)
    if args.out is not None:
        with args.out.open('a', encoding='utf-8') as record:
            record.write('\n'.join(lines) + '\n\n')


if __name__ == '__main__':
    main()
