"""
The racing planner (rcerrt_ros.planning.parallel).

Deterministic winner, cancel, errors, tree export.
"""

from __future__ import annotations

from dataclasses import replace
import json
import multiprocessing
import threading
import time

import numpy as np
import pytest
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.planning.parallel import make_parallel_planner, ParallelPlanner, worker_seed
from rcerrt_ros.planning.plan import planner_data
from rcerrt_ros.planning.planner import make_planner, ReactiveCerrtPlanner
from rcerrt_ros.planning.problem import cancelled, PlannerStatus, Problem, Termination, timed
from rcerrt_ros.planning.scenario import BeliefSpec, load_scenario, resolve_scenario_path

#: The grasp with a frictionless model: racing instances and their seeds do not depend on friction,
#: which would take these searches about twice as long.
GRASP = load_scenario(resolve_scenario_path('grasp')).with_planner(model_friction=0.0)


def plan_content(plan) -> dict:
    """Return a plan's JSON without its statistics (they hold the planning time)."""
    data = json.loads(plan.to_json())
    data.pop('statistics', None)
    return data


def with_delta(delta: float):
    return GRASP.with_start(BeliefSpec(GRASP.start.mean, np.array([0.01, 0.01, delta]),
                                       GRASP.start.particles))


def test_one_worker_is_the_plain_planner_and_worker_zero_keeps_the_seed():
    planner = make_parallel_planner('rcerrt', Problem(GRASP, seed=4), seed=4, workers=1)
    assert isinstance(planner, ReactiveCerrtPlanner) and planner.seed == 4
    assert worker_seed(4, 0) == 4
    assert len({worker_seed(4, i) for i in range(4)}) == 4
    with pytest.raises(ProblemError, match='workers'):
        make_parallel_planner('rcerrt', Problem(GRASP), workers=0)
    with pytest.raises(ProblemError, match='unknown planner'):
        ParallelPlanner('rrt*', Problem(GRASP))


@pytest.mark.parametrize('delta, seed', [(0.01, 1), (0.3, 10)])
def test_the_winner_is_the_instance_solving_in_the_fewest_iterations(delta, seed):
    scenario = with_delta(delta)
    racing = ParallelPlanner('rcerrt', Problem(scenario, seed=seed), seed=seed, workers=2)
    assert racing.solve(Termination(time_budget=120.0)) is PlannerStatus.EXACT_SOLUTION
    # Each instance alone, in this process, with its seed and without repairs as in the race: the
    # one with fewer iterations must win (the lower index on a tie), with the same plan.
    alone = []
    for instance_seed in racing.seeds:
        planner = make_planner('rcerrt', Problem(scenario, seed=seed),
                               replace(scenario.planner, max_repairs=0),
                               seed=instance_seed)
        assert planner.solve(Termination(time_budget=120.0)) is PlannerStatus.EXACT_SOLUTION
        alone.append(planner)
    expected = min(range(2), key=lambda i: (alone[i].statistics.iterations, i))
    assert racing.winner_index == expected
    assert plan_content(racing.plan()) == plan_content(alone[expected].plan())
    assert racing.statistics.iterations == alone[expected].statistics.iterations
    assert racing.cpu_time > 0.0 and all(result.cpu_time > 0.0 for result in racing.race)
    # The other instance stopped at the winner's iteration count at the latest, or solved later.
    loser = racing.race[1 - expected]
    assert (loser.iterations >= racing.statistics.iterations
            or loser.status is PlannerStatus.TIMEOUT)
    data = planner_data(racing)
    assert data['planner'] == 'rcerrt' and len(data['nodes']) == racing.statistics.tree_nodes
    assert any(node['on_solution'] for node in data['nodes'])
    assert not multiprocessing.active_children()


def test_same_seed_same_plan():
    plans = []
    for _ in range(2):
        racing = make_parallel_planner('rcerrt', Problem(with_delta(0.3), seed=2), seed=2,
                                       workers=2)
        assert racing.solve(Termination(time_budget=120.0))
        plans.append((racing.winner_index, plan_content(racing.plan())))
    assert plans[0] == plans[1]


def test_cancel_stops_every_instance():
    flag = threading.Event()
    termination = timed(120.0) | cancelled(flag)
    racing = ParallelPlanner('rcerrt', Problem(with_delta(1.5), seed=0), seed=0, workers=2)
    timer = threading.Timer(1.5, flag.set)
    timer.start()
    started = time.monotonic()
    try:
        status = racing.solve(termination)
    finally:
        timer.cancel()
    assert status is PlannerStatus.CANCELED
    assert time.monotonic() - started < 10.0
    assert all(result.status is PlannerStatus.CANCELED for result in racing.race)
    assert not multiprocessing.active_children()


def test_progress_is_forwarded_and_an_invalid_start_is_reported():
    seen = []
    racing = ParallelPlanner('rcerrt', Problem(with_delta(0.3), seed=3), seed=3, workers=2)
    assert racing.solve(timed(120.0), progress=lambda *values: seen.append(values))
    assert seen and all(iterations % 10 == 0 for iterations, _, _ in seen)
    inside_wall = np.array([[1.5, -1.0, 0.0]])
    racing = ParallelPlanner('rcerrt', Problem(GRASP, start=inside_wall), workers=2)
    assert racing.solve(Termination(max_iterations=5)) is PlannerStatus.INVALID_START
    assert 'start.particles[0]' in str(racing.error)
