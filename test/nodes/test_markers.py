"""
RViz markers of a known plan, gripper state and active node.

Counts, namespaces, frame ids, colours (no DDS).
"""

import numpy as np
import pytest
from rcerrt_ros.nodes.markers import (active_node_markers, clear_markers, force_colour,
                                      gripper_markers, marker_array, PAD_FORCE_RAMP)
from rcerrt_ros.planning.forward_model import Action, ActionType
from rcerrt_ros.planning.plan import Plan, PlanNode, SensedContact, Signature
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path
from visualization_msgs.msg import Marker


def known_plan() -> Plan:
    """Root -> guarded split into two siblings; the second merges back (join) into the first."""
    left = Signature((SensedContact('left_fingertip', 'tip', (0.0, 1.0)),))
    right = Signature((SensedContact('right_fingertip', 'tip', (0.0, 1.0)),))
    down = Action(ActionType.GUARDED, np.array([0.0, -2.0, 0.0]))
    nodes = [
        PlanNode(0, -1, None, np.array([[0.0, -0.55, 0.0], [0.0, -0.55, 0.3]]), (), Signature(),
                 [1, 2],
                 is_branch_point=True),
        PlanNode(1, 0, down, np.array([[0.0, -1.7, 0.0]]), (), left, [3], is_sibling=True),
        PlanNode(2, 0, down, np.array([[0.1, -1.7, 0.0]]), (), right, [4], is_sibling=True),
        PlanNode(3, 1, Action(ActionType.CONNECT, np.array([0.0, 0.1, 0.0])),
                 np.array([[0.0, -1.6, 0.0]]), (),
                 Signature(), [], is_goal=True),
        PlanNode(4, 2, Action(ActionType.SLIDE, np.array([-0.1, -0.1, 0.0])),
                 np.array([[0.0, -1.7, 0.0]]), (),
                 left, [], join=1),
    ]
    return Plan('rcerrt', 'grasp', nodes)


def test_marker_array_of_a_known_plan():
    scenario = load_scenario(resolve_scenario_path('grasp'))
    plan = known_plan()
    plan.validate()
    array = marker_array(scenario, plan,
                         tree={'nodes': [{'id': 0, 'parent': -1, 'mean': [0, 0, 0]},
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
    assert edge_points == {int(ActionType.CONNECT): 2, int(ActionType.GUARDED): 4,
                           int(ActionType.SLIDE): 2}
    assert len(by_ns['search_tree'][0].points) == 2
    # The merge branch (node 4) rejoins node 1; the branch point (node 0) gets a gold ring.
    joins = by_ns['plan_joins'][0].points
    assert [(p.x, p.y) for p in joins] == [pytest.approx((0.0, -1.7)), pytest.approx((0.0, -1.7))]
    assert [m.id for m in by_ns['branch_points']] == [0]
    ring = by_ns['branch_points'][0].points
    assert np.mean([p.x for p in ring[:-1]]) == pytest.approx(0.0, abs=1e-9)
    assert np.mean([p.y for p in ring[:-1]]) == pytest.approx(-0.55, abs=1e-9)
    colours = {(c.r, c.g, c.b) for c in by_ns['plan_nodes'][0].colors}
    assert len(colours) == 4  # branch point, siblings, goal and plain nodes differ
    ids = [(m.ns, m.id) for m in markers[1:]]
    assert len(ids) == len(set(ids))


def _by_namespace(markers: list) -> dict[str, list]:
    grouped: dict[str, list] = {}
    for marker in markers:
        grouped.setdefault(marker.ns, []).append(marker)
    return grouped


def test_force_colour_ramp_from_unloaded_grey_to_full_scale_red():
    grey, yellow, red = (rgb for _, rgb in PAD_FORCE_RAMP)
    assert force_colour(0.0, 10.0) == pytest.approx(grey)
    assert force_colour(5.0, 10.0) == pytest.approx(yellow)
    assert force_colour(10.0, 10.0) == pytest.approx(red)
    assert force_colour(25.0, 10.0) == pytest.approx(red)
    quarter = force_colour(2.5, 10.0)
    assert quarter == pytest.approx(tuple((g + y) / 2 for g, y in zip(grey, yellow)))
    with pytest.raises(ValueError, match='full_scale'):
        force_colour(1.0, 0.0)


def test_gripper_markers_outline_every_polygon_at_the_pose_and_colour_the_pads_by_force():
    scenario = load_scenario(resolve_scenario_path('grasp'))
    gripper = scenario.gripper
    pose = (0.2, -1.0, 0.3)
    array = gripper_markers(scenario, pose, {'left_fingertip': 0.0, 'right_fingertip': 10.0},
                            full_scale=10.0)
    by_ns = _by_namespace(array.markers)
    assert set(by_ns) == {'gripper', 'gripper_pads'}
    assert all(m.header.frame_id == 'world' and m.action == Marker.ADD for m in array.markers)
    assert len(by_ns['gripper']) == len(gripper.parts) + len(gripper.sensors) == 5
    assert [m.type for m in by_ns['gripper']] == [Marker.LINE_STRIP] * 5
    # The palm outline (first) is centred on the pose; every strip is closed.
    palm = by_ns['gripper'][0].points
    assert (palm[0].x, palm[0].y) == (palm[-1].x, palm[-1].y)
    assert (np.mean([p.x for p in palm[:-1]]),
            np.mean([p.y for p in palm[:-1]])) == pytest.approx(pose[:2])
    left, right = by_ns['gripper_pads']
    assert left.type == Marker.TRIANGLE_LIST and len(left.points) == 6  # a box as two triangles
    left_centre = np.mean([(p.x, p.y) for p in left.points], axis=0)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    origin = gripper.sensor('left_fingertip').origin
    assert left_centre == pytest.approx(np.array(pose[:2]) + [c * origin[0] - s * origin[1],
                                                              s * origin[0] + c * origin[1]])
    assert (left.color.r, left.color.g, left.color.b) == pytest.approx(PAD_FORCE_RAMP[0][1])
    assert (right.color.r, right.color.g, right.color.b) == pytest.approx(PAD_FORCE_RAMP[-1][1])
    # The same pad pressed: its colour changes; a sensor missing from the forces is unloaded.
    pressed = _by_namespace(gripper_markers(scenario, pose, {'left_fingertip': 4.0},
                                            10.0).markers)['gripper_pads']
    assert (pressed[0].color.r, pressed[0].color.g,
            pressed[0].color.b) != pytest.approx(PAD_FORCE_RAMP[0][1])
    assert (pressed[1].color.r, pressed[1].color.g,
            pressed[1].color.b) == pytest.approx(PAD_FORCE_RAMP[0][1])


def test_active_node_markers_show_the_node_its_belief_and_the_expected_events():
    plan = known_plan()
    array = active_node_markers(plan, 0, [1, 2], ActionType.GUARDED, frame_id='world')
    assert array.markers[0].action == Marker.DELETEALL
    by_ns = _by_namespace(array.markers[1:])
    assert sorted(by_ns) == ['active_covariance', 'active_label', 'active_node',
                             'active_particles']
    assert all(len(group) == 1 and group[0].header.frame_id == 'world' for group in by_ns.values())
    sphere = by_ns['active_node'][0]
    assert (sphere.type, sphere.pose.position.x, sphere.pose.position.y) == (Marker.SPHERE, 0.0,
                                                                             -0.55)
    assert len(by_ns['active_particles'][0].points) == 2
    text = by_ns['active_label'][0].text
    assert text.splitlines() == ['node 0 -> 1|2 (guarded)',
                                 '1: expects {left_fingertip.tip (0.00, 1.00)}',
                                 '2: expects {right_fingertip.tip (0.00, 1.00)}']
    # Without a running primitive: the node and what was expected on arriving there.
    idle = _by_namespace(active_node_markers(plan, 1).markers)['active_label'][0].text
    assert idle == 'node 1\nexpected {left_fingertip.tip (0.00, 1.00)}'
    cleared = clear_markers('world').markers
    assert (len(cleared) == 1 and cleared[0].action == Marker.DELETEALL
            and cleared[0].header.frame_id == 'world')
