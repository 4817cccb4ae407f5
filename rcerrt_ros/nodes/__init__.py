"""ROS 2 nodes: thin translators between messages and the ROS-free core."""

from __future__ import annotations

from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node

from rcerrt_ros.exceptions import RcerrtError

#: The one fixed frame of every pose, twist, plan and RViz marker the nodes publish.
WORLD_FRAME = 'world'


def spin_node(make_node: Callable[[], Node], make_executor: Callable[[], Executor], name: str,
              args: list[str] | None = None) -> None:
    """The ``main()`` of every node: init, create, spin until Ctrl-C or shutdown, clean up.

    Args:
        make_node: Creates the node (after ``rclpy.init``). A bad start-up value ends the process
            with a one-line fatal log and exit 1, no traceback: an :class:`RcerrtError` (a value
            the node's own checks refuse, an unknown scenario) or an rclpy
            :class:`~rclpy.exceptions.ParameterException` (an override outside its descriptor's
            range or of the wrong type, e.g. ``-p workers:=0``).
        make_executor: Creates the executor to spin on.
        name: Logger name for start-up errors.
        args: Command-line arguments for ``rclpy.init``.
    """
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
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
