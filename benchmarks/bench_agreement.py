"""
Benchmark: planner-model versus pymunk agreement on contact signatures (target: 95 % or better).

Run from the repository root::

    python benchmarks/bench_agreement.py [--samples 200] [--seed 7] [--speed 0.1]
        [--physics model] [--plan test/data/plan_grasp_d07_s1.json ...] [--particles 3]
        [--executions 5] [--json out.json]

Three figures, each with its disagreements counted by kind and cause
(:mod:`rcerrt_ros.execution.agreement`), and the agreement the model would reach with force-based
sensing of its end state (:func:`~rcerrt_ros.execution.agreement.force_signature`):

1. *sampled*: true starts from the scenario's start belief, guarded / slide / connect actions
shaped
   like the planner's generator (a slide starts where a guarded move touched);
2. *plan actions*: every action of each ``--plan`` from ``--particles`` particles of its parent
node; 3. *executed*: the primitives of ``--executions`` in-process executions of each plan from
true
   starts drawn from the belief, with execution success and wall time per execution.

pymunk runs in ``--physics`` (a preset of :mod:`rcerrt_ros.sim.physics` with optional overrides;
default ``model``, the planner's own frictionless damper): the figures in another preset tell
which primitives the model mispredicts there.
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path
import time

import numpy as np
from rcerrt_ros.execution.agreement import AgreementChecker, measure_agreement, plan_samples
from rcerrt_ros.execution.executor import ExecutorConfig
from rcerrt_ros.execution.run import execute_in_simulation, ExecutionOptions, sample_true_start
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.plan import Plan
from rcerrt_ros.planning.scenario import BeliefSpec, load_scenario, resolve_scenario_path
from rcerrt_ros.sim.physics import parse_physics

TARGET = 0.95


def _target_line(fraction: float) -> str:
    if fraction >= TARGET:
        return f'  target {100 * TARGET:.0f} %: met'
    return f'  target {100 * TARGET:.0f} %: missed by {100 * (TARGET - fraction):.1f} points'


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenario', default='grasp', help='scenario YAML or shipped name')
    parser.add_argument('--delta', type=float, default=None,
                        help='orientation std of the start belief [rad]')
    parser.add_argument('--samples', type=int, default=200, help='sampled start/action pairs')
    parser.add_argument('--seed', type=int, default=7, help='random seed')
    parser.add_argument('--speed', type=float, default=None,
                        help='executor speed [m/s] (default: ExecutorConfig)')
    parser.add_argument('--hold-time', type=float, default=None,
                        help='executor hold after an event [s]')
    parser.add_argument('--plan', action='append', default=[], help='plan JSON (repeatable)')
    parser.add_argument('--particles', type=int, default=3, help='particles per plan action')
    parser.add_argument('--executions', type=int, default=5, help='executions per plan')
    parser.add_argument('--json', default=None, help='write every sample to this JSON file')
    parser.add_argument('--details', type=int, default=8, help='disagreements to print per figure')
    parser.add_argument('--physics', default='model',
                        help='physics of the pymunk side: a preset with optional overrides '
                             '(default: model)')
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, format='%(levelname)s %(name)s: %(message)s')

    scenario = load_scenario(resolve_scenario_path(args.scenario))
    if args.delta is not None:
        spec = scenario.start
        std = spec.std.copy()
        std[2] = args.delta
        scenario = scenario.with_start(BeliefSpec(spec.mean, std, spec.particles, spec.truncation))
    overrides = {k: v for k, v in (('speed', args.speed), ('hold_time', args.hold_time))
                 if v is not None}
    config = ExecutorConfig.from_scenario(scenario, **overrides)
    physics = parse_physics(args.physics)
    sim_options = {'tracking': physics.tracking, 'friction': physics.friction,
                   'sensor_noise': physics.noise_std}
    print(f'scenario {scenario.name}, physics {physics.spec}, executor {config}')
    output: dict = {}

    started = time.perf_counter()
    sampled = measure_agreement(scenario, args.samples, args.seed, config=config,
                                sim_options=sim_options)
    print(f'\n[sampled actions] ({time.perf_counter() - started:.0f} s)')
    print(sampled.summary(args.details))
    print(_target_line(sampled.fraction))
    output['sampled'] = sampled.to_dict()

    checker = AgreementChecker(scenario, config, sim_options=sim_options)
    model = ContactModel(scenario)
    for path in args.plan:
        plan = Plan.load(path)
        started = time.perf_counter()
        report = checker.run(plan_samples(plan, scenario, args.particles, args.seed))
        print(f'\n[plan actions] {path}: {len(plan.nodes)} nodes, {len(plan.branch_points)} '
              f'branch points ({time.perf_counter() - started:.0f} s)')
        print(report.summary(args.details))
        successes, walls, sims, checked, agreeing = 0, [], [], 0, 0
        rng = np.random.default_rng(args.seed)
        lines = []
        for trial in range(args.executions):
            start = sample_true_start(scenario, rng, model)
            result = execute_in_simulation(plan, scenario, start, seed=args.seed + trial,
                                           options=ExecutionOptions(config=config,
                                                                    check_agreement=True,
                                                                    physics=physics))
            successes += result.success
            walls.append(result.wall_time)
            sims.append(result.sim_time)
            checked += len(result.primitives)
            agreeing += sum(p.agrees for p in result.primitives)
            lines.append(f'    start ({start[0]:+.3f}, {start[1]:+.3f}, {start[2]:+.3f}): '
                         f'{"success" if result.success else "failure"} '
                         f'({result.error_code.name}) branches {result.branches_taken}; pose '
                         f'error {np.round(result.pose_error, 3).tolist()}; '
                         f'{sum(p.agrees for p in result.primitives)}/{len(result.primitives)} '
                         'primitives agree'
                         + ('' if not result.error_msg else f'; {result.error_msg}'))
        if args.executions:
            fraction = agreeing / checked if checked else float('nan')
            print(f'  executions: {successes}/{args.executions} succeeded; wall time per '
                  f'execution median {np.median(walls):.2f} s (simulated {np.median(sims):.1f} '
                  f's); executed primitives agreeing with the model {agreeing}/{checked} = '
                  f'{100 * fraction:.1f} %')
            print('\n'.join(lines))
        output[str(path)] = {'plan_actions': report.to_dict(), 'executions': args.executions,
                             'successes': successes, 'wall_times': walls,
                             'executed_agreement': [agreeing, checked]}
    if args.json:
        Path(args.json).write_text(json.dumps(output), encoding='utf-8')
        print(f'\nsamples written to {args.json}')


if __name__ == '__main__':
    main()
