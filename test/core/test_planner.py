"""CERRT and Reactive CERRT: splitting, merging, rejection, determinism, plans and their JSON."""

import json
import subprocess
import sys
import threading

import numpy as np
import pytest
from rcerrt_ros.exceptions import PlanFormatError, ProblemError
from rcerrt_ros.planning.forward_model import (Action, ActionType, ForwardSimulator, MotionNoise,
                                               StopReason)
from rcerrt_ros.planning.plan import Plan, planner_data, planner_data_graphml
from rcerrt_ros.planning.planner import (CerrtPlanner, make_planner, ReactiveCerrtPlanner,
                                         TreeNode)
from rcerrt_ros.planning.problem import cancelled, PlannerStatus, Problem, Termination, timed
from rcerrt_ros.planning.scenario import (BeliefSpec, GoalRegion, load_scenario,
                                          resolve_scenario_path)

GRASP = load_scenario(resolve_scenario_path('grasp'))


def with_delta(delta: float, particles: int = 30):
    return GRASP.with_start(BeliefSpec(GRASP.start.mean, np.array([0.01, 0.01, delta]), particles))


def root_of(planner):
    """Return the root of a tree of ``planner``'s start belief alone (no goal connect tried)."""
    planner.nodes = [TreeNode(0, -1, None, planner._start_state())]
    return planner.nodes[0]


def test_low_uncertainty_is_solved_by_both_planners():
    for name in ('cerrt', 'rcerrt'):
        planner = make_planner(name, Problem(with_delta(0.01), seed=0), seed=0)
        assert planner.solve(Termination(time_budget=30.0)) is PlannerStatus.EXACT_SOLUTION
        plan = planner.plan()
        plan.validate()
        assert plan.goal_nodes and GRASP.goal.contains(plan.goal_nodes[0].particles).all()


def test_split_by_signature_and_merge_into_existing():
    """
    Check that a guarded move down splits left-first from right-first landings.

    Each sibling is merged.
    """
    # Tilted beliefs over the open floor right of the object: tilted counter-clockwise they land on
    # the left pad, clockwise on the right pad.
    start = np.array([[0.8, -0.9, a] for a in (-0.15, -0.12, -0.1, 0.1, 0.12, 0.15)])
    problem = Problem(GRASP, start=start)
    planner = ReactiveCerrtPlanner(problem, seed=1)
    root = root_of(planner)
    node = planner._extend(root, Action(ActionType.GUARDED, np.array([0.0, -2.0, 0.0])))
    assert node is not None and len(node.siblings) == 2
    assert planner.statistics.splits == 1 and planner.statistics.merges >= 1
    signatures = {tuple(np.nonzero(b.state.sensed)[0]) for b in node.siblings}
    assert len(signatures) == 2
    if node.strategy == 'existing':
        primary = node.siblings[0]
        assert primary.merge_action is None
        for branch in node.siblings[1:]:
            assert np.array_equal(branch.merged.bits, primary.state.bits)
    assert len(node.state.particles) == len(start)


def test_cerrt_rejects_what_rcerrt_splits():
    start = np.array([[0.8, -0.9, a] for a in (-0.15, -0.1, 0.1, 0.15)])
    planner = CerrtPlanner(Problem(GRASP, start=start), seed=1)
    root = root_of(planner)
    assert planner._extend(root, Action(ActionType.GUARDED, np.array([0.0, -2.0, 0.0]))) is None
    assert planner.statistics.rejected_inconsistent == 1


def test_merge_into_new_state():
    start = np.array([[0.8, -0.9, a] for a in (-0.15, -0.1, 0.1, 0.15)])
    planner = ReactiveCerrtPlanner(Problem(GRASP, start=start), seed=2)
    root = root_of(planner)
    outcome = planner._simulate(root.state.particles,
                                Action(ActionType.GUARDED, np.array([0.0, -2.0, 0.0])))
    groups = planner._groups(outcome)
    siblings = [planner._state(outcome, g) for g in groups]
    merged = None
    for _ in range(20):
        merged = planner._merge_into_new(siblings)
        if merged is not None:
            break
    assert merged is not None
    state, branches, strategy = merged
    assert strategy == 'new' and len(branches) == 2
    assert all(b.merge_action is branches[0].merge_action for b in branches)
    assert all(np.array_equal(b.merged.bits, state.bits) for b in branches)


def test_indistinguishable_siblings_are_rejected():
    """Left pad on the object's top and left pad on the floor feel the same: no split allowed."""
    # At x = 0.7 the left pad lands on the object's top when tilted clockwise, on the floor when
    # tilted counter-clockwise.
    start = np.array([[0.7, -0.9, a] for a in (-0.3, -0.25, -0.2, 0.2, 0.25, 0.3)])
    planner = ReactiveCerrtPlanner(Problem(GRASP, start=start), seed=0)
    root = root_of(planner)
    assert planner._extend(root, Action(ActionType.GUARDED, np.array([0.0, -2.0, 0.0]))) is None
    assert planner.statistics.rejected_indistinguishable == 1
    # With proprioception the travelled distance tells them apart.
    settings = GRASP.with_planner(proprioception=True).planner
    planner = ReactiveCerrtPlanner(Problem(GRASP, start=start), settings, seed=0)
    root = root_of(planner)
    planner._extend(root, Action(ActionType.GUARDED, np.array([0.0, -2.0, 0.0])))
    assert planner.statistics.rejected_indistinguishable == 0


def test_same_seed_same_tree_and_plan():
    results = []
    for _ in range(2):
        planner = make_planner('rcerrt', Problem(with_delta(0.01, 20), seed=5), seed=5)
        status = planner.solve(Termination(max_iterations=200))
        plan = planner.plan().to_dict() if status else None
        if plan is not None:
            # The wall-clock figures (planning, validation, first solution) differ.
            plan['statistics'] = {key: value for key, value in plan['statistics'].items()
                                  if not key.endswith('_time')}
        results.append((status, planner_data(planner)['nodes'], plan))
    assert results[0] == results[1]
    planner = make_planner('rcerrt', Problem(with_delta(0.7, 20), seed=5), seed=5)
    planner.solve(Termination(max_iterations=40))
    other = make_planner('rcerrt', Problem(with_delta(0.7, 20), seed=5), seed=5)
    other.solve(Termination(max_iterations=40))
    assert planner_data(planner)['nodes'] == planner_data(other)['nodes']


def test_a_belief_centred_in_the_goal_is_one_connect_from_it():
    # In the goal region but within its margin of the upper y bound: the goal connect tried from
    # the root reaches it before any sample is drawn (a replan's belief after a contact at the end
    # of a plan is such a belief).
    start = np.array([0.005, -1.489, 0.0]) + np.random.default_rng(0).normal(
        0.0, [0.005, 0.002, 0.01], (30, 3))
    assert GRASP.goal.contains(start.mean(axis=0)[None, :])[0]
    for name in ('cerrt', 'rcerrt'):
        planner = make_planner(name, Problem(GRASP, start=start, seed=2), seed=2)
        assert not planner._in_goal(root_of(planner).state)
        assert planner.solve(Termination(max_iterations=1000)) is PlannerStatus.EXACT_SOLUTION
        plan = planner.plan()
        assert [node.action.type for node in plan.nodes[1:]] == [ActionType.CONNECT]
        assert planner.statistics.iterations == 0 and plan.nodes[1].is_goal


def test_a_root_outside_the_goal_region_is_left_to_the_search(monkeypatch):
    # Low uncertainty straight above the object: a connect down would reach the goal, but the
    # search (and its contacts) decides.
    planner = make_planner('rcerrt', Problem(with_delta(0.01, 20), seed=5), seed=5)

    def attempt():
        raise AssertionError('the goal connect was tried from a root outside the goal region')

    monkeypatch.setattr(planner, '_connect_root_to_goal', attempt)
    assert planner.solve(Termination(max_iterations=300)) is PlannerStatus.EXACT_SOLUTION
    assert planner.statistics.iterations >= 1


def test_reactive_plan_branches_at_delta_07_and_round_trips(tmp_path):
    # Seed 2 solves in 1132 iterations and is validated above min_success: no repair. The budget
    # counts iterations, so that a loaded machine gets the same plan. The frictionless model: the
    # plan's shape and its file do not depend on friction, which would take the search eight
    # times as long here.
    frictionless = with_delta(0.7).with_planner(model_friction=0.0)
    planner = make_planner('rcerrt', Problem(frictionless, seed=2), seed=2)
    status = planner.solve(Termination(max_iterations=2500))
    assert status is PlannerStatus.EXACT_SOLUTION, planner.statistics
    plan = planner.plan()
    assert plan.branch_points, 'expected at least one branch point at delta 0.7'
    for node in plan.branch_points:
        children = [plan.nodes[c] for c in node.children]
        assert len({c.expected_signature.keys for c in children}) == len(children)
        assert len({(c.action.type, tuple(c.action.motion)) for c in children}) == 1
    path = tmp_path / 'plan.json'
    plan.save(path)
    loaded = Plan.load(path)
    assert loaded.to_dict() == plan.to_dict()
    assert 'branch on the sensed event' in plan.summary()
    data = planner_data(planner)
    assert len(data['nodes']) == planner.statistics.tree_nodes
    assert planner_data_graphml(data).count('<node ') == len(data['nodes'])


def test_invalid_start_and_goal_are_reported():
    inside_wall = np.array([[1.5, -1.0, 0.0]])
    planner = make_planner('rcerrt', Problem(GRASP, start=inside_wall))
    assert planner.solve(Termination(max_iterations=5)) is PlannerStatus.INVALID_START
    assert 'start.particles[0]' in str(planner.error)
    outside = GoalRegion(np.array([5.0, 5.0, 0.0]), np.array([6.0, 6.0, 0.1]))
    planner = make_planner('cerrt', Problem(GRASP, goal=outside))
    assert planner.solve(Termination(max_iterations=5)) is PlannerStatus.INVALID_GOAL
    with pytest.raises(ProblemError, match='unknown planner'):
        make_planner('rrt*', Problem(GRASP))


def test_cancel_stops_promptly():
    flag = threading.Event()
    termination = timed(60.0) | cancelled(flag)
    flag.set()
    planner = make_planner('rcerrt', Problem(with_delta(0.7)))
    assert planner.solve(termination) is PlannerStatus.CANCELED


def test_a_cancel_stops_an_iteration_before_its_next_simulation():
    """
    Check that a merging iteration simulates dozens of actions.

    A cancel must not wait for all of them.
    """
    flag = threading.Event()
    termination = Termination(time_budget=60.0, cancel=flag)
    planner = make_planner('rcerrt', Problem(with_delta(0.7), seed=3), seed=3)
    simulate = planner.simulator.simulate
    calls: list[int] = []

    def counting(*args, **kwargs):
        calls.append(planner.statistics.iterations)
        if planner.statistics.splits and not flag.is_set():
            # in the middle of the first iteration that splits (and merges)
            flag.set()
            calls.append(-1)
        return simulate(*args, **kwargs)

    planner.simulator.simulate = counting
    assert planner.solve(termination) is PlannerStatus.CANCELED
    assert calls[-1] == -1  # the simulation running when the flag was set was the last one
    assert all(node.parent < node.id for node in planner.nodes[1:])


def test_bad_plan_json_is_rejected(tmp_path):
    path = tmp_path / 'bad.json'
    path.write_text(json.dumps({'format': 'rcerrt_plan', 'version': 1, 'nodes': []}))
    with pytest.raises(PlanFormatError):
        Plan.load(path)
    path.write_text('{not json')
    with pytest.raises(PlanFormatError):
        Plan.load(path)


@pytest.mark.parametrize('arguments, message', [
    (['--scenario', 'nowhere'],
     "scenario: unknown scenario 'nowhere' (known: corner, grasp, slot)"),
    (['--start', '1.5', '-1.0', '0.0'], 'collision'),
    (['--goal', '5', '5', '0', '6', '6', '0.1'], 'outside the world'),
    (['--time-budget', '0'], 'must be a positive number'),
    (['--workers', '0'], 'argument --workers: must be in [1, 16]'),
    (['--min-success', '1.5'], '--min-success: must be in [0, 1], got 1.5'),
])
def test_cli_bad_input_exits_2_with_a_clear_message(arguments, message):
    result = subprocess.run([sys.executable, '-m', 'rcerrt_ros', 'plan', *arguments],
                            capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 2
    assert message in result.stderr


def test_cli_plans_and_writes_json(tmp_path):
    out = tmp_path / 'plan.json'
    result = subprocess.run([sys.executable, '-m', 'rcerrt_ros', 'plan', '--delta', '0.01',
                             '--seed', '0', '--time-budget', '30', '--min-success', '0.5',
                             '--out', str(out)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert 'status: EXACT_SOLUTION' in result.stdout
    assert '(planner model, min_success 0.5)' in result.stdout
    assert Plan.load(out).goal_nodes


def test_cli_plans_with_racing_workers(tmp_path):
    out = tmp_path / 'plan.json'
    # The winner solves in 223 iterations; the budget counts iterations, so that a loaded machine
    # gets the same plan (the wall-clock limit only guards against a hang).
    arguments = ['--delta', '0.3', '--seed', '5', '--max-iterations', '3000', '--time-budget',
                 '600', '--workers', '2', '--out', str(out)]
    result = subprocess.run([sys.executable, '-m', 'rcerrt_ros', 'plan', *arguments],
                            capture_output=True, text=True,
                            timeout=660)
    assert result.returncode == 0, result.stderr
    assert 'status: EXACT_SOLUTION' in result.stdout
    assert Plan.load(out).goal_nodes


def test_contingent_branch_reaches_the_goal_without_merging():
    """Beyond the paper: a sibling that cannot merge may go to the goal on its own."""
    settings = GRASP.with_planner(contingent_branches=True).planner
    # A sibling in free space straight above the object: one connect reaches the goal.
    start = np.array([[0.0, -1.2, a] for a in (-0.02, 0.0, 0.02)])
    planner = ReactiveCerrtPlanner(Problem(GRASP, start=start), settings, seed=0)
    sibling = root_of(planner).state
    branch = planner._contingent_branch(sibling)
    assert branch is not None and branch.reaches_goal
    assert GRASP.goal.contains(branch.merged.particles).all()
    assert planner.statistics.contingent_branches == 1


@pytest.mark.parametrize('name', ['rcerrt', 'cerrt'])
def test_stopping_doomed_simulations_early_changes_no_result(name, monkeypatch):
    """
    Check that stopping doomed simulations early leaves the tree as it is.

    The planner stops simulating an extension once finished particles prove it will be rejected;
    the tree must be exactly the one grown with every simulation run to its end. (The stop at a
    silent contact is a rule of its own, which rejects the extension: it stays.)
    """
    def grow():
        planner = make_planner(name, Problem(with_delta(0.7, 20), seed=2), seed=2)
        planner.solve(Termination(max_iterations=60))
        return planner_data(planner)['nodes']

    early = grow()
    simulate = ForwardSimulator.simulate
    monkeypatch.setattr(ForwardSimulator, 'simulate',
                        lambda self, particles, action, noise=None, start_sensed=None,
                        stop_early=None, stop_on_silent_contact=False:
                        simulate(self, particles, action, noise, start_sensed,
                                 stop_on_silent_contact=stop_on_silent_contact))
    assert grow() == early and len(early) > 5


def test_thin_siblings_are_refilled_with_starts_that_reach_them():
    """Five particles land on one pad, one on the other; the refill gives each sibling six."""
    start = np.array([[0.8, -0.9, a] for a in (-0.12, 0.1, 0.12, 0.15, 0.13, 0.11)])
    action = Action(ActionType.GUARDED, np.array([0.0, -2.0, 0.0]))
    sizes = {}
    for refill in (0, 6):
        planner = ReactiveCerrtPlanner(Problem(GRASP, start=start),
                                       GRASP.with_planner(sibling_refill=refill).planner, seed=0)
        node = planner._extend(root_of(planner), action)
        assert node is not None and len(node.siblings) == 2
        sizes[refill] = sorted(len(branch.state.particles) for branch in node.siblings)
        for branch in node.siblings:
            # Every particle of a sibling, refilled or not, is in the sibling's contact state.
            bits = planner.model.summarize(branch.state.particles).bits
            assert np.all(bits == branch.state.bits)
    assert sizes == {0: [1, 5], 6: [6, 6]}
    assert planner.statistics.refills == 2 and planner.statistics.refill_candidates > 0
    thin = min(node.siblings, key=lambda branch: np.ptp(branch.state.particles[:, 2]))
    assert np.ptp(thin.state.particles[:, 2]) > 0.0  # no longer one point


def test_a_connect_that_contacts_turn_off_its_line_is_invalid_beyond_the_limit():
    """
    Left and up into the west wall: the fingers slide up it, 0.23 to 0.25 m taken off.

    A finger body touches the wall, where the planner stops the simulation with
    ``reject_silent_touches``: the outcome is simulated to its end here, so that the deflection
    rule is checked alone.
    """
    start = np.array([[x, -1.0, 0.0] for x in (-0.91, -0.9, -0.89)])
    into_wall = Action(ActionType.CONNECT, np.array([-0.3, 0.3, 0.0]))
    up = Action(ActionType.CONNECT, np.array([0.0, 0.3, 0.0]))
    for limit, valid in ((None, True), (0.3, True), (0.02, False)):
        settings = GRASP.planner if limit is None else GRASP.with_planner(
            max_connect_deflection=limit).planner
        planner = ReactiveCerrtPlanner(Problem(GRASP, start=start), settings, seed=0)
        outcome = planner.simulator.simulate(start, into_wall)
        assert outcome.deflection.min() > 0.2
        assert planner._valid_outcome(outcome, into_wall) is valid, limit
        assert planner.statistics.rejected_deflected_connect == (0 if valid else 1)
        # The limit is the connect's: a slide or a guarded move is meant to follow contacts.
        assert planner._valid_outcome(outcome, Action(ActionType.SLIDE, into_wall.motion))
        free = planner._simulate(start, up)
        assert planner._valid_outcome(free, up) and np.all(free.deflection < 1e-9)


def test_the_model_error_perturbs_actions_from_contact_only():
    """A connect in free space follows its command; a slide along the floor gets the error."""
    start = np.array([[0.8, -0.9, a] for a in (-0.02, 0.0, 0.02)])
    down = Action(ActionType.GUARDED, np.array([0.0, -2.0, 0.0]))
    along = Action(ActionType.SLIDE, np.array([0.3, -0.1, 0.0]))
    up = Action(ActionType.CONNECT, np.array([0.0, 0.3, 0.0]))
    ends = {}
    for error in (0.0, 0.05):
        planner = ReactiveCerrtPlanner(Problem(GRASP, start=start),
                                       GRASP.with_planner(model_error=error).planner, seed=0)
        before = planner.rng.bit_generator.state
        free = planner._simulate(start, up)
        assert planner.rng.bit_generator.state == before  # nothing drawn in free space
        np.testing.assert_allclose(free.configs, start + up.motion, atol=1e-12)
        landed = planner._extend(root_of(planner), down)
        assert landed is not None and landed.state.sensed.any()
        ends[error] = planner._simulate(landed.state.particles, along, landed.state.sensed).configs
    assert np.abs(ends[0.05] - ends[0.0]).max() > 1e-3


def test_an_extension_that_touches_silently_on_the_way_is_cut_short_and_rejected():
    """Tilted, the gripper lands on a finger body before a pad: a touch no sensor reports."""
    start = np.array([[0.0, -0.55, a] for a in (1.15, 1.2, 1.25)])
    down = Action(ActionType.GUARDED, np.array([0.0, -2.0, 0.0]))
    rejecting = GRASP.with_planner(reject_silent_touches=True)
    planner = ReactiveCerrtPlanner(Problem(GRASP, start=start), rejecting.planner, seed=0)
    outcome = planner._simulate(start, down, split=True)
    assert outcome.stopped().all() and StopReason.SILENT_CONTACT in outcome.reason
    assert planner._early_stop_reason == 'unacceptable'
    assert planner._extend(root_of(planner), down) is None
    assert planner.statistics.rejected_other == 1
    for settings in (GRASP.planner, rejecting.with_planner(allow_silent_contacts=True).planner):
        planner = ReactiveCerrtPlanner(Problem(GRASP, start=start), settings, seed=0)
        further = planner._simulate(start, down, split=True)
        assert StopReason.SILENT_CONTACT not in further.reason
        assert further.travel.max() > outcome.travel.max() + 0.1


def test_motion_noise_adds_the_model_error_in_contact_and_draws_nothing_at_zero():
    noise = MotionNoise.of(np.array([0.03, 0.0, 0.0]), 0.04)
    np.testing.assert_allclose(noise.contact, [0.05, 0.04, 0.04])
    np.testing.assert_allclose(noise.free, [0.03, 0.0, 0.0])
    rng = np.random.default_rng(1)
    assert MotionNoise.of(np.zeros(3), 0.04).draw(rng, (4, 3), in_contact=False) is None
    assert rng.bit_generator.state == np.random.default_rng(1).bit_generator.state
    drawn = noise.draw(rng, (4000, 3), in_contact=False)
    assert np.all(drawn[:, 1:] == 0.0) and abs(drawn[:, 0].std() - 0.03) < 0.002
    same = MotionNoise.coerce(np.array([0.01, 0.02, 0.03]))
    np.testing.assert_array_equal(same.free, same.contact)


def test_a_pad_that_hands_its_load_over_at_a_contact_change_is_rejected_below_the_margin():
    """
    The left tip presses on the west wall while the gripper turns until the right tip lands.

    The model keeps the left tip at 1.03 to 1.08 N, just above the 1 N threshold: the right tip
    takes the load, and in pymunk the left one lifts. A start 1.5 cm further right turns the
    gripper less: the slide runs its length on the left tip alone, with no contact change (each
    start simulated alone has the model's middle friction, 0.3).
    """
    starts = np.array([[-0.589, -0.608, -7.505], [-0.577, -0.59, -7.358]])
    slide = Action(ActionType.SLIDE, np.array([-0.657, 0.005, -0.8]))
    for margin, rejected in ((1.0, False), (1.2, True), (1.5, True)):
        settings = GRASP.with_planner(handover_margin=margin).planner
        planner = ReactiveCerrtPlanner(Problem(GRASP, start=starts), settings, seed=0)
        left_tip = np.zeros(len(planner.model.robot_surfaces), dtype=bool)
        left_tip[planner.model.robot_surfaces.index('left_fingertip.tip')] = True
        both = planner._simulate(starts[:1], slide, left_tip)
        assert both.sensed[0, planner.model.robot_surfaces.index('right_fingertip.tip')]
        assert both.sensed[0, left_tip].all()
        assert planner._hands_over(both, slide, left_tip) is rejected, margin
        assert planner._valid_outcome(both, slide, left_tip) is not rejected
        assert planner.statistics.rejected_handover == int(rejected)
        # No contact change: nothing hands over, whatever the force.
        alone = planner._simulate(starts[1:], slide, left_tip)
        assert np.array_equal(alone.sensed[0], left_tip)
        assert not planner._hands_over(alone, slide, left_tip)
        # A connect is not checked (it does not end on a contact event).
        assert not planner._hands_over(both, Action(ActionType.CONNECT, slide.motion), left_tip)
