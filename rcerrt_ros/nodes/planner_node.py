"""The planner node: plans on request (service and action) and publishes the latest plan."""

from __future__ import annotations

import threading
import time
import uuid

from rcerrt_msgs.action import ComputePlan as ComputePlanAction, ExecutePlan
from rcerrt_msgs.msg import ExecutionResult, ReactivePlan
from rcerrt_msgs.srv import ComputePlan
from rcerrt_ros.exceptions import ProblemError, RcerrtError
from rcerrt_ros.nodes import LATCHED, load_model_solve, report_defect, spin_node
from rcerrt_ros.nodes.conversions import (plan_to_message, request_from_message,
                                          statistics_to_message)
from rcerrt_ros.nodes.goal_sender import GoalSender
from rcerrt_ros.nodes.markers import marker_array
from rcerrt_ros.nodes.parameters import declare_table
from rcerrt_ros.parameters.planner import PLANNER_TABLE, PlannerParameters
from rcerrt_ros.parameters.table import docstring_section
from rcerrt_ros.planning.parallel import make_parallel_planner
from rcerrt_ros.planning.problem import (cancelled, iterations, PlannerStatus, Problem, Progress,
                                         timed)
from rcerrt_ros.planning.request import (RequestDefaults, resolve_request, ResolvedRequest,
                                         ScenarioCatalog)
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.client import ClientGoalHandle
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray


#: The ComputePlan error code of every solve status (the other codes come from the request's
#: checks, a busy node or the execution).
STATUS_CODES = {
    PlannerStatus.EXACT_SOLUTION: ComputePlan.Response.NONE,
    PlannerStatus.TIMEOUT: ComputePlan.Response.TIMEOUT,
    PlannerStatus.INVALID_START: ComputePlan.Response.INVALID_START,
    PlannerStatus.INVALID_GOAL: ComputePlan.Response.INVALID_GOAL,
    PlannerStatus.CANCELED: ComputePlan.Response.CANCELED,
}

#: The planner's action: what nav2's planner server offers as ``compute_path_to_pose``, a long
#: request with feedback and cancel, and with ``execute`` the execution's outcome too.
PLAN_ACTION = '/rcerrt/compute_plan'
#: The planner's service, for a plan in one call (``ros2 service call``, the executor's replans);
#: named as ROS 1 move_base's ``make_plan``, which also plans without executing. Another name than
#: the action's, so that ``ros2 service list`` and ``ros2 action list`` show two things, not one.
PLAN_SERVICE = '/rcerrt/make_plan'

#: ExecutePlan result constants by value, for messages.
_EXECUTION_ERRORS = {getattr(ExecutePlan.Result, name): name for name in dir(ExecutePlan.Result)
                     if name.isupper() and isinstance(getattr(ExecutePlan.Result, name), int)}

_BUSY_MESSAGE = (
    'another planning request is running; nothing was queued: retry when it has finished')


class PlannerNode(Node):
    """
    Plans reactive (or CERRT) plans on request.

    Interfaces:
        * service ``/rcerrt/make_plan`` (rcerrt_msgs/srv/ComputePlan)
        * action ``/rcerrt/compute_plan`` (rcerrt_msgs/action/ComputePlan): feedback while
          planning, cancellable. With ``execute`` the goal goes on until the execution has ended:
          its feedback then shows the execution's progress (phase ``executing``, current node, the
          executor's status), its result carries the executor's result in ``execution``, and it
          succeeds only when the execution did (else ``EXECUTION_FAILED``); a cancel cancels the
          execution. The planning lock is released once the executor has the plan, so other
          requests (the executor's replans too) plan meanwhile. The service answers once the
          executor has accepted the plan.
        * publishes ``/rcerrt/plan`` (rcerrt_msgs/msg/ReactivePlan, latched)
        * publishes ``/rcerrt/markers`` (visualization_msgs/MarkerArray, latched): the world, the
          goal and the latest plan (see :mod:`rcerrt_ros.nodes.markers`)
        * action client of the executor's ExecutePlan (when a request sets ``execute``)

    One request is planned at a time. A service request or action goal that arrives while another
    is planning is answered at once with ``BUSY`` (an action goal is accepted and aborted with that
    result) and is not queued. Requests are checked
    (:func:`~rcerrt_ros.planning.request.resolve_request`) before planning; a bad one gets its
    error code and a message naming the field. An unexpected error while planning (a defect)
    ends the request with ``INTERNAL_ERROR``, the error in its message and the traceback in the
    log; the node serves on. Every callback runs on a reentrant group of a multi-threaded
    executor, so the node keeps answering while it plans.

    Parameters: declared from :data:`~rcerrt_ros.parameters.planner.PLANNER_TABLE`, which gives
    each one's type, default, unit, range and meaning (``config/planner.yaml`` and
    ``docs/ros-interface.md`` are written from it); the list is appended to this docstring. All
    but ``execute_action`` are settable at run time; a value that fails the checks is refused with
    the reason.
    """

    def __init__(self, *, context: Context | None = None) -> None:
        """
        Declare the parameters and open the interfaces.

        Args:
            context: The rclpy context to run in; None for the default one (``rclpy.init()``).
        """
        super().__init__('planner', context=context)
        parameters: PlannerParameters = declare_table(self, PLANNER_TABLE)
        self._defaults = self._read_defaults({})
        self._defaults.check()
        self._catalog = ScenarioCatalog(parameters.scenario)
        load_model_solve(self)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._busy = threading.Lock()
        self._cancels: dict[bytes, threading.Event] = {}
        self._shutting_down = threading.Event()
        callbacks = ReentrantCallbackGroup()
        self._plan_publisher = self.create_publisher(ReactivePlan, '/rcerrt/plan', LATCHED)
        self._marker_publisher = self.create_publisher(MarkerArray, '/rcerrt/markers', LATCHED)
        self._service = self.create_service(ComputePlan, PLAN_SERVICE, self._on_service,
                                            callback_group=callbacks)
        self._action = ActionServer(self, ComputePlanAction, PLAN_ACTION,
                                    execute_callback=self._on_goal,
                                    goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                    cancel_callback=self._on_cancel, callback_group=callbacks)
        self._execute_goals = GoalSender(self, ExecutePlan,
                                         parameters.execute_action,
                                         ReentrantCallbackGroup())
        self.get_logger().info('planner ready (default scenario '
                               f'{parameters.scenario!r}, planner '
                               f'{self._defaults.planner!r})')

    # ------------------------------------------------------------------ parameters
    def _read_defaults(self, changes: dict) -> RequestDefaults:
        """Return the request defaults from the parameters, ``changes`` (name -> value) applied."""
        def value(name: str):
            return changes[name] if name in changes else self.get_parameter(name).value

        return RequestDefaults(planner=value('planner'), time_budget=float(value('time_budget')),
                               seed=int(value('seed')),
                               particle_count=int(value('particle_count')),
                               max_time_budget=float(value('max_time_budget')),
                               max_particles=int(value('max_particles')))

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        changes = {parameter.name: parameter.value for parameter in parameters}
        try:
            defaults = self._read_defaults(changes)
            defaults.check()
            catalog = ScenarioCatalog(
                changes['scenario']) if 'scenario' in changes else self._catalog
        except RcerrtError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self._defaults, self._catalog = defaults, catalog
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ planning
    def _plan(self, request, response, cancel: threading.Event,
              progress: Progress | None = None):
        """
        Check, plan, publish; fill ``response`` (a service response or action result).

        Planning stops at the request's budget or when ``cancel`` is set; ``progress`` is called
        every 10 iterations.
        """
        started = time.monotonic()
        try:
            resolved = resolve_request(request_from_message(request), self._defaults,
                                       self._catalog)
        except ProblemError as error:
            response.error_code = getattr(ComputePlan.Response, error.code,
                                          ComputePlan.Response.INVALID_REQUEST)
            response.error_msg = str(error)
            self.get_logger().warning(f'rejected request: {error}')
            return response
        try:
            self._solve(resolved, response, cancel, progress, started)
        # noqa: BLE001 - a defect in planning: the client gets its code, the node serves on
        except Exception as error:
            response.error_code = ComputePlan.Response.INTERNAL_ERROR
            response.error_msg = report_defect(self, 'planning', error)
            response.plan = ReactivePlan()
            response.planning_time = time.monotonic() - started
        return response

    def _solve(self, resolved: ResolvedRequest, response, cancel: threading.Event,
               progress: Progress | None, started: float) -> None:
        """Plan the checked request ``resolved``; fill ``response``; publish a plan found."""
        termination = timed(resolved.time_budget) | cancelled(cancel)
        if resolved.max_iterations:
            termination = termination | iterations(resolved.max_iterations)
        problem = Problem(resolved.scenario, start=resolved.start, seed=resolved.seed)
        workers = int(self.get_parameter('workers').value)
        planner = make_parallel_planner(resolved.planner, problem, seed=resolved.seed,
                                        workers=workers)
        self.get_logger().info(f'planning with {resolved.planner} in {resolved.scenario.name!r} '
                               f'(budget {termination.describe()}, seed {resolved.seed}'
                               f'{f", {workers} racing instances" if workers > 1 else ""})')
        status = planner.solve(termination, progress)
        response.planning_time = time.monotonic() - started
        response.statistics = statistics_to_message(planner.statistics)
        response.error_code = STATUS_CODES[status]
        if planner.error is not None:
            response.error_msg = str(planner.error)
        elif status is PlannerStatus.TIMEOUT:
            response.error_msg = termination.describe_timeout(planner.statistics.iterations)
        elif status is PlannerStatus.CANCELED:
            response.error_msg = 'planning was canceled'
        if status:
            plan = planner.plan()
            stamp = self.get_clock().now().to_msg()
            frame_id = self.get_parameter('frame_id').value
            plan_message = plan_to_message(plan, stamp, frame_id)
            tree = planner.planner_data() if self.get_parameter('publish_tree').value else None
            markers = marker_array(resolved.scenario, plan, tree, frame_id, stamp)
            response.plan = plan_message
            self._plan_publisher.publish(plan_message)
            self._marker_publisher.publish(markers)
            self.get_logger().info(f'plan found in {response.planning_time:.2f} s (the first '
                                   f'after {planner.statistics.first_solution_time:.2f} s): '
                                   f'{len(response.plan.nodes)} nodes, '
                                   f'{planner.statistics.branch_points} branch points')
        else:
            self.get_logger().warning(f'planning ended with {status.name}: {response.error_msg}')

    def _send_to_executor(self, response, feedback_callback=None) -> ClientGoalHandle | None:
        """
        Send the plan to the executor's ExecutePlan action; record a failure in the response.

        Returns:
            The accepted execution goal, or None.
        """
        outcome = self._execute_goals.send(ExecutePlan.Goal(plan=response.plan),
                                           timeout=self.get_parameter('execute_timeout').value,
                                           feedback_callback=feedback_callback)
        if not outcome.accepted:
            response.error_code = ComputePlan.Response.EXECUTION_FAILED
            response.error_msg = f'the plan was found but not executed: {outcome.detail}'
            self.get_logger().warning(response.error_msg)
            return None
        self.get_logger().info(f'plan sent to the executor: {outcome.detail} after '
                               f'{outcome.attempts} goal request(s)')
        return outcome.handle

    def _await_execution(self, goal_handle, execution: ClientGoalHandle, result) -> None:
        """
        Wait for the execution of an action goal's plan (not holding the planning lock).

        Fill ``result``.

        A cancel of the goal cancels the execution. The execution's result goes to
        ``result.execution``; one that did not succeed makes ``EXECUTION_FAILED`` (``CANCELED``
        when the goal's cancel stopped it).
        """
        response, reason = self._execute_goals.wait_result(
            execution, timeout=float(self.get_parameter('execute_timeout').value),
            cancel=lambda: goal_handle.is_cancel_requested, stop=self._shutting_down.is_set)
        if response is None:
            result.error_code = ComputePlan.Response.EXECUTION_FAILED
            result.error_msg = (
                f'the plan was sent to the executor, but its outcome is unknown: {reason}')
            self.get_logger().warning(result.error_msg)
            return
        outcome = response.result
        result.execution = ExecutionResult(success=outcome.success, error_code=outcome.error_code,
                                           error_msg=outcome.error_msg,
                                           visited_nodes=outcome.visited_nodes,
                                           branches_taken=outcome.branches_taken)
        if outcome.success:
            self.get_logger().info(f'execution succeeded (visited {list(outcome.visited_nodes)})')
            return
        name = _EXECUTION_ERRORS.get(outcome.error_code, str(outcome.error_code))
        if outcome.error_code == ExecutePlan.Result.CANCELED and goal_handle.is_cancel_requested:
            result.error_code = ComputePlan.Response.CANCELED
            result.error_msg = 'the execution was canceled'
        else:
            result.error_code = ComputePlan.Response.EXECUTION_FAILED
            result.error_msg = (
                f'the plan was found, but its execution failed: {name}: {outcome.error_msg}')
        self.get_logger().warning(result.error_msg)

    def _on_service(self, request: ComputePlan.Request,
                    response: ComputePlan.Response) -> ComputePlan.Response:
        if not self._busy.acquire(blocking=False):
            response.error_code = ComputePlan.Response.BUSY
            response.error_msg = _BUSY_MESSAGE
            return response
        key = uuid.uuid4().bytes
        try:
            self._plan(request, response, self._cancel_flag(key))
            if request.execute and response.error_code == ComputePlan.Response.NONE:
                self._send_to_executor(response)
            return response
        finally:
            self._cancels.pop(key, None)
            self._busy.release()

    def _cancel_flag(self, key: bytes) -> threading.Event:
        """
        Return the cancel flag of a new request, kept as ``_cancels[key]``.

        It is set at once when the node is shutting down.
        """
        cancel = threading.Event()
        self._cancels[key] = cancel
        if self._shutting_down.is_set():
            cancel.set()
        return cancel

    def _on_cancel(self, goal_handle) -> CancelResponse:
        """
        Accept every cancel request.

        The goal's planning stops before its next simulation sub-step, and its execution (with
        ``execute``) is canceled.
        """
        cancel = self._cancels.get(bytes(goal_handle.goal_id.uuid))
        if cancel is not None:
            cancel.set()
        return CancelResponse.ACCEPT

    def _on_goal(self, goal_handle) -> ComputePlanAction.Result:
        result = ComputePlanAction.Result()
        if not self._busy.acquire(blocking=False):
            result.error_code = ComputePlan.Response.BUSY
            result.error_msg = _BUSY_MESSAGE
            goal_handle.abort()
            return result
        key = bytes(goal_handle.goal_id.uuid)
        started = time.monotonic()
        execution = None
        try:
            cancel = self._cancel_flag(key)
            if goal_handle.is_cancel_requested:  # canceled before it started
                cancel.set()

            def progress(iterations: int, tree_nodes: int, elapsed: float) -> None:
                if not self._shutting_down.is_set():
                    goal_handle.publish_feedback(ComputePlanAction.Feedback(
                        phase=ComputePlanAction.Feedback.PLANNING, iterations=iterations,
                        tree_nodes=tree_nodes,
                        elapsed=elapsed))

            self._plan(goal_handle.request, result, cancel, progress)
            if goal_handle.request.execute and result.error_code == ComputePlan.Response.NONE:
                execution = self._send_to_executor(result,
                                                   self._execution_feedback(goal_handle, result,
                                                                            started))
        finally:
            self._cancels.pop(key, None)
            # other requests (the executor's replans too) plan while this one executes
            self._busy.release()
        if execution is not None:
            self._await_execution(goal_handle, execution, result)
        self._end_goal(goal_handle, result)
        return result

    def _execution_feedback(self, goal_handle, result, started: float):
        """Return a feedback callback: the execution's progress as this goal's feedback."""
        def forward(message) -> None:
            if self._shutting_down.is_set() or not goal_handle.is_active:
                return
            feedback = message.feedback
            goal_handle.publish_feedback(ComputePlanAction.Feedback(
                phase=ComputePlanAction.Feedback.EXECUTING,
                iterations=result.statistics.iterations,
                tree_nodes=result.statistics.tree_nodes, elapsed=time.monotonic() - started,
                current_node=feedback.current_node, status=feedback.status))
        return forward

    def _end_goal(self, goal_handle, result) -> None:
        """Put the goal in its terminal state from ``result.error_code``."""
        if self._shutting_down.is_set():
            self._end_at_shutdown(goal_handle)
            return
        if result.error_code == ComputePlan.Response.CANCELED:
            self._wait_for_canceling(goal_handle)
        if result.error_code == ComputePlan.Response.CANCELED and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif result.error_code == ComputePlan.Response.NONE:
            goal_handle.succeed()
        else:
            goal_handle.abort()

    def _end_at_shutdown(self, goal_handle) -> None:
        """
        Abort a goal whose planning the shutdown stopped.

        After a SIGINT nothing can be sent any more.
        """
        try:
            goal_handle.abort()
        # noqa: BLE001 - the context is gone: the client learns from the server vanishing
        except Exception:
            if self.context.ok():
                raise

    def cancel_work(self) -> None:
        """
        Stop every planning request at its next simulation sub-step.

        The node is shutting down.
        """
        for cancel in list(self._cancels.values()):
            cancel.set()
        self._shutting_down.set()

    @staticmethod
    def _wait_for_canceling(goal_handle, timeout: float = 1.0) -> None:
        """
        Wait until the goal is in CANCELING.

        Rclpy moves it there just after the cancel callback returns.
        """
        deadline = time.monotonic() + timeout
        while not goal_handle.is_cancel_requested and time.monotonic() < deadline:
            time.sleep(0.001)


PlannerNode.__doc__ += docstring_section(PLANNER_TABLE)


def main(args: list[str] | None = None) -> None:
    """Run the planner node."""
    spin_node(PlannerNode, lambda: MultiThreadedExecutor(num_threads=4), 'planner', args)


if __name__ == '__main__':
    main()
