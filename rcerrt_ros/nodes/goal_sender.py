"""
Sending an action goal so that a lost goal response is not taken for a refusal.

Why: with Fast DDS a server can take a request before its response writer has matched the
client's response reader. Discovery runs on each side on its own, and ``wait_for_server`` /
``server_is_ready`` only tell that the *client* has matched the server's endpoints. The server's
``rmw_send_response`` then waits the writer's ``max_blocking_time`` (100 ms) for the match and
drops the response ("failed to send response (timeout): client will not receive response";
rclpy's action server logs "Failed to send goal response"), although it took the goal and runs
it. The client waits in vain and would report a failure while the goal executes.

How: the goal carries a UUID chosen here. Its acceptance shows either in the goal response or on
the action's status topic (``<action>/_action/status``, reliable and transient local: a reader
that matches late still gets the latest status list, which holds every goal the server keeps).
Without either within the attempt timeout, the same goal is sent again with the same UUID.
rclpy's action server answers a UUID it already holds with ``accepted = False`` and does not run
the goal twice, so resending is idempotent; the status topic then tells that answer apart from a
real refusal.

The result (:meth:`GoalSender.wait_result`) is asked for the same way: a result request is safe
to repeat, so it is asked again when the status topic shows the goal ended but no answer came.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import threading
import time
from typing import Any
import uuid

from action_msgs.msg import GoalStatus, GoalStatusArray
from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.qos import qos_profile_action_status_default
from unique_identifier_msgs.msg import UUID

#: [s] wait for a goal response after the status topic has shown the goal.
STATUS_GRACE = 0.5
#: Goal states after which a goal changes no more.
_TERMINAL = (GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_ABORTED, GoalStatus.STATUS_CANCELED)


@dataclass(frozen=True)
class SendOutcome:
    """
    What became of a goal.

    Attributes:
        accepted: The server took the goal.
        detail: How that is known, or why not: for logs and error messages.
        attempts: Goal requests sent (1 unless responses went missing).
        handle: The goal's handle when accepted (made here when only the status topic told the
            acceptance), else None.
        refused: The server answered and refused the goal (False when it was missing or silent).
    """

    accepted: bool
    detail: str
    attempts: int
    handle: ClientGoalHandle | None = None
    refused: bool = False


class GoalSender:
    """
    An action client that confirms a goal's acceptance through the status topic when needed.

    Args:
        node: The node that owns the client.
        action_type: The action type, e.g. ``rcerrt_msgs.action.ExecutePlan``.
        name: The action name, e.g. ``/executor/execute_plan``.
        callback_group: Group of the client and of the status subscription; :meth:`send` blocks,
            so call it from a callback of another group (or another thread) of a multi-threaded
            executor, or pass ``wait``.
        wait: ``wait(condition, timeout) -> bool`` that makes the node's callbacks run until
            ``condition()`` holds or the timeout passes (e.g. by spinning the node on the calling
            thread); default: waits for the callbacks of another thread.
    """

    def __init__(self, node: Node, action_type: Any, name: str,
                 callback_group: CallbackGroup | None = None,
                 wait: Callable[[Callable[[], bool], float], bool] | None = None) -> None:
        self.name = name
        self.action_type = action_type
        self.client = ActionClient(node, action_type, name, callback_group=callback_group)
        self.statuses: dict[bytes, int] = {}
        self._changed = threading.Condition()
        self._spin_wait = wait
        self._status = node.create_subscription(GoalStatusArray, f'{name}/_action/status',
                                                self._on_status, qos_profile_action_status_default,
                                                callback_group=callback_group)

    def _on_status(self, message: GoalStatusArray) -> None:
        with self._changed:
            self.statuses.update((bytes(status.goal_info.goal_id.uuid), status.status)
                                 for status in message.status_list)
            self._changed.notify_all()

    def _notify(self, _future: Any = None) -> None:
        with self._changed:
            self._changed.notify_all()

    def _wait(self, condition, timeout: float) -> bool:
        if self._spin_wait is not None:
            return bool(self._spin_wait(condition, timeout))
        with self._changed:
            return self._changed.wait_for(condition, timeout)

    def _handle(self, goal_id: UUID) -> ClientGoalHandle:
        """
        Return a handle of an accepted goal whose goal response went missing.

        The handle serves for its result and cancel.
        """
        response = self.action_type.Impl.SendGoalService.Response(accepted=True)
        return ClientGoalHandle(self.client, goal_id, response)

    def send(self, goal: Any, timeout: float, attempts: int = 3,
             feedback_callback: Callable[[Any], None] | None = None) -> SendOutcome:
        """
        Send ``goal`` and wait until it is known to be accepted or refused (blocking).

        Args:
            goal: The goal message.
            timeout: Seconds to wait for the server at first, and for an answer per attempt.
            attempts: Goal requests to send at most (the same UUID each time).
            feedback_callback: Called with each feedback message of the goal.

        Returns:
            The outcome; ``accepted`` False also when the server is missing or never answers.
        """
        ready = (self._wait(self.client.server_is_ready, timeout) if self._spin_wait is not None
                 else self.client.wait_for_server(timeout_sec=timeout))
        if not ready:
            return SendOutcome(False, f'action server {self.name} is not available', 0)
        goal_id = UUID(uuid=list(uuid.uuid4().bytes))
        key = bytes(goal_id.uuid)
        for attempt in range(1, attempts + 1):
            future = self.client.send_goal_async(goal, feedback_callback=feedback_callback,
                                                 goal_uuid=goal_id)
            future.add_done_callback(self._notify)
            self._wait(lambda: key in self.statuses or future.done(), timeout)
            if key in self.statuses and not future.done():
                # The status can overtake the goal response: give the response a moment.
                self._wait(future.done, min(timeout, STATUS_GRACE))
            if future.done() and future.result().accepted:
                return SendOutcome(True, 'accepted', attempt, future.result())
            if key in self.statuses:
                if not future.done():
                    future.cancel()  # forget the request whose response went missing
                return SendOutcome(True, 'accepted (seen on the status topic)', attempt,
                                   self._handle(goal_id))
            if not future.done():
                future.cancel()
                continue
            if attempt == 1:
                return SendOutcome(False, f'{self.name} refused the goal', attempt, refused=True)
            # A resent UUID that the server may hold already: its status decides.
            if self._wait(lambda: key in self.statuses, timeout):
                return SendOutcome(True, 'accepted (seen on the status topic after a resend)',
                                   attempt,
                                   self._handle(goal_id))
            return SendOutcome(False, f'{self.name} refused the goal', attempt, refused=True)
        return SendOutcome(False, f'{self.name} did not answer {attempts} goal requests within '
                           f'{timeout:.1f} s each',
                           attempts)

    def wait_result(self, handle: ClientGoalHandle, timeout: float, cancel: Callable[[], bool],
                    stop: Callable[[], bool]) -> tuple[Any | None, str]:
        """
        Wait for the result of an accepted goal (blocking), canceling it once ``cancel()`` says so.

        Args:
            handle: The goal (:attr:`SendOutcome.handle`).
            timeout: Seconds the server may be missing from the graph before the wait fails, and
                seconds after the status topic shows the goal ended before its result is asked
                again.
            cancel: Polled; once true, a cancel request is sent for the goal (once).
            stop: Polled; once true, the wait ends without a result.

        Returns:
            ``(response, '')`` with the GetResult response (``status`` and ``result``), or
            ``(None, reason)``.
        """
        key = bytes(handle.goal_id.uuid)
        future = handle.get_result_async()
        future.add_done_callback(self._notify)
        canceled, missing_since, ended_since = False, None, None
        while not future.done():
            if stop():
                return None, 'the wait for the result was stopped'
            if cancel() and not canceled:
                handle.cancel_goal_async().add_done_callback(self._notify)
                canceled = True
            now = time.monotonic()
            missing_since = None if self.client.server_is_ready() else (missing_since or now)
            if missing_since is not None and now - missing_since > timeout:
                return None, f'{self.name} went away before the goal ended'
            ended_since = (ended_since or now) if self.statuses.get(key) in _TERMINAL else None
            if ended_since is not None and now - ended_since > timeout:
                future = handle.get_result_async()  # the answer went missing: ask again
                future.add_done_callback(self._notify)
                ended_since = now
            self._wait(future.done, 0.1)
        return future.result(), ''
