"""
Forward-simulation speed: one action of 20 particles over 1 m, vectorised versus per particle.

Run: ``.venv/bin/python benchmarks/bench_simulation.py [--repeat N]`` (from the repo root).
Prints the median and 90th percentile wall time of each case in milliseconds, on one core.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.forward_model import Action, ActionType, ForwardSimulator
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path


def timed(function, repeat: int) -> list[float]:
    """Wall times [ms] of ``repeat`` calls."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append((time.perf_counter() - start) * 1e3)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=200)
    args = parser.parse_args()
    scenario = load_scenario(resolve_scenario_path('grasp'))
    model = ContactModel(scenario)
    simulator = ForwardSimulator(model, scenario.planner.rotation_radius)
    rng = np.random.default_rng(0)

    def belief(mean, std, count=20):
        samples = rng.normal(mean, std, (400, 3))
        return samples[~model.in_collision(samples)][:count]

    above = belief([0.9, -1.0, 0.0], [0.01, 0.01, 0.01])
    on_floor = simulator.simulate(above,
                                  Action(ActionType.GUARDED, np.array([0.0, -1.0, 0.0]))).configs
    tilted = belief([0.9, -0.9, 0.0], [0.01, 0.01, 0.15])
    cases = {
        # free space, then the pads land on the floor (0.74 m down); length 1 m
        'guarded 1 m down onto the floor, delta 0.01': (above,
                                                        Action(ActionType.GUARDED,
                                                               np.array([0.0, -1.0, 0.0]))),
        # along the floor towards the object until the left pad's outer face meets it (a sensed
        # change, after about 0.3 m of the 1 m)
        'slide 1 m along the floor, delta 0.01': (on_floor,
                                                  Action(ActionType.SLIDE,
                                                         np.array([-1.0, -0.05, 0.0]))),
        # along the floor into the east wall, which only the finger body touches: no sensed change,
        # so the slide goes on jammed for its whole length
        'slide 1 m into a wall (silent, jams)': (on_floor,
                                                 Action(ActionType.SLIDE,
                                                        np.array([1.0, -0.05, 0.0]))),
        # tilted particles land on one pad; those touching early keep pivoting until the event
        'guarded 1 m down, delta 0.15 (pivots)': (tilted,
                                                  Action(ActionType.GUARDED,
                                                         np.array([0.0, -1.0, 0.0]))),
    }
    print(f'machine: {platform.processor() or platform.machine()}, python '
          f'{platform.python_version()}, numpy {np.__version__}; {args.repeat} repeats; times in '
          'ms')
    print(
        f'{"case":48s} {"particles":>9s} {"vectorised median":>18s} {"p90":>7s} '
        f'{"per-particle median":>20s}')
    for name, (particles, action) in cases.items():
        vectorised = timed(lambda: simulator.simulate(particles, action), args.repeat)
        looped = timed(lambda: [simulator.simulate(p[None], action) for p in particles],
                       max(args.repeat // 10, 5))
        print(f'{name:48s} {len(particles):9d} {statistics.median(vectorised):18.2f} '
              f'{np.percentile(vectorised, 90):7.2f} {statistics.median(looped):20.2f}')


if __name__ == '__main__':
    main()
