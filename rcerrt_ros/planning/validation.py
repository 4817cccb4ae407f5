"""
A plan's predicted success: the whole plan run in the planner's model from fresh start particles.

The planner builds a plan from a few tens of particles. Before it hands the plan out, it runs the
plan the way the executor will, for M fresh particles drawn from the start belief (vectorised: one
forward simulation per plan edge for all the particles that reach it):

* from a node, the particles there are simulated through the action its children share, with the
  scenario's motion noise, starting from the signature the executor believes there (the node's);
* each particle's sensed signature picks the child with that signature; at a node with one child,
  a signature within the observation margins of the child's is taken for it, as the executor does;
* a particle whose signature matches no child fails there; one that arrives at a goal node
  succeeds if its pose lies in the goal region, and fails *silently* otherwise (the executor would
  report success).

The predicted success is the fraction of the M particles that succeed; the failing start particles
are what a repair adds to the planner's start belief.

The run also gives each action the longest a pad pressed on the world during it
(:attr:`Outcome.pressed <rcerrt_ros.planning.forward_model.Outcome.pressed>`) among the particles
that go on to succeed: :attr:`PlanValidation.pressed_travel`, which the plan hands to the executor.
A connect pressed much longer than that at run time is blocked where the model is free.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.forward_model import ForwardSimulator, MotionNoise, Outcome
from rcerrt_ros.planning.observation import ObservationModel
from rcerrt_ros.planning.plan import Plan, PlanNode
from rcerrt_ros.planning.scenario import GoalRegion

#: Fresh start particles of a validation unless told otherwise.
DEFAULT_VALIDATION_PARTICLES = 200


@dataclass
class PlanValidation:
    """
    What running a plan in the model from fresh particles predicts.

    Attributes:
        particles: ``(M, 3)`` the fresh start particles.
        succeeded: ``(M,)`` which of them end in the goal region.
        failures: Reason -> count over the failing particles: ``no matching branch after node N``,
            ``silent: outside the goal at node N`` or ``no successor at node N``.
        end_nodes: ``(M,)`` the node where each particle's run ended.
        pressed_travel: Node id -> the longest pressed length [m] of the action into it among
            the particles that succeed (among all that ran it where none succeeds); the children
            of a branch point share their action's figure. Nodes no particle reached are absent.
    """

    particles: np.ndarray
    succeeded: np.ndarray
    failures: Counter = field(default_factory=Counter)
    end_nodes: np.ndarray | None = None
    pressed_travel: dict[int, float] = field(default_factory=dict)

    @property
    def predicted_success(self) -> float:
        """Fraction of the particles that succeed (nan without particles)."""
        return float(self.succeeded.mean()) if len(self.succeeded) else float('nan')

    @property
    def failing_particles(self) -> np.ndarray:
        """``(F, 3)`` the start particles that fail."""
        return self.particles[~self.succeeded]

    def describe(self) -> str:
        """
        Describe the validation in one line.

        For example ``predicted success 96.5 % of 200 (7 fail: 5 no matching branch after node 12,
        ...)``.
        """
        text = f'predicted success {100.0 * self.predicted_success:.1f} % of {len(self.succeeded)}'
        if self.failures:
            reasons = ', '.join(f'{count} {reason}' for reason,
                                count in self.failures.most_common(3))
            text += f' ({int((~self.succeeded).sum())} fail: {reasons})'
        return text


def validate_plan(plan: Plan, model: ContactModel, simulator: ForwardSimulator, goal: GoalRegion,
                  particles: np.ndarray, rng: np.random.Generator,
                  motion_noise: MotionNoise | np.ndarray,
                  observation: ObservationModel | None = None) -> PlanValidation:
    """
    Run ``plan`` in the model from ``particles`` (see the module docstring).

    Args:
        plan: The plan.
        model: The contact model of the plan's scenario.
        simulator: The forward model (the planner's).
        goal: The goal region.
        particles: ``(M, 3)`` start configurations.
        rng: Generator of the motion noise.
        motion_noise: The relative motion noise (a ``(3,)`` std per axis: the same everywhere).
        observation: The side rule with its margins (the simulator's when None).

    Returns:
        The :class:`PlanValidation`.
    """
    particles = np.asarray(particles, dtype=float).reshape(-1, 3)
    motion_noise = MotionNoise.coerce(motion_noise)
    observation = observation or simulator.observation
    count = len(particles)
    succeeded = np.zeros(count, dtype=bool)
    end_nodes = np.full(count, plan.root)
    failures: Counter = Counter()
    pressed: list[tuple[list[int], np.ndarray, np.ndarray]] = []
    stack = [(plan.root, np.arange(count), particles.copy())]
    while stack:
        node_id, members, configs = stack.pop()
        node = _settle(plan, node_id)
        if node.is_goal or not node.children:
            end_nodes[members] = node.id
            if node.is_goal:
                inside = goal.contains(configs)
                succeeded[members[inside]] = True
                if (~inside).any():
                    failures[f'silent: outside the goal at node {node.id}'] += int((~inside).sum())
            else:
                failures[f'no successor at node {node.id}'] += len(members)
            continue
        children = [plan.nodes[c] for c in node.children]
        action = children[0].action
        start = _sensed_vector(model, node.expected_signature.keys)
        noise = motion_noise.draw(rng, configs.shape, bool(start.any()))
        outcome = simulator.simulate(configs, action, noise, start)
        pressed.append((node.children, members, outcome.pressed))
        chosen = _route(model, observation, outcome, children)
        unmatched = chosen < 0
        if unmatched.any():
            end_nodes[members[unmatched]] = node.id
            failures[f'no matching branch after node {node.id}'] += int(unmatched.sum())
        for index, child in enumerate(children):
            picked = (chosen == index).nonzero()[0]
            if picked.size:
                stack.append((child.id, members[picked], outcome.configs[picked]))
    return PlanValidation(particles, succeeded, failures, end_nodes,
                          _longest_pressed(pressed, succeeded))


def _longest_pressed(edges: list[tuple[list[int], np.ndarray, np.ndarray]],
                     succeeded: np.ndarray) -> dict[int, float]:
    """Node id -> the longest pressed length into it (:attr:`PlanValidation.pressed_travel`)."""
    longest: dict[int, float] = {}
    for children, members, lengths in edges:
        kept = succeeded[members]
        value = float(np.max(lengths[kept] if kept.any() else lengths))
        for child in children:
            longest[child] = max(value, longest.get(child, 0.0))
    return longest


def _settle(plan: Plan, node_id: int) -> PlanNode:
    """
    Return the node the executor goes on from after arriving at ``node_id``.

    Following joins.
    """
    node = plan.nodes[node_id]
    while node.join >= 0 and not node.is_goal:
        node = plan.nodes[node.join]
    return node


def _sensed_vector(model: ContactModel, keys: frozenset[str]) -> np.ndarray:
    """Return the ``(NR,)`` sensed-sides vector of signature keys."""
    vector = np.zeros(len(model.robot_surfaces), dtype=bool)
    for key in keys:
        vector[model.robot_surfaces.index(key)] = True
    return vector


def _route(model: ContactModel, observation: ObservationModel, outcome: Outcome,
           children: list[PlanNode]) -> np.ndarray:
    """
    Return the child index each particle's signature picks (-1: none).

    As the executor picks it.
    """
    expected = np.stack([_sensed_vector(model, child.expected_signature.keys)
                         for child in children])
    exact = np.all(outcome.sensed[:, None, :] == expected[None, :, :], axis=2)          # (P, C)
    chosen = np.where(exact.any(axis=1), np.argmax(exact, axis=1), -1)
    loose = (chosen < 0).nonzero()[0]
    if loose.size:
        possible = possible_sides(model, observation, outcome, loose)
        sensed_pads = _pads(model, outcome.sensed[loose])
        within = np.zeros((loose.size, len(children)), dtype=bool)
        for index, target in enumerate(expected):
            same_pads = np.all(sensed_pads == _pads(model, target[None])[0], axis=1)
            within[:, index] = same_pads & np.all(possible[:, target], axis=1)
        # A reading within the margins picks a child only where it picks one child alone.
        unique = within.sum(axis=1) == 1
        chosen[loose[unique]] = np.argmax(within[unique], axis=1)
    return chosen


def _pads(model: ContactModel, sensed: np.ndarray) -> np.ndarray:
    """``(P, S)`` which pads sense a contact."""
    return np.stack([sensed[:, ids].any(axis=1) for ids in model.sensor_surface_ids], axis=1)


def possible_sides(model: ContactModel, observation: ObservationModel, outcome: Outcome,
                   rows: np.ndarray) -> np.ndarray:
    """
    Return the sides ``(R, NR)`` the readings of particles ``rows`` may be read as.

    Within the margins.
    """
    possible = outcome.sensed[rows].copy()
    for index, sensor in enumerate(model.scenario.gripper.sensors):
        loaded = outcome.sensed[rows][:, model.sensor_surface_ids[index]].any(axis=1).nonzero()[0]
        if loaded.size:
            ids = model.sensor_surface_ids[index]
            picked = rows[loaded]
            possible[loaded[:, None], ids[None, :]] |= observation.candidates(
                sensor, outcome.forces[picked, index], outcome.torques[picked, index])
    return possible
