"""The compiled friction solve against the numpy one it must equal bit for bit."""

from dataclasses import fields, replace
import logging
import sys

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


def test_a_compiled_solve_that_cannot_load_falls_back_to_numpy(
        monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture,
        request: pytest.FixtureRequest) -> None:
    # As when numba cannot set up its cache (the module's file replaced while a process loads
    # it): importing the compiled module raises numba's RuntimeError.
    import numba

    def no_cache(*args, **kwargs):
        raise RuntimeError('cannot cache function: no locator available')

    monkeypatch.delitem(sys.modules, 'rcerrt_ros.planning.compiled_friction', raising=False)
    monkeypatch.setattr(numba, 'njit', no_cache)
    # The solve is resolved once per process: forget it here, and the failure afterwards.
    projection._compiled_press.cache_clear()
    request.addfinalizer(projection._compiled_press.cache_clear)
    rows = random_contact_rows(np.random.default_rng(5), 20, 3)
    desired = np.random.default_rng(6).normal(0.0, 0.01, (20, 3))
    mu = np.full(20, 0.3)
    expected = Projection(0.5, compiled=False).with_friction(desired, rows, rows.gaps, mu, None)
    compiled = Projection(0.5, compiled=True)
    with caplog.at_level(logging.WARNING, logger='rcerrt_ros.planning.projection'):
        for _ in range(2):
            found = compiled.with_friction(desired, rows, rows.gaps, mu, None)
            assert all(np.array_equal(a, b) for a, b in zip(expected, found))
    # Said once, with the reason.
    warnings = [r.getMessage() for r in caplog.records if 'cannot be loaded' in r.getMessage()]
    assert len(warnings) == 1 and 'RuntimeError: cannot cache' in warnings[0]


def test_loading_the_compiled_solve_ahead_says_whether_it_is_in_use(
        monkeypatch: pytest.MonkeyPatch) -> None:
    assert projection.load_compiled_solve()
    assert 'rcerrt_ros.planning.compiled_friction' in sys.modules
    monkeypatch.setattr(projection, 'NUMBA_INSTALLED', False)
    assert not projection.load_compiled_solve()
