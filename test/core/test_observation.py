"""Tests of the wrench-based contact location and side rule (no ROS needed)."""

from __future__ import annotations

import numpy as np
import pytest
from rcerrt_ros.planning.contact import classify_side, ContactModel
from rcerrt_ros.planning.forward_model import ForwardSimulator
from rcerrt_ros.planning.observation import (locate_contact, ObservationModel, pad_torque,
                                             PadOutline)
from rcerrt_ros.planning.scenario import Scenario
from rcerrt_ros.sim.gripper_world import GripperWorld

LEFT = 0
TIP, OUTER, INNER = 0, 1, 2


def _outline_points(outline: PadOutline, rng: np.random.Generator,
                    count: int) -> tuple[np.ndarray, np.ndarray]:
    """Random points on the outline's edges and the edge each lies on."""
    edges = rng.integers(0, len(outline.vertices), count)
    start = outline.vertices[edges]
    end = np.roll(outline.vertices, -1, axis=0)[edges]
    share = rng.uniform(0.0, 1.0, count)[:, None]
    return start + share * (end - start), edges


def test_the_line_of_action_locates_a_single_contact_under_friction(scenario: Scenario) -> None:
    sensor = scenario.gripper.sensors[LEFT]
    outline = PadOutline.of(sensor)
    rng = np.random.default_rng(1)
    points, edges = _outline_points(outline, rng, 400)
    # The force pushes into the pad: inward normal turned by up to atan(0.6) (friction 0.6).
    tilt = rng.uniform(-np.arctan(0.6), np.arctan(0.6), 400)
    inward = -outline.normals[edges]
    c, s = np.cos(tilt), np.sin(tilt)
    forces = rng.uniform(1.0, 20.0, 400)[:, None] * np.stack(
        [c * inward[:, 0] - s * inward[:, 1], s * inward[:, 0] + c * inward[:, 1]], axis=1)
    location = locate_contact(outline, forces, pad_torque(points, forces))
    assert location.on_pad.all()
    assert np.allclose(location.point, points, atol=1e-9)


def test_the_side_is_the_face_holding_the_contact_not_the_force_direction(
        scenario: Scenario) -> None:
    sensor = scenario.gripper.sensors[LEFT]
    rule = ObservationModel()
    # Mid tip face, force turned 50 degrees by friction: by its direction it reads 'inner'.
    force = np.array([[-np.sin(0.87), np.cos(0.87)]]) * 5.0
    point = np.array([[0.0, -0.046]])
    assert int(classify_side(sensor, force / 5.0)[0]) == INNER
    assert int(rule.sides(sensor, force, pad_torque(point, force))[0]) == TIP
    # On the outer face, pushed inwards and up by friction: 'outer'.
    force = np.array([[1.0, 0.5]])
    point = np.array([[-0.0665, -0.01]])
    assert int(rule.sides(sensor, force, pad_torque(point, force))[0]) == OUTER


def test_at_a_corner_the_force_direction_decides_between_its_two_faces(scenario: Scenario) -> None:
    sensor = scenario.gripper.sensors[LEFT]
    rule = ObservationModel()
    corner = np.array([[-0.0665, -0.046]])                  # tip and outer meet here
    steep = np.array([[0.3, 1.0]])                            # closer to the tip's inward normal
    flat = np.array([[1.0, 0.3]])
    assert int(rule.sides(sensor, steep, pad_torque(corner, steep))[0]) == TIP
    assert int(rule.sides(sensor, flat, pad_torque(corner, flat))[0]) == OUTER
    # Never a side of the other corner's faces, whatever the direction.
    away = np.array([[-1.0, 0.2]])
    assert int(rule.sides(sensor, away, pad_torque(corner, away))[0]) in (TIP, OUTER, INNER)


def test_a_force_outside_the_located_faces_cone_is_read_by_its_direction(
        scenario: Scenario) -> None:
    sensor = scenario.gripper.sensors[LEFT]
    outline = PadOutline.of(sensor)
    rule = ObservationModel(face_force_angle=np.pi / 3)
    # The tip and inner corner of the left pad pressed on a wall along the tip's normal, its line
    # of action 1 mm beside the corner (torque noise of 2 mN m at 2 N) and tilted by 0.04: the line
    # grazes the inner face and enters it 25 mm from the corner.
    force = np.array([[-0.08, 2.0]])
    torque = pad_torque(np.array([[0.0675, -0.046]]), force)
    location = locate_contact(outline, force, torque)
    assert outline.edge_side[location.edge[0]] == INNER
    assert location.along[0] > rule.corner_band
    assert int(ObservationModel(face_force_angle=np.pi).sides(sensor, force, torque)[0]) == INNER
    assert int(rule.sides(sensor, force, torque)[0]) == TIP
    assert rule.side_of(sensor, -0.08, 2.0, float(torque[0])) == TIP
    # A face contact within the cone is still read by its location: 50 degrees on the tip face.
    force = np.array([[-np.sin(0.87), np.cos(0.87)]]) * 5.0
    assert int(rule.sides(sensor, force, pad_torque(np.array([[0.0, -0.046]]), force))[0]) == TIP


def test_a_line_that_misses_the_pad_is_read_by_its_direction(scenario: Scenario) -> None:
    sensor = scenario.gripper.sensors[LEFT]
    outline = PadOutline.of(sensor)
    force = np.array([[0.0, 3.0]])
    torque = np.array([3.0 * 0.5])                              # line x = 0.5, far beside the pad
    assert not locate_contact(outline, force, torque).on_pad[0]
    assert int(
        ObservationModel().sides(sensor, force, torque)[0]) == int(classify_side(sensor,
                                                                                 force / 3.0)[0])


def test_candidates_widen_only_near_a_class_boundary(scenario: Scenario) -> None:
    sensor = scenario.gripper.sensors[LEFT]
    rule = ObservationModel()
    corner = np.array([[-0.0665, -0.046], [0.0, -0.046]])
    # 45 degrees at the corner; mid face
    forces = np.array([[1.0, 1.0], [0.0, 2.0]])
    possible = rule.candidates(sensor, forces, pad_torque(corner, forces))
    assert possible[0, TIP] and possible[0, OUTER] and not possible[0, INNER]
    assert possible[1].tolist() == [True, False, False]
    assert rule.robust(sensor, forces, pad_torque(corner, forces)).tolist() == [False, True]


def test_the_model_predicts_the_wrench_of_its_contact_points(scenario: Scenario) -> None:
    model = ContactModel(scenario)
    simulator = ForwardSimulator.for_scenario(model)
    # Tilted so that only the left pad's outer tip corner touches the floor (y = -2.5), pushed
    # down.
    theta = -0.3
    corner = np.array([-0.4365, -0.757])
    c, s = np.cos(theta), np.sin(theta)
    y = -2.5 - (s * corner[0] + c * corner[1])
    config = np.array([[0.0, y, theta]])
    wrench = simulator.pad_forces(config, model.pair_values(config), np.array([[0.0, -0.1, 0.0]]))
    force, torque = wrench[0, LEFT, :2], wrench[0, LEFT, 2]
    assert np.linalg.norm(force) > 1.0 and np.linalg.norm(wrench[0, 1, :2]) == 0.0
    location = locate_contact(PadOutline.of(scenario.gripper.sensors[LEFT]), force[None],
                              np.array([torque]))
    assert np.allclose(location.point[0], corner - scenario.gripper.sensors[LEFT].origin,
                       atol=1e-6)


def _pymunk_contact(world: GripperWorld, pad: str) -> np.ndarray:
    """Mean of pymunk's contact points on ``pad``, in its sensor frame."""
    points = []

    def collect(arbiter) -> None:
        shape = arbiter.shapes[0] if arbiter.shapes[0].body is world.body else arbiter.shapes[1]
        if world._robot_name.get(shape) == pad:
            for point in arbiter.contact_point_set.points:
                points.append(world.body.world_to_local(point.point_a if shape is arbiter.shapes[0]
                                                        else point.point_b))

    world.body.each_arbiter(collect)
    assert points, f'{pad} touches nothing'
    origin = world._origins[pad]
    return np.mean([(p.x, p.y) for p in points], axis=0) - origin


@pytest.mark.parametrize('friction', [0.0, 0.3, 0.6])
@pytest.mark.parametrize('pose, command, expected_side', [
    # pad corner pressed on the floor, dragged
    ((-0.8, -1.55, 0.35), (0.05, -0.1, 0.0), 'tip'),
    # the object's top corner on the tip face
    ((0.2, -1.3, 0.1), (0.0, -0.1, 0.0), 'tip'),
])
def test_gripper_sim_torque_locates_pymunk_contact(scenario: Scenario, friction: float,
                                                   pose: tuple,
                                                   command: tuple, expected_side: str) -> None:
    world = GripperWorld(scenario, tracking='damper', friction=friction)
    world.reset(pose)
    world.set_command(*command)
    rule = ObservationModel.from_settings(scenario.planner)
    sensor = scenario.gripper.sensors[LEFT]
    for _ in range(4000):
        world.step()
        reading = world.true_wrenches()[sensor.name]
        if np.linalg.norm(reading.force) > 2.0:
            break
    for _ in range(30):                                        # past the impact, pushing
        world.step()
    reading = world.true_wrenches()[sensor.name]
    assert np.linalg.norm(reading.force) > 1.0
    located = locate_contact(rule.outline(sensor), reading.force[None], np.array([reading.torque]))
    assert located.on_pad[0]
    assert np.allclose(located.point[0], _pymunk_contact(world, sensor.name), atol=3e-3)
    side = list(
        sensor.sides)[int(rule.sides(sensor, reading.force[None], np.array([reading.torque]))[0])]
    assert side == expected_side


@pytest.mark.parametrize('face_force_angle', [np.pi, np.pi / 3])
def test_the_one_reading_form_is_the_batch_rule(scenario: Scenario,
                                                face_force_angle: float) -> None:
    rule = ObservationModel(face_force_angle=face_force_angle)
    rng = np.random.default_rng(4)
    forces = rng.normal(0.0, 3.0, (600, 2))
    torques = rng.normal(0.0, 0.2, 600)
    for sensor in scenario.gripper.sensors:
        batch = rule.sides(sensor, forces, torques)
        possible = rule.candidates(sensor, forces, torques)
        for k in range(len(forces)):
            fx, fy, tz = float(forces[k, 0]), float(forces[k, 1]), float(torques[k])
            assert rule.side_of(sensor, fx, fy, tz) == batch[k]
            assert rule.candidates_of(sensor, fx, fy,
                                      tz) == set(np.nonzero(possible[k])[0].tolist())
