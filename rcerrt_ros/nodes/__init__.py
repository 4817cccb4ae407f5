"""ROS 2 nodes: thin translators between messages and the ROS-free core."""

from __future__ import annotations

from typing import Callable

import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node

from rcerrt_ros.exceptions import RcerrtError

#: The one fixed frame of every pose, twist, plan and RViz marker the nodes publish.
WORLD_FRAME = 'world'


def spin_node(make_node: Callable[[], Node], make_executor: Callable[[], Executor], name: str,
              args: list[str] | None = None) -> None:
    """The ``main()`` of every node: init, create, spin until Ctrl-C or shutdown, clean up.

    Args:
        make_node: Creates the node (after ``rclpy.init``); an :class:`RcerrtError` it raises
            (a bad parameter, an unknown scenario) ends the process with a fatal log and exit 1.
        make_executor: Creates the executor to spin on.
        name: Logger name for start-up errors.
        args: Command-line arguments for ``rclpy.init``.
    """
    rclpy.init(args=args)
    try:
        node = make_node()
    except RcerrtError as error:
        rclpy.logging.get_logger(name).fatal(f'cannot start: {error}')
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
