"""
Benchmark: the wrench-to-event mapping.

Its cost, and its false events under injected noise and spikes.

Run from the repository root::

    python benchmarks/bench_event_mapping.py [--part all|speed|noise] [--seconds 10]
        [--stream-seconds 120] [--trials 100]

``speed`` reports, for each tracking mode, the real-time factor (simulated seconds per wall-clock
second) of :class:`~rcerrt_ros.sim.gripper_world.GripperWorld` stepping at 1 kHz, in free space and
while pushing on the floor (contact callbacks active), and the median and 99th percentile wall
time of one :meth:`~rcerrt_ros.execution.events.ContactEventDetector.update` call on noisy
readings. This is the in-process part of the wrench-to-event latency; the ROS node adds message
transport.

``noise`` injects noise and spikes (:mod:`rcerrt_ros.execution.fault_injection`) into 200 Hz
wrench streams (gripper_sim's rate) read by the executor's detector (on 1 N, off 0.5 N, debounce
3):

* false events per minute of a pad held free, or pressed on its tip with 2.3 N (the least a pushing
  pad reads in the grasp scenario) or 5 N, per noise std (per force component);
* the same for spikes (random direction) per spike rate, magnitude and width, on 0.05 N of noise;
* touch-down trials: the executor core runs a guarded move whose branch point expects the left tip
  or the right tip against a scripted floor the left pad reaches first (3 N press), ``--trials``
  seeds per noise level, without and with 5 spikes/s of 20 N: correct branch, wrong branch, a false
  contact taken for the floor (the move stopped early on the expected branch), or stopped (no
  branch matched), and the largest error of the sensed normal in the correct trials.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
import time

import numpy as np
from rcerrt_ros.execution.events import ContactEventDetector
from rcerrt_ros.execution.executor import ExecutorConfig
from rcerrt_ros.execution.fault_injection import (count_false_events, execute_touch_down,
                                                  SensorDisturbance)
from rcerrt_ros.planning.scenario import load_scenario, Scenario
from rcerrt_ros.sim.gripper_world import GripperWorld, TRACKING_MODES

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'grasp.yaml'
#: The executor node's detector with the grasp scenario's threshold.
DETECTOR = {'on_threshold': 1.0, 'off_threshold': 0.5, 'debounce': 3}
NOISE_LEVELS = (0.0, 0.1, 0.2, 0.3, 0.35, 0.4, 0.45, 0.5, 0.6, 0.8, 1.0)
PRESS_LOADS = (2.3, 5.0)
SPIKE_RATES = (1.0, 5.0, 20.0)
SPIKE_MAGNITUDES = (5.0, 20.0, 100.0)
SPIKE_WIDTHS = (1, 2, 3)
TRIAL_SPIKES = SensorDisturbance(spike_rate=5.0, spike_magnitude=20.0)


def real_time_factor(world: GripperWorld, seconds: float) -> float:
    """Measure simulated seconds per wall second over ``seconds`` of simulated time."""
    start = time.perf_counter()
    world.advance(seconds)
    return seconds / (time.perf_counter() - start)


def speed(scenario: Scenario, seconds: float) -> None:
    """Measure the simulator's real-time factor and the detector's update cost."""
    for tracking in TRACKING_MODES:
        world = GripperWorld(scenario, tracking=tracking, noise_std=(0.05, 0.05, 0.005))
        world.reset((-0.4, -1.0, 0.0))
        world.set_command(0.02, -0.02, 0.01)
        free = real_time_factor(world, seconds)
        world.reset((0.0, -1.7, 0.0))
        world.set_command(0.0, -0.1, 0.0)
        world.advance(1.0)
        contact = real_time_factor(world, seconds)
        print(f'{tracking:7s} real-time factor at 1 kHz: free space {free:6.1f}, '
              f'pushing on the floor {contact:6.1f} ({sorted(world.true_contacts())})')

    world = GripperWorld(scenario, noise_std=(0.05, 0.05, 0.005), seed=1)
    detector = ContactEventDetector(scenario.gripper.sensors)
    world.reset((0.0, -1.6, 0.0))
    world.set_command(0.0, -0.1, 0.0)
    durations = []
    events = 0
    for _ in range(int(seconds * 1000)):
        world.step()
        for name, wrench in world.wrenches().items():
            start = time.perf_counter()
            events += len(detector.update(name, wrench.force, wrench.torque, world.time))
            durations.append(time.perf_counter() - start)
    micros = np.array(durations) * 1e6
    print(f'ContactEventDetector.update: median {np.median(micros):.1f} us, '
          f'p99 {np.percentile(micros, 99):.1f} us over {len(micros)} readings ({events} events)')


def _per_minute(scenario: Scenario, force: tuple[float, float], disturbance: SensorDisturbance,
                seconds: float) -> float:
    false, _ = count_false_events(scenario.gripper.sensors[0], force, disturbance, seconds,
                                  seed=11,
                                  detector_options=DETECTOR)
    return false * 60.0 / seconds


def noise(scenario: Scenario, stream_seconds: float, trials: int) -> None:
    """Count false events under noise and spikes, and the branch chosen in touch-down trials."""
    loads = [(0.0, 0.0)] + [(0.0, load) for load in PRESS_LOADS]
    names = ['free'] + [f'pressed {load:g} N' for load in PRESS_LOADS]
    print(f'\nfalse events per minute, 200 Hz stream of {stream_seconds:g} s per cell, detector '
          f'on {DETECTOR["on_threshold"]:g} N / off {DETECTOR["off_threshold"]:g} N / debounce '
          f'{DETECTOR["debounce"]}')
    print('noise std [N] | ' + ' | '.join(names))
    for level in NOISE_LEVELS:
        rates = [_per_minute(scenario, force, SensorDisturbance(noise_std=level), stream_seconds)
                 for force in loads]
        print(f'{level:13.2f} | '
              + ' | '.join(f'{rate:{len(name)}.1f}' for rate, name in zip(rates, names)))

    print('\nspikes on 0.05 N of noise: false events per minute (free | pressed 2.3 N)')
    print('rate [1/s] | magnitude [N] | ' + ' | '.join(f'width {w}' for w in SPIKE_WIDTHS))
    for rate in SPIKE_RATES:
        for magnitude in SPIKE_MAGNITUDES:
            cells = []
            for width in SPIKE_WIDTHS:
                disturbance = SensorDisturbance(noise_std=0.05, spike_rate=rate,
                                                spike_magnitude=magnitude,
                                                spike_width=width)
                free = _per_minute(scenario, (0.0, 0.0), disturbance, stream_seconds)
                pressed = _per_minute(scenario, (0.0, 2.3), disturbance, stream_seconds)
                cells.append(f'{free:6.1f} | {pressed:6.1f}')
            print(f'{rate:10g} | {magnitude:13g} | ' + ' || '.join(cells))

    config = ExecutorConfig.from_scenario(scenario)
    print(f'\ntouch-down trials ({trials} seeds per row): guarded move down, branches left tip | '
          'right tip, left pad pressed first (3 N)')
    print('disturbance | correct | wrong branch | early stop (false contact taken for the floor) '
          '| stopped (no branch matched) | other | max normal error [deg] (correct trials)')
    for spikes in (SensorDisturbance(), TRIAL_SPIKES):
        survived, failed_below = None, False
        for level in NOISE_LEVELS:
            disturbance = SensorDisturbance(noise_std=level, spike_rate=spikes.spike_rate,
                                            spike_magnitude=spikes.spike_magnitude,
                                            spike_width=spikes.spike_width)
            outcomes: dict[str, int] = {}
            worst = 0.0
            for seed in range(trials):
                result = execute_touch_down(scenario.gripper.sensors, disturbance, config,
                                            seed=seed,
                                            detector_options=DETECTOR)
                outcomes[result.outcome] = outcomes.get(result.outcome, 0) + 1
                if result.correct:
                    normal = result.executor.primitive_results[-1].normals['left_fingertip']
                    worst = max(worst, float(np.degrees(np.arccos(np.clip(normal[1], -1.0, 1.0)))))
            correct = outcomes.pop('correct', 0)
            wrong = outcomes.pop('wrong branch', 0)
            early = outcomes.pop('early stop', 0)
            stopped = outcomes.pop('NO_MATCHING_BRANCH', 0)
            other = ', '.join(f'{name} {count}' for name, count in sorted(outcomes.items())) or '0'
            normal = f'{worst:5.1f}' if correct else '-'
            print(f'{disturbance.describe():44s} | {correct:3d} | {wrong:3d} | {early:3d} | '
                  f'{stopped:3d} | {other} | {normal}')
            failed_below = failed_below or correct < trials
            if not failed_below:
                survived = level
        what = 'with ' + spikes.describe().split(', ', 1)[1] if spikes.spike_rate else 'noise only'
        print(f'-> survived without a false branch choice ({what}): noise std up to {survived} N '
              f'({trials}/{trials} trials correct at every level up to it)')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--part', choices=('all', 'speed', 'noise'), default='all',
                        help='what to measure')
    parser.add_argument('--seconds', type=float, default=10.0,
                        help='simulated seconds per speed measurement')
    parser.add_argument('--stream-seconds', type=float, default=120.0,
                        help='length of each false-event stream [s]')
    parser.add_argument('--trials', type=int, default=100,
                        help='touch-down trials per disturbance')
    args = parser.parse_args()
    # the trials' failures are counted, not logged
    logging.getLogger('rcerrt_ros').setLevel(logging.ERROR)
    scenario = load_scenario(str(CONFIG))
    if args.part in ('all', 'speed'):
        speed(scenario, args.seconds)
    if args.part in ('all', 'noise'):
        noise(scenario, args.stream_seconds, args.trials)


if __name__ == '__main__':
    main()
