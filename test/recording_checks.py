"""
Reading MCAP recordings back in tests.

Mcap-ros2-support's decoder, and field-by-field comparisons.
"""

from __future__ import annotations

from collections import defaultdict
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml


def read_recording(path: Path) -> dict[str, Any]:
    """
    Everything in a recording, decoded with mcap-ros2-support from the file's own schemas.

    Returns:
        ``profile``; ``channels`` (topic -> schema name, schema encoding, message encoding,
        metadata); ``messages`` (topic -> list of ``(log_time, decoded, raw bytes)``) and
        ``log_times`` (every message's log time in file order).
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    messages: dict[str, list[tuple[int, Any, bytes]]] = defaultdict(list)
    log_times: list[int] = []
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        profile = reader.get_header().profile
        summary = reader.get_summary()
        channels = {channel.topic: (summary.schemas[channel.schema_id].name,
                                    summary.schemas[channel.schema_id].encoding,
                                    channel.message_encoding, dict(channel.metadata))
                    for channel in summary.channels.values()}
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            messages[channel.topic].append((message.log_time, decoded, message.data))
            log_times.append(message.log_time)
    return {'profile': profile, 'channels': channels, 'messages': dict(messages),
            'log_times': log_times}


def check_channels(recording: dict[str, Any], types: dict[str, str]) -> None:
    """
    Check that every channel is CDR with a ros2msg schema of its topic's type and the QoS.

    The QoS is the offered QoS of the profile.
    """
    assert recording['profile'] == 'ros2'
    for topic, (schema, schema_encoding, message_encoding,
                metadata) in recording['channels'].items():
        assert schema == types[topic], (topic, schema)
        assert (schema_encoding, message_encoding) == ('ros2msg', 'cdr'), topic
        offered = yaml.safe_load(metadata['offered_qos_profiles'])
        assert isinstance(offered, list) and {'reliability', 'durability', 'history',
                                              'depth'} <= set(offered[0])


def assert_same_fields(decoded: Any, original: Any, path: str = 'message') -> None:
    """
    Check that ``decoded`` (mcap-ros2-support) has every field of ``original``, same value.

    ``original`` is an rclpy message.

    A ``float32`` field is compared at single precision: rclpy keeps the Python float it was given.
    """
    for name, field_type in original.get_fields_and_field_types().items():
        single = field_type == 'float' or field_type.startswith(('float[', 'sequence<float'))
        _assert_same(getattr(decoded, name), getattr(original, name), f'{path}.{name}', single)


def _assert_same(decoded: Any, original: Any, path: str, single: bool) -> None:
    if hasattr(original, 'get_fields_and_field_types'):
        assert_same_fields(decoded, original, path)
    elif isinstance(original, (str, bytes, bool)):
        assert decoded == original, path
    elif isinstance(original, float) and math.isnan(original):
        assert math.isnan(decoded), (path, decoded)
    elif isinstance(original, float) and single:
        assert np.float32(decoded) == np.float32(original), (path, decoded, original)
    elif isinstance(original, (int, float)):
        assert decoded == original, (path, decoded, original)
    else:  # a sequence or array of numbers or messages
        original = list(original)
        decoded = list(decoded)
        assert len(decoded) == len(original), (path, len(decoded), len(original))
        for index, (got, want) in enumerate(zip(decoded, original)):
            _assert_same(got, want.item() if hasattr(want, 'item') else want, f'{path}[{index}]',
                         single)
