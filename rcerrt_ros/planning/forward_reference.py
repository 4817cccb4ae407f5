"""
The forward model without its reuse state: a reference for :meth:`ForwardSimulator.simulate`.

:meth:`ForwardSimulator.simulate <rcerrt_ros.planning.forward_model.ForwardSimulator.simulate>`
carries what one sub-step computed into the next: the touching pairs packed at its end, the first
projection of the next sub-step solved in one batch with the pad forces, the contact state of the
particles already finished and penetration depths. :func:`simulate` computes all of it afresh at
every sub-step, in the order of the forward model's description:

1. pack the touching pairs of every moving particle as constraint rows;
2. project the rest of its command onto them (with friction where the model has it), shortened
   to the rotation its clearance allows;
3. sweep the projected step to the first change of the contact set, and halve a rotating step
   that ends deeper than it started;
4. read the pads at the new configuration (guarded and slide actions) and apply the stop rule:
   a guarded move ends on a newly sensed side, a slide on any change of the sensed sides, every
   action at the end of its command;
5. with ``stop_on_silent_contact``, end the simulation after a sub-step that started with a
   particle touching the world silently where it did not at its start.

What it keeps between sub-steps is the model's own state (:class:`MotionState
<rcerrt_ros.planning.forward_model.MotionState>`): the configurations and their pair values,
which the model interpolates along a sub-step that is a translation. It uses the kernel's stages
for each step above (they have tests of their own), so that a comparison of the two checks the
bookkeeping between them. It takes about 1.2 times the kernel's time on a planning run's
simulations; it is meant for tests and diagnosis.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from rcerrt_ros.planning.forward_model import (Action, ActionType, ForwardSimulator,
                                               LINEAR_ROTATION, MotionState, Outcome,
                                               pressed_share, SimulationInterrupted, StopReason)

#: A ``stop_early`` callback of :meth:`ForwardSimulator.simulate`.
StopEarly = Callable[[np.ndarray, np.ndarray, np.ndarray], bool]


@dataclass
class _Particles(MotionState):
    """The particles' motion, and their pad wrenches and sensed sides at the start and now."""

    forces: np.ndarray
    start_sensed: np.ndarray
    sensed: np.ndarray


def simulate(simulator: ForwardSimulator, particles: np.ndarray, action: Action,
             noise: np.ndarray | None = None, start_sensed: np.ndarray | None = None,
             stop_early: StopEarly | None = None,
             stop_on_silent_contact: bool = False) -> Outcome:
    """
    Simulate ``action`` from every particle, one sub-step at a time, without the kernel's reuse.

    Args and returns as :meth:`ForwardSimulator.simulate`, whose outcome this one equals.

    Raises:
        SimulationInterrupted: when the simulator's ``interrupt`` is set before a sub-step.
    """
    state = _start(simulator, particles, action, noise, start_sensed)
    model = simulator.model
    silent_at_start = (simulator.touching_silently(model.touching_pairs(state.values),
                                                   len(particles))
                       if stop_on_silent_contact else None)
    for _ in range(simulator.max_substeps):
        moving = state.running.nonzero()[0]
        if moving.size == 0:
            break
        if simulator.interrupt is not None and simulator.interrupt.is_set():
            raise SimulationInterrupted
        silent = None if silent_at_start is None else (
            simulator.touching_silently(model.touching_pairs(state.values.take(moving, axis=1)),
                                        moving.size) & ~silent_at_start[moving])
        done = _substep(simulator, state, moving)
        if action.type != ActionType.CONNECT:
            done |= _contact_event(simulator, state, action, moving)
        elif done.any():
            _read_pads(simulator, state, moving[done])
        state.running[moving[done]] = False
        if silent is not None and silent.any():
            state.reason[moving[silent]] = StopReason.SILENT_CONTACT
            state.running[moving[silent]] = False
            state.reason[state.running] = StopReason.STOPPED_EARLY
            break
        if (stop_early is not None and done.any()
                and _asks_to_stop(simulator, state, stop_early)):
            state.reason[state.running] = StopReason.STOPPED_EARLY
            break
    else:
        state.reason[state.running] = StopReason.STEP_LIMIT
    return _outcome(simulator, state, action)


def _start(simulator: ForwardSimulator, particles: np.ndarray, action: Action,
           noise: np.ndarray | None, start_sensed: np.ndarray | None) -> _Particles:
    """Return the particles before their first sub-step, with the sides sensed at the start."""
    count = len(particles)
    command = np.broadcast_to(action.motion, (count, 3)).astype(float)
    if noise is not None:
        command = command * (1.0 + noise)
    configs = np.array(particles, dtype=float)
    length = np.linalg.norm(command * simulator.metric, axis=1)
    friction = simulator.particle_friction(count)
    values = simulator.model.pair_values(configs)
    forces = simulator.pad_forces(configs, values, command, friction)
    if start_sensed is None:
        start_sensed = simulator.sensed_from_forces(forces)
    start_sensed = np.broadcast_to(np.asarray(start_sensed, dtype=bool),
                                   (count, len(simulator.model.robot_surfaces)))
    return _Particles(command=command, configs=configs, values=values, remaining=np.ones(count),
                      travel=np.zeros(count), deflection=np.zeros(count),
                      pressed=np.zeros(count),
                      reason=np.full(count, int(StopReason.LENGTH_REACHED)),
                      running=length > 1e-12, friction=friction, forces=forces,
                      start_sensed=start_sensed, sensed=start_sensed.copy())


def _substep(simulator: ForwardSimulator, state: _Particles, moving: np.ndarray) -> np.ndarray:
    """
    Move the particles ``moving`` by one projected, swept sub-step.

    A sub-step in which no particle turns by more than ``LINEAR_ROTATION`` is a translation: the
    pair values at its end are interpolated along it (an error below 0.5 um, the kernel's rule).
    Otherwise they are computed at the new configurations, and rotating steps that end deeper
    than they started are halved.

    Returns:
        Which of them have reached the end of their command.
    """
    model = simulator.model
    configs, command = state.configs[moving], state.command[moving]
    friction = state.friction_of(moving)
    values = state.values.take(moving, axis=1)
    touching, rows = simulator.constraints(configs, values, command)
    fraction = state.remaining[moving].copy()
    step = simulator.project(configs, command * fraction[:, None], rows, friction=friction)
    allowance = simulator.rotation_allowance(values)
    over = np.abs(step[:, 2]) > allowance
    if over.any():
        # A shorter command, projected again so that the step still closes the contact gaps.
        fraction *= np.where(over, allowance / np.maximum(np.abs(step[:, 2]), 1e-12), 1.0)
        step = simulator.project(configs, command * fraction[:, None], rows, friction=friction)
        rotation = np.abs(step[:, 2])
        step *= np.where(rotation > allowance, allowance / np.maximum(rotation, 1e-12),
                         1.0)[:, None]
    end_values = model.pair_values(configs + step)
    hit = simulator.first_hit(values, end_values, touching)
    moved = step * hit[:, None]
    if not (np.abs(step[:, 2]) > LINEAR_ROTATION).any():
        if (hit < 1.0).any():
            end_values = values + hit[None, :, None] * (end_values - values)
    else:
        planned = np.linalg.norm(moved * simulator.metric, axis=1)
        moved, _, end_values, _ = simulator.backtrack(configs, moved, values,
                                                      model.pair_values(configs + moved),
                                                      np.full(len(configs), np.nan))
        kept = np.linalg.norm(moved * simulator.metric, axis=1)
        hit = hit * np.where(planned > 1e-12, kept / np.maximum(planned, 1e-12), 1.0)
    state.configs[moving] = configs + moved
    state.values[:, moving] = end_values
    state.remaining[moving] = np.maximum(state.remaining[moving] - fraction * hit, 0.0)
    state.travel[moving] += np.linalg.norm(moved * simulator.metric, axis=1)
    consumed = command * (fraction * hit)[:, None]
    turned = np.linalg.norm((moved - consumed) * simulator.metric, axis=1)
    state.deflection[moving] += turned
    state.pressed[moving] += pressed_share(np.linalg.norm(consumed * simulator.metric, axis=1),
                                           turned)
    return state.remaining[moving] <= 1e-9


def _read_pads(simulator: ForwardSimulator, state: _Particles, index: np.ndarray) -> None:
    """Read the pad forces and sensed sides of the particles ``index`` where they are now."""
    state.forces[index] = simulator.pad_forces(state.configs[index],
                                               state.values.take(index, axis=1),
                                               state.command[index], state.friction_of(index))
    state.sensed[index] = simulator.sensed_from_forces(state.forces[index])


def _contact_event(simulator: ForwardSimulator, state: _Particles, action: Action,
                   moving: np.ndarray) -> np.ndarray:
    """
    Read the pads of the particles ``moving`` where they are now, and apply the stop rule.

    Returns:
        Which of them sense the event that ends their action.
    """
    _read_pads(simulator, state, moving)
    forces, sensed = state.forces[moving], state.sensed[moving]
    start = state.start_sensed[moving]
    events = simulator.read_as_start(sensed, start, forces)
    if action.type == ActionType.GUARDED:
        ended, reason = (events & ~start).any(axis=1), StopReason.SENSED_CONTACT
    else:
        ended, reason = (events != start).any(axis=1), StopReason.CONTACT_CHANGED
    state.reason[moving[ended]] = reason
    return ended


def _asks_to_stop(simulator: ForwardSimulator, state: _Particles, stop_early: StopEarly) -> bool:
    """Ask ``stop_early`` about the end states of every particle finished so far."""
    finished = (~state.running).nonzero()[0]
    bits = simulator.model.summarize(state.configs[finished], state.values.take(finished, axis=1),
                                     with_penetration=False).bits
    return bool(stop_early(bits, state.sensed[finished], state.travel[finished]))


def _outcome(simulator: ForwardSimulator, state: _Particles, action: Action) -> Outcome:
    """Return the outcome: the contact state, pads and penetration where every particle ended."""
    model = simulator.model
    values = state.values
    final = model.summarize(state.configs, values, with_penetration=False)
    forces, sensed = state.forces, state.sensed
    if action.type == ActionType.CONNECT:
        forces = simulator.pad_forces(state.configs, values, state.command, state.friction)
        sensed = simulator.sensed_from_forces(forces)
    return Outcome(state.configs, final.bits, final.normals, sensed, state.travel, state.reason,
                   model.distance_penetration(values[0]), forces[..., :2].copy(),
                   forces[..., 2].copy(), state.deflection, state.pressed)
