"""Contact detection and the forward simulation of actions."""

import numpy as np
import pytest

from rcerrt_ros.planning.contact import ContactModel, classify_side
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path
from rcerrt_ros.planning.simulation import Action, ActionType, ForwardSimulator, StopReason

DOWN = Action(ActionType.GUARDED, np.array([0.0, -2.0, 0.0]))


@pytest.fixture(scope='module')
def model() -> ContactModel:
    return ContactModel(load_scenario(resolve_scenario_path('grasp')))


@pytest.fixture(scope='module')
def simulator(model) -> ForwardSimulator:
    return ForwardSimulator(model)


def pairs(model, bits):
    return set(model.describe_pairs(bits))


def test_contact_detection_at_known_configurations(model):
    # At theta 0 the left pad's bottom (-0.757) touches the floor (-2.50) when y = -1.743.
    configs = np.array([[0.0, -0.55, 0.0], [0.0, -1.743, 0.0], [0.0, -1.7425, 0.0], [0.0, -1.73, 0.0]])
    summary = model.summarize(configs)
    assert pairs(model, summary.bits[0]) == set()
    assert pairs(model, summary.bits[1]) == {('left_fingertip.tip', 'floor')}
    assert pairs(model, summary.bits[2]) == {('left_fingertip.tip', 'floor')}
    assert pairs(model, summary.bits[3]) == set()
    assert model.in_collision(np.array([[0.0, -1.76, 0.0]]))[0]
    assert not model.in_collision(configs).any()


def test_side_classification_follows_the_normal(model):
    sensor = model.scenario.gripper.sensor('left_fingertip')
    sides = list(sensor.sides)
    normals = np.array([[0.0, 1.0], [1.0, 0.0], [-1.0, 0.0], [0.6, 0.8]])
    assert [sides[i] for i in classify_side(sensor, normals)] == ['tip', 'outer', 'inner', 'tip']


def test_guarded_stops_at_the_first_sensed_contact_within_a_millimetre(model, simulator):
    outcome = simulator.simulate(np.array([[0.0, -0.55, 0.0], [0.9, -0.55, 0.0]]), DOWN)
    assert outcome.reason.tolist() == [StopReason.SENSED_CONTACT] * 2
    np.testing.assert_allclose(outcome.configs[:, 1], -1.743, atol=1e-3)
    assert np.all(outcome.penetration == 0.0)
    assert pairs(model, outcome.bits[0]) == {('left_fingertip.tip', 'floor')}


def test_guarded_ends_at_its_length_without_contact(simulator):
    outcome = simulator.simulate(np.array([[0.0, -0.55, 0.0]]), Action(ActionType.GUARDED, np.array([0.3, 0.0, 0.0])))
    assert outcome.reason[0] == StopReason.LENGTH_REACHED
    np.testing.assert_allclose(outcome.configs[0], [0.3, -0.55, 0.0], atol=1e-9)


def test_guarded_keeps_pushing_through_silent_contacts_and_pivots(model, simulator):
    # Tilted by 1.2 rad, the left finger body lands on the object first (felt by no sensor); the
    # executor keeps pushing, so the model slides and pivots compliantly and never penetrates.
    outcome = simulator.simulate(np.array([[0.0, -0.55, 1.2]]), DOWN)
    assert outcome.penetration[0] < 2e-3
    assert abs(outcome.configs[0, 2] - 1.2) > 0.05


def test_tilted_press_pivots_until_the_other_pad_lands(model, simulator):
    first = simulator.simulate(np.array([[0.9, -1.0, -0.2]]), DOWN)
    assert pairs(model, first.bits[0]) == {('right_fingertip.tip', 'floor')}
    press = simulator.simulate(first.configs, Action(ActionType.SLIDE, np.array([0.0, -0.5, 0.0])))
    assert press.reason[0] == StopReason.CONTACT_CHANGED
    assert pairs(model, press.bits[0]) == {('left_fingertip.tip', 'floor'), ('right_fingertip.tip', 'floor')}
    # both pads down: theta = atan(0.023 / 0.741)
    np.testing.assert_allclose(press.configs[0, 2], -np.arctan2(0.023, 0.741), atol=2e-3)
    assert press.penetration[0] < 2e-3


def test_slide_keeps_contact_until_it_changes(model, simulator):
    start = simulator.simulate(np.array([[0.9, -0.55, 0.0]]), DOWN).configs
    slide = simulator.simulate(start, Action(ActionType.SLIDE, np.array([0.8, -0.1, 0.0])))
    assert slide.reason[0] == StopReason.CONTACT_CHANGED
    assert ('left_fingertip.tip', 'floor') in pairs(model, slide.bits[0])
    # it stopped where the right finger met the east wall (x + 0.491 = 1.45)
    np.testing.assert_allclose(slide.configs[0, 0], 1.45 - 0.491, atol=2e-3)


def test_connect_is_open_loop_and_exact_in_free_space(simulator):
    motion = np.array([0.4, -0.3, 0.6])
    outcome = simulator.simulate(np.array([[0.0, -0.55, 0.0]]), Action(ActionType.CONNECT, motion))
    np.testing.assert_allclose(outcome.configs[0], [0.4, -0.85, 0.6], atol=1e-9)
    assert outcome.reason[0] == StopReason.LENGTH_REACHED


def test_no_penetration_over_random_actions(model, simulator):
    rng = np.random.default_rng(4)
    particles = rng.normal([0.0, -0.9, 0.0], [0.3, 0.2, 0.7], (200, 3))
    particles = particles[~model.in_collision(particles)][:60]
    for kind in ActionType:
        motion = rng.normal(0.0, 1.0, 3) * np.array([0.8, 0.8, 0.5])
        outcome = simulator.simulate(particles, Action(kind, motion))
        assert np.max(outcome.penetration) < 3e-3, kind


def test_motion_noise_scales_each_particle_command(simulator):
    particles = np.array([[0.0, -0.55, 0.0]] * 2)
    noise = np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]])
    outcome = simulator.simulate(particles, Action(ActionType.CONNECT, np.array([0.5, 0.0, 0.0])), noise)
    np.testing.assert_allclose(outcome.configs[:, 0], [0.55, 0.45], atol=1e-9)


def test_pads_are_sensed_by_force_not_by_touch(model, simulator):
    """A pad pressed into the floor is sensed; the same pad merely touching under a sideways push is not."""
    down = simulator.simulate(np.array([[0.9, -1.2, 0.0]]), DOWN)
    assert down.reason[0] == StopReason.SENSED_CONTACT
    force = down.forces[0, 0]
    assert np.linalg.norm(force) > simulator.force_threshold and force[1] > 0.0   # pushes up on the left pad
    lift = simulator.simulate(down.configs, Action(ActionType.CONNECT, np.array([0.0, 0.0005, 0.0])))
    assert not lift.sensed.any()
    assert down.ambiguous(1.0, 1.0).tolist() == [False]
    assert down.ambiguous(np.linalg.norm(force), 1.5).tolist() == [True]


def test_a_set_interrupt_stops_a_simulation_before_its_next_substep(simulator):
    import threading

    from rcerrt_ros.planning.simulation import SimulationInterrupted

    start = np.array([[0.0, -0.55, 0.0], [0.0, -0.55, 0.3]])
    simulator.interrupt = threading.Event()
    assert simulator.simulate(start, DOWN).reason.tolist() == [StopReason.SENSED_CONTACT] * 2
    simulator.interrupt.set()
    with pytest.raises(SimulationInterrupted):
        simulator.simulate(start, DOWN)
    simulator.interrupt = None
