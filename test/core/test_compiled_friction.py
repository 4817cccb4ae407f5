"""The compiled friction solve against the numpy one it must equal bit for bit."""

from dataclasses import fields, replace

import numpy as np
from planning_calls import record_planning_calls
import pytest
from rcerrt_ros.exceptions import RcerrtError
from rcerrt_ros.planning import projection
from rcerrt_ros.planning.forward_model import Outcome
from rcerrt_ros.planning.projection import Projection
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path
from rcerrt_ros.testing.contact_rows import random_contact_rows

pytest.importorskip('numba')


def test_the_compiled_friction_solve_equals_the_numpy_one_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    numpy_solve, compiled = Projection(0.5, compiled=False), Projection(0.5, compiled=True)
    exact = swept = 0
    for _ in range(300):
        count, slots = int(rng.integers(1, 40)), int(rng.integers(1, 6))
        rows = random_contact_rows(rng, count, slots)
        desired = rng.normal(0.0, 0.01, (count, 3))
        # Some particles without friction, which are not solved again.
        mu = rng.uniform(0.0, 0.8, count) * (rng.random(count) < 0.9)
        expected = numpy_solve.with_friction(desired, rows, rows.gaps, mu, None)
        found = compiled.with_friction(desired, rows, rows.gaps, mu, None)
        for name, want, got in zip(('step', 'normal', 'tangential'), expected, found):
            assert want.shape == got.shape and np.array_equal(want, got), name
        pressed = (expected[1] > 0.0).any(axis=1) & (mu > 0.0)
        single = pressed & (rows.active.sum(axis=1) == 1)
        exact += int(single.sum())
        swept += int((pressed & ~single).sum())
    # Both ways of solving were taken many times.
    assert exact > 500 and swept > 500


def test_a_planning_run_simulates_the_same_with_the_compiled_solve() -> None:
    # Friction 0.3 in the model, spread over the particles.
    scenario = load_scenario(resolve_scenario_path('grasp'))
    scenario = replace(scenario, planner=replace(scenario.planner, model_friction=0.3,
                                                 friction_spread=0.5))
    calls = record_planning_calls(scenario, 60)
    assert len(calls) >= 30
    differences = []
    for number, (simulator, particles, action, noise, start_sensed, _, _) in enumerate(calls):
        outcomes: list[Outcome] = []
        for compiled in (False, True):
            simulator.projection.compiled = compiled
            outcomes.append(simulator.simulate(particles, action, noise, start_sensed))
        simulator.projection.compiled = True
        differences += [f'call {number}: {field.name}' for field in fields(Outcome)
                        if not np.array_equal(getattr(outcomes[0], field.name),
                                              getattr(outcomes[1], field.name))]
    assert not differences, differences


def test_the_compiled_solve_needs_numba(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(projection, 'NUMBA_INSTALLED', False)
    with pytest.raises(RcerrtError, match='numba'):
        Projection(0.5, compiled=True)
    # Without numba the numpy solve is the default.
    assert not Projection(0.5).compiled
