"""Tests of the free-space chain shortcuts of a plan (no ROS needed)."""

from __future__ import annotations

import numpy as np
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.forward_model import Action, ActionType, ForwardSimulator
from rcerrt_ros.planning.plan import Plan, PlanNode, SensedContact, Signature
from rcerrt_ros.planning.scenario import Scenario
from rcerrt_ros.planning.simplify import PlanLength, shorten_free_chains

START = np.array([[-0.9, -1.2, 0.0], [-0.88, -1.2, 0.05]])
LEFT_TIP = Signature((SensedContact('left_fingertip', 'tip', (0.0, 1.0)),))


def _connect(dx: float, dy: float, dtheta: float = 0.0) -> Action:
    return Action(ActionType.CONNECT, np.array([dx, dy, dtheta]))


def _chain_plan(*motions: Action, middle_signature: Signature = Signature(),
                start: np.ndarray = START) -> Plan:
    """Root, then one node per connect motion, then a guarded move down to a goal node."""
    nodes = [PlanNode(0, -1, None, start.copy(), (), Signature())]
    for action in motions:
        index = len(nodes)
        nodes[-1].children.append(index)
        nodes.append(PlanNode(index, index - 1, action, START.copy(), (), middle_signature))
    index = len(nodes)
    nodes[-1].children.append(index)
    nodes.append(PlanNode(index, index - 1, Action(ActionType.GUARDED, np.array([0.0, -1.0, 0.0])),
                          START.copy(),
                          (), LEFT_TIP, is_goal=True))
    return Plan('rcerrt', 'grasp', nodes)


def _shorten(scenario: Scenario, plan: Plan) -> tuple[Plan, int]:
    model = ContactModel(scenario)
    return shorten_free_chains(plan, ForwardSimulator.for_scenario(model), np.zeros(3),
                               np.random.default_rng(0))


def test_a_back_and_forth_chain_becomes_one_connect(scenario: Scenario) -> None:
    plan = _chain_plan(_connect(0.2, 0.0, 0.5), _connect(-0.1, -0.05, -0.6),
                       _connect(0.0, -0.05, 0.1))
    shortened, taken = _shorten(scenario, plan)
    assert taken == 2
    assert [n.action.type for n in shortened.nodes[1:]] == [ActionType.CONNECT, ActionType.GUARDED]
    assert np.allclose(shortened.nodes[1].action.motion, [0.1, -0.1, 0.0])
    # The merged connect's outcome is the new belief of the node it reaches.
    assert np.allclose(shortened.nodes[1].particles, START + [0.1, -0.1, 0.0])
    assert shortened.nodes[2].is_goal and shortened.nodes[2].expected_signature == LEFT_TIP
    before, after = PlanLength.of(plan, 0.5), PlanLength.of(shortened, 0.5)
    assert (before.actions, after.actions) == (4, 2) and after.path_length < before.path_length
    assert len(plan.nodes) == 5  # the input is not changed


def test_a_node_that_senses_a_contact_is_kept(scenario: Scenario) -> None:
    plan = _chain_plan(_connect(0.2, 0.0), _connect(-0.1, 0.0), middle_signature=LEFT_TIP)
    shortened, taken = _shorten(scenario, plan)
    assert taken == 0 and len(shortened.nodes) == len(plan.nodes)


def test_a_shortcut_through_the_world_is_not_taken(scenario: Scenario) -> None:
    # Left of the object with the pads below its top, up and then over it: the diagonal runs the
    # right pad into the object's left face.
    beside = np.array([[-0.8, -1.6, 0.0], [-0.79, -1.6, 0.02]])
    plan = _chain_plan(_connect(0.0, 0.4), _connect(0.8, 0.0), start=beside)
    shortened, taken = _shorten(scenario, plan)
    assert taken == 0 and len(shortened.nodes) == len(plan.nodes)
    # Without the object in the way (higher up) the same two motions merge.
    above = beside + [0.0, 0.5, 0.0]
    assert _shorten(scenario,
                    _chain_plan(_connect(0.0, 0.4), _connect(0.8, 0.0), start=above))[1] == 1
