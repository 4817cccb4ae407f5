"""
Replanning for the executor node.

A ReplanningExecutor's requests answered by the planner's service.

:class:`ServiceReplanner` belongs to the executor node (it is not a node of its own). The node's
control loop calls :meth:`ServiceReplanner.poll` while its run's
:class:`~rcerrt_ros.execution.replan.ReplanningExecutor` wants a plan: it waits (bounded) for
``/rcerrt/make_plan``, sends the belief consistent with the sensed event as the request's
explicit start particles (the scenario's goal, the failed plan's planner, the replanning time
budget and the request's seed), and hands the answer to the executor: the new plan, or the
planner's error code and message (``REPLAN_FAILED``). The service client has a callback group of
its own; its future is polled from the control loop, so the answer is applied under the node's
lock like every other change of the run.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import time

from rcerrt_msgs.msg import Belief, PlannerOptions
from rcerrt_msgs.srv import ComputePlan
from rcerrt_ros.exceptions import RcerrtError
from rcerrt_ros.execution.replan import ReplanningExecutor, ReplanRequest
from rcerrt_ros.nodes.conversions import array_to_configuration, plan_from_message
from rcerrt_ros.planning.problem import Termination
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.task import Future

#: ComputePlan error constants by value, for messages.
_ERROR_NAMES = {getattr(ComputePlan.Response, name): name for name in dir(ComputePlan.Response)
                if name.isupper() and isinstance(getattr(ComputePlan.Response, name), int)}


@dataclass
class _Call:
    """
    A request in flight.

    What it answers, its future and its wall-clock deadline [s, steady clock].
    """

    request: ReplanRequest
    future: Future
    deadline: float
    sent: float


class ServiceReplanner:
    """
    Answers replan requests with the planner node's ``ComputePlan`` service.

    Args:
        node: The executor node (owner of the client).
        service: Name of the planner's service.
        scenario: Scenario of the requests (a name or YAML path the planner node knows).
        time_budget: Planning time budget of a replan [s].
        timeout: Extra wall-clock seconds: how long to wait for the service to appear, and for an
            answer beyond ``time_budget``.
        callback_group: Callback group of the service client.
        max_iterations: Planning iterations of a replan at most (0: no limit).
    """

    def __init__(self, node: Node, service: str, scenario: str, time_budget: float, timeout: float,
                 callback_group: CallbackGroup, max_iterations: int = 0) -> None:
        self._node = node
        self._service = service
        self._scenario = scenario
        self.time_budget = float(time_budget)
        self.timeout = float(timeout)
        self.max_iterations = int(max_iterations)
        self._client = node.create_client(ComputePlan, service, callback_group=callback_group)
        self._call: _Call | None = None
        self._waiting_since: tuple[ReplanRequest, float] | None = None
        self.answered_stamps: set[tuple[int, int]] = set()

    @property
    def busy(self) -> bool:
        """Whether a request is in flight."""
        return self._call is not None

    def is_answer(self, stamp) -> bool:
        """
        Whether a plan published on ``/rcerrt/plan`` with this stamp is (or may be) an answer.

        It is when a replan is in flight, or when it has the stamp of an answer (the planner
        publishes every plan it finds).
        """
        return self._call is not None or (stamp.sec, stamp.nanosec) in self.answered_stamps

    def drop(self) -> None:
        """Forget a request in flight (its run ended); a late answer is ignored."""
        if self._call is not None:
            self._client.remove_pending_request(self._call.future)
            self._call.future.cancel()
        self._call = None
        self._waiting_since = None

    def poll(self, executor: ReplanningExecutor, now: float) -> None:
        """
        Advance the executor's request: send it, or apply the answer or a timeout.

        Args:
            executor: The run's executor (with a request).
            now: Node-clock time [s] (the new plan starts then).
        """
        request = executor.request
        if request is None:
            return
        wall = time.monotonic()
        call = self._call
        if call is not None and call.request is not request:
            self.drop()
            call = None
        if call is None:
            self._send_when_ready(executor, request, now, wall)
            return
        if call.future.done():
            self._call = None
            self._apply(executor, call, now, wall)
        elif wall > call.deadline:
            self.drop()
            executor.fail_replan(now, 'timeout', f'{self._service} gave no answer within '
                                 f'{call.deadline - call.sent:.1f} s (planning budget '
                                 f'{self.budget_text} + replan_timeout {self.timeout:g} '
                                 's)', wall - call.sent)

    def _send_when_ready(self, executor: ReplanningExecutor, request: ReplanRequest, now: float,
                         wall: float) -> None:
        if self._waiting_since is None or self._waiting_since[0] is not request:
            self._waiting_since = (request, wall)
        if not self._client.service_is_ready():
            waited = wall - self._waiting_since[1]
            if waited > self.timeout:
                self._waiting_since = None
                executor.fail_replan(now, 'unavailable',
                                     f'the planner service {self._service} is not available '
                                     f'(waited {waited:.1f} s, replan_timeout {self.timeout:g} s)')
            return
        self._waiting_since = None
        message = self._request_message(executor, request)
        self._call = _Call(request, self._client.call_async(message),
                           wall + self.time_budget + self.timeout, wall)
        self._node.get_logger().info(f'replanning: asked {self._service} for a plan from '
                                     f'{len(request.belief.particles)} particles (budget '
                                     f'{self.budget_text}, seed {request.seed})')

    @property
    def budget_text(self) -> str:
        """Describe a replan's budget, e.g. ``20 s`` or ``20 s or 3000 iterations``."""
        return Termination(time_budget=self.time_budget,
                           max_iterations=self.max_iterations or None).describe()

    def _request_message(self, executor: ReplanningExecutor,
                         request: ReplanRequest) -> ComputePlan.Request:
        belief = Belief(particle_count=len(request.belief.particles),
                        particles=[array_to_configuration(p) for p in request.belief.particles])
        belief.header.frame_id = 'world'
        belief.header.stamp = self._node.get_clock().now().to_msg()
        options = PlannerOptions(planner=executor.plan.planner, time_budget=self.time_budget,
                                 max_iterations=self.max_iterations, seed=request.seed)
        return ComputePlan.Request(scenario=self._scenario, start=belief, options=options)

    def _apply(self, executor: ReplanningExecutor, call: _Call, now: float, wall: float) -> None:
        elapsed = wall - call.sent
        try:
            response = call.future.result()
        # noqa: BLE001 - a failed call is a failed replan, reported as such
        except Exception as error:
            executor.fail_replan(now, 'error', f'the call to {self._service} failed: {error!r}',
                                 elapsed)
            return
        if response is None:
            executor.fail_replan(now, 'error', f'{self._service} returned no response', elapsed)
            return
        if response.error_code != ComputePlan.Response.NONE:
            name = _ERROR_NAMES.get(response.error_code, str(response.error_code))
            executor.fail_replan(now, name.lower(),
                                 f'{self._service} answered {name}: {response.error_msg}',
                                 response.planning_time if math.isfinite(response.planning_time)
                                 else elapsed)
            return
        try:
            plan = plan_from_message(response.plan)
        except (RcerrtError, ValueError, TypeError, IndexError) as error:
            executor.fail_replan(now, 'invalid_plan',
                                 f'{self._service} sent a plan that cannot be read: {error}',
                                 elapsed)
            return
        stamp = response.plan.header.stamp
        self.answered_stamps.add((stamp.sec, stamp.nanosec))
        executor.provide_plan(plan, now, response.planning_time)
