"""Scenario loading and validation, and convex polygon checks."""

import copy
import math

import numpy as np
import pytest
from rcerrt_ros.exceptions import GeometryError, ScenarioError
from rcerrt_ros.planning.geometry import Polygon
from rcerrt_ros.planning.scenario import (load_scenario, resolve_scenario_path,
                                          scenario_from_mapping)
import yaml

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


BOW_TIE = [[0, 0], [1, 1], [1, 0], [0, 1]]


def _add_body(raw: dict, **body) -> None:
    raw['world']['bodies'].append({'name': 'extra', **body})


def _palm_polygon(raw: dict, vertices: list) -> None:
    palm = raw['gripper']['parts'][0]
    del palm['box']
    palm['polygon'] = vertices


MISSING_KEYS = [
    (lambda r: r.pop('goal'), 'goal', 'missing required key'),
    (lambda r: r.pop('gripper'), 'gripper', 'missing required key'),
    (lambda r: r['world']['bodies'][0].pop('name'), 'world.bodies[0].name',
     'missing required key'),
    (lambda r: r['gripper']['sensors'][0].pop('sides'), 'gripper.sensors[0].sides',
     'missing required key'),
    (lambda r: r['gripper']['sensors'][1].pop('attached_to'), 'gripper.sensors[1].attached_to',
     'missing required key'),
    (lambda r: r['start'].pop('mean'), 'start.mean', 'missing required key'),
    (lambda r: r['goal'].pop('max'), 'goal.max', 'missing required key'),
    (lambda r: r['world']['bodies'][4]['box'].pop('size'), 'world.bodies[4].box.size',
     'missing required key'),
    (lambda r: r['world']['bodies'][4].pop('box'), 'world.bodies[4]',
     'give exactly one of box or polygon'),
]
UNKNOWN_KEYS = [
    (lambda r: r.update(colour='red'), 'colour', 'unknown key'),
    (lambda r: r['start'].update(sigma=[0.1, 0.1, 0.1]), 'start.sigma', 'unknown key'),
    (lambda r: r['gripper']['sensors'][0]['sides'].update(top=[0, 1]),
     'gripper.sensors[0].sides.top', 'unknown key'),
]
WRONG_TYPES = [
    (lambda r: r.update(name=5), 'name', 'expected a non-empty string'),
    (lambda r: r.update(description=['a', 'list']), 'description', 'expected a string'),
    (lambda r: r.update(world=[1, 2]), 'world', 'expected a mapping'),
    (lambda r: r['gripper'].update(parts={}), 'gripper.parts', 'expected a non-empty list'),
    (lambda r: r['world']['bodies'][4]['box'].update(size=[0.3, 'tall']),
     'world.bodies[4].box.size[1]',
     'expected a number'),
    (lambda r: r['start'].update(mean='0 -0.55 0'), 'start.mean', 'expected a list of 3 numbers'),
    (lambda r: r['start'].update(mean=[0.0, -0.55]), 'start.mean', 'expected a list of 3 numbers'),
    (lambda r: r['start'].update(particles=30.0), 'start.particles', 'expected an integer'),
    (lambda r: r['goal'].update(fraction=True), 'goal.fraction', 'expected a number'),
    (lambda r: r['planner'].update(nearest=2.5), 'planner.nearest', 'expected an integer'),
    (lambda r: r['planner'].update(proprioception='yes'), 'planner.proprioception',
     'expected true or false'),
    (lambda r: r['gripper']['sensors'][0]['sides'].update(tip=[0, 0]),
     'gripper.sensors[0].sides.tip',
     'normal must not be zero'),
]
BAD_NUMBERS = [
    (lambda r: r['start'].update(std=[0.01, -1.0, 0.1]), 'start.std[1]', 'must be >= 0'),
    (lambda r: r['start'].update(std=[0.01, float('nan'), 0.1]), 'start.std[1]', 'must be finite'),
    (lambda r: r['start'].update(particles=0), 'start.particles', 'between 1 and 2000'),
    (lambda r: r['start'].update(mean=[5.0, 0.0, 0.0]), 'start.mean', 'outside the world bounds'),
    (lambda r: r['planner'].update(gamma=1.5), 'planner.gamma', 'must be <= 1.0'),
    (lambda r: r['planner'].update(time_budget=0), 'planner.time_budget', 'must be > 0'),
    (lambda r: r['planner'].update(model_friction=-0.1), 'planner.model_friction',
     'must be >= 0'),
    (lambda r: r['planner'].update(friction_spread=1.5), 'planner.friction_spread',
     'must be <= 1.0'),
    (lambda r: r['planner'].update(validation_friction=-0.3), 'planner.validation_friction',
     'must be >= 0'),
    (lambda r: r['planner'].update(validation_friction_spread=2.0),
     'planner.validation_friction_spread', 'must be <= 1.0'),
    (lambda r: r['planner'].update(max_connect_deflection=-0.01),
     'planner.max_connect_deflection', 'must be >= 0'),
    (lambda r: r['planner'].update(max_connect_deflection=float('inf')),
     'planner.max_connect_deflection', 'must be finite'),
    (lambda r: r['planner'].update(face_force_angle=0.0), 'planner.face_force_angle',
     'must be > 0'),
    (lambda r: r['planner'].update(face_force_angle=3.5), 'planner.face_force_angle',
     'must be <= 3.14159'),
    (lambda r: r['gripper'].update(max_force=-20.0), 'gripper.max_force', 'must be > 0'),
]
POLYGONS = [
    (lambda r: _add_body(r, polygon=[[0, 0], [1, 0]]), 'world.bodies[5].polygon', 'open polygon'),
    (lambda r: _add_body(r, polygon=[[0, 0], [1, 0], [1, 1], [0, 0]]), 'world.bodies[5].polygon',
     'do not close the polygon by repeating the first vertex'),
    (lambda r: _add_body(r, polygon=BOW_TIE), 'world.bodies[5].polygon', 'self-intersecting'),
    (lambda r: _add_body(r, polygon=[[0, 0], [0, 1], [1, 1], [1, 0]]), 'world.bodies[5].polygon',
     'clockwise'),
    (lambda r: _add_body(r, polygon=[[0, 0], [1, 0], [2, 0]]), 'world.bodies[5].polygon',
     'degenerate'),
    (lambda r: _add_body(r, polygon=[[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]]),
     'world.bodies[5].polygon',
     'not convex'),
    (lambda r: _add_body(r, polygon=[[0, 0], [1, 0], [1, 1]], surfaces=['a', 'b']),
     'world.bodies[5].surfaces',
     'expected a list of 3 surface names'),
    (lambda r: _palm_polygon(r, BOW_TIE), 'gripper.parts[0].polygon', 'self-intersecting'),
    (lambda r: r['world']['bodies'][4]['box'].update(size=[0.0, 0.39]),
     'world.bodies[4].box.size[0]', 'must be > 0'),
]
SENSORS = [
    (lambda r: r['gripper']['sensors'][0].update(attached_to='palm'),
     'gripper.sensors[0].attached_to',
     "'palm' is not a finger (fingers: left_finger, right_finger)"),
    (lambda r: r['gripper']['sensors'][0].update(attached_to='thumb'),
     'gripper.sensors[0].attached_to',
     "'thumb' is not a finger"),
    (lambda r: r['gripper']['sensors'][1]['box'].update(center=[0.9, 0.5]),
     'gripper.sensors[1].attached_to',
     'does not touch finger'),
    (lambda r: r['gripper']['sensors'][1].update(attached_to='left_finger'),
     'gripper.sensors[1].attached_to',
     "pad 'right_fingertip' does not touch finger 'left_finger'"),
    (lambda r: r['gripper']['parts'][1].update(role='thumb'), 'gripper.parts[1].role',
     'must be one of palm, finger'),
    (lambda r: r['gripper']['sensors'][0].update(sides={}), 'gripper.sensors[0].sides',
     'at least one sensing side'),
]
GOALS = [
    (lambda r: r['goal'].update(max=[-1.0, -2.0, 0.0]), 'goal.max[0]', 'is below goal.min[0]'),
    (lambda r: r['goal'].update(max=[0.07, -1.484, -0.1]), 'goal.max[2]', 'zero volume'),
    (lambda r: r['goal'].update(min=[2.0, -1.7, -0.1], max=[2.5, -1.5, 0.1]), 'goal.min[0]',
     'outside the world'),
]


@pytest.mark.parametrize('mutate, key, reason',
                         MISSING_KEYS + UNKNOWN_KEYS + WRONG_TYPES + BAD_NUMBERS + POLYGONS
                         + SENSORS + GOALS)
def test_bad_scenarios_name_the_key_and_reason(raw, mutate, key, reason):
    broken = copy.deepcopy(raw)
    mutate(broken)
    with pytest.raises(ScenarioError) as info:
        scenario_from_mapping(broken, 'broken.yaml')
    assert info.value.key == key
    assert reason in info.value.reason
    assert str(info.value) == f'broken.yaml: {key}: {info.value.reason}'


@pytest.mark.parametrize('value', [0.9, math.pi])
def test_the_side_rules_face_cone_is_read_from_the_planner_settings(raw, value):
    changed = copy.deepcopy(raw)
    changed['planner']['face_force_angle'] = value
    assert scenario_from_mapping(changed).planner.face_force_angle == value
    assert scenario_from_mapping(raw).planner.face_force_angle == pytest.approx(math.pi / 3)


def test_a_bad_file_fails_with_the_file_key_and_reason(tmp_path, raw):
    broken = copy.deepcopy(raw)
    broken['gripper']['sensors'][0]['attached_to'] = 'palm'
    path = tmp_path / 'broken.yaml'
    path.write_text(yaml.safe_dump(broken), encoding='utf-8')
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert (info.value.source, info.value.key) == (str(path), 'gripper.sensors[0].attached_to')
    assert str(info.value).startswith(f'{path}: gripper.sensors[0].attached_to: ')
    empty = tmp_path / 'empty.yaml'
    empty.write_text('# nothing\n', encoding='utf-8')
    with pytest.raises(ScenarioError) as info:
        load_scenario(empty)
    assert (info.value.key, info.value.reason) == ('<top level>',
                                                   'expected a mapping, got NoneType None')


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
