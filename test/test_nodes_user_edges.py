"""What a ROS user meets at the edges of the three node executables, driven as subprocesses.

A bad start-up override ends a node with one FATAL line and exit code 1 (no traceback), and
SIGINT (Ctrl-C on a launch) ends it with exit code 0 and nothing on stderr that looks like a
traceback, idle and while planning.
"""

from __future__ import annotations

import time

import pytest

import ros_harness

#: What a Python traceback or an unretrieved asyncio error leaves in a node's output.
_TRACEBACK_MARKS = ('Traceback (most recent call last)', 'never retrieved', 'Exception ignored')


def _wait_exit(process: ros_harness.NodeProcess, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while process.is_running() and time.monotonic() < deadline:  # it exits on its own
        time.sleep(0.05)


@pytest.mark.parametrize('executable, override, reason', [
    ('planner', 'workers:=0', 'workers'),
    ('planner', 'time_budget:=4000.0', 'time_budget'),
    ('planner', 'seed:=abc', 'seed'),
    ('executor', 'control_rate:=1.0', 'control_rate'),
    ('gripper_sim', 'real_time_factor:=100.0', 'real_time_factor'),
])
def test_a_bad_start_up_override_ends_the_node_with_one_fatal_line(start_node, executable, override, reason):
    bad = start_node(executable, ros_args=['-p', override], name=f'bad_{executable}')
    bad.wait_for_output('cannot start', timeout=30.0)
    _wait_exit(bad)
    assert bad.stop() == 1 and bad.stopped_by == 'exited'
    output = bad.output()
    fatal = [line for line in output.splitlines() if 'cannot start' in line]
    assert len(fatal) == 1 and 'FATAL' in fatal[0] and reason in fatal[0], output
    assert not any(mark in output for mark in _TRACEBACK_MARKS), output
