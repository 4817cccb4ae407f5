r"""
How long a pad touches the world during each connect, at run time and in the planner's model.

The executor judges a connect by the signature at its end only, so a contact that blocks the
gripper on the way goes unseen: the motion ends on its dead-reckoned length, and the executor may
report success far from the goal. This measures what a check during the motion could use. For
every connect an execution runs, the *pressed travel* is the commanded travel while the contact
detector reports a pad in contact (time in contact times the executor's speed); the model's
figure is the largest *deflection* over the plan node's particles (how far contacts turned the
model's motion off its line). Each execution prints its connect with the largest excess of the
first over the second, and whether it ended in the goal.

Run from the repository root (a trial within an iteration budget, planned and executed here)::

    AMENT_PREFIX_PATH=$PWD/.venv .venv/bin/python benchmarks/bench_pressed_connects.py \
        --seed 0 --iterations 2500 --executions 20 [--physics realistic]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from rcerrt_ros.evaluation.trial import TrialSpec
from rcerrt_ros.execution.trace import ExecutionTrace
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.forward_model import ActionType, ForwardSimulator
from rcerrt_ros.planning.geometry import wrap_angle
from rcerrt_ros.planning.plan import Plan
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path, Scenario
from rcerrt_ros.sim.physics import DEFAULT_PHYSICS


def model_deflections(plan: Plan, scenario: Scenario) -> dict[tuple, float]:
    """(parent node, rounded motion) of every connect edge -> its particles' largest deflection."""
    simulator = ForwardSimulator.for_scenario(ContactModel(scenario))
    deflections = {}
    for node in plan.nodes:
        if node.action is None or node.action.type != ActionType.CONNECT:
            continue
        parent = plan.nodes[node.parent]
        outcome = simulator.simulate(parent.particles, node.action)
        deflections[_edge(parent.id, node.action.motion)] = float(outcome.deflection.max())
    return deflections


def _edge(node: int, motion) -> tuple:
    return (node, tuple(np.round(np.asarray(motion, dtype=float), 6)))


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


def worst_connect(trace: ExecutionTrace, deflections: dict[tuple, float], speed: float,
                  rotation_radius: float) -> tuple[float, str]:
    """Return (excess, text) of the connect pressed longest beyond the model's deflection."""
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
        model = deflections.get(_edge(action['node'], action['motion']), float('nan'))
        if pressed - model > worst[0]:
            worst = (pressed - model, f"node {action['node']}: pressed {pressed:.3f} m of "
                                      f'{length:.3f} m, model deflection {model:.3f} m')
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
    deflections = model_deflections(plan, scenario)
    settings = scenario.planner
    print(f'{spec.label}: {len(plan.nodes)} nodes, {len(deflections)} connect edges')
    for index, result in enumerate(spec.run_executions(plan, scenario, args.executions)):
        final = np.array(result.trace.poses[-1][1:4])
        final[2] = wrap_angle(final[2])
        inside = bool(scenario.goal.contains(final[None])[0])
        excess, text = worst_connect(result.trace, deflections, settings.execution_speed,
                                     settings.rotation_radius)
        print(f'execution {index}: {"success" if result.success else "failure"} '
              f'({result.error_code.name}, {"in" if inside else "outside"} the goal); '
              f'largest excess {excess:.3f} m ({text})', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
