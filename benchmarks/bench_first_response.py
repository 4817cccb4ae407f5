"""
The first goal response of a just-discovered action server.

How late, and how often lost (Fast DDS).

Each trial starts a trivial action server (a process, ``rcerrt_msgs/action/ComputePlan``, succeeds
at once) while this process's client waits for ``server_is_ready()``; then it sends one goal at
once and a second goal after the first answer. Measured: the time to each goal response, and the
first goals with no response within ``--timeout``. A first response much later than the second one
shows the server still matching this client's response reader when the request came (its
``rmw_send_response`` waits up to the writer's ``max_blocking_time``, 100 ms, then drops the
response); ``server_is_ready()`` only tells the client's side of the match.

Run (from the repo root, after ``make install``)::

    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/bench_first_response.py [--trials 20]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import statistics
import sys
import tempfile
import textwrap
import time

from rcerrt_ros.testing import ros_harness

SERVER = textwrap.dedent("""
    import rclpy
    from rclpy.action import ActionServer
    from rclpy.executors import ExternalShutdownException
    from rcerrt_msgs.action import ComputePlan

    def execute(goal_handle):
        goal_handle.succeed()
        return ComputePlan.Result()

    rclpy.init()
    node = rclpy.create_node('first_response_server')
    server = ActionServer(node, ComputePlan, '/first_response/plan', execute)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    rclpy.try_shutdown()
""")


def trial(index: int, logs: str, timeout: float) -> tuple[float | None, float | None]:
    """Seconds to the first and the second goal response (None: none within ``timeout``)."""
    from rcerrt_msgs.action import ComputePlan
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f'first_response_client_{index}', context=context)
    server = ros_harness.NodeProcess([sys.executable, '-c', SERVER],
                                     Path(logs) / f'server-{index}.log')
    try:
        client = ActionClient(node, ComputePlan, '/first_response/plan')
        with server:
            ros_harness.wait_for_action_server(node, client, timeout=30.0, process=server)
            times: list[float | None] = []
            for _ in range(2):
                sent = time.monotonic()
                future = client.send_goal_async(ComputePlan.Goal())
                try:
                    ros_harness.spin_until(node, future.done, timeout, server, 'goal response')
                    times.append(time.monotonic() - sent)
                except TimeoutError:
                    future.cancel()
                    times.append(None)
            client.destroy()
        return times[0], times[1]
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--trials', type=int, default=20, help='fresh servers to try')
    parser.add_argument('--timeout', type=float, default=3.0, help='[s] wait for each response')
    args = parser.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(ros_harness.pick_free_domain_id()))
    firsts: list[float] = []
    seconds: list[float] = []
    lost = 0
    with tempfile.TemporaryDirectory() as logs:
        for index in range(args.trials):
            first, second = trial(index, logs, args.timeout)
            lost += first is None
            firsts += [first] if first is not None else []
            seconds += [second] if second is not None else []
            print(f'trial {index}: first response '
                  f'{"lost" if first is None else f"{first * 1e3:.0f} ms"}, second '
                  f'{"lost" if second is None else f"{second * 1e3:.0f} ms"}', flush=True)
    late = sum(1 for value in firsts if value > 0.05)
    print(f'{args.trials} fresh action servers: first goal response lost {lost} times, answered '
          f'in median {statistics.median(firsts) * 1e3:.0f} ms (max {max(firsts) * 1e3:.0f} ms, '
          f'{late} over 50 ms); second goal response median '
          f'{statistics.median(seconds) * 1e3:.0f} ms (max {max(seconds) * 1e3:.0f} ms)')


if __name__ == '__main__':
    main()
