"""Tests of the planner-model versus pymunk signature agreement check (no ROS)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rcerrt_ros.execution.agreement import (AgreementCase, AgreementChecker, AgreementReport,
                                            AgreementSample, force_signature, measure_agreement,
                                            plan_samples, quasi_static_forces, sample_actions)
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.forward_model import Action, ActionType, StopReason
from rcerrt_ros.planning.plan import Plan
from rcerrt_ros.planning.scenario import Scenario

ROOT = Path(__file__).resolve().parents[2]
BRANCHING_PLAN = ROOT / 'test' / 'data' / 'plan_grasp_d07_s1.json'
#: Left pad's bottom on the floor: pad bottom at -0.757 in the gripper frame, floor top at -2.50.
LEFT_PAD_ON_FLOOR = np.array([0.0, -2.50 + 0.757, 0.0])
DAMPING, RHO, THRESHOLD = 80.0, 0.5, 1.0


def test_quasi_static_force_of_a_pressed_pad(model: ContactModel) -> None:
    forces = quasi_static_forces(model, LEFT_PAD_ON_FLOOR, np.array([0.0, -0.1, 0.0]), DAMPING,
                                 RHO)
    assert set(forces) == {'left_fingertip'}
    force = forces['left_fingertip']
    assert force[0] == pytest.approx(0.0, abs=1e-6) and 1.0 < force[1] <= DAMPING * 0.1 + 1e-9
    assert force_signature(model, LEFT_PAD_ON_FLOOR, np.array([0.0, -0.1, 0.0]), DAMPING, RHO,
                           THRESHOLD) \
        == frozenset({'left_fingertip.tip'})


@pytest.mark.parametrize('twist', [(0.0, 0.1, 0.0), (0.1, 0.0, 0.0)],
                         ids=['leaving', 'sliding along'])
def test_a_touching_pad_the_command_does_not_press_is_not_sensed(model: ContactModel,
                                                                 twist: tuple) -> None:
    summary = model.summarize(LEFT_PAD_ON_FLOOR[None, :])
    # the geometric signature senses it
    assert model.sensed_sides(summary.bits, summary.normals).any()
    assert force_signature(model, LEFT_PAD_ON_FLOOR, np.array(twist), DAMPING, RHO,
                           THRESHOLD) == frozenset()


def _sample(predicted: set[str], observed: set[str], end_offset: float = 0.0,
            reasons: tuple[StopReason, StopReason] = (StopReason.SENSED_CONTACT,
                                                      StopReason.SENSED_CONTACT),
            geometric: set[str] | None = None) -> AgreementSample:
    case = AgreementCase('belief', np.zeros(3),
                         Action(ActionType.GUARDED, np.array([0.0, -1.0, 0.0])), frozenset())
    return AgreementSample(case, frozenset(predicted), frozenset(observed), reasons[0], reasons[1],
                           np.zeros(3),
                           np.array([end_offset, 0.0, 0.0]),
                           frozenset(predicted if geometric is None else geometric), frozenset(),
                           1.0, 1.0)


def test_disagreements_are_categorised() -> None:
    left, right, outer = 'left_fingertip.tip', 'right_fingertip.tip', 'left_fingertip.outer'
    assert _sample({left}, {left}).kind == 'agree'
    unloaded = _sample({left, right}, {right})
    assert (unloaded.kind, unloaded.cause) == ('missed', 'unloaded_contact')
    assert _sample({left}, {left, right}).kind == 'extra'
    assert _sample({left}, {outer}).kind == 'wrong_side'
    assert _sample({left}, {right}).kind == 'mixed'
    assert _sample({left}, set(), end_offset=0.05).cause == 'path_diverged'
    assert _sample({left}, set(), end_offset=0.05,
                   reasons=(StopReason.SENSED_CONTACT,
                            StopReason.LENGTH_REACHED)).cause == 'stopped_differently'
    assert _sample({left}, set(), geometric=set()).cause == 'near_contact'
    assert _sample({left}, {left, right}).cause == 'force_without_touch'
    report = AgreementReport([_sample({left}, {left}), _sample({left, right}, {right}),
                              _sample({left}, {outer})])
    assert report.fraction == pytest.approx(1 / 3)
    assert report.by_action() == {'guarded': (1, 3)}
    assert report.by_cause() == {'missed/unloaded_contact': 1, 'wrong_side/force_without_touch': 1}
    assert 'model agreement: 1/3 = 33.3 %' in report.summary()
    json.dumps(report.to_dict())


def test_sampled_cases_follow_the_generator(scenario: Scenario) -> None:
    cases = sample_actions(scenario, 12, seed=3)
    assert len(cases) == 12
    settings = scenario.planner
    for case in cases:
        motion = case.action.motion
        assert (abs(motion[2]) <= settings.max_action_rotation + 1e-12
                or case.action.type is ActionType.CONNECT)
        if case.action.type is ActionType.SLIDE:
            assert case.approach is not None and case.start_keys
        else:
            assert case.approach is None and not case.start_keys
    assert [c.start.tolist() for c in sample_actions(scenario, 12, seed=3)] == [c.start.tolist()
                                                                                for c in cases]


def test_plan_samples_take_every_action_from_its_parent_particles(scenario: Scenario) -> None:
    plan = Plan.load(BRANCHING_PLAN)
    cases = plan_samples(plan, scenario, particles_per_action=2, seed=0)
    parents = [n for n in plan.nodes if n.children]
    assert len(cases) == sum(min(2, len(n.particles)) for n in parents)
    for case in cases:
        node = plan.nodes[case.node]
        assert case.start_keys == node.expected_signature.keys
        assert case.action is plan.nodes[node.children[0]].action
        assert (case.seat is not None) == bool(node.expected_signature.keys)


def test_measured_agreement_on_a_small_sample(scenario: Scenario) -> None:
    # Guarded and connect moves from the start belief agree at 90 to 100 % (200 samples, 0.1 m/s).
    report = measure_agreement(scenario, 8, seed=11, weights=(0.6, 0.0, 0.4))
    assert report.total == 8
    assert report.fraction >= 0.75, report.summary()


def test_the_model_with_friction_follows_pymunk_on_a_pivoting_slide(scenario: Scenario) -> None:
    # The left pad lands tilted on the object's corner, then slides down and right while turning
    # back. Under friction 0.3 pymunk keeps the pad pressed on the corner for the whole slide; the
    # frictionless model lets it slip off at once, the model with friction 0.3 follows pymunk.
    # (Case 5 of sample_actions(grasp, 200, seed=7); a corner contact is sensitive to its start.)
    start = np.array([0.015118295115637772, -0.5444431209819193, -0.0409220880312029])
    slide = np.array([0.2021171885551234, -0.7693913090338987, -0.16953649369591794])
    approach = np.array([-0.07906251789040486, -1.864084192091781, 0.8])
    case = AgreementCase('belief', start, Action(ActionType.SLIDE, slide),
                         frozenset({'left_fingertip.tip'}),
                         approach=Action(ActionType.GUARDED, approach))
    options = {'tracking': 'damper', 'friction': 0.3}
    frictionless = AgreementChecker(scenario.with_planner(model_friction=0.0),
                                    sim_options=options).compare(case)
    rubbing = AgreementChecker(scenario.with_planner(model_friction=0.3, friction_spread=0.0),
                               sim_options=options).compare(case)
    assert frictionless.observed == {'left_fingertip.tip'}
    assert frictionless.observed_reason == StopReason.LENGTH_REACHED
    assert frictionless.predicted == set()
    assert rubbing.agrees, rubbing.describe()
    assert rubbing.predicted_reason == StopReason.LENGTH_REACHED
    distance, turn = rubbing.end_error
    assert distance < 0.04 and turn < 0.05
