"""
Execute a plan in-process: pymunk gripper + contact event detector + :class:`PlanExecutor`, no ROS.

:func:`execute_in_simulation` runs the three pieces the ROS nodes run, in one loop and as fast as
possible: :class:`~rcerrt_ros.sim.gripper_world.GripperWorld` (``'damper'`` tracking by default,
1 kHz), a :class:`~rcerrt_ros.execution.events.ContactEventDetector` fed with the wrenches of every
physics step, and the executor updated at ``control_rate`` (200 Hz by default). The executor only
sees the sensed contacts; ground truth (the true pose) goes into the
:class:`~rcerrt_ros.execution.trace.ExecutionTrace` and the evaluation of the result only.

Motion noise: the scenario's ``motion_noise.std`` is CERRT's relative model, drawn once per
primitive: every twist of primitive ``k`` is sent as ``twist * (1 + n_k)`` with
``n_k ~ N(0, diag(std^2))`` (seeded by the trial's seed). The executor's dead reckoning does not
know ``n_k``. With the default scenario the noise is zero, as in the paper's experiment.

Model agreement over the executed actions (``ExecutionOptions(check_agreement=True)``): for
every primitive, the planner's :class:`~rcerrt_ros.planning.forward_model.ForwardSimulator` is run
afterwards from the true pose at the primitive's start with the same action and noise, and its
predicted signature is compared with what the executor sensed (:attr:`ExecutionResult.agreement`).

Replanning (``max_replans > 0``): when a signature after a primitive matches no branch, the gripper
stops and :mod:`rcerrt_ros.execution.replan` builds a belief consistent with the sensed event and
plans from it with the plan's planner, in-process (the simulated time stands still meanwhile); the
new plan is executed from where the gripper is. The trace records every replan.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
import logging
import math
import time
from typing import Any

import numpy as np
from rcerrt_ros.exceptions import ProblemError
from rcerrt_ros.execution.events import ContactEvent, ContactEventDetector, SensedContacts
from rcerrt_ros.execution.executor import (ExecutionErrorCode, ExecutionState, ExecutorConfig,
                                           PlanExecutor, PrimitiveController, PrimitivePhase,
                                           PrimitiveResult)
from rcerrt_ros.execution.log import EventKind, TraceRecorder
from rcerrt_ros.execution.replan import (answer_in_process, ReplanningExecutor, ReplanRecord,
                                         ReplanSettings)
from rcerrt_ros.execution.trace import ExecutionTrace
from rcerrt_ros.planning.belief import sample_start_particles
from rcerrt_ros.planning.contact import ContactModel
from rcerrt_ros.planning.forward_model import Action, ForwardSimulator
from rcerrt_ros.planning.geometry import wrap_angle
from rcerrt_ros.planning.observation import ObservationModel
from rcerrt_ros.planning.plan import Plan
from rcerrt_ros.planning.scenario import Scenario
from rcerrt_ros.sim.gripper_world import GripperWorld
from rcerrt_ros.sim.physics import parse_physics, PhysicsSettings

_LOG = logging.getLogger(__name__)


def sample_true_start(scenario: Scenario, rng: np.random.Generator,
                      model: ContactModel | None = None) -> np.ndarray:
    """
    Draw a true start from the scenario's start belief (not from a planner's particles).

    The distribution of the planner's particles: a Gaussian truncated at ``start.truncation``
    standard deviations per axis, collision-free samples only (the planner's contact geometry).

    Args:
        scenario: The scenario.
        rng: Random generator (seed it for a reproducible start).
        model: The scenario's contact model, to avoid rebuilding it.

    Returns:
        ``(x, y, theta)``, theta wrapped to ``[-pi, pi)``.

    Raises:
        ProblemError: (``INVALID_START``) when the belief lies (mostly) in collision.
    """
    model = model if model is not None else ContactModel(scenario)
    return sample_start_particles(model, scenario.start, rng, count=1)[0].copy()


class SimulatedGripper:
    """
    The simulated gripper and the contact detector fed from its wrenches, stepped together.

    Args:
        scenario: The scenario.
        dt: Physics step [s].
        tracking: ``'damper'`` (default; the planner's model) or ``'joints'``.
        friction: Gripper friction (None: the tracking mode's default, 0 for ``'damper'``).
        sensor_noise: Sensor noise std ``(fx, fy, tz)``.
        seed: Seed of the sensor noise.
        detector_options: Keyword arguments of :class:`ContactEventDetector` (thresholds,
            debounce).
        world_options: Further keyword arguments of :class:`GripperWorld` (e.g. ``damping``).
        sensor_period: Period [s] of the wrench samples the detector gets (each the average over
            its period); 0 for every physics step. The ROS gripper_sim publishes at 200 Hz (0.005
            s).
        latency: One-way transport delay [s] of the wrench samples to the detector and of the
            twists to the gripper, as through a middleware; 0 for none. With ``sensor_period`` it
            lets the node setting (stream rate, debounce, DDS) be reproduced in-process.

    Raises:
        ProblemError: when ``sensor_period`` or ``latency`` is negative.
    """

    def __init__(self, scenario: Scenario, dt: float = 1e-3, tracking: str = 'damper',
                 friction: float | None = None, sensor_noise: Sequence[float] = (0.0, 0.0, 0.0),
                 seed: int = 0, detector_options: dict[str, Any] | None = None,
                 world_options: dict[str, Any] | None = None,
                 sensor_period: float = 0.0, latency: float = 0.0) -> None:
        for name, value in (('sensor_period', sensor_period), ('latency', latency)):
            if not value >= 0.0:
                raise ProblemError(name, f'must be >= 0, got {value}')
        self.world = GripperWorld(scenario, dt=dt, friction=friction, tracking=tracking,
                                  noise_std=sensor_noise,
                                  seed=seed, **(world_options or {}))
        options = {'observation': ObservationModel.from_settings(scenario.planner),
                   **(detector_options or {})}
        self.detector = ContactEventDetector(scenario.gripper.sensors, **options)
        # Noise- and bias-free readings are the true wrenches (cheaper to read).
        self._noisy = bool(np.any(self.world.noise_std > 0.0)) or 'bias' in (world_options or {})
        self._steps = 0
        self._sample_every = max(1, int(round(sensor_period / dt))) if sensor_period > 0.0 else 1
        self.latency = float(latency)
        # Samples and twists on their way: (delivery time, payload).
        self._samples: deque[tuple[float, float, dict]] = deque()
        self._twists: deque[tuple[float, tuple[float, float, float]]] = deque()

    @property
    def time(self) -> float:
        """Return the simulated time [s]."""
        return self.world.time

    def reset(self, pose: Sequence[float]) -> None:
        """
        Put the gripper at ``pose`` and clear the detector.

        There is no collision check: a contact pose is allowed.
        """
        self.world.reset(pose, check_collision=False)
        self.detector.reset()
        self._samples.clear()
        self._twists.clear()

    def sensed(self) -> SensedContacts:
        """Return the detector's current contacts."""
        return self.detector.current()

    def advance(self, twist: np.ndarray, steps: int, poses: list[list[float]] | None = None,
                sample_every: int = 0,
                wrenches: dict[str, list[list[float]]]
                | None = None) -> list[tuple[ContactEvent, np.ndarray]]:
        """
        Command ``twist`` and step ``steps`` times, feeding every step's wrenches to the detector.

        Args:
            twist: ``(vx, vy, omega)`` world frame.
            steps: Physics steps.
            poses: When given, ``[t, x, y, theta]`` rows are appended every ``sample_every`` steps
                (counted over the gripper's lifetime).
            sample_every: Sampling interval in steps (0: never).
            wrenches: When given (with ``poses``), ``[t, fx, fy, tz]`` rows of each sensor's true
                wrench (sensor frame, the last step's) are appended per sensor name with every pose
                row.

        Returns:
            The contact events, each with the true pose at the step that completed it.
        """
        world, detector = self.world, self.detector
        command = (float(twist[0]), float(twist[1]), float(twist[2]))
        if self.latency > 0.0:
            self._twists.append((world.time + self.latency, command))
        else:
            world.set_command(*command)
        if self._sample_every > 1:
            read = world.average_wrenches      # a slower sensor reports its period's average
        else:
            read = world.wrenches if self._noisy else world.true_wrenches
        events: list[tuple[ContactEvent, np.ndarray]] = []
        for _ in range(steps):
            while self._twists and self._twists[0][0] <= world.time + 1e-12:
                world.set_command(*self._twists.popleft()[1])
            world.step()
            self._steps += 1
            stamp = world.time
            if self._steps % self._sample_every == 0:
                # Without latency a sample is delivered at once, by the loop below.
                self._samples.append((stamp + self.latency, stamp, read()))
            while self._samples and self._samples[0][0] <= stamp + 1e-12:
                _, measured, readings = self._samples.popleft()
                for name, wrench in readings.items():
                    for event in detector.update(name, wrench.force, wrench.torque, measured):
                        events.append((event, world.pose()))
            if poses is not None and sample_every and self._steps % sample_every == 0:
                pose = world.pose()
                poses.append([stamp, float(pose[0]), float(pose[1]), float(pose[2])])
                if wrenches is not None:
                    for name, wrench in world.true_wrenches().items():
                        wrenches.setdefault(name, []).append(
                            [stamp, float(wrench.force[0]), float(wrench.force[1]),
                             float(wrench.torque)])
        return events

    def execute_primitive(self, action: Action, start_keys: frozenset[str], config: ExecutorConfig,
                          control_rate: float = 200.0) -> SimulatedPrimitive:
        """
        Run one primitive from the current pose with the executor's termination rules.

        Args:
            action: The primitive.
            start_keys: Keys believed in contact at the start.
            config: Executor parameters.
            control_rate: Controller update rate [Hz].

        Returns:
            The :class:`SimulatedPrimitive`.
        """
        steps = max(1, int(round(1.0 / (control_rate * self.world.dt))))
        controller = PrimitiveController(action, start_keys, config, self.time)
        deadline = (self.time + controller.nominal_duration * config.timeout_factor
                    + config.timeout_margin)
        stop_pose = None
        touching: frozenset[str] = frozenset()
        pads = set(self.world.sensor_names)
        while not controller.done and self.time <= deadline:
            twist = controller.update(self.time, self.sensed())
            if stop_pose is None and controller.phase is not PrimitivePhase.MOVING:
                stop_pose = self.world.pose()
                touching = frozenset(shape for shape,
                                     _ in self.world.true_contacts() if shape in pads)
            if controller.done:
                break
            self.advance(twist.as_array(), steps)
        self.world.set_command(0.0, 0.0, 0.0)
        self._twists.clear()
        end = self.world.pose()
        return SimulatedPrimitive(controller.result, end if stop_pose is None else stop_pose, end,
                                  touching,
                                  not controller.done)


@dataclass(frozen=True)
class SimulatedPrimitive:
    """
    One primitive run in the simulator by :meth:`SimulatedGripper.execute_primitive`.

    Attributes:
        result: What the controller read (keys, normals, travel, stop reason).
        stop_pose: True pose when the motion stopped.
        end_pose: True pose when the signature was read.
        touching: Ground truth: the sensor pads that touched the world in the step the motion
            stopped.
        timed_out: The primitive did not finish within its timeout.
    """

    result: PrimitiveResult | None
    stop_pose: np.ndarray
    end_pose: np.ndarray
    touching: frozenset[str]
    timed_out: bool


@dataclass(frozen=True)
class ExecutedPrimitive:
    """
    One primitive of an execution, with the planner's prediction from the true start pose.

    Attributes:
        node: Plan node it left.
        action: The primitive.
        noise: Relative motion noise applied to its twists.
        start_pose: True pose at its start.
        end_pose: True pose when its signature was read.
        start_keys: Keys the executor believed in contact at its start.
        sensed: Keys the executor read at its end.
        predicted: Keys the planner's model predicts from ``start_pose`` (empty until computed).
        predicted_end: The model's end configuration.
    """

    node: int
    action: Action
    noise: np.ndarray
    start_pose: np.ndarray
    end_pose: np.ndarray
    start_keys: frozenset[str]
    sensed: frozenset[str]
    predicted: frozenset[str] = frozenset()
    predicted_end: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))

    @property
    def agrees(self) -> bool:
        """Whether the sensed and the predicted keys are equal."""
        return self.sensed == self.predicted


@dataclass
class ExecutionResult:
    """
    The outcome of :func:`execute_in_simulation`.

    Attributes:
        success: The executor succeeded and the true final pose is in the scenario's goal.
        in_goal: The true final pose is in the goal region (evaluation only).
        state: Final executor state.
        error_code: Executor error code.
        error_msg: Executor error message.
        true_start: The true start pose.
        final_pose: The true final pose.
        pose_error: ``final_pose - goal centre`` (theta wrapped).
        position_error: Norm of the x, y part of ``pose_error`` [m].
        branches_taken: The executor's branch decisions, readable.
        visited_nodes: Plan nodes reached, in order.
        trace: Ground-truth record.
        wall_time: Wall-clock seconds of the run.
        sim_time: Simulated seconds.
        events_text: The executor's structured log as readable lines (every plan's, with the
            replans).
        primitives: Every primitive executed (with the model's prediction when checked).
        replans: Every replan, successful or not.
        plans: The plans executed: the original, then one per successful replan (``visited_nodes``
            and ``branches_taken`` run through them in order).
    """

    success: bool
    in_goal: bool
    state: ExecutionState
    error_code: ExecutionErrorCode
    error_msg: str
    true_start: np.ndarray
    final_pose: np.ndarray
    pose_error: np.ndarray
    position_error: float
    branches_taken: list[str]
    visited_nodes: list[int]
    trace: ExecutionTrace
    wall_time: float
    sim_time: float
    events_text: str
    primitives: list[ExecutedPrimitive]
    replans: list[ReplanRecord] = field(default_factory=list)
    plans: list[Plan] = field(default_factory=list)

    @property
    def agreement(self) -> float:
        """
        Fraction of executed primitives whose sensed signature equals the model's.

        NaN if none.
        """
        checked = [p for p in self.primitives if not np.isnan(p.predicted_end[0])]
        if not checked:
            return math.nan
        return sum(p.agrees for p in checked) / len(checked)


def _check_replan_budget(max_replans: int, time_budget: float | None,
                         iterations: int | None) -> None:
    """
    Validate the replanning options of :class:`ExecutionOptions`.

    Raises:
        ProblemError: naming the offending option; a replan needs at least one budget.
    """
    if max_replans < 0:
        raise ProblemError('max_replans', f'must be >= 0, got {max_replans!r}')
    if not max_replans:
        return
    if time_budget is not None and not (math.isfinite(time_budget) and time_budget > 0.0):
        raise ProblemError('replan_time_budget',
                           f'must be a finite number > 0 or None, got {time_budget!r}')
    if iterations is not None and iterations < 1:
        raise ProblemError('replan_iterations', f'must be >= 1 or None, got {iterations!r}')
    if time_budget is None and iterations is None:
        raise ProblemError('replan_time_budget',
                           'a replan needs a time budget or replan_iterations')


def _default_sim_time(plan: Plan, config: ExecutorConfig) -> float:
    """Return an upper bound on the simulated time of any path through the plan."""
    total = 0.0
    for node in plan.nodes:
        if node.action is not None:
            total += (config.length(node.action.motion) / config.speed
                      + config.settle_time) * config.timeout_factor
            total += config.timeout_margin
    return total + 10.0


@dataclass(frozen=True)
class ExecutionOptions:
    """
    How :func:`execute_in_simulation` runs a plan: the executor, the simulator, replanning.

    Attributes:
        config: Executor parameters (None: :meth:`ExecutorConfig.from_scenario`).
        control_rate: Executor update rate [Hz]; a whole number of physics steps per update.
        dt: Physics step [s].
        trace_rate: Rate of the true poses in the trace [Hz].
        physics: How the simulator behaves: a :class:`~rcerrt_ros.sim.physics.PhysicsSettings` or
            its text (``rough``, ``realistic,friction=0.5``); None for the default, ``realistic``
            (friction, noise: not the planner's model; ``model`` reproduces that).
        motion_noise: Relative motion noise std per axis (None: the scenario's).
        detector_options: Keyword arguments of :class:`ContactEventDetector`.
        world_options: Further keyword arguments of :class:`GripperWorld`.
        max_sim_time: Simulated-time limit [s] of the whole execution (None: a bound derived from
            each plan, counted from its start); reaching it fails the execution with ``TIMEOUT``.
        check_agreement: Also predict each executed primitive's signature with the planner's model.
        sensor_period: Wrench sample period [s] of the detector (0: every physics step); see
            :class:`SimulatedGripper`.
        latency: One-way delay [s] of wrenches and twists, as through a middleware (0: none).
        max_replans: Replans allowed (0: none, the executor's ``NO_MATCHING_BRANCH`` ends the
            execution). On a signature after a primitive that matches no branch, the gripper stops,
            :func:`~rcerrt_ros.execution.replan.replan_in_process` builds a belief consistent with
            it and plans from there with the plan's planner (no simulated time passes), and the new
            plan is executed from where the gripper stands. A failed replan ends the execution with
            ``REPLAN_FAILED``. Until the first replan the execution is the same as without.
        replan_time_budget: Planning time of one replan [s, wall clock]; None for no time limit.
        replan_iterations: Planning iterations of one replan at most; None for no limit. With
            no time limit the replans, like the executions, are the same under any load.
        replan_settings: How the replanning belief is re-sampled (None: the defaults).

    Raises:
        ProblemError: for a bad rate or replanning option, naming it.
    """

    config: ExecutorConfig | None = None
    control_rate: float = 200.0
    dt: float = 1e-3
    trace_rate: float = 50.0
    physics: PhysicsSettings | str | None = None
    motion_noise: Sequence[float] | None = None
    detector_options: dict[str, Any] | None = None
    world_options: dict[str, Any] | None = None
    max_sim_time: float | None = None
    check_agreement: bool = False
    sensor_period: float = 0.0
    latency: float = 0.0
    max_replans: int = 0
    replan_time_budget: float | None = 20.0
    replan_iterations: int | None = None
    replan_settings: ReplanSettings | None = None

    def __post_init__(self) -> None:
        if not math.isfinite(self.control_rate) or self.control_rate <= 0.0:
            raise ProblemError('control_rate',
                               f'must be a finite number > 0, got {self.control_rate!r}')
        _check_replan_budget(self.max_replans, self.replan_time_budget, self.replan_iterations)


def execute_in_simulation(plan: Plan, scenario: Scenario, true_start: Sequence[float], seed: int,
                          options: ExecutionOptions | None = None) -> ExecutionResult:
    """
    Execute ``plan`` from ``true_start`` in the pymunk simulator with the ROS-free executor.

    Args:
        plan: The plan.
        scenario: The scenario the plan was made for (world, gripper, goal, motion noise).
        true_start: The true start pose (e.g. from :func:`sample_true_start`).
        seed: Seed of the trial's motion noise and sensor noise.
        options: How to run it (None: the defaults of :class:`ExecutionOptions`).

    Returns:
        The :class:`ExecutionResult`.

    Raises:
        ProblemError: for a bad start pose.
    """
    run = _InProcessRun(plan, scenario, true_start, seed, options or ExecutionOptions())
    while run.executor.state is ExecutionState.EXECUTING and run.step():
        pass
    return run.result()


class _InProcessRun:
    """
    The state of one :func:`execute_in_simulation`: the simulated gripper, the executor, the trace.

    Each :meth:`step` is one executor update and the physics steps up to the next.
    """

    def __init__(self, plan: Plan, scenario: Scenario, true_start: Sequence[float], seed: int,
                 options: ExecutionOptions) -> None:
        self.wall_start = time.perf_counter()
        self.options, self.scenario = options, scenario
        self.config = (options.config if options.config is not None
                       else ExecutorConfig.from_scenario(scenario))
        dt = options.dt
        self.steps_per_update = max(1, int(round(1.0 / (options.control_rate * dt))))
        self.steps_per_sample = max(1, int(round(1.0 / (options.trace_rate * dt))))
        self.start = np.asarray(true_start, dtype=float).reshape(-1)
        if self.start.size != 3 or not np.all(np.isfinite(self.start)):
            raise ProblemError('true_start', f'expected 3 finite numbers, got {true_start!r}',
                               'INVALID_START')
        if plan.scenario != scenario.name:
            _LOG.warning('plan was made for scenario %r, executing in %r', plan.scenario,
                         scenario.name)
        self.noise_std = np.asarray(scenario.motion_noise if options.motion_noise is None
                                    else options.motion_noise, dtype=float)
        self.rng = np.random.default_rng(seed)
        self.limit = (_default_sim_time(plan, self.config) if options.max_sim_time is None
                      else float(options.max_sim_time))
        self.physics = parse_physics(options.physics)
        self.gripper = SimulatedGripper(
            scenario, dt=dt, tracking=self.physics.tracking, friction=self.physics.friction,
            sensor_noise=self.physics.noise_std, seed=seed,
            detector_options=options.detector_options, world_options=options.world_options,
            sensor_period=options.sensor_period, latency=options.latency)
        self.gripper.reset(self.start)
        self.world = self.gripper.world
        self.trace = ExecutionTrace(scenario=scenario.name, planner=plan.planner, seed=int(seed),
                                    true_start=[float(v) for v in self.start],
                                    goal={'min': [float(v) for v in scenario.goal.lower],
                                          'max': [float(v) for v in scenario.goal.upper]},
                                    sample_rate=1.0 / (self.steps_per_sample * dt))
        self.executor = ReplanningExecutor(plan, self.config, scenario, options.max_replans,
                                           seed=seed, settings=options.replan_settings)
        self.executor.start(self.world.time)
        self.segments: list[_Segment] = []
        self.factor = np.ones(3)
        self.last_twist: tuple[float, ...] | None = None
        self.last_applied: tuple[float, ...] | None = None
        self.trace.poses.append([self.world.time, *[float(v) for v in self.world.pose()]])

    def step(self) -> bool:
        """Run one executor update and the physics up to the next; False when the run ends."""
        world, executor = self.world, self.executor
        if world.time >= self.limit:
            executor.abort(world.time, ExecutionErrorCode.TIMEOUT,
                           f'execution exceeded {self.limit:.1f} s of simulated time')
            return False
        twist = executor.update(world.time, self.gripper.sensed())
        _absorb_executor_events(executor, self.segments, world, self.trace, self.rng,
                                self.noise_std)
        if executor.request is not None:
            self._replan()
            return True
        records = self.segments[-1].records
        self.factor = records[-1]['factor'] if records else self.factor
        applied = self._record_twist(twist.as_array())
        if executor.state is not ExecutionState.EXECUTING:
            return False
        for event, pose in self.gripper.advance(applied, self.steps_per_update, self.trace.poses,
                                                self.steps_per_sample, self.trace.wrenches):
            self.trace.contact_events.append({
                't': event.stamp, 'sensor': event.sensor, 'side': event.side,
                'normal': [float(v) for v in event.normal], 'force': event.force,
                'in_contact': event.in_contact, 'pose': [float(v) for v in pose]})
        return True

    def _replan(self) -> None:
        """
        Answer the executor's request for a plan in this process.

        The gripper stands still (zero twist) while the planner runs; it takes no simulated time,
        and the new plan starts at once.
        """
        world, options = self.world, self.options
        world.set_command(0.0, 0.0, 0.0)
        record = answer_in_process(self.executor, options.replan_time_budget, world.time,
                                   options.replan_iterations)
        self.trace.replans.append(dict(record.to_dict(), pose=[float(v) for v in world.pose()]))
        if options.max_sim_time is None:
            self.limit = world.time + _default_sim_time(self.executor.plan, self.config)

    def _record_twist(self, command: np.ndarray) -> np.ndarray:
        """Record the commanded twist and the one applied (scaled by the motion noise)."""
        applied = command * self.factor
        key = tuple(command)
        if key != self.last_twist:
            self.trace.twists.append([self.world.time, *[float(v) for v in command]])
            self.last_twist = key
        if tuple(applied) != self.last_applied:
            self.trace.applied_twists.append([self.world.time, *[float(v) for v in applied]])
            self.last_applied = tuple(applied)
        return applied

    def result(self) -> ExecutionResult:
        """Stop the gripper, close the trace and return the outcome."""
        world, executor, trace = self.world, self.executor, self.trace
        world.set_command(0.0, 0.0, 0.0)
        for twists in (trace.twists, trace.applied_twists):
            if twists and any(twists[-1][1:]):
                twists.append([world.time, 0.0, 0.0, 0.0])
        final = world.pose()
        if trace.poses[-1][0] != world.time:
            trace.poses.append([world.time, *[float(v) for v in final]])
        executed = [primitive for segment in self.segments
                    for primitive in _executed_primitives(segment, self.scenario, self.config,
                                                          self.options.check_agreement)]
        goal = self.scenario.goal
        in_goal = bool(goal.contains(final[None, :])[0])
        error = final - goal.center
        error[2] = float(wrap_angle(error[2]))
        success = in_goal and executor.state is ExecutionState.SUCCEEDED
        wall = time.perf_counter() - self.wall_start
        trace.executor_log = _tagged_log(executor)
        trace.outcome = {'success': success, 'in_goal': in_goal, 'state': executor.state.value,
                         'error_code': int(executor.error_code),
                         'error_name': executor.error_code.name,
                         'error_msg': executor.error_msg,
                         'final_pose': [float(v) for v in final],
                         'pose_error': [float(v) for v in error],
                         'visited_nodes': executor.visited_nodes,
                         'branches_taken': executor.branches_taken,
                         'replans': len(executor.records), 'sim_time': world.time,
                         'wall_time': wall, 'physics': self.physics.spec}
        _LOG.info('execution from %s: %s (%s) in %.1f s simulated, %.2f s wall, %d replan(s); '
                  'final pose error %s', np.round(self.start, 3).tolist(),
                  'success' if success else 'failure', executor.state.value, world.time, wall,
                  len(executor.records), np.round(error, 3).tolist())
        return ExecutionResult(
            success=success, in_goal=in_goal, state=executor.state,
            error_code=executor.error_code, error_msg=executor.error_msg, true_start=self.start,
            final_pose=final, pose_error=error, position_error=float(np.linalg.norm(error[:2])),
            branches_taken=executor.branches_taken, visited_nodes=executor.visited_nodes,
            trace=trace, wall_time=wall, sim_time=world.time,
            events_text=executor.describe_events(), primitives=executed,
            replans=list(executor.records), plans=[e.plan for e in executor.executors])


@dataclass
class _Segment:
    """
    One plan's executor in an execution and its primitive records.

    The original plan's, then one per replan.
    """

    executor: PlanExecutor
    records: list[dict[str, Any]] = field(default_factory=list)
    seen: int = 0


def _tagged_log(executor: ReplanningExecutor) -> list[dict[str, Any]]:
    """
    Return the executor's log as dicts.

    Each with the index of the plan it belongs to (``plan``).
    """
    log, plan = [], 0
    for event in executor.events:
        if event.kind is EventKind.REPLANNED:
            plan += 1
        log.append(dict(event.to_dict(), plan=plan))
    return log


def _absorb_executor_events(executor: ReplanningExecutor, segments: list[_Segment],
                            world: GripperWorld, trace: ExecutionTrace, rng: np.random.Generator,
                            noise_std: np.ndarray) -> None:
    """Copy the new actions and branch choices of every plan's executor, with the true pose."""
    pose = [float(v) for v in world.pose()]
    recorder = TraceRecorder(trace.actions, trace.branch_decisions)
    for plan_index, plan_executor in enumerate(executor.executors):
        if plan_index == len(segments):
            segments.append(_Segment(plan_executor))
        segment = segments[plan_index]
        primitives = segment.records
        for event in plan_executor.events[segment.seen:]:
            recorder.record(event, pose, plan_index)
            if event.kind is EventKind.ACTION:
                noise = rng.standard_normal(3) * noise_std if np.any(noise_std
                                                                     > 0.0) else np.zeros(3)
                primitives.append({'node': event.node, 'start_pose': np.array(pose),
                                   'factor': 1.0 + noise, 'noise': noise,
                                   'start_keys': frozenset(event.payload.start_keys)})
            elif event.kind is EventKind.SIGNATURE and primitives:
                primitives[-1]['end_pose'] = np.array(pose)
                primitives[-1]['sensed'] = frozenset(event.payload.keys)
        segment.seen = len(plan_executor.events)


def _executed_primitives(segment: _Segment, scenario: Scenario, config: ExecutorConfig,
                         check: bool) -> list[ExecutedPrimitive]:
    """
    Return the finished primitives.

    With ``check``, each with the planner's predicted signature from the true start pose.
    """
    executor, records = segment.executor, segment.records
    model = ContactModel(scenario) if check else None
    simulator = ForwardSimulator.for_scenario(model) if model is not None else None
    result = []
    for record, done in zip(records, executor.primitive_results):
        node = executor.plan.nodes[record['node']]
        action = executor.plan.nodes[node.children[0]].action
        predicted: frozenset[str] = frozenset()
        predicted_end = np.full(3, np.nan)
        if simulator is not None:
            noise = record['noise'][None, :] if np.any(record['noise'] != 0.0) else None
            start_sensed = np.array([surface in record['start_keys']
                                     for surface in model.robot_surfaces])
            outcome = simulator.simulate(record['start_pose'][None, :], action, noise,
                                         start_sensed)
            predicted = frozenset(model.robot_surfaces[i]
                                  for i in np.nonzero(outcome.sensed[0])[0])
            predicted_end = outcome.configs[0].copy()
        result.append(ExecutedPrimitive(node=node.id, action=action, noise=record['noise'],
                                        start_pose=record['start_pose'],
                                        end_pose=record.get('end_pose', record['start_pose']),
                                        start_keys=record['start_keys'], sensed=done.keys,
                                        predicted=predicted,
                                        predicted_end=predicted_end))
    return result
