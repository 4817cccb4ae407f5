"""
MCAP recordings.

The schemas from the .msg files, and an in-process execution written as the nodes' topics.

Each file is read back with mcap-ros2-support's decoder, from its own schemas only.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rcerrt_ros.recording.schema import field_types, message_definition, SchemaError, SEPARATOR
from rcerrt_ros.recording.topics import recorded_topics
from recording_checks import assert_same_fields, check_channels, read_recording

TYPES = {topic.name: topic.type_name for topic in recorded_topics()}


def test_a_definition_holds_every_nested_type_once_after_the_root() -> None:
    text = message_definition('geometry_msgs/msg/WrenchStamped')
    sections = text.split(SEPARATOR + '\n')
    assert 'std_msgs/Header header' in sections[0] and 'Wrench wrench' in sections[0]
    names = [section.splitlines()[0] for section in sections[1:]]
    assert sorted(names) == ['MSG: builtin_interfaces/Time', 'MSG: geometry_msgs/Vector3',
                             'MSG: geometry_msgs/Wrench',
                             'MSG: std_msgs/Header']
    plan = message_definition('rcerrt_msgs/msg/ReactivePlan')
    for nested in ('rcerrt_msgs/PlanNode', 'rcerrt_msgs/PlanAction',
                   'rcerrt_msgs/ContactSignature',
                   'rcerrt_msgs/SensedContact', 'rcerrt_msgs/Configuration2D',
                   'geometry_msgs/Vector3'):
        assert plan.count(f'MSG: {nested}\n') == 1, nested


def test_field_types_skip_primitives_constants_and_comments() -> None:
    text = ('string IDLE="IDLE"  # a constant\nstd_msgs/Header header\nuint32[] '
            'ids\nConfiguration2D[<=3] poses\n# geometry_msgs/Point not a field\nstring<=10 '
            'name\nfloat64[3] values\n')
    assert field_types(text, 'rcerrt_msgs') == ['std_msgs/Header', 'rcerrt_msgs/Configuration2D']


def test_an_unknown_type_is_a_schema_error() -> None:
    with pytest.raises(SchemaError, match='no definition of rcerrt_msgs/NoSuchType in '):
        message_definition('rcerrt_msgs/msg/NoSuchType')
    with pytest.raises(SchemaError, match='not a message type name'):
        message_definition('nonsense')


@pytest.fixture(scope='module')
def execution() -> tuple[Any, Any, Any]:
    """
    Return a short plan (almost no uncertainty) executed in-process.

    (plan, scenario, result).
    """
    from rcerrt_ros.execution.run import execute_in_simulation
    from rcerrt_ros.planning.planner import ReactiveCerrtPlanner
    from rcerrt_ros.planning.problem import Problem, Termination
    from rcerrt_ros.planning.scenario import BeliefSpec, load_scenario, resolve_scenario_path

    base = load_scenario(resolve_scenario_path('grasp'))
    scenario = base.with_start(BeliefSpec(np.array([0.0, -0.55, 0.0]),
                                          np.array([0.01, 0.01, 0.01]), 20,
                                          base.start.truncation))
    planner = ReactiveCerrtPlanner(Problem(scenario, seed=1), seed=1)
    assert planner.solve(Termination(time_budget=30.0))
    plan = planner.plan()
    result = execute_in_simulation(plan, scenario, [0.004, -0.553, 0.008], 0)
    assert result.success
    return plan, scenario, result


def test_an_in_process_execution_is_recorded_with_the_nodes_topics(execution,
                                                                   tmp_path: Path) -> None:
    from rcerrt_ros.recording.from_trace import record_trace

    plan, scenario, result = execution
    trace = result.trace
    path = tmp_path / 'run.mcap'
    counts = record_trace(trace, plan, scenario, path)
    recording = read_recording(path)
    check_channels(recording, TYPES)
    messages = recording['messages']
    assert set(messages) == set(TYPES) - {'/tf', '/tf_static'}
    assert {topic: len(items) for topic, items in messages.items()} == counts
    log_times = recording['log_times']
    assert all(a <= b for a, b in zip(log_times, log_times[1:]))
    assert log_times[0] == 0 and log_times[-1] == pytest.approx(trace.poses[-1][0] * 1e9, abs=1e3)

    poses = len(trace.poses)
    assert poses > 100 and len(
        messages['/clock']) == len(messages['/gripper/ground_truth']) == poses
    for sensor in ('left_fingertip', 'right_fingertip'):
        assert poses - 2 <= len(messages[f'/gripper/{sensor}/wrench']) <= poses
    assert len(messages['/gripper/cmd_vel']) == len(trace.twists) >= len(trace.actions)
    assert len(messages['/executor/contact_events']) == len(trace.contact_events) >= 1
    assert len(messages['/executor/status']) == sum(1 for e in trace.executor_log
                                                    if e['kind'] != 'contact')
    assert len(messages['/executor/markers']) == len(trace.actions) >= 1
    assert len(messages['/rcerrt/plan']) == len(messages['/rcerrt/markers']) == 1
    sim_time = trace.poses[-1][0]
    assert sim_time * 10.0 - 2 <= len(messages['/gripper/markers']) <= sim_time * 10.0 + 2
    final = messages['/executor/status'][-1][1]
    assert final.state == 'SUCCEEDED' and final.message.startswith('goal node')
    touch = next(e for e in trace.contact_events if e['in_contact'])
    event = messages['/executor/contact_events'][0][1]
    assert (event.sensor, event.side, event.header.frame_id) == (touch['sensor'], touch['side'],
                                                                 touch['sensor'])
    assert math.isclose(event.header.stamp.sec + event.header.stamp.nanosec * 1e-9, touch['t'],
                        abs_tol=1e-9)
    pressed = max(messages['/gripper/left_fingertip/wrench'],
                  key=lambda item: abs(item[1].wrench.force.y))[1]
    # the guarded move's touch shows in the left pad's force
    assert abs(pressed.wrench.force.y) > 1.0


def test_one_message_of_each_type_round_trips_field_by_field(execution, tmp_path: Path) -> None:
    from rcerrt_ros.recording.from_trace import record_trace, trace_messages

    plan, scenario, result = execution
    path = tmp_path / 'run.mcap'
    record_trace(result.trace, plan, scenario, path)
    messages = read_recording(path)['messages']
    originals: dict[str, list[Any]] = {}
    for _, topic, message in trace_messages(result.trace, plan, scenario):
        originals.setdefault(topic, []).append(message)
    checked: set[str] = set()
    for topic, items in originals.items():
        type_name = TYPES[topic]
        if type_name in checked and type_name != 'visualization_msgs/msg/MarkerArray':
            continue
        checked.add(type_name)
        # The busiest message of the topic: the last contact event, the plan, the last marker
        # array.
        assert_same_fields(messages[topic][-1][1], items[-1], topic)
    assert checked == {TYPES[topic] for topic in originals}


def test_bench_records_its_first_execution(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    from rcerrt_ros.cli import main

    path = tmp_path / 'bench.mcap'
    code = main(['bench', '--planners', 'rcerrt', '--deltas', '0.01', '--seeds', '1',
                 '--time-budget', '5',
                 '--executions', '1', '--jobs', '1', '--out', str(tmp_path / 'results.csv'),
                 '--record', str(path)])
    assert code == 0
    output = capsys.readouterr().out
    assert f'in {path}' in output and 'execution 0' in output, output
    recording = read_recording(path)
    check_channels(recording, TYPES)
    assert {'/clock', '/gripper/ground_truth', '/gripper/left_fingertip/wrench',
            '/executor/status',
            '/rcerrt/plan', '/rcerrt/markers', '/gripper/cmd_vel'} <= set(recording['messages'])


def test_the_foxglove_layout_shows_the_markers_both_pads_forces_and_the_contact_events() -> None:
    import json

    layout = json.loads((Path(__file__).resolve().parents[2] / 'config'
                         / 'foxglove_layout.json').read_text())
    panels = layout['configById']

    def placed(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else placed(node['first']) + placed(node['second'])

    assert sorted(placed(layout['layout'])) == sorted(panels)
    by_kind: dict[str, list[dict]] = {}
    for panel_id, config in panels.items():
        by_kind.setdefault(panel_id.split('!')[0], []).append(config)
    (scene,) = by_kind['3D']
    markers = {name for name,
               type_name in TYPES.items() if type_name == 'visualization_msgs/msg/MarkerArray'}
    assert set(scene['topics']) == markers and scene['followTf'] == 'world'
    (plot,) = by_kind['Plot']
    plotted = {path['value'].split('.', 1)[0] for path in plot['paths']}
    assert plotted == {'/gripper/left_fingertip/wrench', '/gripper/right_fingertip/wrench'}
    assert all(path['value'].split('.', 1)[1].startswith('wrench.force.')
               for path in plot['paths'])
    raw_topics = {config['topicPath'] for config in by_kind['RawMessages']}
    assert '/executor/contact_events' in raw_topics and raw_topics <= set(TYPES)
