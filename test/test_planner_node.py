"""The planner node over DDS: planning, bad requests, busy refusal, latched plan, the action."""

import math

import pytest
from rclpy.action import ActionClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from rcerrt_msgs.action import ComputePlan as ComputePlanAction
from rcerrt_msgs.msg import Belief, Configuration2D, ReactivePlan
from rcerrt_msgs.srv import ComputePlan

from ros_harness import call_service, spin_until, wait_for_action_server, wait_for_service

Response = ComputePlan.Response


def quick_request(**options) -> ComputePlan.Request:
    """A request that plans fast: almost no orientation uncertainty."""
    request = ComputePlan.Request()
    request.start = Belief(mean=Configuration2D(x=0.0, y=-0.55, theta=0.0),
                           std=Configuration2D(x=0.01, y=0.01, theta=0.01), particle_count=20)
    request.options.time_budget = 30.0
    for key, value in options.items():
        setattr(request.options, key, value)
    return request


@pytest.fixture()
def planner(start_node):
    return start_node('planner')


def test_plans_publishes_latched_and_rejects_bad_requests(planner, ros_node):
    client = ros_node.create_client(ComputePlan, '/rcerrt/compute_plan')
    wait_for_service(ros_node, client, timeout=30.0, process=planner)

    good = call_service(ros_node, client, quick_request(), timeout=60.0)
    assert good.error_code == Response.NONE, good.error_msg
    assert good.plan.nodes and any(n.is_goal for n in good.plan.nodes)
    assert good.planning_time > 0.0 and good.statistics.iterations >= 1

    latched = []
    qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    ros_node.create_subscription(ReactivePlan, '/rcerrt/plan', latched.append, qos)
    spin_until(ros_node, lambda: latched, timeout=15.0)
    assert len(latched[0].nodes) == len(good.plan.nodes)

    cases = []
    nan = quick_request()
    nan.start.mean.x = math.nan
    cases.append((nan, Response.INVALID_REQUEST, 'start.mean.x'))
    negative = quick_request()
    negative.start.std.theta = -0.1
    cases.append((negative, Response.INVALID_REQUEST, 'start.std.theta'))
    zero = quick_request()
    zero.start.particle_count = 0
    cases.append((zero, Response.INVALID_REQUEST, 'start.particle_count'))
    cases.append((quick_request(planner='rrt'), Response.UNKNOWN_PLANNER, 'options.planner'))
    collision = quick_request()
    collision.start.mean = Configuration2D(x=1.4, y=-1.0, theta=0.0)
    cases.append((collision, Response.INVALID_START, 'start'))
    unknown = quick_request()
    unknown.scenario = 'no_such_scenario'
    cases.append((unknown, Response.UNKNOWN_SCENARIO, 'scenario'))
    huge = quick_request(time_budget=1e9)
    cases.append((huge, Response.INVALID_REQUEST, 'options.time_budget'))
    goal = quick_request()
    goal.goal.min = Configuration2D(x=0.5, y=-1.0, theta=0.0)
    goal.goal.max = Configuration2D(x=0.4, y=-0.9, theta=0.1)
    cases.append((goal, Response.INVALID_GOAL, 'goal.max.x'))
    for request, code, field in cases:
        response = call_service(ros_node, client, request, timeout=30.0)
        assert response.error_code == code, (field, response.error_msg)
        assert field in response.error_msg
        assert not response.plan.nodes

    again = call_service(ros_node, client, quick_request(), timeout=60.0)
    assert again.error_code == Response.NONE, again.error_msg


def test_action_gives_feedback_and_can_be_canceled(planner, ros_node):
    client = ActionClient(ros_node, ComputePlanAction, '/rcerrt/compute_plan')
    wait_for_action_server(ros_node, client, timeout=30.0, process=planner)
    goal = ComputePlanAction.Goal()
    goal.options.time_budget = 60.0
    goal.options.planner = 'cerrt'  # CERRT at the default delta 0.7 keeps searching: cancel it
    feedback = []
    future = client.send_goal_async(goal, feedback_callback=lambda msg: feedback.append(msg.feedback))
    spin_until(ros_node, future.done, timeout=15.0)
    handle = future.result()
    assert handle.accepted
    spin_until(ros_node, lambda: feedback, timeout=30.0)
    assert feedback[-1].elapsed > 0.0
    cancel = handle.cancel_goal_async()
    spin_until(ros_node, cancel.done, timeout=10.0)
    result_future = handle.get_result_async()
    spin_until(ros_node, result_future.done, timeout=10.0)
    result = result_future.result().result
    assert result.error_code == Response.CANCELED
