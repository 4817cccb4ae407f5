"""
The planner node over DDS: planning, bad requests, two clients at once, cancel, execute.

One planner process serves the whole module (started once, reaped at the end of the module);
each bullet of bad input has its own test, through the service (and the action for a sample).
Every client is warmed up with a request that is safe to repeat (see ``ros_harness``).
"""

from __future__ import annotations

import math
from pathlib import Path
import re
import time

import pytest
from rcerrt_msgs.action import ComputePlan as ComputePlanAction, ExecutePlan
from rcerrt_msgs.msg import Belief, Configuration2D, GoalRegion, ReactivePlan
from rcerrt_msgs.srv import ComputePlan
from rcerrt_ros.commander import RcerrtCommander
from rcerrt_ros.testing import ros_harness
from rcerrt_ros.testing.ros_harness import call_service, spin_until, wait_for_service
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, SetParameters
import rclpy
from rclpy.action import ActionServer, GoalResponse
from rclpy.context import Context
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

Response = ComputePlan.Response
MAX_PARTICLES = 500       # the planner's max_particles in this module
EXECUTE_TIMEOUT = 1.0     # [s] its execute_timeout
COLLIDING = Configuration2D(x=1.4, y=-1.0, theta=0.0)   # the palm overlaps the east wall


def quick_request(**options) -> ComputePlan.Request:
    """Return a request that plans fast: almost no orientation uncertainty."""
    request = ComputePlan.Request()
    request.start = Belief(mean=Configuration2D(x=0.0, y=-0.55, theta=0.0),
                           std=Configuration2D(x=0.01, y=0.01, theta=0.01), particle_count=20)
    request.options.time_budget = 30.0
    for key, value in options.items():
        setattr(request.options, key, value)
    return request


def long_goal(time_budget: float = 60.0) -> ComputePlanAction.Goal:
    """Return a goal that keeps planning until its budget ends: CERRT at the default delta 0.7."""
    goal = ComputePlanAction.Goal()
    goal.options.time_budget = time_budget
    goal.options.planner = 'cerrt'
    return goal


def long_request(time_budget: float) -> ComputePlan.Request:
    """Return the service request of :func:`long_goal`."""
    request = ComputePlan.Request()
    request.options = long_goal(time_budget).options
    return request


def invalid_request() -> ComputePlan.Request:
    """Answered at once, safe to repeat: the warm-up."""
    return quick_request(planner='warm-up')


@pytest.fixture(scope='module')
def planner(tmp_path_factory):
    process = ros_harness.NodeProcess.for_executable(
        'planner', log_dir=tmp_path_factory.mktemp('planner'),
        ros_args=['-p', f'max_particles:={MAX_PARTICLES}', '-p',
                  f'execute_timeout:={EXECUTE_TIMEOUT}'])
    with process:
        yield process


@pytest.fixture(autouse=True)
def _show_planner_output_on_failure(request, planner):
    request.node._rcerrt_processes = [planner]


@pytest.fixture(scope='module')
def node():
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    test_node = RcerrtCommander('planner_node_test', context=context)
    try:
        yield test_node
    finally:
        test_node.destroy_node()
        rclpy.try_shutdown(context=context)


def make_service_client(node, planner):
    client = node.create_client(ComputePlan, '/rcerrt/make_plan')
    wait_for_service(node, client, timeout=30.0, process=planner, warm_up=invalid_request())
    return client


def make_action_client(node, planner):
    """
    Return the module's node is a RcerrtCommander.

    It sends the ComputePlan goals (see docs/commander.md).
    """
    node.check = planner.check_running
    node.wait_until_ready(30.0, executor=False)
    return node


@pytest.fixture(scope='module')
def service(node, planner):
    return make_service_client(node, planner)


@pytest.fixture(scope='module')
def action(node, planner):
    return make_action_client(node, planner)


def ask(node, service, planner, request, timeout: float = 60.0):
    return call_service(node, service, request, timeout=timeout, process=planner)


def send_goal(node, action, planner, goal, feedback=None):
    """Send a ComputePlan goal through the commander ``action`` and return its accepted task."""
    task = action.compute_plan(scenario=goal.scenario, start=goal.start, goal=goal.goal,
                               options=goal.options,
                               execute=goal.execute, feedback_callback=feedback)
    assert task.accepted
    return task


def goal_result(node, task, planner, timeout: float = 60.0):
    """Wait for a goal's end; the task then holds its ``status`` and ``result`` message."""
    node.wait_for_task(task, timeout)
    assert task.result is not None, f'no result message (status {task.status})'
    return task


def assert_rejected(node, service, planner, request, code: int, field: str,
                    reason: str = '') -> None:
    response = ask(node, service, planner, request)
    assert response.error_code == code, (field, response.error_code, response.error_msg)
    assert response.error_msg.startswith(f'{field}: '), response.error_msg
    assert reason in response.error_msg
    assert not response.plan.nodes


def changed(**fields) -> ComputePlan.Request:
    """Return the quick request with dotted fields set, e.g. ``{'start.std.theta': 0.0}``."""
    request = quick_request()
    for dotted, value in fields.items():
        *path, name = dotted.split('.')
        target = request
        for part in path:
            target = getattr(target, part)
        setattr(target, name, value)
    return request


def goal_region(lower, upper) -> GoalRegion:
    return GoalRegion(min=Configuration2D(x=lower[0], y=lower[1], theta=lower[2]),
                      max=Configuration2D(x=upper[0], y=upper[1], theta=upper[2]))


# ---------------------------------------------------------------------------------------- planning

def test_plans_and_publishes_the_plan_latched(node, service, planner):
    good = ask(node, service, planner, quick_request())
    assert good.error_code == Response.NONE, good.error_msg
    assert good.plan.nodes and any(n.is_goal for n in good.plan.nodes)
    assert good.planning_time > 0.0 and good.statistics.iterations >= 1
    qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
    latched = ros_harness.wait_for_message(node, ReactivePlan, '/rcerrt/plan', timeout=15.0,
                                           process=planner, qos=qos)
    assert len(latched.nodes) == len(good.plan.nodes)


def test_an_iteration_budget_ends_planning_after_that_many_iterations(node, service, planner):
    request = long_request(time_budget=60.0)
    request.options.max_iterations = 40
    stopped = ask(node, service, planner, request)
    assert stopped.error_code == Response.TIMEOUT, stopped.error_msg
    assert stopped.statistics.iterations == 40
    assert stopped.error_msg == 'no plan within 60 s or 40 iterations (40 iterations)'


def test_a_seeded_request_within_an_iteration_budget_gives_the_same_plan(node, service, planner):
    first, second = (ask(node, service, planner, quick_request(seed=7, max_iterations=3000))
                     for _ in range(2))
    assert first.error_code == second.error_code == Response.NONE, first.error_msg
    assert first.statistics.iterations == second.statistics.iterations <= 3000
    assert ([(n.id, n.parent, n.mean.x, n.mean.y, n.mean.theta) for n in first.plan.nodes]
            == [(n.id, n.parent, n.mean.x, n.mean.y, n.mean.theta) for n in second.plan.nodes])


# --------------------------------------------------------------------------------------- bad input

@pytest.mark.parametrize('field, value', [
    ('start.mean.x', math.nan), ('start.std.theta', math.inf), ('goal.max.y', -math.inf),
    ('goal.fraction', math.nan), ('options.time_budget', math.inf), ('options.gamma', math.nan),
])
def test_nan_or_infinite_numbers_are_invalid_requests(node, service, planner, field, value):
    assert_rejected(node, service, planner, changed(**{field: value}), Response.INVALID_REQUEST,
                    field, 'finite')


def test_nan_in_a_covariance_or_a_particle_is_named_by_index(node, service, planner):
    covariance = changed()
    covariance.start.covariance[5] = math.nan
    assert_rejected(node, service, planner, covariance, Response.INVALID_REQUEST,
                    'start.covariance[5]', 'finite')
    particles = changed()
    particles.start.particles = [Configuration2D(x=0.0, y=-0.55, theta=0.0),
                                 Configuration2D(x=0.0, y=-0.55, theta=math.inf)]
    assert_rejected(node, service, planner, particles, Response.INVALID_REQUEST,
                    'start.particles[1].theta', 'finite')


@pytest.mark.parametrize('field, value',
                         [('start.std.theta', -0.1), ('start.std.theta', 0.0),
                          ('start.std.x', 0.0)])
def test_negative_or_zero_std_is_an_invalid_request(node, service, planner, field, value):
    assert_rejected(node, service, planner, changed(**{field: value}), Response.INVALID_REQUEST,
                    field,
                    f'must be > 0, got {value}')


@pytest.mark.parametrize('field, value, reason', [
    ('start.particle_count', 0, 'at least 1'),
    ('start.particle_count', MAX_PARTICLES + 1, f'at most {MAX_PARTICLES}'),
    ('options.particle_count', 4_000_000_000, f'at most {MAX_PARTICLES}'),
])
def test_zero_or_absurd_particle_counts_are_invalid_requests(node, service, planner, field, value,
                                                             reason):
    assert_rejected(node, service, planner, changed(**{field: value}), Response.INVALID_REQUEST,
                    field, reason)


def test_too_many_explicit_particles_are_an_invalid_request(node, service, planner):
    request = changed()
    request.start.particles = [Configuration2D(x=0.0, y=-0.55, theta=0.0)] * (MAX_PARTICLES + 1)
    assert_rejected(node, service, planner, request, Response.INVALID_REQUEST, 'start.particles',
                    f'at most {MAX_PARTICLES}')


@pytest.mark.parametrize('start, field, reason', [
    ('mean in collision', 'start', 'collision'),
    ('mean outside', 'start.mean.x', 'outside the world'),
    ('particle in collision', 'start.particles[1]', 'in collision'),
    ('particle outside', 'start.particles[0]', 'outside the world'),
])
def test_a_start_in_collision_or_outside_the_world_is_an_invalid_start(node, service, planner,
                                                                       start, field, reason):
    request = changed()
    free = Configuration2D(x=0.0, y=-0.55, theta=0.0)
    if start == 'mean in collision':
        request.start.mean = COLLIDING
    elif start == 'mean outside':
        request.start.mean = Configuration2D(x=5.0, y=-0.55, theta=0.0)
    elif start == 'particle in collision':
        request.start.particles = [free, COLLIDING]
    else:
        request.start.particles = [Configuration2D(x=0.0, y=1.0, theta=0.0), free]
    assert_rejected(node, service, planner, request, Response.INVALID_START, field, reason)


@pytest.mark.parametrize('lower, upper, field, reason', [
    ((0.07, -1.7, -0.1), (-0.06, -1.5, 0.1), 'goal.max.x', 'the region is empty'),
    ((-0.06, -1.7, 0.1), (0.07, -1.5, 0.1), 'goal.max.theta', 'zero volume'),
    ((2.0, -1.7, -0.1), (2.5, -1.5, 0.1), 'goal.min.x', 'outside the world'),
    # the palm inside the object
    ((-0.05, -2.35, -0.1), (0.05, -2.30, 0.1), 'goal', 'in collision'),
])
def test_an_empty_or_unreachable_goal_is_an_invalid_goal(node, service, planner, lower, upper,
                                                         field, reason):
    request = changed()
    request.goal = goal_region(lower, upper)
    assert_rejected(node, service, planner, request, Response.INVALID_GOAL, field, reason)


@pytest.mark.parametrize('field, value, code, reason', [
    ('options.planner', 'rrt', Response.UNKNOWN_PLANNER,
     "unknown planner 'rrt' (known: cerrt, rcerrt)"),
    ('scenario', 'no_such_scenario', Response.UNKNOWN_SCENARIO, '(known: corner, grasp, slot)'),
    ('scenario', '/etc/hostname', Response.UNKNOWN_SCENARIO, 'unknown scenario'),
])
def test_an_unknown_planner_or_scenario_is_named(node, service, planner, field, value, code,
                                                 reason):
    assert_rejected(node, service, planner, changed(**{field: value}), code, field, reason)


@pytest.mark.parametrize('value', [-1.0, -1e-9, 600.5, 1e9])
def test_a_negative_or_huge_time_budget_is_an_invalid_request(node, service, planner, value):
    assert_rejected(node, service, planner, changed(**{'options.time_budget': value}),
                    Response.INVALID_REQUEST,
                    'options.time_budget', 'must be in (0, 600.0] s')


def test_the_action_refuses_bad_goals_with_the_same_codes(node, action, planner):
    for field, value, code in (('start.std.y', -1.0, Response.INVALID_REQUEST),
                               ('options.planner', 'rrt', Response.UNKNOWN_PLANNER)):
        goal = ComputePlanAction.Goal()
        request = changed(**{field: value})
        goal.start, goal.options = request.start, request.options
        response = goal_result(node, send_goal(node, action, planner, goal), planner)
        assert response.status == 6, field  # action_msgs/GoalStatus.STATUS_ABORTED
        assert response.result.error_code == code and response.result.error_msg.startswith(
            f'{field}: ')


def test_the_node_still_plans_after_bad_requests(node, service, planner):
    response = ask(node, service, planner, quick_request())
    assert response.error_code == Response.NONE, response.error_msg
    assert planner.is_running()


def test_parameters_are_checked_when_set(node, planner):
    client = node.create_client(SetParameters, '/planner/set_parameters')
    wait_for_service(node, client, timeout=30.0, process=planner)

    def set_parameter(name: str, value: ParameterValue):
        request = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
        return call_service(node, client, request, timeout=10.0, process=planner,
                            attempts=4).results[0]

    refused = set_parameter('scenario',
                            ParameterValue(type=ParameterType.PARAMETER_STRING,
                                           string_value='nowhere'))
    assert not refused.successful and 'nowhere' in refused.reason
    refused = set_parameter('particle_count', ParameterValue(type=ParameterType.PARAMETER_INTEGER,
                                                             integer_value=MAX_PARTICLES + 1))
    assert not refused.successful and 'particle_count' in refused.reason
    accepted = set_parameter('time_budget',
                             ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                            double_value=60.0))
    assert accepted.successful, accepted.reason
    # Within the descriptor's range but above max_time_budget (600 s): refused, naming both.
    refused = set_parameter('time_budget',
                            ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                           double_value=700.0))
    assert (not refused.successful and 'time_budget' in refused.reason
            and 'max_time_budget' in refused.reason)


def test_both_time_budget_parameters_have_one_range(node, planner):
    client = node.create_client(DescribeParameters, '/planner/describe_parameters')
    wait_for_service(node, client, timeout=30.0, process=planner)
    request = DescribeParameters.Request(names=['time_budget', 'max_time_budget'])
    default, maximum = call_service(node, client, request, timeout=10.0, process=planner,
                                    attempts=4).descriptors
    ranges = [(d.floating_point_range[0].from_value, d.floating_point_range[0].to_value)
              for d in (default, maximum)]
    assert ranges[0] == ranges[1] and ranges[0][1] >= 600.0, ranges


@pytest.mark.parametrize('parameter, reason', [
    ('scenario:=/nowhere/missing.yaml',
     "scenario: unknown scenario '/nowhere/missing.yaml' (known: corner, grasp, slot)"),
    ('planner:=rrt', "planner: unknown planner 'rrt'"),
])
def test_a_bad_parameter_at_start_up_ends_the_node_with_the_reason(start_node, parameter, reason):
    bad = start_node('planner', ros_args=['-p', parameter], name='bad_planner')
    bad.wait_for_output('cannot start', timeout=30.0)
    deadline = time.monotonic() + 30.0
    # it exits on its own right after the message
    while bad.is_running() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert bad.stop() == 1 and bad.stopped_by == 'exited'
    assert reason in bad.output()


# ------------------------------------------------------------------------------------- two clients

def _planning_started(planner, before: int) -> bool:
    return len(re.findall(r'planning with', planner.output())) > before


def test_two_service_clients_at_once_one_plans_the_other_is_refused_busy(node, service, planner):
    second = make_service_client(node, planner)
    before = len(re.findall(r'planning with', planner.output()))
    first = service.call_async(long_request(time_budget=5.0))
    spin_until(node, lambda: _planning_started(planner, before), timeout=15.0, process=planner,
               what='the first request planning')
    refused = ask(node, second, planner, quick_request(), timeout=10.0)
    assert refused.error_code == Response.BUSY and 'retry' in refused.error_msg
    spin_until(node, first.done, timeout=30.0, process=planner, what='the first response')
    assert first.result().error_code == Response.TIMEOUT, first.result().error_msg
    assert ask(node, second, planner, quick_request()).error_code == Response.NONE


def test_an_action_goal_and_a_service_request_at_once(node, service, action, planner):
    feedback = []
    running = send_goal(node, action, planner, long_goal(time_budget=4.0), feedback.append)
    spin_until(node, lambda: feedback, timeout=20.0, process=planner,
               what='feedback of the running goal')
    refused = ask(node, service, planner, quick_request(), timeout=10.0)
    assert refused.error_code == Response.BUSY
    second_goal = goal_result(node, send_goal(node, action, planner, ComputePlanAction.Goal()),
                              planner, timeout=10.0)
    assert second_goal.status == 6 and second_goal.result.error_code == Response.BUSY  # aborted
    first = goal_result(node, running, planner, timeout=30.0)
    assert first.result.error_code == Response.TIMEOUT, first.result.error_msg
    assert ask(node, service, planner, quick_request()).error_code == Response.NONE


# ------------------------------------------------------------------------------------------ cancel

def test_canceling_a_goal_stops_planning_promptly_and_the_next_request_is_served(node, service,
                                                                                 action, planner,
                                                                                 record_property):
    feedback = []
    handle = send_goal(node, action, planner, long_goal(time_budget=120.0), feedback.append)
    spin_until(node, lambda: len(feedback) >= 2, timeout=30.0, process=planner,
               what='feedback while planning')
    asked = time.monotonic()
    action.cancel_task(handle)
    result = goal_result(node, handle, planner, timeout=20.0)
    latency = time.monotonic() - asked
    record_property('cancel_to_result_s', round(latency, 3))
    assert result.status == 5, result.result.error_msg   # action_msgs/GoalStatus.STATUS_CANCELED
    assert result.result.error_code == Response.CANCELED and result.result.error_msg
    assert handle.cancel_response is not None and len(handle.cancel_response.goals_canceling) == 1
    assert latency < 10.0  # a loose sanity bound; the measured figures are in the README
    assert ask(node, service, planner, quick_request()).error_code == Response.NONE


def _racing_processes(planner) -> list[int]:
    """
    Racing planner instances of the planner node: children of its multiprocessing fork server.

    The fork server (``multiprocessing.forkserver``) stays up once started; the instances are
    forked from it and share its command line.
    """
    servers, parents = set(), {}
    for pid in planner.group_members():
        try:
            command = Path(f'/proc/{pid}/cmdline').read_bytes()
            status = Path(f'/proc/{pid}/status').read_text()
        except OSError:
            continue
        if b'forkserver' in command:
            servers.add(pid)
            parents[pid] = int(next(line.split()[1] for line in status.splitlines()
                                    if line.startswith('PPid:')))
    return [pid for pid, parent in parents.items() if parent in servers]


def test_racing_workers_plan_report_progress_and_stop_on_cancel(node, service, action, planner):
    client = node.create_client(SetParameters, '/planner/set_parameters')
    wait_for_service(node, client, timeout=30.0, process=planner)

    def set_workers(count: int) -> None:
        value = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=count)
        request = SetParameters.Request(parameters=[Parameter(name='workers', value=value)])
        result = call_service(node, client, request, timeout=10.0, process=planner,
                              attempts=4).results[0]
        assert result.successful, result.reason

    refused = SetParameters.Request(parameters=[Parameter(name='workers', value=ParameterValue(
        type=ParameterType.PARAMETER_INTEGER, integer_value=17))])
    assert not call_service(node, client, refused, timeout=10.0, process=planner,
                            attempts=4).results[0].successful
    set_workers(2)
    try:
        good = ask(node, service, planner, quick_request())
        assert good.error_code == Response.NONE, good.error_msg
        assert any(n.is_goal for n in good.plan.nodes)
        assert '2 racing instances' in planner.output()
        feedback = []
        handle = send_goal(node, action, planner, long_goal(time_budget=120.0), feedback.append)
        spin_until(node, lambda: feedback and _racing_processes(planner), timeout=30.0,
                   process=planner,
                   what='feedback from the racing instances')
        action.cancel_task(handle)
        result = goal_result(node, handle, planner, timeout=30.0)
        assert handle.cancel_response is not None, 'no cancel response'
        assert result.result.error_code == Response.CANCELED, result.result.error_msg
        spin_until(node, lambda: not _racing_processes(planner), timeout=15.0, process=planner,
                   what='the racing instances to exit')
    finally:
        set_workers(1)


# ----------------------------------------------------------------------------------------- execute

def test_execute_without_an_executor_reports_execution_failed_with_the_plan(node, service,
                                                                            planner):
    request = quick_request()
    request.execute = True
    response = ask(node, service, planner, request)
    assert response.error_code == Response.EXECUTION_FAILED
    assert 'not available' in response.error_msg and '/executor/execute_plan' in response.error_msg
    assert response.plan.nodes  # the plan was found: the caller can still execute it


class _SlowExecutor:
    """
    A stand-in ExecutePlan server that answers its first goal after the planner stopped waiting.

    To the planner that is a lost response: it must not report a failure, nor run the goal twice.
    """

    def __init__(self, node, delay: float) -> None:
        self.goals: list[bytes] = []
        self.executed: list[bytes] = []
        self._delay = delay
        self.server = ActionServer(node, ExecutePlan, '/executor/execute_plan',
                                   execute_callback=self._execute,
                                   goal_callback=self._on_goal)

    def _on_goal(self, goal) -> GoalResponse:
        self.goals.append(goal)
        if len(self.goals) == 1:
            started = time.monotonic()
            # blocks this test's executor on purpose
            while time.monotonic() - started < self._delay:
                time.sleep(0.01)
        return GoalResponse.ACCEPT

    def _execute(self, goal_handle) -> ExecutePlan.Result:
        self.executed.append(bytes(goal_handle.goal_id.uuid))
        goal_handle.succeed()
        return ExecutePlan.Result(success=True)


def test_execute_confirms_a_goal_whose_response_is_late_without_sending_it_twice(node, service,
                                                                                 planner):
    fake = _SlowExecutor(node, delay=EXECUTE_TIMEOUT * 1.3)
    try:
        request = quick_request()
        request.execute = True
        future = service.call_async(request)
        spin_until(node, future.done, timeout=60.0, process=planner, what='the planning response')
        response = future.result()
        assert response.error_code == Response.NONE, response.error_msg
        spin_until(node, lambda: fake.executed, timeout=10.0, process=planner,
                   what='the execution')
        # the resent goal was recognised, not re-run
        assert len(fake.executed) == 1 and len(fake.goals) == 1
        planner.wait_for_output(
            r'plan sent to the executor: accepted \(seen on the status topic[^)]*\) after [23] '
            r'goal', timeout=10.0)
    finally:
        fake.server.destroy()


class _FakeExecutor:
    """
    A stand-in ExecutePlan server.

    Sends one feedback, then ends as told once released (or canceled).

    It spins its own node on a thread of its own (in the test node's context), so that its execute
    callback can block until :meth:`release` while the test spins the test node.

    Args:
        node: The test node (its context is used).
        outcome: The result it ends with (unless the goal was canceled).
    """

    def __init__(self, node, outcome: ExecutePlan.Result) -> None:
        import threading

        from rclpy.callback_groups import ReentrantCallbackGroup
        from rclpy.executors import MultiThreadedExecutor

        self.outcome = outcome
        self.released = threading.Event()
        self.node = rclpy.create_node('fake_executor', context=node.context)
        self.server = ActionServer(self.node, ExecutePlan, '/executor/execute_plan',
                                   execute_callback=self._execute, cancel_callback=self._on_cancel,
                                   callback_group=ReentrantCallbackGroup())
        self.executor = MultiThreadedExecutor(num_threads=3, context=node.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def release(self) -> None:
        self.released.set()

    def close(self) -> None:
        self.released.set()
        self.executor.shutdown(timeout_sec=5.0)
        self.thread.join(timeout=10.0)
        self.server.destroy()
        self.node.destroy_node()

    def _on_cancel(self, _goal_handle):
        from rclpy.action import CancelResponse

        self.released.set()
        return CancelResponse.ACCEPT

    def _execute(self, goal_handle) -> ExecutePlan.Result:
        goal_handle.publish_feedback(ExecutePlan.Feedback(current_node=3,
                                                          status='guarded towards node 3'))
        self.released.wait(timeout=60.0)
        if goal_handle.is_cancel_requested:
            goal_handle.canceled()
            return ExecutePlan.Result(error_code=ExecutePlan.Result.CANCELED,
                                      error_msg='canceled by the client')
        if self.outcome.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return self.outcome


def _executing(feedback: list) -> bool:
    return any(f.phase == 'executing' for f in feedback)


def _executing_goal(node, action, planner) -> tuple:
    """
    Return a quick ComputePlan goal with ``execute`` set, once its feedback says it executes.

    Its task and the feedback received.
    """
    goal = ComputePlanAction.Goal()
    request = quick_request()
    goal.start, goal.options, goal.execute = request.start, request.options, True
    feedback = []
    task = send_goal(node, action, planner, goal, feedback=feedback.append)
    spin_until(node, lambda: _executing(feedback), timeout=60.0, process=planner,
               what='execution feedback')
    return task, feedback


@pytest.mark.parametrize('outcome', [
    ExecutePlan.Result(success=True, visited_nodes=[0, 3],
                       branches_taken=['node 0 -> 3 on left_fingertip.tip']),
    ExecutePlan.Result(error_code=ExecutePlan.Result.NO_MATCHING_BRANCH,
                       error_msg='sensed {no contact}',
                       visited_nodes=[0]),
], ids=['succeeded', 'failed'])
def test_an_executing_goal_ends_with_the_execution_and_carries_its_result(node, action, planner,
                                                                          outcome):
    fake = _FakeExecutor(node, outcome)
    try:
        task, feedback = _executing_goal(node, action, planner)
        executing = next(f for f in feedback if f.phase == 'executing')
        assert (executing.current_node, executing.status) == (3, 'guarded towards node 3')
        assert executing.iterations > 0 and executing.elapsed > 0.0
        # a measured interval: the goal must still wait for the execution
        end = time.monotonic() + 1.0
        spin_until(node, lambda: action.is_task_complete(task) or time.monotonic() >= end,
                   timeout=10.0,
                   process=planner)
        assert not action.is_task_complete(task)
        fake.release()
        response = goal_result(node, task, planner, timeout=30.0)
        execution = response.result.execution
        assert (execution.success, execution.error_code, list(execution.visited_nodes)) == (
            outcome.success, outcome.error_code, list(outcome.visited_nodes))
        assert response.result.plan.nodes
        if outcome.success:
            # STATUS_SUCCEEDED
            assert response.status == 4 and response.result.error_code == Response.NONE
            assert list(execution.branches_taken) == list(outcome.branches_taken)
        else:
            # ABORTED
            assert response.status == 6 and response.result.error_code == Response.EXECUTION_FAILED
            assert 'NO_MATCHING_BRANCH: sensed {no contact}' in response.result.error_msg
    finally:
        fake.close()


def test_canceling_an_executing_goal_cancels_the_execution(node, action, planner):
    fake = _FakeExecutor(node, ExecutePlan.Result(success=True))
    try:
        task, feedback = _executing_goal(node, action, planner)
        assert action.cancel_task(task)
        response = goal_result(node, task, planner, timeout=30.0)
        assert fake.released.is_set()  # the executor was asked to cancel
        # STATUS_CANCELED
        assert response.status == 5 and response.result.error_code == Response.CANCELED
        assert response.result.execution.error_code == ExecutePlan.Result.CANCELED
    finally:
        fake.close()
