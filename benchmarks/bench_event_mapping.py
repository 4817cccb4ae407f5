"""Benchmark: simulator real-time factor at 1 kHz and the wrench-to-event mapping cost.

Run from the repository root::

    python benchmarks/bench_event_mapping.py [--seconds 10]

Reports, for each tracking mode, the real-time factor (simulated seconds per wall-clock second)
of :class:`~rcerrt_ros.sim.gripper_world.GripperWorld` stepping at 1 kHz, in free space and while
pushing on the floor (contact callbacks active), and the median and 99th percentile wall time of
one :meth:`~rcerrt_ros.execution.events.ContactEventDetector.update` call on noisy readings.
This is the in-process part of the wrench-to-event latency; the ROS node adds message transport.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from rcerrt_ros.execution.events import ContactEventDetector
from rcerrt_ros.planning.scenario import load_scenario
from rcerrt_ros.sim.gripper_world import TRACKING_MODES, GripperWorld

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'grasp.yaml'


def real_time_factor(world: GripperWorld, seconds: float) -> float:
    """Simulated seconds per wall second over ``seconds`` of simulated time."""
    start = time.perf_counter()
    world.advance(seconds)
    return seconds / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0, help='simulated seconds per measurement')
    args = parser.parse_args()
    scenario = load_scenario(str(CONFIG))

    for tracking in TRACKING_MODES:
        world = GripperWorld(scenario, tracking=tracking, noise_std=(0.05, 0.05, 0.005))
        world.reset((-0.4, -1.0, 0.0))
        world.set_command(0.02, -0.02, 0.01)
        free = real_time_factor(world, args.seconds)
        world.reset((0.0, -1.7, 0.0))
        world.set_command(0.0, -0.1, 0.0)
        world.advance(1.0)
        contact = real_time_factor(world, args.seconds)
        print(f'{tracking:7s} real-time factor at 1 kHz: free space {free:6.1f}, '
              f'pushing on the floor {contact:6.1f} ({sorted(world.true_contacts())})')

    world = GripperWorld(scenario, noise_std=(0.05, 0.05, 0.005), seed=1)
    detector = ContactEventDetector(scenario.gripper.sensors)
    world.reset((0.0, -1.6, 0.0))
    world.set_command(0.0, -0.1, 0.0)
    durations = []
    events = 0
    for _ in range(int(args.seconds * 1000)):
        world.step()
        for name, wrench in world.wrenches().items():
            start = time.perf_counter()
            events += len(detector.update(name, wrench.force, wrench.torque, world.time))
            durations.append(time.perf_counter() - start)
    micros = np.array(durations) * 1e6
    print(f'ContactEventDetector.update: median {np.median(micros):.1f} us, '
          f'p99 {np.percentile(micros, 99):.1f} us over {len(micros)} readings ({events} events)')


if __name__ == '__main__':
    main()
