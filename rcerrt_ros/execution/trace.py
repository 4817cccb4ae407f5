"""
The record of one plan execution in the simulator, with lossless JSON save and load.

An :class:`ExecutionTrace` holds ground truth (true poses), which the executor never saw: it is for
evaluation and pictures only. JSON schema (every number a JSON number; poses are ``[x, y, theta]``
in metres and radians, world frame, theta not wrapped; times ``t`` in seconds of simulated time
since the trial started)::

    {
      "format": "rcerrt_execution_trace",
      "version": 1,
      "scenario": "grasp",                 # scenario name
      "planner": "rcerrt",                 # planner that made the plan
      "seed": 3,                           # seed of the trial (motion and sensor noise)
      "true_start": [x, y, theta],
      "goal": {"min": [x, y, theta], "max": [x, y, theta]},
      "sample_rate": 50.0,                 # [Hz] of "poses"
      "poses": [[t, x, y, theta], ...],    # true pose, sampled at sample_rate (and at the end)
      "twists": [[t, vx, vy, omega], ...], # executor's commanded twist, world frame; an entry
                                           # whenever it changes (piecewise constant)
      "applied_twists": [[t, vx, vy, omega], ...],  # the twist sent to the gripper, i.e. the
                                           # commanded one scaled by the trial's motion noise
      "wrenches": {"left_fingertip": [[t, fx, fy, tz], ...], ...},  # true fingertip wrenches
                                           # (sensor frame), sampled with "poses" (optional)
      "contact_events": [                  # every event of the contact detector
        {"t": t, "sensor": "left_fingertip", "side": "tip", "normal": [nx, ny],
         "force": f, "in_contact": true, "pose": [x, y, theta]}, ...],
      "actions": [                         # every primitive the executor started
        {"t": t, "node": 4, "targets": [5, 6, 8], "type": "connect",
         "motion": [dx, dy, dtheta], "pose": [x, y, theta], "plan": 0}, ...],
      "branch_decisions": [                # every branch point passed
        {"t": t, "node": 4, "child": 6, "keys": ["left_fingertip.tip"],
         "text": "node 4 -> 6 on left_fingertip.tip (0.58, 0.82)", "pose": [x, y, theta],
         "plan": 0}, ...],
      "replans": [                         # every replan (optional; empty without replanning)
        {"t": t, "plan_index": 0, "node": 4, "sensed": ["left_fingertip.outer"], "travel": m,
         "pose": [x, y, theta],            # true pose when it replanned
         "status": "exact_solution", "planning_time": s, "plan_nodes": 9, "message": "...",
         "belief": {"mean": [x, y, theta], "std": [...], "particles": 30, "explained": 3,
                    "fallback": false, "contact_state": [["left_fingertip.outer", "object"]]}},
                    ...],
      "executor_log": [                    # the executor's structured log (ExecutorEvent), every
                                           # plan's in turn with a "replan" entry between them
        {"time": t, "kind": "branch", "node": 4, "message": "...", "data": {...}, "plan": 0}, ...],
      "outcome": {
        "success": true,                   # executor succeeded and the true pose is in the goal
        "in_goal": true, "state": "SUCCEEDED",
        "error_code": 0, "error_name": "NONE", "error_msg": "",
        "final_pose": [x, y, theta],
        "pose_error": [dx, dy, dtheta],    # final pose minus the goal centre (dtheta wrapped)
        "visited_nodes": [0, 1, ...], "branches_taken": ["node 4 -> 6 on ..."],
        "replans": 0,                      # replans made (optional)
        "sim_time": s, "wall_time": s}
    }

``plan`` is the index of the plan executed: 0 for the original, ``k`` after the ``k``-th successful
replan (node ids are that plan's; older traces have no ``plan`` and no ``replans``).

The normals are gripper-frame unit vectors. A renderer needs only ``poses`` (the path),
``contact_events`` (where contacts were made: ``pose``), ``branch_decisions`` and ``outcome``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import os
from pathlib import Path
from typing import Any

from rcerrt_ros.exceptions import PlanFormatError

TRACE_FORMAT = 'rcerrt_execution_trace'
TRACE_VERSION = 1


class TraceFormatError(PlanFormatError):
    """A serialised execution trace does not follow the schema of this module."""


@dataclass
class ExecutionTrace:
    """
    Ground-truth record of one execution (see the module docstring for the JSON schema).

    Attributes:
        scenario: Scenario name.
        planner: Planner that made the plan.
        seed: Seed of the trial.
        true_start: ``[x, y, theta]``.
        goal: ``{'min': [...], 'max': [...]}``.
        sample_rate: Rate of :attr:`poses` [Hz].
        poses: ``[t, x, y, theta]`` rows.
        twists: ``[t, vx, vy, omega]`` rows of the executor's command, on change.
        applied_twists: ``[t, vx, vy, omega]`` rows of the noisy twist sent to the gripper, on
            change.
        wrenches: Sensor name -> ``[t, fx, fy, tz]`` rows of its true wrench, sampled with
            :attr:`poses`.
        contact_events: Detector events with the true pose.
        actions: Primitives started, with the true pose.
        branch_decisions: Branch choices, with the true pose.
        replans: Replans (see :meth:`rcerrt_ros.execution.replan.ReplanRecord.to_dict`).
        executor_log: The executor's structured log.
        outcome: Final result.
    """

    scenario: str
    planner: str
    seed: int
    true_start: list[float]
    goal: dict[str, list[float]]
    sample_rate: float
    poses: list[list[float]] = field(default_factory=list)
    twists: list[list[float]] = field(default_factory=list)
    applied_twists: list[list[float]] = field(default_factory=list)
    wrenches: dict[str, list[list[float]]] = field(default_factory=dict)
    contact_events: list[dict[str, Any]] = field(default_factory=list)
    actions: list[dict[str, Any]] = field(default_factory=list)
    branch_decisions: list[dict[str, Any]] = field(default_factory=list)
    replans: list[dict[str, Any]] = field(default_factory=list)
    executor_log: list[dict[str, Any]] = field(default_factory=list)
    outcome: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Return the JSON document."""
        return {'format': TRACE_FORMAT, 'version': TRACE_VERSION, 'scenario': self.scenario,
                'planner': self.planner, 'seed': self.seed, 'true_start': list(self.true_start),
                'goal': {k: list(v) for k, v in self.goal.items()},
                'sample_rate': self.sample_rate,
                'poses': [list(p) for p in self.poses], 'twists': [list(t) for t in self.twists],
                'applied_twists': [list(t) for t in self.applied_twists],
                'wrenches': {name: [list(row) for row in rows] for name,
                             rows in self.wrenches.items()},
                'contact_events': [dict(e) for e in self.contact_events],
                'actions': [dict(a) for a in self.actions],
                'branch_decisions': [dict(b) for b in self.branch_decisions],
                'replans': [dict(r) for r in self.replans],
                'executor_log': [dict(e) for e in self.executor_log],
                'outcome': dict(self.outcome)}

    @classmethod
    def from_dict(cls, data: Any) -> 'ExecutionTrace':
        """
        Inverse of :meth:`to_dict`.

        Raises:
            TraceFormatError: when the document is not a trace of this version.
        """
        if not isinstance(data, dict) or data.get('format') != TRACE_FORMAT:
            raise TraceFormatError(f'not an {TRACE_FORMAT} document')
        if data.get('version') != TRACE_VERSION:
            raise TraceFormatError(
                f'unsupported trace version {data.get("version")!r} (expected {TRACE_VERSION})')
        try:
            return cls(scenario=str(data['scenario']), planner=str(data['planner']),
                       seed=int(data['seed']),
                       true_start=[float(v) for v in data['true_start']],
                       goal={str(k): [float(x) for x in v] for k, v in data['goal'].items()},
                       sample_rate=float(data['sample_rate']),
                       poses=[[float(x) for x in p] for p in data['poses']],
                       twists=[[float(x) for x in t] for t in data['twists']],
                       applied_twists=[[float(x) for x in t] for t in data['applied_twists']],
                       wrenches={str(name): [[float(x) for x in row] for row in rows]
                                 for name, rows in data.get('wrenches', {}).items()},
                       contact_events=list(data['contact_events']), actions=list(data['actions']),
                       branch_decisions=list(data['branch_decisions']),
                       replans=list(data.get('replans', [])),
                       executor_log=list(data['executor_log']), outcome=dict(data['outcome']))
        except (KeyError, TypeError, ValueError, AttributeError) as error:
            raise TraceFormatError(f'malformed execution trace: {error!r}') from error

    def to_json(self) -> str:
        """JSON text (floats written with full precision, so :meth:`from_json` is lossless)."""
        return json.dumps(self.to_dict(), allow_nan=True)

    @classmethod
    def from_json(cls, text: str) -> 'ExecutionTrace':
        """
        Inverse of :meth:`to_json`.

        Raises:
            TraceFormatError: for text that is not a trace.
        """
        try:
            data = json.loads(text)
        except json.JSONDecodeError as error:
            raise TraceFormatError(f'execution trace is not JSON: {error}') from error
        return cls.from_dict(data)

    def save(self, path: str | os.PathLike) -> None:
        """Write the trace as JSON."""
        Path(path).write_text(self.to_json(), encoding='utf-8')

    @classmethod
    def load(cls, path: str | os.PathLike) -> 'ExecutionTrace':
        """
        Read a trace written by :meth:`save`.

        Raises:
            TraceFormatError: when the file cannot be read or is not a trace.
        """
        try:
            text = Path(path).read_text(encoding='utf-8')
        except OSError as error:
            raise TraceFormatError(f'{path}: cannot read execution trace: {error}') from error
        return cls.from_json(text)
