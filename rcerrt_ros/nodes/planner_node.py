"""The planner node: plans on request (service and action) and publishes the latest plan."""

from __future__ import annotations

import threading
import time

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.action import ActionClient, ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from visualization_msgs.msg import MarkerArray

from rcerrt_msgs.action import ComputePlan as ComputePlanAction, ExecutePlan
from rcerrt_msgs.msg import ReactivePlan
from rcerrt_msgs.srv import ComputePlan

from rcerrt_ros.nodes import WORLD_FRAME, spin_node
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.nodes.conversions import plan_to_message, request_to_problem, statistics_to_message
from rcerrt_ros.nodes.markers import marker_array
from rcerrt_ros.planning.plan import planner_data
from rcerrt_ros.planning.planner import make_planner
from rcerrt_ros.planning.problem import PlannerStatus, Problem, Termination
from rcerrt_ros.planning.scenario import Scenario

#: A latched topic: late subscribers get the last plan.
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST)

_STATUS_CODES = {
    PlannerStatus.EXACT_SOLUTION: ComputePlan.Response.NONE,
    PlannerStatus.TIMEOUT: ComputePlan.Response.TIMEOUT,
    PlannerStatus.INVALID_START: ComputePlan.Response.INVALID_START,
    PlannerStatus.INVALID_GOAL: ComputePlan.Response.INVALID_GOAL,
    PlannerStatus.CANCELED: ComputePlan.Response.CANCELED,
}


class PlannerNode(Node):
    """Plans reactive (or CERRT) plans on request.

    Interfaces:
        * service ``/rcerrt/compute_plan`` (rcerrt_msgs/srv/ComputePlan)
        * action ``/rcerrt/compute_plan`` (rcerrt_msgs/action/ComputePlan): feedback while planning,
          cancellable
        * publishes ``/rcerrt/plan`` (rcerrt_msgs/msg/ReactivePlan, latched)
        * publishes ``/rcerrt/markers`` (visualization_msgs/MarkerArray, latched): the world, the
          goal and the latest plan (see :mod:`rcerrt_ros.nodes.markers`)
        * action client of the executor's ExecutePlan (when a request sets ``execute``)

    One request is planned at a time; a request that arrives while another is planning is refused
    with ``BUSY``. Planning runs on its own callback group, so the node keeps answering.

    Parameters:
        scenario (str): default scenario (shipped name or YAML path), default ``grasp``.
        planner (str): default planner, ``rcerrt`` or ``cerrt``.
        time_budget (float): default planning time [s].
        seed (int): default random seed.
        particle_count (int): default particle count; 0 = the scenario's.
        max_time_budget (float): largest time budget a request may ask for [s].
        execute_action (str): name of the executor's ExecutePlan action.
        frame_id (str): frame of published plans and markers, default ``world`` (the fixed frame of
            gripper_sim and of the executor's markers, which draw a plan in its header's frame).
        publish_tree (bool): also draw the whole search tree in the markers.
    """

    def __init__(self) -> None:
        super().__init__('planner')
        self.declare_parameter('scenario', 'grasp', ParameterDescriptor(
            description='default scenario: a shipped name (grasp, corner, slot) or a YAML path'))
        self.declare_parameter('planner', 'rcerrt', ParameterDescriptor(description='default planner: rcerrt or cerrt'))
        self.declare_parameter('time_budget', 60.0, ParameterDescriptor(
            description='default planning time [s]',
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=3600.0)]))
        self.declare_parameter('seed', 1, ParameterDescriptor(description='default random seed'))
        self.declare_parameter('particle_count', 0, ParameterDescriptor(
            description='default particle count; 0 = the scenario\'s',
            integer_range=[IntegerRange(from_value=0, to_value=2000)]))
        self.declare_parameter('max_time_budget', 600.0, ParameterDescriptor(
            description='largest time budget a request may ask for [s]'))
        self.declare_parameter('execute_action', '/executor/execute_plan', ParameterDescriptor(
            description='ExecutePlan action of the executor'))
        self.declare_parameter('frame_id', WORLD_FRAME, ParameterDescriptor(
            description='frame of published plans and markers (all nodes publish in world)'))
        self.declare_parameter('publish_tree', False, ParameterDescriptor(
            description='also draw the whole search tree in /rcerrt/markers'))

        self._scenarios: dict[str, Scenario] = {}
        self._busy = threading.Lock()
        planning = MutuallyExclusiveCallbackGroup()
        self._fast = ReentrantCallbackGroup()
        self._plan_publisher = self.create_publisher(ReactivePlan, '/rcerrt/plan', LATCHED)
        self._marker_publisher = self.create_publisher(MarkerArray, '/rcerrt/markers', LATCHED)
        self._service = self.create_service(ComputePlan, '/rcerrt/compute_plan', self._on_service,
                                            callback_group=planning)
        self._action = ActionServer(self, ComputePlanAction, '/rcerrt/compute_plan', execute_callback=self._on_goal,
                                    goal_callback=self._on_goal_request, cancel_callback=lambda _: CancelResponse.ACCEPT,
                                    callback_group=ReentrantCallbackGroup())
        self._executor_client = ActionClient(self, ExecutePlan, self.get_parameter('execute_action').value,
                                             callback_group=self._fast)
        self.get_logger().info(f'planner ready (default scenario {self.get_parameter("scenario").value!r}, '
                               f'planner {self.get_parameter("planner").value!r})')

    # ------------------------------------------------------------------ planning
    def _plan(self, request, response, termination: Termination):
        """Validate, plan, publish; fill ``response`` (a service response or action result)."""
        started = time.monotonic()
        try:
            parsed = request_to_problem(
                request, self.get_parameter('scenario').value, self.get_parameter('planner').value,
                self.get_parameter('time_budget').value, self.get_parameter('seed').value,
                self.get_parameter('particle_count').value, self.get_parameter('max_time_budget').value,
                self._scenarios)
        except ProblemError as error:
            response.error_code = getattr(ComputePlan.Response, error.code, ComputePlan.Response.INVALID_REQUEST)
            response.error_msg = str(error)
            self.get_logger().warning(f'rejected request: {error}')
            return response
        termination.time_budget = parsed.time_budget
        problem = Problem(parsed.scenario, start=parsed.start, seed=parsed.seed)
        planner = make_planner(parsed.planner, problem, seed=parsed.seed)
        self.get_logger().info(f'planning with {parsed.planner} in {parsed.scenario.name!r} '
                               f'(budget {parsed.time_budget:.1f} s, seed {parsed.seed})')
        status = planner.solve(termination)
        response.planning_time = time.monotonic() - started
        response.statistics = statistics_to_message(planner.statistics)
        response.error_code = _STATUS_CODES[status]
        if planner.error is not None:
            response.error_msg = str(planner.error)
        elif status is PlannerStatus.TIMEOUT:
            response.error_msg = f'no plan within {parsed.time_budget:.1f} s ({planner.statistics.iterations} iterations)'
        elif status is PlannerStatus.CANCELED:
            response.error_msg = 'planning was canceled'
        if status:
            plan = planner.plan()
            stamp = self.get_clock().now().to_msg()
            frame_id = self.get_parameter('frame_id').value
            response.plan = plan_to_message(plan, stamp, frame_id)
            self._plan_publisher.publish(response.plan)
            tree = planner_data(planner) if self.get_parameter('publish_tree').value else None
            self._marker_publisher.publish(marker_array(parsed.scenario, plan, tree, frame_id, stamp))
            self.get_logger().info(f'plan found in {response.planning_time:.2f} s: {len(response.plan.nodes)} nodes, '
                                   f'{planner.statistics.branch_points} branch points')
            if request.execute:
                self._send_to_executor(response)
        else:
            self.get_logger().warning(f'planning ended with {status.name}: {response.error_msg}')
        return response

    def _send_to_executor(self, response) -> None:
        """Send the plan to the executor's ExecutePlan action; record failures in the response."""
        if not self._executor_client.wait_for_server(timeout_sec=5.0):
            response.error_code = ComputePlan.Response.EXECUTION_FAILED
            response.error_msg = f'executor action {self._executor_client._action_name} is not available'
            return
        accepted = threading.Event()
        outcome: dict = {}

        def on_response(future) -> None:
            outcome['handle'] = future.result()
            accepted.set()

        self._executor_client.send_goal_async(ExecutePlan.Goal(plan=response.plan)).add_done_callback(on_response)
        if not accepted.wait(timeout=5.0) or not outcome['handle'].accepted:
            response.error_code = ComputePlan.Response.EXECUTION_FAILED
            response.error_msg = 'the executor did not accept the plan'
            return
        self.get_logger().info('plan sent to the executor')

    def _on_service(self, request: ComputePlan.Request, response: ComputePlan.Response) -> ComputePlan.Response:
        if not self._busy.acquire(blocking=False):
            response.error_code = ComputePlan.Response.BUSY
            response.error_msg = 'another planning request is running; try again when it has finished'
            return response
        try:
            return self._plan(request, response, Termination())
        finally:
            self._busy.release()

    def _on_goal_request(self, _goal) -> GoalResponse:
        return GoalResponse.ACCEPT

    def _on_goal(self, goal_handle) -> ComputePlanAction.Result:
        result = ComputePlanAction.Result()
        if not self._busy.acquire(blocking=False):
            result.error_code = ComputePlan.Response.BUSY
            result.error_msg = 'another planning request is running; try again when it has finished'
            goal_handle.abort()
            return result
        try:
            termination = Termination()

            def progress(iterations: int, tree_nodes: int, elapsed: float) -> None:
                if goal_handle.is_cancel_requested:
                    termination.cancel.set()
                goal_handle.publish_feedback(ComputePlanAction.Feedback(iterations=iterations, tree_nodes=tree_nodes,
                                                                        elapsed=elapsed))

            termination.progress = progress
            watcher_done = threading.Event()

            def watch_cancel() -> None:
                while not watcher_done.wait(0.05):
                    if goal_handle.is_cancel_requested:
                        termination.cancel.set()
                        return

            watcher = threading.Thread(target=watch_cancel, daemon=True)
            watcher.start()
            self._plan(goal_handle.request, result, termination)
            watcher_done.set()
            watcher.join()
            if termination.cancel.is_set() and goal_handle.is_cancel_requested:
                result.error_code = ComputePlan.Response.CANCELED
                result.error_msg = 'planning was canceled'
                goal_handle.canceled()
            elif result.error_code == ComputePlan.Response.NONE:
                goal_handle.succeed()
            else:
                goal_handle.abort()
            return result
        finally:
            self._busy.release()


def main(args: list[str] | None = None) -> None:
    """Run the planner node."""
    spin_node(PlannerNode, lambda: MultiThreadedExecutor(num_threads=4), 'planner', args)


if __name__ == '__main__':
    main()
