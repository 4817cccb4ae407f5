"""
Watching the processes an execution depends on: sensor publishers, the clock, the planner (no ROS).

The executor node feeds :class:`SourceMonitor` with what it sees of the ROS graph (the publishers
of every wrench topic, by GID and node, and whether the planner's service is offered) and with
jumps of its clock; the monitor turns these into readable *reports* of availability changes (for
``/executor/status``) and, while a run is active, into a :class:`SourceFault` that ends the run:

* a wrench topic whose last publisher left the graph: ``SENSORS_LOST`` (the simulator or driver
  stopped; a process that is killed without shutting down stays in the graph until DDS notices
  its lease ran out, which is why the stale-sensor timeouts remain the first line of defence);
* a restarted source on a wrench topic that already had a publisher: ``SENSORS_RESTARTED``. That is
  a new publisher replacing one that left in the same observation, or a new publisher of a node
  that already publishes there (a restart after a kill, while the dead one is still listed; a
  publisher first listed without its node name is judged once discovery names it);
* the clock jumping back (a restarted simulator publishes ``/clock`` from 0 again):
  ``SENSORS_RESTARTED``.

A publisher that leaves while others remain on the topic is reported but is no fault (the stale
check still guards the readings); so is one of another node joining (a test or a tool publishing
there, or a publisher that discovery lists late on a loaded machine, after a run has started). A
topic that had no publisher at all and gets one is the sensor coming up, no fault either. Between
runs every change is only reported: the next run starts from the sources that are there. The first
observation is the baseline: it reports what is available, and a source missing there is reported
once it appears (at start-up the graph is still being discovered).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from rcerrt_ros.execution.executor import ExecutionErrorCode

#: What the graph lists as the node of an endpoint whose participant is not fully discovered yet.
UNKNOWN_NODE = '_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_'


@dataclass(frozen=True)
class Publisher:
    """
    One publisher of a topic as the ROS graph lists it.

    Publishers are the same when their GIDs are.

    Attributes:
        gid: The endpoint's global id (unique per process run: a restarted node gets a new one).
        node: Fully qualified name of its node, e.g. ``/gripper_sim`` (early in discovery the graph
            may not know it yet: :data:`UNKNOWN_NODE`); not compared.
    """

    gid: bytes
    node: str = field(compare=False)


@dataclass(frozen=True)
class SourceFault:
    """
    Why a run has to stop because a source went away or restarted.

    Attributes:
        code: ``SENSORS_LOST`` or ``SENSORS_RESTARTED``.
        message: Readable reason naming the topic, the node and what changed.
    """

    code: ExecutionErrorCode
    message: str


@dataclass(frozen=True)
class SourceReport:
    """
    One availability change.

    Attributes:
        text: Readable line, e.g. ``sensors lost: /gripper/left_fingertip/wrench lost its last
            publisher ...``.
        problem: True when something went away or restarted, False when it became available.
    """

    text: str
    problem: bool = True


@dataclass(frozen=True)
class SourceChange:
    """
    The outcome of one observation.

    Attributes:
        reports: The availability changes (empty when nothing changed).
        fault: The fault for the active run, or None.
    """

    reports: tuple[SourceReport, ...] = ()
    fault: SourceFault | None = None


def _nodes(publishers: Iterable[Publisher]) -> str:
    """Return the node names of ``publishers`` for a message, e.g. ``/gripper_sim``."""
    names = sorted({p.node if p.node != UNKNOWN_NODE else 'a node not discovered yet'
                    for p in publishers})
    return ', '.join(names) if names else 'no node'


def _second_instances(candidates: Iterable[Publisher],
                      publishers: frozenset[Publisher]) -> frozenset[Publisher]:
    """
    Return the ``candidates`` whose (known) node has another publisher among ``publishers``.

    A restarted process.
    """
    twins = set()
    for candidate in candidates:
        if candidate.node == UNKNOWN_NODE:
            continue
        if any(other.gid != candidate.gid and other.node == candidate.node
               for other in publishers):
            twins.add(candidate)
    return frozenset(twins)


class SourceMonitor:
    """
    Turns observations of the sensor publishers, the clock and the planner into reports and faults.

    Args:
        topics: Wrench topic per sensor name, e.g. ``{'left_fingertip':
            '/gripper/left_fingertip/wrench'}``.
        planner: Name of the planner's service for the reports, or empty when it is not watched.
    """

    def __init__(self, topics: Mapping[str, str], planner: str = '') -> None:
        self.topics = dict(topics)
        self.planner = planner
        self._publishers: dict[str, frozenset[Publisher]] | None = None
        self._planner_available: bool | None = None
        self._run_active = False

    @property
    def planner_available(self) -> bool | None:
        """
        Whether the planner's service was offered at the last observation.

        None: not observed.
        """
        return self._planner_available

    @property
    def sensors_available(self) -> bool | None:
        """
        Whether every wrench topic had a publisher at the last observation.

        None: not observed.
        """
        if self._publishers is None:
            return None
        return all(self._publishers.values())

    def begin_run(self) -> None:
        """Start a run: from now on lost and new sensor publishers are faults."""
        self._run_active = True

    def end_run(self) -> None:
        """End the run: changes are only reported again."""
        self._run_active = False

    def observe(self, publishers: Mapping[str, Iterable[Publisher]],
                planner_available: bool | None = None) -> SourceChange:
        """
        One look at the graph.

        Args:
            publishers: The publishers per sensor name (every sensor of ``topics``).
            planner_available: Whether the planner's service is offered; None when not watched.

        Returns:
            The reports and, while a run is active, the first fault this observation shows.
        """
        current = {sensor: frozenset(publishers.get(sensor, ())) for sensor in self.topics}
        # The first observation is compared with nothing: it reports what is there, and no fault.
        previous = self._publishers or {sensor: frozenset() for sensor in self.topics}
        self._publishers = current
        lost, restarted, reports = self._compare(previous, current)
        fault: SourceFault | None = None
        if self._run_active and lost:
            fault = SourceFault(ExecutionErrorCode.SENSORS_LOST, lost[0])
        elif self._run_active and restarted:
            fault = SourceFault(ExecutionErrorCode.SENSORS_RESTARTED, restarted[0])
        if planner_available is not None and self.planner:
            if planner_available != bool(self._planner_available):
                reports.append(SourceReport(f'planner service {self.planner} is available', False)
                               if planner_available
                               else SourceReport(f'planner service {self.planner} went away'))
            self._planner_available = planner_available
        return SourceChange(tuple(reports), fault)

    def _compare(self, previous: dict[str, frozenset[Publisher]],
                 current: dict[str, frozenset[Publisher]]) -> tuple[list[str], list[str],
                                                                    list[SourceReport]]:
        """(lost messages, restart messages, reports) between two observations."""
        lost: list[str] = []
        restarted: list[str] = []
        others: list[SourceReport] = []
        appeared: list[str] = []
        for sensor, topic in self.topics.items():
            before, now = previous[sensor], current[sensor]
            gone, new = before - now, now - before
            # Publishers listed before without a node name that discovery has named since.
            unnamed = {p.gid for p in before if p.node == UNKNOWN_NODE}
            named = {p for p in now - new if p.gid in unnamed and p.node != UNKNOWN_NODE}
            if before and not now:
                lost.append(f'{topic} lost its last publisher ({_nodes(gone)} left the graph: the '
                            'sensor source stopped)')
            elif before and new and gone:
                restarted.append(f'new publisher on {topic} ({_nodes(new)}, replacing one of '
                                 f'{_nodes(gone)}): the sensor source restarted')
            elif before and (new or named):
                twins = _second_instances(new | named, now)
                if twins:
                    restarted.append(f'new publisher on {topic} ({_nodes(twins)}, which already '
                                     'published there): the sensor source restarted')
                elif new:
                    others.append(SourceReport(f'a publisher of {topic} joined ({_nodes(new)}); '
                                               f'{_nodes(now - new)} still publishes', False))
            elif not before and now:
                appeared.append(f'{topic} ({_nodes(now)})')
            elif gone:
                others.append(
                    SourceReport(
                        f'a publisher of {topic} left ({_nodes(gone)}); {_nodes(now)} remains'))
        reports = ([SourceReport(f'sensors lost: {m}') for m in lost]
                   + [SourceReport(f'sensors restarted: {m}') for m in restarted] + others)
        if appeared:
            reports.append(SourceReport(f'sensors available: {", ".join(appeared)}', False))
        return lost, restarted, reports

    def clock_jumped(self, before: float, after: float) -> SourceChange:
        """
        Return the node clock jumped back from ``before`` to ``after`` [s].

        Returns:
            A report and, while a run is active, a ``SENSORS_RESTARTED`` fault.
        """
        message = (f'the clock jumped back by {before - after:.2f} s (from {before:.2f} s to '
                   f'{after:.2f} s): the /clock source (simulator) restarted')
        fault = SourceFault(ExecutionErrorCode.SENSORS_RESTARTED,
                            message) if self._run_active else None
        return SourceChange((SourceReport(message),), fault)
