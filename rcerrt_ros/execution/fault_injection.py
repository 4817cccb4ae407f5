"""
Sensor faults for testing the executor.

Noisy, spiky wrench streams and a scripted touch-down (no ROS).

:class:`SensorDisturbance` describes what is injected into one fingertip sensor's force readings:
Gaussian noise of ``noise_std`` per force component, and spikes (an extra force of
``spike_magnitude`` in a uniformly random direction, lasting ``spike_width`` consecutive samples)
starting at random samples, ``spike_rate`` per second on average. :class:`DisturbedForces` applies
it to a stream of true forces at a fixed sample rate, vectorised over a block of samples.

Two experiments use them, in the tests, in ``benchmarks/bench_event_mapping.py`` and (the stream
part) in the DDS test that publishes the wrenches itself:

* :func:`count_false_events`: a sensor held at one constant true force (free, or pressed on its
  tip) while the detector watches the disturbed stream: every event after the expected first
  contact is false.
* :func:`execute_touch_down`: the executor core runs :func:`touch_down_plan` (a guarded move down
  whose branch point has a child for the left tip and one for the right tip) against a scripted
  floor: the dead-reckoned commanded descent decides when each pad touches and is loaded.
  Any outcome other than the left-tip branch taken on the floor is caused by the disturbance: a
  false branch choice, a false contact taken for the floor, or a stop (no branch matched).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
import math

import numpy as np
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.execution.events import ContactEvent, ContactEventDetector
from rcerrt_ros.execution.executor import ExecutionState, ExecutorConfig, PlanExecutor
from rcerrt_ros.planning.forward_model import Action, ActionType
from rcerrt_ros.planning.plan import Plan, PlanNode, SensedContact, Signature
from rcerrt_ros.planning.scenario import Sensor

#: The wrench rate of gripper_sim (its ``wrench_rate`` default) [Hz].
DEFAULT_SAMPLE_RATE = 200.0
#: The normal of a pad pressed down on a floor (gripper frame): the floor pushes up on the tip.
TIP_UP = (0.0, 1.0)


@dataclass(frozen=True)
class SensorDisturbance:
    """
    Noise and spikes injected into one sensor's force readings.

    Attributes:
        noise_std: Gaussian noise std per force component [N].
        spike_rate: Mean number of spikes per second (their starts are independent per sample).
        spike_magnitude: Force added by a spike [N], in a uniformly random direction per spike.
        spike_width: Consecutive samples a spike lasts.
        regular_spikes: Spikes start exactly every ``1 / spike_rate`` seconds (rounded to whole
            samples, from a random phase) instead of at random samples, so two never overlap.

    Raises:
        ProblemError: naming the field that is negative, non-finite or (width) not an integer >= 1.
    """

    noise_std: float = 0.0
    spike_rate: float = 0.0
    spike_magnitude: float = 0.0
    spike_width: int = 1
    regular_spikes: bool = False

    def __post_init__(self) -> None:
        for name in ('noise_std', 'spike_rate', 'spike_magnitude'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ProblemError(name, f'must be a finite number >= 0, got {value!r}')
        if isinstance(self.spike_width,
                      bool) or int(self.spike_width) != self.spike_width or self.spike_width < 1:
            raise ProblemError('spike_width', f'must be an integer >= 1, got {self.spike_width!r}')

    def describe(self) -> str:
        """E.g. ``noise 0.20 N, spikes 2.0/s of 20.0 N x 1 sample``."""
        text = f'noise {self.noise_std:.2f} N'
        if self.spike_rate > 0.0 and self.spike_magnitude > 0.0:
            text += (f', {"regular " if self.regular_spikes else ""}spikes {self.spike_rate:g}/s '
                     f'of {self.spike_magnitude:g} N x {self.spike_width} '
                     f'sample{"s" if self.spike_width > 1 else ""}')
        return text


class DisturbedForces:
    """
    Adds a :class:`SensorDisturbance` to one sensor's true forces, block by block.

    A spike that starts near the end of a block goes on in the next one.

    Args:
        disturbance: What to inject.
        rate: Sample rate of the stream [Hz].
        rng: Random generator (seed it for a reproducible stream).
    """

    def __init__(self, disturbance: SensorDisturbance, rate: float,
                 rng: np.random.Generator) -> None:
        if not math.isfinite(rate) or rate <= 0.0:
            raise ProblemError('rate', f'must be a finite number > 0, got {rate!r}')
        self.disturbance = disturbance
        self.rate = float(rate)
        self._rng = rng
        self._spike_probability = min(1.0, disturbance.spike_rate / self.rate)
        self._spike_period = (max(1, int(round(self.rate / disturbance.spike_rate)))
                              if disturbance.spike_rate else 0)
        self._phase = (int(rng.integers(self._spike_period))
                       if disturbance.regular_spikes and self._spike_period else 0)
        self._samples = 0  # samples so far (for regular spikes)
        # samples since the last spike started (none active)
        self._since_spike = disturbance.spike_width
        self._spike = np.zeros(2)

    def apply(self, forces: np.ndarray) -> np.ndarray:
        """Return the readings of ``forces`` (``(n, 2)`` true forces [N], one row per sample)."""
        forces = np.asarray(forces, dtype=float).reshape(-1, 2)
        count = len(forces)
        disturbance = self.disturbance
        readings = forces + self._rng.normal(0.0, disturbance.noise_std, forces.shape) \
            if disturbance.noise_std > 0.0 else forces.copy()
        first = self._samples
        self._samples += count
        if self._spike_probability <= 0.0 or disturbance.spike_magnitude <= 0.0 or count == 0:
            return readings
        index = np.arange(count)
        if disturbance.regular_spikes:
            starts = (first + index) % self._spike_period == self._phase
        else:
            starts = self._rng.random(count) < self._spike_probability
        angles = self._rng.uniform(0.0, 2.0 * math.pi, count)
        vectors = disturbance.spike_magnitude * np.column_stack((np.cos(angles), np.sin(angles)))
        # Index of the latest spike start at or before each sample; the carried one sits at -since.
        carried = -self._since_spike
        latest = np.maximum.accumulate(np.where(starts, index, carried))
        active = index - latest < disturbance.spike_width
        spikes = np.where((latest >= 0)[:, None], vectors[np.maximum(latest, 0)], self._spike)
        readings[active] += spikes[active]
        self._since_spike = int(count - latest[-1])
        if latest[-1] >= 0:
            self._spike = vectors[latest[-1]].copy()
        return readings


def count_false_events(sensor: Sensor, force: Sequence[float], disturbance: SensorDisturbance,
                       seconds: float,
                       seed: int = 0, rate: float = DEFAULT_SAMPLE_RATE,
                       detector_options: Mapping[str, float]
                       | None = None) -> tuple[int, list[ContactEvent]]:
    """
    Hold one sensor at a constant true force and count the events the disturbance causes.

    Args:
        sensor: The sensor (e.g. ``scenario.gripper.sensors[0]``).
        force: The true force ``(fx, fy)`` [N]; zero for a free pad.
        disturbance: What is injected.
        seconds: Length of the stream.
        seed: Seed of the disturbance.
        rate: Sample rate [Hz].
        detector_options: Keyword arguments of :class:`ContactEventDetector` (thresholds,
            debounce).

    Returns:
        The number of false events, and all events. A loaded pad's first event (the contact being
        made, on the side the true force points to) is expected; every other event is false.
    """
    detector = ContactEventDetector([sensor], **dict(detector_options or {}))
    samples = max(1, int(round(seconds * rate)))
    true = np.tile(np.asarray(force, dtype=float).reshape(1, 2), (samples, 1))
    readings = DisturbedForces(disturbance, rate, np.random.default_rng(seed)).apply(true)
    events: list[ContactEvent] = []
    for step, reading in enumerate(readings):
        events += detector.update(sensor.name, reading, 0.0, step / rate)
    loaded = float(np.hypot(*true[0])) > detector.on_threshold
    expected_side = detector.classify(sensor.name, true[0], 0.0) if loaded else ''
    first_expected = bool(events) and events[0].in_contact and events[0].side == expected_side
    return len(events) - int(loaded and first_expected), events


def touch_down_plan(descent: float = 0.3, scenario: str = 'grasp') -> Plan:
    """
    Return a guarded move down whose branch point expects the left or the right tip.

    The left tip leads to node 1, the right tip to node 2.

    Both children are goal nodes, so the choice of branch is the whole outcome.
    """
    action = Action(ActionType.GUARDED, np.array([0.0, -float(descent), 0.0]))

    def node(index: int, parent: int, contact: SensedContact | None) -> PlanNode:
        contacts = (contact,) if contact is not None else ()
        return PlanNode(index, parent, None if parent < 0 else action, np.zeros((1, 3)), (),
                        Signature(contacts),
                        is_goal=parent >= 0, is_branch_point=parent < 0, is_sibling=parent >= 0)

    nodes = [node(0, -1, None), node(1, 0, SensedContact('left_fingertip', 'tip', TIP_UP)),
             node(2, 0, SensedContact('right_fingertip', 'tip', TIP_UP))]
    nodes[0].children.extend([1, 2])
    return Plan('rcerrt', scenario, nodes)


@dataclass
class TouchDownResult:
    """
    Outcome of one :func:`execute_touch_down`.

    Attributes:
        executor: The executor after the run (state, error, branches taken, log).
        touch_depth: Descent [m] at which the first pad truly touches.
        events: Every contact event of the run.
        expected_child: The node the true contact selects (1: left tip first).
    """

    executor: PlanExecutor
    touch_depth: float
    events: list[ContactEvent] = field(default_factory=list)
    expected_child: int = 1

    @property
    def correct(self) -> bool:
        """Return the run succeeded through the expected branch."""
        return self.outcome == 'correct'

    @property
    def outcome(self) -> str:
        """
        How the run ended.

        ``correct``; ``wrong branch`` (succeeded through another child); ``early stop`` (succeeded
        through the expected child, but on a false contact above the floor: the guarded move
        stopped before the pad could touch); or the error code's name.
        """
        executor = self.executor
        if executor.state is not ExecutionState.SUCCEEDED:
            return executor.error_code.name
        if executor.visited_nodes[-1:] != [self.expected_child]:
            return 'wrong branch'
        return ('correct' if executor.primitive_results[-1].travel >= self.touch_depth
                else 'early stop')


def execute_touch_down(sensors: Sequence[Sensor], disturbance: SensorDisturbance,
                       config: ExecutorConfig, *,
                       seed: int = 0, left_touch: float = 0.05, right_touch: float = 0.08,
                       load: float = 3.0,
                       rate: float = DEFAULT_SAMPLE_RATE, control_rate: float = 100.0,
                       detector_options: Mapping[str, float] | None = None,
                       limit: float = 30.0) -> TouchDownResult:
    """
    Execute :func:`touch_down_plan` against a scripted floor with disturbed wrench readings.

    The floor: a pad is pressed with ``load`` [N] on its tip (force ``(0, load)``) once the
    dead-reckoned commanded descent reaches its touch depth (the gripper stays down after the
    stop); before that it reads zero. Both sensors get independent disturbances.

    Args:
        sensors: The two fingertip sensors (``scenario.gripper.sensors``).
        disturbance: Injected into each sensor's readings.
        config: Executor parameters.
        seed: Seed of the disturbances.
        left_touch: Descent [m] at which the left pad touches (the first: the plan's left branch).
        right_touch: Descent [m] at which the right pad would touch.
        load: Force on a touching pad [N].
        rate: Wrench sample rate [Hz].
        control_rate: Executor update rate [Hz].
        detector_options: Keyword arguments of :class:`ContactEventDetector`.
        limit: Longest run [s].

    Returns:
        The :class:`TouchDownResult`.
    """
    detector = ContactEventDetector(sensors, **dict(detector_options or {}))
    rng = np.random.default_rng(seed)
    streams = {sensor.name: DisturbedForces(disturbance, rate, rng) for sensor in sensors}
    touch = {'left_fingertip': left_touch, 'right_fingertip': right_touch}
    executor = PlanExecutor(touch_down_plan(), config)
    result = TouchDownResult(executor, min(left_touch, right_touch))
    executor.start(0.0)
    sample_period, control_period = 1.0 / rate, 1.0 / control_rate
    descent, now, next_control = 0.0, 0.0, 0.0
    twist_vy = 0.0
    while not executor.state.terminal and now < limit:
        if now >= next_control - 1e-12:
            twist_vy = executor.update(now, detector.current()).vy
            next_control += control_period
        descent = max(descent, descent - twist_vy * sample_period)
        for name, stream in streams.items():
            pressed = descent >= touch.get(name, math.inf)
            reading = stream.apply(np.array([[0.0, load if pressed else 0.0]]))[0]
            result.events += detector.update(name, reading, 0.0, now)
        now += sample_period
    if not executor.state.terminal:
        executor.update(now, detector.current())
    return result
