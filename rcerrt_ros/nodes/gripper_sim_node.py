"""
The simulated gripper node: a pymunk world of a scenario with fingertip force-torque sensors.

A thin translator around :class:`rcerrt_ros.sim.gripper_world.GripperWorld`: twists in, wrenches,
ground truth and (optionally) the simulated clock out. All physics lives in the ROS-free core.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import math
import threading
import time

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import PoseStamped, Twist, WrenchStamped
import numpy as np
from rcerrt_ros.exceptions import ProblemError, RcerrtError
from rcerrt_ros.nodes import LATCHED, spin_node
from rcerrt_ros.nodes.frames import gripper_transform, sensor_transforms, transform_message
from rcerrt_ros.nodes.markers import gripper_markers
from rcerrt_ros.nodes.parameters import declare_table
from rcerrt_ros.parameters.gripper_sim import GRIPPER_SIM_TABLE, GripperSimParameters
from rcerrt_ros.parameters.table import docstring_section
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path, WORLD_FRAME
from rcerrt_ros.sim.gripper_world import GripperWorld, Wrench
from rcerrt_ros.sim.physics import parse_physics
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

try:  # part of every ROS install; absent where only the PyPI wheels are installed
    from tf2_msgs.msg import TFMessage
except ImportError:
    TFMessage = None

#: QoS of ``/tf_static``: latched (transient local, depth 1), as tf2_ros's static broadcaster.
TF_STATIC_QOS = LATCHED
#: QoS of ``/tf``: reliable, depth 100, as tf2_ros's broadcaster.
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                    history=HistoryPolicy.KEEP_LAST)

#: The fixed physics step [s] (1 kHz).
PHYSICS_DT = 1e-3
#: Longest backlog of physics steps the pacing catches up on [s of wall time]; beyond it the
#: simulation slows down (and says so) instead of bursting.
MAX_BACKLOG_WALL = 0.25


def _steps_per_period(rate: float) -> int:
    """
    Whole physics steps between two publications at ``rate`` [Hz] of simulated time.

    0 Hz: never.
    """
    if rate <= 0.0:
        return 0
    return max(1, int(round(1.0 / (rate * PHYSICS_DT))))


def _time_msg(seconds: float) -> TimeMsg:
    """Seconds to ``builtin_interfaces/Time``."""
    nanoseconds = int(round(seconds * 1e9))
    return TimeMsg(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def start_pose_problem(pose: Sequence[float], bounds_min: Sequence[float],
                       bounds_max: Sequence[float],
                       collides: Callable[[Sequence[float]], bool]) -> str:
    """
    Why ``pose`` cannot be a start pose of the gripper, or an empty string when it can.

    The rules of a ComputePlan start: three finite numbers, the gripper frame's position inside the
    world's bounds, and no penetration of the world.

    Args:
        pose: ``[x, y, theta]`` [m, m, rad].
        bounds_min: Lower ``(x, y)`` corner of the world.
        bounds_max: Upper ``(x, y)`` corner of the world.
        collides: Whether the gripper at a pose penetrates the world.
    """
    values = list(pose)
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        return f'expected 3 finite numbers [x, y, theta], got {values}'
    for index, axis in enumerate('xy'):
        if not bounds_min[index] <= values[index] <= bounds_max[index]:
            return (f'{values} lies outside the world: {axis} = {values[index]} is not in '
                    f'{bounds_min[index]}..{bounds_max[index]}')
    if collides(values):
        return f'{values} is in collision with the world'
    return ''


class GripperSimNode(Node):
    """
    Simulates the planar gripper of a scenario in pymunk and publishes its fingertip wrenches.

    Physics runs at a fixed 1 kHz step, paced against the wall clock (a steady-clock timer) at
    ``real_time_factor`` times real time: each timer tick takes the physics steps owed since the
    last one (several per tick when faster than real time). A backlog longer than 0.25 s of wall
    time is dropped with a warning (the simulation then runs slower than asked instead of
    bursting). :func:`main` spins a SingleThreadedExecutor: twists and resets are handled between
    ticks, because rclpy's MultiThreadedExecutor lets the twist subscription starve the physics
    timer (``benchmarks/bench_sim_rate.py`` measures the rate reached).

    Interfaces:
        * subscribes ``/gripper/cmd_vel`` (geometry_msgs/Twist): world-frame ``linear.x``,
          ``linear.y`` [m/s] and ``angular.z`` [rad/s] of the gripper frame; other components
          are ignored; a non-finite twist is rejected with an error and stops the gripper.
        * publishes ``/gripper/<sensor>/wrench`` (geometry_msgs/WrenchStamped, sensor-data QoS)
          per fingertip sensor (``left_fingertip``, ``right_fingertip``), frame id = the sensor
          name, force (x, y) [N] and torque z [N m] in the sensor frame, averaged over the physics
          steps since the previous message, with the configured noise and bias.
        * publishes ``/gripper/ground_truth`` (geometry_msgs/PoseStamped, frame ``world``): the
          true gripper pose, for monitoring and evaluation only.
        * publishes ``/gripper/markers`` (visualization_msgs/MarkerArray, frame ``world``) at
          ``marker_rate``: the outline of every gripper polygon (palm, fingers, pads) at the true
          pose, and each sensor pad filled with the colour of its measured force (the magnitude of
          the force of its latest wrench message): grey unloaded, yellow at half
          ``pad_force_full_scale``, red at it and above (see :mod:`rcerrt_ros.nodes.markers`).
        * publishes ``/clock`` (rosgraph_msgs/Clock) when ``publish_clock`` is true.
        * publishes ``/tf`` (``world -> gripper``, the true pose, with every ground-truth message)
          and ``/tf_static`` (``gripper -> <sensor>``, the pad centroids, latched), so that RViz
          places the wrenches and contact events stamped in the sensor frames
          (:mod:`rcerrt_ros.nodes.frames`). Only where ``tf2_msgs`` is installed (any ROS
          install; the PyPI-wheel route lacks it): without it the node says so once at start-up
          (info) and publishes neither.
        * service ``/gripper/reset`` (std_srvs/Trigger): starts a new trial: teleports the
          gripper to ``start_pose`` if set, else to the next draw from the scenario's start
          belief (the draws come from one generator seeded with ``seed``, so successive resets
          give successive, reproducible draws); zero velocity and command. The response message
          names the pose. Refused (``success`` false, the reason in ``message``) while an
          execution runs, that is while twists arrive on ``/gripper/cmd_vel``: within
          ``command_timeout`` [s, simulated] of the latest one. The simulator refuses rather than
          the executor aborting because only the simulator sees the teleport, and a refusal
          leaves the running goal and the gripper alone.

    Time: message stamps come from the node clock (ROS time, or ``/clock`` of another source
    under ``use_sim_time``). With ``publish_clock`` the node is itself the time source: it
    publishes the simulated time (0 at start, continuing across resets) on ``/clock`` and stamps
    every message with it; run the other nodes with ``use_sim_time:=true`` then, and not this one.
    Without it, ``real_time_factor`` other than 1 makes wall-clock consumers see scaled motion.

    Parameters: declared from :data:`~rcerrt_ros.parameters.gripper_sim.GRIPPER_SIM_TABLE`,
    which gives each one's type, default, unit, range and meaning (``config/gripper_sim.yaml`` and
    ``docs/ros-interface.md`` are written from it); the list is appended to this docstring.
    ``start_pose`` is checked at start-up and when set (:func:`start_pose_problem`: finite, the
    position inside the world's bounds, collision-free; a bad value at start-up ends the node with
    the reason); setting it at run time teleports the gripper there at once, refused like
    ``/gripper/reset`` while an execution runs.
    """

    def __init__(self) -> None:
        super().__init__('gripper_sim')
        parameters: GripperSimParameters = declare_table(self, GRIPPER_SIM_TABLE)
        scenario = load_scenario(resolve_scenario_path(parameters.scenario))
        seeds = np.random.SeedSequence(parameters.seed).spawn(2)
        self._rng = np.random.default_rng(seeds[0])
        physics = parse_physics(parameters.physics)
        self._world = GripperWorld(
            scenario, dt=PHYSICS_DT, tracking=physics.tracking, friction=physics.friction,
            damping=parameters.damping or scenario.gripper.damping,
            noise_std=physics.noise_std,
            bias=parameters.bias, seed=int(seeds[1].generate_state(1)[0]))
        self._lock = threading.Lock()  # guards the world, the command and the pacing state
        # held by callbacks that publish; destroy_node waits for it
        self._activity = threading.Lock()
        self._closing = False
        self._publish_clock = parameters.publish_clock
        self._real_time_factor = parameters.real_time_factor
        self._command_timeout = parameters.command_timeout
        self._lockstep = parameters.lockstep
        self._lockstep_lead = parameters.lockstep_lead
        self._lockstep_timeout = parameters.lockstep_timeout
        self._last_command_wall = -math.inf  # monotonic wall time of the last accepted twist
        self._wrench_every = _steps_per_period(parameters.wrench_rate)
        self._truth_every = _steps_per_period(parameters.ground_truth_rate)
        self._clock_every = _steps_per_period(parameters.clock_rate)
        self._marker_every = _steps_per_period(parameters.marker_rate)
        self._pad_force_full_scale = parameters.pad_force_full_scale
        self._pad_forces = {name: 0.0 for name in self._world.sensor_names}  # latest measured [N]
        self._scenario = scenario
        self._steps = 0  # physics steps since start
        self._last_command_time = -math.inf  # simulated time of the last accepted twist
        self._command_active = False
        # wall time the pacing counts from; set at the first tick
        self._pace_origin: float | None = None
        self._pace_steps = 0  # steps taken since the pacing origin
        self._sensor_names = self._world.sensor_names  # also the sensor frame ids

        pose = self._reset(self._start_pose())

        self._create_interfaces(parameters.tick_period)
        self._warn_about_time()
        self._tf_publisher = self._start_tf()
        self._publish_ground_truth(self._stamp())
        self.get_logger().info(
            f'gripper_sim ready: scenario {scenario.name!r}, start {self._format_pose(pose)}, '
            f'physics {physics.spec}, real_time_factor {self._real_time_factor}, '
            f'wrenches every {self._wrench_every} ms'
            f'{", publishing /clock" if self._publish_clock else ""}')

    def _create_interfaces(self, tick_period: float) -> None:
        """Create the publishers, subscription, service and pacing timer of the class docstring."""
        self._wrench_publishers = {
            name: self.create_publisher(WrenchStamped, f'/gripper/{name}/wrench',
                                        qos_profile_sensor_data)
            for name in self._sensor_names}
        self._truth_publisher = self.create_publisher(PoseStamped, '/gripper/ground_truth', 10)
        self._marker_publisher = self.create_publisher(MarkerArray, '/gripper/markers', 1)
        self._clock_publisher = (self.create_publisher(ClockMsg, '/clock', 10)
                                 if self._publish_clock else None)
        self.create_subscription(Twist, '/gripper/cmd_vel', self._on_twist, 10)
        self.create_service(Trigger, '/gripper/reset', self._on_reset)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._timer = self.create_timer(tick_period, self._on_tick,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _warn_about_time(self) -> None:
        """Warn about time settings that make other nodes misread the simulation."""
        if self._publish_clock and self.get_parameter('use_sim_time').value:
            self.get_logger().warning('publish_clock and use_sim_time are both true: this node '
                                      'would follow its own /clock; run only the other nodes with '
                                      'use_sim_time')
        if not self._publish_clock and self._real_time_factor != 1.0:
            self.get_logger().warning(f'real_time_factor {self._real_time_factor} without '
                                      'publish_clock: nodes timing in wall-clock time see scaled '
                                      'motion')

    def _start_tf(self):
        """
        Publish the sensor frames on /tf_static and return the /tf publisher.

        None without tf2_msgs.
        """
        if TFMessage is None:
            self.get_logger().info('tf2_msgs is not installed: /tf and /tf_static are not '
                                   'published (any ROS install has it)')
            return None
        self._tf_static_publisher = self.create_publisher(TFMessage, '/tf_static', TF_STATIC_QOS)
        stamp = self._stamp()
        self._tf_static_publisher.publish(TFMessage(transforms=[
            transform_message(transform, stamp)
            for transform in sensor_transforms(self._scenario.gripper)]))
        return self.create_publisher(TFMessage, '/tf', TF_QOS)

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _format_pose(pose: Sequence[float]) -> str:
        return f'[{pose[0]:.4f}, {pose[1]:.4f}, {pose[2]:.4f}]'

    def _start_pose(self) -> list[float] | None:
        """Return the ``start_pose`` parameter, or None when unset: draw from the belief."""
        try:
            value = self.get_parameter('start_pose').value
        except ParameterUninitializedException:
            return None
        return list(value) if value else None

    def _sim_seconds(self) -> float:
        return self._steps * PHYSICS_DT

    def _stamp(self) -> TimeMsg:
        """
        Stamp of a message published now.

        The simulated time with ``publish_clock``, else the node clock.
        """
        if self._publish_clock:
            return _time_msg(self._sim_seconds())
        return self.get_clock().now().to_msg()

    def _reset(self, pose: Sequence[float] | None) -> np.ndarray:
        """
        Start a trial at ``pose``, or at the next belief draw when None.

        Call it with the lock held or before spinning.

        Raises:
            ProblemError: when the pose is malformed or in collision, or no start can be drawn.
        """
        if pose is None:
            result = self._world.sample_start(self._rng)
        else:
            problem = self._start_pose_problem(pose)
            if problem:
                raise ProblemError('start_pose', problem, 'INVALID_START')
            self._world.reset(pose)
            result = self._world.pose()
        self._command_active = False
        self._last_command_time = -math.inf
        self._last_command_wall = -math.inf
        return np.asarray(result, dtype=float)

    def _start_pose_problem(self, pose: Sequence[float]) -> str:
        """
        Return why ``pose`` cannot be a start in this scenario, or ''.

        See :func:`start_pose_problem`.
        """
        world = self._scenario.world
        return start_pose_problem(pose, world.bounds_min, world.bounds_max, self._world.collides)

    def _commanded(self) -> str:
        """
        Why the gripper must not be teleported now, or '' (call with the lock held).

        A twist (zero ones too: an executor sends them while it settles or waits for a replan)
        arrived within the last ``command_timeout`` of simulated time: an execution is running.
        """
        since = self._sim_seconds() - self._last_command_time
        if since > self._command_timeout:
            return ''
        return (f'a twist came on /gripper/cmd_vel {since:.3f} s ago (command_timeout '
                f'{self._command_timeout:g} s): an execution is commanding the gripper; cancel '
                'it, or wait until it has ended')

    # ------------------------------------------------------------------ callbacks
    def _on_twist(self, message: Twist) -> None:
        command = (message.linear.x, message.linear.y, message.angular.z)
        with self._lock:
            if not all(math.isfinite(v) for v in command):
                self._world.set_command(0.0, 0.0, 0.0)
                self._command_active = False
                self.get_logger().error(f'rejected non-finite twist {command}: gripper stopped',
                                        throttle_duration_sec=1.0)
                return
            self._world.set_command(*command)
            self._command_active = any(v != 0.0 for v in command)
            self._last_command_time = self._sim_seconds()
            self._last_command_wall = time.monotonic()

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._activity:
            if self._closing:
                response.success = False
                response.message = 'shutting down'
                return response
            return self._reset_trial(response)

    def _reset_trial(self, response: Trigger.Response) -> Trigger.Response:
        start = self._start_pose()
        with self._lock:
            busy = self._commanded()
            if busy:
                response.success = False
                response.message = f'reset refused: {busy}'
                self.get_logger().warning(response.message)
                return response
            try:
                pose = self._reset(start)
            except RcerrtError as error:
                response.success = False
                response.message = f'reset failed: {error}'
                self.get_logger().error(response.message)
                return response
            stamp = self._stamp()
        self._publish_ground_truth(stamp)
        how = 'start_pose' if start is not None else 'drawn from the belief'
        response.success = True
        response.message = f'reset to {self._format_pose(pose)} ({how})'
        self.get_logger().info(response.message)
        return response

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == 'start_pose' and parameter.value:
                values = list(parameter.value)
                with self._lock:
                    problem = self._start_pose_problem(values) or self._commanded()
                    if problem:
                        return SetParametersResult(successful=False,
                                                   reason=f'start_pose: {problem}')
                    self._reset(values)
                self.get_logger().info(f'teleported to start_pose {self._format_pose(values)}')
            elif parameter.name == 'real_time_factor':
                with self._lock:
                    self._real_time_factor = float(parameter.value)
                    self._pace_origin = None
            elif parameter.name == 'command_timeout':
                with self._lock:
                    self._command_timeout = float(parameter.value)
        return SetParametersResult(successful=True)

    def _on_tick(self) -> None:
        """Take the physics steps owed to the wall clock, publishing at their simulated rates."""
        with self._activity:
            if self._closing:
                return
            try:
                self._advance()
            except Exception:
                # A SIGINT shuts the context down under a running tick (its publishers then fail):
                # part of shutting down. Anything else is a bug and is raised.
                if self.context.ok():
                    raise

    def _advance(self) -> None:
        with self._lock:
            if self._pace_origin is None:
                self._pace_origin = time.monotonic()
                self._pace_steps = 0
            owed = int((time.monotonic() - self._pace_origin) * self._real_time_factor
                       / PHYSICS_DT) - self._pace_steps
            limit = max(1, int(MAX_BACKLOG_WALL * self._real_time_factor / PHYSICS_DT))
            if owed > limit:
                self._pace_steps += owed - limit
                owed = limit
                self.get_logger().warning(f'falling behind real time x{self._real_time_factor}: '
                                          'dropped backlog, simulation runs '
                                          'slower', throttle_duration_sec=5.0)
            owed = self._lockstep_steps(owed)
        for _ in range(max(owed, 0)):
            self._step()

    def _lockstep_steps(self, owed: int) -> int:
        """
        Return the steps to take of ``owed`` under ``lockstep`` (call with the lock held).

        The rest are dropped.
        """
        if not (self._lockstep and self._publish_clock) or owed <= 0:
            return owed
        if time.monotonic() - self._last_command_wall > self._lockstep_timeout:
            # Nobody commands (an idle executor publishes nothing): run free. A stalled motion is
            # worth a warning.
            if self._command_active:
                self.get_logger().warning(f'lockstep: no twist for {self._lockstep_timeout} s of '
                                          'wall time while moving: running '
                                          'on', throttle_duration_sec=5.0)
            return owed
        allowed = int(math.floor((self._last_command_time + self._lockstep_lead
                                  - self._sim_seconds())
                                 / PHYSICS_DT + 1e-9))
        if allowed >= owed:
            return owed
        steps = max(allowed, 0)
        # waiting for the commanding node: simulated time runs slower
        self._pace_steps += owed - steps
        return steps

    def _step(self) -> None:
        """One physics step, then the publications due after it."""
        wrenches: dict[str, Wrench] | None = None
        with self._lock:
            if (self._command_active
                    and self._sim_seconds() - self._last_command_time > self._command_timeout):
                self._world.set_command(0.0, 0.0, 0.0)
                self._command_active = False
                self.get_logger().warning(
                    f'no twist for {self._command_timeout} s: command zeroed',
                    throttle_duration_sec=5.0)
            self._world.step()
            self._steps += 1
            self._pace_steps += 1
            if self._steps % self._wrench_every == 0:
                wrenches = self._world.average_wrenches()
                self._pad_forces = {name: float(np.hypot(*w.force)) for name,
                                    w in wrenches.items()}
            steps = self._steps
            stamp = self._stamp()
            markers_due = self._marker_every > 0 and steps % self._marker_every == 0
            pose, pad_forces = (self._world.pose(), self._pad_forces) if markers_due else (None,
                                                                                           None)
        if self._clock_publisher is not None and steps % self._clock_every == 0:
            self._clock_publisher.publish(ClockMsg(clock=stamp))
        if wrenches is not None:
            for name, wrench in wrenches.items():
                message = WrenchStamped()
                message.header.stamp = stamp
                message.header.frame_id = name
                message.wrench.force.x = float(wrench.force[0])
                message.wrench.force.y = float(wrench.force[1])
                message.wrench.torque.z = float(wrench.torque)
                self._wrench_publishers[name].publish(message)
        if steps % self._truth_every == 0:
            self._publish_ground_truth(stamp)
        if markers_due:
            self._marker_publisher.publish(gripper_markers(self._scenario, pose, pad_forces,
                                                           self._pad_force_full_scale,
                                                           WORLD_FRAME, stamp))

    def destroy_node(self) -> None:
        """Stop stepping, wait for a running tick to finish, then destroy the node."""
        with self._activity:
            self._closing = True
            self._timer.cancel()
        super().destroy_node()

    def _publish_ground_truth(self, stamp: TimeMsg) -> None:
        with self._lock:
            x, y, theta = (float(v) for v in self._world.pose())
        message = PoseStamped()
        message.header.stamp = stamp
        message.header.frame_id = WORLD_FRAME
        message.pose.position.x = x
        message.pose.position.y = y
        message.pose.orientation.z = math.sin(theta / 2.0)
        message.pose.orientation.w = math.cos(theta / 2.0)
        self._truth_publisher.publish(message)
        if self._tf_publisher is not None:
            self._tf_publisher.publish(TFMessage(transforms=[
                transform_message(gripper_transform((x, y, theta), WORLD_FRAME), stamp)]))


GripperSimNode.__doc__ += docstring_section(GRIPPER_SIM_TABLE)


def main(args: list[str] | None = None) -> None:
    """Run the gripper simulator node."""
    spin_node(GripperSimNode, SingleThreadedExecutor, 'gripper_sim', args)


if __name__ == '__main__':
    main()
