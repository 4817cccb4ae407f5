"""
Over DDS: a run of the three nodes recorded as MCAP by LiveRecorder.

Read back with mcap-ros2-support.
"""

from __future__ import annotations

from pathlib import Path

from rcerrt_ros.recording.topics import message_class, recorded_topics
from recording_checks import assert_same_fields, check_channels, read_recording
from test_nodes_sim_executor import (_latched, _plan_message, _start_sim_and_executor,
                                     LEFT_TIP_ON_FLOOR)
from test_planner_node import quick_request

TYPES = {topic.name: topic.type_name for topic in recorded_topics()}


def test_a_run_over_dds_is_recorded_with_every_topic_as_published(start_node, commander,
                                                                  tmp_path: Path) -> None:
    from rcerrt_msgs.msg import ExecutorStatus, PlanAction
    from rcerrt_ros.commander import TaskResult
    from rcerrt_ros.recording.topics import LiveRecorder
    from rcerrt_ros.recording.writer import McapRecorder
    from rclpy.serialization import deserialize_message

    sim, executor = _start_sim_and_executor(start_node)
    planner = start_node('planner')
    path = tmp_path / 'run.mcap'
    recorder = LiveRecorder(commander, McapRecorder(path))
    states: list[str] = []
    commander.create_subscription(ExecutorStatus, '/executor/status',
                                  lambda m: states.append(m.state),
                                  _latched(depth=100))

    def alive() -> None:
        for process in (sim, executor, planner):
            process.check_running()

    commander.check = alive
    for pad in ('left_fingertip', 'right_fingertip'):
        executor.wait_for_output(rf'receiving wrenches on /gripper/{pad}/wrench', timeout=30.0)
    commander.wait_until_ready(30.0)
    # The recorder's subscriptions match gripper_sim's publishers through their own discovery:
    # wait for a message of each before the run, so that the run is in the file.
    streams = ('/clock', '/gripper/left_fingertip/wrench', '/gripper/right_fingertip/wrench',
               '/gripper/ground_truth', '/gripper/markers')
    commander.spin_until(lambda: all(recorder.recorder.counts[name] for name in streams), 30.0,
                         'a message of every gripper_sim topic in the recording')
    request = quick_request()
    planning = commander.compute_plan(start=request.start, options=request.options)
    assert commander.wait_for_task(planning,
                                   90.0) is TaskResult.SUCCEEDED, planning.result.error_msg
    task = commander.execute_plan(_plan_message(PlanAction.GUARDED, (0.0, -0.3, 0.0),
                                                LEFT_TIP_ON_FLOOR))
    assert commander.wait_for_task(task, 60.0) is TaskResult.SUCCEEDED, task.result.error_msg
    commander.spin_until(lambda: states and states[-1] == 'SUCCEEDED', 10.0, 'the final status')
    commander.spin_until(lambda: recorder.recorder.counts['/rcerrt/markers'], 10.0,
                         'the latched planner markers')
    recorder.stop()

    recording = read_recording(path)
    check_channels(recording, TYPES)
    messages = recording['messages']
    counts = {topic: len(items) for topic, items in messages.items()}
    expected = set(TYPES) - {'/tf', '/tf_static'}
    assert expected <= set(messages), sorted(expected - set(messages))
    log_times = recording['log_times']
    assert all(a <= b for a, b in zip(log_times, log_times[1:]))
    # gripper_sim stamps in simulated time: wrenches and /clock at 200 Hz, ground truth at 50 Hz,
    # markers at 10 Hz. Each topic's rate is judged over the span of its own stamps, so the time
    # discovery took to match a subscription, and a simulator slowed by load, do not count.
    for topic, rate in (('/gripper/left_fingertip/wrench', 200.0),
                        ('/gripper/right_fingertip/wrench', 200.0),
                        ('/clock', 200.0), ('/gripper/ground_truth', 50.0),
                        ('/gripper/markers', 10.0)):
        stamps = [_stamp_seconds(decoded) for _, decoded, _ in messages[topic]]
        assert all(a < b for a, b in zip(stamps, stamps[1:])), f'{topic}: stamps not increasing'
        published = rate * (stamps[-1] - stamps[0]) + 1
        assert len(stamps) >= 2 and 0.3 * published <= len(stamps) <= published + 1, (
            topic, len(stamps), published)
    assert counts['/gripper/cmd_vel'] >= 10
    assert counts['/executor/contact_events'] >= 1
    assert counts['/executor/status'] >= 5 and counts['/executor/markers'] >= 1
    assert counts['/rcerrt/plan'] == counts['/rcerrt/markers'] == 1
    last_status = messages['/executor/status'][-1][1]
    assert last_status.state == 'SUCCEEDED'
    assert len(messages['/rcerrt/plan'][0][1].nodes) == len(planning.result.plan.nodes)
    # What the file's schemas decode is what rclpy makes of the same bytes, for every topic.
    for topic, items in messages.items():
        _, decoded, raw = items[-1]
        assert_same_fields(decoded, deserialize_message(raw, message_class(TYPES[topic])), topic)


def _stamp_seconds(message) -> float:
    """Return the simulated time [s] a gripper_sim message carries (header, marker or clock)."""
    if hasattr(message, 'clock'):
        stamp = message.clock
    elif hasattr(message, 'markers'):
        stamp = message.markers[0].header.stamp
    else:
        stamp = message.header.stamp
    return stamp.sec + stamp.nanosec * 1e-9
