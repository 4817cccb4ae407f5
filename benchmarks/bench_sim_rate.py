"""
Achieved real-time factor of the gripper_sim node while twists arrive, over DDS.

Starts the installed ``gripper_sim`` node with ``publish_clock`` at the asked real-time factor,
publishes twists on ``/gripper/cmd_vel`` at the executor's command rate (100 Hz simulated, so
``100 x factor`` per wall second; a slow back-and-forth motion in free space), and measures how
fast ``/clock`` advances against the wall clock, and the node's CPU use. The nodes are only exact
when the executor's reaction time is small in simulated time; a simulator that falls behind
stretches every command gap (and its command timeout zeroes the twist).

Run (from the repo root, after ``make install``)::

    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/bench_sim_rate.py [--factor 3]
    [--seconds 10]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import random
import tempfile
import time

from rcerrt_ros.cli.demo import NodeProcesses


def _cpu_seconds(pid: int) -> float:
    """User plus system CPU time of a process [s] (Linux /proc)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--factor', type=float, default=3.0,
                        help='real_time_factor of the simulator')
    parser.add_argument('--seconds', type=float, default=10.0, help='wall-clock seconds measured')
    parser.add_argument('--no-twists', action='store_true', help='measure without commands')
    args = parser.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(110, 200)))
    from geometry_msgs.msg import Twist
    import rclpy
    from rosgraph_msgs.msg import Clock

    log_dir = Path(tempfile.mkdtemp(prefix='bench_sim_rate_'))
    nodes = NodeProcesses(log_dir, dict(os.environ))
    nodes.start('gripper_sim', {'publish_clock': 'true', 'real_time_factor': args.factor}, None)
    process = nodes.processes[0][1]
    rclpy.init()
    node = rclpy.create_node('sim_rate_bench')
    publisher = node.create_publisher(Twist, '/gripper/cmd_vel', 10)
    clocks: list[tuple[float, float]] = []
    node.create_subscription(Clock, '/clock', lambda message: clocks.append(
        (time.monotonic(), message.clock.sec + message.clock.nanosec * 1e-9)), 100)
    try:
        deadline = time.monotonic() + 30.0
        while not clocks or node.count_subscribers('/gripper/cmd_vel') == 0:
            if time.monotonic() > deadline or process.poll() is not None:
                raise SystemExit(f'gripper_sim did not come up; log in {log_dir}')
            rclpy.spin_once(node, timeout_sec=0.1)
        period = 1.0 / (100.0 * args.factor)
        start = time.monotonic()
        cpu_start = _cpu_seconds(process.pid)
        clocks.clear()
        tick = 0
        while time.monotonic() - start < args.seconds:
            if not args.no_twists:
                twist = Twist()
                twist.linear.x = 0.02 if (tick * period * args.factor) % 2.0 < 1.0 else -0.02
                publisher.publish(twist)
            tick += 1
            next_time = start + tick * period
            while (remaining := next_time - time.monotonic()) > 0:
                rclpy.spin_once(node, timeout_sec=remaining)
        wall = time.monotonic() - start
        cpu = _cpu_seconds(process.pid) - cpu_start
        (wall0, sim0), (wall1, sim1) = clocks[0], clocks[-1]
        print(f'real_time_factor {args.factor:g}, '
              f'{"no twists" if args.no_twists else f"{tick / wall:.0f} twists/s"}: achieved '
              f'x{(sim1 - sim0) / (wall1 - wall0):.2f} over {wall1 - wall0:.1f} s wall, '
              f'{len(clocks)} /clock messages; gripper_sim CPU {100.0 * cpu / wall:.0f} %')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        nodes.stop()


if __name__ == '__main__':
    main()
