"""
Tests of the pictures: ``python -m rcerrt_ros render`` and :mod:`rcerrt_ros.rendering`.

A small hand-made plan (one branch point with two siblings, one of them merging back) and a
hand-made execution trace keep these fast; every picture is checked for its exact pixel size.
The execution pictures are imported inside their tests (fixture ``trace_view``), so that the plan
tests do not depend on the execution package.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path
from types import ModuleType
from typing import Any

from matplotlib.image import imread
import numpy as np
from PIL import Image
import pytest
from rcerrt_ros.cli import main
from rcerrt_ros.exceptions import PlanFormatError
from rcerrt_ros.planning.forward_model import Action, ActionType
from rcerrt_ros.planning.plan import Plan, PlanNode, SensedContact, Signature
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path, Scenario
from rcerrt_ros.rendering import plan_figure, render_plan, RenderError, SearchTree
from rcerrt_ros.rendering.canvas import signature_label

LEFT_TIP = Signature((SensedContact('left_fingertip', 'tip', (0.0, 1.0)),))
BOTH_TIPS = Signature((SensedContact('left_fingertip', 'tip', (0.0, 1.0)),
                       SensedContact('right_fingertip', 'tip', (0.0, 1.0))))


@pytest.fixture(scope='module')
def scenario() -> Scenario:
    """Return the shipped grasp scenario."""
    return load_scenario(resolve_scenario_path('grasp'))


def _particles(x: float, y: float, theta_std: float, count: int = 6) -> np.ndarray:
    rng = np.random.default_rng(int(1000 * abs(x + y)))
    return np.column_stack([np.full(count, x), np.full(count, y),
                            rng.normal(0.0, theta_std, count)])


def _action(kind: ActionType, dx: float, dy: float) -> Action:
    return Action(kind, np.array([dx, dy, 0.0]))


@pytest.fixture(scope='module')
def branching_plan() -> Plan:
    """
    Root -> 1 (connect) -> branch on a guarded move.

    2 (left tip), 3 (both tips, merges into 2).
    """
    nodes = [
        PlanNode(0, -1, None, _particles(0.0, -0.55, 0.3), (), Signature(), children=[1]),
        PlanNode(1, 0, _action(ActionType.CONNECT, 0.6, -0.3), _particles(0.6, -0.85, 0.3), (),
                 Signature(),
                 children=[2, 3], is_branch_point=True),
        PlanNode(2, 1, _action(ActionType.GUARDED, 0.6, 0.2), _particles(0.9, -0.8, 0.1), (),
                 LEFT_TIP,
                 children=[5], is_sibling=True),
        PlanNode(3, 1, _action(ActionType.GUARDED, 0.6, 0.2), _particles(0.85, -0.7, 0.1), (),
                 BOTH_TIPS,
                 children=[4], is_sibling=True),
        PlanNode(4, 3, _action(ActionType.SLIDE, 0.05, -0.1), _particles(0.9, -0.8, 0.05), (),
                 LEFT_TIP, join=2),
        PlanNode(5, 2, _action(ActionType.CONNECT, -0.9, -0.8), _particles(0.0, -1.6, 0.02), (),
                 Signature(),
                 is_goal=True),
    ]
    plan = Plan('rcerrt', 'grasp', nodes)
    plan.validate()
    return plan


@pytest.fixture()
def plan_file(tmp_path: Path, branching_plan: Plan) -> Path:
    """Return the branching plan saved as JSON."""
    path = tmp_path / 'plan.json'
    branching_plan.save(path)
    return path


def _trace_document() -> dict:
    times = np.linspace(0.0, 4.0, 41)
    xs = np.interp(times, [0.0, 2.0, 4.0], [0.0, 0.6, 0.0])
    ys = np.interp(times, [0.0, 2.0, 4.0], [-0.55, -0.85, -1.6])
    poses = [[float(t), float(x), float(y), 0.0] for t, x, y in zip(times, xs, ys)]
    return {
        'format': 'rcerrt_execution_trace', 'version': 1, 'scenario': 'grasp', 'planner': 'rcerrt',
        'seed': 3, 'true_start': [0.0, -0.55, 0.0],
        'goal': {'min': [-0.06, -1.743, -0.1], 'max': [0.07, -1.484, 0.1]},
        'sample_rate': 10.0, 'poses': poses,
        'twists': [[0.0, 0.3, -0.15, 0.0], [4.0, 0.0, 0.0, 0.0]],
        'applied_twists': [[0.0, 0.3, -0.15, 0.0], [4.0, 0.0, 0.0, 0.0]],
        'contact_events': [
            {'t': 2.0, 'sensor': 'left_fingertip', 'side': 'tip', 'normal': [0.0, 1.0],
             'force': 5.0,
             'in_contact': True, 'pose': [0.6, -0.85, 0.0]},
            {'t': 2.5, 'sensor': 'left_fingertip', 'side': 'tip', 'normal': [0.0, 1.0],
             'force': 0.0,
             'in_contact': False, 'pose': [0.45, -1.04, 0.0]},
        ],
        'actions': [
            {'t': 0.0, 'node': 0, 'targets': [1], 'type': 'connect', 'motion': [0.6, -0.3, 0.0],
             'pose': [0.0, -0.55, 0.0]},
            {'t': 2.0, 'node': 1, 'targets': [2, 3], 'type': 'guarded', 'motion': [0.6, 0.2, 0.0],
             'pose': [0.6, -0.85, 0.0]},
            {'t': 3.0, 'node': 2, 'targets': [5], 'type': 'slide', 'motion': [-0.9, -0.8, 0.0],
             'pose': [0.3, -1.2, 0.0]},
        ],
        'branch_decisions': [
            {'t': 2.0, 'node': 1, 'child': 2, 'keys': ['left_fingertip.tip'],
             'text': 'node 1 -> 2 on left_fingertip.tip (0.00, 1.00)', 'pose': [0.6, -0.85, 0.0]},
        ],
        'executor_log': [],
        'outcome': {'success': True, 'in_goal': True, 'state': 'SUCCEEDED', 'error_code': 0,
                    'error_name': 'NONE', 'error_msg': '', 'final_pose': poses[-1][1:],
                    'pose_error': [-0.005, -0.0135, 0.0], 'visited_nodes': [0, 1, 2, 5],
                    'branches_taken': ['node 1 -> 2 on left_fingertip.tip'],
                    'sim_time': 4.0, 'wall_time': 0.1},
    }


@pytest.fixture(scope='module')
def trace_view() -> ModuleType:
    """:mod:`rcerrt_ros.rendering.trace_view`."""
    return importlib.import_module('rcerrt_ros.rendering.trace_view')


def _trace(document: dict) -> Any:
    return importlib.import_module('rcerrt_ros.execution.trace').ExecutionTrace.from_dict(document)


@pytest.fixture()
def trace_file(tmp_path: Path) -> Path:
    """Return a hand-made execution trace saved as JSON."""
    path = tmp_path / 'run.json'
    path.write_text(json.dumps(_trace_document()), encoding='utf-8')
    return path


def _png_size(path: Path) -> tuple[int, int]:
    assert path.is_file() and path.stat().st_size > 0
    height, width = imread(path).shape[:2]
    return width, height


# ------------------------------------------------------------------------------------------- plans
@pytest.mark.parametrize('size', [(1200, 1000), (333, 257), (640, 900)])
def test_render_plan_honours_the_pixel_size(tmp_path: Path, branching_plan: Plan,
                                            scenario: Scenario,
                                            size: tuple[int, int]) -> None:
    written = render_plan(branching_plan, scenario, tmp_path / 'plan.png', size=size)
    assert written == tmp_path / 'plan.png'
    assert _png_size(written) == size


def test_compact_png_keeps_the_size_and_is_a_palette_image(tmp_path: Path, branching_plan: Plan,
                                                           scenario: Scenario) -> None:
    written = render_plan(branching_plan, scenario, tmp_path / 'plan.png', size=(500, 400),
                          compact=True)
    with Image.open(written) as image:
        assert image.size == (500, 400)
        assert image.mode == 'P'


def test_every_sibling_gets_its_event_label_in_its_own_colour(branching_plan: Plan,
                                                              scenario: Scenario) -> None:
    figure, drawing = plan_figure(branching_plan, scenario, size=(600, 500))
    labels = drawing.branch_labels
    assert [(label.branch_point, label.sibling) for label in labels] == [(1, 2), (1, 3)]
    assert [label.text for label in labels] == ['left_fingertip.tip',
                                                'left_fingertip.tip + right_fingertip.tip']
    assert len({label.colour for label in labels}) == 2
    drawn_texts = [text.get_text() for text in figure.axes[0].texts]
    for label in labels:
        assert drawn_texts.count(label.text) == 1
    assert drawing.node_colours[4] == drawing.node_colours[3]
    assert drawing.node_colours[5] == drawing.node_colours[2]
    assert drawing.outlines == sum(min(len(n.particles), 8) for n in branching_plan.nodes)


def test_a_plan_without_branches_draws_no_event_labels(scenario: Scenario) -> None:
    nodes = [PlanNode(0, -1, None, _particles(0.0, -0.55, 0.01), (), Signature(), children=[1]),
             PlanNode(1, 0, _action(ActionType.CONNECT, 0.0, -1.05), _particles(0.0, -1.6, 0.01),
                      (), Signature(),
                      is_goal=True)]
    _, drawing = plan_figure(Plan('rcerrt', 'grasp', nodes), scenario, size=(300, 250))
    assert drawing.branch_labels == []


def test_signature_labels() -> None:
    assert signature_label([]) == 'no contact'
    assert signature_label(['right_fingertip.tip',
                            'left_fingertip.tip']) == 'left_fingertip.tip + right_fingertip.tip'
    assert signature_label(['left_fingertip.tip'],
                           travel_bin=3) == 'left_fingertip.tip (travel bin 3)'


def test_search_tree_is_read_and_drawn(branching_plan: Plan, scenario: Scenario) -> None:
    tree = SearchTree.from_dict({'nodes': [
        {'id': 0, 'parent': -1, 'mean': [0.0, -0.55, 0.0], 'action': None},
        {'id': 1, 'parent': 0, 'mean': [-0.5, -1.0, 0.2],
         'action': {'type': 'connect', 'motion': [0, 0, 0]}},
        {'id': 2, 'parent': 1, 'mean': [-0.6, -1.5, 0.2],
         'action': {'type': 'guarded', 'motion': [0, 0, 0]}},
    ]})
    _, drawing = plan_figure(branching_plan, scenario, size=(400, 300), tree=tree)
    assert drawing.tree_edges == 2
    with pytest.raises(PlanFormatError, match='not a search tree'):
        SearchTree.from_dict([1, 2, 3])


def test_bad_size_is_a_render_error(tmp_path: Path, branching_plan: Plan,
                                    scenario: Scenario) -> None:
    with pytest.raises(RenderError, match='width'):
        render_plan(branching_plan, scenario, tmp_path / 'plan.png', size=(10, 500))


# ------------------------------------------------------------------------------------------ traces
def test_render_trace_writes_png_and_gif_of_the_size(tmp_path: Path, scenario: Scenario,
                                                     trace_view: ModuleType) -> None:
    trace = _trace(_trace_document())
    written = trace_view.render_trace(trace, scenario, tmp_path / 'run.png', (360, 300),
                                      gif_path=tmp_path / 'run.gif', gif_frames=5)
    assert _png_size(written) == (360, 300)
    with Image.open(tmp_path / 'run.gif') as gif:
        assert gif.size == (360, 300)
        assert gif.n_frames == 5


def test_trace_drawing_marks_events_and_decisions(scenario: Scenario,
                                                  trace_view: ModuleType) -> None:
    _, drawing = trace_view.trace_figure(_trace(_trace_document()), scenario, size=(400, 300))
    assert (drawing.events_made, drawing.events_lost) == (1, 1)
    assert drawing.decisions == ['node 1 \u2192 2: left_fingertip.tip']
    assert drawing.outlines >= 2


def test_trace_without_poses_is_a_format_error(scenario: Scenario, trace_view: ModuleType) -> None:
    document = _trace_document()
    document['poses'] = []
    with pytest.raises(PlanFormatError, match='no poses'):
        trace_view.trace_figure(_trace(document), scenario, size=(300, 200))


def test_event_point_lies_on_the_sensing_face(scenario: Scenario, trace_view: ModuleType) -> None:
    event_point = trace_view.event_point
    pad = scenario.gripper.sensor('left_fingertip').polygon.vertices
    point, normal = event_point(scenario,
                                {'sensor': 'left_fingertip', 'normal': [0.0, 1.0],
                                 'pose': [1.0, 2.0, 0.0]})
    assert point == pytest.approx([1.0 + pad[:, 0].mean(), 2.0 + pad[:, 1].min()])
    assert normal == pytest.approx([0.0, 1.0])
    turned, turned_normal = event_point(scenario,
                                        {'sensor': 'left_fingertip', 'normal': [0.0, 1.0],
                                         'pose': [0.0, 0.0, np.pi / 2]})
    assert turned == pytest.approx([-pad[:, 1].min(), pad[:, 0].mean()])
    assert turned_normal == pytest.approx([-1.0, 0.0])
    assert event_point(scenario, {'sensor': 'no_such_pad', 'pose': [0, 0, 0]}) is None


def test_outline_indices_include_both_ends(trace_view: ModuleType) -> None:
    outline_indices = trace_view.outline_indices
    poses = np.column_stack([np.arange(100.0), np.linspace(0, 1, 100), np.zeros(100),
                             np.zeros(100)])
    assert outline_indices(poses, every=30).tolist() == [0, 30, 60, 90, 99]
    spread = outline_indices(poses, count=5)
    assert spread[0] == 0 and spread[-1] == 99 and len(spread) == 5


# ------------------------------------------------------------------------------------ command line
def test_cli_renders_a_plan(tmp_path: Path, plan_file: Path,
                            capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / 'pictures' / 'plan.png'
    code = main(['render', str(plan_file), '--out', str(out), '--width', '420', '--height', '360',
                 '--ids'])
    assert code == 0
    assert _png_size(out) == (420, 360)
    assert f'plan picture written to {out}' in capsys.readouterr().out


def test_cli_renders_a_plan_with_its_search_tree(tmp_path: Path, plan_file: Path) -> None:
    tree = tmp_path / 'tree.json'
    tree.write_text(json.dumps({'planner': 'rcerrt', 'scenario': 'grasp', 'statistics': {},
                                'nodes': [
                                    {'id': 0, 'parent': -1, 'mean': [0.0, -0.55, 0.0],
                                     'action': None},
                                    {'id': 1, 'parent': 0, 'mean': [-0.5, -1.0, 0.2],
                                     'action': {'type': 'connect', 'motion': [0, 0, 0]}}]}))
    out = tmp_path / 'plan.png'
    assert main(['render', str(plan_file), '--tree', str(tree), '--out', str(out), '--width',
                 '300',
                 '--height', '300', '--scenario', 'grasp']) == 0
    assert _png_size(out) == (300, 300)


def test_cli_renders_a_trace_with_gif(tmp_path: Path, trace_file: Path, trace_view: ModuleType,
                                      capsys: pytest.CaptureFixture) -> None:
    out, gif = tmp_path / 'run.png', tmp_path / 'run.gif'
    code = main(['render', '--trace', str(trace_file), '--out', str(out), '--gif', str(gif),
                 '--width', '320',
                 '--height', '240', '--gif-frames', '4'])
    assert code == 0
    assert _png_size(out) == (320, 240)
    assert gif.stat().st_size > 0
    assert 'execution picture written to' in capsys.readouterr().out


@pytest.mark.parametrize('arguments, message', [
    (['{missing}', '--out', '{out}'], 'cannot read plan'),
    (['{not_plan}', '--out', '{out}'], 'not an rcerrt_plan document'),
    (['--trace', '{plan}', '--out', '{out}'], 'not an rcerrt_execution_trace document'),
    (['--trace', '{missing}', '--out', '{out}'], 'cannot read execution trace'),
    (['{plan}', '--trace', '{plan}', '--out', '{out}'], 'exactly one'),
    (['--out', '{out}'], 'exactly one'),
    (['{plan}', '--gif', '{out}.gif', '--out', '{out}'], '--gif needs --trace'),
    (['{plan}', '--out', '{out}', '--width', '20'], 'width must be an integer'),
    (['{plan}', '--out', '{out}', '--scenario', 'no_such_scenario'],
     "unknown scenario 'no_such_scenario' (known: "),
    (['{plan}', '--out', '{out}', '--tree', '{not_plan}'], 'not a search tree'),
])
def test_cli_bad_input_exits_2_with_a_clear_error(tmp_path: Path, plan_file: Path,
                                                  arguments: list[str], message: str,
                                                  capsys: pytest.CaptureFixture) -> None:
    not_plan = tmp_path / 'list.json'
    not_plan.write_text('[1, 2, 3]', encoding='utf-8')
    names = {'missing': tmp_path / 'missing.json', 'not_plan': not_plan, 'plan': plan_file,
             'out': tmp_path / 'x.png'}
    code = main(['render', *(argument.format(**names) for argument in arguments)])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'x.png').exists()
