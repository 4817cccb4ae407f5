"""
A Python client of the planner and executor nodes, in the manner of nav2's BasicNavigator.

:class:`RcerrtCommander` is an rclpy node that plans with the planner's ComputePlan action
(``/rcerrt/compute_plan``) and executes plans with the executor's ExecutePlan action
(``/executor/execute_plan``). It spins itself on the calling thread while it waits, so a script
needs no executor of its own; subscriptions made on the commander run while it spins::

    import rclpy
    from rcerrt_ros.commander import RcerrtCommander, TaskResult

    rclpy.init()
    commander = RcerrtCommander()
    commander.wait_until_ready()
    planning = commander.compute_plan(scenario='grasp', seed=0, max_iterations=2500,
                                      time_budget=600.0)
    commander.wait_for_task(planning)
    if commander.get_result(planning) is TaskResult.SUCCEEDED:
        task = commander.execute_plan(planning.result.plan, replan_on_unexpected=True)
        while not commander.is_task_complete(task):
            feedback = commander.get_feedback(task)
        print(commander.get_result(task), task.result.error_msg)
    commander.destroy_node()
    rclpy.shutdown()

Every task is a :class:`Task`; the methods that take one default to the latest task.

Lost first responses (Fast DDS): a server can take a request before it has matched the client's
response reader, and then drops the response (see :mod:`rcerrt_ros.nodes.goal_sender`). The
commander never takes a missing answer for a refusal or a failure, and repeats only what is safe
to repeat:

* a goal is sent by :class:`~rcerrt_ros.nodes.goal_sender.GoalSender`: with a UUID of its own,
  its acceptance read from the goal response or from the action's status topic, resent with the
  same UUID (which the server never runs twice) when neither comes;
* the result is asked for again when the status topic shows the goal ended and the result
  response does not follow within ``attempt_timeout`` (asking for a result changes nothing);
* a cancel request is sent again when neither its response nor a canceling status comes (a
  second cancel of a goal that is canceling changes nothing);
* setting gripper_sim's ``real_time_factor`` is asked again when its response does not come
  (setting a parameter to the same value twice changes nothing).

Each of them at most ``attempts`` times.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import enum
import time
from typing import Any

from action_msgs.msg import GoalStatus
from action_msgs.srv import CancelGoal
from rcerrt_msgs.action import ComputePlan, ExecutePlan
from rcerrt_ros.exceptions import CommanderError
from rcerrt_ros.nodes.goal_sender import GoalSender
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

#: Default names of the two actions.
PLANNER_ACTION = '/rcerrt/compute_plan'
EXECUTOR_ACTION = '/executor/execute_plan'
SIMULATOR_PARAMETERS = '/gripper_sim/set_parameters'

_TERMINAL = (GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_CANCELED, GoalStatus.STATUS_ABORTED)


class TaskResult(enum.Enum):
    """
    How a task ended.

    Attributes:
        SUCCEEDED: The server finished the goal successfully.
        FAILED: The server refused or aborted the goal (the result's ``error_code`` says why).
        CANCELED: The goal was canceled.
        UNKNOWN: The task has not ended (or its end is not known).
    """

    UNKNOWN = 0
    SUCCEEDED = 1
    FAILED = 2
    CANCELED = 3


_TASK_RESULTS = {GoalStatus.STATUS_SUCCEEDED: TaskResult.SUCCEEDED,
                 GoalStatus.STATUS_ABORTED: TaskResult.FAILED,
                 GoalStatus.STATUS_CANCELED: TaskResult.CANCELED}


@dataclass
class Task:
    """
    One goal sent by the commander.

    Attributes:
        action: Name of the action the goal went to.
        accepted: The server took the goal.
        handle: Its goal handle (None when refused).
        feedback: Every feedback message received for it, oldest first.
        status: The latest ``action_msgs/GoalStatus`` code known (from the result or the status
            topic).
        result: The action's result message once known, else None.
        result_requests: Result requests sent so far.
        cancel_response: The server's answer to the latest cancel request
            (``action_msgs/CancelGoal`` response), or None.
        ended_at: Monotonic time when the status topic first showed the goal ended, else None.
    """

    action: str
    accepted: bool
    handle: Any = None
    feedback: list[Any] = field(default_factory=list)
    status: int = GoalStatus.STATUS_UNKNOWN
    result: Any = None
    result_requests: int = 0
    cancel_response: Any = None
    ended_at: float | None = None
    _result_future: Any = None

    @property
    def goal_key(self) -> bytes:
        """Return the goal's UUID as bytes (empty when refused)."""
        return bytes(self.handle.goal_id.uuid) if self.handle is not None else b''


class RcerrtCommander(Node):
    """
    Plans and executes through the rcerrt nodes from a script (see the module docstring).

    Args:
        node_name: Name of this node.
        planner_action: Name of the planner's ComputePlan action.
        executor_action: Name of the executor's ExecutePlan action.
        attempt_timeout: [s] wait for each answer before a safe request is repeated.
        attempts: Requests of one kind sent at most for one goal.
        check: Called between spins while waiting; raising from it ends the wait (e.g. a check that
            the node processes are alive).
        **kwargs: Passed to :class:`rclpy.node.Node` (e.g. ``context``, ``namespace``).
    """

    def __init__(self, node_name: str = 'rcerrt_commander', *,
                 planner_action: str = PLANNER_ACTION,
                 executor_action: str = EXECUTOR_ACTION, attempt_timeout: float = 5.0,
                 attempts: int = 3,
                 check: Callable[[], None] | None = None, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.attempt_timeout = attempt_timeout
        self.attempts = attempts
        self.check = check
        self._senders = {name: GoalSender(self, action_type, name, wait=self._spin_wait)
                         for name,
                         action_type in ((planner_action, ComputePlan),
                                         (executor_action, ExecutePlan))}
        self._planner = self._senders[planner_action]
        self._execution = self._senders[executor_action]
        self._latest: Task | None = None

    # ------------------------------------------------------------------ spinning
    def spin_until(self, condition: Callable[[], Any], timeout: float,
                   what: str = 'condition') -> Any:
        """
        Spin this node until ``condition()`` is truthy.

        Args:
            condition: Returns a truthy value when done.
            timeout: [s] wait at most.
            what: What is awaited, for the error message.

        Returns:
            The first truthy value of ``condition()``.

        Raises:
            TimeoutError: when the condition does not hold in time.
        """
        value = self._spin_wait(condition, timeout)
        if not value:
            raise TimeoutError(f'{what} did not happen within {timeout:.1f} s')
        return value

    def _spin_wait(self, condition: Callable[[], Any], timeout: float) -> Any:
        """
        Spin until ``condition()`` is truthy or ``timeout`` passes; return its last value.

        Each wait spins on an executor of its own, removed afterwards, so that the node can also be
        spun elsewhere between waits (e.g. by ``rclpy.spin_once`` or a test harness).
        """
        value = condition()
        if value or timeout <= 0.0:
            return value
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        deadline = time.monotonic() + timeout
        try:
            while True:
                if self.check is not None:
                    self.check()
                executor.spin_once(timeout_sec=min(0.05, max(0.0, deadline - time.monotonic())))
                value = condition()
                if value or time.monotonic() >= deadline:
                    return value
        finally:
            executor.remove_node(self)
            executor.shutdown(timeout_sec=0.0)

    # ------------------------------------------------------------------ readiness
    def wait_until_ready(self, timeout: float = 60.0, planner: bool = True,
                         executor: bool = True) -> None:
        """
        Wait until the planner's and the executor's action servers are discovered.

        Args:
            timeout: [s] wait at most for both.
            planner: Wait for the planner's ComputePlan action.
            executor: Wait for the executor's ExecutePlan action.

        Raises:
            CommanderError: naming the server that did not appear.
        """
        deadline = time.monotonic() + timeout
        for wanted, sender in ((planner, self._planner), (executor, self._execution)):
            if wanted and not self._spin_wait(sender.client.server_is_ready,
                                              max(0.0, deadline - time.monotonic())):
                raise CommanderError(
                    f'action server {sender.name} is not available after {timeout:.0f} s')
        self.get_logger().debug('planner and executor are ready')

    # ------------------------------------------------------------------ tasks
    def compute_plan(self, scenario: str = '', start: Any = None, goal: Any = None,
                     options: Any = None,
                     execute: bool = False, feedback_callback: Callable[[Any], None] | None = None,
                     **option_fields: Any) -> Task:
        """
        Ask the planner for a plan (the ComputePlan action).

        Args:
            scenario: A shipped scenario name; empty: the planner's default.
            start: ``rcerrt_msgs/Belief``; None: the scenario's start belief.
            goal: ``rcerrt_msgs/GoalRegion``; None: the scenario's goal.
            options: ``rcerrt_msgs/PlannerOptions``; None: the planner's defaults.
            execute: The planner sends the plan to the executor once found.
            feedback_callback: Called with each ComputePlan feedback (iterations, tree nodes,
                elapsed).
            **option_fields: Fields of ``options`` to set, e.g. ``seed=1, time_budget=60.0``.

        Returns:
            The task; its ``result`` (ComputePlan result: ``error_code``, ``plan``, ...) once
            complete.

        Raises:
            CommanderError: when the planner does not answer.
        """
        message = ComputePlan.Goal(scenario=scenario, execute=execute)
        if start is not None:
            message.start = start
        if goal is not None:
            message.goal = goal
        if options is not None:
            message.options = options
        for name, value in option_fields.items():
            setattr(message.options, name, value)
        return self._send(self._planner, message, feedback_callback)

    def execute_plan(self, plan: Any, replan_on_unexpected: bool = False,
                     feedback_callback: Callable[[Any], None] | None = None) -> Task:
        """
        Execute a plan on the gripper (the executor's ExecutePlan action).

        Args:
            plan: ``rcerrt_msgs/ReactivePlan``, e.g. a ComputePlan result's ``plan``.
            replan_on_unexpected: The executor asks the planner for a new plan when no branch
                matches.
            feedback_callback: Called with each ExecutePlan feedback (current node, last event,
                status).

        Returns:
            The task; its ``result`` (ExecutePlan result) once complete.

        Raises:
            CommanderError: when the executor does not answer.
        """
        return self._send(self._execution,
                          ExecutePlan.Goal(plan=plan, replan_on_unexpected=replan_on_unexpected),
                          feedback_callback)

    def _send(self, sender: GoalSender, goal: Any,
              feedback_callback: Callable[[Any], None] | None) -> Task:
        """Send a goal of either action and start fetching its result: the one path of both."""
        task = Task(sender.name, accepted=False)

        def on_feedback(message: Any) -> None:
            task.feedback.append(message.feedback)
            if feedback_callback is not None:
                feedback_callback(message.feedback)

        outcome = sender.send(goal, self.attempt_timeout, self.attempts,
                              feedback_callback=on_feedback)
        if not outcome.accepted and not outcome.refused:
            raise CommanderError(outcome.detail)
        self._latest = task
        if outcome.accepted:
            task.accepted, task.handle = True, outcome.handle
            self._request_result(task)
        if outcome.attempts > 1:
            self.get_logger().info(
                f'{sender.name}: {outcome.detail} after {outcome.attempts} goal requests')
        return task

    def _task(self, task: Task | None) -> Task:
        task = task or self._latest
        if task is None:
            raise CommanderError('no task was sent yet')
        return task

    def _request_result(self, task: Task) -> None:
        if task._result_future is not None and not task._result_future.done():
            task._result_future.cancel()
        task.result_requests += 1
        task._result_future = task.handle.get_result_async()

    def _update(self, task: Task) -> bool:
        """Take a result that arrived, or ask again for one that went missing; True once ended."""
        if not task.accepted or task.result is not None:
            return True
        future = task._result_future
        if future.done() and not future.cancelled():
            response = future.result()
            task.status, task.result = response.status, response.result
            return True
        status = self._senders[task.action].statuses.get(task.goal_key, GoalStatus.STATUS_UNKNOWN)
        if status in _TERMINAL:
            task.status = status
            now = time.monotonic()
            task.ended_at = task.ended_at or now
            if now - task.ended_at >= self.attempt_timeout:
                if task.result_requests >= self.attempts:
                    self.get_logger().warning(f'{task.action}: no result response after '
                                              f'{task.result_requests} requests; the goal ended '
                                              f'with status {status}')
                    return True
                task.ended_at = now
                self._request_result(task)
        elif status != GoalStatus.STATUS_UNKNOWN:
            task.status = status
        return False

    def is_task_complete(self, task: Task | None = None, spin_timeout: float = 0.1) -> bool:
        """
        Spin a little and tell whether the task has ended.

        Args:
            task: The task; default: the latest.
            spin_timeout: [s] spin at most while waiting for news.

        Returns:
            True once its result is known (or it was refused).
        """
        task = self._task(task)
        return bool(self._spin_wait(lambda: self._update(task), spin_timeout))

    def wait_for_task(self, task: Task | None = None, timeout: float = 600.0) -> TaskResult:
        """
        Spin until the task ends.

        Args:
            task: The task; default: the latest.
            timeout: [s] wait at most.

        Returns:
            How it ended.

        Raises:
            TimeoutError: when it does not end in time.
        """
        task = self._task(task)
        self.spin_until(lambda: self._update(task), timeout, f'the end of the {task.action} goal')
        return self.get_result(task)

    def get_feedback(self, task: Task | None = None) -> Any:
        """Return the latest feedback message of the task, or None before the first."""
        task = self._task(task)
        return task.feedback[-1] if task.feedback else None

    def get_result(self, task: Task | None = None) -> TaskResult:
        """
        How the task ended (:attr:`TaskResult.UNKNOWN` while it runs).

        The message is ``task.result``.
        """
        task = self._task(task)
        if not task.accepted:
            return TaskResult.FAILED
        if task.result is None and task.status not in _TERMINAL:
            return TaskResult.UNKNOWN
        return _TASK_RESULTS.get(task.status, TaskResult.UNKNOWN)

    def set_real_time_factor(self, value: float, timeout: float = 30.0,
                             service: str = SIMULATOR_PARAMETERS) -> None:
        """
        Set the simulated gripper's ``real_time_factor`` through its parameter service.

        Args:
            value: Simulated seconds per wall-clock second.
            timeout: [s] wait at most this long for the service to appear.
            service: gripper_sim's ``set_parameters`` service.

        Raises:
            CommanderError: when the service does not appear, answers none of the requests, or
                refuses the value (with its reason).
        """
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        client = self.create_client(SetParameters, service)
        request = SetParameters.Request(
            parameters=[Parameter('real_time_factor', value=float(value)).to_parameter_msg()])
        try:
            if not self._spin_wait(client.service_is_ready, timeout):
                raise CommanderError(f'{service} did not appear within {timeout:.1f} s')
            for _ in range(self.attempts):
                future = client.call_async(request)
                if self._spin_wait(future.done, self.attempt_timeout):
                    break
                client.remove_pending_request(future)
            else:
                raise CommanderError(f'{service} answered none of {self.attempts} requests')
        finally:
            self.destroy_client(client)
        result = future.result().results[0]
        if not result.successful:
            raise CommanderError(f'gripper_sim refused real_time_factor {value}: {result.reason}')

    def cancel_task(self, task: Task | None = None) -> bool:
        """
        Ask the server to cancel the task, and wait until it answers.

        Returns:
            True when the cancel was accepted (the response, kept in ``task.cancel_response``, says
            so or, when no response comes, the status topic shows the goal canceling or canceled);
            False when the server refused it (e.g. the goal had ended).

        Raises:
            CommanderError: when the server answers none of the cancel requests.
        """
        task = self._task(task)
        if not task.accepted:
            return False
        statuses = self._senders[task.action].statuses

        def canceling() -> bool:
            return statuses.get(task.goal_key) in (GoalStatus.STATUS_CANCELING,
                                                   GoalStatus.STATUS_CANCELED)

        for _ in range(self.attempts):
            future = task.handle.cancel_goal_async()
            if self._spin_wait(future.done, self.attempt_timeout):
                task.cancel_response = future.result()
                return task.cancel_response.return_code == CancelGoal.Response.ERROR_NONE
            future.cancel()
            if canceling() or statuses.get(task.goal_key) in _TERMINAL:
                return canceling()
        raise CommanderError(f'{task.action} answered none of {self.attempts} cancel requests')
