"""Tests of the wrench-to-contact-event mapping (no ROS needed)."""

from __future__ import annotations

import numpy as np
import pytest
from rcerrt_ros.exceptions import ExecutionError, ProblemError
from rcerrt_ros.execution.events import ContactEvent, ContactEventDetector
from rcerrt_ros.planning.observation import ObservationModel
from rcerrt_ros.planning.scenario import Scenario
from rcerrt_ros.sim.gripper_world import GripperWorld

LEFT, RIGHT = 'left_fingertip', 'right_fingertip'


@pytest.fixture
def detector(scenario: Scenario) -> ContactEventDetector:
    return ContactEventDetector(scenario.gripper.sensors, on_threshold=1.0, off_threshold=0.5,
                                debounce=3)


class _Feed:
    """Feeds one sensor's readings at 1 kHz and collects the events."""

    def __init__(self, detector: ContactEventDetector, sensor: str = LEFT) -> None:
        self.detector = detector
        self.sensor = sensor
        self.stamp = 0.0
        self.torque = 0.0
        self.events: list[ContactEvent] = []

    def __call__(self, *forces: tuple[float, float]) -> list[ContactEvent]:
        new = []
        for force in forces:
            self.stamp += 1e-3
            new += self.detector.update(self.sensor, force, self.torque, self.stamp)
        self.events += new
        return new


def test_contact_needs_on_threshold_for_debounce_samples(detector: ContactEventDetector) -> None:
    feed = _Feed(detector)
    assert feed(*[(0.0, 0.95)] * 20) == []                    # below on: never contact
    assert feed((0.0, 1.2), (0.0, 1.2)) == []                  # two samples: not yet
    (event,) = feed((0.0, 1.2))
    assert (event.sensor, event.side, event.in_contact) == (LEFT, 'tip', True)
    assert event.stamp == pytest.approx(feed.stamp)
    assert event.force == pytest.approx(1.2)
    assert np.allclose(event.normal, (0.0, 1.0))
    assert detector.current().contacts == frozenset({(LEFT, 'tip')})
    assert feed(*[(0.0, 5.0)] * 10) == []                      # staying in contact: no event


def test_hysteresis_between_off_and_on_does_not_chatter(detector: ContactEventDetector) -> None:
    feed = _Feed(detector)
    feed(*[(0.0, 2.0)] * 3)
    hovering = [(0.0, 0.6), (0.0, 0.95), (0.0, 1.05), (0.0, 0.55)] * 25
    assert feed(*hovering) == []                                # stays in contact
    (lost,) = feed((0.0, 0.3), (0.0, 0.2), (0.0, 0.1))
    assert (lost.side, lost.in_contact) == ('tip', False)
    assert lost.force == pytest.approx(0.2)
    assert np.allclose(lost.normal, (0.0, 1.0))
    assert feed(*hovering[:2]) == []                            # free again: below on stays free
    assert detector.current().contacts == frozenset()


def test_flicker_around_on_threshold_makes_no_event(detector: ContactEventDetector) -> None:
    feed = _Feed(detector)
    assert feed(*[(0.0, 1.1), (0.0, 1.1), (0.0, 0.9)] * 30) == []


def test_single_sample_spikes_are_debounced(detector: ContactEventDetector) -> None:
    feed = _Feed(detector)
    assert feed((0.0, 80.0), (0.0, 0.0), (0.0, 0.0), (0.0, 80.0), (0.0, 80.0), (0.0, 0.0)) == []
    feed(*[(0.0, 3.0)] * 3)
    # dips: still in contact
    assert feed((0.0, 0.0), (0.0, 3.0), (0.0, 0.0), (0.0, 0.0), (0.0, 3.0)) == []
    assert detector.current().contacts == frozenset({(LEFT, 'tip')})


@pytest.mark.parametrize('sensor, force, side', [
    (LEFT, (0.0, 3.0), 'tip'),
    (LEFT, (3.0, 0.0), 'outer'),         # world pushes the left pad to +x: its outer (-x) face
    (LEFT, (-3.0, 0.0), 'inner'),
    (RIGHT, (0.0, 3.0), 'tip'),
    (RIGHT, (-3.0, 0.0), 'outer'),
    (RIGHT, (3.0, 0.0), 'inner'),
    (LEFT, (1.0, 3.0), 'tip'),           # tilted tip contact (theta = 0.32 rad)
    (LEFT, (3.0, 1.0), 'outer'),
])
def test_side_from_force_direction(detector: ContactEventDetector, sensor: str,
                                   force: tuple[float, float],
                                   side: str) -> None:
    feed = _Feed(detector, sensor)
    (event,) = feed(*[force] * 3)
    assert (event.sensor, event.side) == (sensor, side)
    assert np.allclose(event.normal, np.array(force) / np.linalg.norm(force))


def test_normal_is_the_componentwise_median_over_the_window(
        detector: ContactEventDetector) -> None:
    feed = _Feed(detector)
    (event,) = feed((0.1, 2.0), (0.4, 2.2), (0.2, 1.8))
    median = np.array([0.2, 2.0])
    assert np.allclose(event.normal, median / np.linalg.norm(median))
    assert event.force == pytest.approx(np.linalg.norm(median))
    assert np.linalg.norm(event.normal) == pytest.approx(1.0)


def test_one_spike_in_the_window_tilts_neither_the_side_nor_the_normal(
        detector: ContactEventDetector) -> None:
    feed = _Feed(detector)
    # A 20 N sideways spike among three samples of a 3 N press on the tip: its mean would read
    # as the outer side (6.7 N sideways against 3 N up), the median stays on the tip.
    (event,) = feed((0.0, 3.0), (20.0, 3.0), (0.0, 3.0))
    assert event.side == 'tip' and np.allclose(event.normal, (0.0, 1.0))
    feed(*[(0.0, 3.0)] * 5, (-20.0, -5.0), (0.0, 3.0))
    assert np.allclose(detector.current().normals[LEFT], (0.0, 1.0))
    assert feed.events == [event]


def test_classification_is_the_planner_rule(scenario: Scenario,
                                            detector: ContactEventDetector) -> None:
    rng = np.random.default_rng(0)
    angles = rng.uniform(-np.pi, np.pi, 500)
    forces = 3.0 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    torques = rng.uniform(-0.3, 0.3, 500)
    rule = ObservationModel.from_settings(scenario.planner)
    for sensor in scenario.gripper.sensors:
        expected = rule.sides(sensor, forces, torques)
        names = list(sensor.sides)
        assert [detector.classify(sensor.name, f, t) for f,
                t in zip(forces, torques)] == [names[i] for i in expected]


def test_a_friction_tilted_touch_on_the_tip_face_reads_tip(detector: ContactEventDetector) -> None:
    # 2 cm from the left pad's outer corner on its tip face, the force tilted 50 degrees by
    # friction: by direction alone it would read 'inner', its line of action enters the tip face.
    point = np.array([-0.045, -0.046])
    force = 3.0 * np.array([-np.sin(0.87), np.cos(0.87)])
    torque = float(point[0] * force[1] - point[1] * force[0])
    feed = _Feed(detector)
    feed.torque = torque
    (event,) = feed(*[tuple(force)] * 3)
    assert event.side == 'tip'


@pytest.mark.parametrize('face_force_angle, side', [(None, 'tip'), (np.pi, 'inner')])
def test_the_detector_reads_a_grazing_corner_with_the_scenarios_cone(
        scenario: Scenario, face_force_angle: float | None, side: str) -> None:
    # The left pad's tip and inner corner pressed along the tip's normal, 1 mm beside the corner
    # and 2 degrees off: the line grazes the inner face, entering it 25 mm from the corner. The
    # scenario's cone (None: the shipped default) makes the force direction decide.
    settings = scenario.planner if face_force_angle is None else scenario.with_planner(
        face_force_angle=face_force_angle).planner
    detector = ContactEventDetector(scenario.gripper.sensors, on_threshold=1.0,
                                    off_threshold=0.5, debounce=3,
                                    observation=ObservationModel.from_settings(settings))
    force = np.array([-0.08, 2.0])
    feed = _Feed(detector)
    feed.torque = float(0.0675 * force[1] + 0.046 * force[0])
    (event,) = feed(*[tuple(force)] * 3)
    assert event.side == side


def test_side_change_while_in_contact(detector: ContactEventDetector) -> None:
    feed = _Feed(detector)
    feed(*[(0.0, 3.0)] * 3)
    assert feed((3.0, 0.5), (0.0, 3.0), (3.0, 0.5), (3.0, 0.5)) == []   # interrupted: no change
    (change,) = feed((3.0, 0.5))
    assert (change.side, change.in_contact) == ('outer', True)
    assert np.allclose(change.normal, np.array([3.0, 0.5]) / np.linalg.norm([3.0, 0.5]))
    assert detector.current().contacts == frozenset({(LEFT, 'outer')})
    (lost,) = feed(*[(0.0, 0.0)] * 3)
    assert (lost.side, lost.in_contact) == ('outer', False)


def test_sensors_are_independent_and_current_reports_normals(
        detector: ContactEventDetector) -> None:
    left, right = _Feed(detector, LEFT), _Feed(detector, RIGHT)
    left(*[(0.5, 4.0)] * 3)
    assert right(*[(0.0, 0.0)] * 5) == []
    right(*[(-2.0, 0.0)] * 3)
    state = detector.current()
    assert state.contacts == frozenset({(LEFT, 'tip'), (RIGHT, 'outer')})
    assert state.sides == frozenset({'left_fingertip.tip', 'right_fingertip.outer'})
    assert np.allclose(state.normals[LEFT], np.array([0.5, 4.0]) / np.linalg.norm([0.5, 4.0]))
    assert np.allclose(state.normals[RIGHT], (-1.0, 0.0))
    assert state.stamp == pytest.approx(right.stamp)
    left((0.0, 4.0), (0.0, 4.0), (0.0, 4.0))                   # normals follow the latest samples
    assert np.allclose(detector.current().normals[LEFT], (0.0, 1.0))
    detector.reset()
    assert detector.current().contacts == frozenset()


def test_invalid_inputs(scenario: Scenario, detector: ContactEventDetector) -> None:
    with pytest.raises(ExecutionError):
        detector.update('thumb', (0.0, 1.0), 0.0, 0.0)
    with pytest.raises(ExecutionError):
        detector.update(LEFT, (float('nan'), 1.0), 0.0, 0.0)
    with pytest.raises(ExecutionError):
        detector.update(LEFT, (1.0, 1.0, 1.0), 0.0, 0.0)
    for kwargs in ({'on_threshold': 0.4, 'off_threshold': 0.5}, {'off_threshold': 0.0},
                   {'debounce': 0},
                   {'debounce': 1.5}):
        with pytest.raises(ProblemError):
            ContactEventDetector(scenario.gripper.sensors, **kwargs)
    with pytest.raises(ProblemError):
        ContactEventDetector([])


def test_default_thresholds_on_simulated_noisy_descent(scenario: Scenario) -> None:
    """Defaults against the simulator: one tip event per pad, none from noise or the impact."""
    world = GripperWorld(scenario, noise_std=(0.05, 0.05, 0.005), seed=2)
    detector = ContactEventDetector(scenario.gripper.sensors)
    world.reset((0.0, -1.6, 0.0))
    world.set_command(0.0, -0.1, 0.0)
    events: list[ContactEvent] = []
    for _ in range(2500):
        world.step()
        for name, wrench in world.wrenches().items():
            events += detector.update(name, wrench.force, wrench.torque, world.time)
    assert [(e.sensor, e.side, e.in_contact) for e in events] == [(LEFT, 'tip', True),
                                                                  (RIGHT, 'tip', True)]
    assert events[0].normal[1] > 0.95
    world.set_command(0.0, 0.1, 0.0)                            # lift off: both contacts are lost
    lost: list[ContactEvent] = []
    for _ in range(500):
        world.step()
        for name, wrench in world.wrenches().items():
            lost += detector.update(name, wrench.force, wrench.torque, world.time)
    assert sorted((e.sensor, e.side, e.in_contact) for e in lost) == [(LEFT, 'tip', False),
                                                                      (RIGHT, 'tip', False)]
    assert detector.current().contacts == frozenset()
