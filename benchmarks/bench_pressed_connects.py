r"""
How long a pad touches the world during each connect, at run time and in the planner's model.

The executor stops a connect as blocked once its pads have been sensed in contact for longer than
the plan allows: the model's figure (``PlanNode.pressed_travel``, the longest press among the
validation's successful particles) plus ``pressed_margin``. This measures the margin. For every
connect an execution runs, the *pressed travel* is the commanded travel while the contact
detector reports a pad in contact (time in contact times the executor's speed). Each execution
prints its connect with the largest excess of that over the model's figure, and whether it ended
in the goal. By default the check is off (``--pressed-margin inf``), so that every execution runs
to its end; with ``--pressed-margin M`` they run with the check at that margin (the executor's
default is 0.3 m), and the failures say which connects it stopped.

Run from the repository root (a trial within an iteration budget, planned and executed here)::

    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/bench_pressed_connects.py \
        --seed 0 --iterations 2500 --executions 20 [--physics realistic] [--pressed-margin M]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from rcerrt_ros.evaluation.trial import trial_executions, TrialSpec
from rcerrt_ros.execution.executor import ExecutorConfig
from rcerrt_ros.execution.trace import ExecutionTrace
from rcerrt_ros.planning.forward_model import ActionType
from rcerrt_ros.planning.geometry import wrap_angle
from rcerrt_ros.planning.plan import Plan
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path
from rcerrt_ros.sim.physics import DEFAULT_PHYSICS


def model_pressed(plan: Plan) -> dict[int, float]:
    """Node id -> the model's pressed figure of the connect leaving it (its children's largest)."""
    figures = {}
    for node in plan.nodes:
        children = [plan.nodes[c] for c in node.children]
        if children and children[0].action.type == ActionType.CONNECT:
            figures[node.id] = max(c.pressed_travel for c in children)
    return figures


def time_in_contact(trace: ExecutionTrace, start: float, end: float) -> float:
    """Seconds within [start, end] during which the detector reported any pad in contact."""
    in_contact: dict[str, bool] = {}
    for event in trace.contact_events:
        if event['t'] < start:
            in_contact[event['sensor']] = event['in_contact']
    total, last = 0.0, start
    for event in trace.contact_events:
        if not start <= event['t'] <= end:
            continue
        if any(in_contact.values()):
            total += event['t'] - last
        in_contact[event['sensor']] = event['in_contact']
        last = event['t']
    if any(in_contact.values()):
        total += end - last
    return total


def worst_connect(trace: ExecutionTrace, figures: dict[int, float], speed: float,
                  rotation_radius: float) -> tuple[float, str]:
    """Return (excess, text) of the connect pressed longest beyond the model's figure."""
    worst = (-np.inf, 'no connect')
    actions = trace.actions
    metric = np.array([1.0, 1.0, rotation_radius])
    for index, action in enumerate(actions):
        if action['type'] != 'connect':
            continue
        length = float(np.linalg.norm(np.asarray(action['motion']) * metric))
        end = actions[index + 1]['t'] if index + 1 < len(actions) else trace.poses[-1][0]
        end = min(end, action['t'] + length / speed)
        pressed = time_in_contact(trace, action['t'], end) * speed
        model = figures.get(action['node'], float('nan'))
        if pressed - model > worst[0]:
            worst = (pressed - model, f"node {action['node']}: pressed {pressed:.3f} m of "
                                      f'{length:.3f} m, model {model:.3f} m')
    return worst


def main() -> int:
    """Plan the trial, run its executions and print each one's worst connect; 0 when planned."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenario', default='grasp')
    parser.add_argument('--delta', type=float, default=0.7)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--iterations', type=int, default=2500)
    parser.add_argument('--executions', type=int, default=20)
    parser.add_argument('--physics', default=DEFAULT_PHYSICS)
    parser.add_argument('--pressed-margin', type=float, default=float('inf'),
                        help="the executor's pressed_margin [m] (default: inf, the check off)")
    args = parser.parse_args()
    path = str(resolve_scenario_path(args.scenario).resolve())
    base = load_scenario(path)
    spec = TrialSpec(path, base.name, 'rcerrt', args.delta, args.seed, None, args.executions,
                     base.start.particles, physics=args.physics, budget_kind='iterations',
                     iteration_budget=args.iterations)
    scenario = spec.make_scenario()
    planner = spec.make_planner(scenario)
    if not planner.solve(spec.termination()):
        print(f'{spec.label}: no plan')
        return 1
    plan = planner.plan()
    figures = model_pressed(plan)
    settings = scenario.planner
    print(f'{spec.label}: {len(plan.nodes)} nodes, {len(figures)} connects, '
          f'pressed_margin {args.pressed_margin:g} m')
    config = ExecutorConfig.from_scenario(scenario, pressed_margin=args.pressed_margin)
    executions = trial_executions(plan, scenario, spec.seed, args.executions,
                                  physics=spec.physics, config=config)
    for index, result in enumerate(executions):
        final = np.array(result.trace.poses[-1][1:4])
        final[2] = wrap_angle(final[2])
        inside = bool(scenario.goal.contains(final[None])[0])
        excess, text = worst_connect(result.trace, figures, settings.execution_speed,
                                     settings.rotation_radius)
        blocked = ', blocked' if 'was blocked' in result.error_msg else ''
        print(f'execution {index}: {"success" if result.success else "failure"} '
              f'({result.error_code.name}{blocked}, {"in" if inside else "outside"} the goal); '
              f'largest excess {excess:.3f} m ({text})', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
