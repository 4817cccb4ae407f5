"""
Record the forward simulations of a planning run, and replay them.

The replay checks a change of the simulator.

Run from the repository root::

    .venv/bin/python benchmarks/replay_simulation.py record simulations.pkl [--iterations 150]
    [--seeds 0 1] .venv/bin/python benchmarks/replay_simulation.py replay simulations.pkl

``record`` plans the default scenario with R-CERRT for each seed (``--iterations`` extension
attempts) and stores every :meth:`ForwardSimulator.simulate
<rcerrt_ros.planning.forward_model.ForwardSimulator.simulate>` call: its inputs (the
``stop_on_silent_contact`` flag among them), the answers the planner's ``stop_early`` callback
gave, and the outcome. ``replay`` runs the same calls on the current simulator (answering
``stop_early`` as recorded) and prints how many outcomes differ from the recorded ones in any
bit, and the replay time. Record before a change that should keep the
planner's trees, replay after it: 0 mismatches means the same plans for every seed.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import pickle
import time

import numpy as np
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.forward_model import ForwardSimulator
from rcerrt_ros.planning.planner import make_planner
from rcerrt_ros.planning.problem import Problem, Termination
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path

FIELDS = ('configs', 'bits', 'normals', 'sensed', 'travel', 'reason', 'penetration', 'forces')


def record(path: Path, seeds: list[int], iterations: int) -> None:
    """Plan with every seed and store each simulate call with its outcome."""
    calls = []
    simulate = ForwardSimulator.simulate

    def recording(self, particles, action, noise=None, start_sensed=None, stop_early=None,
                  stop_on_silent_contact=False):
        answers = []

        def answering(bits, sensed, travel):
            answers.append(bool(stop_early(bits, sensed, travel)))
            return answers[-1]

        outcome = simulate(self, particles, action, noise, start_sensed,
                           answering if stop_early else None, stop_on_silent_contact)
        calls.append({'particles': np.array(particles), 'action': action.to_dict(),
                      'noise': None if noise is None else np.array(noise),
                      'start_sensed': None if start_sensed is None else np.array(start_sensed),
                      'answers': answers if stop_early else None,
                      'stop_on_silent_contact': stop_on_silent_contact,
                      'outcome': {name: getattr(outcome, name).copy() for name in FIELDS}})
        return outcome

    ForwardSimulator.simulate = recording
    try:
        scenario = load_scenario(resolve_scenario_path('grasp'))
        for seed in seeds:
            planner = make_planner('rcerrt', Problem(scenario, seed=seed))
            status = planner.solve(Termination(max_iterations=iterations))
            print(f'seed {seed}: {status.name}, {planner.statistics.tree_nodes} tree nodes')
    finally:
        ForwardSimulator.simulate = simulate
    with path.open('wb') as stream:
        pickle.dump(calls, stream)
    print(f'recorded {len(calls)} simulations to {path}')


def replay(path: Path) -> int:
    """Replay the recorded calls; returns the number of outcomes that differ."""
    from rcerrt_ros.planning.forward_model import Action

    with path.open('rb') as stream:
        calls = pickle.load(stream)
    simulator = ForwardSimulator.for_scenario(
        ContactModel(load_scenario(resolve_scenario_path('grasp'))))
    mismatches = 0
    start = time.perf_counter()
    for number, call in enumerate(calls):
        answers = iter(call['answers'] or [])
        stop_early = (lambda bits, sensed,
                      travel: next(answers)) if call['answers'] is not None else None
        outcome = simulator.simulate(call['particles'], Action.from_dict(call['action']),
                                     call['noise'],
                                     call['start_sensed'], stop_early,
                                     call.get('stop_on_silent_contact', False))
        differing = [name for name in FIELDS
                     if not np.array_equal(getattr(outcome, name), call['outcome'][name])]
        if differing:
            mismatches += 1
            if mismatches <= 10:
                print(f'call {number} ({call["action"]["type"]}): {", ".join(differing)} differ')
    print(
        f'replayed {len(calls)} simulations in {time.perf_counter() - start:.2f} s: {mismatches} '
        'differ')
    return mismatches


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('mode', choices=('record', 'replay'))
    parser.add_argument('path', type=Path)
    parser.add_argument('--seeds', type=int, nargs='+', default=[0, 1])
    parser.add_argument('--iterations', type=int, default=150)
    args = parser.parse_args()
    if args.mode == 'record':
        record(args.path, args.seeds, args.iterations)
    else:
        raise SystemExit(1 if replay(args.path) else 0)


if __name__ == '__main__':
    main()
