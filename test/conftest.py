"""
Shared pytest setup of rcerrt_ros: an isolated ROS 2 environment and node fixtures.

Fixtures:
    ros_domain_id: The DDS domain id of this test run.
    start_node: Starts installed console scripts (or any command) as subprocesses under
        :class:`ros_harness.NodeProcess`; every process is reaped at teardown, and a failing
        test's report shows each process's output.
    ros_context: An rclpy Context of its own, initialised and shut down around the test.
    ros_node: An rclpy node in that context.
    commander: A :class:`rcerrt_ros.commander.RcerrtCommander` in that context (a node too: test
        modules that drive goals use it as their ``ros_node``).
    colcon_install: The install base of a colcon build of this repository, started in the
        background once the tests are collected (``colcon_build.py``).

The environment is made safe before any test imports rclpy: unless set already (``make
test`` sets them), ``ROS_DOMAIN_ID`` is a free domain id and ``ROS_AUTOMATIC_DISCOVERY_RANGE``
is ``LOCALHOST``; ``AMENT_PREFIX_PATH`` defaults to this interpreter's prefix (the venv), and
``ROS_PYTHON_CHECK_FIELDS=1`` makes message classes check every field assignment.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
import itertools
import os
from pathlib import Path
import signal
import sys
from typing import Any, TYPE_CHECKING

from colcon_build import ColconBuild
import pytest
from rcerrt_ros.testing import ros_harness

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.node import Node

_node_names = itertools.count()
_colcon_build = pytest.StashKey[ColconBuild]()


def pytest_configure(config: pytest.Config) -> None:
    """Isolate this run's DDS traffic and register the markers."""
    if not os.environ.get('ROS_DOMAIN_ID'):
        os.environ['ROS_DOMAIN_ID'] = str(ros_harness.pick_free_domain_id())
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.pop('ROS_LOCALHOST_ONLY', None)
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    # Generated message classes check field types and sizes on assignment (off by default
    # in Jazzy); read when a message module is imported, and inherited by started nodes.
    os.environ.setdefault('ROS_PYTHON_CHECK_FIELDS', '1')
    config.addinivalue_line('markers',
                            'slow: takes long (e.g. a colcon build); -m "not slow" skips it')
    # A SIGTERM (e.g. a CI timeout) interrupts the run like Ctrl-C, so that fixtures tear
    # down and started nodes are reaped instead of being left behind.
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _interrupt)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f'signal {signum}')


def pytest_report_header(config: pytest.Config) -> list[str]:
    """Show the ROS environment of the run in pytest's header."""
    return [
        f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID')} "
        f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE')} "
        f"AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH')}"
    ]


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    """Attach the output of every process a failing test started to its report."""
    outcome = yield
    report = outcome.get_result()
    if report.failed:
        for process in getattr(item, '_rcerrt_processes', []):
            report.sections.append((f'process {process.name}', process.describe()))


@pytest.fixture(scope='session')
def ros_domain_id() -> int:
    """Return the DDS domain id of this test run."""
    return int(os.environ['ROS_DOMAIN_ID'])


@pytest.fixture
def start_node(
    request: pytest.FixtureRequest, tmp_path: Path
) -> Iterator[Callable[..., ros_harness.NodeProcess]]:
    """
    Start processes under test; all of them are reaped at teardown, pass or fail.

    Yields a function ``start_node(executable=None, *args, ros_args=(), package='rcerrt_ros',
    name=None, command=None, env=None)``: with ``command`` it runs that command line,
    otherwise the installed console script ``executable`` of ``package`` with ``args`` and
    ``--ros-args ros_args``. It returns the started :class:`ros_harness.NodeProcess`, whose
    output goes to ``<tmp_path>/<name>.log``; ``env`` replaces :func:`ros_harness.ros_env`.
    """
    processes: list[ros_harness.NodeProcess] = []
    request.node._rcerrt_processes = processes

    def start(
        executable: str | None = None,
        *args: str,
        ros_args: Sequence[str] = (),
        package: str = ros_harness.DEFAULT_PACKAGE,
        name: str | None = None,
        command: Sequence[str] | None = None,
        env: dict[str, str] | None = None,
    ) -> ros_harness.NodeProcess:
        if command is None and executable is None:
            raise TypeError('start_node needs an executable name or a command')
        name = name or f'{executable or Path(command[0]).name}-{len(processes)}'
        if command is not None:
            process = ros_harness.NodeProcess(command, tmp_path / f'{name}.log', name=name,
                                              env=env)
        else:
            process = ros_harness.NodeProcess.for_executable(
                executable, args, log_dir=tmp_path, package=package, ros_args=ros_args,
                name=name, env=env)
        processes.append(process)
        return process.start()

    try:
        yield start
    finally:
        errors = []
        for process in reversed(processes):
            try:
                process.stop()
            except ros_harness.NodeProcessError as error:
                errors.append(str(error))
        if errors:
            pytest.fail('\n'.join(errors))


@pytest.fixture
def ros_context() -> Iterator[Context]:
    """Yield an initialised rclpy Context of the test's own, shut down afterwards."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def ros_node(ros_context: Context) -> Iterator[Node]:
    """Yield an rclpy node in :func:`ros_context`, destroyed afterwards."""
    import rclpy

    node = rclpy.create_node(f'rcerrt_test_{os.getpid()}_{next(_node_names)}', context=ros_context)
    try:
        yield node
    finally:
        node.destroy_node()


@pytest.fixture
def commander(ros_context: Context) -> Iterator[Any]:
    """Yield a RcerrtCommander in :func:`ros_context`, destroyed afterwards."""
    from rcerrt_ros.commander import RcerrtCommander

    node = RcerrtCommander(f'rcerrt_test_{os.getpid()}_{next(_node_names)}', context=ros_context)
    try:
        yield node
    finally:
        node.destroy_node()


def pytest_collection_modifyitems(config: pytest.Config, items: list[Any]) -> None:
    """Run the slow tests last, so quick failures show first."""
    items.sort(key=lambda item: item.get_closest_marker('slow') is not None)


def pytest_collection_finish(session: pytest.Session) -> None:
    """Start the colcon build in the background when a selected test needs it."""
    if session.config.option.collectonly:
        return
    if any('colcon_install' in getattr(item, 'fixturenames', ()) for item in session.items):
        session.config.stash[_colcon_build] = ColconBuild().start()


def pytest_unconfigure(config: pytest.Config) -> None:
    """Stop the colcon build, should the run end before it, and remove its directory."""
    build = config.stash.get(_colcon_build, None)
    if build is not None:
        build.stop()


@pytest.fixture(scope='session')
def colcon_install(request: pytest.FixtureRequest) -> Path:
    """
    Return the install base of the colcon build of this repository (see colcon_build.py).

    :func:`pytest_collection_finish` started the build, as this fixture was requested.
    """
    return request.config.stash[_colcon_build].wait()


@pytest.fixture(scope='module')
def scenario() -> Any:
    """Return the default scenario, ``config/grasp.yaml`` (one per test module)."""
    from rcerrt_ros.planning.scenario import load_scenario
    return load_scenario(str(Path(__file__).resolve().parents[1] / 'config' / 'grasp.yaml'))


@pytest.fixture(scope='module')
def model(scenario: Any) -> Any:
    """Return the contact model of :func:`scenario` (one per test module)."""
    from rcerrt_ros.planning.contact import ContactModel
    return ContactModel(scenario)
