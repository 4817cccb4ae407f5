"""
Over DDS: the RViz markers of the planner, gripper_sim and the executor.

And the shipped RViz config.

Reuses the plan builder, node start-up and goal runner of ``test_nodes_sim_executor.py`` and the
quick planning request of ``test_planner_node.py``; waits are bounded polls of a condition, never
fixed sleeps.
"""

from __future__ import annotations

from typing import Any

import pytest
from rcerrt_ros.testing import ros_harness
from test_nodes_sim_executor import (_call, _GoalRunner, _latched, _Latest, _plan_message,
                                     _start_sim_and_executor, LEFT_TIP_ON_FLOOR, NEAR_FLOOR)
from test_planner_node import quick_request


@pytest.fixture
def ros_node(commander: Any) -> Any:
    """Return the commander as the test's node: its subscriptions run while it waits for a goal."""
    return commander


def _namespaces(array: Any) -> dict[str, list[Any]]:
    grouped: dict[str, list[Any]] = {}
    for marker in array.markers:
        grouped.setdefault(marker.ns, []).append(marker)
    return grouped


def _is_clear(array: Any) -> bool:
    from visualization_msgs.msg import Marker

    return len(array.markers) == 1 and array.markers[0].action == Marker.DELETEALL


def test_planner_markers_draw_the_plan_and_with_publish_tree_the_search_tree(start_node,
                                                                             ros_node) -> None:
    from rcerrt_msgs.srv import ComputePlan
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from visualization_msgs.msg import MarkerArray

    planner = start_node('planner', ros_args=['-p', 'publish_tree:=true'])
    client = ros_node.create_client(ComputePlan, '/rcerrt/make_plan')
    ros_harness.wait_for_service(ros_node, client, timeout=30, process=planner)
    arrays = _Latest(keep=lambda message: message)
    ros_node.create_subscription(MarkerArray, '/rcerrt/markers', arrays, _latched(depth=5))

    def plan_and_markers() -> tuple[Any, dict[str, list[Any]]]:
        seen = len(arrays.history)
        response = _call(ros_node, client, quick_request(), planner, attempts=2, timeout=60.0)
        assert response.error_code == ComputePlan.Response.NONE, response.error_msg
        array = ros_harness.spin_until(ros_node,
                                       lambda: arrays.history[seen:] and arrays.history[-1],
                                       timeout=15,
                                       process=planner, what='the plan markers')
        return response.plan, _namespaces(array)

    plan, by_ns = plan_and_markers()
    assert {'world', 'goal', 'plan_edges', 'plan_nodes', 'plan_particles', 'plan_covariance',
            'search_tree'} <= set(by_ns)
    assert all(m.header.frame_id == 'world' for group in by_ns.values() for m in group)
    assert len(by_ns['plan_nodes'][0].points) == len(plan.nodes) == len(by_ns['plan_particles'])
    tree_points = len(by_ns['search_tree'][0].points)
    assert tree_points % 2 == 0 and tree_points >= 2 * (len(plan.nodes) - 1)

    set_parameters = ros_node.create_client(SetParameters, '/planner/set_parameters')
    ros_harness.wait_for_service(ros_node, set_parameters, timeout=20, process=planner)
    off = Parameter(name='publish_tree',
                    value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=False))
    assert _call(ros_node, set_parameters, SetParameters.Request(parameters=[off]),
                 planner).results[0].successful
    _, by_ns = plan_and_markers()
    assert 'search_tree' not in by_ns and 'plan_nodes' in by_ns


def test_executor_draws_the_active_node_during_an_execution_and_clears_it_after(start_node,
                                                                                ros_node) -> None:
    from action_msgs.msg import GoalStatus
    from rcerrt_msgs.msg import PlanAction
    from visualization_msgs.msg import MarkerArray

    sim, executor = _start_sim_and_executor(start_node)
    arrays = _Latest(keep=lambda message: message)
    ros_node.create_subscription(MarkerArray, '/executor/markers', arrays, _latched(depth=20))
    runner = _GoalRunner(ros_node, (sim, executor))
    # Latched: the idle executor's DELETEALL reaches a late subscriber.
    ros_harness.spin_until(ros_node, lambda: arrays.history, timeout=20, process=executor,
                           what='the latched /executor/markers')
    assert all(_is_clear(a) for a in arrays.history)
    seen = len(arrays.history)

    right_tip = ('right_fingertip', 'tip', (0.0, 1.0))
    plan = _plan_message(PlanAction.GUARDED, (0.0, -0.3, 0.0), LEFT_TIP_ON_FLOOR, right_tip)
    outcome = runner.result(runner.send(plan))
    assert outcome.status == GoalStatus.STATUS_SUCCEEDED, outcome.result.error_msg
    ros_harness.spin_until(ros_node, lambda: len(arrays.history) >= seen + 2
                           and _is_clear(arrays.history[-1]), timeout=10, process=executor,
                           what='the active node drawn, then cleared')
    drawn = [a for a in arrays.history[seen:] if not _is_clear(a)]
    assert len(drawn) == 1  # node 0 until the goal node is reached, then nothing
    by_ns = _namespaces(drawn[0])
    assert {'active_node', 'active_particles', 'active_covariance', 'active_label'} <= set(by_ns)
    assert all(m.header.frame_id == 'world' for m in drawn[0].markers)
    sphere = by_ns['active_node'][0]
    assert (sphere.pose.position.x, sphere.pose.position.y) == pytest.approx(NEAR_FLOOR[:2])
    label = by_ns['active_label'][0].text
    assert label.startswith('node 0 -> 1|2 (guarded)'), label
    assert ('1: expects {left_fingertip.tip (0.00, 1.00)}' in label
            and '2: expects {right_fingertip.tip' in label)


def test_gripper_sim_draws_the_gripper_in_world_and_colours_a_pressed_pad(start_node,
                                                                          ros_node) -> None:
    from geometry_msgs.msg import Twist
    from visualization_msgs.msg import Marker, MarkerArray

    sim = start_node('gripper_sim',
                     ros_args=['-p', 'start_pose:=[' + ', '.join(map(str, NEAR_FLOOR)) + ']'])
    arrays = _Latest()
    ros_node.create_subscription(MarkerArray, '/gripper/markers', arrays, 10)
    publisher = ros_node.create_publisher(Twist, '/gripper/cmd_vel', 10)
    first = ros_harness.spin_until(ros_node, lambda: arrays.message, timeout=20, process=sim,
                                   what='/gripper/markers')
    by_ns = _namespaces(first)
    # palm, 2 fingers, 2 pads
    assert len(by_ns['gripper']) == 5 and len(by_ns['gripper_pads']) == 2
    assert all(m.header.frame_id == 'world' and m.action == Marker.ADD for m in first.markers)
    unloaded = [(m.color.r, m.color.g, m.color.b) for m in by_ns['gripper_pads']]
    # Free in the air: both pads neutral (up to the default physics' sensor noise, 0.05 N of 10 N).
    assert unloaded[0] == pytest.approx(unloaded[1], abs=0.03)
    palm = by_ns['gripper'][0].points[:-1]
    assert sum(p.y for p in palm) / len(palm) == pytest.approx(NEAR_FLOOR[1], abs=1e-6)

    ros_harness.spin_until(ros_node, lambda: publisher.get_subscription_count() > 0, timeout=20,
                           process=sim,
                           what='gripper_sim subscribed to /gripper/cmd_vel')
    down = Twist()
    down.linear.y = -0.1  # the left pad is 5 cm above the floor

    def left_pad_pressed() -> bool:
        publisher.publish(down)
        left = _namespaces(arrays.message)['gripper_pads'][0]
        return (left.color.r, left.color.g, left.color.b) != pytest.approx(unloaded[0], abs=0.05)

    ros_harness.spin_until(ros_node, left_pad_pressed, timeout=20, process=sim,
                           what='the left pad coloured')
    publisher.publish(Twist())
    pressed = _namespaces(arrays.message)
    # it moved down
    assert sum(p.y for p in pressed['gripper'][0].points[:-1]) / 4 < NEAR_FLOOR[1] - 0.04


# ------------------------------------------------------------------------------------- RViz config

def _rviz_marker_displays() -> tuple[dict, dict[str, dict]]:
    """Return the installed config/rcerrt.rviz and its MarkerArray displays' topics by name."""
    import yaml

    config = yaml.safe_load(ros_harness.package_share('config/rcerrt.rviz').read_text())
    displays = config['Visualization Manager']['Displays']
    topics = {d['Topic']['Value']: d['Topic'] for d in displays
              if d['Class'] == 'rviz_default_plugins/MarkerArray'}
    return config, topics


def test_rviz_config_is_an_rviz2_config_in_world_with_a_grid_and_the_three_marker_topics() -> None:
    config, topics = _rviz_marker_displays()
    assert {'Panels', 'Visualization Manager', 'Window Geometry'} <= set(config)
    manager = config['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == 'world'
    classes = [d['Class'] for d in manager['Displays']]
    assert 'rviz_default_plugins/Grid' in classes
    assert classes.count('rviz_default_plugins/MarkerArray') == len(topics) == 3
    durability = {topic: properties['Durability Policy'] for topic, properties in topics.items()}
    assert durability == {'/rcerrt/markers': 'Transient Local',
                          '/executor/markers': 'Transient Local',
                          '/gripper/markers': 'Volatile'}
    assert all(p['Reliability Policy'] == 'Reliable' and p['History Policy'] == 'Keep Last'
               for p in topics.values())
    # The launch file's rviz argument opens this file.
    launch = ros_harness.package_share('launch/sim.launch.py').read_text()
    assert ("'rviz2'" in launch and "'rcerrt.rviz'" in launch
            and "DeclareLaunchArgument('rviz'" in launch)


def test_rviz_config_topics_are_exactly_the_marker_topics_the_three_nodes_publish(
        start_node, ros_node) -> None:
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    _, topics = _rviz_marker_displays()
    processes = [start_node('planner'), start_node('gripper_sim'), start_node('executor')]

    def published() -> dict[str, list] | None:
        for process in processes:
            process.check_running()
        graph = {name: ros_node.get_publishers_info_by_topic(name)
                 for name, types in ros_node.get_topic_names_and_types()
                 if 'visualization_msgs/msg/MarkerArray' in types}
        return graph if set(topics) <= set(graph) else None

    graph = ros_harness.spin_until(ros_node, published, timeout=30, process=processes[0],
                                   what='the MarkerArray publishers of the three nodes')
    assert set(graph) == set(topics)
    wanted = {'Transient Local': DurabilityPolicy.TRANSIENT_LOCAL,
              'Volatile': DurabilityPolicy.VOLATILE}
    for topic, infos in graph.items():
        assert len(infos) == 1, (topic, [i.node_name for i in infos])
        qos = infos[0].qos_profile
        assert qos.durability == wanted[topics[topic]['Durability Policy']], topic
        assert qos.reliability == ReliabilityPolicy.RELIABLE, topic
