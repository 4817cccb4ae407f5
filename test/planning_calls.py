"""The forward-model calls of a short planning run, recorded for tests to simulate again."""

from __future__ import annotations

import numpy as np
from rcerrt_ros.planning.forward_model import ForwardSimulator
from rcerrt_ros.planning.planner import make_planner
from rcerrt_ros.planning.problem import iterations, Problem
from rcerrt_ros.planning.scenario import Scenario


def record_planning_calls(scenario: Scenario, count: int, budget: int = 25) -> list[tuple]:
    """
    Return the first ``count`` simulate calls of an R-CERRT run (seed 0) on ``scenario``.

    Each call is ``(simulator, particles, action, noise, start_sensed, early,
    stop_on_silent_contact)``, ``early`` telling whether the planner passed a ``stop_early``.
    """
    calls = []
    simulate = ForwardSimulator.simulate

    def recording(self, particles, action, noise=None, start_sensed=None, stop_early=None,
                  stop_on_silent_contact=False):
        calls.append((self, np.array(particles), action, None if noise is None
                      else np.array(noise), None if start_sensed is None
                      else np.array(start_sensed), stop_early is not None,
                      stop_on_silent_contact))
        return simulate(self, particles, action, noise, start_sensed, stop_early,
                        stop_on_silent_contact)

    ForwardSimulator.simulate = recording
    try:
        make_planner('rcerrt', Problem(scenario, seed=0)).solve(iterations(budget))
    finally:
        ForwardSimulator.simulate = simulate
    return calls[:count]
