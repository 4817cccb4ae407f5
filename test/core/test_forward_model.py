"""Contact detection and the forward simulation of actions."""

from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest
from rcerrt_ros.planning import projection
from rcerrt_ros.planning.contact import (_common_count, _polygon_maximum, _ranges, classify_side,
                                         ContactModel, CORNER_REACH, FLAT_ANGLE)
from rcerrt_ros.planning.forward_model import (_contacts_subset, _merged_contacts, Action,
                                               ActionType, ForwardSimulator, Outcome, StopReason)
from rcerrt_ros.planning.projection import ContactRows, coulomb_one_contact, friction_sweeps
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path
from rcerrt_ros.planning.small_systems import active_sets, adjugates, cramer, principal_entries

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
    configs = np.array([[0.0, -0.55, 0.0], [0.0, -1.743, 0.0], [0.0, -1.7425, 0.0],
                        [0.0, -1.73, 0.0]])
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
    outcome = simulator.simulate(np.array([[0.0, -0.55, 0.0]]),
                                 Action(ActionType.GUARDED, np.array([0.3, 0.0, 0.0])))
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
    assert pairs(model, press.bits[0]) == {('left_fingertip.tip', 'floor'),
                                           ('right_fingertip.tip', 'floor')}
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
    assert outcome.deflection[0] < 1e-12


def test_deflection_measures_what_contacts_take_off_a_connect(model, simulator):
    # Left and up from 0.057 m beside the west wall: the left finger lands flat on it, and the
    # frictionless model slides it up the wall for the rest, taking away 0.3 - 0.057 of the
    # leftward motion. A connect away from that wall contact leaves it untouched.
    landing = simulator.simulate(np.array([[-0.9, -1.0, 0.0]]),
                                 Action(ActionType.CONNECT, np.array([-0.3, 0.3, 0.0])))
    np.testing.assert_allclose(landing.configs[0], [-0.957, -0.7, 0.0], atol=1e-3)
    np.testing.assert_allclose(landing.deflection[0], 0.3 - 0.057, atol=1e-3)
    leaving = simulator.simulate(landing.configs,
                                 Action(ActionType.CONNECT, np.array([0.1, 0.3, 0.0])))
    assert leaving.deflection[0] < 1e-9


def test_pressed_is_the_commanded_length_a_contact_turns(model, simulator):
    # The same landing: free for 0.057 of the 0.3 leftward (19 % of the command), then the pad
    # pressed on the wall for the rest of the 0.424 m command. Free space and a connect away from
    # the contact press nothing.
    command = np.array([-0.3, 0.3, 0.0])
    landing = simulator.simulate(np.array([[-0.9, -1.0, 0.0]]),
                                 Action(ActionType.CONNECT, command))
    np.testing.assert_allclose(landing.pressed[0], (1.0 - 0.057 / 0.3) * np.hypot(0.3, 0.3),
                               atol=2e-3)
    leaving = simulator.simulate(landing.configs,
                                 Action(ActionType.CONNECT, np.array([0.1, 0.3, 0.0])))
    free = simulator.simulate(np.array([[0.0, -0.55, 0.0]]),
                              Action(ActionType.CONNECT, np.array([0.4, -0.3, 0.6])))
    assert leaving.pressed[0] == 0.0 and free.pressed[0] == 0.0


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
    outcome = simulator.simulate(particles, Action(ActionType.CONNECT, np.array([0.5, 0.0, 0.0])),
                                 noise)
    np.testing.assert_allclose(outcome.configs[:, 0], [0.55, 0.45], atol=1e-9)


def test_pads_are_sensed_by_force_not_by_touch(model, simulator):
    """
    Check that a pad pressed into the floor is sensed.

    The same pad merely touching under a sideways push is not.
    """
    down = simulator.simulate(np.array([[0.9, -1.2, 0.0]]), DOWN)
    assert down.reason[0] == StopReason.SENSED_CONTACT
    force = down.forces[0, 0]
    # pushes up on the left pad
    assert np.linalg.norm(force) > simulator.force_threshold and force[1] > 0.0
    lift = simulator.simulate(down.configs,
                              Action(ActionType.CONNECT, np.array([0.0, 0.0005, 0.0])))
    assert not lift.sensed.any()
    assert down.ambiguous(1.0, 1.0).tolist() == [False]
    assert down.ambiguous(np.linalg.norm(force), 1.5).tolist() == [True]


def test_exact_projection_satisfies_the_kkt_conditions(simulator):
    """
    Random projection problems of up to six rows.

    The step is feasible, its multipliers are non-negative and complementary, and no feasible step
    is closer to the command.
    """
    rng = np.random.default_rng(11)
    count, slots = 400, 6
    normals = rng.normal(size=(count, slots, 2))
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    levers = rng.uniform(-0.8, 0.8, (count, slots, 2))
    jac = np.concatenate([normals,
                          (levers[..., 0] * normals[..., 1]
                           - levers[..., 1] * normals[..., 0])[..., None]],
                         axis=2)
    # Feasible by construction (some step satisfies every row), like real contacts; some rows start
    # violated (a vertex slightly beneath its edge), as after a linearised rotation step.
    feasible = rng.normal(0.0, 0.01, (count, 3))
    gaps = -np.einsum('pki,pi->pk', jac, feasible) + rng.uniform(0.0, 0.01, (count, slots))
    active = rng.random((count, slots)) < 0.8
    desired = rng.normal(0.0, 0.05, (count, 3))
    step, impulse = simulator.projection.solve(desired, jac, gaps, active, with_impulse=True)
    rows = np.einsum('pki,pi->pk', jac, step) + gaps
    weight = np.array([1.0, 1.0, simulator.rotation_radius ** 2])
    assert np.all((rows >= -1e-8) | ~active)
    assert np.all(impulse >= -1e-9) and np.all(np.abs(impulse * rows) < 1e-8)
    # Stationarity: W (step - desired) = J^T impulse.
    np.testing.assert_allclose(weight * (step - desired), np.einsum('pki,pk->pi', jac, impulse),
                               atol=1e-8)
    # Projected Gauss-Seidel converges to the same steps where it converges at all.
    simulator_pgs = ForwardSimulator(simulator.model, simulator.rotation_radius,
                                     solver_iterations=3000)
    reference = simulator_pgs.projection.gauss_seidel(desired, jac, gaps, active)
    converged = np.all((np.einsum('pki,pi->pk', jac, reference) + gaps >= -1e-9) | ~active, axis=1)
    assert converged.mean() > 0.5
    np.testing.assert_allclose(step[converged], reference[converged], atol=1e-6)


def test_each_particle_moves_as_if_it_were_alone(model, simulator):
    """
    Vectorising over particles must not couple them.

    A batch gives every particle the outcome it has on its own (the planner's merges and early
    stops rely on it).
    """
    rng = np.random.default_rng(5)
    particles = rng.normal([0.0, -0.9, 0.0], [0.3, 0.2, 0.7], (200, 3))
    particles = particles[~model.in_collision(particles)][:12]
    for motion in ([-0.3, -2.0, 0.4], [1.5, -1.0, -0.6]):
        action = Action(ActionType.GUARDED, np.array(motion))
        batch = simulator.simulate(particles, action)
        for index in range(len(particles)):
            alone = simulator.simulate(particles[index:index + 1], action)
            np.testing.assert_allclose(alone.configs[0], batch.configs[index], atol=1e-9)
            assert alone.reason[0] == batch.reason[index]
            assert np.array_equal(alone.sensed[0], batch.sensed[index])


def test_stop_early_ends_the_simulation_when_the_caller_says_so(model, simulator):
    # The first lands on the floor in one sub-step; the tilted ones land on a finger body and
    # pivot for several sub-steps before (or without) sensing.
    particles = np.array([[0.9, -1.2, 0.0], [0.0, -0.55, 1.2], [0.0, -0.55, -1.2]])
    calls = []

    def stop_after_first(bits, sensed, travel):
        calls.append(len(bits))
        return True

    outcome = simulator.simulate(particles, DOWN, stop_early=stop_after_first)
    assert calls == [1]
    assert outcome.reason[0] == StopReason.SENSED_CONTACT
    assert list(outcome.reason[1:]) == [StopReason.STOPPED_EARLY] * 2
    full = simulator.simulate(particles, DOWN, stop_early=lambda *_: False)
    assert StopReason.STOPPED_EARLY not in full.reason
    np.testing.assert_allclose(full.configs[0], outcome.configs[0])


def test_a_silent_touch_ends_the_simulation_when_asked(model, simulator):
    # The first lands with its pad on the floor in one sub-step; the tilted one lands on the left
    # finger body, felt by no sensor, and pivots on it for several sub-steps.
    particles = np.array([[0.9, -1.2, 0.0], [0.0, -0.55, 1.2]])
    full = simulator.simulate(particles, DOWN)
    assert StopReason.SILENT_CONTACT not in full.reason and not full.stopped().any()
    cut = simulator.simulate(particles, DOWN, stop_on_silent_contact=True)
    assert list(cut.reason) == [StopReason.SENSED_CONTACT, StopReason.SILENT_CONTACT]
    assert list(cut.stopped()) == [False, True]
    np.testing.assert_allclose(cut.configs[0], full.configs[0])
    assert cut.travel[1] < full.travel[1] - 0.01
    touched = model.summarize(cut.configs[1:]).bits
    assert model.has_silent_contact(touched)[0]
    # Touching silently at its start exempts a particle: it leaves the object, or stays on it.
    for action in (Action(ActionType.CONNECT, np.array([0.0, 0.2, 0.0])), DOWN):
        again = simulator.simulate(cut.configs[1:], action, stop_on_silent_contact=True)
        assert again.reason[0] != StopReason.SILENT_CONTACT
        plain = simulator.simulate(cut.configs[1:], action)
        np.testing.assert_allclose(again.configs, plain.configs)


def test_outcomes_of_particle_subsets_combine_in_the_original_order(model, simulator):
    particles = np.array([[0.9, -1.2, 0.0], [0.0, -0.55, 1.2], [-0.9, -1.0, 0.1],
                          [0.5, -0.6, -0.3]])
    whole = simulator.simulate(particles, DOWN)
    odd, even = np.array([1, 3]), np.array([0, 2])
    parts = Outcome.combine([(odd, simulator.simulate(particles[odd], DOWN)),
                             (even, simulator.simulate(particles[even], DOWN))])
    for name in ('configs', 'bits', 'sensed', 'travel', 'reason', 'forces'):
        np.testing.assert_allclose(getattr(parts, name), getattr(whole, name), atol=1e-12)
    skipped = Outcome.combine([(odd, Outcome.not_simulated(particles[odd], whole)),
                               (even, simulator.simulate(particles[even], DOWN))])
    assert list(skipped.reason[odd]) == [StopReason.STOPPED_EARLY] * 2
    np.testing.assert_allclose(skipped.configs[odd], particles[odd])


def test_a_set_interrupt_stops_a_simulation_before_its_next_substep(simulator):
    import threading

    from rcerrt_ros.planning.forward_model import SimulationInterrupted

    start = np.array([[0.0, -0.55, 0.0], [0.0, -0.55, 0.3]])
    simulator.interrupt = threading.Event()
    assert simulator.simulate(start, DOWN).reason.tolist() == [StopReason.SENSED_CONTACT] * 2
    simulator.interrupt.set()
    with pytest.raises(SimulationInterrupted):
        simulator.simulate(start, DOWN)
    simulator.interrupt = None


def _configs_near_contact(model, count=60, seed=3):
    """
    Collision-free configurations.

    Many of them touching the floor or the object (after a guarded move).
    """
    rng = np.random.default_rng(seed)
    free = rng.normal([0.0, -1.2, 0.0], [0.8, 0.4, 0.6], (800, 3))
    free = free[~model.in_collision(free)][:count]
    landed = ForwardSimulator(model).simulate(free[: count // 2],
                                              Action(ActionType.GUARDED,
                                                     np.array([0.2, -2.0, 0.3])))
    return np.concatenate([free[count // 2:], landed.configs])


# Right fingertip near the object's top-left corner (x -0.1685, y -2.126), from a sampled slide:
# its outer-bottom corner 2 mm onto the object's top and 0.4 mm into it; then corner on corner.
NEAR_CORNER = np.array([-0.3175, -1.2854, -0.3597])
ON_CORNER = np.array([-0.3770, -1.2972, -0.2912])
# Right fingertip over the object's top-right corner: each corner 1 to 1.5 mm inside the other
# polygon.
CORNERS_OVERLAPPING = np.array([-0.0820, -1.3197, -0.2344])


def _dense_contacts(model, dist, along, kind_a):
    """
    Return the contact rule of :meth:`ContactModel.touching_pairs` on full arrays of one kind.

    The arrays are ``(P, Vertices, Edges)`` (``kind_a``: gripper vertices on world edges):
    touching, then inside the polygon its nearest edge, outside within the tolerance and, near the
    edge's ends, a separating one.
    """
    edge_ranges = model.world_body_ranges if kind_a else model.robot_shape_ranges
    vertex_ranges = model.robot_shape_ranges if kind_a else model.world_body_ranges
    lengths = model.world_edge_length if kind_a else model.robot_edge_length
    deepest = np.empty_like(dist)
    for start, count in edge_ranges:
        deepest[:, :, start:start + count] = dist[:, :, start:start + count].max(axis=2,
                                                                                 keepdims=True)
    previous, following = np.empty_like(dist), np.empty_like(dist)
    for start, count in vertex_ranges:
        block = dist[:, start:start + count]
        previous[:, start:start + count] = np.roll(block, 1, axis=1)
        following[:, start:start + count] = np.roll(block, -1, axis=1)
    tol = model.tolerance
    # The edges from each vertex to its previous and following neighbour (edge i starts at vertex
    # i).
    vertex_lengths = model.robot_edge_length if kind_a else model.world_edge_length
    before = np.concatenate([np.roll(vertex_lengths[start:start + count], 1) for start,
                             count in vertex_ranges])
    slack = tol + np.sin(FLAT_ANGLE) * np.stack([before, vertex_lengths])[:, :, None]
    interior = (along >= CORNER_REACH) & (along <= lengths - CORNER_REACH)
    separating = ((previous >= dist - slack[0]) & (following >= dist - slack[1])
                  | interior) & (dist >= -tol)
    return model.touching(dist, along, lengths) & np.where(deepest < 0.0, dist >= deepest,
                                                           separating)


def test_sparse_pair_queries_equal_their_dense_forms(model):
    configs = np.concatenate([_configs_near_contact(model),
                              [NEAR_CORNER, ON_CORNER, CORNERS_OVERLAPPING]])
    dist_a, along_a, dist_b, along_b = model.pair_distances(configs)
    dense_a, dense_b = (_dense_contacts(model, dist_a, along_a, True),
                        _dense_contacts(model, dist_b, along_b, False))
    for dense, touching in ((dense_a, model.touching(dist_a, along_a, model.world_edge_length)),
                            (dense_b, model.touching(dist_b, along_b, model.robot_edge_length))):
        # Both kinds have contacts, and pairs the rule drops.
        assert dense.any() and (touching & ~dense).any()
    values = model.pair_values(configs)
    assert values.shape == (2, len(configs), model.pair_count)
    dense = np.concatenate([dense_a.reshape(len(configs), -1), dense_b.reshape(len(configs), -1)],
                           axis=1)
    for got, expected in zip(model.touching_pairs(values), np.nonzero(dense)):
        np.testing.assert_array_equal(got, expected)
    for got, expected in zip(model.split_kinds(*model.touching_pairs(values)),
                             (np.nonzero(dense_a), np.nonzero(dense_b))):
        for got_index, expected_index in zip(got, expected):
            np.testing.assert_array_equal(got_index, expected_index)
    for got, expected in zip(model.split_pairs(values), (dist_a, along_a, dist_b, along_b)):
        np.testing.assert_array_equal(got, expected)


def test_a_corner_touches_only_along_the_edges_that_separate(model):
    """Near a corner, the lines of the edges that end there do not all bound the polygons."""
    # 2 mm from the corner the pad's corner is on the top only, though 2 mm beneath the line of the
    # object's left side (and the object's corner beneath the pad's outer side's line).
    assert pairs(model,
                 model.summarize(NEAR_CORNER[None]).bits[0]) == {('right_fingertip.tip',
                                                                  'object.top')}
    # Corner on corner: the object's top and the pad's outer side bound both corners; the object's
    # left side and the pad's tip cut through the other polygon there.
    contacts = model.touching_pairs(model.pair_values(ON_CORNER[None]))[1]
    (_, robot_vertex, world_edge), (_, world_vertex,
                                    robot_edge) = model.split_kinds(np.zeros_like(contacts),
                                                                    contacts)
    assert [model.world_surfaces[model.world_edge_surface[e]]
            for e in world_edge] == ['object.top']
    outer = model.scenario.gripper.sensor('right_fingertip').sides['outer']
    assert len(robot_edge) == 1 and np.allclose(model.robot_edge_normal[robot_edge[0]], outer)
    assert (model.robot_edge_end[robot_edge[0]] == robot_vertex[0]
            or robot_edge[0] == robot_vertex[0])


def test_a_slide_off_a_corner_leaves_it_and_a_press_past_it_meets_the_side(model, simulator):
    """
    At a corner the free motions are the union of the two half-planes: the command picks one.

    Pressed down and to the left, the pad's corner slips off the object's top-left corner (and
    loses contact) instead of being held there; pressed down and to the right past the corner, the
    left pad's inner side meets the object's corner and is sensed (what pymunk does in both cases).
    That reading lies within the observation margins of the tip side the slide started on: with
    the margins, the model (as the executor) reads it as the tip and slides on until the pad
    leaves the corner, as pymunk with the executor does too.
    """
    slide_left = Action(ActionType.SLIDE, np.array([-0.111, -0.760, -0.451]))
    start = np.array([[-0.2871, -1.2853, -0.3610]])
    outcome = simulator.simulate(start, slide_left,
                                 start_sensed=_keys(model, {'right_fingertip.tip'}))
    assert outcome.reason[0] == StopReason.CONTACT_CHANGED and not outcome.sensed[0].any()
    assert outcome.travel[0] < 0.05 and abs(outcome.configs[0, 0] - start[0, 0]) < 0.04
    slide_right = Action(ActionType.SLIDE, np.array([0.540, -0.590, 0.018]))
    start = np.array([[-0.3059, -1.2979, 0.6132]])
    tip = _keys(model, {'left_fingertip.tip'})
    exact = ForwardSimulator.for_scenario(ContactModel(model.scenario.with_planner(
        location_margin=0.0, angle_margin=0.0, model_friction=0.0)))
    outcome = exact.simulate(start, slide_right, start_sensed=tip)
    assert outcome.reason[0] == StopReason.CONTACT_CHANGED
    assert _sensed_names(model, outcome.sensed[0]) == {'left_fingertip.inner'}
    with_margins = simulator.simulate(start, slide_right, start_sensed=tip)
    assert with_margins.reason[0] == StopReason.CONTACT_CHANGED
    assert not with_margins.sensed[0].any()
    assert with_margins.travel[0] > outcome.travel[0]
    wrenches = np.concatenate([outcome.forces, outcome.torques[..., None]], axis=2)
    assert np.array_equal(simulator.read_as_start(outcome.sensed, tip[None], wrenches), tip[None])
    assert np.array_equal(exact.read_as_start(outcome.sensed, tip[None], wrenches),
                          outcome.sensed)


def test_corner_contacts_in_a_world_with_more_edges_than_the_gripper():
    """
    In ``slot`` the world has 24 edges and the gripper 20.

    Each kind's edge ends come from its own table.

    The right fingertip's corner lands on the corner of the slot's right block (edges 20 to 23).
    """
    model = ContactModel(load_scenario(resolve_scenario_path('slot')))
    assert len(model.world_edge_start) > len(model.robot_edge_start)
    outcome = ForwardSimulator.for_scenario(model).simulate(np.array([[0.0825, -1.40, 0.0]]),
                                                            Action(ActionType.GUARDED,
                                                                   np.array([0.0, -0.2, 0.0])))
    assert outcome.reason[0] == StopReason.SENSED_CONTACT
    assert outcome.sensed[0].any() and outcome.penetration[0] < 2e-3


def _keys(model, names):
    return np.array([surface in names for surface in model.robot_surfaces])


def _sensed_names(model, row):
    return {model.robot_surfaces[i] for i in np.nonzero(row)[0]}


def test_closed_form_three_by_three_solves_match_numpy():
    rng = np.random.default_rng(2)
    factors = rng.normal(size=(50, 4, 3, 3))
    matrix = factors @ factors.transpose(0, 1, 3, 2) + 1e-3 * np.eye(3)
    matrix[:, 3] = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]]          # singular
    rhs = rng.normal(size=(50, 4, 3))
    adjugate, safe, regular = (
        part[:, :, 0] for part in adjugates(matrix.reshape(50, 4, 9),
                                            principal_entries(3, np.array([[0, 1, 2]]))))
    solution = cramer(adjugate, safe, rhs)
    assert regular[:, :3].all() and not regular[:, 3].any()
    np.testing.assert_allclose(solution[:, :3],
                               np.linalg.solve(matrix[:, :3], rhs[:, :3, :, None])[..., 0],
                               rtol=1e-7, atol=1e-9)
    assert np.isfinite(solution[:, 3]).all()


def test_adjugates_of_principal_submatrices_equal_those_of_the_gathered_submatrices():
    """
    Check that the flat gathers of the candidate sets' Gram submatrices give the same adjugates.

    Bit for bit, as the adjugates of each gathered 3x3 submatrix (cofactors as cross products of
    its rows).
    """
    rng = np.random.default_rng(5)
    for slots in (2, 3, 5, 8):
        rows = rng.normal(size=(7, slots + 2, 3))
        gram = rows @ rows.transpose(0, 2, 1)
        # singular sets
        gram[0, :, -1] = gram[0, -1, :] = 0.0
        subsets = active_sets(slots)
        adjugate, safe, regular = adjugates(gram.reshape(7, -1),
                                            principal_entries(slots + 2, subsets))
        matrix = gram[:, subsets[:, :, None], subsets[:, None, :]]
        expected = np.stack([np.cross(matrix[..., (j + 1) % 3, :], matrix[..., (j + 2) % 3, :])
                             for j in range(3)],
                            axis=-1)
        np.testing.assert_array_equal(adjugate, expected)
        assert adjugate.flags['C_CONTIGUOUS']
        np.testing.assert_allclose(np.where(regular, safe, 0.0),
                                   np.where(regular, np.linalg.det(matrix), 0.0),
                                   rtol=1e-9, atol=1e-12)
        assert regular.any() and not regular.all()


def test_packed_contacts_of_a_subset_equal_a_fresh_packing(model, simulator):
    # Also particles jammed against the east wall on the floor: four touching pairs each.
    above = np.random.default_rng(0).normal([0.9, -1.0, 0.0], [0.01, 0.01, 0.01], (5, 3))
    on_floor = simulator.simulate(above,
                                  Action(ActionType.GUARDED, np.array([0.0, -1.0, 0.0]))).configs
    jammed = simulator.simulate(on_floor,
                                Action(ActionType.SLIDE, np.array([1.0, -0.05, 0.0]))).configs
    configs = np.concatenate([_configs_near_contact(model), jammed])
    values = model.pair_values(configs)
    everyone = np.arange(len(configs))
    packed = simulator.constraints(configs, values)
    simulator.projection.factor_of(packed[1])
    fewer_slots = 0
    rows_per_particle = np.bincount(packed[1].particle, minlength=len(configs))
    few_rows = everyone[(rows_per_particle >= 2) & (rows_per_particle < rows_per_particle.max())]
    for subset in (everyone[::2], everyone[-5:], everyone[[3]], few_rows, everyone):
        got_contacts, got = simulator._packed_subset(everyone, packed, subset)
        expected_contacts, expected = simulator.constraints(configs[subset], values[:, subset])
        for a, b in zip(got_contacts, expected_contacts):
            np.testing.assert_array_equal(a, b)
        assert (got is None) == (expected is None)
        if expected is not None:
            for name in ('jac', 'gaps', 'active', 'particle', 'slot', 'kind_b', 'vertex', 'edge',
                         'shape'):
                np.testing.assert_array_equal(getattr(got, name), getattr(expected, name),
                                              err_msg=name)
            if expected.jac.shape[1] > 1:
                # The subset's factor is gathered from the packing's, also when it has fewer slots.
                fewer_slots += expected.jac.shape[1] < packed[1].jac.shape[1]
                got_factor, expected_factor = got.factor, simulator.projection.factor_of(expected)
                assert got_factor is not None and got_factor.slots == expected_factor.slots
                for name in ('subsets', 'scaled', 'adjugate', 'safe', 'usable'):
                    assert getattr(got_factor, name).tobytes() == getattr(expected_factor,
                                                                          name).tobytes(), name
    assert fewer_slots


def test_touching_pairs_of_subsets_and_merges_equal_fresh_ones(model, simulator):
    """
    Check that the touching pairs of moved particles, replaced, equal the ones found anew.

    The simulator keeps every particle's touching pairs by replacing those of the particles that
    moved: the same pairs, in the same order, as found again at the new configurations.
    """
    configs = _configs_near_contact(model)
    moved = configs[::-1].copy()
    values, moved_values = model.pair_values(configs), model.pair_values(moved)
    index = np.arange(0, len(configs), 3)
    subset = _contacts_subset(model.touching_pairs(moved_values), len(configs), index)
    for got, expected in zip(subset, model.touching_pairs(moved_values[:, index])):
        np.testing.assert_array_equal(got, expected)
    merged_values = values.copy()
    merged_values[:, index] = moved_values[:, index]
    merged = _merged_contacts(model.touching_pairs(values), len(configs), index, subset)
    for got, expected in zip(merged, model.touching_pairs(merged_values)):
        np.testing.assert_array_equal(got, expected)
    assert merged[0].size


def test_rotation_allowance_follows_the_clearance_of_the_closest_pair(model, simulator):
    """
    Check that the allowance gathers only close pairs.

    It must equal the rule over every pair in its extent.
    """
    configs = np.concatenate([_configs_near_contact(model),
                              [[0.0, -0.55, 0.0], [0.0, -1.70, 0.05]]])
    pairs = model.pair_distances(configs)
    dist_a, along_a, dist_b, along_b = pairs
    within_a = (dist_a > -model.depth_limit) & (along_a >= 0.0) & (along_a
                                                                   <= model.world_edge_length)
    within_b = (dist_b > -model.depth_limit) & (along_b >= 0.0) & (along_b
                                                                   <= model.robot_edge_length)
    clearance = np.minimum(np.where(within_a, dist_a, np.inf).min(axis=(1, 2)),
                           np.where(within_b, dist_b, np.inf).min(axis=(1, 2)))
    radius = np.max(np.linalg.norm(model.robot_vertices, axis=1))
    expected = np.clip(np.sqrt(4.0 * np.clip(clearance, 0.0, 1.0) / radius),
                       simulator.max_rotation_step, simulator.max_free_rotation_step)
    expected = np.where(clearance <= 2.0 * model.tolerance, simulator.max_rotation_step, expected)
    allowance = simulator.rotation_allowance(model.pair_values(configs))
    np.testing.assert_array_equal(allowance, expected)
    assert ((allowance == simulator.max_rotation_step).any()
            and (allowance == simulator.max_free_rotation_step).any())
    assert ((allowance > simulator.max_rotation_step)
            & (allowance < simulator.max_free_rotation_step)).any()


def test_polygon_maximum_equals_reduceat_for_equal_and_mixed_edge_counts():
    dist = np.random.default_rng(4).normal(size=(6, 7, 20))
    for counts, stride in (([4] * 5, 4), ([3, 5, 4, 8], None)):
        ranges = _ranges(counts)
        assert _common_count(ranges) == stride
        starts = np.array([start for start, _ in ranges])
        np.testing.assert_array_equal(_polygon_maximum(dist, stride, starts),
                                      np.maximum.reduceat(dist, starts, axis=-1))


def test_penetration_is_the_deepest_vertex_inside_a_polygon(model):
    # The left pad's bottom 2 mm below the floor's top: its two bottom corners are 2 mm inside.
    configs = np.array([[0.0, -1.745, 0.0], [0.0, -1.743, 0.0], [0.0, -0.55, 0.0]])
    depth = model.penetration(*model.pair_distances(configs)[::2])
    np.testing.assert_allclose(depth, [0.002, 0.0, 0.0], atol=1e-9)
    # From the distance block, over both kinds at once: the same values.
    near = np.concatenate([configs, _configs_near_contact(model)])
    dist_a, _, dist_b, _ = model.pair_distances(near)
    np.testing.assert_array_equal(model.distance_penetration(model.pair_values(near)[0]),
                                  model.penetration(dist_a, dist_b))
    np.testing.assert_array_equal(model.distance_penetration(model.pair_values(near)[0],
                                                             np.array([0, 4, 7])),
                                  model.penetration(dist_a, dist_b)[[0, 4, 7]])


def test_replayed_simulations_of_a_planning_run_are_bitwise_the_same(tmp_path):
    """
    Check that the replay check of benchmarks/replay_simulation.py.

    The simulator is a pure function of its inputs.
    """
    script = Path(__file__).resolve().parents[2] / 'benchmarks' / 'replay_simulation.py'
    if not script.exists():
        pytest.skip('benchmarks/ is not next to this test (installed tests)')
    recorded = tmp_path / 'simulations.pkl'
    run = subprocess.run([sys.executable, str(script), 'record', str(recorded), '--seeds', '0',
                          '--iterations', '30'],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    replayed = subprocess.run([sys.executable, str(script), 'replay', str(recorded)],
                              capture_output=True, text=True, timeout=300)
    assert (replayed.returncode == 0
            and ': 0 differ' in replayed.stdout), replayed.stdout + replayed.stderr


def _one_row(model: ContactModel, normal: tuple[float, float],
             lever: tuple[float, float]) -> ContactRows:
    """One contact row at ``lever`` from the gripper origin, pushing along ``normal``."""
    nx, ny = normal
    lx, ly = lever
    return ContactRows(jac=np.array([[[nx, ny, lx * ny - ly * nx]]]), gaps=np.zeros((1, 1)),
                       active=np.ones((1, 1), dtype=bool), particle=np.zeros(1, dtype=int),
                       slot=np.zeros(1, dtype=int), kind_b=np.zeros(1, dtype=bool),
                       vertex=np.zeros(1, dtype=int), edge=np.zeros(1, dtype=int),
                       shape=np.zeros(1, dtype=int),
                       tangent=np.array([[[-ny, nx, lx * nx + ly * ny]]]))


@pytest.mark.parametrize(('mu', 'expected_x'), [(0.0, 0.1), (0.3, 0.04), (0.6, 0.0)])
def test_friction_bounds_the_slip_by_the_coulomb_law(model, mu, expected_x):
    # A floor contact at the origin: pushing 0.2 into it loads it with 0.2, so friction takes
    # up to mu * 0.2 off the 0.1 along it, and holds the contact fast beyond that.
    simulator = ForwardSimulator(model, friction=mu)
    rows = _one_row(model, (0.0, 1.0), (0.0, 0.0))
    step, normal, tangential = simulator.projection.with_friction(
        np.array([[0.1, -0.2, 0.0]]), rows, rows.gaps, np.array([mu]), None)
    np.testing.assert_allclose(step[0], [expected_x, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(normal[0], [0.2], atol=1e-9)
    np.testing.assert_allclose(np.abs(tangential[0]), [0.1 - expected_x], atol=1e-9)


def test_one_contact_with_friction_is_solved_as_converged_sweeps_solve_it(monkeypatch):
    # Random pressed and separating contacts with levers up to 0.9 m and friction up to 0.8:
    # the closed form is the fixed point of projected Gauss-Seidel run to convergence.
    rng = np.random.default_rng(0)
    count = 500
    angle = rng.uniform(0.0, 2.0 * np.pi, count)
    nx, ny = np.cos(angle), np.sin(angle)
    lx, ly = rng.uniform(-0.9, 0.9, (2, count))
    jac = np.stack([nx, ny, lx * ny - ly * nx], axis=1)
    tangent = np.stack([-ny, nx, lx * nx + ly * ny], axis=1)
    weight_inverse = np.array([1.0, 1.0, 1.0 / 0.5 ** 2])
    desired = rng.normal(0.0, 0.1, (count, 3))
    gap = rng.uniform(-0.01, 0.01, count)
    mu = rng.uniform(0.0, 0.8, count)
    step, normal, rub, solved = coulomb_one_contact(desired, jac, tangent, gap, mu,
                                                    weight_inverse)
    assert solved.all()
    start_normal = np.maximum(-(np.sum(jac * desired, axis=1) + gap)
                              / np.sum(jac * jac * weight_inverse, axis=1), 0.0)
    monkeypatch.setattr(projection, 'FRICTION_SWEEPS', 3000)
    swept_normal, swept_rub = start_normal[:, None].copy(), np.zeros((count, 1))
    swept = friction_sweeps(desired + jac * weight_inverse * start_normal[:, None],
                            jac[:, None], tangent[:, None], gap[:, None],
                            np.ones((count, 1), dtype=bool), mu, swept_normal, swept_rub,
                            weight_inverse)
    np.testing.assert_allclose(step, swept, atol=1e-6)
    np.testing.assert_allclose(normal, swept_normal[:, 0], atol=1e-6)
    np.testing.assert_allclose(rub, swept_rub[:, 0], atol=1e-6)
    assert np.all(np.abs(rub) <= mu * normal + 1e-12) and np.all(normal >= 0.0)
    assert np.all(np.sum(jac * step, axis=1) + gap >= -1e-12)
    # Some stick, some slide either way, some separate.
    sliding = np.isclose(np.abs(rub), mu * normal) & (normal > 0.0)
    assert (normal == 0.0).any() and sliding.any() and (~sliding & (normal > 0.0)).any()


def test_friction_at_an_offset_contact_turns_the_gripper(model):
    # Friction at a pad below the origin resists the slide there and so turns the gripper.
    rows = _one_row(model, (0.0, 1.0), (-0.37, -0.757))
    desired = np.array([[-0.2, -0.1, 0.0]])
    frictionless = ForwardSimulator(model).projection.with_friction(desired, rows, rows.gaps,
                                                                    np.array([0.0]), None)[0]
    rubbing = ForwardSimulator(model, friction=0.6).projection.with_friction(
        desired, rows, rows.gaps, np.array([0.6]), None)[0]
    assert abs(frictionless[0, 2]) > 1e-3
    assert abs(rubbing[0, 2] - frictionless[0, 2]) > 1e-3
    # The contact point never sinks in.
    assert np.sum(rows.jac[0, 0] * rubbing[0]) >= -1e-9


@pytest.mark.parametrize('mu', [0.1, 0.3, 0.6])
def test_a_sliding_pad_force_leans_back_by_the_friction_angle(model, mu):
    simulator = ForwardSimulator(model, friction=mu)
    landed = simulator.simulate(np.array([[0.9, -1.0, 0.0]]), DOWN)
    assert pairs(model, landed.bits[0]) == {('left_fingertip.tip', 'floor')}
    slide = simulator.simulate(landed.configs,
                               Action(ActionType.SLIDE, np.array([-0.2, -0.02, 0.0])),
                               start_sensed=landed.sensed)
    assert pairs(model, slide.bits[0]) == {('left_fingertip.tip', 'floor')}
    force = slide.forces[0, 0]
    # The floor pushes up on the pad and, against its slide to -x, along +x.
    assert force[1] > 0.0 and force[0] > 0.0
    assert force[0] / force[1] == pytest.approx(mu, abs=0.02)
    frictionless = ForwardSimulator(model).simulate(
        landed.configs, Action(ActionType.SLIDE, np.array([-0.2, -0.02, 0.0])),
        start_sensed=landed.sensed)
    assert abs(frictionless.forces[0, 0, 0]) < 0.02 * frictionless.forces[0, 0, 1]


def test_friction_spreads_evenly_over_the_particles(model):
    assert ForwardSimulator(model).particle_friction(5) is None
    simulator = ForwardSimulator(model, friction=0.3, friction_spread=0.5)
    np.testing.assert_allclose(simulator.particle_friction(4), [0.1875, 0.2625, 0.3375, 0.4125])
    np.testing.assert_allclose(simulator.particle_friction(1), [0.3])
    assert ForwardSimulator(model, friction=0.3).particle_friction(3).tolist() == [0.3] * 3
