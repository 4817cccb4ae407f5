"""Tests of the ROS-free pymunk gripper simulator (no ROS needed)."""

from __future__ import annotations

import numpy as np
import pytest
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.planning.contact import classify_side
from rcerrt_ros.planning.scenario import Scenario
from rcerrt_ros.sim.gripper_world import GripperWorld, Wrench

FLOOR_TOP = -2.50
#: Tilted start above the floor, clear of the object and the walls.
TILTED = (0.75, -1.5, 0.3)
#: Both pads on the floor after pivoting down from a tilt: the left pad's inner bottom corner
#: (-0.3035, -0.757) and the right pad's outer bottom corner (0.4375, -0.734) level.
BOTH_PADS_THETA = -np.arctan2(0.757 - 0.734, 0.4375 + 0.3035)


def _pad_world_corners(world: GripperWorld, name: str) -> np.ndarray:
    """World coordinates of a pad's vertices at the current pose."""
    x, y, theta = world.pose()
    c, s = np.cos(theta), np.sin(theta)
    vertices = world.scenario.gripper.sensor(name).polygon.vertices
    return np.array([x, y]) + vertices @ np.array([[c, s], [-s, c]])


def _descend_until_touch(world: GripperWorld, speed: float = 0.1,
                         limit: float = 5.0) -> dict[str, Wrench]:
    """Guarded-style descent: move down until a pad feels more than 1 N, then stop."""
    world.set_command(0.0, -speed, 0.0)
    for _ in range(int(limit / world.dt)):
        world.step()
        wrenches = world.true_wrenches()
        if any(np.linalg.norm(w.force) > 1.0 for w in wrenches.values()):
            world.set_command(0.0, 0.0, 0.0)
            return wrenches
    raise AssertionError('no pad touched anything')


@pytest.mark.parametrize('tracking', ['joints', 'damper'])
def test_free_space_tracking_reproduces_commanded_displacement(scenario: Scenario,
                                                               tracking: str) -> None:
    world = GripperWorld(scenario, tracking=tracking)
    start = np.array([-0.45, -0.6, -0.2])
    displacement = np.array([0.9, -0.436, 0.5])   # 1.0 m of translation and 0.5 rad
    world.reset(start)
    duration = 5.0
    world.set_command(*(displacement / duration))
    world.advance(duration)
    world.set_command(0.0, 0.0, 0.0)
    world.advance(0.2)
    error = world.pose() - (start + displacement)
    assert np.linalg.norm(error[:2]) < 1e-3
    assert abs(error[2]) < 1e-3
    assert not world.true_contacts()
    assert np.allclose(world.velocity(), 0.0, atol=1e-6)
    assert world.time == pytest.approx(5.2)


def test_pose_is_the_gripper_frame(scenario: Scenario) -> None:
    world = GripperWorld(scenario)
    world.reset((0.1, -0.7, 0.4))
    assert np.allclose(world.pose(), (0.1, -0.7, 0.4))
    world.set_command(0.0, 0.0, 0.5)
    world.advance(1.0)
    world.set_command(0.0, 0.0, 0.0)
    world.advance(0.2)
    # Pure rotation about the gripper frame origin (the palm centre): the origin stays put.
    assert np.allclose(world.pose(), (0.1, -0.7, 0.9), atol=1e-6)


def test_guarded_descent_touches_floor_with_left_pad_tip(scenario: Scenario) -> None:
    world = GripperWorld(scenario)
    world.reset((0.0, -1.5, 0.0))
    wrenches = _descend_until_touch(world)
    left, right = wrenches['left_fingertip'], wrenches['right_fingertip']
    # Only the left pad reaches the floor first (its bottom is at -0.757, the right one's at
    # -0.734).
    assert np.allclose(right.force, 0.0) and right.torque == 0.0
    assert left.force[1] > 1.0 and abs(left.force[0]) < 0.2 * left.force[1]
    sensor = scenario.gripper.sensor('left_fingertip')
    side = list(sensor.sides)[int(classify_side(sensor, left.force / np.linalg.norm(left.force)))]
    assert side == 'tip'
    assert world.true_contacts() == {('left_fingertip', 'floor')}
    assert world.pose()[1] == pytest.approx(FLOOR_TOP + 0.757, abs=2e-3)
    assert abs(world.pose()[0]) < 1e-3
    # Stopped: the contact force fades and the gripper stays.
    world.advance(0.2)
    held = world.pose()
    world.advance(0.5)
    assert np.allclose(world.pose(), held, atol=1e-4)


def test_pushing_on_pivots_until_both_pads_touch(scenario: Scenario) -> None:
    world = GripperWorld(scenario)
    world.reset((0.0, -1.5, 0.0))
    _descend_until_touch(world)
    world.set_command(0.0, -0.1, 0.0)
    world.advance(1.0)
    wrenches = world.true_wrenches()
    assert {('left_fingertip', 'floor'), ('right_fingertip', 'floor')} <= world.true_contacts()
    for wrench in wrenches.values():
        assert wrench.force[1] > 1.0 and abs(wrench.force[0]) < 0.2 * wrench.force[1]
    assert world.pose()[2] == pytest.approx(BOTH_PADS_THETA, abs=2e-3)
    assert abs(world.pose()[0]) < 2e-3
    # The tracking bound holds: the floor carries at most max_force.
    total = sum(w.force[1] for w in wrenches.values())
    assert total <= scenario.gripper.max_force * 1.01


def test_palm_and_finger_contacts_give_no_wrench(scenario: Scenario) -> None:
    world = GripperWorld(scenario)
    world.reset((-0.6, -1.0, 0.0))
    world.set_command(-0.1, 0.0, 0.0)           # left finger's outer face into the west wall
    world.advance(5.0)
    assert ('left_finger', 'west_wall') in world.true_contacts()
    assert world.pose()[0] == pytest.approx(-1.45 + 0.493, abs=2e-3)
    for wrench in world.true_wrenches().values():
        assert np.all(wrench.force == 0.0) and wrench.torque == 0.0
    world.reset((0.0, -0.3, 0.0))
    world.set_command(0.0, 0.1, 0.0)            # palm top into the ceiling
    world.advance(5.0)
    assert ('palm', 'ceiling') in world.true_contacts()
    for wrench in world.true_wrenches().values():
        assert np.all(wrench.force == 0.0) and wrench.torque == 0.0


@pytest.mark.parametrize('tracking, friction', [('joints', 0.1), ('joints', 0.0), ('damper', 0.0)])
def test_tilted_gripper_pivots_about_the_touching_corner(scenario: Scenario, tracking: str,
                                                         friction: float) -> None:
    world = GripperWorld(scenario, tracking=tracking, friction=friction)
    world.reset(TILTED)
    world.set_command(0.0, -0.1, 0.0)
    thetas = []
    pivoting = 0
    for _ in range(6000):
        world.step()
        thetas.append(world.pose()[2])
        if world.true_contacts() == {('left_fingertip', 'floor')}:
            pivoting += 1
            # The pivot: the left pad's lowest corner stays on the floor and slides, the palm
            # centre keeps its x (the contact normal is vertical).
            corners = _pad_world_corners(world, 'left_fingertip')
            assert corners[:, 1].min() == pytest.approx(FLOOR_TOP, abs=1e-3)
            assert world.pose()[0] == pytest.approx(TILTED[0], abs=3e-3)
    assert pivoting > 100
    assert np.all(np.diff(thetas) <= 1e-4)          # rotates towards theta = 0, never back
    assert thetas[-1] == pytest.approx(BOTH_PADS_THETA, abs=2e-3)
    assert {('left_fingertip', 'floor'), ('right_fingertip', 'floor')} <= world.true_contacts()


def test_damper_mode_matches_the_planner_projection_while_pivoting(scenario: Scenario) -> None:
    """Frictionless damper tracking gives the velocity closest to the command (planner metric)."""
    world = GripperWorld(scenario, tracking='damper', friction=0.0)
    radius = scenario.planner.rotation_radius
    world.reset(TILTED)
    command = np.array([0.03, -0.1, 0.0])
    world.set_command(*command)
    checked = 0
    for _ in range(4000):
        world.step()
        if world.true_contacts() != {('left_fingertip', 'floor')}:
            continue
        corners = _pad_world_corners(world, 'left_fingertip')
        lever = corners[np.argmin(corners[:, 1]), 0] - world.pose()[0]
        # Constraint vy + omega * lever = 0; metric diag(1, 1, radius**2).
        row = np.array([0.0, 1.0, lever])
        weights = np.array([1.0, 1.0, 1.0 / radius ** 2])
        lam = -(row @ command) / (row @ (weights * row))
        expected = command + lam * weights * row
        if checked > 50:                               # past the impact transient
            assert np.allclose(world.velocity(), expected, atol=2e-3)
        checked += 1
    assert checked > 500


@pytest.mark.parametrize('start, motion', [
    ((0.75, -1.5, 0.3), (0.0, -0.3, 0.0)),          # pivot about the left pad's corner, halfway
    ((0.75, -1.5, 0.3), (-0.15, -0.3, 0.0)),        # ... with a lateral component
    ((0.6, -1.55, -0.5), (0.0, -0.35, 0.0)),        # tilted the other way: the right pad pivots
    ((0.0, -1.55, 0.0), (0.15, -0.4, 0.0)),         # both pads down, then sliding along the floor
])
def test_damper_mode_ends_connect_motions_where_the_planner_predicts(
        scenario: Scenario, start: tuple[float, float, float],
        motion: tuple[float, float, float]) -> None:
    from rcerrt_ros.planning.contact import ContactModel
    from rcerrt_ros.planning.forward_model import Action, ActionType, ForwardSimulator

    simulator = ForwardSimulator(ContactModel(scenario),
                                 rotation_radius=scenario.planner.rotation_radius)
    predicted = simulator.simulate(np.array([start]),
                                   Action(ActionType.CONNECT, np.array(motion))).configs[0]
    world = GripperWorld(scenario, tracking='damper')
    world.reset(start)
    duration = float(np.linalg.norm(motion[:2])) / 0.1
    world.set_command(*(np.array(motion) / duration))
    world.advance(duration)
    world.set_command(0.0, 0.0, 0.0)
    world.advance(0.3)
    error = world.pose() - predicted
    assert np.linalg.norm(error[:2]) < 0.01
    assert abs(error[2]) < 0.03


def test_default_friction_depends_on_the_tracking_mode(scenario: Scenario) -> None:
    assert GripperWorld(scenario).friction == 0.1
    assert GripperWorld(scenario, tracking='damper').friction == 0.0
    assert GripperWorld(scenario, tracking='damper', friction=0.3).friction == 0.3


def test_reset_rejects_collisions_and_bad_poses(scenario: Scenario) -> None:
    world = GripperWorld(scenario)
    with pytest.raises(ProblemError) as error:
        world.reset((0.0, -2.2, 0.0))                  # fingers through the floor and object
    assert error.value.code == 'INVALID_START'
    with pytest.raises(ProblemError):
        world.reset((float('nan'), 0.0, 0.0))
    with pytest.raises(ProblemError):
        world.set_command(0.0, float('inf'), 0.0)
    assert world.collides((0.0, -2.2, 0.0))
    assert not world.collides(scenario.start.mean)
    world.reset((0.2, -0.8, 0.1))
    world.set_command(0.1, 0.0, 0.0)
    world.advance(0.1)
    world.reset((0.0, -0.6, 0.0))
    assert np.allclose(world.pose(), (0.0, -0.6, 0.0))
    assert np.allclose(world.velocity(), 0.0) and np.allclose(world.command(), 0.0)
    assert not world.true_contacts()


def test_sample_start_is_collision_free_truncated_and_seeded(scenario: Scenario) -> None:
    world = GripperWorld(scenario)
    start = scenario.start
    samples = np.array([world.sample_start(np.random.default_rng(seed)) for seed in range(40)])
    z = (samples - start.mean) / start.std
    assert np.all(np.abs(z) <= start.truncation + 1e-12)
    assert np.std(samples[:, 2]) > 0.3                 # theta std 0.7: the spread is there
    for pose in samples:
        assert not world.collides(pose)
    assert np.allclose(world.pose(), samples[-1])
    again = world.sample_start(np.random.default_rng(7))
    assert np.array_equal(again, samples[7])
    narrow = scenario.with_start(start.__class__(np.array([0.0, -2.2, 0.0]), np.zeros(3), 1, 2.0))
    with pytest.raises(ProblemError) as error:
        GripperWorld(narrow).sample_start(np.random.default_rng(0), max_attempts=5)
    assert error.value.code == 'INVALID_START'


def _run_noisy(scenario: Scenario, seed: int) -> tuple[np.ndarray, list[np.ndarray]]:
    world = GripperWorld(scenario, noise_std=(0.05, 0.05, 0.005), seed=seed)
    world.reset((0.0, -1.6, 0.1))
    world.set_command(0.02, -0.1, 0.0)
    readings = []
    for _ in range(2500):
        world.step()
        readings.append(np.concatenate([np.append(w.force, w.torque)
                                        for w in world.wrenches().values()]))
    return world.pose(), readings


def test_deterministic_for_a_seed(scenario: Scenario) -> None:
    pose_a, readings_a = _run_noisy(scenario, seed=3)
    pose_b, readings_b = _run_noisy(scenario, seed=3)
    pose_c, readings_c = _run_noisy(scenario, seed=4)
    assert np.array_equal(pose_a, pose_b)
    assert np.array_equal(np.array(readings_a), np.array(readings_b))
    assert np.array_equal(pose_a, pose_c)                # noise does not feed back into physics
    assert not np.array_equal(np.array(readings_a), np.array(readings_c))


def test_noise_and_bias_are_applied(scenario: Scenario) -> None:
    std = np.array([0.05, 0.1, 0.01])
    world = GripperWorld(scenario, noise_std=std, bias={'left_fingertip': (0.3, -0.2, 0.01)},
                         seed=1)
    world.reset((0.0, -1.0, 0.0))
    samples: dict[str, list[np.ndarray]] = {'left_fingertip': [], 'right_fingertip': []}
    for _ in range(4000):
        world.step()
        for name, wrench in world.wrenches().items():
            samples[name].append(np.append(wrench.force, wrench.torque))
    left, right = np.array(samples['left_fingertip']), np.array(samples['right_fingertip'])
    assert np.allclose(left.mean(axis=0), (0.3, -0.2, 0.01), atol=5 * std / np.sqrt(len(left)))
    assert np.allclose(right.mean(axis=0), 0.0, atol=5 * std / np.sqrt(len(right)))
    assert np.allclose(left.std(axis=0), std, rtol=0.1)
    for wrench in world.true_wrenches().values():
        assert np.all(wrench.force == 0.0) and wrench.torque == 0.0
    biased = GripperWorld(scenario, bias=(1.0, 2.0, 0.5))
    for wrench in biased.wrenches().values():
        assert np.allclose(wrench.force, (1.0, 2.0)) and wrench.torque == 0.5
    with pytest.raises(ProblemError):
        GripperWorld(scenario, bias={'thumb': (0.0, 0.0, 0.0)})
    with pytest.raises(ProblemError):
        GripperWorld(scenario, noise_std=(-1.0, 0.0, 0.0))


def test_torque_is_the_moment_about_the_pad_centre(scenario: Scenario) -> None:
    world = GripperWorld(scenario)
    world.reset(TILTED)
    world.set_command(0.0, -0.1, 0.0)
    checked = 0
    for _ in range(3000):
        world.step()
        if world.true_contacts() != {('left_fingertip', 'floor')} or world.pose()[2] < 0.02:
            continue                                   # theta near 0: a flat edge contact
        wrench = world.true_wrenches()['left_fingertip']
        if np.linalg.norm(wrench.force) < 1.0:
            continue
        # Vertex contact at the pad's lowest corner: the moment arm is that corner minus the
        # pad centre, in the sensor (= gripper) frame.
        sensor = scenario.gripper.sensor('left_fingertip')
        corners = _pad_world_corners(world, 'left_fingertip')
        arm = sensor.polygon.vertices[np.argmin(corners[:, 1])] - sensor.origin
        expected = arm[0] * wrench.force[1] - arm[1] * wrench.force[0]
        assert wrench.torque == pytest.approx(expected, abs=2e-3 * np.linalg.norm(wrench.force))
        checked += 1
    assert checked > 100


def test_average_wrenches_over_a_publishing_period(scenario: Scenario) -> None:
    world = GripperWorld(scenario)
    world.reset((0.0, -1.5, 0.0))
    _descend_until_touch(world)
    world.set_command(0.0, -0.1, 0.0)
    world.average_wrenches()
    forces = []
    for _ in range(10):
        world.step()
        forces.append(world.true_wrenches()['left_fingertip'].force)
    average = world.average_wrenches()['left_fingertip']
    assert np.allclose(average.force, np.mean(forces, axis=0))
    assert np.allclose(world.average_wrenches()['left_fingertip'].force, forces[-1])


def test_invalid_parameters_are_rejected(scenario: Scenario) -> None:
    for kwargs in ({'dt': 0.0}, {'substeps': 0}, {'friction': -0.1}, {'tracking': 'teleport'},
                   {'mass': -1.0}, {'damping': float('nan')}):
        with pytest.raises(ProblemError):
            GripperWorld(scenario, **kwargs)
    world = GripperWorld(scenario, dt=2e-3, substeps=2)
    with pytest.raises(ProblemError):
        world.advance(-1.0)
    assert world.advance(0.01) == 5
