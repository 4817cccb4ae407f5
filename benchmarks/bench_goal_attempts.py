"""
Benchmark: where the planner's goal connects end, with and without motion noise.

Run from the repository root::

    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python -P benchmarks/bench_goal_attempts.py \
        [--seed 0] [--iterations 1200] [--delta 1.5] [--noises 0,0.03]

Every node R-CERRT's tree gains is tried with a connect to the goal region's centre. For each
motion noise std (per axis, CERRT's relative model, in place of the scenario's), one planning run
of the seed within the iteration budget counts those goal connects and what their particles end
in: how many end with some or every particle in contact, how many put any particle in the goal
region less ``goal_margin`` (where the planner's goal test looks), and the largest fractions of
particles in it. The planner runs in this process; the goal connects are recognised by their
target, the goal's centre, without a limit on their length.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field

import numpy as np
from rcerrt_ros.evaluation.trial import trial_scenario
from rcerrt_ros.planning.planner import ReactiveCerrtPlanner
from rcerrt_ros.planning.problem import iterations, Problem
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path


@dataclass
class GoalAttempts:
    """The goal connects of one planning run: per connect, its shares of particles."""

    status: str = ''
    in_contact: list[float] = field(default_factory=list)
    in_goal: list[float] = field(default_factory=list)


def record_goal_attempts(seed: int, budget: int, delta: float, noise: float) -> GoalAttempts:
    """Plan ``seed`` within ``budget`` iterations; return what its goal connects ended in."""
    base = load_scenario(resolve_scenario_path('grasp'))
    scenario = trial_scenario(base, delta, base.start.particles, seed, None,
                              motion_noise=(noise,) * 3)
    planner = ReactiveCerrtPlanner(Problem(scenario, seed=seed), seed=seed)
    margin = planner.settings.goal_margin
    goal = planner.problem.goal.shrunk(np.array([margin, margin,
                                                 margin / planner.settings.rotation_radius]))
    # By identity; the actions are kept, so that no other action reuses a recorded id.
    attempts, goal_actions = GoalAttempts(), {}
    make_connect, simulate = planner._connect_action, planner._simulate

    def connect_action(state, target, limit=True):
        action = make_connect(state, target, limit=limit)
        if not limit and np.array_equal(target, planner.problem.goal.center):
            goal_actions[id(action)] = action
        return action

    def recording_simulate(particles, action, sensed, **options):
        outcome = simulate(particles, action, sensed, **options)
        if id(action) in goal_actions:
            touching = outcome.bits.reshape(len(particles), -1).any(axis=1)
            attempts.in_contact.append(float(touching.mean()))
            attempts.in_goal.append(float(goal.contains(outcome.configs).mean()))
        return outcome

    planner._connect_action, planner._simulate = connect_action, recording_simulate
    attempts.status = planner.solve(iterations(budget)).name
    return attempts


def report(noise: float, attempts: GoalAttempts) -> str:
    """Return the figures of one run as text."""
    contact, in_goal = np.array(attempts.in_contact), np.array(attempts.in_goal)
    reaching = np.sort(in_goal[in_goal > 0.0])[::-1]
    return '\n'.join((
        f'motion noise {noise:g}: {attempts.status}, {len(contact)} goal connects',
        f'  ending with no particle in contact {int((contact == 0.0).sum())}, some '
        f'{int(((contact > 0.0) & (contact < 1.0)).sum())}, all {int((contact == 1.0).sum())}',
        f'  with a particle in the goal {reaching.size}; largest shares in it '
        + ', '.join(f'{share:.2f}' for share in reaching[:5])))


def main() -> None:
    """Parse the arguments; print the figures of each noise level."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--iterations', type=int, default=1200)
    parser.add_argument('--delta', type=float, default=1.5)
    parser.add_argument('--noises', default='0,0.03',
                        help='comma-separated motion noise stds (per axis)')
    args = parser.parse_args()
    print(f'R-CERRT, grasp, delta {args.delta:g}, seed {args.seed}, {args.iterations} iterations')
    for noise in (float(text) for text in args.noises.split(',')):
        print(report(noise, record_goal_attempts(args.seed, args.iterations, args.delta, noise)))


if __name__ == '__main__':
    main()
