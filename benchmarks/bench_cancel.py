"""
Cancel and pre-emption latency of the executor, over DDS with gripper_sim.

Starts the installed ``gripper_sim`` (real time, ``/clock``, ground truth at 500 Hz) and
``executor`` (on ``/clock``), then ``--runs`` times: sends a free-space connect of 0.3 m (up and
down in turn, so the gripper stays in free space), waits until it has moved for 0.3 s of wall time
and then either cancels it or (every other run) sends the next goal, which pre-empts it. Measured
on the wall clock from the cancel request (or the new goal) being sent:

* the zero twist arriving on ``/gripper/cmd_vel`` (for a pre-emption: the zero twist between the
  two goals);
* the cancel response, and the goal's result (CANCELED / PREEMPTED);
* for a cancel, the simulated gripper standing still: the stamp of the first ground-truth sample
  from which on its speed stays below 1 mm/s, less the simulated time (``/clock``, real time) at
  the request; the tracking's deceleration is included.

The arrival times are taken when this process's callbacks run, so they include its own delays.

Run (from the repo root, after ``make install``)::

    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/bench_cancel.py [--runs 30]
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import tempfile
import time
from typing import Any

import numpy as np
from rcerrt_ros.testing import ros_harness

ROOT = Path(__file__).resolve().parents[1]

#: Start with the left pad 35 cm above the floor, clear of walls and object.
START = (-0.9, -1.393, 0.0)
MOVE = 0.3
MOVING_BEFORE_STOP = 0.3
STILL_SPEED = 1e-3


def _plan(direction: float) -> Any:
    """Return a connect of MOVE metres up (+1) or down (-1) from wherever the gripper is."""
    from rcerrt_msgs.msg import Configuration2D, PlanAction, PlanNode, ReactivePlan

    root = PlanNode(id=0, parent=-1, mean=Configuration2D(x=START[0], y=START[1]),
                    particle_count=1,
                    particles=[Configuration2D(x=START[0], y=START[1])], children=[1])
    goal = PlanNode(id=1, parent=0,
                    mean=Configuration2D(x=START[0], y=START[1] + direction * MOVE),
                    particle_count=1,
                    particles=[Configuration2D(x=START[0], y=START[1] + direction * MOVE)],
                    is_goal=True)
    goal.action = PlanAction(type=PlanAction.CONNECT, motion=Configuration2D(y=direction * MOVE),
                             max_length=MOVE,
                             speed=0.1)
    for node in (root, goal):
        node.expected_signature.travel = math.nan
    return ReactivePlan(planner='rcerrt', scenario='grasp', nodes=[root, goal], root=0)


def _still_after(truth: list[tuple[float, float]], since: float) -> float:
    """
    Time [s] after ``since`` from which the ground-truth speed stays below STILL_SPEED.

    NaN when it never does.

    Args:
        truth: (stamp, y) of the ground truth, simulated time.
        since: The simulated time of the request.
    """
    samples = np.array([(t, y) for t, y in truth if t >= since - 0.05])
    if len(samples) < 3:
        return math.nan
    speed = np.abs(np.diff(samples[:, 1])) / np.maximum(np.diff(samples[:, 0]), 1e-6)
    moving = np.flatnonzero(speed >= STILL_SPEED)
    index = moving[-1] + 1 if len(moving) else 0
    return float(samples[index, 0] - since) if index < len(samples) - 1 else math.nan


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=30,
                        help='goals stopped (half canceled, half pre-empted)')
    args = parser.parse_args()
    os.environ['ROS_DOMAIN_ID'] = os.environ.get(
        'ROS_DOMAIN_ID') or str(ros_harness.pick_free_domain_id())
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from geometry_msgs.msg import PoseStamped, Twist
    from rcerrt_ros.commander import RcerrtCommander
    import rclpy
    from rosgraph_msgs.msg import Clock

    log_dir = Path(tempfile.mkdtemp(prefix='bench_cancel_'))
    pose = '[' + ', '.join(f'{v:.6f}' for v in START) + ']'
    sim = ros_harness.NodeProcess.for_executable('gripper_sim', log_dir=log_dir, ros_args=[
        '-p', f'start_pose:={pose}', '-p', 'publish_clock:=true', '-p',
        'ground_truth_rate:=500.0'])
    executor = ros_harness.NodeProcess.for_executable('executor', log_dir=log_dir,
                                                      ros_args=['-p', 'use_sim_time:=true'])
    rclpy.init()
    node = RcerrtCommander('cancel_bench', check=executor.check_running)
    zero_twists: list[float] = []
    truth: list[tuple[float, float]] = []

    def on_twist(message: Twist) -> None:
        if message.linear.x == 0.0 and message.linear.y == 0.0 and message.angular.z == 0.0:
            zero_twists.append(time.monotonic())

    node.create_subscription(Twist, '/gripper/cmd_vel', on_twist, 100)
    clock: list[float] = [math.nan]

    def stamp(message: Any) -> float:
        return message.sec + message.nanosec * 1e-9

    node.create_subscription(PoseStamped, '/gripper/ground_truth',
                             lambda m: truth.append((stamp(m.header.stamp), m.pose.position.y)),
                             100)
    node.create_subscription(Clock, '/clock', lambda m: clock.__setitem__(0, stamp(m.clock)), 10)
    rows: dict[str, list[list[float]]] = {'cancel': [], 'pre-empt': []}
    try:
        with sim, executor:
            node.wait_until_ready(60.0, planner=False)
            ros_harness.spin_until(node, lambda: truth and math.isfinite(clock[0]), timeout=30,
                                   process=sim,
                                   what='ground truth and /clock')

            def send(direction: float) -> Any:
                return node.execute_plan(_plan(direction))

            task = send(1.0)
            for run in range(args.runs):
                direction = -1.0 if run % 2 == 0 else 1.0
                started = time.monotonic()
                ros_harness.spin_until(node,
                                       lambda: time.monotonic() - started >= MOVING_BEFORE_STOP,
                                       timeout=5,
                                       process=executor, what='motion')
                stopped = task
                zeros_before = len(zero_twists)
                sent, sent_sim = time.monotonic(), clock[0]
                if run % 2 == 0:
                    kind = 'cancel'
                    node.cancel_task(stopped)
                    responded = time.monotonic()
                else:
                    kind = 'pre-empt'
                    task = send(direction)
                    responded = time.monotonic()
                node.wait_for_task(stopped, 10.0)
                finished = time.monotonic()
                ros_harness.spin_until(node, lambda: len(zero_twists) > zeros_before, timeout=10,
                                       process=executor,
                                       what='zero twist')
                zero = zero_twists[zeros_before]
                if kind == 'cancel':
                    settle = time.monotonic()
                    ros_harness.spin_until(node, lambda: time.monotonic() - settle >= 0.5,
                                           timeout=5, process=sim,
                                           what='settling')
                    still = _still_after(truth, sent_sim)
                    task = send(direction)
                else:
                    still = math.nan
                rows[kind].append([zero - sent, responded - sent, finished - sent, still])
            node.cancel_task(task)
            node.wait_for_task(task, 10.0)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(
        f'{args.runs} goals stopped after {MOVING_BEFORE_STOP:g} s of motion (wall-clock '
        'latencies from the request):')
    labels = ('zero twist on /gripper/cmd_vel', 'cancel response / new goal accepted', 'result',
              'ground truth still (< 1 mm/s)')
    for kind, values in rows.items():
        data = np.array(values) * 1e3
        for column, label in enumerate(labels):
            finite = data[:, column][np.isfinite(data[:, column])]
            if not len(finite):
                continue
            print(f'{kind:8s} {label:36s} median {np.median(finite):6.1f} ms, p95 '
                  f'{np.percentile(finite, 95):6.1f} ms, max {finite.max():6.1f} ms '
                  f'({len(finite)} runs)')


if __name__ == '__main__':
    main()
