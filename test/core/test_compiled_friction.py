"""The compiled friction solve against the numpy one it must equal bit for bit."""

from dataclasses import fields, replace

import numpy as np
import pytest
from rcerrt_ros.exceptions import RcerrtError
from rcerrt_ros.planning import projection
from rcerrt_ros.planning.forward_model import ForwardSimulator, Outcome
from rcerrt_ros.planning.planner import make_planner
from rcerrt_ros.planning.problem import iterations, Problem
from rcerrt_ros.planning.projection import ContactRows, Projection
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path

pytest.importorskip('numba')


def _random_rows(rng: np.random.Generator, count: int, slots: int) -> ContactRows:
    """Rows of contacts at random normals and levers, some slots empty, gaps within 2 mm."""
    angle = rng.uniform(0.0, 2.0 * np.pi, (count, slots))
    nx, ny = np.cos(angle), np.sin(angle)
    lx, ly = rng.uniform(-0.2, 0.2, (2, count, slots))
    jac = np.stack([nx, ny, lx * ny - ly * nx], axis=2)
    tangent = np.stack([-ny, nx, lx * nx + ly * ny], axis=2)
    active = rng.random((count, slots)) < 0.6
    active[:, 0] |= rng.random(count) < 0.8
    gaps = np.where(active, rng.uniform(-0.002, 0.002, (count, slots)), 0.0)
    unused = np.zeros(0, dtype=int)
    return ContactRows(jac, gaps, active, unused, unused, unused, unused, unused, unused, tangent)


def test_the_compiled_friction_solve_equals_the_numpy_one_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    numpy_solve, compiled = Projection(0.5, compiled=False), Projection(0.5, compiled=True)
    exact = swept = 0
    for _ in range(300):
        count, slots = int(rng.integers(1, 40)), int(rng.integers(1, 6))
        rows = _random_rows(rng, count, slots)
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


def _planning_calls(count: int) -> list[tuple]:
    """Return the first ``count`` simulate calls of an R-CERRT run with friction 0.3."""
    scenario = load_scenario(resolve_scenario_path('grasp'))
    scenario = replace(scenario, planner=replace(scenario.planner, model_friction=0.3,
                                                 friction_spread=0.5))
    calls = []
    simulate = ForwardSimulator.simulate

    def recording(self, particles, action, noise=None, start_sensed=None, stop_early=None,
                  stop_on_silent_contact=False):
        calls.append((self, np.array(particles), action,
                      None if noise is None else np.array(noise),
                      None if start_sensed is None else np.array(start_sensed)))
        return simulate(self, particles, action, noise, start_sensed, stop_early,
                        stop_on_silent_contact)

    ForwardSimulator.simulate = recording
    try:
        make_planner('rcerrt', Problem(scenario, seed=0)).solve(iterations(25))
    finally:
        ForwardSimulator.simulate = simulate
    return calls[:count]


def test_a_planning_run_simulates_the_same_with_the_compiled_solve() -> None:
    calls = _planning_calls(60)
    assert len(calls) >= 30
    differences = []
    for number, (simulator, particles, action, noise, start_sensed) in enumerate(calls):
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
