"""
Checking planning requests in the core (no ROS).

Each kind of bad input, its code and its field.
"""

from dataclasses import replace
import math

import numpy as np
import pytest
from rcerrt_ros.exceptions import ProblemError, ScenarioError
from rcerrt_ros.planning.planner import make_planner
from rcerrt_ros.planning.problem import PlannerStatus, Problem, Termination
from rcerrt_ros.planning.request import (BeliefFields, OptionFields, PlanningRequest,
                                         RequestDefaults, resolve_request, ScenarioCatalog)

DEFAULTS = RequestDefaults(max_particles=100, max_time_budget=600.0)
CATALOG = ScenarioCatalog('grasp')
COLLIDING = [1.4, -1.0, 0.0]   # the palm overlaps the east wall


def request(**changes) -> PlanningRequest:
    """
    Return a good request, the grasp at low uncertainty, with dotted fields changed.

    For example ``{'start.std': [...]}``.
    """
    planning = PlanningRequest(
        start=BeliefFields(np.array([0.0, -0.55, 0.0]), np.array([0.01, 0.01, 0.01]),
                           particle_count=20),
        options=OptionFields(time_budget=1.0))
    for dotted, value in changes.items():
        part, name = dotted.split('.') if '.' in dotted else (None, dotted)
        target = getattr(planning, part) if part else planning
        if isinstance(value, list):
            value = np.array(value, dtype=float)
        setattr(target, name, value)
    return planning


def rejected(planning: PlanningRequest, defaults: RequestDefaults = DEFAULTS) -> ProblemError:
    with pytest.raises(ProblemError) as info:
        resolve_request(planning, defaults, CATALOG)
    return info.value


def solve_status(planning: PlanningRequest) -> tuple[PlannerStatus, ProblemError | None]:
    """Resolve and run the planner for zero iterations: the checks that need the contact model."""
    resolved = resolve_request(planning, DEFAULTS, CATALOG)
    planner = make_planner(resolved.planner,
                           Problem(resolved.scenario, start=resolved.start, seed=resolved.seed),
                           seed=resolved.seed)
    status = planner.solve(Termination(max_iterations=0))
    return status, planner.error


def test_a_good_request_resolves_with_the_defaults_filled_in():
    resolved = resolve_request(request(), DEFAULTS, CATALOG)
    assert (resolved.planner, resolved.seed, resolved.time_budget) == ('rcerrt', 0, 1.0)
    assert resolve_request(request(), replace(DEFAULTS, seed=5), CATALOG).seed == 5
    assert resolved.start is None and resolved.scenario.start.particles == 20
    np.testing.assert_allclose(resolved.scenario.start.std, [0.01, 0.01, 0.01])
    unset = resolve_request(PlanningRequest(), DEFAULTS, CATALOG)
    assert unset.scenario.start == CATALOG.get('grasp').start and unset.time_budget == 60.0


@pytest.mark.parametrize('field, changes', [
    ('start.mean.x', {'start.mean': [math.nan, -0.55, 0.0]}),
    ('start.std.theta', {'start.std': [0.01, 0.01, math.inf]}),
    ('start.covariance[4]', {'start.covariance': [0.0] * 4 + [-math.inf] + [0.0] * 4}),
    ('start.particles[1].y', {'start.particles': [[0.0, -0.55, 0.0], [0.0, math.nan, 0.0]]}),
    ('goal.min.theta', {'goal.lower': [-0.06, -1.7, math.nan], 'goal.upper': [0.07, -1.5, 0.1]}),
    ('goal.max.x', {'goal.lower': [-0.06, -1.7, -0.1], 'goal.upper': [math.inf, -1.5, 0.1]}),
    ('goal.fraction', {'goal.fraction': math.nan}),
    ('options.time_budget', {'options.time_budget': math.inf}),
    ('options.gamma', {'options.gamma': -math.nan}),
    # Even where the value would be ignored: the std next to explicit particles.
    ('start.std.x', {'start.std': [math.nan, 0.0, 0.0], 'start.particles': [[0.0, -0.55, 0.0]]}),
])
def test_non_finite_numbers_anywhere_are_invalid_requests(field, changes):
    error = rejected(request(**changes))
    assert (error.code, error.field) == ('INVALID_REQUEST', field)
    assert 'finite' in error.reason and str(error).startswith(f'{field}: ')


@pytest.mark.parametrize('std, field, value', [
    ([0.01, -0.01, 0.01], 'start.std.y', '-0.01'),
    ([0.01, 0.01, 0.0], 'start.std.theta', '0.0'),
    ([0.0, 0.0, 0.0], 'start.std.x', '0.0'),
])
def test_negative_or_zero_std_is_an_invalid_request(std, field, value):
    error = rejected(request(**{'start.std': std}))
    assert (error.code, error.field) == ('INVALID_REQUEST', field)
    assert f'must be > 0, got {value}' in error.reason


def test_a_negative_std_is_named_before_the_missing_particle_count():
    # ros2 service call ... "{start: {std: {theta: -0.5}}}": mean and the other stds zero, no
    # count.
    only_theta = PlanningRequest(start=BeliefFields(std=np.array([0.0, 0.0, -0.5])))
    error = rejected(only_theta)
    assert (error.code, error.field) == ('INVALID_REQUEST',
                                         'start.std.theta') and 'got -0.5' in error.reason
    only_theta.start.std = np.array([0.0, 0.0, 0.5])
    assert rejected(only_theta).field == 'start.std.x'
    only_theta.start.std = np.array([0.01, 0.01, 0.5])
    assert rejected(only_theta).field == 'start.particle_count'


def test_fields_are_checked_in_the_order_of_the_message():
    both = request(**{'start.std': [0.01, 0.01, -0.5], 'options.planner': 'rrt',
                      'options.gamma': 2.0})
    assert rejected(both).field == 'start.std.theta'
    both.start.std = np.array([0.01, 0.01, 0.01])
    both.goal.lower, both.goal.upper = np.array([0.1, -1.7, -0.1]), np.array([-0.1, -1.5, 0.1])
    assert rejected(both).field == 'goal.max.x'
    both.goal.lower, both.goal.upper = np.zeros(3), np.zeros(3)
    assert rejected(both).field == 'options.planner'


def test_a_covariance_must_be_symmetric_positive_definite():
    asymmetric = np.diag([1e-4, 1e-4, 1e-2]).ravel()
    asymmetric[1] = 1e-5
    assert rejected(request(**{'start.covariance': list(asymmetric)})).field == 'start.covariance'
    singular = np.diag([1e-4, 1e-4, 0.0]).ravel().tolist()
    error = rejected(request(**{'start.covariance': singular}))
    assert (error.field, error.code) == ('start.covariance',
                                         'INVALID_REQUEST') and 'positive definite' in error.reason
    rotated = np.array([[1e-4, 5e-5, 0.0], [5e-5, 1e-4, 0.0], [0.0, 0.0, 1e-2]])
    resolved = resolve_request(request(**{'start.covariance': rotated.ravel().tolist()}), DEFAULTS,
                               CATALOG)
    spec = resolved.scenario.start
    np.testing.assert_allclose(spec.axes @ np.diag(spec.std ** 2) @ spec.axes.T, rotated,
                               atol=1e-15)
    particles = Problem(resolved.scenario, seed=3).start
    assert np.corrcoef(particles[:, 0], particles[:, 1])[0, 1] > 0.2  # the correlation is sampled


@pytest.mark.parametrize('changes, field, reason', [
    ({'start.particle_count': 0}, 'start.particle_count', 'must be at least 1'),
    ({'start.particle_count': 101}, 'start.particle_count', 'at most 100'),
    ({'options.particle_count': 10 ** 9}, 'options.particle_count', 'at most 100'),
    ({'start.particles': [[0.0, -0.55, 0.0]] * 101}, 'start.particles', 'at most 100'),
])
def test_zero_or_too_many_particles_are_invalid_requests(changes, field, reason):
    error = rejected(request(**changes))
    assert (error.code, error.field) == ('INVALID_REQUEST', field) and reason in error.reason


def test_the_particle_maximum_is_the_nodes_parameter():
    resolved = resolve_request(request(**{'start.particle_count': 100}), DEFAULTS, CATALOG)
    assert resolved.scenario.start.particles == 100
    with pytest.raises(ProblemError, match='max_particles'):
        RequestDefaults(max_particles=10, particle_count=11).check()


@pytest.mark.parametrize('changes, field', [
    ({'start.mean': [3.0, -0.55, 0.0]}, 'start.mean.x'),
    ({'start.mean': [0.0, -2.6, 0.0]}, 'start.mean.y'),
])
def test_a_start_outside_the_world_is_an_invalid_start(changes, field):
    error = rejected(request(**changes))
    assert (error.code, error.field) == ('INVALID_START',
                                         field) and 'outside the world' in error.reason


@pytest.mark.parametrize('changes, field, reason', [
    ({'start.mean': COLLIDING}, 'start', 'collision'),
    ({'start.particles': [[0.0, -0.55, 0.0], COLLIDING]}, 'start.particles[1]', 'in collision'),
    ({'start.particles': [[0.0, -0.55, 0.0], [2.0, -0.55, 0.0]]}, 'start.particles[1]',
     'outside the world'),
])
def test_a_start_in_collision_or_outside_fails_when_planning_starts(changes, field, reason):
    status, error = solve_status(request(**changes))
    assert status is PlannerStatus.INVALID_START
    assert (error.code, error.field) == ('INVALID_START', field) and reason in error.reason


@pytest.mark.parametrize('lower, upper, field, reason', [
    ([0.07, -1.7, -0.1], [-0.06, -1.5, 0.1], 'goal.max.x', 'the region is empty'),
    ([-0.06, -1.7, 0.1], [0.07, -1.5, 0.1], 'goal.max.theta', 'zero volume'),
    ([-0.06, -1.5, -0.1], [0.07, -1.5, 0.1], 'goal.max.y', 'zero volume'),
    ([2.0, -1.7, -0.1], [2.5, -1.5, 0.1], 'goal.min.x', 'outside the world'),
    ([-0.06, -4.0, -0.1], [0.07, -3.0, 0.1], 'goal.max.y', 'outside the world'),
])
def test_an_empty_or_unreachable_goal_is_an_invalid_goal(lower, upper, field, reason):
    error = rejected(request(**{'goal.lower': lower, 'goal.upper': upper}))
    assert (error.code, error.field) == ('INVALID_GOAL', field) and reason in error.reason


def test_a_goal_entirely_in_collision_fails_when_planning_starts():
    inside_the_object = {'goal.lower': [-0.05, -2.35, -0.1], 'goal.upper': [0.05, -2.30, 0.1]}
    status, error = solve_status(request(**inside_the_object))
    assert status is PlannerStatus.INVALID_GOAL
    assert (error.code, error.field) == ('INVALID_GOAL', 'goal') and 'in collision' in error.reason


def test_a_goal_fraction_outside_0_1_is_an_invalid_request():
    error = rejected(request(**{'goal.lower': [-0.06, -1.7, -0.1], 'goal.upper': [0.07, -1.5, 0.1],
                                'goal.fraction': 1.5}))
    assert (error.code, error.field) == ('INVALID_REQUEST', 'goal.fraction')


def test_an_unknown_planner_or_scenario_is_named():
    error = rejected(request(**{'options.planner': 'rrt'}))
    assert (error.code, error.field) == ('UNKNOWN_PLANNER',
                                         'options.planner') and 'rcerrt' in error.reason
    for name in ('no_such_scenario', 'planner', '../config/grasp.yaml', '/etc/hostname'):
        error = rejected(request(scenario=name))
        assert (error.code, error.field) == ('UNKNOWN_SCENARIO', 'scenario'), name
        assert 'known: corner, grasp, slot' in error.reason
    assert resolve_request(request(scenario='corner'), DEFAULTS, CATALOG).scenario.name == 'corner'


def test_a_catalog_with_a_path_default_accepts_that_default(tmp_path):
    from rcerrt_ros.planning.scenario import resolve_scenario_path
    path = tmp_path / 'mine.yaml'
    path.write_text(resolve_scenario_path('grasp').read_text().replace('name: grasp',
                                                                       'name: mine'))
    catalog = ScenarioCatalog(str(path))
    assert catalog.get(
        '').name == catalog.get('mine').name == catalog.get(str(path)).name == 'mine'
    assert 'mine' in catalog.names()
    with pytest.raises(ScenarioError):
        ScenarioCatalog(str(tmp_path / 'missing.yaml'))


@pytest.mark.parametrize('budget, accepted',
                         [(-1.0, False), (-1e-9, False), (600.0001, False), (1e300, False),
                          (0.0, True), (1e-6, True), (600.0, True)])
def test_a_negative_or_huge_time_budget_is_an_invalid_request(budget, accepted):
    planning = request(**{'options.time_budget': budget})
    if accepted:
        assert resolve_request(planning, DEFAULTS,
                               CATALOG).time_budget == (budget or DEFAULTS.time_budget)
        return
    error = rejected(planning)
    assert (error.code, error.field) == ('INVALID_REQUEST',
                                         'options.time_budget') and '600.0' in error.reason


def test_an_iteration_budget_resolves_and_zero_means_no_limit():
    assert resolve_request(request(), DEFAULTS, CATALOG).max_iterations is None
    planning = request(**{'options.max_iterations': 3000})
    assert resolve_request(planning, DEFAULTS, CATALOG).max_iterations == 3000
    error = rejected(request(**{'options.max_iterations': -1}))
    assert (error.code, error.field) == ('INVALID_REQUEST', 'options.max_iterations')


@pytest.mark.parametrize('changes, field', [({'options.seed': -1}, 'options.seed'),
                                            ({'options.gamma': 1.5}, 'options.gamma')])
def test_a_negative_seed_or_gamma_above_one_is_an_invalid_request(changes, field):
    assert rejected(request(**changes)).field == field


@pytest.mark.parametrize('defaults, parameter', [
    (RequestDefaults(planner='rrt'), 'planner'), (RequestDefaults(time_budget=0.0), 'time_budget'),
    (RequestDefaults(time_budget=700.0), 'time_budget'), (RequestDefaults(seed=-1), 'seed'),
    (RequestDefaults(max_particles=0), 'max_particles'),
    (RequestDefaults(max_time_budget=math.nan), 'max_time_budget'),
])
def test_bad_node_defaults_name_the_parameter(defaults, parameter):
    with pytest.raises(ProblemError) as info:
        defaults.check()
    assert info.value.field == parameter


def test_an_unknown_scenario_has_one_message_in_requests_and_at_start_up():
    from rcerrt_ros.exceptions import UnknownScenarioError
    from rcerrt_ros.planning.scenario import resolve_scenario_path

    in_request = rejected(request(scenario='nope'))
    with pytest.raises(UnknownScenarioError) as at_start_up:
        resolve_scenario_path('nope')
    assert in_request.code == 'UNKNOWN_SCENARIO'
    assert (str(in_request) == str(at_start_up.value)
            == "scenario: unknown scenario 'nope' (known: corner, grasp, slot)")
    assert isinstance(at_start_up.value, ScenarioError)
