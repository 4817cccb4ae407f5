"""
Plan execution (ROS-free): contact events from fingertip wrenches, the plan executor, traces.

The in-process simulation (:mod:`rcerrt_ros.execution.run`) and the model agreement check
(:mod:`rcerrt_ros.execution.agreement`) need pymunk and are imported from their modules.
"""

from rcerrt_ros.execution.events import ContactEvent, ContactEventDetector, SensedContacts
from rcerrt_ros.execution.executor import (ExecutionErrorCode, ExecutionState, ExecutorConfig,
                                           PlanExecutor, PrimitiveController, PrimitiveResult,
                                           Twist, ZERO_TWIST)
from rcerrt_ros.execution.log import EventKind, ExecutorEvent, TraceRecorder
from rcerrt_ros.execution.trace import ExecutionTrace, TraceFormatError

__all__ = ['ContactEvent', 'ContactEventDetector', 'SensedContacts', 'ExecutionErrorCode',
           'ExecutionState',
           'ExecutorConfig', 'EventKind', 'ExecutorEvent', 'TraceRecorder',
           'PlanExecutor', 'PrimitiveController',
           'PrimitiveResult', 'Twist',
           'ZERO_TWIST', 'ExecutionTrace', 'TraceFormatError']
