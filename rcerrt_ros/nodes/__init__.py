"""ROS 2 nodes: thin translators between messages and the ROS-free core."""

from __future__ import annotations

import signal
import threading
import time
import traceback
from typing import Callable

from rcerrt_ros.exceptions import RcerrtError
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: A latched topic (transient local, reliable, depth 1): late subscribers get the last message.
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: How long a shutdown waits for callbacks still running on an executor's threads [s].
SHUTDOWN_GRACE = 5.0


def load_model_solve(node: Node) -> None:
    """
    Load the planner model's compiled friction solve at a node's start-up; log where it is not.

    So that no plan or replanning belief waits for numba's import or a compile. Imported here:
    gripper_sim, which never runs the model, does not load the planner's modules.
    """
    from rcerrt_ros.planning.projection import load_compiled_solve

    if not load_compiled_solve():
        node.get_logger().info('planner model: friction solved in numpy (numba not in use)')


def report_defect(node: Node, what: str, error: BaseException, prefix: str = '') -> str:
    """
    Log an unexpected error (a defect) with its traceback; return its one-line message.

    Call it in the ``except`` block, where the traceback is current.

    Args:
        node: The node whose logger reports it.
        what: What failed, e.g. ``planning``.
        error: The exception.
        prefix: Put before the message in the log, e.g. the run's label.

    Returns:
        ``"<what> failed: <type>: <error>"``, for the result's ``error_msg``.
    """
    message = f'{what} failed: {type(error).__name__}: {error}'
    node.get_logger().error(f'{prefix}{message}\n{traceback.format_exc()}')
    return message


def finish_callbacks(executor: Executor, timeout: float = SHUTDOWN_GRACE) -> None:
    """
    Wait until the callbacks still running on a multi-threaded executor's threads have ended.

    Why: after Ctrl-C the spin loop stops checking the callbacks it handed to its threads, and
    rclpy's ``Executor.shutdown`` does not wait for them. A callback that then meets the node
    being destroyed fails with "cannot use Destroyable because destruction was requested", and
    rclpy prints "The following exception was never retrieved" when its task is collected. So
    the node is destroyed only after they have ended, and their outcome is taken here: a callback
    cut short by the shutdown is part of shutting down, not a failure. A single-threaded executor
    runs its callbacks on the spinning thread and has none left.

    Args:
        executor: The executor that was spun.
        timeout: Seconds to wait at most for all of them.
    """
    deadline = time.monotonic() + timeout
    # MultiThreadedExecutor's handed-out callbacks
    for task in list(getattr(executor, '_futures', ())):
        while not task.done() and time.monotonic() < deadline:
            time.sleep(0.005)
        if task.done():
            task.exception()


def spin_node(make_node: Callable[[], Node], make_executor: Callable[[], Executor], name: str,
              args: list[str] | None = None) -> None:
    """
    Run a node as every ``main()`` does: init, create, spin until Ctrl-C or shutdown, clean up.

    Args:
        make_node: Creates the node (after ``rclpy.init``). A bad start-up value ends the process
            with a one-line fatal log and exit 1, no traceback: an :class:`RcerrtError` (a value
            the node's own checks refuse, an unknown scenario) or an rclpy
            :class:`~rclpy.exceptions.ParameterException` (an override outside its descriptor's
            range or of the wrong type, e.g. ``-p workers:=0``).
        make_executor: Creates the executor to spin on.
        name: Logger name for start-up errors.
        args: Command-line arguments for ``rclpy.init``.

    Ctrl-C: rclpy's signal handler shuts the context down, which ends ``rclpy.spin`` after its
    current wait; Python's own SIGINT handler is replaced by one that does nothing, so that no
    ``KeyboardInterrupt`` breaks into the executor between handing a callback to a thread and
    recording it (a callback that nobody checks then fails unseen against the node being
    destroyed: "The following exception was never retrieved: cannot use Destroyable"). A node
    with a ``cancel_work()`` method has it called when spinning ends, so that long callbacks
    (planning) end; the node is destroyed once the executor's callbacks have ended
    (:func:`finish_callbacks`).
    """
    previous = _quiet_sigint()
    rclpy.init(args=args)
    try:
        node = make_node()
    except (RcerrtError, ParameterException) as error:
        reason = ' '.join(str(error).split())
        rclpy.logging.get_logger(name).fatal(f'cannot start: {reason}')
        rclpy.try_shutdown()
        raise SystemExit(1) from error
    executor = make_executor()
    try:
        rclpy.spin(node, executor=executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # rclpy's SIGINT handler may shut the context down while the executor builds its wait
        # set (an RCLError): that is a shutdown, not a failure. Anything else is re-raised.
        if rclpy.ok():
            raise
    finally:
        cancel_work = getattr(node, 'cancel_work', None)
        if cancel_work is not None:
            cancel_work()
        finish_callbacks(executor)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


def _quiet_sigint():
    """
    Make Python's SIGINT handler a no-op and return the old one.

    This runs before ``rclpy.init``, which chains to the handler.

    Returns None (and changes nothing) off the main thread, where Python cannot set handlers.
    """
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGINT, lambda _signum, _frame: None)
