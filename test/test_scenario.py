"""Scenario loading and validation, and convex polygon checks."""

import copy

import numpy as np
import pytest
import yaml

from rcerrt_ros.exceptions import GeometryError, ScenarioError
from rcerrt_ros.planning.geometry import Polygon
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path, scenario_from_mapping

GRASP = resolve_scenario_path('grasp')


@pytest.fixture()
def raw() -> dict:
    with open(GRASP, encoding='utf-8') as stream:
        return yaml.safe_load(stream)


def test_default_scenario_has_the_cerrt_geometry():
    scenario = load_scenario(GRASP)
    bodies = {b.name: b for b in scenario.world.bodies}
    low, high = bodies['object'].bounds()
    np.testing.assert_allclose(low, [0.003 - 0.1715, -2.321 - 0.195])
    np.testing.assert_allclose(high, [0.003 + 0.1715, -2.321 + 0.195])
    assert 'floor' in bodies['floor'].edge_names and 'object.top' in bodies['object'].edge_names
    assert [p.name for p in scenario.gripper.parts] == ['palm', 'left_finger', 'right_finger']
    assert [s.name for s in scenario.gripper.sensors] == ['left_fingertip', 'right_fingertip']
    assert scenario.gripper.sensor('left_fingertip').attached_to == 'left_finger'
    np.testing.assert_allclose(scenario.start.mean, [0.0, -0.55, 0.0])
    np.testing.assert_allclose(scenario.start.std, [0.01, 0.01, 0.7])
    assert scenario.planner.gamma == 0.7


@pytest.mark.parametrize('name', ['grasp', 'corner', 'slot'])
def test_shipped_scenarios_load(name):
    scenario = load_scenario(resolve_scenario_path(name))
    assert scenario.name == name


@pytest.mark.parametrize('mutate, key, reason', [
    (lambda r: r.update(colour='red'), 'colour', 'unknown key'),
    (lambda r: r.pop('goal'), 'goal', 'missing required key'),
    (lambda r: r['start'].update(std=[0.01, -1.0, 0.1]), 'start.std[1]', 'must be >= 0'),
    (lambda r: r['start'].update(particles=0), 'start.particles', 'between 1 and 2000'),
    (lambda r: r['start'].update(mean=[5.0, 0.0, 0.0]), 'start.mean', 'outside the world bounds'),
    (lambda r: r['world']['bodies'][4]['box'].update(size=[0.3, 'tall']), 'world.bodies[4].box.size[1]',
     'expected a number'),
    (lambda r: r['world']['bodies'].append({'name': 'tri', 'polygon': [[0, 0], [1, 0]]}), 'world.bodies[5].polygon',
     'open polygon'),
    (lambda r: r['world']['bodies'].append({'name': 'bow', 'polygon': [[0, 0], [1, 1], [1, 0], [0, 1]]}),
     'world.bodies[5].polygon', 'self-intersecting'),
    (lambda r: r['gripper']['sensors'][0].update(attached_to='palm'), 'gripper.sensors[0].attached_to',
     'is not a finger'),
    (lambda r: r['gripper']['sensors'][1]['box'].update(center=[0.9, 0.5]), 'gripper.sensors[1].attached_to',
     'does not touch finger'),
    (lambda r: r['planner'].update(gamma=1.5), 'planner.gamma', 'must be <= 1.0'),
    (lambda r: r['planner'].update(time_budget=0), 'planner.time_budget', 'must be > 0'),
    (lambda r: r['goal'].update(max=[-1.0, -2.0, 0.0]), 'goal', 'below min'),
])
def test_bad_scenarios_name_the_key_and_reason(raw, mutate, key, reason):
    broken = copy.deepcopy(raw)
    mutate(broken)
    with pytest.raises(ScenarioError) as info:
        scenario_from_mapping(broken, 'broken.yaml')
    assert info.value.key == key
    assert reason in info.value.reason
    assert str(info.value).startswith('broken.yaml: ')


def test_unreadable_files_are_scenario_errors(tmp_path):
    with pytest.raises(ScenarioError, match='cannot read'):
        load_scenario(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('world: [unclosed', encoding='utf-8')
    with pytest.raises(ScenarioError, match='not valid YAML'):
        load_scenario(bad)


def test_polygon_validation():
    with pytest.raises(GeometryError, match='clockwise'):
        Polygon('cw', np.array([[0, 0], [0, 1], [1, 1], [1, 0]]), ('a', 'b', 'c', 'd'))
    with pytest.raises(GeometryError, match='not convex'):
        Polygon('dent', np.array([[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]]), tuple('abcde'))
    box = Polygon.box('b', (0.0, 0.0), (2.0, 1.0))
    assert box.edge_names == ('bottom', 'right', 'top', 'left')
    np.testing.assert_allclose(box.normals, [[0, -1], [1, 0], [0, 1], [-1, 0]], atol=1e-12)
    assert box.contains(np.array([[0.0, 0.0], [1.5, 0.0]])).tolist() == [True, False]
