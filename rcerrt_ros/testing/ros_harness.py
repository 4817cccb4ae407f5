"""
Run ROS 2 node executables as subprocesses in tests, and talk to them over DDS.

The pieces, used by ``test/conftest.py`` (fixtures ``start_node``, ``ros_context``,
``ros_node``) and usable on their own:

- :func:`pick_free_domain_id` (from :mod:`rcerrt_ros.dds_domain`): a DDS domain id in 1..101
  that no local participant uses.
- :func:`ros_env`: the environment of an isolated run (domain id, localhost-only discovery,
  the ament prefix path).
- :class:`NodeProcess`: a subprocess in its own process group with its output in a file;
  :meth:`NodeProcess.stop` reaps the whole group (SIGINT, then SIGTERM, then SIGKILL), and
  the context manager does so even when the test fails.
- :func:`wait_for_service`, :func:`wait_for_action_server`, :func:`wait_for_topic`,
  :func:`wait_for_message`, :func:`call_service`, :func:`spin_until`: bounded waits that
  poll a condition (never a fixed sleep) and fail fast, with the node's output, when the
  process under test has died.
- :func:`spin_until_answered`: a request that is safe to repeat, asked again when its answer
  does not come (``call_service(attempts=...)`` and the ``warm_up`` argument of
  :func:`wait_for_service` use it).

Action goals are sent through :class:`rcerrt_ros.commander.RcerrtCommander` (the ``commander``
fixture), which handles lost responses of the action's services itself.

Lost first responses (Fast DDS): a server can take a request from a client whose response
reader it has not matched yet. Discovery runs on each side on its own: ``wait_for_service``
and ``wait_for_action_server`` tell that the *client* has matched the server's endpoints, not
that the server has matched the client's. The server's ``rmw_send_response`` waits its writer's
``max_blocking_time`` (100 ms) for the match and then drops the response ("failed to send
response (timeout): client will not receive response"; an action server logs "Failed to send
goal response"). Once one response has reached a client, the server has matched it and later
responses arrive, so a client is warmed up with one request that is safe to repeat (the
``warm_up`` argument), or each such request is retried (``attempts``).

Run as ``python -m rcerrt_ros.testing.ros_harness pick-domain-id``, it prints a free domain id
(the Makefile uses it for ``make test``).
"""

from __future__ import annotations

import atexit
from collections.abc import Callable, Mapping, Sequence
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time
from typing import Any, TYPE_CHECKING
import weakref

from rcerrt_ros.dds_domain import pick_free_domain_id

if TYPE_CHECKING:
    from rclpy.action import ActionClient
    from rclpy.client import Client
    from rclpy.node import Node
    from rclpy.qos import QoSProfile

#: Default package whose executables :func:`find_executable` looks for.
DEFAULT_PACKAGE = 'rcerrt_ros'

_POLL_S = 0.05

# Every started NodeProcess, so that those still running when the interpreter exits (an
# interrupted test run) are reaped too.
_started: weakref.WeakSet[NodeProcess] = weakref.WeakSet()


class NodeProcessError(RuntimeError):
    """A process under test died or misbehaved; the message carries its output."""


def _live_group_members(pgid: int) -> list[int]:
    """
    Return the live (non-zombie) processes of process group ``pgid``, read from /proc.

    Zombies are left out: they are dead, and a container's init may never reap them.

    Args:
        pgid: Process group id.

    Returns:
        Process ids.
    """
    members: list[int] = []
    for entry in os.scandir('/proc'):
        if not entry.name.isdigit():
            continue
        try:
            stat = Path(entry.path, 'stat').read_text()
        except OSError:
            continue
        fields = stat[stat.rfind(')') + 2:].split()  # state ppid pgrp ...
        if len(fields) > 2 and int(fields[2]) == pgid and fields[0] not in ('Z', 'X'):
            members.append(int(entry.name))
    return members


def ament_prefix_path() -> str:
    """
    Return the ament prefix path for processes under test.

    Returns:
        ``AMENT_PREFIX_PATH`` if set, else the prefix of this interpreter (the venv).
    """
    return os.environ.get('AMENT_PREFIX_PATH') or sys.prefix


def ros_env(
    domain_id: int | None = None, extra: Mapping[str, str] | None = None
) -> dict[str, str]:
    """
    Build the environment of an isolated ROS 2 process.

    Args:
        domain_id: DDS domain id; default: ``ROS_DOMAIN_ID`` of this process, or a free one.
        extra: Variables to add or override.

    Returns:
        A copy of this process's environment with ``ROS_DOMAIN_ID``,
        ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, ``AMENT_PREFIX_PATH`` and unbuffered,
        uncoloured output set.
    """
    env = dict(os.environ)
    if domain_id is None:
        domain_id = int(env.get('ROS_DOMAIN_ID') or pick_free_domain_id())
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)  # deprecated; conflicts with the discovery range
    env.pop('ROS_STATIC_PEERS', None)
    env['AMENT_PREFIX_PATH'] = ament_prefix_path()
    env['PYTHONUNBUFFERED'] = '1'
    env['RCUTILS_COLORIZED_OUTPUT'] = '0'
    env['RCUTILS_LOGGING_BUFFERED_STREAM'] = '0'
    if extra:
        env.update(extra)
    return env


def find_executable(name: str, package: str = DEFAULT_PACKAGE) -> Path:
    """
    Find an installed console script of a package.

    Looks in this interpreter's ``bin`` (the venv route, ``pip install .``), then in
    ``<prefix>/lib/<package>/`` of every ``AMENT_PREFIX_PATH`` entry (the colcon route,
    where ``ros2 run`` looks).

    Args:
        name: Executable name, e.g. ``planner``.
        package: Package that installs it.

    Returns:
        The path of the executable.

    Raises:
        FileNotFoundError: If it is not installed in any of those places.
    """
    candidates = [Path(sys.prefix) / 'bin' / name]
    for prefix in ament_prefix_path().split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / 'lib' / package / name)
    for candidate in candidates:
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    searched = ', '.join(str(c) for c in candidates)
    raise FileNotFoundError(f'executable {name!r} of {package} not installed; searched {searched}')


class NodeProcess:
    """
    A process under test, in its own process group, with its output captured to a file.

    Use as a context manager, or call :meth:`start` and :meth:`stop`; :meth:`stop` is
    idempotent and always reaps the whole process group.

    Attributes:
        command: The command line.
        name: A short name for messages and the log file.
        log_path: File that receives the process's stdout and stderr.
        returncode: Exit status once stopped (negative: killed by that signal), else None.
        stopped_by: How it ended: 'exited' (before stop), 'SIGINT', 'SIGTERM' or 'SIGKILL'.
    """

    def __init__(
        self,
        command: Sequence[str],
        log_path: Path | str,
        *,
        name: str | None = None,
        env: Mapping[str, str] | None = None,
        cwd: Path | str | None = None,
    ) -> None:
        """
        Prepare (not start) a process.

        Args:
            command: Program and arguments.
            log_path: File for its output (created, parent folders too).
            name: Short name; default: the program's file name.
            env: Full environment; default: :func:`ros_env`.
            cwd: Working directory; default: this process's.
        """
        self.command = [str(part) for part in command]
        self.name = name or Path(self.command[0]).name
        self.log_path = Path(log_path)
        self.env = dict(env) if env is not None else ros_env()
        self.cwd = cwd
        self.returncode: int | None = None
        self.stopped_by: str | None = None
        self._popen: subprocess.Popen[bytes] | None = None
        self._pgid: int | None = None
        self._reaped = False  # the whole group is gone: never signal its id again

    @classmethod
    def for_executable(
        cls,
        executable: str,
        args: Sequence[str] = (),
        *,
        log_dir: Path | str,
        package: str = DEFAULT_PACKAGE,
        ros_args: Sequence[str] = (),
        name: str | None = None,
        env: Mapping[str, str] | None = None,
    ) -> NodeProcess:
        """
        Prepare an installed console script, e.g. ``planner``.

        Args:
            executable: Console script name.
            args: Arguments before ``--ros-args``.
            log_dir: Folder for the log file ``<name>.log``.
            package: Package that installs the executable.
            ros_args: Arguments after ``--ros-args`` (e.g. ``['-p', 'seed:=3']``).
            name: Short name; default: the executable name.
            env: Full environment; default: :func:`ros_env`.

        Returns:
            The prepared (not started) process.
        """
        command = [str(find_executable(executable, package)), *args]
        if ros_args:
            command += ['--ros-args', *ros_args]
        name = name or executable
        return cls(command, Path(log_dir) / f'{name}.log', name=name, env=env)

    @property
    def pid(self) -> int:
        """Process id of the started process (also its process group id)."""
        if self._popen is None:
            raise NodeProcessError(f'{self.name} was not started')
        return self._popen.pid

    def start(self) -> NodeProcess:
        """
        Start the process in a new session (so a new process group).

        Returns:
            self.
        """
        if self._popen is not None:
            raise NodeProcessError(f'{self.name} was already started')
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.log_path, 'ab') as log:
            self._popen = subprocess.Popen(
                self.command,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                env=self.env,
                cwd=self.cwd,
                start_new_session=True,
            )
        self._pgid = self._popen.pid
        _started.add(self)
        return self

    def is_running(self) -> bool:
        """Tell whether the main process is still running."""
        return self._popen is not None and self._popen.poll() is None

    def group_members(self) -> list[int]:
        """
        Return the ids of the live (non-zombie) processes of the process group.

        Returns:
            Process ids, the main process included while it runs.
        """
        if self._pgid is None or self._reaped:
            return []
        return _live_group_members(self._pgid)

    def group_alive(self) -> bool:
        """Tell whether any live process of the process group is left."""
        return bool(self.group_members())

    def output(self) -> str:
        """Return everything the process has written so far."""
        try:
            return self.log_path.read_text(errors='replace')
        except FileNotFoundError:
            return ''

    def tail(self, lines: int = 40) -> str:
        """Return the last ``lines`` lines of the output."""
        return '\n'.join(self.output().splitlines()[-lines:])

    def describe(self) -> str:
        """Return a one-line state plus the tail of the output, for failure messages."""
        if self._popen is None:
            state = 'not started'
        elif self.is_running():
            state = f'running (pid {self.pid})'
        else:
            state = f'exited with {self._popen.returncode}'
        return f'{self.name}: {state}; log {self.log_path}:\n{self.tail()}'

    def check_running(self) -> None:
        """
        Raise if the process is not running.

        Raises:
            NodeProcessError: With the output, if it has exited or was never started.
        """
        if not self.is_running():
            raise NodeProcessError(f'process died: {self.describe()}')

    def wait_for_output(self, pattern: str | re.Pattern[str],
                        timeout: float = 10.0) -> re.Match[str]:
        """
        Wait until the output matches a regular expression.

        Args:
            pattern: Regular expression searched in the whole output.
            timeout: Seconds to wait at most.

        Returns:
            The match.

        Raises:
            TimeoutError: If it does not match in time.
            NodeProcessError: If the process exits first without having matched.
        """
        regex = re.compile(pattern) if isinstance(pattern, str) else pattern
        deadline = time.monotonic() + timeout
        while True:
            match = regex.search(self.output())
            if match:
                return match
            if not self.is_running():
                raise NodeProcessError(
                    f'exited before printing {regex.pattern!r}: {self.describe()}')
            if time.monotonic() >= deadline:
                raise TimeoutError(f'no {regex.pattern!r} within {timeout} s: {self.describe()}')
            time.sleep(_POLL_S)

    def _wait_group(self, timeout: float) -> bool:
        """Reap the main process and wait until the whole group is gone, or the timeout."""
        assert self._popen is not None
        deadline = time.monotonic() + timeout
        while True:
            self._popen.poll()  # reaps the main process once it exits
            if self._popen.returncode is not None and not self.group_alive():
                self._reaped = True
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(_POLL_S)

    def _signal_group(self, sig: signal.Signals) -> None:
        assert self._pgid is not None
        if self._reaped:
            return
        try:
            os.killpg(self._pgid, sig)
        except ProcessLookupError:
            pass

    def stop(self, sigint_timeout: float = 10.0, sigterm_timeout: float = 5.0) -> int | None:
        """
        Stop and reap the process and every process left in its group.

        Sends SIGINT to the group (a ROS node shuts down cleanly), then SIGTERM, then
        SIGKILL, each only if the group outlives the previous one's timeout. Idempotent.

        Args:
            sigint_timeout: Seconds to wait after SIGINT.
            sigterm_timeout: Seconds to wait after SIGTERM.

        Returns:
            The exit status of the main process (negative: the signal that killed it), or
            None if it was never started.

        Raises:
            NodeProcessError: If processes of the group survive even SIGKILL.
        """
        if self._popen is None:
            return None
        if self._reaped:
            return self.returncode
        if self._popen.poll() is not None and self.stopped_by is None:
            self.stopped_by = 'exited'
        steps = (
            (signal.SIGINT, sigint_timeout),
            (signal.SIGTERM, sigterm_timeout),
            (signal.SIGKILL, 10.0),
        )
        for sig, timeout in steps:
            if self._wait_group(0.0):
                break
            main_was_running = self._popen.poll() is None
            self._signal_group(sig)
            done = self._wait_group(timeout)
            if main_was_running and self._popen.returncode is not None and self.stopped_by is None:
                self.stopped_by = sig.name
            if done:
                break
        self.returncode = self._popen.wait()
        if self.group_alive():
            raise NodeProcessError(
                f'{self.name}: processes {self.group_members()} survived SIGKILL')
        return self.returncode

    def __enter__(self) -> NodeProcess:
        """Start the process."""
        return self.start()

    def __exit__(self, *exc_info: object) -> None:
        """Stop and reap it, whatever happened in the block."""
        self.stop()


@atexit.register
def _reap_leftovers() -> None:
    """Stop every process that is still running when the interpreter exits."""
    for process in list(_started):
        try:
            process.stop(sigint_timeout=2.0, sigterm_timeout=1.0)
        except NodeProcessError:
            pass


def package_share(relative: str = '', package: str = DEFAULT_PACKAGE) -> Path:
    """
    Return a path in the installed share folder of a package.

    Args:
        relative: Path inside the share folder, e.g. ``config/grasp.yaml``.
        package: Package name.

    Returns:
        ``<share>/<package>/<relative>`` as the ament index finds it.
    """
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(package)) / relative


def _deadline_loop(
    condition: Callable[[], Any],
    timeout: float,
    what: str,
    process: NodeProcess | None,
    step: Callable[[float], None] | None = None,
) -> Any:
    """
    Evaluate ``condition`` until it is truthy, the timeout passes, or ``process`` dies.

    Args:
        condition: Returns a truthy value when done.
        timeout: Seconds to wait at most.
        what: Description for the error message.
        process: Process under test, checked for liveness between tries.
        step: Waits at most the given seconds between tries (e.g. spins a node); default
            sleeps briefly.

    Returns:
        The first truthy value of ``condition``.

    Raises:
        TimeoutError: If the condition does not hold in time.
        NodeProcessError: If the process dies first.
    """
    deadline = time.monotonic() + timeout
    while True:
        result = condition()
        if result:
            return result
        if process is not None:
            process.check_running()
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            detail = f'\n{process.describe()}' if process is not None else ''
            raise TimeoutError(f'{what} not within {timeout} s{detail}')
        if step is None:
            time.sleep(min(_POLL_S, remaining))
        else:
            step(min(0.1, remaining))


def wait_for_service(
    node: Node,
    client: Client,
    timeout: float = 20.0,
    process: NodeProcess | None = None,
    warm_up: Any = None,
    attempts: int = 5,
    attempt_timeout: float = 5.0,
) -> Any:
    """
    Wait until a service server for ``client`` is discovered (and, optionally, answers).

    Args:
        node: The node that owns the client (spun for the warm-up).
        client: An rclpy service client.
        timeout: Seconds to wait at most for the server.
        process: Process expected to offer the service; failing fast if it dies.
        warm_up: A request that is safe to repeat (e.g. a cheap invalid one): called until it
            is answered, so that the server has matched this client (see the module notes).
        attempts: Warm-up calls at most.
        attempt_timeout: Seconds to wait for the answer to each warm-up call.

    Returns:
        The warm-up response, or None without ``warm_up``.

    Raises:
        TimeoutError: If no server appears, or no warm-up answer comes, in time.
        NodeProcessError: If ``process`` dies first.
    """
    _deadline_loop(
        client.service_is_ready,
        timeout,
        f'service {client.srv_name} (seen from {node.get_fully_qualified_name()})',
        process,
    )
    if warm_up is None:
        return None
    return call_service(node, client, warm_up, attempt_timeout, process, attempts=attempts)


def wait_for_action_server(
    node: Node,
    client: ActionClient,
    timeout: float = 20.0,
    process: NodeProcess | None = None,
) -> None:
    """
    Wait until an action server for ``client`` is discovered.

    Tests that send goals do so through :class:`rcerrt_ros.commander.RcerrtCommander` (the
    ``commander`` fixture), which confirms a goal on the action's status topic and asks again
    for a result or a cancel whose response went missing (see the module notes).

    Args:
        node: The node that owns the client.
        client: An rclpy action client.
        timeout: Seconds to wait at most for the server.
        process: Process expected to offer the action; failing fast if it dies.

    Raises:
        TimeoutError: If no server appears in time.
        NodeProcessError: If ``process`` dies first.
    """
    name = getattr(client, '_action_name', '?')
    _deadline_loop(
        client.server_is_ready,
        timeout,
        f'action server {name} (seen from {node.get_fully_qualified_name()})',
        process,
    )


def wait_for_topic(
    node: Node,
    topic: str,
    timeout: float = 20.0,
    process: NodeProcess | None = None,
    min_publishers: int = 1,
) -> list[str]:
    """
    Wait until ``topic`` has at least ``min_publishers`` publishers in the ROS graph.

    Args:
        node: A node whose graph view is used.
        topic: Fully qualified topic name, e.g. ``/rcerrt/plan``.
        timeout: Seconds to wait at most.
        process: Process expected to publish; failing fast if it dies.
        min_publishers: Publishers needed.

    Returns:
        The message type names of the topic.

    Raises:
        TimeoutError: If the publishers do not appear in time.
        NodeProcessError: If ``process`` dies first.
    """
    def ready() -> list[str] | None:
        if node.count_publishers(topic) < min_publishers:
            return None
        types = dict(node.get_topic_names_and_types()).get(topic)
        return list(types) if types else None

    return _deadline_loop(ready, timeout, f'{min_publishers} publisher(s) on {topic}', process)


def spin_until(
    node: Node,
    condition: Callable[[], Any],
    timeout: float = 20.0,
    process: NodeProcess | None = None,
    what: str = 'condition',
) -> Any:
    """
    Spin ``node`` (in its own context) until ``condition`` is truthy.

    Args:
        node: Node to spin; its callbacks run on this thread.
        condition: Returns a truthy value when done.
        timeout: Seconds to wait at most.
        process: Process under test; failing fast if it dies.
        what: Description for the error message.

    Returns:
        The first truthy value of ``condition``.

    Raises:
        TimeoutError: If the condition does not hold in time.
        NodeProcessError: If ``process`` dies first.
    """
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        return _deadline_loop(
            condition, timeout, what, process, step=lambda s: executor.spin_once(timeout_sec=s)
        )
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)


def spin_until_answered(
    node: Node,
    ask: Callable[[], Any],
    timeout: float,
    process: NodeProcess | None = None,
    attempts: int = 1,
    what: str = 'answer',
    forget: Callable[[Any], None] | None = None,
) -> Any:
    """
    Ask (``ask()`` returns a future) and spin ``node`` until answered, asking again on a timeout.

    Only for requests that are safe to repeat: a request whose answer went missing may still
    have been carried out (see the module notes).

    Args:
        node: The node that owns the client.
        ask: Sends the request and returns its future.
        timeout: Seconds to wait per attempt.
        process: Process serving the request; failing fast if it dies.
        attempts: Requests to send at most.
        what: Description for the error message.
        forget: Called with an unanswered future before asking again or giving up (e.g. a
            service client's ``remove_pending_request``); default: the future is cancelled.

    Returns:
        The result of the first future that is done.

    Raises:
        TimeoutError: If no attempt is answered in time.
        NodeProcessError: If ``process`` dies first.
    """
    for attempt in range(1, attempts + 1):
        future = ask()
        try:
            spin_until(node, future.done, timeout, process,
                       what=f'{what} (attempt {attempt} of {attempts})')
        except TimeoutError:
            (forget or (lambda unanswered: unanswered.cancel()))(future)
            if attempt == attempts:
                raise
            continue
        except BaseException:
            (forget or (lambda unanswered: unanswered.cancel()))(future)
            raise
        return future.result()
    raise ValueError(f'attempts must be >= 1, got {attempts}')


def call_service(
    node: Node,
    client: Client,
    request: Any,
    timeout: float = 30.0,
    process: NodeProcess | None = None,
    attempts: int = 1,
) -> Any:
    """
    Call a service and wait for the response, spinning ``node``.

    Args:
        node: The node that owns the client.
        client: An rclpy service client whose server is ready.
        request: The request message.
        timeout: Seconds to wait for the response at most (per attempt).
        process: Process serving the call; failing fast if it dies.
        attempts: Calls at most: more than 1 only for requests that are safe to repeat (the
            first responses to a new client can be lost, see the module notes).

    Returns:
        The response message.

    Raises:
        TimeoutError: If no response arrives in time.
        NodeProcessError: If ``process`` dies first.
    """
    return spin_until_answered(node, lambda: client.call_async(request), timeout, process,
                               attempts, f'response of {client.srv_name}',
                               forget=client.remove_pending_request)


def wait_for_message(
    node: Node,
    msg_type: type,
    topic: str,
    timeout: float = 20.0,
    process: NodeProcess | None = None,
    qos: QoSProfile | int = 10,
    predicate: Callable[[Any], bool] | None = None,
) -> Any:
    """
    Subscribe to ``topic`` and wait for a message (that satisfies ``predicate``).

    Args:
        node: Node to subscribe with and spin.
        msg_type: Message class, e.g. ``std_msgs.msg.String``.
        topic: Topic name.
        timeout: Seconds to wait at most.
        process: Process expected to publish; failing fast if it dies.
        qos: QoS profile or history depth (match the publisher, e.g. latched topics need
            transient local durability).
        predicate: Accepts a message; default: any message.

    Returns:
        The first message received that satisfies ``predicate``.

    Raises:
        TimeoutError: If none arrives in time.
        NodeProcessError: If ``process`` dies first.
    """
    received: list[Any] = []

    def on_message(msg: Any) -> None:
        if not received and (predicate is None or predicate(msg)):
            received.append(msg)

    subscription = node.create_subscription(msg_type, topic, on_message, qos)
    try:
        spin_until(node, lambda: received, timeout, process, what=f'message on {topic}')
    finally:
        node.destroy_subscription(subscription)
    return received[0]


def main(argv: Sequence[str]) -> int:
    """
    Command line: ``pick-domain-id`` prints a free DDS domain id.

    Args:
        argv: Arguments after the program name.

    Returns:
        The exit status.
    """
    if list(argv) == ['pick-domain-id']:
        sys.stdout.write(f'{pick_free_domain_id()}\n')
        return 0
    sys.stderr.write('usage: python -m rcerrt_ros.testing.ros_harness pick-domain-id\n')
    return 2


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
