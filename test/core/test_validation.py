"""Tests of a plan's validation in the planner's model (no ROS needed)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.forward_model import Action, ActionType, ForwardSimulator
from rcerrt_ros.planning.plan import Plan, PlanNode, SensedContact, Signature
from rcerrt_ros.planning.planner import BeliefState, make_planner
from rcerrt_ros.planning.problem import Problem, Termination
from rcerrt_ros.planning.scenario import BeliefSpec, GoalRegion, Scenario
from rcerrt_ros.planning.validation import validate_plan

#: Above the floor, beside the object: a guarded move down lands the left pad's tip first.
NEAR_FLOOR = np.array([-0.9, -1.693, 0.0])
GUARDED_DOWN = Action(ActionType.GUARDED, np.array([0.0, -0.3, 0.0]))


def _touch_down_plan(expected: str) -> Plan:
    """
    Return a guarded move down from near the floor to a goal node expecting ``expected``.

    ``sensor.side``.
    """
    sensor, side = expected.split('.')
    root = PlanNode(0, -1, None, NEAR_FLOOR[None, :].copy(), (), Signature(), children=[1])
    goal = PlanNode(1, 0, GUARDED_DOWN, NEAR_FLOOR[None, :].copy(), (),
                    Signature((SensedContact(sensor, side, (0.0, 1.0)),)), is_goal=True)
    return Plan('rcerrt', 'grasp', [root, goal])


def _validate(scenario: Scenario, plan: Plan, goal: GoalRegion, count: int = 12):
    model = ContactModel(scenario)
    rng = np.random.default_rng(0)
    particles = NEAR_FLOOR + rng.normal(0.0, 1.0, (count, 3)) * np.array([0.01, 0.0, 0.0])
    return validate_plan(plan, model, ForwardSimulator.for_scenario(model), goal, particles, rng,
                         np.zeros(3))


def test_a_signature_no_child_expects_fails_there(scenario: Scenario) -> None:
    validation = _validate(scenario, _touch_down_plan('right_fingertip.tip'), scenario.goal)
    assert validation.predicted_success == 0.0
    assert validation.failures == {'no matching branch after node 0': 12}
    assert validation.end_nodes.tolist() == [0] * 12
    assert len(validation.failing_particles) == 12


def test_a_goal_node_outside_the_goal_region_is_a_silent_failure(scenario: Scenario) -> None:
    # The executor reports success at the goal node; the true pose lies far from the goal region.
    validation = _validate(scenario, _touch_down_plan('left_fingertip.tip'), scenario.goal)
    assert validation.predicted_success == 0.0
    assert validation.failures == {'silent: outside the goal at node 1': 12}
    assert validation.end_nodes.tolist() == [1] * 12


def test_a_goal_node_inside_the_goal_region_succeeds(scenario: Scenario) -> None:
    landed = GoalRegion(np.array([-1.0, -1.76, -0.05]), np.array([-0.8, -1.72, 0.05]))
    validation = _validate(scenario, _touch_down_plan('left_fingertip.tip'), landed)
    assert validation.predicted_success == 1.0 and not validation.failures
    assert 'predicted success 100.0 % of 12' == validation.describe()


@pytest.mark.parametrize('lands_in_goal', [True, False])
def test_the_validation_gives_each_action_the_longest_press_of_its_particles(
        scenario: Scenario, lands_in_goal: bool) -> None:
    # A connect 0.1 m down from 0.05 m above the floor presses the pads for its second half.
    # The figure is taken over the particles that succeed, else over all that ran it.
    down = Action(ActionType.CONNECT, np.array([0.0, -0.1, 0.0]))
    root = PlanNode(0, -1, None, NEAR_FLOOR[None, :].copy(), (), Signature(), children=[1])
    goal = PlanNode(1, 0, down, NEAR_FLOOR[None, :].copy(), (),
                    Signature((SensedContact('left_fingertip', 'tip', (0.0, 1.0)),)), is_goal=True)
    landed = GoalRegion(np.array([-1.0, -1.76, -0.1]), np.array([-0.8, -1.72, 0.1]))
    validation = _validate(scenario, Plan('rcerrt', 'grasp', [root, goal]),
                           landed if lands_in_goal else scenario.goal)
    assert (validation.predicted_success > 0.5) is lands_in_goal
    assert set(validation.pressed_travel) == {1}
    assert validation.pressed_travel[1] == pytest.approx(0.05, abs=0.005)


def test_the_planner_reports_the_predicted_success_of_its_plan(scenario: Scenario) -> None:
    low = scenario.with_start(
        BeliefSpec(scenario.start.mean, np.array([0.01, 0.01, 0.01]), 20)).with_planner(
        validation_particles=60, min_success=0.5)
    planner = make_planner('rcerrt', Problem(low, seed=2), seed=2)
    assert planner.solve(Termination(time_budget=60.0))
    validation = planner.validation
    assert validation is not None and len(validation.succeeded) == 60
    assert planner.statistics.predicted_success == validation.predicted_success >= 0.5
    assert planner.plan().statistics['predicted_success'] == pytest.approx(
        validation.predicted_success)
    # The fresh particles are not the planner's own.
    assert not np.isin(validation.particles[:, 0], planner.problem.start[:, 0]).any()
    # Every action of the plan carries its longest press in the validation, through JSON too.
    plan = planner.plan()
    figures = {n.id: n.pressed_travel for n in plan.nodes if n.action is not None}
    assert figures == validation.pressed_travel and all(v >= 0.0 for v in figures.values())
    assert math.isnan(plan.nodes[plan.root].pressed_travel)
    again = Plan.from_dict(json.loads(plan.to_json()))
    assert [n.pressed_travel for n in again.nodes[1:]] == [n.pressed_travel
                                                           for n in plan.nodes[1:]]


def test_without_validation_particles_nothing_is_predicted(scenario: Scenario) -> None:
    low = scenario.with_start(
        BeliefSpec(scenario.start.mean, np.array([0.01, 0.01, 0.01]), 20)).with_planner(
        validation_particles=0)
    planner = make_planner('rcerrt', Problem(low, seed=2), seed=2)
    assert planner.solve(Termination(time_budget=60.0))
    assert planner.validation is None and math.isnan(planner.statistics.predicted_success)
    assert all(math.isnan(n.pressed_travel) for n in planner.plan().nodes)
    # Without a validation the first plan found is the plan.
    statistics = planner.statistics
    assert statistics.first_solution_iterations == statistics.iterations > 0
    assert 0.0 < statistics.first_solution_time <= statistics.planning_time
    assert math.isnan(statistics.first_predicted_success) and statistics.kept_round == 0


def _wide_belief(scenario: Scenario) -> Scenario:
    """Delta 0.7 from 12 particles, 40 validation particles, ``min_success`` 1, no friction."""
    return scenario.with_start(
        BeliefSpec(scenario.start.mean, np.array([0.01, 0.01, 0.7]), 12)).with_planner(
        validation_particles=40, min_success=1.0, model_friction=0.0)


def test_a_plan_below_min_success_is_repaired_with_its_failing_particles(
        scenario: Scenario, monkeypatch: pytest.MonkeyPatch) -> None:
    # Delta 0.7 from 12 particles: the plan's first validation falls short of 100 %, so the planner
    # plans again from a larger belief until the iteration budget ends, and keeps the best plan
    # (the shortened plan replaces it only where it is predicted to succeed at least as often).
    # The frictionless model repairs alike in half the time.
    wide = _wide_belief(scenario)
    planner = make_planner('rcerrt', Problem(wide, seed=2), seed=2)
    roots: list[int] = []
    grow = type(planner)._grow

    def counting(self, clock, root_state, progress=None):
        roots.append(len(root_state.particles))
        return grow(self, clock, root_state, progress)

    monkeypatch.setattr(type(planner), '_grow', counting)
    status = planner.solve(Termination(max_iterations=1500))
    assert status, planner.statistics
    rounds = planner.validation_rounds
    assert rounds and planner.statistics.predicted_success >= max(rounds)
    assert planner.statistics.repairs >= len(rounds) - 1
    assert len(roots) == planner.statistics.repairs + 1 and roots[0] == 12
    # Each repair starts from the belief of the plan kept so far with failing particles added.
    assert all(later > 12 for later in roots[1:])
    if rounds[0] < 1.0:
        assert planner.statistics.repairs >= 1
    # The first plan's figures stay those of the first round; the plan kept is the first best.
    statistics = planner.statistics
    assert statistics.first_predicted_success == rounds[0]
    assert statistics.kept_round == rounds.index(max(rounds))
    assert 0 < statistics.first_solution_iterations < statistics.iterations
    assert 0.0 < statistics.first_solution_time < statistics.planning_time


def test_a_repair_starts_only_where_the_budget_leaves_what_the_first_solve_took(
        scenario: Scenario) -> None:
    # A repair plans anew from a larger belief: one with less room than the first solve took would
    # end at the budget, only later. The belief of the repair test above, its first round
    # predicted below min_success 1.0.
    wide = _wide_belief(scenario)

    def solved(budget: int, min_success: float = 1.0):
        problem = Problem(wide.with_planner(min_success=min_success), seed=2)
        planner = make_planner('rcerrt', problem, seed=2)
        assert planner.solve(Termination(max_iterations=budget)), planner.statistics
        return planner.statistics

    first = solved(1500, min_success=0.0)   # validated, not repaired
    assert first.first_predicted_success < 1.0
    needed = first.first_solution_iterations
    tight = solved(2 * needed - 1)
    assert tight.first_predicted_success == first.first_predicted_success
    assert tight.first_solution_iterations == tight.iterations == needed
    assert tight.repairs == 0 and tight.kept_round == 0
    roomy = solved(2 * needed)
    assert roomy.first_solution_iterations == needed and roomy.repairs >= 1
    assert roomy.iterations > needed


def test_the_planner_reaches_the_goal_with_a_margin(scenario: Scenario) -> None:
    goal = scenario.goal
    inner = goal.shrunk(np.array([0.01, 0.01, 0.02]))
    assert np.allclose(inner.lower,
                       goal.lower + [0.01, 0.01, 0.02]) and inner.fraction == goal.fraction
    assert np.allclose(goal.shrunk(np.full(3, 10.0)).upper - goal.center,
                       (goal.upper - goal.lower) / 8.0)
    planner = make_planner('rcerrt', Problem(scenario, seed=0), seed=0)
    near_edge = goal.center.copy()
    near_edge[0] = goal.upper[0] - 0.005
    state = BeliefState(near_edge[None, :], np.zeros((1, 1), dtype=bool), np.zeros(1, dtype=bool),
                        np.zeros((1, 2)))
    assert goal.contains(state.particles)[0] and not planner._in_goal(state)
    state = BeliefState(goal.center[None, :], np.zeros((1, 1), dtype=bool),
                        np.zeros(1, dtype=bool), np.zeros((1, 2)))
    assert planner._in_goal(state)


def test_a_plan_is_judged_in_the_validation_friction_when_one_is_set(
        scenario: Scenario, monkeypatch: pytest.MonkeyPatch) -> None:
    # The search in the frictionless model, the plan judged with friction.
    low = scenario.with_start(
        BeliefSpec(scenario.start.mean, np.array([0.01, 0.01, 0.01]), 20)).with_planner(
        validation_particles=30, min_success=0.0, model_friction=0.0)
    plain = make_planner('rcerrt', Problem(low, seed=2), seed=2)
    assert plain.validation_simulator is plain.simulator
    sticky = low.with_planner(validation_friction=0.4, validation_friction_spread=0.5)
    planner = make_planner('rcerrt', Problem(sticky, seed=2), seed=2)
    judged = planner.validation_simulator
    assert judged is not planner.simulator and planner.simulator.friction == 0.0
    assert (judged.friction, judged.friction_spread) == (0.4, 0.5)
    import rcerrt_ros.planning.planner as planner_module
    used = []

    def recording(plan, model, simulator, *args, **kwargs):
        used.append(simulator)
        return validate_plan(plan, model, simulator, *args, **kwargs)

    monkeypatch.setattr(planner_module, 'validate_plan', recording)
    assert planner.solve(Termination(time_budget=60.0))
    assert used and all(simulator is judged for simulator in used)
