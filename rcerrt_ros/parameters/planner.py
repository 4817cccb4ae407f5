"""
The planner node's parameters (ROS-free): the one place of their defaults, ranges and meanings.

The request defaults (planner, time budget, seed, particle count and the largest values a request
may ask for) are :class:`~rcerrt_ros.planning.request.RequestDefaults`'.
"""

from __future__ import annotations

from dataclasses import dataclass

from rcerrt_ros.parameters.table import NodeTable, parameter
from rcerrt_ros.planning.parallel import MAX_WORKERS
from rcerrt_ros.planning.request import RequestDefaults
from rcerrt_ros.planning.scenario import MAX_PARTICLES, WORLD_FRAME

#: Largest value of the ``max_particles`` parameter.
PARTICLE_LIMIT = 10 * MAX_PARTICLES
#: The one range [s] of both time-budget parameters, ``time_budget`` (the default) and
#: ``max_time_budget`` (the largest a request may ask for): a default the descriptor allows is then
#: refused only by the check that it does not exceed ``max_time_budget``, which names both.
TIME_BUDGET_RANGE = (0.01, 3600.0)
#: Largest seed (the request's seed field is uint64; numpy seeds take any non-negative int).
MAX_SEED = 2 ** 62

_DEFAULTS = RequestDefaults()


@dataclass(frozen=True)
class PlannerParameters:
    """The planner node's parameters (see :mod:`rcerrt_ros.parameters.table`)."""

    scenario: str = parameter(
        'grasp', 'default scenario: a shipped name (grasp, corner, slot) or a YAML path',
        settable=True)
    planner: str = parameter(_DEFAULTS.planner, 'default planner, rcerrt or cerrt',
                             settable=True)
    time_budget: float = parameter(
        _DEFAULTS.time_budget, "default planning time (a request's options.time_budget 0 selects "
        'it), at most max_time_budget', unit='s', low=TIME_BUDGET_RANGE[0],
        high=TIME_BUDGET_RANGE[1], settable=True,
        details='A larger one than `max_time_budget` is refused with a reason naming both; the '
                'two share one range')
    seed: int = parameter(
        _DEFAULTS.seed, "default seed (a request's options.seed 0 selects it)", low=0,
        high=MAX_SEED, settable=True)
    particle_count: int = parameter(
        _DEFAULTS.particle_count, "default particle count; 0 = the scenario's", low=0,
        high=PARTICLE_LIMIT, settable=True)
    max_time_budget: float = parameter(
        _DEFAULTS.max_time_budget, 'largest time budget a request may ask for (larger: '
        'INVALID_REQUEST)', unit='s', low=TIME_BUDGET_RANGE[0], high=TIME_BUDGET_RANGE[1],
        settable=True)
    max_particles: int = parameter(
        _DEFAULTS.max_particles, 'largest particle count a request may ask for, sampled '
        '(start.particle_count, options.particle_count) or explicit (start.particles); larger: '
        'INVALID_REQUEST', low=1, high=PARTICLE_LIMIT, settable=True)
    execute_action: str = parameter(
        '/executor/execute_plan', "the executor's ExecutePlan action, for execute: true")
    execute_timeout: float = parameter(
        5.0, "wait for the executor's action server, and for its answer to each of up to three "
        'goal requests; an executing action goal fails when the executor is gone from the graph '
        'this long', unit='s', low=0.1, high=120.0, settable=True)
    frame_id: str = parameter(
        WORLD_FRAME, 'frame of published plans and markers; keep world, the fixed frame of '
        'gripper_sim and of config/rcerrt.rviz (the executor draws a plan in its header frame)',
        settable=True)
    publish_tree: bool = parameter(
        False, 'also draw the whole search tree in /rcerrt/markers', settable=True)
    workers: int = parameter(
        1, 'racing planner instances in separate processes; the one that solves in the fewest '
        'iterations wins, so a seed still gives one plan', low=1, high=MAX_WORKERS,
        settable=True,
        details="`2` uses both cores of a 2-core machine, but then a seed's plan differs from the "
                'single-instance one whenever instance 1 wins')


PLANNER_TABLE = NodeTable(
    node='planner', parameters=PlannerParameters,
    config_header=(
        'Parameters of the planner node, written by `python -m rcerrt_ros.parameters --write`',
        'from rcerrt_ros/parameters/planner.py (docs/ros-interface.md).',
        '  ros2 run rcerrt_ros planner --ros-args --params-file config/planner.yaml'))
