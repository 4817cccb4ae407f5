"""
The executor node's parameters (ROS-free): the one place of their defaults, ranges and meanings.

The defaults of the executor's behaviour are the in-process executor's
(:class:`~rcerrt_ros.execution.executor.ExecutorConfig` and the contact detector's), except where
:data:`NODE_DIFFERENCES` says otherwise and why.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from rcerrt_ros.execution.events import DEFAULT_DEBOUNCE, DEFAULT_OFF_THRESHOLD
from rcerrt_ros.execution.executor import ExecutorConfig
from rcerrt_ros.execution.replan import ReplanSettings
from rcerrt_ros.parameters.table import NodeTable, parameter
from rcerrt_ros.planning.request import MAX_ITERATION_BUDGET


@dataclass(frozen=True)
class NodeDifference:
    """
    A default of the executor node that differs from the in-process executor's.

    Attributes:
        node: The node's default.
        in_process: The in-process executor's (``ExecutorConfig`` or ``ExecutionOptions``).
        reason: Why the node needs another value.
    """

    node: float
    in_process: float
    reason: str


#: Where the executor node's defaults differ from the in-process executor's, and why.
NODE_DIFFERENCES = {
    'control_rate': NodeDifference(
        node=100.0, in_process=200.0,
        reason='twists cross the middleware at this rate; the in-process run steps its executor '
               'every 5 physics steps, without transport'),
    'engage_time': NodeDifference(
        node=0.1, in_process=ExecutorConfig.engage_time,
        reason='the node sees the pad reload at a slide start only after the twist and the '
               'wrenches have crossed DDS, the debounce and a control period'),
    'engage_limit': NodeDifference(
        node=0.3, in_process=ExecutorConfig.engage_limit,
        reason='a loaded machine can delay that reload beyond engage_time'),
}

_CORE = ExecutorConfig()


@dataclass(frozen=True)
class ExecutorParameters:
    """The executor node's parameters (see :mod:`rcerrt_ros.parameters.table`)."""

    scenario: str = parameter(
        'grasp', 'the gripper executed (sensors, rotation radius): a shipped name or a YAML path; '
        'a plan made for another scenario name is refused (INVALID_PLAN)')
    control_rate: float = parameter(
        NODE_DIFFERENCES['control_rate'].node, 'executor updates and twists on /gripper/cmd_vel',
        unit='Hz', low=10.0, high=1000.0)
    on_threshold: float = parameter(
        0.0, "a wrench sample above counts towards making contact; 0 = the scenario's "
        'planner.contact_force_threshold, which the planner predicts contacts with',
        unit='N', low=0.0, high=1000.0)
    off_threshold: float = parameter(
        DEFAULT_OFF_THRESHOLD, 'a sample below counts towards losing contact (hysteresis, at '
        'most on_threshold)', unit='N', low=0.001, high=1000.0)
    debounce: int = parameter(
        DEFAULT_DEBOUNCE, 'consecutive wrench samples for any contact change', low=1, high=100,
        details='15 ms at 200 Hz')
    speed: float = parameter(
        0.0, "commanded speed in the C-space metric; 0 = the scenario's planner.execution_speed, "
        'with which the planner predicts contact forces', unit='m/s', low=0.0, high=1.0)
    settle_time: float = parameter(
        _CORE.settle_time, 'wait after a motion stops before the signature is read', unit='s',
        low=0.001, high=5.0)
    engage_time: float = parameter(
        NODE_DIFFERENCES['engage_time'].node, 'a slide ignores contact losses this long after it '
        'starts', unit='s', low=0.0, high=5.0,
        details=f'The in-process executor uses {ExecutorConfig.engage_time:g} s: '
                f'{NODE_DIFFERENCES["engage_time"].reason}')
    engage_limit: float = parameter(
        NODE_DIFFERENCES['engage_limit'].node, 'after engage_time, the loss of a start contact '
        'not yet sensed again since the slide started does not end it until this long after its '
        'start; a contact sensed again counts from then on', unit='s', low=0.0, high=5.0,
        details=f'{NODE_DIFFERENCES["engage_limit"].reason} (`test/core/test_executor.py` '
                f'checks a 50 ms delay each way); the in-process executor uses '
                f'{ExecutorConfig.engage_limit:g} (off)')
    hold_time: float = parameter(
        _CORE.hold_time, 'a guarded or slide motion keeps its twist this long after its '
        'terminating contact event, and stops only if the event still holds then', unit='s',
        low=0.0, high=1.0,
        details='The hold lets the pads already in contact reload after the impact; an event '
                'gone by then (a pad chattering over a corner, a bounce) does not end the motion')
    timeout_factor: float = parameter(
        _CORE.timeout_factor, 'a primitive times out (TIMEOUT) after this times its nominal '
        'duration plus timeout_margin', low=1.0, high=100.0)
    timeout_margin: float = parameter(
        _CORE.timeout_margin, 'see timeout_factor', unit='s', low=0.0, high=600.0)
    sensor_timeout: float = parameter(
        _CORE.sensor_timeout, 'a sensor without a valid wrench this long fails the run with '
        'STALE_SENSORS (under use_sim_time simulated time, which pauses with the simulator)',
        unit='s, node clock', low=0.01, high=60.0)
    wall_sensor_timeout: float = parameter(
        2.0, 'the same on the wall clock, at least sensor_timeout: notices a stopped /clock or a '
        'dead simulator', unit='s, wall clock', low=0.01, high=60.0)
    normal_tolerance: float = parameter(
        _CORE.normal_tolerance, 'a chosen branch whose sensed normals differ more is logged as '
        'a warning', unit='rad', low=0.01, high=math.pi)
    accept_unloaded: bool = parameter(
        _CORE.accept_unloaded, 'also accept a signature that lacks expected contacts of pads '
        'sensing nothing at all (exact matches preferred)')
    pressed_margin: float = parameter(
        _CORE.pressed_margin, 'a connect stops as blocked (NO_MATCHING_BRANCH, replanned where '
        "replanning is on) once its pads are sensed in contact for longer than the plan's "
        'pressed_travel plus this much commanded travel', unit='m', low=0.0, high=1000.0,
        details='A contact that blocks a connect is otherwise seen only at its end, if at all. '
                'A large value turns the check off; plans without pressed_travel (not '
                'validated) are not checked')
    execute_latest_plan: bool = parameter(
        False, 'execute every plan received on /rcerrt/plan as it arrives (not the answers to '
        'replans)', settable=True)
    replan_on_unexpected: bool = parameter(
        False, 'replan in every run on an event that matches no branch (a goal may also ask with '
        'its replan_on_unexpected); read when a run starts', settable=True)
    max_replans: int = parameter(3, 'replans allowed in one run', low=1, high=100)
    max_fallbacks: int = parameter(
        ReplanSettings.max_fallbacks, 'replans allowed in one run from a guessed belief (no '
        'particle of the plan explained the event); a further unexplained event then fails the '
        'run with REPLAN_FAILED', low=0, high=100,
        details='A plan from a wrong guess can reach its goal node far from the goal, where the '
                'run would report success; 0 fails a run at the first event that nothing '
                'explains')
    replan_time_budget: float = parameter(
        20.0, 'planning time asked for per replan', unit='s', low=0.01, high=600.0)
    replan_max_iterations: int = parameter(
        0, 'planning iterations asked for per replan at most, whichever budget ends first (0: no '
        "limit); within it the answer does not depend on the planner's load", low=0,
        high=MAX_ITERATION_BUDGET)
    replan_timeout: float = parameter(
        10.0, 'how long to wait for the planner service to appear, and for its answer beyond '
        'replan_time_budget', unit='s, wall clock', low=0.1, high=600.0)
    replan_seed: int = parameter(
        1, 'seed of the replanning beliefs and of the planner seeds asked for (reproducible '
        'replans)')
    planner_service: str = parameter(
        '/rcerrt/make_plan', "the planner's ComputePlan service, asked for replans; its "
        'availability goes to /executor/status')


EXECUTOR_TABLE = NodeTable(
    node='executor', parameters=ExecutorParameters,
    config_header=(
        'Parameters of the executor node, written by `python -m rcerrt_ros.parameters --write`',
        'from rcerrt_ros/parameters/executor.py (docs/ros-interface.md).',
        '  ros2 run rcerrt_ros executor --ros-args --params-file config/executor.yaml',
        'use_sim_time: gripper_sim publishes /clock (config/gripper_sim.yaml: publish_clock,',
        'real_time_factor 4); against a simulator or robot on the wall clock set it false.'),
    standard={'use_sim_time': (True, "run on gripper_sim's /clock (needed at a real_time_factor "
                                     'other than 1)')})
