"""The topics of a run, and recording them live from DDS with raw (serialized) subscriptions."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import importlib
import time
from typing import Any

from rcerrt_ros.recording.schema import msg_file, SchemaError
from rcerrt_ros.recording.writer import McapRecorder

#: Sensor names of the shipped gripper (``/gripper/<sensor>/wrench``).
SENSORS = ('left_fingertip', 'right_fingertip')


@dataclass(frozen=True)
class RecordedTopic:
    """
    A topic of a run.

    Attributes:
        name: Topic name.
        type_name: ``pkg/msg/Type``.
        qos: ``sensor`` (best effort), ``reliable`` (volatile) or ``latched`` (transient local):
            what its publisher offers, so that a recorder matches it and gets a latched topic's
            last message.
    """

    name: str
    type_name: str
    qos: str

    def metadata(self) -> dict[str, str]:
        """
        Return the MCAP channel metadata of the ``ros2`` profile.

        The publisher's offered QoS, as rosbag2 writes it.
        """
        return {'offered_qos_profiles': offered_qos_yaml(self.qos)}


# rmw enum values: history KEEP_LAST 1; reliability RELIABLE 1, BEST_EFFORT 2; durability
# TRANSIENT_LOCAL 1, VOLATILE 2; liveliness AUTOMATIC 1. Durations 0 are the rmw defaults.
_OFFERED = {'sensor': (5, 2, 2), 'reliable': (10, 1, 2), 'latched': (1, 1, 1)}


def offered_qos_yaml(kind: str) -> str:
    """
    Return the ``offered_qos_profiles`` YAML of one publisher with the QoS ``kind``.

    See :class:`RecordedTopic`.
    """
    depth, reliability, durability = _OFFERED[kind]
    zero = '\n    sec: 0\n    nsec: 0'
    return (f'- history: 1\n  depth: {depth}\n  reliability: {reliability}\n  durability: '
            f'{durability}\n  deadline:{zero}\n  lifespan:{zero}\n  liveliness: 1\n  '
            f'liveliness_lease_duration:{zero}\n  avoid_ros_namespace_conventions: false')


def recorded_topics(sensors: Sequence[str] = SENSORS) -> list[RecordedTopic]:
    """
    Every topic the nodes publish in a run.

    Simulator, executor and planner, plus ``/tf`` where it exists.

    Args:
        sensors: Fingertip sensor names, one wrench topic each.
    """
    topics = [RecordedTopic('/clock', 'rosgraph_msgs/msg/Clock', 'reliable')]
    topics += [RecordedTopic(f'/gripper/{name}/wrench', 'geometry_msgs/msg/WrenchStamped',
                             'sensor') for name in sensors]
    topics += [RecordedTopic('/gripper/ground_truth', 'geometry_msgs/msg/PoseStamped', 'reliable'),
               RecordedTopic('/gripper/cmd_vel', 'geometry_msgs/msg/Twist', 'reliable'),
               RecordedTopic('/gripper/markers', 'visualization_msgs/msg/MarkerArray', 'reliable'),
               RecordedTopic('/executor/contact_events', 'rcerrt_msgs/msg/ContactEvent',
                             'reliable'),
               RecordedTopic('/executor/status', 'rcerrt_msgs/msg/ExecutorStatus', 'latched'),
               RecordedTopic('/executor/markers', 'visualization_msgs/msg/MarkerArray', 'latched'),
               RecordedTopic('/rcerrt/plan', 'rcerrt_msgs/msg/ReactivePlan', 'latched'),
               RecordedTopic('/rcerrt/markers', 'visualization_msgs/msg/MarkerArray', 'latched')]
    if _available('tf2_msgs/msg/TFMessage'):
        topics += [RecordedTopic('/tf', 'tf2_msgs/msg/TFMessage', 'reliable'),
                   RecordedTopic('/tf_static', 'tf2_msgs/msg/TFMessage', 'latched')]
    return topics


def message_class(type_name: str) -> Any:
    """Return the Python class of ``pkg/msg/Type``."""
    package, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def _available(type_name: str) -> bool:
    """Whether both the Python class and the ``.msg`` definition of ``type_name`` are installed."""
    try:
        message_class(type_name)
        msg_file(type_name)
    except (ImportError, AttributeError, SchemaError):
        return False
    return True


def _qos(kind: str) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliability = ReliabilityPolicy.BEST_EFFORT if kind == 'sensor' else ReliabilityPolicy.RELIABLE
    durability = (DurabilityPolicy.TRANSIENT_LOCAL if kind == 'latched'
                  else DurabilityPolicy.VOLATILE)
    return QoSProfile(depth=200, history=HistoryPolicy.KEEP_LAST, reliability=reliability,
                      durability=durability)


class LiveRecorder:
    """
    Records topics of a running system into an MCAP file through raw subscriptions of ``node``.

    Each message is written as the CDR bytes it arrived with, logged at its arrival (wall clock,
    nanoseconds since the epoch), as ``ros2 bag record`` does. The subscriptions run whenever the
    node is spun.

    Args:
        node: The node that subscribes (e.g. a :class:`~rcerrt_ros.commander.RcerrtCommander`).
        recorder: The file.
        topics: What to record (default: :func:`recorded_topics`).
    """

    def __init__(self, node: Any, recorder: McapRecorder,
                 topics: Sequence[RecordedTopic] | None = None) -> None:
        self.node = node
        self.recorder = recorder
        self._last_time = 0
        self._subscriptions = []
        for topic in topics if topics is not None else recorded_topics():
            recorder.register(topic.name, topic.type_name, topic.metadata())
            self._subscriptions.append(node.create_subscription(
                message_class(topic.type_name), topic.name, self._writer(topic.name),
                _qos(topic.qos), raw=True))

    def _writer(self, topic: str):
        def write(data: bytes) -> None:
            # Log times never decrease, even when the wall clock is stepped back.
            self._last_time = max(self._last_time, time.time_ns())
            self.recorder.write(topic, data, self._last_time)
        return write

    def stop(self) -> None:
        """Destroy the subscriptions and close the file."""
        for subscription in self._subscriptions:
            self.node.destroy_subscription(subscription)
        self._subscriptions.clear()
        self.recorder.close()
