"""
The executor's structured log (ROS-free): typed entries, their states, and the trace they make.

Every step of an execution is one :class:`ExecutorEvent`: a kind (:class:`EventKind`), the plan
node, a readable message and a typed payload (:data:`PAYLOAD_TYPES`). One stream serves every
consumer: the in-process run records its trace from it (:class:`TraceRecorder`), the executor
node publishes each entry on ``/executor/status`` with its kind and payload fields, and the demo
turns those messages back into entries for the same recorder, so nothing parses the message
text. :func:`entry_states` gives the state each entry is published with.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from enum import StrEnum
from typing import Any, Union


class EventKind(StrEnum):
    """The kind of an executor log entry."""

    START = 'start'
    ACTION = 'action'
    CONTACT = 'contact'
    STOP = 'stop'
    SIGNATURE = 'signature'
    BRANCH = 'branch'
    MARGIN = 'margin'
    UNLOADED = 'unloaded'
    ARRIVE = 'arrive'
    JOIN = 'join'
    SUCCEEDED = 'succeeded'
    FAILED = 'failed'
    CANCELED = 'canceled'
    REPLAN = 'replan'
    REPLANNED = 'replanned'

    @property
    def ends_plan(self) -> bool:
        """Tell whether the entry ends a plan's execution (the run's, unless it replans)."""
        return self in (EventKind.SUCCEEDED, EventKind.FAILED, EventKind.CANCELED)

    @property
    def quiet(self) -> bool:
        """Tell whether the entry comes at the sensor rate and is not published as a status."""
        return self is EventKind.CONTACT


class _Payload:
    """JSON form shared by the payloads: their fields, tuples as lists."""

    def to_dict(self) -> dict[str, Any]:
        """Return the JSON-friendly form (the ``data`` of a trace's log entry)."""
        return {item.name: _plain(getattr(self, item.name)) for item in fields(self)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> '_Payload':
        """Return the payload of a trace's log entry (inverse of :meth:`to_dict`)."""
        return cls(**{item.name: _typed(data[item.name]) for item in fields(cls)})


def _plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_plain(item) for item in value]
    if isinstance(value, Mapping):
        return {key: _plain(item) for key, item in value.items()}
    return value


def _typed(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_typed(item) for item in value)
    if isinstance(value, Mapping):
        return {key: _typed(item) for key, item in value.items()}
    return value


@dataclass(frozen=True)
class ActionStarted(_Payload):
    """A primitive started: its type (``connect``, ``guarded``, ``slide``), motion and targets."""

    type: str  # noqa: A003 - the trace's key for the action type
    motion: tuple[float, float, float]
    targets: tuple[int, ...]
    start_keys: tuple[str, ...]


@dataclass(frozen=True)
class PrimitiveStopped(_Payload):
    """A motion stopped: why (``PrimitiveReason`` name) and after how far [m]."""

    reason: str
    travel: float


@dataclass(frozen=True)
class SignatureRead(_Payload):
    """The signature read at a primitive's end: contacts, normals per sensor, travel [m]."""

    keys: tuple[str, ...]
    normals: Mapping[str, tuple[float, float]]
    travel: float
    travel_bin: int
    reason: str


@dataclass(frozen=True)
class BranchChosen(_Payload):
    """A branch point passed: the child chosen on the sensed contacts."""

    child: int
    keys: tuple[str, ...]
    travel_bin: int


@dataclass(frozen=True)
class MarginAccepted(_Payload):
    """A reading taken as the expected contacts within the observation margins."""

    keys: tuple[str, ...]
    expected: tuple[str, ...]


@dataclass(frozen=True)
class UnloadedAccepted(_Payload):
    """Expected contacts accepted unsensed (taken as touching without load)."""

    missing: tuple[str, ...]


@dataclass(frozen=True)
class Arrived(_Payload):
    """A plan node reached."""

    node: int


@dataclass(frozen=True)
class Joined(_Payload):
    """A join followed: execution continues at another node."""

    join: int


@dataclass(frozen=True)
class ContactsChanged(_Payload):
    """The sensed contacts changed (``sensor.side`` names made and lost)."""

    made: tuple[str, ...]
    lost: tuple[str, ...]


@dataclass(frozen=True)
class RunEnded(_Payload):
    """A plan failed or was canceled: the ``ExecutionErrorCode`` value."""

    code: int


@dataclass(frozen=True)
class ReplanAsked(_Payload):
    """A new plan asked for, from a belief built on the sensed contacts."""

    plan: int
    sensed: tuple[str, ...]
    travel: float
    fallback: bool
    explained: int


@dataclass(frozen=True)
class Replanned(_Payload):
    """A new plan came: its index in the run and its size."""

    plan: int
    nodes: int


EventPayload = Union[ActionStarted, PrimitiveStopped, SignatureRead, BranchChosen, MarginAccepted,
                     UnloadedAccepted, Arrived, Joined, ContactsChanged, RunEnded, ReplanAsked,
                     Replanned]
#: The payload type of each kind; the kinds not listed have none.
PAYLOAD_TYPES: dict[EventKind, type] = {
    EventKind.ACTION: ActionStarted, EventKind.STOP: PrimitiveStopped,
    EventKind.SIGNATURE: SignatureRead, EventKind.BRANCH: BranchChosen,
    EventKind.MARGIN: MarginAccepted, EventKind.UNLOADED: UnloadedAccepted,
    EventKind.ARRIVE: Arrived, EventKind.JOIN: Joined, EventKind.CONTACT: ContactsChanged,
    EventKind.FAILED: RunEnded, EventKind.CANCELED: RunEnded, EventKind.REPLAN: ReplanAsked,
    EventKind.REPLANNED: Replanned,
}


@dataclass(frozen=True)
class ExecutorEvent:
    """
    One entry of the executor's structured log.

    Attributes:
        time: When it happened [s].
        kind: What happened.
        node: The plan node concerned (the current node; for ``action`` the node it leaves).
        message: Readable text.
        payload: The details, of the kind's type in :data:`PAYLOAD_TYPES` (None for ``start``
            and ``succeeded``).

    Raises:
        TypeError: for a payload of another type than the kind's.
    """

    time: float
    kind: EventKind
    node: int
    message: str
    payload: EventPayload | None = None

    def __post_init__(self) -> None:
        expected = PAYLOAD_TYPES.get(self.kind)
        if (type(self.payload) is not expected) if expected else self.payload is not None:
            raise TypeError(f'a {self.kind} entry carries {type(self.payload).__name__}, not '
                            f'{getattr(expected, "__name__", "nothing")}')

    def to_dict(self) -> dict:
        """Return the JSON-friendly form (a trace's ``executor_log`` entry)."""
        return {'time': self.time, 'kind': str(self.kind), 'node': self.node,
                'message': self.message,
                'data': {} if self.payload is None else self.payload.to_dict()}

    @classmethod
    def from_dict(cls, entry: Mapping[str, Any]) -> 'ExecutorEvent':
        """Return the entry of a trace's ``executor_log`` (inverse of :meth:`to_dict`)."""
        kind = EventKind(entry['kind'])
        payload_type = PAYLOAD_TYPES.get(kind)
        payload = payload_type.from_dict(entry['data']) if payload_type else None
        return cls(float(entry['time']), kind, int(entry['node']), str(entry['message']),
                   payload)


def describe_events(events: Sequence[ExecutorEvent]) -> str:
    """Return log entries as readable lines, ``[time s] kind message``."""
    return '\n'.join(f'[{e.time:8.3f} s] {e.kind:9s} {e.message}' for e in events)


def entry_states(kinds: Sequence[EventKind], run_ended: bool) -> list[str]:
    """
    Return the ``/executor/status`` state of each new log entry of a run, in order.

    A terminal state is terminal: only the run's last ending entry (``succeeded``, ``failed``,
    ``canceled``), and only once the run has ended, is published with it. An ending entry before it
    is a plan of a replanning run that stopped on an event no branch matched, after which the run
    asked for a new plan: it is ``REPLANNING``, as is the ``replan`` entry; the rest are
    ``EXECUTING``.

    Args:
        kinds: Kinds of the new entries, oldest first.
        run_ended: Whether the run is in a terminal state now.

    Returns:
        One ``ExecutionState`` name per entry.
    """
    ending = [index for index, kind in enumerate(kinds) if EventKind(kind).ends_plan]
    final = ending[-1] if ending and run_ended else None
    states = []
    for index, kind in enumerate(kinds):
        if index == final:
            states.append(str(kind).upper())
        elif EventKind(kind).ends_plan or kind == EventKind.REPLAN:
            states.append('REPLANNING')
        else:
            states.append('EXECUTING')
    return states


@dataclass
class TraceRecorder:
    """
    Records a run's actions and branch decisions from its log entries, with the true pose.

    The one reader of the log for traces: the in-process run feeds it every entry of every plan,
    the demo the entries it hears on ``/executor/status``. The entries become the trace's
    ``actions`` and ``branch_decisions`` (schema: :mod:`rcerrt_ros.execution.trace`).

    Attributes:
        actions: The recorded action starts.
        branch_decisions: The recorded branch decisions.
        plan: Index of the plan being executed: 0, then 1 after the first replan.
    """

    actions: list[dict[str, Any]] = field(default_factory=list)
    branch_decisions: list[dict[str, Any]] = field(default_factory=list)
    plan: int = 0

    def record(self, event: ExecutorEvent, pose: Sequence[float] | None,
               plan: int | None = None) -> None:
        """
        Record one log entry.

        Args:
            event: The entry.
            pose: The true pose then (None where the recorder has none yet).
            plan: The plan the entry belongs to; None to count the ``replanned`` entries seen.
        """
        if event.kind is EventKind.REPLANNED and plan is None:
            self.plan = event.payload.plan
        index = self.plan if plan is None else plan
        if event.kind is EventKind.ACTION:
            action: ActionStarted = event.payload
            self.record_action(event.time, event.node, action.targets, action.type,
                               action.motion, pose, index)
        elif event.kind is EventKind.BRANCH:
            branch: BranchChosen = event.payload
            self.record_branch(event.time, event.node, branch.child, branch.keys, event.message,
                               pose, index)

    def record_action(self, time: float, node: int, targets: Sequence[int], action_type: str,
                      motion: Sequence[float], pose: Sequence[float] | None, plan: int) -> None:
        """Record an action start (the fields of an ``action`` entry), at ``pose``."""
        self.actions.append({'t': time, 'node': node, 'targets': [int(t) for t in targets],
                             'type': action_type, 'motion': [float(v) for v in motion],
                             'pose': _pose(pose), 'plan': plan})

    def record_branch(self, time: float, node: int, child: int, keys: Sequence[str], text: str,
                      pose: Sequence[float] | None, plan: int) -> None:
        """Record a branch decision (the fields of a ``branch`` entry), at ``pose``."""
        self.branch_decisions.append({'t': time, 'node': node, 'child': int(child),
                                      'keys': list(keys), 'text': text, 'pose': _pose(pose),
                                      'plan': plan})


def _pose(pose: Sequence[float] | None) -> list[float] | None:
    return None if pose is None else [float(v) for v in pose]
