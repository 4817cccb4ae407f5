"""
Self-tests of rcerrt_ros.testing.ros_harness with tiny rclpy programs instead of our nodes.

A subprocess offering std_srvs/Trigger is started under the harness, called over DDS in this
run's domain, and must be gone (its whole process group) afterwards; the SIGINT -> SIGTERM
-> SIGKILL escalation, the reaping on a failing test body, and the domain id picker are
checked too.
"""

from __future__ import annotations

import os
from pathlib import Path
import re
import signal
import socket
import subprocess
import sys
import textwrap
import time

import pytest
from rcerrt_ros import dds_domain
from rcerrt_ros.testing import ros_harness

TRIGGER_SERVER = textwrap.dedent("""
    import sys
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from std_srvs.srv import Trigger

    def answer(request, response):
        response.success = True
        response.message = 'pong from domain %s' % sys.argv[1]
        return response

    rclpy.init()
    node = rclpy.create_node('harness_trigger_server')
    node.create_service(Trigger, '/harness/trigger', answer)
    print('serving', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # SIGINT may shut the context down while the executor builds its wait set (an
        # RCLError), as the nodes' spin_node knows: a shutdown, not a failure.
        if rclpy.ok():
            raise
    print('shut down cleanly', flush=True)
    rclpy.try_shutdown()
""")

# Ignores SIGINT and SIGTERM, and leaves a grandchild in its process group.
STUBBORN = textwrap.dedent("""
    import signal, subprocess, sys, time
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)'])
    print('child', child.pid, flush=True)
    while True:
        time.sleep(0.1)
""")


def _pid_alive(pid: int) -> bool:
    """Tell whether ``pid`` is a live (not zombie) process."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except FileNotFoundError:
        return False
    return stat[stat.rfind(')') + 2] not in 'ZX'


def test_trigger_service_over_dds(start_node, ros_node, ros_domain_id: int) -> None:
    from std_srvs.srv import Trigger

    server = start_node(
        'trigger_server', name='trigger_server',
        command=[sys.executable, '-c', TRIGGER_SERVER, str(ros_domain_id)])
    assert server.env['ROS_DOMAIN_ID'] == str(ros_domain_id)
    assert server.env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'

    client = ros_node.create_client(Trigger, '/harness/trigger')
    ros_harness.wait_for_service(ros_node, client, timeout=30.0, process=server)
    # The first response to a new client can be lost with Fast DDS (seen here once: "failed to
    # send response (timeout)"); the ping is safe to repeat.
    response = ros_harness.call_service(ros_node, client, Trigger.Request(), timeout=10.0,
                                        process=server,
                                        attempts=3)
    assert response.success
    assert response.message == f'pong from domain {ros_domain_id}'

    pid = server.pid
    assert server.stop() == 0
    assert server.stopped_by == 'SIGINT'
    assert 'shut down cleanly' in server.output()
    assert not _pid_alive(pid)
    assert not server.group_alive()
    assert server.stop() == 0  # idempotent


def test_escalates_to_sigkill_and_reaps_the_group(tmp_path: Path) -> None:
    process = ros_harness.NodeProcess([sys.executable, '-c', STUBBORN], tmp_path / 'stubborn.log')
    with process:
        match = process.wait_for_output(r'child (\d+)', timeout=20.0)
        grandchild = int(match.group(1))
        assert _pid_alive(grandchild)
        assert set(process.group_members()) == {process.pid, grandchild}
        started = time.monotonic()
        assert process.stop(sigint_timeout=0.5, sigterm_timeout=0.5) == -9
        assert time.monotonic() - started < 10.0
    assert process.stopped_by == 'SIGKILL'
    assert not _pid_alive(grandchild)
    assert not process.group_alive()


def test_context_manager_reaps_on_failure(tmp_path: Path) -> None:
    # The sleeper installs a SIGINT handler as rclpy does for a node: a shell that starts the tests
    # in the background (no job control) makes them ignore SIGINT, and a plain Python child
    # inherits that (twice here, SIGTERM stopped it instead). It says when it runs, and is
    # signalled after that.
    sleeper = ('import signal, time; signal.signal(signal.SIGINT, signal.default_int_handler); '
               'print("sleeping"); time.sleep(120)')
    process = ros_harness.NodeProcess([sys.executable, '-u', '-c', sleeper],
                                      tmp_path / 'sleeper.log')
    with pytest.raises(RuntimeError, match='test body failed'):
        with process:
            pid = process.pid
            process.wait_for_output('sleeping', timeout=20.0)
            assert _pid_alive(pid)
            raise RuntimeError('test body failed')
    assert not _pid_alive(pid)
    assert process.stopped_by == 'SIGINT' and process.returncode not in (None, 0)


def test_wait_fails_fast_when_the_process_dies(start_node, ros_node) -> None:
    from std_srvs.srv import Trigger

    crasher = start_node(
        'crasher', command=[sys.executable, '-c', 'print("boom"); raise SystemExit(3)'])
    client = ros_node.create_client(Trigger, '/harness/nobody_serves_this')
    started = time.monotonic()
    with pytest.raises(ros_harness.NodeProcessError, match='exited with 3') as error:
        ros_harness.wait_for_service(ros_node, client, timeout=30.0, process=crasher)
    assert time.monotonic() - started < 10.0
    assert 'boom' in str(error.value)
    assert crasher.stop() == 3 and crasher.stopped_by == 'exited'


def test_wait_for_service_times_out(ros_node) -> None:
    from std_srvs.srv import Trigger

    client = ros_node.create_client(Trigger, '/harness/nobody_serves_this')
    started = time.monotonic()
    with pytest.raises(TimeoutError, match='/harness/nobody_serves_this'):
        ros_harness.wait_for_service(ros_node, client, timeout=0.5)
    assert 0.5 <= time.monotonic() - started < 5.0


def test_find_executable_reports_where_it_looked() -> None:
    with pytest.raises(FileNotFoundError, match=r'lib/rcerrt_ros/no_such_node'):
        ros_harness.find_executable('no_such_node')


def test_picks_a_domain_nobody_uses() -> None:
    # Occupy the port block of the domain the picker would try first.
    first = dds_domain.DOMAIN_ID_RANGE[12345 % len(dds_domain.DOMAIN_ID_RANGE)]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        try:
            sock.bind(('127.0.0.1', 7400 + 250 * first + 123))
        except OSError:
            pass  # taken already: then it is in use all the same
        assert dds_domain.domain_in_use(first)
        picked = dds_domain.pick_free_domain_id(start=12345)
    assert picked != first
    assert picked in dds_domain.DOMAIN_ID_RANGE
    assert not dds_domain.domain_in_use(picked)


def test_this_run_is_isolated(ros_domain_id: int) -> None:
    assert ros_domain_id in dds_domain.DOMAIN_ID_RANGE
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    env = ros_harness.ros_env(extra={'EXTRA': '1'})
    assert env['ROS_DOMAIN_ID'] == str(ros_domain_id) and env['EXTRA'] == '1'
    assert 'ROS_LOCALHOST_ONLY' not in env


def test_start_node_fixture_takes_a_bare_command(start_node) -> None:
    process = start_node(
        command=[sys.executable, '-c', 'import time; print("ready", flush=True); time.sleep(120)'])
    assert process.name == f'{Path(sys.executable).name}-0'
    process.wait_for_output('ready', timeout=20.0)
    assert process.is_running()


def test_interrupted_run_reaps_its_nodes(tmp_path: Path) -> None:
    """Check that a pytest run killed with SIGTERM still stops the nodes it started."""
    (tmp_path / 'conftest.py').write_text(
        f'exec(open({str(Path(__file__).parents[1] / "conftest.py")!r}).read())\n')
    (tmp_path / 'test_sleepy.py').write_text(textwrap.dedent("""
        import sys, time
        def test_sleepy(start_node):
            node = start_node(command=[sys.executable, '-c', 'import time; time.sleep(120)'])
            print('node pid', node.pid, flush=True)
            time.sleep(120)
    """))
    log = tmp_path / 'pytest.log'
    with open(log, 'wb') as out:
        # the shared conftest imports the helper modules of test/, as in the project's runs
        runner = subprocess.Popen(
            [sys.executable, '-m', 'pytest', '-s', '-p', 'no:cacheprovider',
             '-o', f'pythonpath={Path(__file__).parents[1]}', str(tmp_path)],
            cwd=tmp_path, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 60.0
        while not re.search(r'node pid (\d+)', log.read_text()):
            assert runner.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
        node_pid = int(re.search(r'node pid (\d+)', log.read_text()).group(1))
        assert _pid_alive(node_pid)
        runner.send_signal(signal.SIGTERM)
        runner.wait(timeout=60.0)
        assert not _pid_alive(node_pid), log.read_text()
    finally:
        if runner.poll() is None:
            os.killpg(runner.pid, signal.SIGKILL)
            runner.wait()


# Answers with the number of the request; the first answer comes 3 s late, as a lost one would
# never.
LATE_FIRST_ANSWER = textwrap.dedent("""
    import time
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from std_srvs.srv import Trigger

    count = [0]

    def answer(request, response):
        count[0] += 1
        if count[0] == 1:
            time.sleep(3.0)
        response.success = True
        response.message = str(count[0])
        return response

    rclpy.init()
    node = rclpy.create_node('harness_late_server')
    node.create_service(Trigger, '/harness/late', answer)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    rclpy.try_shutdown()
""")


def test_a_request_safe_to_repeat_is_asked_again_when_its_answer_does_not_come(start_node,
                                                                               ros_node) -> None:
    from std_srvs.srv import Trigger

    server = start_node('late_server', command=[sys.executable, '-c', LATE_FIRST_ANSWER])
    client = ros_node.create_client(Trigger, '/harness/late')
    # The warm-up's first attempt times out after 2 s; the second is answered once the late one is.
    response = ros_harness.wait_for_service(ros_node, client, timeout=30.0, process=server,
                                            warm_up=Trigger.Request(), attempts=2,
                                            attempt_timeout=2.0)
    assert response.success and response.message == '2'
    answered = ros_harness.call_service(ros_node, client, Trigger.Request(), timeout=10.0,
                                        process=server)
    assert answered.message == '3'
    with pytest.raises(ValueError, match='attempts'):
        ros_harness.call_service(ros_node, client, Trigger.Request(), attempts=0)
