"""
Plans without detours.

Free-space chains of connect actions merged into one (as OMPL's PathSimplifier shortcuts a path).

A tree planner reaches its goal through whatever nodes it happened to grow, so a plan often turns
the gripper back and forth in free space between two contact actions. Two successive connect
actions through a node that senses nothing, has one child, and is neither a branch point, a
sibling, a join nor the goal, are one commanded motion apart: their sum. The shortcut is kept when
the merged connect, simulated from the first node's particles, ends every particle in the second
one's contact state and signature without a contact on the way, and then takes that outcome as the
second node's belief. Shortcuts are tried until none is left; the caller re-checks the whole plan
(:func:`~rcerrt_ros.planning.validation.validate_plan`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from rcerrt_ros.planning.forward_model import (Action, ActionType, ForwardSimulator, MotionNoise,
                                               StopReason)
from rcerrt_ros.planning.plan import Plan, PlanNode

#: Penetration [m] beyond which a simulated shortcut counts as failed (the planner's limit).
_MAX_PENETRATION = 0.003


@dataclass(frozen=True)
class PlanLength:
    """
    The size of a plan along its primary path and over all branches.

    Attributes:
        actions: Actions in the plan (edges).
        path_length: Sum of the commanded motions' lengths in the C-space metric [m].
    """

    actions: int
    path_length: float

    @classmethod
    def of(cls, plan: Plan, rotation_radius: float) -> 'PlanLength':
        """
        Return the size of ``plan``.

        Rotations counted as ``rotation_radius`` metres per radian.
        """
        metric = np.array([1.0, 1.0, rotation_radius])
        motions = [node.action.motion for node in plan.nodes if node.action is not None]
        return cls(len(motions), float(sum(np.linalg.norm(m * metric) for m in motions)))


def shorten_free_chains(plan: Plan, simulator: ForwardSimulator,
                        motion_noise: MotionNoise | np.ndarray,
                        rng: np.random.Generator) -> tuple[Plan, int]:
    """
    Merge free-space connect chains of ``plan`` (see the module docstring).

    Args:
        plan: The plan (not changed).
        simulator: The planner's forward model.
        motion_noise: The relative motion noise (a ``(3,)`` std per axis: the same everywhere).
        rng: Generator of the motion noise.

    Returns:
        The shortened plan and the number of shortcuts taken.
    """
    motion_noise = MotionNoise.coerce(motion_noise)
    nodes = {node.id: replace(node, children=list(node.children)) for node in plan.nodes}
    taken = 0
    changed = True
    while changed:
        changed = False
        for node in list(nodes.values()):
            middle = _free_middle(nodes, node)
            if middle is None:
                continue
            end = nodes[middle.children[0]]
            merged = Action(ActionType.CONNECT,
                            node_motion(nodes[node.children[0]]) + node_motion(end))
            particles = _shortcut(simulator, node, end, merged, motion_noise, rng)
            if particles is None:
                continue
            nodes[end.id] = replace(end, parent=node.id, action=merged, particles=particles)
            node.children = [end.id]
            del nodes[middle.id]
            taken += 1
            changed = True
            break
    return _renumbered(plan, nodes), taken


def node_motion(node: PlanNode) -> np.ndarray:
    """Return the commanded motion of the action into ``node``."""
    return np.asarray(node.action.motion, dtype=float)


def _free_middle(nodes: dict[int, PlanNode], node: PlanNode) -> PlanNode | None:
    """
    Return the child of ``node`` that a shortcut may skip.

    Reached and left by connect actions, sensing nothing, with one child and none of the roles that
    the executor acts on.
    """
    if len(node.children) != 1 or node.is_branch_point or node.join >= 0 or node.is_goal:
        return None
    middle = nodes[node.children[0]]
    if (middle.action.type != ActionType.CONNECT or middle.is_branch_point or middle.is_sibling
            or middle.join >= 0 or middle.is_goal or middle.expected_signature.contacts
            or middle.contact_state or len(middle.children) != 1):
        return None
    end = nodes[middle.children[0]]
    if end.action.type != ActionType.CONNECT or end.is_sibling:
        return None
    return middle


def _shortcut(simulator: ForwardSimulator, start: PlanNode, end: PlanNode, action: Action,
              motion_noise: MotionNoise, rng: np.random.Generator) -> np.ndarray | None:
    """
    Return the end particles of ``action`` from ``start``'s belief, or None.

    None unless every particle ends as ``end`` expects and touches nothing on the way.
    """
    model = simulator.model
    noise = motion_noise.draw(rng, start.particles.shape,
                              bool(start.expected_signature.contacts))
    expected = np.zeros(len(model.robot_surfaces), dtype=bool)
    for key in end.expected_signature.keys:
        expected[model.robot_surfaces.index(key)] = True
    outcome = simulator.simulate(start.particles, action, noise, np.zeros_like(expected))
    if not np.all(outcome.reason == StopReason.LENGTH_REACHED) or np.any(outcome.penetration
                                                                         > _MAX_PENETRATION):
        return None
    # A contact on the way would have shortened the motion (the model slides along it).
    commanded = np.linalg.norm(action.motion * simulator.metric)
    if noise is None and not np.allclose(outcome.travel, commanded, rtol=1e-6, atol=1e-9):
        return None
    if not np.all(outcome.sensed == expected[None, :]):
        return None
    pairs = {(c.robot_surface, c.world_surface) for c in end.contact_state}
    for bits in outcome.bits:
        if set(model.describe_pairs(bits)) != pairs:
            return None
    return outcome.configs.copy()


def _renumbered(plan: Plan, nodes: dict[int, PlanNode]) -> Plan:
    """``plan`` with ``nodes`` (ids with gaps) renumbered in order."""
    order = sorted(nodes)
    new_id = {old: index for index, old in enumerate(order)}
    renumbered = []
    for old in order:
        node = nodes[old]
        renumbered.append(replace(node, id=new_id[old], parent=new_id.get(node.parent, -1),
                                  children=[new_id[c] for c in node.children],
                                  join=new_id[node.join] if node.join >= 0 else -1))
    result = Plan(plan.planner, plan.scenario, renumbered, new_id[plan.root],
                  dict(plan.statistics),
                  plan.proprioception, plan.travel_resolution)
    result.validate()
    return result
