"""The forward model's kernel against its reference, which reuses nothing between sub-steps."""

from dataclasses import replace

import numpy as np
from planning_calls import record_planning_calls
import pytest
from rcerrt_ros.planning import forward_reference
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.forward_model import (Action, ActionType, ForwardSimulator, Outcome,
                                               StopReason)
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path

#: Largest difference of a pose, distance, force or torque taken as the same.
TOLERANCE = 1e-9
EXACT_FIELDS = ('bits', 'sensed', 'reason')
CLOSE_FIELDS = ('configs', 'normals', 'travel', 'penetration', 'forces', 'torques', 'deflection',
                'pressed')


class _Finished:
    """A ``stop_early`` callback that stops once ``share`` of the particles are done."""

    def __init__(self, count: int, share: float) -> None:
        self.limit = max(1, int(share * count))
        self.calls: list[tuple[int, int]] = []

    def __call__(self, bits: np.ndarray, sensed: np.ndarray, travel: np.ndarray) -> bool:
        self.calls.append((len(bits), int(np.count_nonzero(sensed))))
        return len(bits) >= self.limit


def _differences(kernel: Outcome, reference: Outcome) -> list[str]:
    """Name the fields where the kernel's outcome is not the reference's."""
    found = [name for name in EXACT_FIELDS
             if not np.array_equal(getattr(kernel, name), getattr(reference, name))]
    return found + [name for name in CLOSE_FIELDS
                    if not np.allclose(getattr(kernel, name), getattr(reference, name),
                                       rtol=0.0, atol=TOLERANCE)]


def _compare(simulator: ForwardSimulator, particles: np.ndarray, action: Action,
             noise: np.ndarray | None, start_sensed: np.ndarray | None,
             share: float | None, silent_stop: bool = False) -> tuple[list[str], bool]:
    """
    Simulate with the kernel and the reference; name what differs, stop callbacks included.

    Also tell whether the kernel stopped at a silent contact.
    """
    stops = [None if share is None else _Finished(len(particles), share) for _ in range(2)]
    kernel = simulator.simulate(particles, action, noise, start_sensed, stops[0], silent_stop)
    reference = forward_reference.simulate(simulator, particles, action, noise, start_sensed,
                                           stops[1], silent_stop)
    found = _differences(kernel, reference)
    if share is not None and stops[0].calls != stops[1].calls:
        found.append('stop_early calls')
    return found, bool(np.any(kernel.reason == StopReason.SILENT_CONTACT))


@pytest.mark.parametrize(('name', 'friction'), [('grasp', 0.0), ('grasp', 0.3), ('corner', 0.0),
                                                ('slot', 0.3)])
def test_the_kernel_simulates_a_planning_run_as_the_reference_does(name, friction):
    """
    Every simulation of a planning run, stopped early where the planner asked for it.

    The planner asks to stop at silent contacts too (``reject_silent_touches``).
    """
    scenario = load_scenario(resolve_scenario_path(name))
    scenario = replace(scenario, planner=replace(scenario.planner, model_friction=friction,
                                                 friction_spread=0.5, reject_silent_touches=True))
    calls = record_planning_calls(scenario, 60)
    assert len(calls) >= 30
    failures = []
    for number, (simulator, particles, action, noise, start_sensed, early,
                 silent_stop) in enumerate(calls):
        assert silent_stop
        found, _ = _compare(simulator, particles, action, noise, start_sensed,
                            0.5 if early else None, silent_stop)
        if found:
            failures.append(f'call {number} ({action.type.name}): {", ".join(found)}')
    assert not failures, failures


def _random_motion(rng: np.random.Generator) -> np.ndarray:
    """Return a motion of random direction and length (up to 1.5 m in the C-space metric)."""
    direction = rng.normal(size=3) * [1.0, 1.0, 0.5]
    return direction / np.linalg.norm(direction) * rng.uniform(0.05, 1.5)


def _random_case(rng: np.random.Generator, simulator: ForwardSimulator) -> tuple:
    """
    Return particles, an action, noise, a start signature and an early stop, all random.

    The particles are scattered about the start belief, and half the time moved into contact
    first by a guarded move, so that actions start from touching contacts too.
    """
    model = simulator.model
    start = model.scenario.start
    particles = rng.normal(start.mean, 3.0 * np.asarray(start.std) + [0.05, 0.05, 0.2],
                           (int(rng.integers(1, 25)), 3))
    particles = particles[~model.in_collision(particles)]
    if rng.random() < 0.5 and len(particles):
        particles = simulator.simulate(particles, Action(ActionType.GUARDED,
                                                         _random_motion(rng))).configs
    kind = ActionType(int(rng.integers(1, 4)))
    motion = _random_motion(rng)
    noise = rng.normal(0.0, 0.05, particles.shape) if rng.random() < 0.5 else None
    start_sensed = (rng.random(len(model.robot_surfaces)) < 0.2) if rng.random() < 0.3 else None
    share = rng.uniform(0.2, 1.0) if rng.random() < 0.4 else None
    return particles, Action(kind, motion), noise, start_sensed, share


@pytest.mark.parametrize('friction', [0.0, 0.4])
def test_the_kernel_simulates_random_actions_as_the_reference_does(friction):
    """
    Random particles, actions, motion noise, start signatures and early stops.

    Every other case also stops at silent contacts.
    """
    model = ContactModel(load_scenario(resolve_scenario_path('grasp')))
    simulator = ForwardSimulator(model, friction=friction, friction_spread=0.5)
    rng = np.random.default_rng(int(friction * 10) + 11)
    failures, simulated, silent_stops = [], 0, 0
    for number in range(120):
        particles, action, noise, start_sensed, share = _random_case(rng, simulator)
        if len(particles) == 0:
            continue
        simulated += 1
        found, stopped = _compare(simulator, particles, action, noise, start_sensed, share,
                                  silent_stop=number % 2 == 1)
        silent_stops += stopped
        if found:
            failures.append(f'case {number} ({action.type.name}): {", ".join(found)}')
    assert simulated >= 100 and silent_stops >= 5
    assert not failures, failures
