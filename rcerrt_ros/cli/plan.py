"""
``python -m rcerrt_ros plan``: plan once and print the branching plan (ROS-free).

    python -m rcerrt_ros plan --delta 0.7 --seed 4 --time-budget 60 --out plan.json
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Callable

import numpy as np
from rcerrt_ros.cli.arguments import (EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, int_at_least,
                                      non_negative_float, positive_float, worker_count)
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.planning.parallel import make_parallel_planner, MAX_WORKERS
from rcerrt_ros.planning.plan import planner_data_graphml
from rcerrt_ros.planning.planner import PLANNERS
from rcerrt_ros.planning.problem import Problem, Termination
from rcerrt_ros.planning.request import MAX_ITERATION_BUDGET
from rcerrt_ros.planning.scenario import (BeliefSpec, GoalRegion, load_scenario,
                                          resolve_scenario_path, Scenario)


def add_problem_arguments(parser: argparse.ArgumentParser) -> None:
    """Options shared by every subcommand that builds a planning problem."""
    parser.add_argument('--scenario', default='grasp',
                        help='scenario YAML file or shipped name (default: grasp)')
    parser.add_argument('--planner', default='rcerrt', choices=sorted(PLANNERS),
                        help='planner (default: rcerrt)')
    parser.add_argument('--delta', type=non_negative_float, default=None,
                        help="orientation std of the start belief [rad] (default: the scenario's)")
    parser.add_argument('--start', type=float, nargs=3, metavar=('X', 'Y', 'THETA'), default=None,
                        help="mean of the start belief (default: the scenario's)")
    parser.add_argument('--goal', type=float, nargs=6,
                        metavar=('XMIN', 'YMIN', 'TMIN', 'XMAX', 'YMAX', 'TMAX'),
                        default=None, help="goal region (default: the scenario's)")
    parser.add_argument('--particles', type=int, default=None,
                        help="particle count (default: the scenario's)")
    parser.add_argument('--seed', type=int, default=None,
                        help="random seed (default: the scenario's)")
    parser.add_argument('--time-budget', type=positive_float, default=None,
                        help='planning time [s]')
    parser.add_argument('--max-iterations', type=int_at_least(0, MAX_ITERATION_BUDGET),
                        default=0, metavar='N',
                        help='also stop after N extension attempts, repairs included (a seed '
                             'then gives the same plan on any machine); 0 = no limit (default)')
    parser.add_argument('--gamma', type=float, default=None, help='CERRT gamma in [0, 1]')
    parser.add_argument('--min-success', type=float, default=None,
                        help='predicted success in [0, 1] below which the planner repairs its '
                             "plan; 0 = validate only (default: the scenario's)")
    parser.add_argument('--proprioception', action='store_true',
                        help='signatures also carry the travelled distance')
    parser.add_argument('--contingent', action='store_true',
                        help='siblings that cannot merge may reach the goal on their own '
                             '(contingent plan)')


def scenario_from_arguments(args: argparse.Namespace) -> Scenario:
    """
    Load the scenario and apply the command-line overrides.

    Raises:
        RcerrtError: on a bad scenario or override.
    """
    scenario = load_scenario(resolve_scenario_path(args.scenario))
    start = scenario.start
    mean = start.mean if args.start is None else np.array(args.start, dtype=float)
    std = start.std.copy()
    if args.delta is not None:
        std[2] = args.delta
    if args.particles is not None and not 1 <= args.particles <= 2000:
        raise ProblemError('--particles', f'must be between 1 and 2000, got {args.particles}')
    scenario = scenario.with_start(BeliefSpec(mean, std, args.particles or start.particles,
                                              start.truncation))
    if args.goal is not None:
        values = np.array(args.goal, dtype=float)
        scenario = scenario.with_goal(GoalRegion(values[:3], values[3:], scenario.goal.fraction))
    overrides = {}
    if args.gamma is not None:
        if not 0.0 <= args.gamma <= 1.0:
            raise ProblemError('--gamma', f'must be in [0, 1], got {args.gamma}')
        overrides['gamma'] = args.gamma
    if args.min_success is not None:
        if not 0.0 <= args.min_success <= 1.0:
            raise ProblemError('--min-success', f'must be in [0, 1], got {args.min_success}')
        overrides['min_success'] = args.min_success
    if args.seed is not None:
        overrides['seed'] = args.seed
    if args.time_budget is not None:
        overrides['time_budget'] = args.time_budget
    if args.proprioception:
        overrides['proprioception'] = True
    if args.contingent:
        overrides['contingent_branches'] = True
    return scenario.with_planner(**overrides) if overrides else scenario


def run_plan(args: argparse.Namespace) -> int:
    """``plan``: plan once, print status, statistics and the plan; optionally write JSON."""
    scenario = scenario_from_arguments(args)
    settings = scenario.planner
    problem = Problem(scenario, seed=settings.seed)
    planner = make_parallel_planner(args.planner, problem, workers=args.workers)
    status = planner.solve(Termination(time_budget=settings.time_budget,
                                       max_iterations=args.max_iterations or None))
    print(f'status: {status.name}')
    if planner.error is not None:
        print(f'error: {planner.error}', file=sys.stderr)
        return EXIT_BAD_INPUT
    print('statistics: ' + ', '.join(f'{k}={v:.3f}' if isinstance(v, float) else f'{k}={v}'
                                     for k, v in planner.statistics.to_dict().items()))
    if planner.validation is not None:
        print(f'validation: {planner.validation.describe()} (planner model, min_success '
              f'{settings.min_success:g})')
    if args.tree:
        data = planner.planner_data()
        text = planner_data_graphml(data) if args.tree.endswith('.graphml') else json.dumps(data)
        with open(args.tree, 'w', encoding='utf-8') as stream:
            stream.write(text)
        print(f'search tree written to {args.tree}')
    if not status:
        return EXIT_FAILED
    plan = planner.plan()
    print(plan.summary())
    if args.out:
        plan.save(args.out)
        print(f'plan written to {args.out}')
    return EXIT_OK


def configure_plan_parser(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``plan``."""
    add_problem_arguments(parser)
    parser.add_argument('--out', default=None, help='write the plan as JSON to this file')
    parser.add_argument('--tree', default=None,
                        help='write the whole search tree (.json or .graphml)')
    parser.add_argument('--workers', type=worker_count, default=1,
                        help='racing planner instances in separate processes; the fewest '
                             f'iterations wins (1 to {MAX_WORKERS}, default 1)')


#: name -> (help, configure parser, run); merged into the command line by rcerrt_ros.cli.
SUBCOMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None],
                             Callable[[argparse.Namespace], int]]] = {
    'plan': ('plan once and print the branching plan', configure_plan_parser, run_plan),
}
