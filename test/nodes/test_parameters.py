"""The nodes' parameter tables: the files written from them, the core defaults, the declaration."""

from __future__ import annotations

import ast
from dataclasses import dataclass, fields
from pathlib import Path

import pytest
from rcerrt_ros.execution.events import DEFAULT_DEBOUNCE, DEFAULT_OFF_THRESHOLD
from rcerrt_ros.execution.executor import ExecutorConfig
from rcerrt_ros.execution.run import ExecutionOptions
from rcerrt_ros.parameters import (EXECUTOR_TABLE, NODE_DIFFERENCES, PLANNER_TABLE, TABLES)
from rcerrt_ros.parameters.files import stale_files, with_docs_table
from rcerrt_ros.parameters.table import (config_document, docs_table, NodeTable, parameter,
                                         parameter_specs, yaml_value)
from rcerrt_ros.planning.request import RequestDefaults
import yaml

REPO = Path(__file__).resolve().parents[2]
NODE_MODULES = {'planner': 'planner_node.py', 'gripper_sim': 'gripper_sim_node.py',
                'executor': 'executor_node.py'}


@dataclass(frozen=True)
class _Example:
    rate: float = parameter(50.0, 'messages per second', unit='Hz', low=1.0, high=100.0)
    count: int = parameter(3, 'how many', low=1, high=10, settable=True)
    name: str = parameter('grasp', 'a scenario, see /rcerrt/plan and planner.execution_speed')
    pose: tuple[float, ...] = parameter((), 'an optional pose', unit='m, m, rad')
    noisy: bool = parameter(False, 'add noise', config=True, config_note='the demo wants it')


EXAMPLE = NodeTable(node='example', parameters=_Example, config_header=('An example.',),
                    standard={'use_sim_time': (True, 'on /clock')})


def test_config_files_and_docs_are_the_ones_the_tables_write() -> None:
    stale = stale_files(REPO, TABLES)
    assert stale == [], f'run `python -m rcerrt_ros.parameters --write`: {stale}'


def test_a_parameter_file_holds_every_value_with_its_comment() -> None:
    text = config_document(EXAMPLE)
    values = yaml.safe_load(text)['example']['ros__parameters']
    assert values == {'use_sim_time': True, 'rate': 50.0, 'count': 3, 'name': 'grasp',
                      'pose': [], 'noisy': True}
    assert '    rate: 50.0' in text and '# [Hz] messages per second' in text
    assert 'Set here: the demo wants it (node default false)' in text
    assert all(len(line) <= 99 for line in text.splitlines())


def test_the_docs_table_states_default_range_access_and_the_file_value() -> None:
    rows = docs_table(EXAMPLE).splitlines()
    assert rows[2] == '| `rate` | `50.0` | [Hz] messages per second (1 to 100) |'
    assert rows[3] == '| `count` | `3` | how many (1 to 10; settable) |'
    assert '`/rcerrt/plan`' in rows[4] and '`planner.execution_speed`' in rows[4]
    assert rows[6].endswith('`config/example.yaml` sets `true`: the demo wants it |')


def test_a_docs_page_without_the_markers_is_refused() -> None:
    with pytest.raises(ValueError, match='no table markers for example'):
        with_docs_table('# a page\n', EXAMPLE)


def test_a_file_value_needs_its_reason_and_a_field_needs_metadata() -> None:
    with pytest.raises(ValueError, match='config and config_note'):
        parameter(1.0, 'x', config=2.0)

    @dataclass(frozen=True)
    class Bare:
        rate: float = 1.0

    with pytest.raises(TypeError, match='not declared with parameter'):
        parameter_specs(Bare)


def test_yaml_values_read_back_as_themselves() -> None:
    for value in (True, 0, 2 ** 62, 0.005, 'grasp', '/rcerrt/make_plan', (0.0, 1.5), (), 'yes',
                  'rough,friction=0.4', '1.0', 'a: b'):
        assert yaml.safe_load(f'key: {yaml_value(value)}')['key'] == (
            list(value) if isinstance(value, tuple) else value), value


def test_the_executor_node_differs_from_the_in_process_executor_only_as_written() -> None:
    table = {spec.name: spec.default for spec in EXECUTOR_TABLE.specs}
    core = ExecutorConfig()
    for item in fields(ExecutorConfig):
        if item.name not in table or item.name == 'speed':  # 0: the scenario's, as in-process
            continue
        expected = getattr(core, item.name)
        if item.name in NODE_DIFFERENCES:
            assert NODE_DIFFERENCES[item.name].in_process == expected
            expected = NODE_DIFFERENCES[item.name].node
        assert table[item.name] == expected, item.name
    assert NODE_DIFFERENCES['control_rate'].in_process == ExecutionOptions().control_rate
    assert table['control_rate'] == NODE_DIFFERENCES['control_rate'].node
    assert (table['off_threshold'], table['debounce']) == (DEFAULT_OFF_THRESHOLD, DEFAULT_DEBOUNCE)
    assert table['speed'] == 0.0


def test_the_in_process_executor_moves_at_the_scenario_speed(scenario) -> None:
    faster = scenario.with_planner(execution_speed=0.15)
    assert ExecutorConfig.from_scenario(faster).speed == 0.15
    assert ExecutorConfig.from_scenario(faster, speed=0.05).speed == 0.05


def test_the_planner_node_defaults_are_the_request_defaults() -> None:
    table = {spec.name: spec.default for spec in PLANNER_TABLE.specs}
    defaults = RequestDefaults()
    for item in fields(RequestDefaults):
        assert table[item.name] == getattr(defaults, item.name), item.name


@pytest.mark.parametrize('node_name', sorted(NODE_MODULES))
def test_each_node_declares_its_parameters_from_its_table_only(node_name: str) -> None:
    source = (REPO / 'rcerrt_ros' / 'nodes' / NODE_MODULES[node_name]).read_text(encoding='utf-8')
    calls = [node for node in ast.walk(ast.parse(source)) if isinstance(node, ast.Call)]
    names = [getattr(call.func, 'attr', getattr(call.func, 'id', '')) for call in calls]
    assert 'declare_parameter' not in names and 'declare_parameters' not in names
    tables = [ast.unparse(call.args[1]) for call in calls
              if getattr(call.func, 'id', '') == 'declare_table']
    assert tables == [f'{node_name.upper()}_TABLE']
    assert TABLES[node_name].node == node_name


def test_declared_parameters_carry_the_table_descriptors(ros_context) -> None:
    from rclpy.exceptions import ParameterException
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rcerrt_ros.nodes.parameters import declare_table

    node = Node('parameter_table_test', context=ros_context,
                parameter_overrides=[Parameter('count', value=7)])
    try:
        values = declare_table(node, EXAMPLE)
        assert values == _Example(count=7, pose=())
        rate, count, pose = node.describe_parameters(['rate', 'count', 'pose'])
        assert rate.read_only and not count.read_only
        assert (rate.floating_point_range[0].from_value,
                rate.floating_point_range[0].to_value) == (1.0, 100.0)
        assert (count.integer_range[0].from_value, count.integer_range[0].to_value) == (1, 10)
        assert rate.description == '[Hz] messages per second' and not pose.floating_point_range
    finally:
        node.destroy_node()
    bad = Node('parameter_table_bad', context=ros_context,
               parameter_overrides=[Parameter('rate', value=500.0)])
    try:
        with pytest.raises(ParameterException):
            declare_table(bad, EXAMPLE)
    finally:
        bad.destroy_node()
