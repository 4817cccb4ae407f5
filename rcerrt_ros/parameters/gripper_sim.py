"""
The gripper_sim node's parameters (ROS-free): the one place of their defaults, ranges and meanings.

A node started without its parameter file is a plain simulator on the wall clock (real time, no
``/clock``, no lockstep); ``config/gripper_sim.yaml`` sets what a launched system runs with.
"""

from __future__ import annotations

from dataclasses import dataclass

from rcerrt_ros.parameters.table import NodeTable, parameter
from rcerrt_ros.sim.physics import DEFAULT_PHYSICS, PRESETS


@dataclass(frozen=True)
class GripperSimParameters:
    """The gripper_sim node's parameters (see :mod:`rcerrt_ros.parameters.table`)."""

    scenario: str = parameter(
        'grasp', 'shipped scenario name (grasp, corner, slot) or a scenario YAML path')
    seed: int = parameter(
        0, 'seed of the start draws (successive resets: successive draws) and, through a '
        'spawned stream, of the sensor noise')
    start_pose: tuple[float, ...] = parameter(
        (), 'explicit start [x, y, theta] in world (floats); empty = draw from the belief; '
        'setting it teleports the gripper there', unit='m, m, rad', settable=True,
        details='Validated (finite, inside the bounds, collision-free); refused while an '
                'execution runs ([Start poses and resets](#start-poses-and-resets))')
    real_time_factor: float = parameter(
        1.0, 'simulated seconds per wall-clock second', low=0.01, high=50.0, settable=True,
        config=4.0, config_note='an execution (2.5 to 3.5 min simulated) in under a minute',
        details='A backlog above 0.25 s of wall time is dropped with a warning (the simulation '
                'then runs slower instead of bursting)')
    command_timeout: float = parameter(
        0.5, 'zero the command when no twist arrived for this long', unit='s, simulated',
        low=0.001, high=60.0, settable=True)
    wrench_rate: float = parameter(
        200.0, 'fingertip wrench messages, averaged over the 1 ms physics steps and rounded to '
        'whole steps', unit='Hz, simulated', low=100.0, high=1000.0)
    ground_truth_rate: float = parameter(
        50.0, '/gripper/ground_truth messages', unit='Hz, simulated', low=1.0, high=1000.0)
    marker_rate: float = parameter(
        10.0, '/gripper/markers (gripper outline, pads by force); 0 = none', unit='Hz, simulated',
        low=0.0, high=100.0)
    pad_force_full_scale: float = parameter(
        10.0, "pad force drawn red in /gripper/markers (the magnitude of the pad's latest wrench "
        'force; 0 N grey, half of it yellow)', unit='N', low=0.01, high=1000.0,
        details="A head-on contact at the executor's 0.1 m/s gives about 8 N")
    publish_clock: bool = parameter(
        False, 'publish /clock with the simulated time and stamp every message with it; the '
        'other nodes then run on it with use_sim_time', config=True,
        config_note='the launched nodes run on simulated time (config/executor.yaml)')
    clock_rate: float = parameter(
        200.0, '/clock messages, when published (the executor timers tick on it)',
        unit='Hz, simulated', low=10.0, high=1000.0)
    tick_period: float = parameter(
        0.005, 'period of the physics pacing timer (each tick takes the physics steps owed)',
        unit='s, wall clock', low=0.0005, high=0.05)
    lockstep: bool = parameter(
        False, 'with publish_clock: while twists keep coming (zero ones too), simulated time '
        'runs at most lockstep_lead past the arrival of the latest twist, so that the commanding '
        "node's clock and reaction time in simulated time stay bounded however loaded the machine "
        'is', config=True, config_note='load-independent reaction times of the executor',
        details='The simulation then runs slower than `real_time_factor`. Zero twists count too, '
                'so that the simulator does not run ahead while the executor settles or replans '
                '(its clock would then catch up in one burst, which it would read as motion '
                'without contact). The executor publishes a twist every control period while it '
                'runs a goal and nothing when idle: after `lockstep_timeout` without a twist the '
                'simulation runs free. A client that commands the gripper itself must keep '
                'sending twists, as the executor does')
    lockstep_lead: float = parameter(
        0.02, "see lockstep; more than the executor's control period (0.01 s)",
        unit='s, simulated', low=0.002, high=1.0)
    lockstep_timeout: float = parameter(
        1.0, 'lockstep waits this long for the next twist, then runs on (with a warning if the '
        'last twist was nonzero; command_timeout then applies)', unit='s, wall clock', low=0.01,
        high=60.0)
    physics: str = parameter(
        DEFAULT_PHYSICS, f'how the simulator behaves: a preset ({", ".join(PRESETS)}) with '
        'optional ,key=value overrides of tracking, friction, noise [N] and torque_noise [N m], '
        'e.g. rough,friction=0.4',
        details='Presets: `realistic` (damper tracking, friction 0.3, noise 0.05 N and 0.0025 N '
                "m: the default, not the planner's model), `model` (the planner's frictionless, "
                'noise-free damper: for diagnosis only), `friction` (damper, 0.3), `stiff` '
                '(joints, 0.1), `rough` (joints, 0.5, noise 0.1 N). Noise is added once per '
                'message ([Physics](core.md#physics))')
    bias: tuple[float, ...] = parameter(
        (0.0, 0.0, 0.0), 'sensor bias (fx [N], fy [N], tz [N m]), the same on every sensor')
    damping: float = parameter(
        0.0, "translational damping of the damper tracking; 0 = the scenario's gripper.damping, "
        "which the planner's model uses", unit='N s/m', low=0.0, high=10000.0)


GRIPPER_SIM_TABLE = NodeTable(
    node='gripper_sim', parameters=GripperSimParameters,
    config_header=(
        'Parameters of the gripper_sim node, written by `python -m rcerrt_ros.parameters '
        '--write`',
        'from rcerrt_ros/parameters/gripper_sim.py (docs/ros-interface.md).',
        '  ros2 run rcerrt_ros gripper_sim --ros-args --params-file config/gripper_sim.yaml'))
