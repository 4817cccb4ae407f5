"""
An MCAP file of ROS 2 messages (CDR) with ``ros2msg`` schemas.

Readable by Foxglove and ``ros2 bag``.
"""

from __future__ import annotations

import os
from pathlib import Path

from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import CompressionType, Writer
from rcerrt_ros.recording.schema import message_definition

LIBRARY = 'rcerrt_ros'


class McapRecorder:
    """
    Writes serialized ROS 2 messages to an MCAP file (profile ``ros2``, zstd chunks).

    A topic is registered once with its type (the schema is built from the ``.msg`` files, see
    :mod:`rcerrt_ros.recording.schema`); messages are written as CDR bytes with their log and
    publish times in nanoseconds. Use as a context manager or call :meth:`close`.

    Args:
        path: The file to write (its folder is created).
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = open(self.path, 'wb')
        self._writer = Writer(self._stream, compression=CompressionType.ZSTD)
        self._writer.start(profile=Profile.ROS2, library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequences: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self.closed = False

    def register(self, topic: str, type_name: str, metadata: dict[str, str] | None = None) -> None:
        """
        Register ``topic`` of ``type_name`` (``pkg/msg/Type``).

        A topic registered already is kept.
        """
        if topic in self._channels:
            return
        if type_name not in self._schemas:
            definition = message_definition(type_name).encode('utf-8')
            self._schemas[type_name] = self._writer.register_schema(type_name, SchemaEncoding.ROS2,
                                                                    definition)
        self._channels[topic] = self._writer.register_channel(topic, MessageEncoding.CDR,
                                                              self._schemas[type_name],
                                                              metadata or {})
        self._sequences[topic] = 0
        self.counts[topic] = 0

    def write(self, topic: str, data: bytes, log_time: int,
              publish_time: int | None = None) -> None:
        """
        Write one serialized message of a registered topic.

        Args:
            topic: The topic.
            data: CDR bytes (``rclpy.serialization.serialize_message`` or a raw subscription's).
            log_time: [ns] when it was recorded.
            publish_time: [ns] when it was published (default: ``log_time``).
        """
        if self.closed:
            return
        self._sequences[topic] += 1
        self.counts[topic] += 1
        self._writer.add_message(self._channels[topic], log_time=int(log_time), data=bytes(data),
                                 publish_time=int(log_time if publish_time is None
                                                  else publish_time),
                                 sequence=self._sequences[topic])

    def close(self) -> None:
        """Write the summary and close the file (idempotent)."""
        if self.closed:
            return
        self.closed = True
        self._writer.finish()
        self._stream.close()

    def __enter__(self) -> McapRecorder:
        """Return the recorder."""
        return self

    def __exit__(self, *exc_info: object) -> None:
        """Close the file."""
        self.close()
