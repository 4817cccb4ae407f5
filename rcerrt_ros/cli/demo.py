"""
``python -m rcerrt_ros demo``.

The three nodes as processes, one plan, one execution, a readable log.

It does what a ROS user does by hand (``ros2 run`` the three nodes, send a goal to the
``/rcerrt/compute_plan`` action, echo ``/executor/contact_events``), from one command: start
``gripper_sim``, ``executor`` and ``planner``, ask for a plan of the scenario, execute it with the
ExecutePlan action from the true start the simulator drew from the start belief, and print the
actions, contact events, branch choices and the outcome (object between the fingers or not, final
pose error). Pictures of the plan and of the execution are written next to the plan JSON. Exit code
0 on success.

The planner's budget is counted in iterations (``--max-iterations``, with ``--time-budget`` as a
wall-clock limit), so that the planner seed gives the same plan on any machine, however busy it
is. While the planner plans, the simulator runs at real time; the execution runs at
``--real-time-factor``.

Replanning is on (the goal's ``replan_on_unexpected``): a contact event that matches no branch
stops the gripper, the executor asks the planner for a plan from a belief consistent with what it
sensed, and goes on with it (``--no-replan`` turns it off: such an event ends the execution).

The demo talks to the nodes through :class:`~rcerrt_ros.commander.RcerrtCommander`, and records
every message of the run into ``<out-dir>/demo.mcap`` (``--record FILE`` elsewhere, ``--no-record``
not at all) for Foxglove and ``ros2 bag`` (``docs/recording.md``).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

from rcerrt_ros.cli.arguments import EXIT_FAILED, EXIT_OK, int_at_least
from rcerrt_ros.dds_domain import pick_free_domain_id
from rcerrt_ros.exceptions import CommanderError, RcerrtError
from rcerrt_ros.execution.log import EventKind, TraceRecorder
from rcerrt_ros.planning.geometry import wrap_angle
from rcerrt_ros.planning.request import MAX_ITERATION_BUDGET
from rcerrt_ros.planning.scenario import resolve_scenario_path
from rcerrt_ros.sim.physics import DEFAULT_PHYSICS, parse_physics, PRESETS


#: The demo's planning budget in extension attempts (about a minute on a free core, in which the
#: default seed plans and validates). An iteration budget, unlike a time budget, gives the planner
#: seed the same plan however busy the machine is: the simulator, the executor and the recorder
#: share the CPU with the planner here. Other seeds may need more (``--max-iterations``).
DEMO_ITERATIONS = 2500

#: gripper_sim's simulated seconds per wall-clock second while the planner plans: the gripper
#: waits at its start, and each simulated second costs CPU (physics steps and the messages the
#: executor and the recorder read), which a two-core machine would take from the planner.
PLANNING_REAL_TIME_FACTOR = 1.0


class NodeProcesses:
    """
    Starts node executables in their own process groups and always stops them.

    Args:
        log_dir: Folder of the per-node log files.
        env: Environment of the processes.
    """

    def __init__(self, log_dir: Path, env: dict[str, str]) -> None:
        self.log_dir = log_dir
        self.env = env
        self.processes: list[tuple[str, subprocess.Popen, object]] = []

    @staticmethod
    def executable(name: str) -> str:
        """
        Return the path of an installed node executable: venv ``bin/`` or ``lib/rcerrt_ros``.

        Raises:
            RcerrtError: when it is not installed.
        """
        candidates = [Path(sys.prefix) / 'bin' / name]
        for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
            if prefix:
                candidates.append(Path(prefix) / 'lib' / 'rcerrt_ros' / name)
        for candidate in candidates:
            if candidate.is_file() and os.access(candidate, os.X_OK):
                return str(candidate)
        found = shutil.which(name)
        if found:
            return found
        raise RcerrtError(
            f'node executable {name!r} is not installed (run make install or colcon build)')

    def start(self, name: str, parameters: dict[str, object], params_file: Path | None) -> None:
        """Start ``name`` with ``--ros-args`` parameters."""
        command = [self.executable(name), '--ros-args']
        if params_file is not None and params_file.is_file():
            command += ['--params-file', str(params_file)]
        for key, value in parameters.items():
            command += ['-p', f'{key}:={value}']
        log = open(self.log_dir / f'{name}.log', 'w', encoding='utf-8')
        process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=self.env,
                                   start_new_session=True)
        self.processes.append((name, process, log))

    def check_alive(self) -> None:
        """
        Raise when a node died.

        Raises:
            RcerrtError: naming the node and its log file.
        """
        for name, process, _ in self.processes:
            if process.poll() is not None:
                raise RcerrtError(
                    f'node {name} exited with code {process.returncode}; see '
                    f'{self.log_dir / name}.log')

    def stop(self) -> None:
        """SIGINT, then SIGTERM, then SIGKILL to every process group."""
        for sig, wait in ((signal.SIGINT, 5.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            alive = [(n, p) for n, p, _ in self.processes if p.poll() is None]
            for _, process in alive:
                try:
                    os.killpg(process.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait
            for _, process in alive:
                try:
                    process.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        for _, _, log in self.processes:
            log.close()


def _share_config() -> Path | None:
    from rcerrt_ros.planning.scenario import scenario_dirs
    folders = scenario_dirs()
    return folders[0] if folders else None


def _isolate_dds() -> str:
    """
    Put this process and the nodes it starts on a DDS domain of their own, localhost only.

    The demo's nodes must hear only each other: a planner or simulator of another program on the
    same domain would answer its requests. ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE``,
    where set, are kept (the user chose them); otherwise a domain no local participant uses is
    picked and discovery stays on this machine.

    Returns:
        The domain, described for the log.
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if os.environ.get('ROS_DOMAIN_ID'):
        return f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]} (from the environment)'
    os.environ['ROS_DOMAIN_ID'] = str(pick_free_domain_id())
    return f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]} (a free one; set ROS_DOMAIN_ID to choose)'


def executor_parameters(args: argparse.Namespace) -> dict[str, Any]:
    """
    Return the executor node's parameters of a demo run (beside ``config/executor.yaml``).

    Sim time paces the executor; its wall-clock stale-sensor check is relaxed so that a moment
    of CPU starvation on a busy machine does not end the demo (the sim-time check stays).
    """
    return {'scenario': str(resolve_scenario_path(args.scenario)), 'use_sim_time': True,
            'wall_sensor_timeout': 15.0, 'replan_time_budget': args.replan_budget,
            'replan_max_iterations': args.replan_iterations}


def run_demo(args: argparse.Namespace) -> int:
    """Run the demo; see the module docstring."""
    from rcerrt_ros.commander import RcerrtCommander
    from rcerrt_ros.planning.scenario import load_scenario
    import rclpy

    scenario = load_scenario(resolve_scenario_path(args.scenario))
    Path(args.out_dir).mkdir(parents=True, exist_ok=True)
    log_dir = Path(tempfile.mkdtemp(prefix='rcerrt_demo_logs_'))
    domain = _isolate_dds()
    env = dict(os.environ)
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    nodes = NodeProcesses(log_dir, env)
    recording = None
    print(f'[demo] scenario {scenario.name!r}, physics {args.physics}, {domain}; '
          f'node logs in {log_dir}')
    try:
        _start_nodes(nodes, args)
        rclpy.init()
        node = RcerrtCommander('rcerrt_demo', check=nodes.check_alive)
        recording = _start_recording(node, scenario, args)
        run = DemoRun(node, scenario, args, log_dir)
        outcome = run.run()
        _stop_recording(recording)
        node.destroy_node()
        return outcome
    finally:
        _stop_recording(recording)
        try:
            rclpy.try_shutdown()
        except Exception:  # noqa: BLE001 - shutting down after an error must not hide it
            pass
        nodes.stop()


def _start_nodes(nodes: NodeProcesses, args: argparse.Namespace) -> None:
    """Start gripper_sim, the executor and the planner with the demo's parameters."""
    config = _share_config()
    scenario = str(resolve_scenario_path(args.scenario))
    nodes.start('gripper_sim',
                {'scenario': scenario, 'seed': args.trial_seed,
                 'real_time_factor': min(args.real_time_factor, PLANNING_REAL_TIME_FACTOR),
                 'publish_clock': True, 'lockstep': True, 'physics': args.physics},
                config / 'gripper_sim.yaml' if config else None)
    nodes.start('executor', executor_parameters(args),
                config / 'executor.yaml' if config else None)
    nodes.start('planner', {'scenario': scenario, 'seed': args.seed},
                config / 'planner.yaml' if config else None)


class DemoRun:
    """
    One demo run over DDS: what it hears (poses, contact events, executor statuses) and its steps.

    It records the true poses, the contact events and, through the executor's status fields, the
    actions and branch decisions (:class:`~rcerrt_ros.execution.log.TraceRecorder`); then it
    plans, executes and reports the outcome.

    Args:
        node: The demo's commander node (rclpy initialised, the nodes started).
        scenario: The scenario of the run.
        args: The demo's arguments.
        log_dir: Folder of the nodes' logs, named in errors.
    """

    def __init__(self, node: Any, scenario: Any, args: argparse.Namespace, log_dir: Path) -> None:
        from geometry_msgs.msg import PoseStamped
        from rcerrt_msgs.msg import ContactEvent, ExecutorStatus
        from rcerrt_ros.nodes import conversions
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        self.node, self.scenario, self.args, self.log_dir = node, scenario, args, log_dir
        self._conversions = conversions  # the callbacks' message helpers, imported once
        self._executing = ExecutorStatus.EXECUTING
        self.started = time.monotonic()
        self.poses: list[list[float]] = []
        self.events: list[dict] = []
        self.replans: list[str] = []
        self.recorder = TraceRecorder()
        self._last_status = ''
        self._feedback_node = -1
        node.create_subscription(PoseStamped, '/gripper/ground_truth', self._on_pose, 10)
        node.create_subscription(ContactEvent, '/executor/contact_events', self._on_event, 50)
        # Every status message of the run (the executor publishes several in one control update):
        # a deep reader history, transient local to be compatible with the latched publisher.
        status_qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(ExecutorStatus, '/executor/status', self._on_status, status_qos)

    # ------------------------------------------------------------------ what it hears
    def _on_pose(self, message: Any) -> None:
        self.poses.append([self._conversions.stamp_seconds(message.header.stamp),
                           message.pose.position.x, message.pose.position.y,
                           self._conversions.planar_yaw(message.pose.orientation)])

    def _on_event(self, message: Any) -> None:
        stamp = self._conversions.stamp_seconds(message.header.stamp)
        pose = self.poses[-1][1:] if self.poses else [float('nan')] * 3
        verb = 'made' if message.in_contact else 'lost'
        print(f'[event] {message.sensor}.{message.side} contact {verb}: force '
              f'{message.force:.1f} N, normal ({message.normal.x:+.2f}, '
              f'{message.normal.y:+.2f})')
        self.events.append({'t': stamp, 'sensor': message.sensor, 'side': message.side,
                            'normal': [message.normal.x, message.normal.y],
                            'force': message.force, 'in_contact': message.in_contact,
                            'pose': pose})

    def _on_status(self, message: Any) -> None:
        if not message.message or message.message == self._last_status:
            return
        self._last_status = message.message
        print(f'[executor] {message.state}: {message.message}')
        if message.event_kind == EventKind.REPLAN:
            self.replans.append(message.message)
        if message.state == self._executing:
            self._conversions.record_status(self.recorder, message,
                                            self.poses[-1][1:] if self.poses else None)

    def _on_feedback(self, feedback: Any) -> None:
        if feedback.current_node != self._feedback_node:
            self._feedback_node = feedback.current_node
            print(f'[action] towards node {feedback.current_node}: {feedback.status}')

    def spin_until(self, condition: Any, timeout: float, what: str) -> Any:
        """Spin until ``condition()``; a timeout is an error naming ``what`` and the logs."""
        try:
            return self.node.spin_until(condition, timeout, what)
        except TimeoutError:
            raise RcerrtError(f'{what} did not happen within {timeout:.0f} s; node logs in '
                              f'{self.log_dir}') from None

    # ------------------------------------------------------------------ its steps
    def run(self) -> int:
        """Wait for the nodes, plan, execute and report; return the exit status."""
        try:
            self.node.wait_until_ready(60.0)
        except CommanderError as error:
            raise RcerrtError(f'{error}; node logs in {self.log_dir}') from None
        self.spin_until(lambda: self.poses, 60.0, 'the first ground-truth pose')
        true_start = self.poses[-1][1:]
        print('[demo] true start (drawn by the simulator from the belief, seed '
              f'{self.args.trial_seed}): ({true_start[0]:.3f}, {true_start[1]:.3f}, '
              f'{true_start[2]:.3f})')
        response = self.compute_plan()
        if response is None:
            return EXIT_FAILED
        result = self.execute(response)
        if result is None:
            return EXIT_FAILED
        return EXIT_OK if self.report(response, result, true_start) else EXIT_FAILED

    def compute_plan(self) -> Any:
        """
        Ask the planner for the plan; write it to ``plan.json`` and print its summary.

        Returns:
            The planner's response, None when planning failed.
        """
        from rcerrt_msgs.msg import PlannerOptions
        from rcerrt_msgs.srv import ComputePlan
        from rcerrt_ros.nodes.conversions import plan_from_message

        args = self.args
        options = PlannerOptions(seed=args.seed, time_budget=args.time_budget,
                                 max_iterations=args.max_iterations, planner=args.planner)
        budget = f'{args.time_budget:.0f} s'
        if args.max_iterations:
            budget = f'{args.max_iterations} iterations or {budget}'
        print(f'[demo] planning with {args.planner} (budget {budget}, seed {args.seed}) ...')
        planning = self.node.compute_plan(start=self._start_belief(), options=options)
        self.spin_until(lambda: self.node.is_task_complete(planning, 0.0),
                        args.time_budget + 60.0, 'the planning response')
        response = planning.result
        if response is None:
            raise RcerrtError(
                f'the planner ended the goal (status {planning.status}) but sent no result')
        if response.error_code != ComputePlan.Response.NONE:
            print(f'[demo] planning failed (error {response.error_code}): {response.error_msg}')
            return None
        plan = plan_from_message(response.plan)
        plan_path = Path(args.out_dir) / 'plan.json'
        plan.save(plan_path)
        statistics = response.statistics
        print(f'[demo] plan found in {response.planning_time:.2f} s (the first after '
              f'{statistics.first_solution_time:.2f} s), written to {plan_path}; predicted '
              f'success {100.0 * statistics.predicted_success:.1f} % in the planner model '
              f'({statistics.repairs} {"repair" if statistics.repairs == 1 else "repairs"})')
        print(plan.summary())
        return response

    def _start_belief(self) -> Any:
        """Return the start belief of ``--delta`` (the scenario's with that theta std), or None."""
        from rcerrt_msgs.msg import Belief, Configuration2D

        if self.args.delta is None:
            return None
        start = self.scenario.start
        mean, std = start.mean, start.std.copy()
        std[2] = self.args.delta
        return Belief(mean=Configuration2D(x=mean[0], y=mean[1], theta=mean[2]),
                      std=Configuration2D(x=std[0], y=std[1], theta=std[2]),
                      particle_count=start.particles)

    def execute(self, response: Any) -> Any:
        """Execute the plan at the demo's real-time factor; return the result, None if refused."""
        args = self.args
        self.node.set_real_time_factor(args.real_time_factor)
        replan = not args.no_replan
        mode = ' (replanning on events that match no branch)' if replan else ' (no replanning)'
        print(f'[demo] executing{mode}, the simulator at {args.real_time_factor:g} x real time '
              '...')
        execution = self.node.execute_plan(response.plan, replan_on_unexpected=replan,
                                           feedback_callback=self._on_feedback)
        if not execution.accepted:
            print('[demo] the executor rejected the plan')
            return None
        self.spin_until(lambda: self.node.is_task_complete(execution, 0.0),
                        args.execution_timeout, 'the end of the execution')
        if execution.result is None:
            raise RcerrtError(
                f'the executor ended the goal (status {execution.status}) but sent no result')
        return execution.result

    def report(self, response: Any, result: Any, true_start: list[float]) -> bool:
        """Print the outcome against the true final pose, draw the pictures; return success."""
        from rcerrt_ros.nodes.conversions import plan_from_message

        self.spin_until(lambda: self.poses, 5.0, 'a final pose')
        final = np.array(self.poses[-1][1:])
        in_goal = bool(self.scenario.goal.contains(final[None])[0])
        error = final - self.scenario.goal.center
        error[2] = wrap_angle(error[2])
        for text in result.branches_taken:
            print(f'[branch] {text}')
        for text in self.replans:
            print(f'[replan] {text}')
        success = bool(result.success) and in_goal
        print(f'[demo] executor: {"succeeded" if result.success else "failed"} '
              f'({result.error_msg or "no error"}); visited nodes {list(result.visited_nodes)}'
              + (f' (through the plans of {len(self.replans)} replan(s))' if self.replans
                 else ''))
        print(f'[demo] final true pose ({final[0]:.3f}, {final[1]:.3f}, {final[2]:.3f}); error to '
              f'the goal centre ({error[0]:+.3f} m, {error[1]:+.3f} m, {error[2]:+.3f} rad)')
        where = 'between the fingers' if in_goal else 'NOT between the fingers'
        print(f'[demo] outcome: the object is {where} -> {"SUCCESS" if success else "FAILURE"} '
              f'(wall time {time.monotonic() - self.started:.1f} s)')
        if not self.args.no_pictures:
            _pictures(plan_from_message(response.plan), self.scenario, Path(self.args.out_dir),
                      self.poses, self.events, self.recorder.actions,
                      self.recorder.branch_decisions, result, true_start, success, in_goal,
                      final, error, self.args)
        return success


def _start_recording(node, scenario, args: argparse.Namespace):
    """Record every topic of the run into ``args.record`` through the demo node (None without)."""
    if args.no_record:
        return None
    try:
        from rcerrt_ros.recording.topics import LiveRecorder, recorded_topics
        from rcerrt_ros.recording.writer import McapRecorder
    except ModuleNotFoundError as error:
        if args.record:
            raise RcerrtError(
                f'--record needs {error.name} (pip install -r requirements.txt)') from None
        print(
            f'[demo] not recording the run: {error.name} is not installed (pip install -r '
            'requirements.txt)')
        return None

    path = Path(args.record) if args.record else Path(args.out_dir) / 'demo.mcap'
    return LiveRecorder(node, McapRecorder(path),
                        recorded_topics([sensor.name for sensor in scenario.gripper.sensors]))


def _stop_recording(recording) -> None:
    """Close the recording (once) and print what it holds."""
    if recording is None or recording.recorder.closed:
        return
    recording.stop()
    counts = recording.recorder.counts
    print(f'[demo] recorded {sum(counts.values())} messages on '
          f'{sum(1 for n in counts.values() if n)} topics to {recording.recorder.path}')


def _pictures(plan, scenario, out_dir: Path, poses, events, actions, decisions, result, true_start,
              success,
              in_goal, final, error, args) -> None:
    """
    Write plan.png, run.json and run.png (matplotlib) and print their paths.

    The trace's actions and branch decisions are those recorded from ``/executor/status``
    (:func:`~rcerrt_ros.nodes.conversions.record_status`), timed by the status stamps (the
    executor's simulated time).
    """
    from rcerrt_ros.execution.trace import ExecutionTrace
    from rcerrt_ros.rendering import render_plan, render_trace

    start_time = poses[0][0] if poses else 0.0
    trace = ExecutionTrace(scenario.name, plan.planner, args.trial_seed, list(true_start),
                           {'min': scenario.goal.lower.tolist(),
                            'max': scenario.goal.upper.tolist()}, 50.0)
    trace.poses = [[p[0] - start_time, p[1], p[2], p[3]] for p in poses]
    trace.contact_events = [dict(e, t=e['t'] - start_time) for e in events]
    trace.actions = [dict(a, t=a['t'] - start_time) for a in actions]
    trace.branch_decisions = [dict(d, t=d['t'] - start_time) for d in decisions]
    trace.outcome = {'success': success, 'in_goal': in_goal,
                     'state': 'SUCCEEDED' if result.success else 'FAILED',
                     'error_code': int(result.error_code), 'error_name': '',
                     'error_msg': result.error_msg,
                     'final_pose': final.tolist(), 'pose_error': error.tolist(),
                     'visited_nodes': list(result.visited_nodes),
                     'branches_taken': list(result.branches_taken),
                     'sim_time': trace.poses[-1][0] if trace.poses else 0.0, 'wall_time': 0.0,
                     'physics': args.physics}
    trace_path = out_dir / 'run.json'
    trace.save(trace_path)
    plan_png = render_plan(plan, scenario, out_dir / 'plan.png')
    run_png = render_trace(trace, scenario, out_dir / 'run.png')
    print(f'[demo] pictures: {plan_png} (plan), {run_png} (execution); trace {trace_path}')


def _physics_text(text: str) -> str:
    """Return a ``--physics`` value, checked and in its canonical form."""
    try:
        return parse_physics(text, '--physics').spec
    except RcerrtError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def configure_demo_parser(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``demo``."""
    parser.add_argument('--scenario', default='grasp', help='scenario (default: grasp)')
    parser.add_argument('--planner', default='rcerrt', choices=('rcerrt', 'cerrt'))
    parser.add_argument('--delta', type=float, default=None,
                        help='orientation std of the start belief [rad]')
    parser.add_argument('--seed', type=int, default=0, help='planner seed (default 0)')
    parser.add_argument('--trial-seed', type=int, default=3,
                        help='seed of the true start drawn by the simulator')
    parser.add_argument('--physics', type=_physics_text, default=DEFAULT_PHYSICS,
                        metavar='NAME|key=value,...',
                        help='physics of the simulator: a preset (' + ', '.join(PRESETS)
                        + ') with optional overrides, e.g. rough,friction=0.4 '
                        '(default: %(default)s)')
    parser.add_argument('--time-budget', type=float, default=600.0,
                        help='wall-clock limit of planning [s] (default 600)')
    parser.add_argument('--max-iterations', type=int_at_least(0, MAX_ITERATION_BUDGET),
                        default=DEMO_ITERATIONS, metavar='N',
                        help='planning stops after this many extension attempts, repairs '
                             'included, or at the time budget, whichever comes first; 0 = no '
                             'limit (default %(default)s)')
    parser.add_argument('--real-time-factor', type=float, default=4.0,
                        help='simulation speed-up of the execution (default 4; while the '
                             'planner plans, the simulator runs at real time)')
    parser.add_argument('--execution-timeout', type=float, default=900.0,
                        help='wall-clock limit of the execution [s]')
    parser.add_argument('--out-dir', default='demo_output',
                        help='folder for plan.json, run.json and pictures')
    parser.add_argument('--no-pictures', action='store_true',
                        help='do not render plan.png and run.png')
    parser.add_argument('--no-replan', action='store_true',
                        help='do not replan when a contact event matches no branch (the execution '
                             'then fails)')
    parser.add_argument('--replan-budget', type=float, default=30.0,
                        help='planning time of one replan [s] (default 30)')
    parser.add_argument('--replan-iterations', type=int_at_least(0, MAX_ITERATION_BUDGET),
                        default=0, metavar='N',
                        help='also end a replan after N iterations, whichever budget ends first '
                             '(0: no limit, the default)')
    parser.add_argument('--record', metavar='FILE', default=None,
                        help='MCAP file of every message of the run (default: OUT_DIR/demo.mcap)')
    parser.add_argument('--no-record', action='store_true', help='do not record the run')


SUBCOMMANDS = {'demo': ('run the three nodes, plan and execute the scenario once',
                        configure_demo_parser, run_demo)}
