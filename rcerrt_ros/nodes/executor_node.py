"""
The executor node: fingertip wrenches to contact events, and plans executed on the gripper.

A thin translator around the ROS-free core:
:class:`~rcerrt_ros.execution.events.ContactEventDetector` turns the wrench streams into contact
events, :class:`~rcerrt_ros.execution.executor.PlanExecutor` turns plans and sensed contacts into
twists. The node never reads ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import logging
import math
import threading
import time

from geometry_msgs.msg import Twist, WrenchStamped
from rcerrt_msgs.action import ExecutePlan
from rcerrt_msgs.msg import ContactEvent as ContactEventMsg, ExecutorStatus, ReactivePlan
from rcerrt_ros.exceptions import ExecutionError, RcerrtError
from rcerrt_ros.execution.events import ContactEvent, ContactEventDetector
from rcerrt_ros.execution.executor import (ExecutionErrorCode, ExecutionState, ExecutorConfig,
                                           plan_problem, stale_reading, Twist as CoreTwist,
                                           ZERO_TWIST)
from rcerrt_ros.execution.log import entry_states, EventKind, ExecutorEvent
from rcerrt_ros.execution.replan import ReplanningExecutor, ReplanSettings
from rcerrt_ros.execution.sources import Publisher, SourceChange, SourceMonitor
from rcerrt_ros.nodes import LATCHED, load_model_solve, report_defect, spin_node
from rcerrt_ros.nodes.conversions import plan_from_message, status_to_message
from rcerrt_ros.nodes.markers import active_node_markers, clear_markers
from rcerrt_ros.nodes.parameters import declare_table
from rcerrt_ros.nodes.replanning import ServiceReplanner
from rcerrt_ros.parameters.executor import EXECUTOR_TABLE, ExecutorParameters
from rcerrt_ros.parameters.table import docstring_section
from rcerrt_ros.planning.observation import ObservationModel
from rcerrt_ros.planning.scenario import (load_scenario, resolve_scenario_path, Scenario,
                                          WORLD_FRAME)
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType, JumpThreshold, TimeJump
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.task import Future
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

#: Period of the wall-clock stale-sensor check [s].
_WATCH_PERIOD = 0.05
#: Period of the look at the graph for lost or restarted sensor publishers and the planner [s, wall
#: clock].
_GRAPH_PERIOD = 0.1
#: A clock jump back larger than this is a restarted /clock source [s].
_CLOCK_JUMP_BACK = 1e-3


class _RosLogHandler(logging.Handler):
    """Forwards the core's Python log records (``rcerrt_ros.*``) to a node's ROS logger."""

    def __init__(self, logger: RcutilsLogger) -> None:
        super().__init__(logging.INFO)
        self._logger = logger

    def emit(self, record: logging.LogRecord) -> None:
        # rclpy requires one severity per call site, hence one call per level.
        text = self.format(record)
        if record.levelno >= logging.ERROR:
            self._logger.error(text)
        elif record.levelno >= logging.WARNING:
            self._logger.warning(text)
        else:
            self._logger.info(text)


class InvalidPlan(RcerrtError):
    """A plan that cannot be executed (the ``INVALID_PLAN`` result)."""


@dataclass
class _Run:
    """
    One plan being executed: an action goal or the latest ``/rcerrt/plan``.

    Attributes:
        executor: The ROS-free state machine (replanning when asked to).
        label: Name in log lines, e.g. ``goal 3f2a9c01`` or ``latest plan``.
        started: Node-clock time of the start [s].
        started_wall: Steady-clock time of the start [s].
        goal_handle: The action goal, None for a latest-plan run.
        finished: Done once the run has ended (the zero twist is out); the execute callback awaits
            it.
        events_seen: Executor log entries already reported.
        plan_index: The plan of the run being executed (0, then k after the k-th replan).
        begun: Whether the executor has started (at once, or at the first control update when the
            run came before the node clock had started).
        last_feedback: Node-clock time of the last feedback [s].
        feedback_key: (current node, events seen) at the last feedback.
        frame_id: Frame of the plan (its header's, ``world`` when empty), of its markers.
    """

    executor: ReplanningExecutor
    label: str
    started: float
    started_wall: float
    goal_handle: ServerGoalHandle | None = None
    finished: Future = field(default_factory=Future)
    events_seen: int = 0
    plan_index: int = 0
    begun: bool = False
    last_feedback: float = -math.inf
    feedback_key: tuple[int, int] = (-1, -1)
    frame_id: str = WORLD_FRAME


class ExecutorNode(Node):
    """
    Detects contact events from fingertip wrenches and executes reactive plans on the gripper.

    Interfaces:
        * subscribes ``/gripper/<sensor>/wrench`` (geometry_msgs/WrenchStamped, sensor-data QoS)
          for every sensor of the scenario (``left_fingertip``, ``right_fingertip``); the frame id
          must be the sensor's, force and torque in the sensor frame. Malformed readings are
          rejected with an error (and do not count as fresh).
        * publishes ``/executor/contact_events`` (rcerrt_msgs/ContactEvent) on every change the
          detector reports: stamp of the wrench that completed it, frame id the sensor frame.
        * action ``/executor/execute_plan`` (rcerrt_msgs/action/ExecutePlan): executes the plan at
          ``control_rate``, publishing the twist on ``/gripper/cmd_vel`` (geometry_msgs/Twist,
          world frame) and feedback (current node, last contact event, status text); the result
          carries success, error code and message, visited nodes and branches taken. A plan that
          cannot be executed gets ``INVALID_PLAN`` at once and leaves a running goal alone. A new
          valid goal pre-empts the running one: that one ends with ``PREEMPTED`` (aborted) after a
          zero twist. Cancel: zero twist, ``CANCELED``. Replanning: a goal with
          ``replan_on_unexpected`` (or any run with the parameter ``replan_on_unexpected``) does
          not end when a signature after a primitive matches no branch: the gripper stops (zero
          twist), a belief consistent with the sensed event is built, the planner's
          ``planner_service`` is asked for a plan from it (bounded by ``replan_time_budget`` +
          ``replan_timeout``), and the new plan is executed from where the gripper stands, up to
          ``max_replans`` times, of which ``max_fallbacks`` from a guessed belief; when no plan
          comes, or a guess is shown wrong, the goal fails with ``REPLAN_FAILED`` and the cause
          in ``error_msg``. Feedback and status say that it replans.
        * publishes ``/executor/status`` (rcerrt_msgs/ExecutorStatus, latched): state, current
          node and each step of the executor's log (action started, signature sensed, branch
          chosen ``node 4 -> 7 on left_fingertip.tip (0.00, 1.00)``, outcome). A run publishes
          ``EXECUTING`` and, while it waits for a replan, ``REPLANNING`` (the unmatched event that
          stopped its plan comes with that state), and ends with exactly one terminal state
          (``SUCCEEDED``, ``FAILED``, ``CANCELED``); the node's next status is ``IDLE`` or a new
          run's.
        * subscribes ``/rcerrt/plan`` (rcerrt_msgs/ReactivePlan, latched) and keeps the latest;
          service ``/executor/execute_latest`` (std_srvs/Trigger) executes it (pre-empting as a
          goal does; the outcome goes to the log and ``/executor/status``); with the parameter
          ``execute_latest_plan`` true every plan received is executed as it arrives.
        * publishes ``/executor/markers`` (visualization_msgs/MarkerArray, latched, frame of the
          plan): the node execution has reached, at its belief mean with its particles and
          covariance ellipse, labelled with its id, the running action and the contact event each
          target node expects; a DELETEALL when no execution runs (see
          :mod:`rcerrt_ros.nodes.markers`).

    Stale sensors: a run fails with ``STALE_SENSORS`` (after a zero twist) when a sensor sent no
    valid wrench for longer than ``sensor_timeout`` on the node clock (checked in the control loop;
    under ``use_sim_time`` simulated time, which pauses with the simulator), or for longer than
    ``wall_sensor_timeout`` on the wall clock (a steady timer that also runs when a stopped
    ``/clock`` halts the control loop). At the start of a run the timeouts count from the start;
    a run that comes under ``use_sim_time`` before the first ``/clock`` starts with the clock (at
    its first control update), so that the clock's first jump is not read as silent sensors.

    Lost and restarted sources: every ``0.1 s`` (wall clock) the node looks at the publishers of
    the wrench topics in the graph, and it watches its clock for jumps back (see
    :mod:`rcerrt_ros.execution.sources`). During a run, a wrench topic losing its last publisher
    fails the run with ``SENSORS_LOST``, a new publisher on a wrench topic or the clock jumping
    back (a restarted gripper_sim publishes ``/clock`` from 0) with ``SENSORS_RESTARTED``, both
    after a zero twist. Every change of availability, also between runs and including the
    planner's ``planner_service``, is published on ``/executor/status`` and logged. A new run
    starts from the sources there are, so execution works again once the simulator is back.

    Defects: an unexpected error while the control loop advances a run (or polls its replan)
    fails the run with ``INTERNAL_ERROR`` after a zero twist, the traceback in the log; the node
    serves on.

    Time: the control loop runs on the node clock; run it with ``use_sim_time:=true`` when
    gripper_sim publishes ``/clock`` (required with a real-time factor other than 1: the executor
    dead-reckons commanded motion in its own time).

    Threading: every callback is short, and the execute callback is a coroutine that awaits the
    end of its run (a cancel request stops the run in the cancel callback), so :func:`main` spins a
    SingleThreadedExecutor: rclpy's MultiThreadedExecutor costs about twice the CPU per message
    (two 200 Hz wrench streams: 40 % instead of 20 % of a core). The callback groups and the lock
    still separate sensing, control and requests.

    Parameters: declared from :data:`~rcerrt_ros.parameters.executor.EXECUTOR_TABLE`, which
    gives each one's type, default, unit, range and meaning (``config/executor.yaml`` and
    ``docs/ros-interface.md`` are written from it); the list is appended to this docstring.
    """

    def __init__(self, *, context: Context | None = None) -> None:
        """
        Declare the parameters and open the interfaces.

        Args:
            context: The rclpy context to run in; None for the default one (``rclpy.init()``).
        """
        super().__init__('executor', context=context)
        parameters: ExecutorParameters = declare_table(self, EXECUTOR_TABLE)
        self._log_handler = _RosLogHandler(self.get_logger().get_child('core'))
        core_logger = logging.getLogger('rcerrt_ros')
        core_logger.setLevel(logging.INFO)
        core_logger.addHandler(self._log_handler)
        self._scenario: Scenario = load_scenario(resolve_scenario_path(parameters.scenario))
        self._detector, self._config = self._make_core(parameters)
        # The replanning belief runs the planner's model.
        load_model_solve(self)
        self._sensor_timeout = self._config.sensor_timeout
        self._wall_sensor_timeout = max(parameters.wall_sensor_timeout, self._sensor_timeout)
        self._lock = threading.RLock()  # guards the detector, the run and the receipt times
        self._run: _Run | None = None
        self._last_event: ContactEventMsg = ContactEventMsg()
        self._latest_plan: ReactivePlan | None = None
        sensors = self._detector.sensor_names
        self._received: dict[str, float] = {name: math.nan for name in sensors}  # node clock [s]
        # steady clock [s]
        self._received_wall: dict[str, float] = {name: math.nan for name in sensors}

        sensing = MutuallyExclusiveCallbackGroup()
        control = MutuallyExclusiveCallbackGroup()
        requests = ReentrantCallbackGroup()
        self._replanner = ServiceReplanner(
            self, parameters.planner_service, parameters.scenario, parameters.replan_time_budget,
            parameters.replan_timeout, MutuallyExclusiveCallbackGroup(),
            parameters.replan_max_iterations)
        self._create_interfaces(sensors, sensing, requests)
        # Both timers run only while a plan is executed.
        self._timer = self.create_timer(1.0 / parameters.control_rate,
                                        self._on_control,
                                        callback_group=control, autostart=False)
        self._watchdog = self.create_timer(_WATCH_PERIOD, self._on_watchdog,
                                           callback_group=control,
                                           clock=Clock(clock_type=ClockType.STEADY_TIME),
                                           autostart=False)
        self._watch_sources(sensors, control)
        self._publish_status(ExecutionState.IDLE, 0, 'ready')
        self.get_logger().info(f'executor ready: scenario {self._scenario.name!r}, sensors '
                               f'{", ".join(sensors)}, control at '
                               f'{parameters.control_rate:g} Hz, speed '
                               f'{self._config.speed:g} m/s, contact above '
                               f'{self._detector.on_threshold:g} N')

    def _make_core(self, parameters: ExecutorParameters
                   ) -> tuple[ContactEventDetector, ExecutorConfig]:
        """Return the contact detector and the executor's configuration, from the parameters."""
        settings = self._scenario.planner
        detector = ContactEventDetector(
            self._scenario.gripper.sensors,
            on_threshold=parameters.on_threshold or settings.contact_force_threshold,
            off_threshold=parameters.off_threshold, debounce=parameters.debounce,
            observation=ObservationModel.from_settings(settings))
        config = ExecutorConfig.from_scenario(
            self._scenario, speed=parameters.speed or settings.execution_speed,
            accept_unloaded=parameters.accept_unloaded, **{
                name: getattr(parameters, name)
                for name in ('settle_time', 'engage_time', 'engage_limit', 'hold_time',
                             'timeout_factor', 'timeout_margin', 'sensor_timeout',
                             'normal_tolerance', 'pressed_margin')})
        return detector, config

    def _create_interfaces(self, sensors: tuple[str, ...],
                           sensing: MutuallyExclusiveCallbackGroup,
                           requests: ReentrantCallbackGroup) -> None:
        """Create the publishers, subscriptions, service and action of the class docstring."""
        self._twist_publisher = self.create_publisher(Twist, '/gripper/cmd_vel', 10)
        self._event_publisher = self.create_publisher(ContactEventMsg, '/executor/contact_events',
                                                      10)
        self._status_publisher = self.create_publisher(ExecutorStatus, '/executor/status', LATCHED)
        self._marker_publisher = self.create_publisher(MarkerArray, '/executor/markers', LATCHED)
        # (node, targets) drawn, None: cleared
        self._marked: tuple[int, tuple[int, ...]] | None = None
        self._marker_publisher.publish(clear_markers())
        for name in sensors:
            self.create_subscription(WrenchStamped, f'/gripper/{name}/wrench',
                                     lambda message, sensor=name: self._on_wrench(sensor, message),
                                     qos_profile_sensor_data, callback_group=sensing)
        self.create_subscription(ReactivePlan, '/rcerrt/plan', self._on_plan, LATCHED,
                                 callback_group=requests)
        self.create_service(Trigger, '/executor/execute_latest', self._on_execute_latest,
                            callback_group=requests)
        self._action = ActionServer(self, ExecutePlan, '/executor/execute_plan',
                                    execute_callback=self._on_execute,
                                    goal_callback=lambda _goal: GoalResponse.ACCEPT,
                                    cancel_callback=self._on_cancel, callback_group=requests)

    # ------------------------------------------------------------------ time
    def _now(self) -> float:
        """Node-clock time [s] (simulated under ``use_sim_time``)."""
        return self.get_clock().now().nanoseconds * 1e-9

    # ------------------------------------------------------------------ sensing
    def _on_wrench(self, sensor: str, message: WrenchStamped) -> None:
        if message.header.frame_id != sensor:
            self.get_logger().error(f'/gripper/{sensor}/wrench: frame_id '
                                    f'{message.header.frame_id!r}, expected {sensor!r}: reading '
                                    'rejected', throttle_duration_sec=2.0)
            return
        force = (message.wrench.force.x, message.wrench.force.y)
        torque = message.wrench.torque.z
        now = self._now()
        with self._lock:
            try:
                events = self._detector.update(sensor, force, torque, now)
            except ExecutionError as error:
                self.get_logger().error(f'/gripper/{sensor}/wrench: {error}: reading rejected',
                                        throttle_duration_sec=2.0)
                return
            first = math.isnan(self._received_wall[sensor])
            self._received[sensor] = now
            self._received_wall[sensor] = time.monotonic()
            if first:
                # Discovery lists a publisher before its samples arrive: this is when the data
                # flows.
                self.get_logger().info(f'receiving wrenches on /gripper/{sensor}/wrench')
            for event in events:
                self._last_event = self._event_message(event, message)
                self._event_publisher.publish(self._last_event)

    @staticmethod
    def _event_message(event: ContactEvent, wrench: WrenchStamped) -> ContactEventMsg:
        message = ContactEventMsg(sensor=event.sensor, side=event.side, force=float(event.force),
                                  in_contact=bool(event.in_contact))
        message.header.stamp = wrench.header.stamp
        message.header.frame_id = event.sensor
        message.normal.x = float(event.normal[0])
        message.normal.y = float(event.normal[1])
        return message

    # ------------------------------------------------------------------ runs
    def _make_run(self, message: ReactivePlan, label: str, goal_handle: ServerGoalHandle | None,
                  replan: bool = False) -> _Run:
        """
        Translate and start a plan (the robot does not move before the next control update).

        With ``replan`` (or the parameter ``replan_on_unexpected``) the run replans on a signature
        that matches no branch.

        Raises:
            InvalidPlan: naming what is wrong with the plan.
        """
        if message.scenario and message.scenario != self._scenario.name:
            raise InvalidPlan(f'the plan is for scenario {message.scenario!r}, this executor runs '
                              f'{self._scenario.name!r}')
        try:
            plan = plan_from_message(message)
        except (RcerrtError, ValueError, TypeError, IndexError) as error:
            raise InvalidPlan(f'invalid plan: {error}') from error
        replan = replan or bool(self.get_parameter('replan_on_unexpected').value)
        max_replans = int(self.get_parameter('max_replans').value) if replan else 0
        settings = ReplanSettings(max_fallbacks=int(self.get_parameter('max_fallbacks').value))
        executor = ReplanningExecutor(plan, self._config, self._scenario, max_replans,
                                      seed=int(self.get_parameter('replan_seed').value),
                                      settings=settings)
        run = _Run(executor, label, self._now(), time.monotonic(), goal_handle,
                   frame_id=message.header.frame_id or WORLD_FRAME)
        self.get_logger().info(
            f'{label}: a plan of {len(plan.nodes)} nodes ({len(plan.branch_points)} branch points)'
            + (f', replanning up to {max_replans} times' if replan else ''))
        if not self._clock_running():
            # Under use_sim_time before the first /clock: the run's times start with the clock
            # (at the first control update), else the clock's first jump would read as sensors
            # silent since the start.
            problem = plan_problem(plan)
            if problem:
                raise InvalidPlan(f'invalid plan: {problem}')
            return run
        run.executor.start(run.started)
        run.begun = True
        if run.executor.state is ExecutionState.FAILED:
            raise InvalidPlan(run.executor.error_msg)
        return run

    def _clock_running(self) -> bool:
        """Tell whether the node clock has started (under ``use_sim_time``: /clock has come)."""
        return self._now() > 0.0

    def _begin(self, run: _Run) -> None:
        """Make ``run`` the current run, pre-empting the one before (zero twist in between)."""
        with self._lock:
            previous = self._run
            if previous is not None:
                self._stop(previous, ExecutionErrorCode.PREEMPTED, f'pre-empted by {run.label}')
            self._report(run)
            if run.executor.state.terminal:
                self._end(run)
            else:
                self._run = run
                self._sources.begin_run()
                self._timer.reset()
                self._watchdog.reset()

    def _stop(self, run: _Run, code: ExecutionErrorCode, message: str) -> None:
        """
        End ``run`` from outside the control loop.

        Cancel, pre-emption, wall-clock stale sensors.
        """
        with self._lock:
            if run.finished.done():
                return
            now = self._now()
            if code in (ExecutionErrorCode.CANCELED, ExecutionErrorCode.PREEMPTED):
                run.executor.cancel(now, code, message)
            else:
                run.executor.abort(now, code, message)
            self._end(run)

    def _end(self, run: _Run) -> None:
        """Zero twist, final status, release the waiting execute callback (lock held)."""
        self._publish_twist(ZERO_TWIST)
        self._report(run)
        executor = run.executor
        if executor.state is ExecutionState.SUCCEEDED:
            self.get_logger().info(f'{run.label}: SUCCEEDED (visited {executor.visited_nodes})')
        else:
            self.get_logger().warning(f'{run.label}: {executor.state.value} '
                                      f'({executor.error_code.name}: {executor.error_msg}; '
                                      f'visited {executor.visited_nodes})')
        if self._run is run:
            self._run = None
            self._sources.end_run()
            self._timer.cancel()
            self._watchdog.cancel()
            self._replanner.drop()
        run.finished.set_result(True)

    def _on_control(self) -> None:
        with self._lock:
            run = self._run
            if run is None:
                return
            now = self._now()
            if not run.begun:
                run.started, run.begun = now, True
                run.executor.start(now)
            stale = stale_reading(self._topics(self._received), now, run.started,
                                  self._sensor_timeout, 'sensor_timeout')
            if stale:
                run.executor.abort(now, ExecutionErrorCode.STALE_SENSORS, stale)
                twist = ZERO_TWIST
            else:
                twist = self._advance(run, now)
            if run.executor.state.terminal:
                self._end(run)
                return
            self._publish_twist(twist)
            self._report(run)
            self._feedback(run, now)

    def _advance(self, run: _Run, now: float) -> Twist:
        """
        Advance ``run`` on the sensed contacts and poll its replan; return the twist to command.

        An unexpected error (a defect) fails the run with ``INTERNAL_ERROR`` and stops the
        gripper, rather than ending the node with the last twist still commanded.
        """
        try:
            received = list(self._received.values())
            oldest = math.nan if any(math.isnan(v) for v in received) else min(received)
            twist = run.executor.update(now, replace(self._detector.current(), stamp=oldest))
            if run.executor.request is not None:
                self._replanner.poll(run.executor, now)
            return twist
        # noqa: BLE001 - a defect in the execution: the client gets its code, the node serves on
        except Exception as error:
            message = report_defect(self, 'execution', error, prefix=f'{run.label}: ')
            return run.executor.abort(now, ExecutionErrorCode.INTERNAL_ERROR, message)

    @staticmethod
    def _topics(received: dict[str, float]) -> dict[str, float]:
        """Return the receipt times by wrench topic instead of by sensor."""
        return {f'/gripper/{sensor}/wrench': stamp for sensor, stamp in received.items()}

    def _on_watchdog(self) -> None:
        """
        Check for stale sensors on the wall clock.

        It also runs when a stopped /clock halts the control loop.
        """
        with self._lock:
            run = self._run
            if run is None:
                return
            stale = stale_reading(self._topics(self._received_wall), time.monotonic(),
                                  run.started_wall, self._wall_sensor_timeout,
                                  'wall_sensor_timeout, wall clock')
            if stale:
                self._stop(run, ExecutionErrorCode.STALE_SENSORS, stale)

    # ------------------------------------------------------------------ sources
    def _watch_sources(self, sensors: tuple[str, ...],
                       group: MutuallyExclusiveCallbackGroup) -> None:
        """
        Start watching the wrench publishers, the planner service and the clock.

        See the class docstring.
        """
        self._planner_service = str(self.get_parameter('planner_service').value)
        self._wrench_topics = {name: f'/gripper/{name}/wrench' for name in sensors}
        self._sources = SourceMonitor(self._wrench_topics, self._planner_service)
        self._graph_timer = self.create_timer(_GRAPH_PERIOD, self._on_graph, callback_group=group,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        threshold = JumpThreshold(min_forward=None,
                                  min_backward=Duration(nanoseconds=-int(_CLOCK_JUMP_BACK * 1e9)),
                                  on_clock_change=False)
        self._clock_jump = self.get_clock().create_jump_callback(threshold,
                                                                 post_callback=self._on_clock_jump)

    @property
    def planner_available(self) -> bool | None:
        """
        Whether ``planner_service`` was offered at the last look at the graph.

        None: not yet, or not watched.
        """
        return self._sources.planner_available

    def _on_graph(self) -> None:
        publishers = {sensor: [Publisher(bytes(info.endpoint_gid),
                                         f'{info.node_namespace.rstrip("/")}/{info.node_name}')
                               for info in self.get_publishers_info_by_topic(topic)]
                      for sensor, topic in self._wrench_topics.items()}
        planner = self.count_services(self._planner_service) > 0 if self._planner_service else None
        with self._lock:
            self._apply_source_change(self._sources.observe(publishers, planner))

    def _on_clock_jump(self, jump: TimeJump) -> None:
        after = self._now()
        with self._lock:
            self._apply_source_change(
                self._sources.clock_jumped(after - jump.delta.nanoseconds * 1e-9, after))

    def _apply_source_change(self, change: SourceChange) -> None:
        """Report availability changes; stop the run on a fault (lock held)."""
        run = self._run
        for report in change.reports:
            if report.problem:
                self.get_logger().warning(report.text)
            else:
                self.get_logger().info(report.text)
            if run is None:
                self._publish_status(ExecutionState.IDLE, 0, report.text)
            else:
                self._publish_status(self._run_state(run), run.executor.current_node, report.text)
        if run is not None and change.fault is not None:
            self._stop(run, change.fault.code, change.fault.message)

    def _publish_twist(self, twist: CoreTwist) -> None:
        message = Twist()
        message.linear.x = float(twist.vx)
        message.linear.y = float(twist.vy)
        message.angular.z = float(twist.omega)
        self._twist_publisher.publish(message)

    def _report(self, run: _Run) -> None:
        """
        Publish the executor's new log entries on /executor/status.

        The core logs them itself.
        """
        executor = run.executor
        events = [event for event in executor.events[run.events_seen:] if not event.kind.quiet]
        states = entry_states([event.kind for event in events], executor.state.terminal)
        for event, state in zip(events, states):
            if event.kind is EventKind.REPLANNED:
                run.plan_index = event.payload.plan
            self._publish_status(ExecutionState[state], event.node, event.message, event,
                                 run.plan_index)
        run.events_seen = len(executor.events)
        self._publish_active_node(run)

    @staticmethod
    def _run_state(run: _Run) -> ExecutionState:
        """
        Return the published state of a running run.

        ``REPLANNING`` while it waits for a plan.
        """
        return (ExecutionState.REPLANNING if run.executor.request is not None
                else ExecutionState.EXECUTING)

    def _publish_active_node(self, run: _Run) -> None:
        """
        Draw the node ``run`` has reached on /executor/markers when it changed.

        Clear it once the run ends.
        """
        executor = run.executor
        key = None if executor.state.terminal else (executor.current_node,
                                                    tuple(executor.target_nodes))
        if key == self._marked:
            return
        self._marked = key
        if key is None:
            self._marker_publisher.publish(clear_markers(run.frame_id))
            return
        primitive = executor.primitive
        self._marker_publisher.publish(active_node_markers(
            executor.plan, key[0], key[1], None if primitive is None else primitive.action.type,
            run.frame_id,
            self.get_clock().now().to_msg()))

    def _publish_status(self, state: ExecutionState, node: int, text: str,
                        event: ExecutorEvent | None = None, plan_index: int = 0) -> None:
        message = status_to_message(state.value, node, text, event, plan_index)
        message.header.stamp = self.get_clock().now().to_msg()
        message.header.frame_id = WORLD_FRAME
        self._status_publisher.publish(message)

    def _feedback(self, run: _Run, now: float) -> None:
        """Send action feedback on a change of node or log, else at 10 Hz."""
        if run.goal_handle is None:
            return
        key = (run.executor.current_node, run.events_seen)
        if key == run.feedback_key and now - run.last_feedback < 0.1:
            return
        run.feedback_key, run.last_feedback = key, now
        run.goal_handle.publish_feedback(ExecutePlan.Feedback(
            current_node=max(run.executor.current_node, 0), last_event=self._last_event,
            status=run.executor.status_text))

    # ------------------------------------------------------------------ requests
    async def _on_execute(self, goal_handle: ServerGoalHandle) -> ExecutePlan.Result:
        goal = goal_handle.request
        label = f'goal {bytes(goal_handle.goal_id.uuid).hex()[:8]}'
        result = ExecutePlan.Result()
        try:
            with self._lock:
                run = self._make_run(goal.plan, label, goal_handle,
                                     replan=bool(goal.replan_on_unexpected))
                self._begin(run)
        except InvalidPlan as error:
            result.error_code = ExecutePlan.Result.INVALID_PLAN
            result.error_msg = str(error)
            self.get_logger().error(f'{label}: rejected: {error}')
            goal_handle.abort()
            return result
        await run.finished
        executor = run.executor
        result.success = executor.state is ExecutionState.SUCCEEDED
        result.error_code = int(executor.error_code)
        result.error_msg = executor.error_msg
        result.visited_nodes = [int(n) for n in executor.visited_nodes]
        result.branches_taken = list(executor.branches_taken)
        if result.success:
            goal_handle.succeed()
        elif (executor.error_code is ExecutionErrorCode.CANCELED
              and goal_handle.is_cancel_requested):
            goal_handle.canceled()
        else:
            goal_handle.abort()
        return result

    def _on_cancel(self, goal_handle: ServerGoalHandle) -> CancelResponse:
        """Stop the goal's run at once (zero twist); the execute callback then reports CANCELED."""
        with self._lock:
            run = self._run
            if run is not None and run.goal_handle is goal_handle:
                self._stop(run, ExecutionErrorCode.CANCELED, 'canceled by the client')
        return CancelResponse.ACCEPT

    def _on_plan(self, message: ReactivePlan) -> None:
        with self._lock:
            self._latest_plan = message
        self.get_logger().info(f'received a plan of {len(message.nodes)} nodes on /rcerrt/plan')
        if self.get_parameter('execute_latest_plan').value:
            with self._lock:
                answer = self._replanner.is_answer(message.header.stamp)
            if answer:
                self.get_logger().info(
                    "not executed as a new run: it is the planner's answer to a replan")
                return
            self._execute_latest()

    def _on_execute_latest(self, request: Trigger.Request,
                           response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self._execute_latest()
        return response

    def _execute_latest(self) -> tuple[bool, str]:
        """Start executing the latest /rcerrt/plan; return (started, message)."""
        with self._lock:
            message = self._latest_plan
            if message is None:
                return False, 'no plan received on /rcerrt/plan yet'
            try:
                run = self._make_run(message, 'latest plan', None)
            except InvalidPlan as error:
                self.get_logger().error(f'latest plan: rejected: {error}')
                return False, f'INVALID_PLAN: {error}'
            self._begin(run)
        return (True, f'executing the latest plan ({len(message.nodes)} nodes); outcome on '
                '/executor/status')

    def destroy_node(self) -> None:
        """
        Stop a running plan (zero twist, while the context still allows it).

        Then destroy the node.
        """
        with self._lock:
            self._timer.cancel()
            self._watchdog.cancel()
            run = self._run
            if run is not None:
                try:
                    self._stop(run, ExecutionErrorCode.CANCELED,
                               'the executor node is shutting down')
                except Exception:
                    # After a SIGINT the context is gone and nothing can be published any more;
                    # gripper_sim's command timeout stops the gripper then.
                    if self.context.ok():
                        raise
        self._clock_jump.unregister()
        self._action.destroy()
        logging.getLogger('rcerrt_ros').removeHandler(self._log_handler)
        super().destroy_node()


ExecutorNode.__doc__ += docstring_section(EXECUTOR_TABLE)


def main(args: list[str] | None = None) -> None:
    """Run the executor node."""
    spin_node(ExecutorNode, SingleThreadedExecutor, 'executor', args)


if __name__ == '__main__':
    main()
