"""
Tests of replanning after a contact event that matches no branch (ROS-free).

Hand-made cases near the floor of the grasp scenario: from ``NEAR_FLOOR`` (theta 0) the left pad
is 5 cm above the floor and 2.3 cm lower than the right one, so a guarded move straight down senses
the left tip first, after about 0.05 m.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.execution.events import SensedContacts
from rcerrt_ros.execution.executor import (ExecutionErrorCode, ExecutionState, ExecutorConfig,
                                           PlanExecutor)
from rcerrt_ros.execution.replan import (keys_mask, Observation, observation_from_executor,
                                         observed_belief, ReplanError, ReplanningExecutor,
                                         ReplanSettings, thin_node_spread)
from rcerrt_ros.execution.run import execute_in_simulation, ExecutionOptions
from rcerrt_ros.execution.trace import ExecutionTrace
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.forward_model import Action, ActionType
from rcerrt_ros.planning.plan import Plan, PlanNode, SensedContact, Signature
from rcerrt_ros.planning.planner import make_planner
from rcerrt_ros.planning.problem import PlannerStatus, Problem, Termination
from rcerrt_ros.planning.scenario import Scenario
from rcerrt_ros.rendering.trace_view import trace_figure

NEAR_FLOOR = np.array([-0.9, -1.693, 0.0])
#: The palm centre's height when the left pad's tip rests on the floor (top at -2.50, pad bottom at
#: -0.757).
LEFT_ON_FLOOR_Y = -2.50 + 0.757
GUARDED_DOWN = Action(ActionType.GUARDED, np.array([0.0, -0.3, 0.0]))
LEFT_TIP = frozenset({'left_fingertip.tip'})
RIGHT_TIP = frozenset({'right_fingertip.tip'})


def _down(keys: frozenset[str], travel: float = 0.05) -> Observation:
    return Observation(node=0, action=GUARDED_DOWN, start_keys=frozenset(), keys=keys,
                       travel=travel, time=1.0)


def _node_particles(count: int = 5) -> np.ndarray:
    offsets = np.random.default_rng(0).normal(0.0, 1.0,
                                              (count, 3)) * np.array([0.003, 0.003, 0.005])
    return NEAR_FLOOR + offsets


# -------------------------------------------------------------------------------------- the belief

def test_particles_explaining_the_event_are_resampled_in_contact_without_penetrating(
        scenario: Scenario, model: ContactModel) -> None:
    belief = observed_belief(scenario, _node_particles(), _down(LEFT_TIP),
                             np.random.default_rng(1))
    assert not belief.fallback and belief.explained == 5 and belief.node_particles == 5
    assert len(belief.particles) == scenario.start.particles
    assert belief.contact_state == (('left_fingertip.tip', 'floor'),)
    summary = model.summarize(belief.particles)
    assert np.all(summary.bits == summary.bits[0])
    assert np.all(model.sensed_sides(summary.bits, summary.normals) == keys_mask(model, LEFT_TIP))
    assert not np.any(model.in_collision(belief.particles, margin=model.tolerance))
    assert np.all(summary.penetration <= model.tolerance)
    # Re-sampled, not copies of the five node particles: spread around them, on the floor.
    assert len(np.unique(np.round(belief.particles, 9), axis=0)) == len(belief.particles)
    assert belief.particles[:, 0] == pytest.approx(NEAR_FLOOR[0], abs=0.03)
    assert np.all(np.abs(belief.particles[:, 1] - LEFT_ON_FLOOR_Y) < 0.02)
    assert 'explain it' in belief.describe() and 'left_fingertip.tip/floor' in belief.describe()


def test_an_event_no_particle_predicts_falls_back_to_a_wider_spread_and_says_so(
        scenario: Scenario) -> None:
    # The right tip can only land first when the gripper is turned clockwise by more than ~0.03
    # rad.
    belief = observed_belief(scenario, _node_particles(), _down(RIGHT_TIP),
                             np.random.default_rng(2))
    assert (belief.fallback and belief.explained == 0
            and belief.inflation == ReplanSettings().fallback_inflations[0])
    assert belief.contact_state == (('right_fingertip.tip', 'floor'),)
    assert np.all(belief.particles[:, 2] < -0.025)
    assert 'no node particle explains it' in belief.describe()


def test_an_event_nothing_explains_raises_naming_it(scenario: Scenario) -> None:
    # Nothing beside the pad: its outer face cannot be touched by a move straight down.
    with pytest.raises(ReplanError, match=r'left_fingertip\.outer.*none of the node'):
        observed_belief(scenario, _node_particles(), _down(frozenset({'left_fingertip.outer'})),
                        np.random.default_rng(3))
    with pytest.raises(ReplanError, match="'left_fingertip.side' is not a sensing side"):
        observed_belief(scenario, _node_particles(), _down(frozenset({'left_fingertip.side'})),
                        np.random.default_rng(3))


#: A sibling that one particle of 40 reached (make demo, trial seed 3, the frictionless model:
#: after a slide with the left tip on the east wall), and the guarded move from it after which only
#: the right tip was sensed.
THIN_SIBLING = np.array([[0.57709046, -1.25118024, 2.04637193]])
GUARDED_FROM_THIN = Action(ActionType.GUARDED, np.array([0.87890569, 0.41017721, -0.8]))


def test_a_thin_node_falls_back_with_the_spread_of_the_belief_it_split_from(
        scenario: Scenario) -> None:
    # The case comes from a plan of the frictionless model: with friction its one particle slides
    # elsewhere.
    scenario = scenario.with_planner(model_friction=0.0)
    observation = Observation(node=1, action=GUARDED_FROM_THIN, start_keys=LEFT_TIP,
                              keys=RIGHT_TIP, travel=0.323, time=1.0)
    with pytest.raises(ReplanError, match="none of the node's 1 particles"):
        observed_belief(scenario, THIN_SIBLING, observation, np.random.default_rng(5))
    spread = np.array([0.024, 0.022, 0.148])
    parent = THIN_SIBLING + np.random.default_rng(6).normal(0.0, 1.0, (40, 3)) * spread
    plan = Plan('rcerrt', 'grasp', [
        PlanNode(0, -1, None, parent, (), Signature(), children=[1]),
        PlanNode(1, 0, GUARDED_DOWN, THIN_SIBLING, (), Signature(), is_goal=True)])
    settings = ReplanSettings()
    floor = thin_node_spread(plan, 1, settings)
    assert np.allclose(floor, parent.std(axis=0), rtol=0.05)
    assert thin_node_spread(plan, 0, settings) is None
    assert thin_node_spread(plan, 1, ReplanSettings(thin_particles=1)) is None
    belief = observed_belief(scenario, THIN_SIBLING, observation, np.random.default_rng(5),
                             spread_floor=floor)
    assert belief.fallback
    assert np.allclose(belief.spread_floor, np.maximum(floor, settings.min_std))
    assert belief.contact_state == (('right_fingertip.tip', 'east_wall'),)
    assert 'a thin node' in belief.describe()


def test_with_proprioception_the_travel_must_match_too(scenario: Scenario) -> None:
    near = observed_belief(scenario, _node_particles(), _down(LEFT_TIP, travel=0.06),
                           np.random.default_rng(4),
                           proprioception=True, travel_resolution=0.1)
    assert not near.fallback and near.explained == 5
    with pytest.raises(ReplanError):
        observed_belief(scenario, _node_particles(), _down(LEFT_TIP, travel=0.3),
                        np.random.default_rng(4),
                        proprioception=True, travel_resolution=0.1)


def test_settings_are_validated() -> None:
    with pytest.raises(Exception, match='replan.inflation'):
        ReplanSettings(inflation=0.0)
    with pytest.raises(Exception, match='replan.min_std'):
        ReplanSettings(min_std=(0.1, -1.0, 0.0))
    with pytest.raises(Exception, match='replan.thin_particles'):
        ReplanSettings(thin_particles=0)


# ------------------------------------------------------------------------ the planner from contact

def test_planner_accepts_a_start_in_contact_and_senses_it_at_the_root(scenario: Scenario,
                                                                      model: ContactModel) -> None:
    belief = observed_belief(scenario, _node_particles(), _down(LEFT_TIP),
                             np.random.default_rng(1))
    problem = Problem(scenario, start=belief.particles, seed=1)
    problem.check()  # touching is not penetrating
    planner = make_planner('rcerrt', problem, seed=1)
    status = planner.solve(Termination(time_budget=60.0, max_iterations=300))
    assert status is PlannerStatus.EXACT_SOLUTION, planner.error
    root = planner.nodes[0].state
    assert np.array_equal(root.sensed, keys_mask(model, LEFT_TIP))
    plan = planner.plan()
    assert plan.nodes[plan.root].expected_signature.keys == LEFT_TIP
    # A free start still senses nothing.
    free = make_planner('rcerrt', Problem(scenario, seed=1), seed=1)
    free.solve(Termination(max_iterations=0))
    assert not free.nodes[0].state.sensed.any()


# ---------------------------------------------------------------------------- in-process execution

def _wrong_branch_plan(expected: frozenset[str] = RIGHT_TIP) -> Plan:
    """From NEAR_FLOOR (one particle) a guarded move down to a goal node expecting ``expected``."""
    sensor, side = next(iter(expected)).split('.')
    signature = Signature((SensedContact(sensor, side, (0.0, 1.0)),))
    root = PlanNode(0, -1, None, NEAR_FLOOR[None, :].copy(), (), Signature(), children=[1])
    end = NEAR_FLOOR + np.array([0.0, LEFT_ON_FLOOR_Y - NEAR_FLOOR[1], 0.0])
    goal = PlanNode(1, 0, GUARDED_DOWN, end[None, :], (), signature, is_goal=True)
    return Plan('rcerrt', 'grasp', [root, goal])


def test_observation_is_taken_from_an_executor_that_matched_no_branch(scenario: Scenario) -> None:
    result = execute_in_simulation(_wrong_branch_plan(), scenario, NEAR_FLOOR, seed=0)
    assert result.error_code is ExecutionErrorCode.NO_MATCHING_BRANCH and not result.replans
    executor = PlanExecutor(_wrong_branch_plan())
    assert observation_from_executor(executor) is None  # not failed
    assert 'left_fingertip.tip' in result.error_msg


def test_a_blocked_connect_is_observed_as_far_as_it_was_commanded(scenario: Scenario) -> None:
    # A connect down from NEAR_FLOOR that the plan takes for free motion (its model pressed
    # nothing): the left pad lands on the floor after 0.05 m and is pressed from then on. With a
    # 0.1 m margin the executor stops it about 0.15 m down, in pymunk as in a scripted run, and
    # the replan's observation is that truncated connect, which the model explains with the pad
    # on the floor.
    down = Action(ActionType.CONNECT, np.array([0.0, -0.3, 0.0]))
    root = PlanNode(0, -1, None, NEAR_FLOOR[None, :].copy(), (), Signature(), children=[1])
    goal = PlanNode(1, 0, down, (NEAR_FLOOR + down.motion)[None, :], (), Signature(),
                    is_goal=True, pressed_travel=0.0)
    plan = Plan('rcerrt', 'grasp', [root, goal])
    config = ExecutorConfig.from_scenario(scenario, pressed_margin=0.1)
    result = execute_in_simulation(plan, scenario, NEAR_FLOOR, seed=0,
                                   options=ExecutionOptions(config=config))
    assert result.error_code is ExecutionErrorCode.NO_MATCHING_BRANCH, result.events_text
    assert 'was blocked' in result.error_msg and not result.in_goal
    assert 'left_fingertip.tip' in result.primitives[0].sensed  # the gripper may pivot on it
    # The same failure driven with both tips sensed from 0.05 m on (the press pivots the gripper
    # onto the right one, in the model too), at 200 Hz.
    executor = PlanExecutor(plan, config)
    executor.start(0.0)
    now = 0.0
    while not executor.state.terminal and now < 10.0:
        primitive = executor.primitive
        touching = primitive is not None and primitive.travel >= 0.05
        contacts = frozenset({(pad, 'tip') for pad in ('left_fingertip', 'right_fingertip')}
                             if touching else ())
        normals = {pad: np.array([0.0, 1.0]) for pad, _ in contacts}
        executor.update(now, SensedContacts(contacts=contacts, normals=normals, stamp=now))
        now += 0.005
    observation = observation_from_executor(executor)
    assert observation is not None and observation.keys == LEFT_TIP | RIGHT_TIP
    assert observation.action.type is ActionType.CONNECT
    np.testing.assert_allclose(observation.action.motion, [0.0, -0.15, 0.0], atol=2e-3)
    np.testing.assert_allclose(observation.travel, 0.15, atol=2e-3)
    belief = observed_belief(scenario, plan.nodes[0].particles, observation,
                             np.random.default_rng(0))
    assert belief.explained
    np.testing.assert_allclose(belief.particles[:, 1].mean(), LEFT_ON_FLOOR_Y, atol=0.02)


#: Seed of the rescue below. The replanned plan depends on it; when this test was written seeds
#: 0..7 all reached the goal, but a slide on the floor that the model carries further than pymunk
#: can leave a replanned plan beside the goal (seen with an earlier seeding).
RESCUE_SEED = 5


def test_replanning_rescues_an_execution_whose_event_matches_no_branch(scenario: Scenario) -> None:
    # The mechanism under test is the replan; the planner's own physics keeps the replanned plan's
    # outcome independent of how robust that plan is to friction.
    plan = _wrong_branch_plan()
    without = execute_in_simulation(plan, scenario, NEAR_FLOOR, seed=RESCUE_SEED,
                                    options=ExecutionOptions(physics='model'))
    assert without.error_code is ExecutionErrorCode.NO_MATCHING_BRANCH
    result = execute_in_simulation(plan, scenario, NEAR_FLOOR, seed=RESCUE_SEED,
                                   options=ExecutionOptions(max_replans=2, replan_time_budget=60.0,
                                                            physics='model'))
    assert result.success, result.events_text
    assert (result.state is ExecutionState.SUCCEEDED
            and result.error_code is ExecutionErrorCode.NONE)
    assert len(result.replans) == 1 and len(result.plans) == 2
    record = result.replans[0]
    assert (record.succeeded and record.observation.keys == LEFT_TIP
            and record.observation.node == 0)
    assert record.belief is not None and record.belief.contact_state == (('left_fingertip.tip',
                                                                          'floor'),)
    new_plan = result.plans[1]
    assert new_plan.nodes[new_plan.root].expected_signature.keys == LEFT_TIP
    assert result.visited_nodes[:1] == [0] and new_plan.nodes[result.visited_nodes[-1]].is_goal
    # The trace records the replan between the two plans' logs, and survives JSON.
    trace = result.trace
    assert len(trace.replans) == 1 and trace.replans[0]['status'] == 'exact_solution'
    assert trace.outcome['replans'] == 1
    kinds = [(entry['plan'], entry['kind']) for entry in trace.executor_log]
    assert kinds.index((0, 'replan')) < kinds.index((1, 'replanned')) < kinds.index((1, 'start'))
    assert {action['plan'] for action in trace.actions} == {0, 1}
    assert ExecutionTrace.from_json(trace.to_json()) == trace
    _, drawing = trace_figure(trace, scenario)
    assert drawing.replans == ['replan 1: new plan: left_fingertip.tip']
    # Until the replan it is the same execution as without replanning.
    before = [pose for pose in result.trace.poses if pose[0] <= without.sim_time]
    assert before == without.trace.poses[:len(before)]


def test_a_replan_that_finds_no_plan_fails_with_replan_failed(scenario: Scenario) -> None:
    result = execute_in_simulation(_wrong_branch_plan(), scenario, NEAR_FLOOR, seed=0,
                                   options=ExecutionOptions(max_replans=1,
                                                            replan_time_budget=1e-6))
    assert not result.success and result.state is ExecutionState.FAILED
    assert result.error_code is ExecutionErrorCode.REPLAN_FAILED
    assert 'timeout' in result.error_msg and 'matches no branch' not in result.error_msg
    assert 'left_fingertip.tip' in result.error_msg
    assert len(result.replans) == 1 and not result.replans[0].succeeded and len(result.plans) == 1


def test_a_replan_within_an_iteration_budget_alone_ends_there_and_repeats_itself(
        scenario: Scenario) -> None:
    # Without a time limit a replan stops on its iteration budget only: the same replanned plan,
    # the same execution, whatever the machine's load.
    options = ExecutionOptions(max_replans=1, replan_time_budget=None, physics='model',
                               replan_iterations=1)
    starved = execute_in_simulation(_wrong_branch_plan(), scenario, NEAR_FLOOR, RESCUE_SEED,
                                    options)
    assert starved.error_code is ExecutionErrorCode.REPLAN_FAILED
    assert 'no plan within 1 iterations' in starved.error_msg
    runs = [execute_in_simulation(_wrong_branch_plan(), scenario, NEAR_FLOOR, RESCUE_SEED,
                                  replace(options, replan_iterations=3000)) for _ in range(2)]
    assert all(run.success for run in runs), [run.error_msg for run in runs]
    plans = [run.plans[1].to_dict() for run in runs]
    assert plans[0]['nodes'] == plans[1]['nodes']
    assert plans[0]['statistics']['iterations'] == plans[1]['statistics']['iterations']
    assert runs[0].trace.poses == runs[1].trace.poses


@pytest.mark.parametrize('budget, iterations, field', [
    (None, None, 'replan_time_budget'), (None, 0, 'replan_iterations'),
    (-1.0, 100, 'replan_time_budget')])
def test_a_replan_without_a_usable_budget_is_refused_by_name(
        scenario: Scenario, budget: float | None, iterations: int | None, field: str) -> None:
    with pytest.raises(ProblemError, match=field):
        ExecutionOptions(max_replans=1, replan_time_budget=budget, replan_iterations=iterations)


def test_replanning_changes_nothing_when_every_event_matches(scenario: Scenario) -> None:
    plan = _wrong_branch_plan(expected=LEFT_TIP)
    plain = execute_in_simulation(plan, scenario, NEAR_FLOOR, seed=0)
    replanning = execute_in_simulation(plan, scenario, NEAR_FLOOR, seed=0,
                                       options=ExecutionOptions(max_replans=2))
    assert plain.state is ExecutionState.SUCCEEDED and replanning.state is ExecutionState.SUCCEEDED
    assert not replanning.replans and replanning.trace.poses == plain.trace.poses
    with pytest.raises(Exception, match='max_replans'):
        ExecutionOptions(max_replans=-1)


# ------------------------------------------------------------------------- the replanning executor

DT = 0.005


def _drive(executor: ReplanningExecutor, sensed_keys: frozenset[str], until: float = 20.0,
           t0: float = 0.0) -> tuple[float, list]:
    """
    Update ``executor`` every DT until it wants a plan or ends; return the time and the twists.

    Once a guarded move has gone 5 cm, ``sensed_keys`` (tip normals) are sensed.
    """
    now, twists = t0, []
    while executor.state is ExecutionState.EXECUTING and executor.request is None and now < until:
        primitive = executor.current.primitive
        contacts = (sensed_keys if primitive is not None and primitive.travel >= 0.05
                    else frozenset())
        sensed = SensedContacts(contacts=frozenset(tuple(k.split('.')) for k in contacts),
                                normals={k.split('.')[0]: np.array([0.0, 1.0]) for k in contacts},
                                stamp=now)
        twists.append(executor.update(now, sensed))
        now += DT
    return now, twists


def test_replanning_executor_waits_with_zero_twist_and_goes_on_with_the_plan_it_is_given(
        scenario: Scenario) -> None:
    executor = ReplanningExecutor(_wrong_branch_plan(), None, scenario, max_replans=1, seed=3)
    executor.start(0.0)
    now, twists = _drive(executor, LEFT_TIP)
    request = executor.request
    assert request is not None and executor.state is ExecutionState.EXECUTING
    assert request.observation.keys == LEFT_TIP and request.plan_index == 0
    assert request.belief.contact_state == (('left_fingertip.tip', 'floor'),)
    assert not twists[-1].as_array().any()
    assert executor.update(now, SensedContacts(frozenset(), {}, now)).is_zero
    assert 'replanning after node 0' in executor.status_text
    assert [e.kind for e in executor.events][-2:] == ['failed', 'replan']
    events_before = len(executor.events)
    # The answer: a plan whose guarded move expects the left tip (it succeeds at once here).
    executor.provide_plan(_wrong_branch_plan(expected=LEFT_TIP), now, planning_time=0.5)
    assert executor.request is None and len(
        executor.executors) == 2 and executor.records[0].succeeded
    assert executor.events[events_before].kind == 'replanned'
    now, _ = _drive(executor, LEFT_TIP, t0=now)
    assert executor.state is ExecutionState.SUCCEEDED, executor.describe_events()
    assert executor.visited_nodes == [0, 0, 1]
    kinds = [e.kind for e in executor.events]
    assert kinds.count('start') == 2 and kinds[-1] == 'succeeded'


def test_replanning_executor_fails_with_the_planners_reason_or_when_no_replan_is_left(
        scenario: Scenario) -> None:
    executor = ReplanningExecutor(_wrong_branch_plan(), None, scenario, max_replans=1, seed=3)
    executor.start(0.0)
    now, _ = _drive(executor, LEFT_TIP)
    executor.fail_replan(now, 'timeout', 'TIMEOUT: no plan within 1 s')
    assert (executor.state is ExecutionState.FAILED
            and executor.error_code is ExecutionErrorCode.REPLAN_FAILED)
    assert ('TIMEOUT: no plan within 1 s' in executor.error_msg
            and 'left_fingertip.tip' in executor.error_msg)
    assert executor.events[-1].kind == 'failed'
    # One replan allowed: the new plan's own mismatch ends it with NO_MATCHING_BRANCH.
    executor = ReplanningExecutor(_wrong_branch_plan(), None, scenario, max_replans=1, seed=3)
    executor.start(0.0)
    now, _ = _drive(executor, LEFT_TIP)
    executor.provide_plan(_wrong_branch_plan(), now)
    _drive(executor, LEFT_TIP, t0=now)
    assert executor.error_code is ExecutionErrorCode.NO_MATCHING_BRANCH
    assert 'no replan left: 1 of max_replans 1' in executor.error_msg


def test_replanning_executor_fails_at_once_on_an_event_nothing_explains(
        scenario: Scenario) -> None:
    executor = ReplanningExecutor(_wrong_branch_plan(), None, scenario, max_replans=2, seed=3)
    executor.start(0.0)
    _drive(executor, frozenset({'left_fingertip.outer'}))
    assert executor.request is None and executor.error_code is ExecutionErrorCode.REPLAN_FAILED
    assert 'no configuration explains' in executor.error_msg
    assert executor.records[0].status == 'no_belief' and executor.records[0].belief is None


@pytest.mark.parametrize('max_fallbacks', [1, 2])
def test_a_second_event_nothing_explains_fails_the_run_instead_of_a_second_guess(
        scenario: Scenario, monkeypatch: pytest.MonkeyPatch, max_fallbacks: int) -> None:
    # Every belief is taken for a fallback (no node particle explained the event). The first is
    # planned from; the next one is a guess from a guess, refused unless max_fallbacks allows it.
    from rcerrt_ros.execution import replan

    real = replan.observed_belief
    monkeypatch.setattr(replan, 'observed_belief',
                        lambda *args, **kwargs: replace(real(*args, **kwargs), fallback=True))
    executor = ReplanningExecutor(_wrong_branch_plan(), None, scenario, max_replans=3, seed=3,
                                  settings=ReplanSettings(max_fallbacks=max_fallbacks))
    executor.start(0.0)
    now, _ = _drive(executor, LEFT_TIP)
    assert executor.request is not None
    executor.provide_plan(_wrong_branch_plan(), now)
    _drive(executor, LEFT_TIP, t0=now)
    if max_fallbacks == 2:
        assert executor.request is not None and len(executor.records) == 1
        return
    assert executor.request is None and executor.error_code is ExecutionErrorCode.REPLAN_FAILED
    assert 'after 1 replan(s) from a guessed belief (max_fallbacks 1)' in executor.error_msg
    assert [r.status for r in executor.records] == ['exact_solution', 'lost']
    assert executor.records[1].belief.fallback and executor.events[-1].kind == 'failed'
    with pytest.raises(ProblemError, match='replan.max_fallbacks'):
        ReplanSettings(max_fallbacks=-1)


def test_replanning_executor_can_be_canceled_while_it_waits(scenario: Scenario) -> None:
    executor = ReplanningExecutor(_wrong_branch_plan(), None, scenario, max_replans=1, seed=3)
    executor.start(0.0)
    now, _ = _drive(executor, LEFT_TIP)
    assert executor.cancel(now, ExecutionErrorCode.PREEMPTED, 'pre-empted').is_zero
    assert (executor.state is ExecutionState.CANCELED
            and executor.error_code is ExecutionErrorCode.PREEMPTED)
    assert executor.request is None and executor.events[-1].kind == 'canceled'
    with pytest.raises(ReplanError):
        executor.provide_plan(_wrong_branch_plan(), now)
    # Without replans it is the plain executor.
    plain = ReplanningExecutor(_wrong_branch_plan(), None, scenario, max_replans=0)
    plain.start(0.0)
    _drive(plain, LEFT_TIP)
    assert plain.error_code is ExecutionErrorCode.NO_MATCHING_BRANCH and plain.request is None
    assert 'no replan left' not in plain.error_msg
