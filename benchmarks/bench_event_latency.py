"""
Latency from a wrench message to the published contact event, over DDS.

Starts the installed ``executor`` node, publishes fingertip wrenches at 200 Hz (a square wave: 2 s
without force, 2 s pressing 5 N on the tip), and measures, for every contact event, the wall time
from the publication of the wrench that completed the debounce (the event carries its stamp) to the
event's arrival. The detector's debounce (3 samples) is not part of the latency: it is the time
between the first loaded sample and the completing one.

Run (from the repo root, after ``make install``)::

    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/bench_event_latency.py [--events 40]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import random
import signal
import statistics
import subprocess
import sys
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--events', type=int, default=40, help='contact events to measure')
    args = parser.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(110, 200)))
    from geometry_msgs.msg import WrenchStamped
    from rcerrt_msgs.msg import ContactEvent
    import rclpy
    from rclpy.qos import qos_profile_sensor_data

    executable = Path(sys.prefix) / 'bin' / 'executor'
    process = subprocess.Popen([str(executable)], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL,
                               start_new_session=True)
    rclpy.init()
    node = rclpy.create_node('event_latency_bench')
    publishers = {name: node.create_publisher(WrenchStamped, f'/gripper/{name}/wrench',
                                              qos_profile_sensor_data)
                  for name in ('left_fingertip', 'right_fingertip')}
    latencies: list[float] = []

    def on_event(message: ContactEvent) -> None:
        stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        latencies.append(time.time() - stamp)

    node.create_subscription(ContactEvent, '/executor/contact_events', on_event, 50)
    try:
        deadline = time.monotonic() + 30.0
        while node.count_subscribers('/gripper/left_fingertip/wrench') == 0 or \
                node.count_publishers('/executor/contact_events') == 0:
            if time.monotonic() > deadline or process.poll() is not None:
                raise SystemExit('executor did not come up')
            rclpy.spin_once(node, timeout_sec=0.1)
        period, tick = 0.005, 0
        next_time = time.monotonic()
        limit = time.monotonic() + 4.0 * args.events + 30.0
        while len(latencies) < args.events and time.monotonic() < limit:
            pressing = (tick * period) % 4.0 >= 2.0
            for name, publisher in publishers.items():
                message = WrenchStamped()
                message.header.frame_id = name
                now = time.time()
                message.header.stamp.sec = int(now)
                message.header.stamp.nanosec = int((now - int(now)) * 1e9)
                message.wrench.force.y = 5.0 if pressing and name == 'left_fingertip' else 0.0
                publisher.publish(message)
            tick += 1
            next_time += period
            while True:
                remaining = next_time - time.monotonic()
                if remaining <= 0:
                    break
                rclpy.spin_once(node, timeout_sec=remaining)
        if not latencies:
            raise SystemExit('no contact events received')
        values = np.array(latencies) * 1e3
        print(f'{len(values)} contact events; wrench-to-event latency median '
              f'{statistics.median(values):.2f} ms, p99 {np.percentile(values, 99):.2f} ms, max '
              f'{values.max():.2f} ms (debounce of 3 samples at 200 Hz adds 10 ms before the '
              'completing sample)')
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)


if __name__ == '__main__':
    main()
