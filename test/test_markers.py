"""RViz markers of a known plan: counts, namespaces and frame ids (no DDS needed)."""

import numpy as np
from visualization_msgs.msg import Marker

from rcerrt_ros.nodes.markers import marker_array
from rcerrt_ros.planning.plan import Plan, PlanNode, SensedContact, Signature
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path
from rcerrt_ros.planning.simulation import Action, ActionType


def known_plan() -> Plan:
    """Root -> guarded split into two siblings; the second merges back (join) into the first."""
    left = Signature((SensedContact('left_fingertip', 'tip', (0.0, 1.0)),))
    right = Signature((SensedContact('right_fingertip', 'tip', (0.0, 1.0)),))
    down = Action(ActionType.GUARDED, np.array([0.0, -2.0, 0.0]))
    nodes = [
        PlanNode(0, -1, None, np.array([[0.0, -0.55, 0.0], [0.0, -0.55, 0.3]]), (), Signature(), [1, 2],
                 is_branch_point=True),
        PlanNode(1, 0, down, np.array([[0.0, -1.7, 0.0]]), (), left, [3], is_sibling=True),
        PlanNode(2, 0, down, np.array([[0.1, -1.7, 0.0]]), (), right, [4], is_sibling=True),
        PlanNode(3, 1, Action(ActionType.CONNECT, np.array([0.0, 0.1, 0.0])), np.array([[0.0, -1.6, 0.0]]), (),
                 Signature(), [], is_goal=True),
        PlanNode(4, 2, Action(ActionType.SLIDE, np.array([-0.1, -0.1, 0.0])), np.array([[0.0, -1.7, 0.0]]), (),
                 left, [], join=1),
    ]
    return Plan('rcerrt', 'grasp', nodes)


def test_marker_array_of_a_known_plan():
    scenario = load_scenario(resolve_scenario_path('grasp'))
    plan = known_plan()
    plan.validate()
    array = marker_array(scenario, plan, tree={'nodes': [{'id': 0, 'parent': -1, 'mean': [0, 0, 0]},
                                                         {'id': 1, 'parent': 0, 'mean': [1, 0, 0]}]})
    markers = array.markers
    assert markers[0].action == Marker.DELETEALL
    by_ns = {}
    for marker in markers[1:]:
        by_ns.setdefault(marker.ns, []).append(marker)
        assert marker.header.frame_id == 'world'
    assert len(by_ns['world']) == len(scenario.world.bodies)
    assert len(by_ns['goal']) == 1
    assert len(by_ns['plan_particles']) == len(by_ns['plan_covariance']) == len(plan.nodes)
    assert len(by_ns['plan_nodes'][0].points) == len(plan.nodes)
    labels = sorted(m.text for m in by_ns['branch_labels'])
    assert labels == ['{left_fingertip.tip (0.00, 1.00)}', '{right_fingertip.tip (0.00, 1.00)}']
    edge_points = {m.id: len(m.points) for m in by_ns['plan_edges']}
    assert edge_points == {int(ActionType.CONNECT): 2, int(ActionType.GUARDED): 4, int(ActionType.SLIDE): 2}
    assert len(by_ns['search_tree'][0].points) == 2
    ids = [(m.ns, m.id) for m in markers[1:]]
    assert len(ids) == len(set(ids))
