"""
How promptly a cancel stops planning: in the core, and through the planner node's action over DDS.

Core: a planner (``rcerrt`` and ``cerrt``, the grasp at delta 0.7, which neither solves quickly)
runs in this process; after a random delay (0.2 to 2 s) another thread sets the termination's
cancel flag; measured is the time from setting the flag to ``solve()`` returning ``CANCELED`` (at
most one iteration, since the flag is checked before each).

Node: the installed ``planner`` runs as a process; a ComputePlan goal (the same problem) is sent,
and after its first feedback and a random delay a cancel is requested; measured is the time from
the cancel request to the arrival of the CANCELED result at the client (DDS both ways included).

Run (from the repo root, after ``make install``)::

    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/bench_plan_cancel.py [--core-runs 20]
    [--node-runs 10]
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import tempfile
import threading
import time

from rcerrt_ros.testing import ros_harness


def _summary(label: str, values: list[float]) -> str:
    if not values:
        return f'{label}: no cancels measured'
    ordered = sorted(values)
    p90 = ordered[min(len(ordered) - 1, int(round(0.9 * (len(ordered) - 1))))]
    return (f'{label}: {len(values)} cancels; cancel to stop median '
            f'{statistics.median(values) * 1e3:.1f} ms, p90 {p90 * 1e3:.1f} ms, max '
            f'{max(values) * 1e3:.1f} ms')


def core_latencies(runs: int, rng: random.Random) -> dict[str, list[float]]:
    """Cancel-flag-to-return times [s] of each planner in this process."""
    from rcerrt_ros.planning.planner import make_planner
    from rcerrt_ros.planning.problem import PlannerStatus, Problem, Termination
    from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path

    scenario = load_scenario(resolve_scenario_path('grasp'))
    latencies: dict[str, list[float]] = {'rcerrt': [], 'cerrt': []}
    for run in range(runs):
        for name, values in latencies.items():
            planner = make_planner(name, Problem(scenario, seed=run + 1), seed=run + 1)
            flag = threading.Event()
            termination = Termination(time_budget=60.0, cancel=flag)
            canceled_at: list[float] = []

            def cancel() -> None:
                canceled_at.append(time.monotonic())
                flag.set()

            timer = threading.Timer(rng.uniform(0.2, 2.0), cancel)
            timer.start()
            status = planner.solve(termination)
            returned = time.monotonic()
            timer.join()
            if status is PlannerStatus.CANCELED:
                values.append(returned - canceled_at[0])
    return latencies


def node_latencies(runs: int, rng: random.Random) -> list[float]:
    """Cancel-request-to-result times [s] through the planner node's action."""
    from rcerrt_msgs.action import ComputePlan
    from rcerrt_ros.commander import RcerrtCommander
    import rclpy

    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(ros_harness.pick_free_domain_id()))
    latencies: list[float] = []
    with tempfile.TemporaryDirectory() as logs, \
            ros_harness.NodeProcess.for_executable('planner', log_dir=logs) as planner:
        rclpy.init()
        node = RcerrtCommander('cancel_bench', check=planner.check_running)
        try:
            node.wait_until_ready(60.0, executor=False)
            for run in range(runs):
                task = node.compute_plan(time_budget=120.0, planner=('rcerrt', 'cerrt')[run % 2],
                                         seed=run + 1)
                node.spin_until(lambda: task.feedback, 30.0, 'first feedback')
                delay_end = time.monotonic() + rng.uniform(0.2, 2.0)
                node.spin_until(lambda: time.monotonic() >= delay_end, 5.0, 'the delay')
                asked = time.monotonic()
                node.cancel_task(task)
                node.wait_for_task(task, 30.0)
                if (task.result is not None
                        and task.result.error_code == ComputePlan.Result.CANCELED):
                    latencies.append(time.monotonic() - asked)
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
    return latencies


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--core-runs', type=int, default=20,
                        help='cancels per planner in the core')
    parser.add_argument('--node-runs', type=int, default=10, help='cancels through the node')
    parser.add_argument('--seed', type=int, default=7, help='seed of the random cancel delays')
    args = parser.parse_args()
    rng = random.Random(args.seed)
    for name, values in core_latencies(args.core_runs, rng).items():
        print(_summary(f'core {name}', values), flush=True)
    if args.node_runs:
        print(_summary('node action over DDS (cancel request to CANCELED result)',
                       node_latencies(args.node_runs, rng)))


if __name__ == '__main__':
    main()
