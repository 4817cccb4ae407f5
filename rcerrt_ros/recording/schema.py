"""
ROS 2 message definitions as MCAP schemas (``ros2msg`` encoding), as rosbag2 writes them.

A schema's data is the ``.msg`` text of the topic's type followed by the text of every type it
uses, directly or through other types, each once and after a separator line of 80 ``=`` and a
``MSG: <package>/<Type>`` line. Readers (Foxglove, ``ros2 bag``, mcap-ros2-support) decode the
messages from that text alone, without the packages installed.

The ``.msg`` files are read from ``share/<package>/msg/`` of every ament prefix (the venv on the
no-ROS route, the install space on a colcon route) and, for rcerrt_msgs, from the source tree's
``msg_schemas/msg/`` when it is not installed.
"""

from __future__ import annotations

import os
from pathlib import Path
import re
import sys

from rcerrt_ros.exceptions import RcerrtError

#: Field types that are not messages.
PRIMITIVE_TYPES = frozenset({'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8',
                             'int16', 'uint16',
                             'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'})

SEPARATOR = '=' * 80

_SOURCE_SCHEMAS = Path(__file__).resolve().parents[2] / 'msg_schemas' / 'msg'
_FIELD_TYPE = re.compile(r'^\s*([A-Za-z][\w/]*)')


class SchemaError(RcerrtError):
    """A message definition cannot be found or read."""


def _prefixes() -> list[Path]:
    prefixes = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return list(dict.fromkeys(prefixes + [Path(sys.prefix)]))


def msg_file(type_name: str) -> Path:
    """
    Return the ``.msg`` file of ``type_name`` (``pkg/msg/Type`` or ``pkg/Type``).

    Raises:
        SchemaError: when no prefix holds it.
    """
    package, _, name = _split(type_name)
    candidates = [prefix / 'share' / package / 'msg' / f'{name}.msg' for prefix in _prefixes()]
    if package == 'rcerrt_msgs' and _SOURCE_SCHEMAS.is_dir():
        candidates.append(_SOURCE_SCHEMAS / f'{name}.msg')
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise SchemaError(
        f'no definition of {type_name} in {", ".join(str(c.parent) for c in candidates)}')


def _split(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], 'msg', parts[2]
    if len(parts) == 2:
        return parts[0], 'msg', parts[1]
    raise SchemaError(f'not a message type name: {type_name!r} (expected pkg/msg/Type)')


def field_types(text: str, package: str) -> list[str]:
    """
    Return the message types (``pkg/Type``) of the fields of a ``.msg`` text, in order, each once.

    Args:
        text: The ``.msg`` text.
        package: Its package, for types named without one.
    """
    found: list[str] = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        match = _FIELD_TYPE.match(line)
        if not match or len(line.split()) < 2:
            continue
        base = re.sub(r'<=\d+$', '', match.group(1))
        if base in PRIMITIVE_TYPES:
            continue
        full = base if '/' in base else f'{package}/{base}'
        if full not in found:
            found.append(full)
    return found


def message_definition(type_name: str) -> str:
    """
    Return the full definition text of ``type_name``.

    Its ``.msg`` and every nested type's, as rosbag2 writes it.

    Args:
        type_name: E.g. ``geometry_msgs/msg/WrenchStamped``.

    Raises:
        SchemaError: when a definition is missing.
    """
    package, _, name = _split(type_name)
    root = f'{package}/{name}'
    texts: dict[str, str] = {}
    pending = [root]
    while pending:
        current = pending.pop(0)
        if current in texts:
            continue
        texts[current] = msg_file(current).read_text(encoding='utf-8')
        pending += [t for t in field_types(texts[current], current.split('/')[0])
                    if t not in texts]
    parts = [texts.pop(root).rstrip('\n')]
    parts += [f'{SEPARATOR}\nMSG: {nested}\n{text.rstrip()}' for nested, text in texts.items()]
    return '\n'.join(parts) + '\n'
