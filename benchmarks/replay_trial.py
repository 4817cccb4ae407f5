r"""
Run one benchmark trial again in this process and print every execution, with failures' logs.

Within iteration budgets (``--iterations`` and, with replanning, ``--replan-iterations``) a
trial's plan, replans and executions are the same wherever they run, so a row of ``bench
--budget-kind iterations`` is re-run here exactly: its plan is planned again, and each execution
starts from the same true start with the same noise.

Run from the repository root, with the options of the row::

    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/replay_trial.py \
        --scenario grasp_friction.yaml --seed 3 --iterations 4000 --executions 4 \
        --max-replans 2 --replan-iterations 1000 [--physics realistic] [--only 1] [--primitives]

``--primitives`` adds, under each printed log, the executed primitives with the planner's model
run from each one's true start pose: where they disagree, the model, not the belief, is wrong.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from rcerrt_ros.evaluation.trial import TrialSpec
from rcerrt_ros.execution.run import ExecutedPrimitive
from rcerrt_ros.planning.geometry import wrap_angle
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path
from rcerrt_ros.sim.physics import DEFAULT_PHYSICS


def main() -> int:
    """Plan the trial, run its executions, print them; 0 when it planned."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenario', default='grasp')
    parser.add_argument('--planner', default='rcerrt', choices=('rcerrt', 'cerrt'))
    parser.add_argument('--delta', type=float, default=0.7)
    parser.add_argument('--seed', type=int, required=True, help="the row's seed")
    parser.add_argument('--iterations', type=int, required=True, help='the iteration budget')
    parser.add_argument('--executions', type=int, default=4)
    parser.add_argument('--particles', type=int, default=None)
    parser.add_argument('--max-replans', type=int, default=0)
    parser.add_argument('--replan-iterations', type=int, default=None)
    parser.add_argument('--physics', default=DEFAULT_PHYSICS)
    parser.add_argument('--only', type=int, default=None, metavar='INDEX',
                        help='print the log of this execution only (all are run up to it)')
    parser.add_argument('--primitives', action='store_true',
                        help="print every executed primitive of a printed log with the model's "
                             'prediction from its true start pose')
    args = parser.parse_args()
    path = str(resolve_scenario_path(args.scenario).resolve())
    base = load_scenario(path)
    spec = TrialSpec(path, base.name, args.planner, args.delta, args.seed, None, args.executions,
                     args.particles or base.start.particles, max_replans=args.max_replans,
                     replan_iterations=args.replan_iterations, physics=args.physics,
                     budget_kind='iterations', iteration_budget=args.iterations)
    scenario = spec.make_scenario()
    planner = spec.make_planner(scenario)
    status = planner.solve(spec.termination())
    print(f'{spec.label}: {status.value}, {planner.statistics.iterations} iterations, predicted '
          f'{planner.statistics.predicted_success:.3f}')
    if not status:
        return 1
    plan = planner.plan()
    count = args.executions if args.only is None else args.only + 1
    for index, result in enumerate(spec.run_executions(plan, scenario, count)):
        final = np.array(result.trace.poses[-1][1:4])
        final[2] = wrap_angle(final[2])
        outside = not bool(scenario.goal.contains(final[None])[0])
        print(f'execution {index}: {"success" if result.success else "failure"} '
              f'({result.error_code.name}{", outside the goal" if outside else ""}), '
              f'{len(result.replans)} replans, start {np.round(result.trace.true_start, 3)}, '
              f'final {np.round(final, 3)}')
        if args.only == index or (args.only is None and not result.success):
            print(result.events_text)
            if args.primitives:
                for primitive in result.primitives:
                    print(_primitive_line(primitive))
    return 0


def _primitive_line(primitive: ExecutedPrimitive) -> str:
    """One executed primitive: true start and end, the model's end, sensed against predicted."""
    mark = '' if primitive.agrees else '  <- the model predicts otherwise'
    return (f'  node {primitive.node} {primitive.action.type.name.lower()} '
            f'{np.round(primitive.action.motion, 3)}: true {np.round(primitive.start_pose, 3)} -> '
            f'{np.round(primitive.end_pose, 3)}, model -> {np.round(primitive.predicted_end, 3)}; '
            f'sensed {sorted(primitive.sensed)}, predicted {sorted(primitive.predicted)}{mark}')


if __name__ == '__main__':
    sys.exit(main())
