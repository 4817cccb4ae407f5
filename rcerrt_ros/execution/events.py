"""
From fingertip force readings to contact events (pure Python and numpy, no ROS).

Per sensor, :class:`ContactEventDetector` runs a two-threshold (hysteresis) detector with
debouncing on the force magnitude ``|f|`` in the sensor frame:

* free -> contact when ``|f| > on_threshold`` for ``debounce`` consecutive samples;
* contact -> free when ``|f| < off_threshold`` for ``debounce`` consecutive samples;
* while in contact, a side change when ``debounce`` consecutive samples above ``off_threshold``
  all read another side, the same one.

The side is read from the whole wrench with
:meth:`rcerrt_ros.planning.observation.ObservationModel.sides`, the rule the planner applies to the
wrenches it predicts: the face on which the force's line of action enters the pad holds the contact
(friction turns the force, not that line); within the corner band of a pad corner the force
direction decides between the corner's two faces. The sensor frame has its origin at the pad
centroid and the gripper frame's axes. The normal of an event is the normalised component-wise
median force over the debounced window, and so is the normal
:meth:`current` reports (over the last ``debounce`` samples in contact); the side of a window is
read from its median wrench. Unlike the mean, the median of three samples is not moved by one
spike, so a single-sample spike tilts neither a normal nor the side it is read as
(``benchmarks/bench_event_mapping.py`` measures it).

A pad has one force sensor, so it reports one side at a time: two simultaneous contacts on one pad
(e.g. tip on the floor and inner face on the object) read as the side of their resultant wrench.

Default thresholds, from the levels of :class:`rcerrt_ros.sim.gripper_world.GripperWorld` on the
grasp scenario: pushing a pad against a surface at 0.05 to 0.2 m/s gives 3 to 20 N (about 2.3 N at
the least, when the torque bound of 2 N m at a lever arm of up to 0.87 m is what holds the
gripper), while a free pad reads only the sensor noise (at a typical 0.05 N std per component,
``|f| > 0.5 N`` has a probability of about 2e-22 per sample). ``on = 1.0 N`` sits
well inside that gap, ``off = 0.5 N`` gives 0.5 N of hysteresis against a grazing contact
flickering around the threshold, and ``debounce = 3`` samples (3 ms at 1 kHz, 30 ms at 100 Hz)
ignores single-sample spikes such as the impact impulse of a touch that immediately bounces away.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
import logging
import math

import numpy as np
from rcerrt_ros.exceptions import ExecutionError, ProblemError
from rcerrt_ros.planning.observation import ObservationModel
from rcerrt_ros.planning.scenario import Sensor

_LOG = logging.getLogger(__name__)

#: Default thresholds (see the module docstring for why).
DEFAULT_ON_THRESHOLD = 1.0
DEFAULT_OFF_THRESHOLD = 0.5
DEFAULT_DEBOUNCE = 3


@dataclass(frozen=True, eq=False)
class ContactEvent:
    """
    A change of the sensed contact of one fingertip sensor.

    Compared by identity (it holds an array); compare fields (``np.allclose`` for the normal).

    Attributes:
        sensor: Sensor name, e.g. ``left_fingertip``.
        side: Sensing side, e.g. ``tip`` (for a lost contact: the side that was in contact).
        normal: Unit contact normal in the gripper frame: the direction of the force the world
            applies to the pad (for a lost contact: the last normal of that contact).
        force: Magnitude [N] of the (component-wise) median force over the debounced window.
        in_contact: True when contact was made or changed side, False when it was lost.
        stamp: Time [s] of the sample that completed the debounce.
    """

    sensor: str
    side: str
    normal: np.ndarray
    force: float
    in_contact: bool
    stamp: float


@dataclass(frozen=True, eq=False)
class SensedContacts:
    """
    The sensed contact state of all sensors at one moment.

    Attributes:
        contacts: The (sensor, side) pairs in contact.
        normals: Unit normal (gripper frame) per sensor in contact: the normalised median force of
            its last ``debounce`` samples.
        stamp: Time [s] of the latest sample, or ``nan`` before any.
        alternatives: Per sensor in contact, the sides its last samples may be read as within the
            observation margins (:meth:`ObservationModel.candidates`), its own side included.
    """

    contacts: frozenset[tuple[str, str]]
    normals: dict[str, np.ndarray]
    stamp: float
    alternatives: dict[str, frozenset[str]] = field(default_factory=dict)

    @property
    def sides(self) -> frozenset[str]:
        """Return the ``sensor.side`` names in contact (the planner's surface naming)."""
        return frozenset(f'{sensor}.{side}' for sensor, side in self.contacts)

    def read_as(self, expected: frozenset[str]) -> frozenset[str]:
        """
        Return the ``sensor.side`` names in contact, on the ``expected`` sides where they may be.

        Each sensor is read on its side in ``expected`` where its reading may be read so within
        the observation margins (see :attr:`alternatives`).
        """
        wanted = dict(key.split('.', 1) for key in expected)
        keys = set()
        for sensor, side in self.contacts:
            target = wanted.get(sensor)
            if target is not None and target in self.alternatives.get(sensor, frozenset()):
                side = target
            keys.add(f'{sensor}.{side}')
        return frozenset(keys)


@dataclass
class _SensorState:
    """
    Detector state of one sensor.

    Attributes:
        window: Samples counting towards making contact or towards a side change.
        recent: The last in-contact samples (for the normals of
            :meth:`ContactEventDetector.current`).
        low: Samples counting towards losing contact.
        pending_side: The side the samples in ``window`` point to during a side change.
    """

    sensor: Sensor
    side_names: tuple[str, ...]
    window: deque
    in_contact: bool = False
    side: str = ''
    normal: np.ndarray = field(default_factory=lambda: np.zeros(2))
    pending_side: str = ''
    recent: deque = field(default_factory=deque)
    low: deque = field(default_factory=deque)


class ContactEventDetector:
    """
    Turns streams of fingertip force readings into contact events.

    Args:
        sensors: The scenario's sensors (``scenario.gripper.sensors``).
        on_threshold: Force magnitude [N] above which a sample counts towards making contact.
        off_threshold: Force magnitude [N] below which a sample counts towards losing contact.
        debounce: Consecutive samples needed for any change.
        observation: The rule reading a side from a wrench (the planner's, from the scenario's
            planner settings: ``ObservationModel.from_settings(scenario.planner)``); default rule
            when None.

    Raises:
        ProblemError: when the thresholds are not ``0 < off <= on`` or debounce is below 1.
    """

    def __init__(self, sensors: Iterable[Sensor], on_threshold: float = DEFAULT_ON_THRESHOLD,
                 off_threshold: float = DEFAULT_OFF_THRESHOLD, debounce: int = DEFAULT_DEBOUNCE,
                 observation: ObservationModel | None = None) -> None:
        on, off = float(on_threshold), float(off_threshold)
        if not (math.isfinite(on) and math.isfinite(off)) or off <= 0.0 or on < off:
            raise ProblemError('off_threshold', 'need 0 < off_threshold <= on_threshold, got '
                               f'off={off_threshold!r} on={on_threshold!r}')
        if isinstance(debounce, bool) or int(debounce) != debounce or debounce < 1:
            raise ProblemError('debounce', f'must be an integer >= 1, got {debounce!r}')
        self.on_threshold = on
        self.off_threshold = off
        self.debounce = int(debounce)
        self.observation = observation or ObservationModel()
        self._states: dict[str, _SensorState] = {}
        for sensor in sensors:
            self._states[sensor.name] = _SensorState(
                sensor=sensor, side_names=tuple(sensor.sides), window=deque(maxlen=self.debounce),
                recent=deque(maxlen=self.debounce), low=deque(maxlen=self.debounce))
        if not self._states:
            raise ProblemError('sensors', 'need at least one sensor')
        self._stamp = math.nan

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """Names of the sensors this detector watches."""
        return tuple(self._states)

    def reset(self) -> None:
        """Forget all contacts and partial debounce counts (e.g. at the start of a trial)."""
        for state in self._states.values():
            state.window.clear()
            state.recent.clear()
            state.in_contact = False
            state.side = ''
            state.low.clear()
            state.normal = np.zeros(2)
            state.pending_side = ''
        self._stamp = math.nan

    def classify(self, sensor: str, force_xy: Sequence[float], torque: float) -> str:
        """Read a wrench (sensor frame, torque about its origin) as a side, the planner's way."""
        state = self._state(sensor)
        return state.side_names[self.observation.side_of(
            state.sensor, float(force_xy[0]), float(force_xy[1]), float(torque))]

    def update(self, sensor: str, force_xy: Sequence[float], torque: float,
               stamp: float) -> list[ContactEvent]:
        """
        Feed one reading of one sensor.

        Args:
            sensor: Sensor name.
            force_xy: ``(fx, fy)`` [N] in the sensor frame (force of the world on the pad).
            torque: ``tz`` [N m] about the sensor origin; with the force it locates the contact,
                which decides the side.
            stamp: Time of the reading [s].

        Returns:
            The events this reading completes: none, or one (made, lost or side change).

        Raises:
            ExecutionError: for an unknown sensor or a non-finite reading.
        """
        state = self._state(sensor)
        try:
            fx, fy = (float(value) for value in force_xy)
            tz = float(torque)
        except (TypeError, ValueError):
            raise ExecutionError(
                f'{sensor}: invalid wrench reading force={force_xy!r} torque={torque!r}') from None
        if not (math.isfinite(fx) and math.isfinite(fy) and math.isfinite(tz)):
            raise ExecutionError(
                f'{sensor}: invalid wrench reading force={force_xy!r} torque={torque!r}')
        stamp = float(stamp)
        self._stamp = stamp
        magnitude = math.hypot(fx, fy)
        wrench = np.array([fx, fy, tz])
        if not state.in_contact:
            return self._update_free(state, wrench, magnitude, stamp)
        return self._update_contact(state, wrench, magnitude, stamp)

    def _update_free(self, state: _SensorState, wrench: np.ndarray, magnitude: float,
                     stamp: float) -> list[ContactEvent]:
        if magnitude <= self.on_threshold:
            state.window.clear()
            return []
        state.window.append(wrench)
        if len(state.window) < self.debounce:
            return []
        median = _median(state.window)
        normal = _unit(median[:2])
        state.in_contact = True
        state.normal = normal
        state.side = self.classify(state.sensor.name, median[:2], median[2])
        state.recent.clear()
        state.recent.extend(state.window)
        state.window.clear()
        state.low.clear()
        state.pending_side = ''
        return [self._event(state, float(np.linalg.norm(median[:2])), True, stamp)]

    def _update_contact(self, state: _SensorState, wrench: np.ndarray, magnitude: float,
                        stamp: float) -> list[ContactEvent]:
        if magnitude < self.off_threshold:
            state.window.clear()
            state.pending_side = ''
            state.low.append(wrench)
            if len(state.low) < self.debounce:
                return []
            median = _median(state.low)
            state.in_contact = False
            state.low.clear()
            state.recent.clear()
            return [self._event(state, float(np.linalg.norm(median[:2])), False, stamp)]
        state.low.clear()
        state.recent.append(wrench)
        side = self.classify(state.sensor.name, wrench[:2], wrench[2])
        if side == state.side:
            state.window.clear()
            state.pending_side = ''
            return []
        if side != state.pending_side:
            state.window.clear()
            state.pending_side = side
        state.window.append(wrench)
        if len(state.window) < self.debounce:
            return []
        median = _median(state.window)
        normal = _unit(median[:2])
        new_side = self.classify(state.sensor.name, median[:2], median[2])
        state.window.clear()
        state.pending_side = ''
        if new_side == state.side:
            return []
        state.side = new_side
        state.normal = normal
        return [self._event(state, float(np.linalg.norm(median[:2])), True, stamp)]

    def _event(self, state: _SensorState, force: float, in_contact: bool,
               stamp: float) -> ContactEvent:
        event = ContactEvent(sensor=state.sensor.name, side=state.side, normal=state.normal.copy(),
                             force=force, in_contact=in_contact, stamp=stamp)
        _LOG.debug('contact event %s.%s %s normal=%s |f|=%.3f at %.4f', event.sensor, event.side,
                   'made' if in_contact else 'lost', np.round(event.normal, 3).tolist(), force,
                   stamp)
        return event

    def current(self) -> SensedContacts:
        """Return the contacts sensed now, each with its median normal over its last samples."""
        contacts = frozenset((name, state.side) for name,
                             state in self._states.items() if state.in_contact)
        normals = {name: _unit(_median(state.recent)[:2]) if state.recent else state.normal.copy()
                   for name, state in self._states.items() if state.in_contact}
        alternatives = {name: self._alternatives(state) for name,
                        state in self._states.items() if state.in_contact}
        return SensedContacts(contacts=contacts, normals=normals, stamp=self._stamp,
                              alternatives=alternatives)

    def _alternatives(self, state: _SensorState) -> frozenset[str]:
        """Return the sides a contact's median sample may be read as within the margins."""
        if not state.recent:
            return frozenset({state.side})
        median = _median(state.recent)
        possible = self.observation.candidates_of(state.sensor, float(median[0]), float(median[1]),
                                                  float(median[2]))
        return frozenset({state.side} | {state.side_names[index] for index in possible})

    def _state(self, sensor: str) -> _SensorState:
        try:
            return self._states[sensor]
        except KeyError:
            raise ExecutionError(
                f'unknown sensor {sensor!r} (sensors: {", ".join(self._states)})') from None


def _median(samples: Iterable[np.ndarray]) -> np.ndarray:
    """
    Component-wise median wrench of a window of samples.

    One spike in the window does not move it.
    """
    return np.median(np.asarray(list(samples), dtype=float), axis=0)


def _unit(vector: np.ndarray) -> np.ndarray:
    """``vector`` normalised (a zero vector stays zero)."""
    norm = float(np.linalg.norm(vector))
    return np.asarray(vector, dtype=float) / norm if norm > 0.0 else np.zeros(2)
