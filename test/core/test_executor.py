"""
Tests of the ROS-free plan executor and of in-process execution in pymunk.

The executor gets synthetic sensed contacts.
"""

from __future__ import annotations

from dataclasses import replace
import math
from pathlib import Path

import numpy as np
import pytest
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.execution.events import SensedContacts
from rcerrt_ros.execution.executor import (ExecutionErrorCode, ExecutionState, ExecutorConfig,
                                           PlanExecutor, PrimitiveController, stale_reading,
                                           Twist)
from rcerrt_ros.execution.run import (execute_in_simulation, ExecutionOptions, sample_true_start,
                                      SimulatedGripper)
from rcerrt_ros.execution.trace import ExecutionTrace, TraceFormatError
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.forward_model import Action, ActionType, ForwardSimulator, StopReason
from rcerrt_ros.planning.plan import Plan, PlanNode, SensedContact, Signature
from rcerrt_ros.planning.planner import make_planner
from rcerrt_ros.planning.problem import Problem, Termination
from rcerrt_ros.planning.scenario import BeliefSpec, Scenario

ROOT = Path(__file__).resolve().parents[2]
#: A branching plan at delta 0.7 (3 branch points), made by ``python -m rcerrt_ros plan --delta 0.7
#: --seed 1
#: --time-budget 60 --out test/data/plan_grasp_d07_s1.json`` with the planner of commit a689380 (22
#: s).
BRANCHING_PLAN = ROOT / 'test' / 'data' / 'plan_grasp_d07_s1.json'
DT = 0.005
CONFIG_FAST = ExecutorConfig(speed=0.1, rotation_radius=0.5, settle_time=0.05, engage_time=0.05,
                             hold_time=0.0)
#: One update's worth of commanded motion at CONFIG_FAST's speed.
STEP = 0.1 * DT
LEFT_TIP = SensedContact('left_fingertip', 'tip', (0.0, 1.0))
LEFT_TIP_TILTED = SensedContact('left_fingertip', 'tip', (0.6, 0.8))
RIGHT_TIP = SensedContact('right_fingertip', 'tip', (0.0, 1.0))
LEFT_OUTER = SensedContact('left_fingertip', 'outer', (1.0, 0.0))


def _sensed(*contacts: SensedContact, stamp: float) -> SensedContacts:
    return SensedContacts(contacts=frozenset((c.sensor, c.side) for c in contacts),
                          normals={c.sensor: np.array(c.normal) for c in contacts}, stamp=stamp)


def _node(index: int, parent: int, action: Action | None, *contacts: SensedContact,
          goal: bool = False,
          join: int = -1, branch: bool = False, travel_bin: int = -1) -> PlanNode:
    return PlanNode(index, parent, action, np.zeros((1, 3)), (),
                    Signature(tuple(sorted(contacts, key=lambda c: c.key)), travel_bin),
                    is_goal=goal, join=join, is_branch_point=branch)


def _plan(nodes: list[PlanNode], proprioception: bool = False) -> Plan:
    for node in nodes:
        if node.parent >= 0:
            nodes[node.parent].children.append(node.id)
    return Plan('rcerrt', 'grasp', nodes, proprioception=proprioception, travel_resolution=0.1)


GUARDED_DOWN = Action(ActionType.GUARDED, np.array([0.0, -1.0, 0.0]))
CONNECT_RIGHT = Action(ActionType.CONNECT, np.array([0.1, 0.0, 0.05]))
SLIDE_LEFT = Action(ActionType.SLIDE, np.array([-0.3, -0.1, 0.0]))


def branching_plan() -> Plan:
    """
    0 --guarded--> {1: left tip (0,1) | 2: right tip | 3: left tip tilted | 4.

    No contact}; 1 --connect--> 5 goal; 2 --slide--> 6 {left tip} joins 1; 3 dead end; 4
    --connect--> 7 goal.
    """
    return _plan([
        _node(0, -1, None, branch=True),
        _node(1, 0, GUARDED_DOWN, LEFT_TIP),
        _node(2, 0, GUARDED_DOWN, RIGHT_TIP),
        _node(3, 0, GUARDED_DOWN, LEFT_TIP_TILTED),
        _node(4, 0, GUARDED_DOWN),
        _node(5, 1, CONNECT_RIGHT, goal=True),
        _node(6, 2, SLIDE_LEFT, LEFT_TIP, join=1),
        _node(7, 4, CONNECT_RIGHT, goal=True),
    ])


class _Driver:
    """Drives an executor at 200 Hz with a scripted sensed-contact function of (time, travel)."""

    def __init__(self, executor: PlanExecutor, t0: float = 0.0) -> None:
        self.executor = executor
        self.time = t0
        self.twists: list[Twist] = []
        executor.start(t0)

    def run(self, contacts, until: float = 60.0) -> list[Twist]:
        """``contacts(driver)`` returns the sensed contacts at the current time."""
        while not self.executor.state.terminal and self.time < until:
            twist = self.executor.update(self.time, _sensed(*contacts(self), stamp=self.time))
            self.twists.append(twist)
            self.time += DT
        return self.twists

    @property
    def travel(self) -> float:
        primitive = self.executor.primitive
        return primitive.travel if primitive is not None else math.nan


def test_guarded_move_stops_on_new_contact_and_branch_is_chosen_by_signature() -> None:
    executor = PlanExecutor(branching_plan(), CONFIG_FAST)
    driver = _Driver(executor)
    contact_at = 0.3
    twists = driver.run(lambda d: (LEFT_TIP,) if executor.current_node == 0
                        and d.travel >= contact_at else ())
    assert executor.state is ExecutionState.SUCCEEDED
    assert executor.error_code is ExecutionErrorCode.NONE
    assert np.allclose(twists[0].as_array(), (0.0, -0.1, 0.0))
    assert executor.branches_taken == ['node 0 -> 1 on left_fingertip.tip (0.00, 1.00)']
    assert executor.visited_nodes == [0, 1, 5]
    guarded, connect = executor.primitive_results
    assert guarded.reason is StopReason.SENSED_CONTACT
    assert contact_at < guarded.travel <= contact_at + 2 * STEP + 1e-9
    assert guarded.keys == frozenset({'left_fingertip.tip'})
    assert connect.reason is StopReason.LENGTH_REACHED
    kinds = [e.kind for e in executor.events]
    assert kinds.count('action') == 2 and 'branch' in kinds and kinds[-1] == 'succeeded'


def test_branch_tie_broken_by_nearest_normal() -> None:
    executor = PlanExecutor(branching_plan(), CONFIG_FAST)
    tilted = SensedContact('left_fingertip', 'tip', (0.5, 0.866))
    driver = _Driver(executor)
    driver.run(lambda d: (tilted,) if d.time > 0.2 else ())
    assert executor.branches_taken[0].startswith('node 0 -> 3 on left_fingertip.tip (0.50, 0.87)')


def test_dead_end_branch_fails_with_goal_not_reached() -> None:
    executor = PlanExecutor(branching_plan(), CONFIG_FAST)
    driver = _Driver(executor)
    twists = driver.run(lambda d: (LEFT_TIP_TILTED,) if d.time > 0.2 else ())
    assert executor.state is ExecutionState.FAILED
    assert executor.error_code is ExecutionErrorCode.GOAL_NOT_REACHED
    assert twists[-1].is_zero


def test_unmatched_signature_stops_with_zero_twist_and_names_the_event() -> None:
    executor = PlanExecutor(branching_plan(), CONFIG_FAST)
    driver = _Driver(executor)
    twists = driver.run(lambda d: (LEFT_OUTER,) if d.time > 0.2 else ())
    assert executor.state is ExecutionState.FAILED
    assert executor.error_code is ExecutionErrorCode.NO_MATCHING_BRANCH
    assert 'left_fingertip.outer (1.00, 0.00)' in executor.error_msg
    assert ('left_fingertip.tip (0.00, 1.00)' in executor.error_msg
            and 'node 2' in executor.error_msg)
    assert twists[-1].is_zero
    assert executor.update(driver.time, _sensed(stamp=driver.time)).is_zero


def test_mismatch_at_a_non_branch_node_fails() -> None:
    executor = PlanExecutor(branching_plan(), CONFIG_FAST)
    driver = _Driver(executor)
    # Left tip first (branch 1), then the connect ends with the right tip instead of the left one.
    driver.run(lambda d: (LEFT_TIP,) if executor.current_node == 0 and d.time > 0.2
               else ((RIGHT_TIP,) if executor.current_node == 1 else ()))
    assert executor.error_code is ExecutionErrorCode.NO_MATCHING_BRANCH
    assert ('right_fingertip.tip' in executor.error_msg
            and 'expected {no contact} at node 5' in executor.error_msg)
    assert executor.current_node == 1


def test_join_is_followed_after_the_merge_branch() -> None:
    executor = PlanExecutor(branching_plan(), CONFIG_FAST)
    driver = _Driver(executor)

    def contacts(d: _Driver) -> tuple[SensedContact, ...]:
        if executor.current_node == 0:
            return (RIGHT_TIP,) if d.time > 0.2 else ()
        if executor.current_node == 2:
            # The slide keeps the right tip for 0.2 m, then the left one lands instead.
            return (RIGHT_TIP,) if d.travel < 0.2 else (LEFT_TIP,)
        return ()

    driver.run(contacts)
    assert executor.state is ExecutionState.SUCCEEDED
    assert executor.visited_nodes == [0, 2, 6, 1, 5]
    slide = executor.primitive_results[1]
    assert slide.reason is StopReason.CONTACT_CHANGED
    assert 0.2 < slide.travel <= 0.2 + 2 * STEP + 1e-9
    assert any(e.kind == 'join' and e.payload.join == 1 for e in executor.events)


#: The goal connect of :func:`branching_plan` (node 1 -> 5): 0.103 m in the metric.
CONNECT_LENGTH = float(np.linalg.norm([0.1, 0.0, 0.025]))


@pytest.mark.parametrize(('pressed_from', 'blocked'), [(0.05, True), (0.09, False)])
def test_a_connect_pressed_beyond_its_model_figure_and_margin_stops_blocked(
        pressed_from: float, blocked: bool) -> None:
    # Node 5's connect may press 0.01 m in the model; with a 0.02 m margin the executor allows
    # 0.03 m. A pad sensed from 0.05 m on presses 0.053 m, one from 0.09 m on only 0.013 m.
    plan = branching_plan().with_pressed_travel({5: 0.01})
    executor = PlanExecutor(plan, replace(CONFIG_FAST, pressed_margin=0.02))
    driver = _Driver(executor)
    driver.run(lambda d: (LEFT_TIP,) if executor.current_node == 0 and d.time > 0.2
               or executor.current_node == 1 and d.travel >= pressed_from else ())
    connect = executor.primitive_results[1]
    if not blocked:
        assert executor.state is ExecutionState.FAILED  # the connect ends in a contact
        assert connect.reason is StopReason.LENGTH_REACHED
        assert 'blocked' not in executor.error_msg
        return
    assert executor.error_code is ExecutionErrorCode.NO_MATCHING_BRANCH
    assert connect.reason is StopReason.BLOCKED
    assert 0.03 < connect.pressed <= 0.03 + 2 * STEP + 1e-9
    assert connect.travel < CONNECT_LENGTH - 0.01
    assert ('the connect to node 5 was blocked' in executor.error_msg
            and 'the plan allows 0.030 m (0.010 m in the model' in executor.error_msg)
    assert executor.current_node == 1 and driver.twists[-1].is_zero


def test_a_connect_without_a_model_figure_or_with_an_infinite_margin_is_not_checked() -> None:
    for plan, margin in ((branching_plan(), 0.02),
                         (branching_plan().with_pressed_travel({5: 0.0}), math.inf)):
        executor = PlanExecutor(plan, replace(CONFIG_FAST, pressed_margin=margin))
        driver = _Driver(executor)
        driver.run(lambda d: (LEFT_TIP,) if executor.current_node == 0 and d.time > 0.2
                   or executor.current_node == 1 and d.travel >= 0.01 else ())
        assert executor.primitive_results[1].reason is StopReason.LENGTH_REACHED
        assert executor.primitive_results[1].pressed > 0.08


def test_guarded_and_slide_moves_are_not_checked_for_pressing() -> None:
    controller = PrimitiveController(SLIDE_LEFT, frozenset({'left_fingertip.tip'}), CONFIG_FAST,
                                     0.0, pressed_limit=0.0)
    assert controller.pressed_limit == math.inf
    with pytest.raises(ProblemError, match='executor.pressed_margin'):
        replace(CONFIG_FAST, pressed_margin=-0.1)


def test_hold_keeps_pressing_after_the_event_and_reads_the_signature_after_it() -> None:
    config = replace(CONFIG_FAST, hold_time=0.03)
    action = Action(ActionType.GUARDED, np.array([0.5, 0.0, 0.0]))
    controller = PrimitiveController(action, frozenset({'left_fingertip.tip'}), config, 0.0)
    now, event_at, twists = 0.0, None, []
    while not controller.done:
        travel = controller.travel
        if travel < 0.2:
            contacts = (LEFT_TIP,)
        else:
            event_at = event_at if event_at is not None else now
            # The right tip lands; its impact unloads the left tip for 10 ms.
            contacts = (RIGHT_TIP,) if now - event_at < 0.01 else (LEFT_TIP, RIGHT_TIP)
        twists.append(controller.update(now, _sensed(*contacts, stamp=now)))
        now += DT
    result = controller.result
    assert result.reason is StopReason.SENSED_CONTACT
    assert result.keys == frozenset({'left_fingertip.tip', 'right_fingertip.tip'})
    assert 0.2 + 0.03 * 0.1 <= result.travel <= 0.2 + 0.03 * 0.1 + 3 * STEP
    assert result.stopped - event_at == pytest.approx(0.03, abs=1.5 * DT)


def test_an_event_gone_by_the_end_of_the_hold_does_not_stop_the_motion() -> None:
    """
    Check that a pad chattering over a corner.

    The slide's contact is lost, back within the hold, then lost for good.
    """
    config = replace(CONFIG_FAST, hold_time=0.03)
    action = Action(ActionType.SLIDE, np.array([0.5, 0.0, 0.0]))
    controller = PrimitiveController(action, frozenset({'left_fingertip.tip'}), config, 0.0)
    now = 0.0
    while not controller.done:
        travel = controller.travel
        # Lost at 0.1 m for 2 mm (20 ms, shorter than the hold), lost for good at 0.2 m.
        contacts = () if 0.1 <= travel < 0.102 or travel >= 0.2 else (LEFT_TIP,)
        controller.update(now, _sensed(*contacts, stamp=now))
        now += DT
    result = controller.result
    assert result.reason is StopReason.CONTACT_CHANGED
    assert result.keys == frozenset()
    assert 0.2 + 0.03 * 0.1 <= result.travel <= 0.2 + 0.03 * 0.1 + 3 * STEP


def test_a_guarded_move_goes_on_after_a_bounce() -> None:
    """Check that a new contact gone again when the hold ends (a bounce) ends no guarded move."""
    config = replace(CONFIG_FAST, hold_time=0.03)
    action = Action(ActionType.GUARDED, np.array([0.5, 0.0, 0.0]))
    controller = PrimitiveController(action, frozenset(), config, 0.0)
    now = 0.0
    while not controller.done:
        travel = controller.travel
        contacts = (RIGHT_TIP,) if 0.1 <= travel < 0.101 or travel >= 0.3 else ()
        controller.update(now, _sensed(*contacts, stamp=now))
        now += DT
    result = controller.result
    assert result.reason is StopReason.SENSED_CONTACT
    assert result.keys == frozenset({'right_fingertip.tip'})
    assert 0.3 < result.travel <= 0.3 + 0.03 * 0.1 + 3 * STEP


def test_a_motion_whose_length_runs_out_in_the_hold_of_a_transient_ends_at_its_length() -> None:
    config = replace(CONFIG_FAST, hold_time=0.03)
    controller = PrimitiveController(Action(ActionType.GUARDED, np.array([0.1, 0.0, 0.0])),
                                     frozenset(), config, 0.0)
    now = 0.0
    while not controller.done:
        # A bounce 1 mm before the end, gone within the hold, which outlasts the length.
        contacts = (RIGHT_TIP,) if 0.099 <= controller.travel < 0.0995 else ()
        controller.update(now, _sensed(*contacts, stamp=now))
        now += DT
    assert controller.result.reason is StopReason.LENGTH_REACHED
    assert controller.result.keys == frozenset()
    assert controller.result.travel == pytest.approx(0.1)


def test_connect_commands_exactly_its_displacement(scenario: Scenario) -> None:
    config = ExecutorConfig.from_scenario(scenario)
    controller = PrimitiveController(CONNECT_RIGHT, frozenset(), config, 0.0)
    now, displacement = 0.0, np.zeros(3)
    while not controller.done:
        twist = controller.update(now, _sensed(stamp=now))
        displacement += twist.as_array() * DT
        now += DT
    length = config.length(CONNECT_RIGHT.motion)
    assert np.allclose(displacement, CONNECT_RIGHT.motion, atol=1e-12)
    assert np.allclose(controller.result.displacement, CONNECT_RIGHT.motion, atol=1e-12)
    assert controller.result.stopped == pytest.approx(length / config.speed, abs=DT)
    assert controller.result.finished - controller.result.stopped == pytest.approx(
        config.settle_time, abs=DT)


def test_guarded_without_contact_ends_at_its_maximum_length() -> None:
    executor = PlanExecutor(branching_plan(), CONFIG_FAST)
    driver = _Driver(executor)
    driver.run(lambda d: ())
    assert executor.state is ExecutionState.SUCCEEDED
    guarded = executor.primitive_results[0]
    assert guarded.reason is StopReason.LENGTH_REACHED
    assert guarded.travel == pytest.approx(1.0)
    assert executor.branches_taken == ['node 0 -> 4 on {no contact}']


def test_guarded_ignores_contacts_it_started_with() -> None:
    action = Action(ActionType.GUARDED, np.array([0.2, 0.0, 0.0]))
    controller = PrimitiveController(action, frozenset({'left_fingertip.tip'}), CONFIG_FAST, 0.0)
    now = 0.0
    while not controller.done:
        controller.update(now, _sensed(LEFT_TIP, stamp=now))
        now += DT
    assert controller.result.reason is StopReason.LENGTH_REACHED
    assert controller.result.keys == frozenset({'left_fingertip.tip'})


def test_slide_ignores_unloading_during_engage_then_ends_on_loss() -> None:
    controller = PrimitiveController(SLIDE_LEFT, frozenset({'left_fingertip.tip'}), CONFIG_FAST,
                                     0.0)
    now = 0.0
    # No force for the first 30 ms (the settle unloaded the pad), contact for 0.5 s, then lost.
    while not controller.done:
        loaded = 0.03 <= now < 0.5
        controller.update(now, _sensed(*((LEFT_TIP,) if loaded else ()), stamp=now))
        now += DT
    assert controller.result.reason is StopReason.CONTACT_CHANGED
    assert controller.result.stopped == pytest.approx(0.5, abs=1.5 * DT)
    assert controller.result.keys == frozenset()


@pytest.mark.parametrize('outer_may_be_tip, reason', [
    (True, StopReason.LENGTH_REACHED),    # the flip is within the margins: no event
    (False, StopReason.CONTACT_CHANGED),  # the reading is outer only: the contact changed
])
def test_a_slide_ends_on_a_side_change_only_beyond_the_margins(outer_may_be_tip, reason) -> None:
    # Dragged, the left pad's reading flips from its tip to its outer side after 0.1 s.
    controller = PrimitiveController(SLIDE_LEFT, frozenset({'left_fingertip.tip'}), CONFIG_FAST,
                                     0.0)
    sides = {'outer', 'tip'} if outer_may_be_tip else {'outer'}
    alternatives = {'left_fingertip': frozenset(sides)}
    now = 0.0
    while not controller.done:
        sensed = _sensed(LEFT_TIP if now < 0.1 else LEFT_OUTER, stamp=now)
        if now >= 0.1:
            sensed = replace(sensed, alternatives=alternatives)
        controller.update(now, sensed)
        now += DT
    assert controller.result.reason is reason
    assert controller.result.keys == frozenset({'left_fingertip.outer'})


def test_a_reading_within_the_margins_is_read_on_the_expected_side() -> None:
    sensed = replace(_sensed(LEFT_OUTER, RIGHT_TIP, stamp=0.0),
                     alternatives={'left_fingertip': frozenset({'outer', 'tip'}),
                                   'right_fingertip': frozenset({'tip'})})
    expected = {'left_fingertip.tip', 'right_fingertip.tip'}
    assert sensed.read_as(frozenset({'left_fingertip.tip'})) == expected
    assert sensed.read_as(frozenset({'right_fingertip.inner'})) == sensed.sides
    assert sensed.read_as(frozenset()) == sensed.sides


@pytest.mark.parametrize('reload_at, lost_at, engage_limit, stopped_at', [
    # reloaded after engage_time, before the limit: the later loss ends it
    (0.12, 0.5, 0.3, 0.5),
    (None, None, 0.3, 0.3),    # never reloaded: the loss counts at the limit
    (None, None, 0.0, 0.05),   # no limit (the in-process default): the loss counts at engage_time
    # reloaded and lost within engage_time: counts at engage_time, as before
    (0.02, 0.04, 0.3, 0.05),
])
def test_slide_waits_for_a_late_reload_up_to_the_engage_limit(reload_at, lost_at, engage_limit,
                                                              stopped_at) -> None:
    config = replace(CONFIG_FAST, engage_limit=engage_limit)
    controller = PrimitiveController(SLIDE_LEFT, frozenset({'left_fingertip.tip'}), config, 0.0)
    now = 0.0
    while not controller.done:
        loaded = reload_at is not None and reload_at <= now < lost_at
        controller.update(now, _sensed(*((LEFT_TIP,) if loaded else ()), stamp=now))
        now += DT
    assert controller.result.reason is StopReason.CONTACT_CHANGED
    assert controller.result.stopped == pytest.approx(stopped_at, abs=1.5 * DT)
    assert controller.result.keys == frozenset()


def test_a_negative_engage_limit_is_refused() -> None:
    with pytest.raises(ProblemError, match='executor.engage_limit: must be a finite number >= 0'):
        ExecutorConfig(engage_limit=-0.1)


def test_signature_keeps_contacts_unloaded_during_the_settle_and_adds_late_ones() -> None:
    action = Action(ActionType.CONNECT, np.array([0.05, 0.0, 0.0]))
    controller = PrimitiveController(action, frozenset(), CONFIG_FAST, 0.0)
    now = 0.0
    while not controller.done:
        moving = controller.phase.value == 'moving'
        contacts = (LEFT_TIP,) if moving and now > 0.3 else ((RIGHT_TIP,) if not moving else ())
        controller.update(now, _sensed(*contacts, stamp=now))
        now += DT
    assert controller.result.keys == frozenset({'left_fingertip.tip', 'right_fingertip.tip'})


def test_cancel_stops_with_zero_twist() -> None:
    executor = PlanExecutor(branching_plan(), CONFIG_FAST)
    driver = _Driver(executor)
    driver.run(lambda d: (), until=0.5)
    assert not driver.twists[-1].is_zero
    assert executor.cancel().is_zero
    assert executor.state is ExecutionState.CANCELED
    assert executor.error_code is ExecutionErrorCode.CANCELED
    assert executor.update(driver.time, _sensed(stamp=driver.time)).is_zero
    preempted = PlanExecutor(branching_plan(), CONFIG_FAST)
    preempted.start(0.0)
    preempted.cancel(0.1, ExecutionErrorCode.PREEMPTED, 'a newer goal')
    assert (preempted.error_code is ExecutionErrorCode.PREEMPTED
            and preempted.error_msg == 'a newer goal')


def test_stale_sensors_fail() -> None:
    executor = PlanExecutor(branching_plan(), CONFIG_FAST)
    executor.start(0.0)
    assert not executor.update(0.0, _sensed(stamp=0.0)).is_zero
    assert executor.update(1.0, _sensed(stamp=0.2)).is_zero
    assert executor.error_code is ExecutionErrorCode.STALE_SENSORS
    never = PlanExecutor(branching_plan(), CONFIG_FAST)
    never.start(0.0)
    never.update(0.1, SensedContacts(frozenset(), {}, math.nan))
    assert never.state is ExecutionState.EXECUTING
    never.update(1.0, SensedContacts(frozenset(), {}, math.nan))
    assert never.error_code is ExecutionErrorCode.STALE_SENSORS


def test_one_stale_rule_counts_a_source_without_a_reading_in_the_run_from_its_start() -> None:
    topic = '/gripper/left_fingertip/wrench'
    assert stale_reading({topic: 9.7}, 10.0, 9.0, 0.5, 'sensor_timeout') == ''
    assert stale_reading({topic: 9.2}, 10.0, 9.0, 0.5, 'sensor_timeout') == (
        f'the last wrench on {topic} is 0.80 s old (sensor_timeout 0.50 s)')
    # a reading from before the run, or none: the age counts from the start
    assert stale_reading({topic: 1.0}, 9.4, 9.0, 0.5, 'sensor_timeout') == ''
    assert stale_reading({'a': 5.0, topic: math.nan}, 9.6, 9.0, 0.5, 'limit') == (
        'no wrench on a in the 0.60 s since the start (limit 0.50 s)')


def test_primitive_timeout() -> None:
    executor = PlanExecutor(branching_plan(), CONFIG_FAST)
    executor.start(0.0)
    executor.update(0.0, _sensed(stamp=0.0))
    executor.update(100.0, _sensed(stamp=100.0))
    assert executor.error_code is ExecutionErrorCode.TIMEOUT
    assert executor.last_twist.is_zero


def test_invalid_plan_and_unexpected_start_contact() -> None:
    no_goal = _plan([_node(0, -1, None), _node(1, 0, CONNECT_RIGHT)])
    executor = PlanExecutor(no_goal, CONFIG_FAST)
    assert executor.start(0.0) is ExecutionState.FAILED
    assert executor.error_code is ExecutionErrorCode.INVALID_PLAN
    executor = PlanExecutor(branching_plan(), CONFIG_FAST)
    executor.start(0.0)
    assert executor.update(0.0, _sensed(LEFT_TIP, stamp=0.0)).is_zero
    assert executor.error_code is ExecutionErrorCode.NO_MATCHING_BRANCH
    assert 'at the start' in executor.error_msg


def test_proprioception_picks_the_nearest_travel_bin() -> None:
    plan = _plan([_node(0, -1, None, branch=True),
                  _node(1, 0, GUARDED_DOWN, LEFT_TIP, travel_bin=2),
                  _node(2, 0, GUARDED_DOWN, LEFT_TIP, travel_bin=7),
                  _node(3, 1, CONNECT_RIGHT, LEFT_TIP, goal=True),
                  _node(4, 2, CONNECT_RIGHT, LEFT_TIP, goal=True)], proprioception=True)
    for contact_at, child in ((0.25, 1), (0.62, 2), (0.48, 1)):
        executor = PlanExecutor(plan, CONFIG_FAST)
        _Driver(executor).run(lambda d: (LEFT_TIP,) if executor.current_node != 0
                              or d.travel >= contact_at else ())
        assert executor.visited_nodes[1] == child, contact_at
        assert f'travel bin {int(contact_at / 0.1)}' in executor.branches_taken[0]


def test_accept_unloaded_tolerates_missing_contacts_of_silent_pads() -> None:
    both = (LEFT_TIP, RIGHT_TIP)
    plan = _plan([_node(0, -1, None), _node(1, 0, GUARDED_DOWN, *both),
                  _node(2, 1, CONNECT_RIGHT, goal=True)])
    for accept, sensed, state in ((False, (RIGHT_TIP,), ExecutionState.FAILED),
                                  (True, (RIGHT_TIP,), ExecutionState.SUCCEEDED),
                                  (True, (RIGHT_TIP, LEFT_OUTER), ExecutionState.FAILED)):
        executor = PlanExecutor(plan, replace(CONFIG_FAST, accept_unloaded=accept))
        _Driver(executor).run(lambda d: sensed if executor.current_node == 0 and d.time > 0.2
                              else ())
        assert executor.state is state, (accept, sensed, executor.error_msg)
        if state is ExecutionState.SUCCEEDED:
            assert any(e.kind == 'unloaded' and e.payload.missing == ('left_fingertip.tip',)
                       for e in executor.events)


def test_trace_json_round_trip_is_lossless(tmp_path: Path) -> None:
    trace = ExecutionTrace('grasp', 'rcerrt', 3, [0.1, -0.55, 1 / 3],
                           {'min': [0.0, 0.0, 0.0], 'max': [1.0, 1.0, 1.0]}, 50.0,
                           poses=[[0.0, 0.1, -0.55, 1 / 3], [0.02, 0.1 + 1e-17, -0.55, math.pi]],
                           twists=[[0.0, 0.1, 0.0, 0.0]], applied_twists=[[0.0, 0.1, 0.0, 0.0]],
                           contact_events=[{'t': 0.5, 'sensor': 'left_fingertip', 'side': 'tip',
                                            'normal': [0.0, 1.0],
                                            'force': 8.123456789012345, 'in_contact': True,
                                            'pose': [0.1, -1.0, 0.2]}],
                           actions=[{'t': 0.0, 'node': 0, 'targets': [1, 2], 'type': 'guarded',
                                     'motion': [0, -1, 0],
                                     'pose': [0.1, -0.55, 0.0]}],
                           branch_decisions=[{'t': 0.6, 'node': 0, 'child': 1,
                                              'keys': ['left_fingertip.tip'],
                                              'text': 'node 0 -> 1 on ...',
                                              'pose': [0.1, -1.0, 0.2]}],
                           outcome={'success': True, 'error_code': 0})
    path = tmp_path / 'trace.json'
    trace.save(path)
    assert ExecutionTrace.load(path) == trace
    with pytest.raises(TraceFormatError):
        ExecutionTrace.from_json('{"format": "other"}')


# -------------------------------------------------------------------------------------- end to end

def test_plan_at_small_delta_executes_to_the_goal(scenario: Scenario) -> None:
    spec = scenario.start
    low_delta = scenario.with_start(BeliefSpec(spec.mean, np.array([0.01, 0.01, 0.01]),
                                               spec.particles,
                                               spec.truncation))
    planner = make_planner('rcerrt', Problem(low_delta, seed=0))
    assert planner.solve(Termination(time_budget=20.0))
    plan = planner.plan()
    start = sample_true_start(low_delta, np.random.default_rng(5))
    result = execute_in_simulation(plan, low_delta, start, seed=5,
                                   options=ExecutionOptions(check_agreement=True))
    assert result.success, result.events_text
    assert result.state is ExecutionState.SUCCEEDED and result.in_goal
    assert result.position_error < 0.05
    assert result.visited_nodes[0] == 0 and plan.nodes[result.visited_nodes[-1]].is_goal
    assert result.agreement == 1.0
    trace = result.trace
    assert trace.poses[0][1:] == pytest.approx(list(start))
    assert trace.outcome['success'] and trace.actions
    assert ExecutionTrace.from_json(trace.to_json()) == trace


def test_motion_noise_scales_the_applied_twists_per_primitive(scenario: Scenario) -> None:
    move = Action(ActionType.CONNECT, np.array([0.1, -0.05, 0.05]))
    plan = _plan([_node(0, -1, None), _node(1, 0, move), _node(2, 1, move, goal=True)])
    result = execute_in_simulation(plan, scenario, np.array([0.0, -0.55, 0.0]), seed=4,
                                   options=ExecutionOptions(motion_noise=(0.1, 0.1, 0.1)))
    assert result.state is ExecutionState.SUCCEEDED
    commanded = {row[0]: np.array(row[1:]) for row in result.trace.twists if any(row[1:])}
    factors = [(row[0], np.array(row[1:]) / commanded[row[0]])
               for row in result.trace.applied_twists
               if row[0] in commanded]
    second = result.trace.actions[1]['t']
    first_factors = [f for t, f in factors if t < second]
    second_factors = [f for t, f in factors if t >= second]
    assert first_factors and second_factors
    assert all(np.allclose(f, first_factors[0]) for f in first_factors)
    assert not np.allclose(first_factors[0], 1.0) and not np.allclose(first_factors[0],
                                                                      second_factors[0])
    assert not np.allclose(result.final_pose - np.array([0.0, -0.55, 0.0]), 2 * move.motion,
                           atol=1e-3)


#: True starts (delta 0.7, ``sample_true_start`` with seeds 1003 and 1004) for the stored branching
#: plan; the first takes the left-tip branch at node 4, both take branches at nodes 12 and 13.
BRANCHING_STARTS = [(-0.010217323059579484, -0.5512056376369172, -0.9973379531948137),
                    (0.00013640195228050166, -0.5506271425885371, 0.17441023665843414)]


def test_branching_plan_executes_and_reports_the_branch_taken(scenario: Scenario) -> None:
    plan = Plan.load(BRANCHING_PLAN)
    assert plan.branch_points
    successes = []
    for index, start in enumerate(BRANCHING_STARTS):
        result = execute_in_simulation(plan, scenario, np.array(start), seed=index)
        assert result.branches_taken, result.events_text
        assert len(result.trace.branch_decisions) == len(result.branches_taken)
        if result.success:
            successes.append(result)
    assert successes, 'no start reached the goal'
    result = successes[0]
    branch_children = {c for n in plan.branch_points for c in n.children}
    taken = [n for n in result.visited_nodes if n in branch_children]
    assert taken and any(text.startswith(f'node {plan.nodes[taken[0]].parent} -> {taken[0]} on ')
                         for text in result.branches_taken)


def test_a_slide_through_a_middleware_needs_an_engage_time_that_covers_the_latency(
        scenario: Scenario) -> None:
    """
    Check the executor node's engage time (0.1 s) and limit (0.3 s).

    They are compared with the in-process ones (0.05 s, none).
    ones (0.05 s, none).

    The left pad rests on the floor, unloaded, and a slide along the floor presses it again. In
    process the detector sees every 1 ms step, so the reload is seen within the engage time. With
    the node's stream (200 Hz wrenches, each the average of its period) and 20 ms each way for
    wrenches and twists, the reload is seen after about 60 ms: 0.05 s reads the unloaded pad as a
    loss, but the tip is sensed again before the 30 ms hold ends, so the slide goes on as in
    process (without an engage time it stops after 3 mm, as ``make demo`` showed at node 19 in 2 of
    5 runs before the hold was checked). At 50 ms each way (a loaded machine) neither 0.1 s nor the
    hold covers the round trip, and the engage limit, which waits for the tip to be sensed again,
    does.
    """
    model = ContactModel(scenario)
    landed = ForwardSimulator.for_scenario(model).simulate(
        np.array([[0.9, -1.0, 0.0]]),
        Action(ActionType.GUARDED, np.array([0.0, -1.0, 0.0]))).configs[0]
    slide = Action(ActionType.SLIDE, np.array([-0.3, -0.15, 0.0]))
    start_keys = frozenset({'left_fingertip.tip'})

    def slide_once(engage_time: float, engage_limit: float = 0.0, **link: float):
        gripper = SimulatedGripper(scenario, **link)
        gripper.reset(landed)
        config = replace(ExecutorConfig.from_scenario(scenario), engage_time=engage_time,
                         engage_limit=engage_limit)
        return gripper.execute_primitive(slide, start_keys, config, control_rate=100.0).result

    direct = slide_once(0.05)
    assert direct.reason is StopReason.CONTACT_CHANGED and direct.travel > 0.05
    assert direct.keys == {'left_fingertip.tip', 'right_fingertip.tip'}     # the right pad landed
    unengaged = slide_once(0.0, sensor_period=0.005, latency=0.02)
    assert unengaged.reason is StopReason.CONTACT_CHANGED and unengaged.travel < 0.02
    assert 'right_fingertip.tip' not in unengaged.keys
    covered = slide_once(0.05, sensor_period=0.005, latency=0.02)
    assert covered.reason is StopReason.CONTACT_CHANGED and covered.keys == direct.keys
    assert abs(covered.travel - direct.travel) < 0.01
    # A loaded machine more than doubles the delay: 0.1 s no longer covers it, the node's
    # engage_limit does.
    slower = slide_once(0.1, sensor_period=0.005, latency=0.05)
    assert slower.reason is StopReason.CONTACT_CHANGED and slower.travel < 0.02
    assert 'right_fingertip.tip' not in slower.keys
    waited = slide_once(0.1, engage_limit=0.3, sensor_period=0.005, latency=0.05)
    assert waited.reason is StopReason.CONTACT_CHANGED and waited.keys == direct.keys
    # The landing of the right pad, which ends the slide, is seen a round trip (0.1 s: 10 mm) later
    # too.
    assert abs(waited.travel - direct.travel) < 0.01 + 2 * 0.05 * 0.1


@pytest.mark.parametrize('link', [{'latency': -0.01}, {'sensor_period': -0.005}])
def test_a_negative_sensor_period_or_latency_is_refused(scenario: Scenario, link: dict) -> None:
    with pytest.raises(ProblemError, match=f'{next(iter(link))}: must be >= 0'):
        SimulatedGripper(scenario, **link)


def test_a_reading_and_an_expected_signature_are_written_alike() -> None:
    from rcerrt_ros.execution.executor import describe_sensed
    from rcerrt_ros.planning.plan import SensedContact, Signature

    expected = Signature((SensedContact('left_fingertip', 'tip', (0.0, 1.0)),
                          SensedContact('right_fingertip', 'inner', (-1.0, 0.0))), travel_bin=2)
    sensed = describe_sensed(expected.keys, {'left_fingertip': np.array([0.0, 1.0]),
                                             'right_fingertip': np.array([-1.0, 0.0])}, 2)
    assert expected.describe() == '{' + sensed.replace(' travel', '} travel', 1)
    assert sensed == ('left_fingertip.tip (0.00, 1.00), right_fingertip.inner (-1.00, 0.00) '
                      'travel bin 2')
    assert describe_sensed(frozenset(), {}) == Signature().describe() == '{no contact}'
