"""
The ROS-free plan executor: a state machine that runs a branching plan from sensed contacts.

:class:`PlanExecutor` is driven by a timer loop: the caller (the in-process simulation of
:mod:`rcerrt_ros.execution.run`, or the ROS executor node) calls :meth:`PlanExecutor.update` with
the current time and the sensed contacts of :meth:`ContactEventDetector.current
<rcerrt_ros.execution.events.ContactEventDetector.current>`, and sends the returned :class:`Twist`
(world frame) to the gripper. The executor never reads ground truth: it only knows the twists it
commanded (dead-reckoned commanded displacement) and the sensed contacts.

Primitives (one :class:`PrimitiveController` each; also used by
:mod:`rcerrt_ros.execution.agreement`):

* **connect**: move the commanded displacement at :attr:`ExecutorConfig.speed` and stop. A
  connect during which the pads are sensed in contact for much longer than the planner's model
  predicts is *blocked* (below) and stops there.
* **guarded**: move along the direction until a *new* sensed contact (a ``sensor.side`` that is not
  in the signature at the primitive's start) or until the maximum length has been commanded.
* **slide**: move along the direction (which already presses into the contact) until the sensed
  contact set differs from the one at the start, or the length has been commanded.

A sensor whose reading moves to another side that the observation margins cannot tell from its
start side (:meth:`SensedContacts.read_as <rcerrt_ros.execution.events.SensedContacts.read_as>`)
counts as on its start side for both: friction turns a dragged pad's force, and a reading near a
class boundary then flips without any change of contact. The planner's model ends its motions by
the same rule.

A guarded or slide motion that senses its terminating event keeps its twist for
:attr:`ExecutorConfig.hold_time` (30 ms) before it stops: the impact of a new contact briefly
unloads the pads already touching, and the hold lets the forces return to the quasi-static ones the
planner's model has (see :mod:`rcerrt_ros.execution.agreement`). It stops only if the event still
holds at the end of the hold: a pad riding over a corner chatters (contact lost, back for a few
milliseconds, lost again), and a stop on the contact that came back would read the start
signature after a "change", which the quasi-static model never predicts.

The speed is measured in the planner's C-space metric ``sqrt(dx^2 + dy^2 + (rho dtheta)^2)`` with
``rho`` = the scenario's ``planner.rotation_radius``; the twist is constant during a primitive, so
the gripper follows the same straight C-space line as the planner's model. A twist is integrated
over the time until the next update (the dead-reckoned displacement); the last update of a motion
scales the twist so that the commanded length is met exactly when updates come at a steady rate.

When the motion ends the executor commands zero twist and waits :attr:`ExecutorConfig.settle_time`
(longer than the detector's debounce) before it reads the *signature*. The signature is the set of
sensed contacts **when the motion stopped**, plus contacts whose debounce completed during the
settle. Contacts that are lost during the settle are not removed: once the command is zero nothing
presses the pads any more (a velocity-tracking gripper holds no preload; in the pymunk simulator
the force drops to zero within a step), so a loss there is the pad unloading, not a contact event.
For the same reason the contact set a primitive starts from is the signature the executor
*believes* (the expected signature of the current plan node, which matched the previous reading),
not the detector's unloaded state; and a slide ignores contact losses during its first
:attr:`ExecutorConfig.engage_time` seconds while its press reloads the contact. A start contact
that has not been sensed again by then (the reload reached the detector late, as over a middleware)
is waited for up to :attr:`ExecutorConfig.engage_limit`: its loss counts once it has been sensed
again.

At a branch point the child whose expected signature has the sensed keys is chosen; with
proprioception (``plan.proprioception``), the nearest travel bin among them, where the travel is
the dead-reckoned commanded motion until the event. The planner's travel is the distance actually
moved (translation plus ``rho`` times rotation); the executor cannot measure that without ground
truth, but a guarded move only moves while commanded, so the commanded-until-event distance differs
from it by the compliant deviation in contact (the part of the command a silent contact blocks) and
by the detection latency and the hold (debounce, one update period and the hold: about 4 mm at 0.1
m/s, well under a travel bin). Remaining ties are broken by the nearest normals. At a node that is
not a branch point the sensed keys must equal the expected ones
(:attr:`ExecutorConfig.accept_unloaded` relaxes both checks for pads that sense nothing). When
nothing matches, the executor commands zero twist and fails with
:attr:`ExecutionErrorCode.NO_MATCHING_BRANCH` and a message naming the sensed event and the
expected ones. ``join`` links are followed; reaching a goal node succeeds.

A connect is judged by the signature at its end, so a contact that blocks the gripper on the way
would go unseen: the motion would end on its dead-reckoned length, and the plan would go on, or
report success, far from where it believes the gripper is. So the executor adds up the commanded
travel while any pad is sensed in contact (the *pressed* travel) and stops the connect
(:attr:`StopReason.BLOCKED <rcerrt_ros.planning.forward_model.StopReason.BLOCKED>`) once that
exceeds what the model let the plan's successful particles press
(:attr:`PlanNode.pressed_travel <rcerrt_ros.planning.plan.PlanNode.pressed_travel>`) by
:attr:`ExecutorConfig.pressed_margin`. It then fails with ``NO_MATCHING_BRANCH``: the sensed
contact matches nothing the plan expects, and a replanning executor replans from the truncated
connect. A plan without the figure (not validated) is not checked.

Every step is logged with :mod:`logging` and recorded in :attr:`PlanExecutor.events`
(:class:`ExecutorEvent`), a structured log a demo can print with
:meth:`PlanExecutor.describe_events`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from enum import Enum, IntEnum
import logging
import math
from typing import Any

import numpy as np
from rcerrt_ros.exceptions import PlanFormatError, ProblemError
from rcerrt_ros.execution.events import SensedContacts
from rcerrt_ros.execution.log import (ActionStarted, Arrived, BranchChosen, ContactsChanged,
                                      describe_events, EventKind, EventPayload, ExecutorEvent,
                                      Joined, MarginAccepted, PrimitiveStopped, RunEnded,
                                      SignatureRead, UnloadedAccepted)
from rcerrt_ros.planning.forward_model import Action, ActionType, StopReason
from rcerrt_ros.planning.plan import describe_contacts, Plan, PlanNode, Signature
from rcerrt_ros.planning.scenario import Scenario

_LOG = logging.getLogger(__name__)


class ExecutionErrorCode(IntEnum):
    """Result codes, numbered as in ``rcerrt_msgs/action/ExecutePlan``."""

    NONE = 0
    INVALID_PLAN = 1
    NO_MATCHING_BRANCH = 2
    STALE_SENSORS = 3
    CANCELED = 4
    PREEMPTED = 5
    TIMEOUT = 6
    GOAL_NOT_REACHED = 7
    REPLAN_FAILED = 8
    SENSORS_LOST = 9
    SENSORS_RESTARTED = 10
    INTERNAL_ERROR = 11


class ExecutionState(str, Enum):
    """Executor states, spelled as the constants of ``rcerrt_msgs/msg/ExecutorStatus``."""

    IDLE = 'IDLE'
    EXECUTING = 'EXECUTING'
    REPLANNING = 'REPLANNING'
    SUCCEEDED = 'SUCCEEDED'
    FAILED = 'FAILED'
    CANCELED = 'CANCELED'

    @property
    def terminal(self) -> bool:
        """Whether execution has ended."""
        return self in (ExecutionState.SUCCEEDED, ExecutionState.FAILED, ExecutionState.CANCELED)


@dataclass(frozen=True)
class Twist:
    """
    A commanded twist of the gripper frame, world frame.

    Attributes:
        vx: Velocity of the palm centre along world x [m/s].
        vy: Velocity along world y [m/s].
        omega: Angular velocity [rad/s].
    """

    vx: float = 0.0
    vy: float = 0.0
    omega: float = 0.0

    @classmethod
    def from_array(cls, values: np.ndarray) -> 'Twist':
        """From ``(vx, vy, omega)``."""
        return cls(float(values[0]), float(values[1]), float(values[2]))

    def as_array(self) -> np.ndarray:
        """``(vx, vy, omega)`` as an array."""
        return np.array([self.vx, self.vy, self.omega])

    @property
    def is_zero(self) -> bool:
        """Whether every component is zero."""
        return self.vx == 0.0 and self.vy == 0.0 and self.omega == 0.0


#: The zero twist (stop).
ZERO_TWIST = Twist()


@dataclass(frozen=True)
class ExecutorConfig:
    """
    Parameters of :class:`PlanExecutor` and :class:`PrimitiveController`.

    Attributes:
        speed: Commanded speed in the C-space metric [m/s]. With the pymunk ``'damper'`` tracking
            the contact force of a blocked motion is about ``damping * speed`` times the normal
            share of the command (8 N at 0.1 m/s straight into a surface): too slow and glancing
            contacts stay below the detector's threshold, too fast and the force and torque
            bounds saturate (the damper then no longer follows the planner's metric).
        rotation_radius: ``rho`` of the C-space metric [m/rad] (the scenario's planner setting).
        settle_time: Wait after a motion stops before the signature is read [s]; must exceed the
            detector's debounce (3 samples at 1 kHz) plus the gripper's velocity lag.
        engage_time: During this time after a slide starts, contact losses do not end it [s]
            (its press reloads the contact the settle unloaded).
        engage_limit: After ``engage_time``, the loss of a start contact that has not been sensed
            again since the slide started is still ignored until this time after the start [s];
            a start contact sensed again counts from then on. At most ``engage_time`` (the
            default, 0) it adds nothing. For links whose delay can exceed ``engage_time``: the
            executor node's reload is seen after the twist's and the wrench's trips.
        hold_time: When a guarded or slide motion senses its terminating contact change, it keeps
            the twist this long before it stops [s]. The impact of a new contact briefly unloads
            the pads already in contact (the gripper's momentum; the damper needs about
            ``mass / damping`` = 12.5 ms to press them again), which the quasi-static planner model
            does not have; after the hold the forces are the quasi-static ones of the command.
            At 0.1 m/s the hold adds 3 mm of commanded motion, most of it blocked by the contact.
            The motion stops only if its event still holds when the hold ends; else (no new
            contact is sensed any more and no start contact is lost that counts: a pad chattering
            over a corner, a bounce) it goes on.
        timeout_factor: A primitive times out after ``timeout_factor`` times its nominal
            duration (length / speed + settle) plus ``timeout_margin``.
        timeout_margin: See ``timeout_factor`` [s].
        sensor_timeout: Sensed contacts older than this fail with ``STALE_SENSORS`` [s]; also
            the grace period after :meth:`PlanExecutor.start` for the first reading.
        normal_tolerance: Informational: a chosen branch whose expected normals deviate more
            than this [rad] from the sensed ones is logged as a warning.
        accept_unloaded: Also accept a non-empty signature that lacks expected contacts of pads
            which sense nothing at all (exact matches are preferred). The planner's model counts a
            pad that touches as sensed even when the command does not press it, while the force
            sensor reads nothing then (see :mod:`rcerrt_ros.execution.agreement`); off by default
            (strict).
        pressed_margin: A connect stops as blocked once its pads have been sensed in contact for
            more than the plan's ``pressed_travel`` plus this much commanded travel [m, C-space
            metric]; ``inf`` turns the check off. It covers what the model does not have: a
            gripper that tracks the command otherwise, and a true start centimetres away from
            the particles. (``benchmarks/results/core-pressed-connects.txt`` measures it.)
    """

    speed: float = 0.1
    rotation_radius: float = 0.5
    settle_time: float = 0.05
    engage_time: float = 0.05
    engage_limit: float = 0.0
    hold_time: float = 0.03
    timeout_factor: float = 2.0
    timeout_margin: float = 2.0
    sensor_timeout: float = 0.5
    normal_tolerance: float = 0.6
    accept_unloaded: bool = False
    pressed_margin: float = 0.3

    def __post_init__(self) -> None:
        for name in ('speed', 'rotation_radius', 'settle_time', 'timeout_factor', 'sensor_timeout',
                     'normal_tolerance'):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ProblemError(f'executor.{name}',
                                   f'must be a finite number > 0, got {value!r}')
        if math.isnan(self.pressed_margin) or self.pressed_margin < 0.0:
            raise ProblemError('executor.pressed_margin',
                               f'must be a number >= 0 (inf: off), got {self.pressed_margin!r}')
        for name in ('engage_time', 'engage_limit', 'hold_time', 'timeout_margin'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ProblemError(f'executor.{name}',
                                   f'must be a finite number >= 0, got {value!r}')
        if self.timeout_factor < 1.0:
            raise ProblemError('executor.timeout_factor',
                               f'must be >= 1, got {self.timeout_factor!r}')

    @classmethod
    def from_scenario(cls, scenario: Scenario, **overrides: Any) -> 'ExecutorConfig':
        """
        Return the defaults with the scenario's rotation radius and speed, then ``overrides``.

        The speed is the scenario's ``planner.execution_speed``, with which the planner predicts
        contact forces.

        Raises:
            ProblemError: for an out-of-range value.
        """
        return replace(cls(rotation_radius=float(scenario.planner.rotation_radius),
                           speed=float(scenario.planner.execution_speed)), **overrides)

    @property
    def metric(self) -> np.ndarray:
        """Per-axis weights of the C-space metric ``(1, 1, rho)``."""
        return np.array([1.0, 1.0, self.rotation_radius])

    def length(self, motion: np.ndarray) -> float:
        """Length of a C-space displacement in the metric [m]."""
        return float(np.linalg.norm(np.asarray(motion, dtype=float) * self.metric))


# -------------------------------------------------------------------------------------- primitives

@dataclass(frozen=True)
class PrimitiveResult:
    """
    What one primitive ended with.

    Attributes:
        keys: The signature's ``sensor.side`` keys (see the module docstring for how it is read).
        normals: Unit normal per sensor in contact, gripper frame.
        travel: Dead-reckoned commanded motion until the motion stopped [m, C-space metric].
        displacement: Dead-reckoned commanded displacement ``(dx, dy, dtheta)``.
        reason: Why the motion stopped (``LENGTH_REACHED``, ``SENSED_CONTACT``,
            ``CONTACT_CHANGED``, ``BLOCKED``).
        started: Time the primitive started [s].
        stopped: Time the motion stopped [s].
        finished: Time the signature was read [s].
        alternatives: Per sensor in contact, the sides its reading may be read as within the
            observation margins (its own included; see :class:`SensedContacts`).
        pressed: Dead-reckoned commanded travel while any pad was sensed in contact [m].
    """

    keys: frozenset[str]
    normals: dict[str, np.ndarray]
    travel: float
    displacement: np.ndarray
    reason: StopReason
    started: float
    stopped: float
    finished: float
    alternatives: dict[str, frozenset[str]] = field(default_factory=dict)
    pressed: float = 0.0

    def matches_within_margin(self, expected: frozenset[str]) -> bool:
        """
        Whether the reading is ``expected`` within the observation margins.

        The same sensors in contact, each on a side its reading may be read as.
        """
        sensed = {key.split('.', 1)[0] for key in self.keys}
        if {key.split('.', 1)[0] for key in expected} != sensed or len(expected) != len(sensed):
            return False
        for key in expected:
            sensor, side = key.split('.', 1)
            if key not in self.keys and side not in self.alternatives.get(sensor, frozenset()):
                return False
        return True


class PrimitivePhase(str, Enum):
    """Phase of a :class:`PrimitiveController`."""

    MOVING = 'moving'
    SETTLING = 'settling'
    DONE = 'done'


class PrimitiveController:
    """
    Runs one motion primitive with the executor's termination rules.

    Args:
        action: The primitive.
        start_keys: The ``sensor.side`` keys believed in contact at the start (the signature of the
            current plan node); a guarded move ends on a key not among them, a slide on any change.
        config: Speed, settle and engage times.
        now: Start time [s].
        pressed_limit: A connect stops as ``BLOCKED`` once its pressed travel exceeds this [m]
            (``inf``: never).
    """

    def __init__(self, action: Action, start_keys: frozenset[str], config: ExecutorConfig,
                 now: float, pressed_limit: float = math.inf) -> None:
        self.action = action
        self.start_keys = frozenset(start_keys)
        self.config = config
        self.started = float(now)
        self.length = config.length(action.motion)
        self._twist = (np.asarray(action.motion, dtype=float) * (config.speed / self.length)
                       if self.length > 1e-12 else np.zeros(3))
        self.nominal_duration = self.length / config.speed + config.settle_time
        self.phase = PrimitivePhase.MOVING if self.length > 1e-12 else PrimitivePhase.SETTLING
        self.travel = 0.0
        self.pressed_limit = (float(pressed_limit) if action.type == ActionType.CONNECT
                              else math.inf)
        #: Commanded travel while any pad was sensed in contact [m].
        self.pressed = 0.0
        self._touching = False
        self.displacement = np.zeros(3)
        self.reason = StopReason.LENGTH_REACHED
        self.stopped = self.started if self.phase is PrimitivePhase.SETTLING else math.nan
        self.result: PrimitiveResult | None = None
        self._last_time = self.started
        self._last_dt = 0.0
        self._speed_now = 0.0
        self._latched_keys: frozenset[str] = frozenset()
        self._latched_normals: dict[str, np.ndarray] = {}
        self._latched_alternatives: dict[str, frozenset[str]] = {}
        self._hold_until: float | None = None
        #: Start contacts sensed again since the slide started (their loss is a contact change).
        self._engaged_keys: frozenset[str] = frozenset()

    @property
    def done(self) -> bool:
        """Whether the signature has been read."""
        return self.phase is PrimitivePhase.DONE

    def update(self, now: float, sensed: SensedContacts) -> Twist:
        """
        Advance the primitive.

        Args:
            now: Current time [s] (non-decreasing).
            sensed: The sensed contacts now.

        Returns:
            The twist to command until the next update.
        """
        now = float(now)
        dt = max(now - self._last_time, 0.0)
        self._last_time = now
        if self.phase is PrimitivePhase.MOVING:
            self.travel += self._speed_now * dt
            if self._touching:
                self.pressed += self._speed_now * dt
            self._touching = bool(sensed.sides)
            self.displacement = self.displacement + self._twist * (self._speed_now
                                                                   / self.config.speed) * dt
            if dt > 0.0:
                self._last_dt = dt
            reason = self._stop_reason(now, sensed)
            if reason is not None:
                self._stop(now, sensed, reason)
            else:
                remaining = self.length - self.travel
                speed = self.config.speed
                if 0.0 < self._last_dt and remaining < speed * self._last_dt:
                    speed = remaining / self._last_dt
                self._speed_now = speed
                return Twist.from_array(self._twist * (speed / self.config.speed))
        if self.phase is PrimitivePhase.SETTLING:
            self._absorb_settling(sensed)
            if now - self.stopped >= self.config.settle_time - 1e-9:
                self.phase = PrimitivePhase.DONE
                self.result = PrimitiveResult(self._latched_keys, dict(self._latched_normals),
                                              self.travel,
                                              self.displacement.copy(), self.reason, self.started,
                                              self.stopped,
                                              now, dict(self._latched_alternatives),
                                              self.pressed)
        self._speed_now = 0.0
        return ZERO_TWIST

    def _stop_reason(self, now: float, sensed: SensedContacts) -> StopReason | None:
        """
        Why the motion stops now, or None.

        A terminating event first starts the hold, and the motion stops at its end only if the
        event still holds then (else the motion goes on). A blocked connect stops at once.
        """
        if self.pressed > self.pressed_limit:
            return StopReason.BLOCKED
        length_out = self.travel >= self.length - 1e-9
        if self._hold_until is None:
            if length_out:
                return self.reason
            event = self._event(now, sensed)
            if event is None:
                return None
            self.reason = event
            self._hold_until = now + self.config.hold_time
        if not length_out and now < self._hold_until - 1e-9:
            return None
        if self._event(now, sensed) is None:
            # A transient (e.g. a pad that chattered over a corner): no new contact is sensed any
            # more and no start contact is lost that counts, so there is no event to branch on.
            self._hold_until = None
            self.reason = StopReason.LENGTH_REACHED
            return self.reason if length_out else None
        return self.reason

    def _event(self, now: float, sensed: SensedContacts) -> StopReason | None:
        """
        Return the terminating contact event of a guarded or slide motion, if it happened.

        A sensor that moved to another side within the observation margins of its start side
        still counts as on its start side (as in the planner's model): friction turns a dragged
        pad's force, and such a flip is no event the plan can branch on.
        """
        keys = sensed.read_as(self.start_keys)
        if self.action.type == ActionType.GUARDED and keys - self.start_keys:
            return StopReason.SENSED_CONTACT
        if self.action.type == ActionType.SLIDE:
            if keys - self.start_keys:
                return StopReason.CONTACT_CHANGED
            self._engaged_keys |= self.start_keys & keys
            lost = self.start_keys - keys
            elapsed = now - self.started
            if lost and elapsed >= self.config.engage_time and (
                    lost & self._engaged_keys or elapsed >= self.config.engage_limit):
                return StopReason.CONTACT_CHANGED
        return None

    def _stop(self, now: float, sensed: SensedContacts, reason: StopReason) -> None:
        self.phase = PrimitivePhase.SETTLING
        self.stopped = now
        self.reason = reason
        self._latched_keys = sensed.sides
        self._latched_normals = {name: np.asarray(n, dtype=float).copy() for name,
                                 n in sensed.normals.items()}
        self._latched_alternatives = dict(sensed.alternatives)

    def _absorb_settling(self, sensed: SensedContacts) -> None:
        """Add contacts made during the settle on sensors that had none when the motion stopped."""
        latched_sensors = {key.split('.', 1)[0] for key in self._latched_keys}
        for sensor, side in sensed.contacts:
            if sensor not in latched_sensors:
                self._latched_keys = self._latched_keys | {f'{sensor}.{side}'}
                self._latched_normals[sensor] = np.asarray(sensed.normals[sensor],
                                                           dtype=float).copy()
                if sensor in sensed.alternatives:
                    self._latched_alternatives[sensor] = sensed.alternatives[sensor]
                latched_sensors.add(sensor)


# ---------------------------------------------------------------------------------------- executor

def plan_problem(plan: Plan) -> str:
    """
    Return why ``plan`` cannot be executed, or an empty string.

    The checks :meth:`PlanExecutor.start` makes before it begins (``INVALID_PLAN``): a valid
    plan, finite 3-vector motions, one action for all children of a branch point, and more than
    one child only at branch points.
    """
    try:
        plan.validate()
    except PlanFormatError as error:
        return str(error)
    for node in plan.nodes:
        if node.action is not None:
            motion = np.asarray(node.action.motion, dtype=float)
            if motion.shape != (3,) or not np.all(np.isfinite(motion)):
                return f'nodes[{node.id}].action.motion is not 3 finite numbers'
        if node.is_branch_point:
            actions = {(plan.nodes[c].action.type, tuple(plan.nodes[c].action.motion))
                       for c in node.children}
            if len(actions) != 1:
                return f'nodes[{node.id}] is a branch point whose children have different actions'
        elif len(node.children) > 1:
            return f'nodes[{node.id}] has {len(node.children)} children but is not a branch point'
    return ''


def stale_reading(received: Mapping[str, float], now: float, since: float, timeout: float,
                  limit: str) -> str:
    """
    Return why the sensor readings are stale on one clock, or an empty string.

    The one stale-sensor rule of every executor: a reading older than ``timeout`` is stale, and a
    source without a reading since the run started counts from the start (so that a run does not
    fail on a reading that came before it, nor wait forever for a first one).

    Args:
        received: Time of the latest reading per source on that clock (NaN: none yet), by the
            source's name in the message (e.g. ``/gripper/left_fingertip/wrench``).
        now: The time now on that clock.
        since: Start of the run on that clock.
        timeout: Largest age allowed [s].
        limit: Name of the limit, for the message (e.g. ``sensor_timeout``).
    """
    for source, stamp in received.items():
        seen_since_start = not math.isnan(stamp) and stamp >= since
        age = now - (stamp if seen_since_start else since)
        if age > timeout:
            what = (f'the last wrench on {source} is {age:.2f} s old' if seen_since_start
                    else f'no wrench on {source} in the {age:.2f} s since the start')
            return f'{what} ({limit} {timeout:.2f} s)'
    return ''


def describe_sensed(keys: frozenset[str], normals: dict[str, np.ndarray],
                    travel_bin: int = -1) -> str:
    """Return a sensed signature as :func:`describe_contacts` writes it, sorted by key."""
    return describe_contacts([(key, normals.get(key.split('.', 1)[0])) for key in sorted(keys)],
                             travel_bin)


class PlanExecutor:
    """
    Executes a :class:`~rcerrt_ros.planning.plan.Plan` from sensed contacts.

    No ROS, no ground truth.

    Args:
        plan: The plan.
        config: Executor parameters (use :meth:`ExecutorConfig.from_scenario`).

    Usage::

        executor = PlanExecutor(plan, ExecutorConfig.from_scenario(scenario))
        executor.start(now)
        while not executor.state.terminal:
            twist = executor.update(now, detector.current())
            send(twist)
    """

    def __init__(self, plan: Plan, config: ExecutorConfig | None = None) -> None:
        self.plan = plan
        self.config = config if config is not None else ExecutorConfig()
        self._state = ExecutionState.IDLE
        self._error_code = ExecutionErrorCode.NONE
        self._error_msg = ''
        self._current = plan.root if plan.nodes else -1
        self._target: list[int] = []
        self._primitive: PrimitiveController | None = None
        self._believed_keys: frozenset[str] = frozenset()
        self._last_sensed: frozenset[str] = frozenset()
        self._started = math.nan
        self._primitive_deadline = math.inf
        self._root_checked = False
        self._last_now = math.nan
        self.visited_nodes: list[int] = []
        self.branches_taken: list[str] = []
        self.events: list[ExecutorEvent] = []
        self.primitive_results: list[PrimitiveResult] = []
        self.primitive_count = 0
        self.last_twist = ZERO_TWIST

    # ------------------------------------------------------------------ properties
    @property
    def state(self) -> ExecutionState:
        """IDLE, EXECUTING, SUCCEEDED, FAILED or CANCELED."""
        return self._state

    @property
    def current_node(self) -> int:
        """Return the plan node reached last (the one the running primitive leaves)."""
        return self._current

    @property
    def target_nodes(self) -> list[int]:
        """Return the nodes the running primitive may arrive at (several at a branch point)."""
        return list(self._target)

    @property
    def error_code(self) -> ExecutionErrorCode:
        """``NONE`` unless execution failed or was canceled."""
        return self._error_code

    @property
    def error_msg(self) -> str:
        """Readable reason of the failure, empty otherwise."""
        return self._error_msg

    @property
    def primitive(self) -> PrimitiveController | None:
        """Return the primitive being executed, if any."""
        return self._primitive

    @property
    def status_text(self) -> str:
        """One line of progress, e.g. for ``/executor/status``."""
        if self._state is ExecutionState.EXECUTING and self._primitive is not None:
            action = self._primitive.action
            return (f'node {self._current} -> {self._describe_targets()}: '
                    f'{action.type.name.lower()} {self._primitive.phase.value} '
                    f'({self._primitive.travel:.3f} of {self._primitive.length:.3f} m)')
        if self.events:
            return self.events[-1].message
        return self._state.value

    # ------------------------------------------------------------------ control
    def start(self, now: float) -> ExecutionState:
        """
        Validate the plan and begin at its root.

        Returns:
            ``EXECUTING``, or ``FAILED`` (``INVALID_PLAN``) / ``SUCCEEDED`` (the root is a goal).
        """
        if self._state is not ExecutionState.IDLE:
            _LOG.warning('start() ignored: the executor is %s', self._state.value)
            return self._state
        self._started = float(now)
        problem = self._plan_problem()
        if problem:
            self._finish(now, ExecutionState.FAILED, ExecutionErrorCode.INVALID_PLAN,
                         f'invalid plan: {problem}')
            return self._state
        self._state = ExecutionState.EXECUTING
        root = self.plan.nodes[self.plan.root]
        self._believed_keys = root.expected_signature.keys
        self._log(now, EventKind.START, root.id,
                  f'start at node {root.id} ({len(self.plan.nodes)} nodes, '
                  f'{len(self.plan.branch_points)} branch points)')
        self.visited_nodes.append(root.id)
        self._last_now = float(now)
        self._advance(now)
        return self._state

    def cancel(self, now: float | None = None,
               code: ExecutionErrorCode = ExecutionErrorCode.CANCELED,
               message: str = 'canceled') -> Twist:
        """
        Stop: zero twist, state CANCELED with ``code`` (``CANCELED`` or ``PREEMPTED``).

        Args:
            now: Time of the cancel [s]; the last update's time when None.
            code: ``CANCELED`` or ``PREEMPTED``.
            message: Readable reason.

        Returns:
            The zero twist.
        """
        if not self._state.terminal:
            self._finish(self._last_now if now is None else float(now), ExecutionState.CANCELED,
                         code, message)
        return ZERO_TWIST

    def abort(self, now: float, code: ExecutionErrorCode, message: str) -> Twist:
        """
        Fail from outside (e.g. the node found the sensors stale, or replanning failed).

        Returns:
            The zero twist.
        """
        if not self._state.terminal:
            self._finish(now, ExecutionState.FAILED, code, message)
        return ZERO_TWIST

    def update(self, now: float, sensed: SensedContacts) -> Twist:
        """
        Advance execution.

        Args:
            now: Current time [s], non-decreasing, on the clock of ``sensed.stamp``.
            sensed: The sensed contacts now (``ContactEventDetector.current()``).

        Returns:
            The twist (world frame) to command until the next update; zero unless executing.
        """
        if self._state is not ExecutionState.EXECUTING:
            self.last_twist = ZERO_TWIST
            return ZERO_TWIST
        now = float(now)
        self._last_now = now
        stale = self._stale(now, sensed)
        if stale:
            return self._fail(now, ExecutionErrorCode.STALE_SENSORS, stale)
        self._log_contact_changes(now, sensed)
        if not self._root_checked:
            self._root_checked = True
            unexpected = sensed.sides - self._believed_keys
            if unexpected:
                text = describe_sensed(sensed.sides, sensed.normals)
                expected = self.plan.nodes[self._current].expected_signature.describe()
                return self._fail(now, ExecutionErrorCode.NO_MATCHING_BRANCH,
                                  f'at the start (node {self._current}) sensed {text}, expected '
                                  f'{expected}')
        primitive = self._primitive
        if primitive is None:
            self.last_twist = ZERO_TWIST
            return ZERO_TWIST
        was_moving = primitive.phase is PrimitivePhase.MOVING
        twist = primitive.update(now, sensed)
        if was_moving and primitive.phase is not PrimitivePhase.MOVING:
            self._log(now, EventKind.STOP, self._current,
                      f'{primitive.action.type.name.lower()} stopped '
                      f'({primitive.reason.name.lower()}) after {primitive.travel:.3f} m',
                      PrimitiveStopped(primitive.reason.name, primitive.travel))
        if primitive.result is not None:
            self._arrive(now, primitive.result)
            twist = (ZERO_TWIST if self._state is not ExecutionState.EXECUTING
                     else self._kick(now, sensed))
        elif now - primitive.started > self._primitive_deadline:
            return self._fail(now, ExecutionErrorCode.TIMEOUT,
                              f'{primitive.action.type.name.lower()} from node {self._current} '
                              f'did not finish within {self._primitive_deadline:.2f} s')
        self.last_twist = twist
        return twist

    # ------------------------------------------------------------------ internals
    def _plan_problem(self) -> str:
        """Why the plan cannot be executed, or an empty string (:func:`plan_problem`)."""
        return plan_problem(self.plan)

    def _stale(self, now: float, sensed: SensedContacts) -> str:
        return stale_reading({'the force-torque sensors': sensed.stamp}, now, self._started,
                             self.config.sensor_timeout, 'sensor_timeout')

    def _advance(self, now: float) -> None:
        """From the current node: succeed, follow a join, or start the next primitive."""
        while True:
            node = self.plan.nodes[self._current]
            if node.is_goal:
                self._finish(now, ExecutionState.SUCCEEDED, ExecutionErrorCode.NONE, '')
                return
            if node.join >= 0:
                target = self.plan.nodes[node.join]
                self._log(now, EventKind.JOIN, node.id,
                          f'node {node.id}: continue at node {target.id}', Joined(target.id))
                self._current = target.id
                self.visited_nodes.append(target.id)
                continue
            break
        if not node.children:
            self._fail(now, ExecutionErrorCode.GOAL_NOT_REACHED,
                       f'node {node.id} has no successor and is not a goal node')
            return
        action = self.plan.nodes[node.children[0]].action
        self._target = list(node.children)
        self._primitive = PrimitiveController(action, self._believed_keys, self.config, now,
                                              self._pressed_limit(node))
        self._primitive_deadline = (self._primitive.nominal_duration * self.config.timeout_factor
                                    + self.config.timeout_margin)
        self.primitive_count += 1
        motion = np.asarray(action.motion, dtype=float)
        self._log(now, EventKind.ACTION, node.id,
                  f'node {node.id} -> {self._describe_targets()}: {action.type.name.lower()} '
                  f'({motion[0]:+.3f}, {motion[1]:+.3f}, {motion[2]:+.3f}) over '
                  f'{self._primitive.length:.3f} m',
                  ActionStarted(action.type.name.lower(), tuple(float(v) for v in motion),
                                tuple(self._target), tuple(sorted(self._believed_keys))))

    def _pressed_limit(self, node: PlanNode) -> float:
        """
        Return the pressed travel beyond which the action leaving ``node`` is blocked [m].

        The children's largest model figure plus the margin; ``inf`` where a child has none.
        """
        figures = [self.plan.nodes[c].pressed_travel for c in node.children]
        if not all(math.isfinite(f) for f in figures):
            return math.inf
        return max(figures) + self.config.pressed_margin

    def _kick(self, now: float, sensed: SensedContacts) -> Twist:
        """
        Return the first twist of the primitive just started.

        So that no update period is lost.
        """
        if self._primitive is None:
            return ZERO_TWIST
        return self._primitive.update(now, sensed)

    def _describe_targets(self, nodes: list[PlanNode] | None = None) -> str:
        targets = self._target if nodes is None else [n.id for n in nodes]
        if len(targets) == 1:
            return f'node {targets[0]}'
        return 'nodes ' + '|'.join(str(t) for t in targets)

    def _arrive(self, now: float, result: PrimitiveResult) -> None:
        """Read the signature at the end of a primitive and move to the matching node."""
        self.primitive_results.append(result)
        self._primitive = None
        node = self.plan.nodes[self._current]
        travel_bin = (int(math.floor(result.travel / self.plan.travel_resolution))
                      if self.plan.proprioception else -1)
        sensed_text = describe_sensed(result.keys, result.normals, travel_bin)
        self._log(now, EventKind.SIGNATURE, node.id, f'sensed {sensed_text}',
                  SignatureRead(tuple(sorted(result.keys)),
                                {k: (float(n[0]), float(n[1])) for k, n in result.normals.items()},
                                result.travel, travel_bin, result.reason.name))
        children = [self.plan.nodes[c] for c in node.children]
        if result.reason is StopReason.BLOCKED:
            limit = self._pressed_limit(node)
            self._fail(now, ExecutionErrorCode.NO_MATCHING_BRANCH,
                       f'after node {node.id}: the connect to {self._describe_targets(children)} '
                       f'was blocked: pads sensed in contact for {result.pressed:.3f} m of '
                       f'{result.travel:.3f} m, the plan allows {limit:.3f} m '
                       f'({limit - self.config.pressed_margin:.3f} m in the model plus the '
                       f'{self.config.pressed_margin:.3f} m pressed_margin); sensed {sensed_text}')
            return
        if node.is_branch_point:
            chosen = self._choose(children, result, travel_bin)
            if chosen is None:
                expected = '; '.join(f'node {c.id}: {c.expected_signature.describe()}'
                                     for c in children)
                self._fail(now, ExecutionErrorCode.NO_MATCHING_BRANCH,
                           f'after node {node.id}: sensed {sensed_text} matches no branch '
                           f'(expected one of {expected})')
                return
            self.branches_taken.append(f'node {node.id} -> {chosen.id} on {sensed_text}')
            self._log(now, EventKind.BRANCH, node.id, self.branches_taken[-1],
                      BranchChosen(chosen.id, tuple(sorted(result.keys)), travel_bin))
            self._check_normals(now, chosen, result)
        else:
            chosen = children[0]
            expected = chosen.expected_signature.keys
            if expected != result.keys and not (self.config.accept_unloaded
                                                and _unloaded_match(expected, result.keys)):
                if not result.matches_within_margin(expected):
                    self._fail(now, ExecutionErrorCode.NO_MATCHING_BRANCH,
                               f'after node {node.id}: sensed {sensed_text}, expected '
                               f'{chosen.expected_signature.describe()} at node {chosen.id}')
                    return
                self._log(now, EventKind.MARGIN, chosen.id,
                          f'node {chosen.id}: sensed {sensed_text} taken as '
                          f'{chosen.expected_signature.describe()} (within the observation '
                          'margins)', MarginAccepted(tuple(sorted(result.keys)),
                                                     tuple(sorted(expected))))
        missing = chosen.expected_signature.keys - result.keys
        if missing:
            self._log(now, EventKind.UNLOADED, chosen.id,
                      f'node {chosen.id}: accepted without sensing {", ".join(sorted(missing))} '
                      '(taken as touching without load)', UnloadedAccepted(tuple(sorted(missing))),
                      logging.WARNING)
        self._current = chosen.id
        self._believed_keys = chosen.expected_signature.keys
        self.visited_nodes.append(chosen.id)
        self._log(now, EventKind.ARRIVE, chosen.id, f'at node {chosen.id}', Arrived(chosen.id))
        self._advance(now)

    def _choose(self, children: list[PlanNode], result: PrimitiveResult,
                travel_bin: int) -> PlanNode | None:
        """Return the child matching the sensed keys (nearest travel bin, then nearest normals)."""
        candidates = [c for c in children if c.expected_signature.keys == result.keys]
        if not candidates and self.config.accept_unloaded:
            candidates = [c for c in children
                          if _unloaded_match(c.expected_signature.keys, result.keys)]
        if not candidates:
            # The planner splits only siblings a reading within the margins cannot confuse.
            within = [c for c in children
                      if result.matches_within_margin(c.expected_signature.keys)]
            candidates = within if len(within) == 1 else []
        if not candidates:
            return None

        def cost(child: PlanNode) -> tuple[int, float, float]:
            signature = child.expected_signature
            bin_distance = abs(signature.travel_bin
                               - travel_bin) if self.plan.proprioception else 0
            return len(signature.keys
                       - result.keys), float(bin_distance), _normal_distance(signature,
                                                                             result.normals)

        return min(candidates, key=cost)

    def _check_normals(self, now: float, child: PlanNode, result: PrimitiveResult) -> None:
        for contact in child.expected_signature.contacts:
            sensed = result.normals.get(contact.sensor)
            if sensed is None:
                continue
            angle = math.acos(max(-1.0, min(1.0, float(np.dot(sensed, contact.normal)))))
            if angle > self.config.normal_tolerance:
                _LOG.warning(
                    'node %d: %s sensed normal (%.2f, %.2f) is %.2f rad from the expected (%.2f, '
                    '%.2f)', child.id, contact.key, sensed[0], sensed[1], angle, contact.normal[0],
                    contact.normal[1])

    def _log_contact_changes(self, now: float, sensed: SensedContacts) -> None:
        keys = sensed.sides
        if keys == self._last_sensed:
            return
        made, lost = sorted(keys - self._last_sensed), sorted(self._last_sensed - keys)
        self._last_sensed = keys
        text = ', '.join([f'+{k}' for k in made] + [f'-{k}' for k in lost])
        self._log(now, EventKind.CONTACT, self._current, f'sensed contacts {text}',
                  ContactsChanged(tuple(made), tuple(lost)))

    def _fail(self, now: float, code: ExecutionErrorCode, message: str) -> Twist:
        self._finish(now, ExecutionState.FAILED, code, message)
        self.last_twist = ZERO_TWIST
        return ZERO_TWIST

    def _finish(self, now: float, state: ExecutionState, code: ExecutionErrorCode,
                message: str) -> None:
        self._state = state
        self._error_code = code
        self._error_msg = message
        self._primitive = None
        self._target = []
        self.last_twist = ZERO_TWIST
        if state is ExecutionState.SUCCEEDED:
            self._log(now, EventKind.SUCCEEDED, self._current,
                      f'goal node {self._current} reached')
        elif state is ExecutionState.CANCELED:
            self._log(now, EventKind.CANCELED, self._current, f'{code.name}: {message}',
                      RunEnded(int(code)))
        else:
            self._log(now, EventKind.FAILED, self._current, f'{code.name}: {message}',
                      RunEnded(int(code)), logging.WARNING)

    def _log(self, now: float, kind: EventKind, node: int, message: str,
             payload: EventPayload | None = None, level: int = logging.INFO) -> None:
        self.events.append(ExecutorEvent(float(now), kind, int(node), message, payload))
        _LOG.log(logging.DEBUG if kind.quiet else level, '[%.3f s] %s', now, message)

    def describe_events(self, kinds: tuple[str, ...] | None = None) -> str:
        """Return the structured log as readable lines, e.g. for a demo (all kinds when None)."""
        return describe_events([e for e in self.events if kinds is None or e.kind in kinds])


def _unloaded_match(expected: frozenset[str], sensed: frozenset[str]) -> bool:
    """
    Whether ``sensed`` is ``expected`` less the contacts of pads that sense nothing at all.

    At least one expected contact must be sensed: an empty reading says nothing about the pads.
    """
    if not sensed or not sensed < expected:
        return False
    sensed_pads = {key.split('.', 1)[0] for key in sensed}
    return all(key.split('.', 1)[0] not in sensed_pads for key in expected - sensed)


def _normal_distance(signature: Signature, normals: dict[str, np.ndarray]) -> float:
    """Sum over the signature's contacts of ``1 - cos`` between expected and sensed normals."""
    total = 0.0
    for contact in signature.contacts:
        sensed = normals.get(contact.sensor)
        if sensed is not None:
            total += 1.0 - float(np.dot(sensed, contact.normal))
    return total
