"""
Tests of the source monitor.

Lost and restarted sensor publishers, clock jumps, the planner (no ROS).
"""

from __future__ import annotations

from rcerrt_ros.execution.executor import ExecutionErrorCode
from rcerrt_ros.execution.sources import Publisher, SourceChange, SourceMonitor, UNKNOWN_NODE

TOPICS = {'left_fingertip': '/gripper/left_fingertip/wrench',
          'right_fingertip': '/gripper/right_fingertip/wrench'}
SIM = (Publisher(b'\x01' * 16, '/gripper_sim'), Publisher(b'\x02' * 16, '/gripper_sim'))
RESTARTED = (Publisher(b'\x03' * 16, '/gripper_sim'), Publisher(b'\x04' * 16, '/gripper_sim'))
TEST = Publisher(b'\x05' * 16, '/test_node')


def _both(left: tuple[Publisher, ...],
          right: tuple[Publisher, ...]) -> dict[str, tuple[Publisher, ...]]:
    return {'left_fingertip': left, 'right_fingertip': right}


def _monitor() -> SourceMonitor:
    monitor = SourceMonitor(TOPICS, '/rcerrt/make_plan')
    assert monitor.sensors_available is None and monitor.planner_available is None
    change = monitor.observe(_both((SIM[0],), (SIM[1],)), planner_available=False)
    # The first observation is the baseline: it reports what is there (the planner is not).
    assert [(r.text, r.problem) for r in change.reports] == [
        ('sensors available: /gripper/left_fingertip/wrench (/gripper_sim), '
         '/gripper/right_fingertip/wrench (/gripper_sim)', False)]
    assert change.fault is None
    assert monitor.sensors_available is True and monitor.planner_available is False
    return monitor


def test_a_lost_publisher_fails_a_run_with_sensors_lost_naming_topic_and_node() -> None:
    monitor = _monitor()
    monitor.begin_run()
    assert monitor.observe(_both((SIM[0],), (SIM[1],))).fault is None  # nothing changed
    change = monitor.observe(_both((), ()))
    assert change.fault.code is ExecutionErrorCode.SENSORS_LOST
    assert '/gripper/left_fingertip/wrench lost its last publisher' in change.fault.message
    assert '/gripper_sim left the graph' in change.fault.message
    assert [r.problem for r in change.reports] == [True, True]
    assert all(r.text.startswith('sensors lost: ') for r in change.reports)
    assert monitor.sensors_available is False
    monitor.end_run()
    back = monitor.observe(_both((RESTARTED[0],), (RESTARTED[1],)))
    assert back.fault is None  # between runs a new source is only reported
    (report,) = back.reports
    assert not report.problem and report.text.startswith(
        'sensors available: /gripper/left_fingertip/wrench')


def test_publishers_are_told_apart_by_gid_not_by_the_node_name_discovery_fills_in_later() -> None:
    monitor = SourceMonitor(TOPICS)
    early = (Publisher(SIM[0].gid, UNKNOWN_NODE),)
    assert 'a node not discovered yet' in monitor.observe(_both(early, (SIM[1],))).reports[0].text
    monitor.begin_run()
    assert monitor.observe(_both((SIM[0],), (SIM[1],))) == SourceChange()


def test_a_replaced_publisher_or_a_second_instance_during_a_run_is_a_restart() -> None:
    monitor = _monitor()
    monitor.begin_run()
    change = monitor.observe(_both((RESTARTED[0],), (RESTARTED[1],)))  # both replaced in one look
    assert change.fault.code is ExecutionErrorCode.SENSORS_RESTARTED
    assert 'new publisher on /gripper/left_fingertip/wrench' in change.fault.message
    assert 'replacing one of /gripper_sim' in change.fault.message
    # Killed, not shut down: the dead publisher is still listed next to the new one.
    added = _monitor()
    added.begin_run()
    fault = added.observe(_both((SIM[0], RESTARTED[0]), (SIM[1],))).fault
    assert fault.code is ExecutionErrorCode.SENSORS_RESTARTED and 'replacing' not in fault.message


def test_a_second_publisher_leaving_or_a_first_one_appearing_is_no_fault() -> None:
    monitor = SourceMonitor(TOPICS)
    monitor.observe(_both((SIM[0], TEST), ()))
    monitor.begin_run()
    change = monitor.observe(_both((SIM[0],), ()))
    assert change.fault is None
    assert [r.text for r in change.reports] == [
        'a publisher of /gripper/left_fingertip/wrench left (/test_node); /gripper_sim remains']
    change = monitor.observe(_both((SIM[0],), (SIM[1],)))  # the right sensor comes up
    assert (change.fault is None
            and change.reports[0].text
            == 'sensors available: /gripper/right_fingertip/wrench (/gripper_sim)')


def test_clock_jumps_back_fail_only_an_active_run() -> None:
    monitor = _monitor()
    idle = monitor.clock_jumped(31.2, 0.05)
    assert idle.fault is None
    assert idle.reports[0].text.startswith(
        'the clock jumped back by 31.15 s (from 31.20 s to 0.05 s)')
    monitor.begin_run()
    fault = monitor.clock_jumped(12.0, 0.0).fault
    assert (fault.code is ExecutionErrorCode.SENSORS_RESTARTED
            and 'simulator) restarted' in fault.message)


def test_planner_availability_changes_are_reported_and_never_faults() -> None:
    monitor = _monitor()
    monitor.begin_run()
    same = _both((SIM[0],), (SIM[1],))
    up = monitor.observe(same, planner_available=True)
    assert [(r.text, r.problem)
            for r in up.reports] == [('planner service /rcerrt/make_plan is available', False)]
    assert monitor.observe(same, planner_available=True).reports == ()
    down = monitor.observe(same, planner_available=False)
    assert (down.fault is None
            and down.reports[0].text == 'planner service /rcerrt/make_plan went away')
    assert monitor.planner_available is False
    unwatched = SourceMonitor(TOPICS)
    assert len(unwatched.observe(same, planner_available=True).reports) == 1  # only the sensors
    assert unwatched.observe(same, planner_available=False).reports == ()
    first = SourceMonitor(TOPICS, '/rcerrt/make_plan')
    assert [r.text for r in first.observe(_both((), ()), planner_available=True).reports] == [
        'planner service /rcerrt/make_plan is available']


def test_a_publisher_of_another_node_joining_during_a_run_is_no_fault() -> None:
    # On a loaded machine discovery may list the simulator's publisher only after a run started,
    # next to a test node's; and a tool may publish there too.
    monitor = SourceMonitor(TOPICS)
    monitor.observe(_both((TEST,), (SIM[1],)))
    monitor.begin_run()
    change = monitor.observe(_both((TEST, SIM[0]), (SIM[1],)))
    assert change.fault is None
    assert [(r.text, r.problem) for r in change.reports] == [
        ('a publisher of /gripper/left_fingertip/wrench joined (/gripper_sim); /test_node still '
         'publishes', False)]


def test_a_second_instance_of_a_node_is_a_restart_once_discovery_names_it() -> None:
    monitor = _monitor()
    monitor.begin_run()
    unnamed = Publisher(RESTARTED[0].gid, UNKNOWN_NODE)
    change = monitor.observe(_both((SIM[0], unnamed), (SIM[1],)))
    assert change.fault is None  # not known yet whose it is
    change = monitor.observe(_both((SIM[0], RESTARTED[0]), (SIM[1],)))
    assert change.fault.code is ExecutionErrorCode.SENSORS_RESTARTED
    assert '(/gripper_sim, which already published there)' in change.fault.message
    # Named as another node: no fault.
    other = _monitor()
    other.begin_run()
    other.observe(_both((SIM[0], Publisher(TEST.gid, UNKNOWN_NODE)), (SIM[1],)))
    assert other.observe(_both((SIM[0], TEST), (SIM[1],))).fault is None
