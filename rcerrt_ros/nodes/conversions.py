"""Conversions between rcerrt_msgs messages and the ROS-free core, with request validation.

Every validation failure raises :class:`~rcerrt_ros.exceptions.ProblemError` whose ``field`` names
the offending request field and whose ``code`` is the name of a ``ComputePlan`` error constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import Vector3
from rcerrt_msgs.msg import (Belief, Configuration2D, ContactPair, ContactSignature, GoalRegion as GoalRegionMsg,
                             PlanAction, PlanNode as PlanNodeMsg, PlanStatistics, ReactivePlan, SensedContact as
                             SensedContactMsg)

from rcerrt_ros.exceptions import ProblemError, ScenarioError
from rcerrt_ros.nodes import WORLD_FRAME
from rcerrt_ros.planning.belief import sample_truncated_gaussian
from rcerrt_ros.planning.plan import ContactPairInfo, Plan, PlanNode, SensedContact, Signature
from rcerrt_ros.planning.planner import PLANNERS
from rcerrt_ros.planning.scenario import (MAX_PARTICLES, BeliefSpec, GoalRegion, Scenario, load_scenario,
                                          resolve_scenario_path)
from rcerrt_ros.planning.simulation import Action, ActionType

#: Longest time budget a request may ask for [s].
MAX_TIME_BUDGET = 3600.0


@dataclass
class PlanRequest:
    """A validated planning request in core types."""

    scenario: Scenario
    planner: str
    start: np.ndarray | None
    time_budget: float
    seed: int
    particle_count: int | None


def _finite(value: float, field: str) -> float:
    if not math.isfinite(value):
        raise ProblemError(field, f'must be a finite number, got {value}', 'INVALID_REQUEST')
    return float(value)


def configuration_to_array(message: Configuration2D, field: str) -> np.ndarray:
    """``Configuration2D`` to ``(3,)``, rejecting NaN and infinities."""
    return np.array([_finite(message.x, f'{field}.x'), _finite(message.y, f'{field}.y'),
                     _finite(message.theta, f'{field}.theta')])


def array_to_configuration(values: np.ndarray) -> Configuration2D:
    """``(3,)`` to ``Configuration2D``."""
    return Configuration2D(x=float(values[0]), y=float(values[1]), theta=float(values[2]))


def _vector(values) -> Vector3:
    return Vector3(x=float(values[0]), y=float(values[1]), z=0.0)


def belief_is_unset(belief: Belief) -> bool:
    """An all-zero belief (no particles, no count, zero mean, std and covariance) selects the scenario's."""
    values = [belief.mean.x, belief.mean.y, belief.mean.theta, belief.std.x, belief.std.y, belief.std.theta,
              *belief.covariance]
    return belief.particle_count == 0 and len(belief.particles) == 0 and all(v == 0.0 for v in values)


def goal_is_unset(goal: GoalRegionMsg) -> bool:
    """An unset goal (min and max all zero) selects the scenario's goal."""
    values = [goal.min.x, goal.min.y, goal.min.theta, goal.max.x, goal.max.y, goal.max.theta]
    return all(v == 0.0 for v in values)


def belief_to_start(belief: Belief, scenario: Scenario, seed: int) -> tuple[np.ndarray | None, Scenario]:
    """Translate a request's start belief.

    Returns:
        Explicit particles (or None to sample) and the scenario with the start belief replaced.

    Raises:
        ProblemError: naming the bad field.
    """
    if belief_is_unset(belief):
        return None, scenario
    if belief.particles:
        if len(belief.particles) > MAX_PARTICLES:
            raise ProblemError('start.particles', f'at most {MAX_PARTICLES} particles, got {len(belief.particles)}',
                               'INVALID_REQUEST')
        particles = np.array([configuration_to_array(p, f'start.particles[{i}]')
                              for i, p in enumerate(belief.particles)])
        return particles, scenario
    if belief.particle_count == 0:
        raise ProblemError('start.particle_count', 'must be at least 1 when the start belief gives a mean, std or '
                           'covariance', 'INVALID_REQUEST')
    if belief.particle_count > MAX_PARTICLES:
        raise ProblemError('start.particle_count', f'at most {MAX_PARTICLES}, got {belief.particle_count}',
                           'INVALID_REQUEST')
    mean = configuration_to_array(belief.mean, 'start.mean')
    covariance = np.array([_finite(v, f'start.covariance[{i}]') for i, v in enumerate(belief.covariance)])
    if np.any(covariance != 0.0):
        matrix = covariance.reshape(3, 3)
        if not np.allclose(matrix, matrix.T, atol=1e-12):
            raise ProblemError('start.covariance', 'must be symmetric', 'INVALID_REQUEST')
        eigenvalues, vectors = np.linalg.eigh(matrix)
        if np.any(eigenvalues < -1e-12):
            raise ProblemError('start.covariance', 'must be positive semi-definite', 'INVALID_REQUEST')
        # Sample in the eigenbasis, then rotate: explicit particles from a full covariance.
        spec = BeliefSpec(np.zeros(3), np.sqrt(np.maximum(eigenvalues, 0.0)), int(belief.particle_count),
                          scenario.start.truncation)
        rng = np.random.default_rng(seed)
        particles = mean + sample_truncated_gaussian(spec, int(belief.particle_count), rng) @ vectors.T
        return particles, scenario
    std = configuration_to_array(belief.std, 'start.std')
    for axis, value in zip(('x', 'y', 'theta'), std):
        if value < 0.0:
            raise ProblemError(f'start.std.{axis}', f'must be >= 0, got {value}', 'INVALID_REQUEST')
    world = scenario.world
    if np.any(mean[:2] < world.bounds_min) or np.any(mean[:2] > world.bounds_max):
        raise ProblemError('start.mean', f'{mean[:2].tolist()} lies outside the world bounds '
                           f'{world.bounds_min.tolist()}..{world.bounds_max.tolist()}', 'INVALID_START')
    spec = BeliefSpec(mean, std, int(belief.particle_count), scenario.start.truncation)
    return None, scenario.with_start(spec)


def goal_from_message(goal: GoalRegionMsg, scenario: Scenario) -> Scenario:
    """Apply a request's goal region (unset: the scenario's).

    Raises:
        ProblemError: naming the bad field.
    """
    if goal_is_unset(goal):
        return scenario
    lower = configuration_to_array(goal.min, 'goal.min')
    upper = configuration_to_array(goal.max, 'goal.max')
    fraction = _finite(goal.fraction, 'goal.fraction')
    if not 0.0 <= fraction <= 1.0:
        raise ProblemError('goal.fraction', f'must be in [0, 1], got {fraction}', 'INVALID_REQUEST')
    for axis, low, high in zip(('x', 'y', 'theta'), lower, upper):
        if high < low:
            raise ProblemError(f'goal.max.{axis}', f'{high} is below goal.min.{axis} {low}', 'INVALID_GOAL')
    return scenario.with_goal(GoalRegion(lower, upper, fraction or scenario.goal.fraction))


def request_to_problem(request, default_scenario: str, default_planner: str, default_time_budget: float,
                       default_seed: int, default_particles: int, max_time_budget: float = MAX_TIME_BUDGET,
                       scenarios: dict[str, Scenario] | None = None) -> PlanRequest:
    """Validate a ``ComputePlan`` request (service or action goal) and translate it.

    Raises:
        ProblemError: with the error-constant name as ``code`` and the bad field named.
    """
    name = request.scenario or default_scenario
    try:
        if scenarios is not None and name in scenarios:
            scenario = scenarios[name]
        else:
            scenario = load_scenario(resolve_scenario_path(name))
            if scenarios is not None:
                scenarios[name] = scenario
    except ScenarioError as error:
        raise ProblemError('scenario', f'{name!r}: {error.reason}', 'UNKNOWN_SCENARIO') from error
    options = request.options
    planner = options.planner or default_planner
    if planner not in PLANNERS:
        raise ProblemError('options.planner', f'unknown planner {planner!r} (known: {", ".join(PLANNERS)})',
                           'UNKNOWN_PLANNER')
    time_budget = _finite(options.time_budget, 'options.time_budget')
    if time_budget < 0.0 or time_budget > max_time_budget:
        raise ProblemError('options.time_budget', f'must be in (0, {max_time_budget}] (0 = default), got '
                           f'{time_budget}', 'INVALID_REQUEST')
    gamma = _finite(options.gamma, 'options.gamma')
    if not 0.0 <= gamma <= 1.0:
        raise ProblemError('options.gamma', f'must be in (0, 1] (0 = default), got {gamma}', 'INVALID_REQUEST')
    if options.particle_count > MAX_PARTICLES:
        raise ProblemError('options.particle_count', f'at most {MAX_PARTICLES}, got {options.particle_count}',
                           'INVALID_REQUEST')
    seed = int(options.seed) if options.seed != 0 else default_seed
    if gamma > 0.0:
        scenario = scenario.with_planner(gamma=gamma)
    start, scenario = belief_to_start(request.start, scenario, seed)
    scenario = goal_from_message(request.goal, scenario)
    particle_count = (request.start.particle_count if not belief_is_unset(request.start) and start is None
                      else None)
    particle_count = particle_count or options.particle_count or default_particles or None
    if particle_count is not None and start is None:
        scenario = scenario.with_start(BeliefSpec(scenario.start.mean, scenario.start.std, int(particle_count),
                                                  scenario.start.truncation))
    return PlanRequest(scenario, planner, start, time_budget or default_time_budget, seed, particle_count)


# ---------------------------------------------------------------------- plans
def signature_to_message(signature: Signature) -> ContactSignature:
    """Core signature to message."""
    return ContactSignature(
        contacts=[SensedContactMsg(sensor=c.sensor, side=c.side, normal=_vector(c.normal)) for c in signature.contacts],
        travel=float('nan'), travel_bin=int(signature.travel_bin) + 1)


def signature_from_message(message: ContactSignature) -> Signature:
    """Message to core signature."""
    contacts = tuple(sorted((SensedContact(c.sensor, c.side, (c.normal.x, c.normal.y)) for c in message.contacts),
                            key=lambda c: c.key))
    return Signature(contacts, int(message.travel_bin) - 1)


def plan_to_message(plan: Plan, stamp=None, frame_id: str = WORLD_FRAME) -> ReactivePlan:
    """Core plan to ``ReactivePlan`` (lossless: particles included)."""
    message = ReactivePlan(planner=plan.planner, scenario=plan.scenario, root=plan.root,
                           proprioception=plan.proprioception, travel_resolution=float(plan.travel_resolution))
    message.header.frame_id = frame_id
    if stamp is not None:
        message.header.stamp = stamp
    stats = plan.statistics
    message.statistics = PlanStatistics(iterations=int(stats.get('iterations', 0)),
                                        tree_nodes=int(stats.get('tree_nodes', 0)), splits=int(stats.get('splits', 0)),
                                        merges=int(stats.get('merges', 0)),
                                        branch_points=int(stats.get('branch_points', 0)),
                                        planning_time=float(stats.get('planning_time', 0.0)))
    for node in plan.nodes:
        item = PlanNodeMsg(id=node.id, parent=node.parent, mean=array_to_configuration(node.mean),
                           covariance=[float(v) for v in node.covariance.ravel()],
                           particle_count=len(node.particles),
                           particles=[array_to_configuration(p) for p in node.particles],
                           expected_signature=signature_to_message(node.expected_signature),
                           children=list(node.children), is_branch_point=node.is_branch_point,
                           is_sibling=node.is_sibling, is_goal=node.is_goal, join=max(node.join, 0))
        if node.action is not None:
            motion = node.action.motion
            item.action = PlanAction(type=int(node.action.type), motion=array_to_configuration(motion),
                                     max_length=float(np.linalg.norm(motion[:2]) + abs(motion[2])))
        item.contact_state.pairs = [ContactPair(robot_surface=c.robot_surface, world_surface=c.world_surface,
                                                normal=_vector(c.normal)) for c in node.contact_state]
        message.nodes.append(item)
    return message


def plan_from_message(message: ReactivePlan) -> Plan:
    """``ReactivePlan`` to core plan.

    Raises:
        PlanFormatError: when the message is not a consistent plan.
    """
    nodes = []
    for item in message.nodes:
        action = None
        if item.parent >= 0:
            action = Action(ActionType(item.action.type), np.array([item.action.motion.x, item.action.motion.y,
                                                                    item.action.motion.theta]))
        particles = np.array([[p.x, p.y, p.theta] for p in item.particles]).reshape(-1, 3)
        if len(particles) == 0:
            particles = np.array([[item.mean.x, item.mean.y, item.mean.theta]])
        nodes.append(PlanNode(
            id=int(item.id), parent=int(item.parent), action=action, particles=particles,
            contact_state=tuple(ContactPairInfo(c.robot_surface, c.world_surface, (c.normal.x, c.normal.y))
                                for c in item.contact_state.pairs),
            expected_signature=signature_from_message(item.expected_signature), children=[int(c) for c in item.children],
            is_branch_point=bool(item.is_branch_point), is_sibling=bool(item.is_sibling), is_goal=bool(item.is_goal),
            join=int(item.join) if item.join > 0 else -1))
    stats = message.statistics
    plan = Plan(message.planner, message.scenario, nodes, int(message.root),
                {'iterations': stats.iterations, 'tree_nodes': stats.tree_nodes, 'splits': stats.splits,
                 'merges': stats.merges, 'branch_points': stats.branch_points,
                 'planning_time': stats.planning_time},
                bool(message.proprioception), float(message.travel_resolution) or 0.1)
    plan.validate()
    return plan


def statistics_to_message(statistics) -> PlanStatistics:
    """Planner statistics to message."""
    return PlanStatistics(iterations=statistics.iterations, tree_nodes=statistics.tree_nodes, splits=statistics.splits,
                          merges=statistics.merges, branch_points=statistics.branch_points,
                          planning_time=float(statistics.planning_time))
