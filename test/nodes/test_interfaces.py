"""
The rcerrt_msgs interfaces: all present, constructible, and serialisable by rclpy.

Every message, service request/response and action goal/result/feedback (and the action's
wire types) is filled with distinct non-default values in every field, serialised with
``rclpy.serialization`` and deserialised back, and must compare equal. The constants the
planner and the executor are written against are checked by name and value.
"""

from __future__ import annotations

import importlib
import itertools
import math
from pathlib import Path
import re
from typing import Any

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosidl_parser import definition

MSG_SCHEMAS = Path(__file__).resolve().parents[2] / 'msg_schemas'

MESSAGES = [
    'Belief', 'Configuration2D', 'ContactEvent', 'ContactPair', 'ContactSignature',
    'ContactState', 'ExecutionResult', 'ExecutorStatus', 'GoalRegion', 'PlanAction', 'PlanNode',
    'PlanStatistics', 'PlannerOptions', 'ReactivePlan', 'SensedContact',
]
SERVICES = ['ComputePlan']
ACTIONS = ['ComputePlan', 'ExecutePlan']


def _interface_class(kind: str, name: str) -> Any:
    return getattr(importlib.import_module(f'rcerrt_msgs.{kind}'), name)


def _all_types() -> list[tuple[str, Any]]:
    types = [(f'msg/{name}', _interface_class('msg', name)) for name in MESSAGES]
    for name in SERVICES:
        srv = _interface_class('srv', name)
        types += [(f'srv/{name}.Request', srv.Request), (f'srv/{name}.Response', srv.Response)]
    for name in ACTIONS:
        action = _interface_class('action', name)
        types += [
            (f'action/{name}.{part}', getattr(action, part))
            for part in ('Goal', 'Result', 'Feedback')
        ]
        impl = action.Impl
        types += [
            (f'action/{name}.SendGoal.Request', impl.SendGoalService.Request),
            (f'action/{name}.SendGoal.Response', impl.SendGoalService.Response),
            (f'action/{name}.GetResult.Request', impl.GetResultService.Request),
            (f'action/{name}.GetResult.Response', impl.GetResultService.Response),
            (f'action/{name}.FeedbackMessage', impl.FeedbackMessage),
        ]
    return types


_counter = itertools.count(1)


def _value(slot_type: definition.AbstractType) -> Any:
    """Return a distinct, non-default value of a rosidl slot type."""
    n = next(_counter)
    if isinstance(slot_type, definition.BasicType):
        typename = slot_type.typename
        if typename in ('float', 'double'):
            return n + 0.25
        if typename == 'boolean':
            return True
        if typename == 'octet':
            return bytes([n % 256])
        if typename == 'char':
            return chr(ord('a') + n % 26)
        return n % 100 + 1  # every integer type holds 1..100
    if isinstance(slot_type, definition.AbstractGenericString):
        return f'value {n}'
    if isinstance(slot_type, definition.NamespacedType):
        return _populated(_namespaced_class(slot_type))
    if isinstance(slot_type, definition.Array):
        return [_value(slot_type.value_type) for _ in range(slot_type.size)]
    if isinstance(slot_type, definition.AbstractSequence):
        return [_value(slot_type.value_type) for _ in range(2)]
    raise TypeError(f'unhandled slot type {slot_type!r}')


def _namespaced_class(slot_type: definition.NamespacedType) -> Any:
    """Return the Python class of a namespaced type, e.g. rcerrt_msgs/action/ExecutePlan_Goal."""
    module = importlib.import_module('.'.join(slot_type.namespaces))
    if hasattr(module, slot_type.name):
        return getattr(module, slot_type.name)
    action, _, part = slot_type.name.rpartition('_')  # the parts of an action
    return getattr(getattr(module, action), part)


def _populated(cls: Any) -> Any:
    """Return an instance of ``cls`` with every field set to a non-default value."""
    msg = cls()
    for field, slot_type in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES):
        setattr(msg, field, _value(slot_type))
    return msg


def _interface_files() -> list[str]:
    return sorted(
        str(path.relative_to(MSG_SCHEMAS))
        for kind in ('msg', 'srv', 'action')
        for path in (MSG_SCHEMAS / kind).glob('*.*')
    )


def test_every_interface_file_is_tested_and_generated() -> None:
    files = _interface_files()
    expected = sorted(
        [f'msg/{n}.msg' for n in MESSAGES] + [f'srv/{n}.srv' for n in SERVICES]
        + [f'action/{n}.action' for n in ACTIONS]
    )
    assert files == expected
    listed = re.findall(r'"((?:msg|srv|action)/[^"]+)"',
                        (MSG_SCHEMAS / 'CMakeLists.txt').read_text())
    assert sorted(listed) == files, 'rosidl_generate_interfaces must list every interface file'


@pytest.mark.parametrize(('name', 'cls'), _all_types(), ids=[n for n, _ in _all_types()])
def test_round_trip(name: str, cls: Any) -> None:
    default = cls()
    assert deserialize_message(serialize_message(default), cls) == default

    msg = _populated(cls)
    assert msg != default or not cls.get_fields_and_field_types(), f'{name} was not populated'
    data = serialize_message(msg)
    assert isinstance(data, bytes) and data
    assert deserialize_message(data, cls) == msg


def _constants(cls: Any) -> dict[str, Any]:
    # rosidl gives a field's default as <FIELD>__DEFAULT: a default, not a constant
    return {name: getattr(cls, name) for name in dir(cls) if name.isupper()
            and name != 'SLOT_TYPES' and not name.endswith('__DEFAULT')}


COMPUTE_PLAN_CODES = {
    'NONE': 0, 'INVALID_REQUEST': 1, 'INVALID_START': 2, 'INVALID_GOAL': 3,
    'UNKNOWN_PLANNER': 4, 'UNKNOWN_SCENARIO': 5, 'TIMEOUT': 6, 'BUSY': 8,
    'CANCELED': 9, 'EXECUTION_FAILED': 10, 'INTERNAL_ERROR': 11,
}
EXECUTE_PLAN_CODES = {
    'NONE': 0, 'INVALID_PLAN': 1, 'NO_MATCHING_BRANCH': 2, 'STALE_SENSORS': 3, 'CANCELED': 4,
    'PREEMPTED': 5, 'TIMEOUT': 6, 'GOAL_NOT_REACHED': 7, 'REPLAN_FAILED': 8, 'SENSORS_LOST': 9,
    'SENSORS_RESTARTED': 10, 'INTERNAL_ERROR': 11,
}


@pytest.mark.parametrize(
    ('cls_path', 'codes'),
    [
        ('srv.ComputePlan.Response', COMPUTE_PLAN_CODES),
        ('action.ComputePlan.Result', COMPUTE_PLAN_CODES),
        ('action.ExecutePlan.Result', EXECUTE_PLAN_CODES),
    ],
)
def test_error_codes(cls_path: str, codes: dict[str, int]) -> None:
    kind, name, part = cls_path.split('.')
    cls = getattr(_interface_class(kind, name), part)
    assert _constants(cls) == codes
    assert cls.NONE == 0
    assert cls().error_code == cls.NONE
    assert cls.get_fields_and_field_types()['error_code'] == 'uint16'
    assert cls.get_fields_and_field_types()['error_msg'] == 'string'


def test_every_solve_status_has_its_compute_plan_code() -> None:
    from rcerrt_ros.nodes.planner_node import STATUS_CODES
    from rcerrt_ros.planning.problem import PlannerStatus

    assert set(STATUS_CODES) == set(PlannerStatus)
    for status, code in STATUS_CODES.items():
        name = 'NONE' if status is PlannerStatus.EXACT_SOLUTION else status.name
        assert code == COMPUTE_PLAN_CODES[name], status


def test_other_constants() -> None:
    from rcerrt_msgs.msg import ExecutorStatus, PlanAction, PlannerOptions

    assert _constants(PlanAction) == {'CONNECT': 1, 'GUARDED': 2, 'SLIDE': 3}
    assert _constants(PlannerOptions) == {'SEED_DEFAULT': 0}
    assert _constants(ExecutorStatus) == {
        name: name
        for name in ('IDLE', 'EXECUTING', 'REPLANNING', 'SUCCEEDED', 'FAILED', 'CANCELED')
    }


def test_action_compute_plan_mirrors_the_service() -> None:
    from rcerrt_msgs.action import ComputePlan as ComputePlanAction
    from rcerrt_msgs.srv import ComputePlan

    assert ComputePlanAction.Goal.get_fields_and_field_types() == (
        ComputePlan.Request.get_fields_and_field_types())
    # The result: the response's fields, then the execution's result (with execute).
    assert ComputePlanAction.Result.get_fields_and_field_types() == {
        **ComputePlan.Response.get_fields_and_field_types(),
        'execution': 'rcerrt_msgs/ExecutionResult'}
    assert ComputePlanAction.Feedback.get_fields_and_field_types() == {
        'phase': 'string', 'iterations': 'uint32', 'tree_nodes': 'uint32', 'elapsed': 'double',
        'current_node': 'uint32', 'status': 'string'}
    assert (ComputePlanAction.Feedback.PLANNING,
            ComputePlanAction.Feedback.EXECUTING) == ('planning', 'executing')


def test_the_execution_result_mirrors_the_execute_plan_result() -> None:
    from rcerrt_msgs.action import ExecutePlan
    from rcerrt_msgs.msg import ExecutionResult

    assert (ExecutionResult.get_fields_and_field_types()
            == ExecutePlan.Result.get_fields_and_field_types())


def test_empty_request_means_scenario_defaults() -> None:
    """
    Check that an empty request "{}" must read as.

    Default scenario, its start and goal, defaults.
    """
    from rcerrt_msgs.msg import PlannerOptions
    from rcerrt_msgs.srv import ComputePlan

    request = ComputePlan.Request()
    assert request.scenario == ''
    assert request.start.particle_count == 0 and len(request.start.particles) == 0
    for corner in (request.goal.min, request.goal.max):
        assert (corner.x, corner.y, corner.theta) == (0.0, 0.0, 0.0)
    assert request.goal.fraction == 0.0
    options = request.options
    assert options.planner == '' and options.time_budget == 0.0 and options.gamma == 0.0
    assert options.seed == PlannerOptions.SEED_DEFAULT and options.particle_count == 0
    assert request.execute is False


def test_field_shapes() -> None:
    """Spot checks of the shapes the core and the nodes rely on."""
    from rcerrt_msgs.msg import Belief, ContactSignature, PlanNode, ReactivePlan

    assert len(Belief().covariance) == 9 and len(PlanNode().covariance) == 9
    with pytest.raises(AssertionError):  # conftest turns on ROS_PYTHON_CHECK_FIELDS
        Belief(covariance=[0.0] * 8)
    assert PlanNode.get_fields_and_field_types()['parent'] == 'int32'
    assert ReactivePlan.get_fields_and_field_types()['nodes'] == 'sequence<rcerrt_msgs/PlanNode>'
    signature = ContactSignature(travel=math.nan)
    restored = deserialize_message(serialize_message(signature), ContactSignature)
    assert math.isnan(restored.travel)
