"""
How much a planning trial's iterations depend on the machine's load, per budget kind.

Run: ``AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/bench_budget_kinds.py
[--repeat 2] [--budget 2] [--out benchmarks/results/core-budget-kinds.txt]``

One trial (CERRT, delta 1.5, seed 0, 20 particles: it never solves, so its budget ends it) with a
wall-clock and with a CPU-time budget of ``--budget`` seconds, alone and beside a busy loop on
every core, ``--repeat`` times each. Printed per run: status, iterations, planning wall and CPU
time. An iteration budget gives the same iterations whatever the load
(``test/core/test_bench_budget.py``); this shows how far the two time budgets are from that.
"""

from __future__ import annotations

import argparse
import io
import os
from pathlib import Path
import subprocess
import sys
import tempfile

from bench_engine import header
from rcerrt_ros.evaluation.harness import BenchmarkConfig, run_benchmark
from rcerrt_ros.evaluation.results import read_results


def run_once(kind: str, budget: float, loaded: bool) -> dict:
    """Run the trial, beside busy loops when ``loaded``; return its row."""
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
            for _ in range(os.cpu_count() or 1)] if loaded else []
    try:
        with tempfile.TemporaryDirectory() as folder:
            out = Path(folder) / 'results.csv'
            config = BenchmarkConfig(planners=('cerrt',), deltas=(1.5,), seeds=1, executions=0,
                                     particles=20, budget_kind=kind, time_budget=budget)
            run_benchmark(config, out, progress_stream=io.StringIO())
            [row] = read_results(out).rows
    finally:
        for process in busy:
            process.kill()
            process.wait()
    return row


def main() -> None:
    """Run every kind alone and loaded, print and record the rows."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=2, help='runs of every setting')
    parser.add_argument('--budget', type=float, default=2.0, help='time budget [s]')
    parser.add_argument('--out', type=Path, default=None, help='append the record to this file')
    args = parser.parse_args()
    lines = [header(' '.join(['.venv/bin/python', *sys.argv]))]
    for kind in ('wall', 'cpu'):
        for _ in range(args.repeat):
            for loaded in (False, True):
                row = run_once(kind, args.budget, loaded)
                where = 'beside busy loops' if loaded else 'alone'
                lines.append(f'{kind:4s} {where:17s} {row["status"]:8s} iterations '
                             f'{row["iterations"]:4d}  planning {row["planning_time_s"]:5.2f} s '
                             f'wall, {row["planning_cpu_s"]:5.2f} s CPU')
                print(lines[-1], flush=True)
    if args.out is not None:
        with args.out.open('a', encoding='utf-8') as record:
            record.write('\n'.join(lines) + '\n\n')


if __name__ == '__main__':
    main()
