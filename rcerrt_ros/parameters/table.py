"""
A node's parameters as one table: a frozen dataclass whose fields carry the metadata (ROS-free).

Each field of a table is one ROS parameter: its name, type (the field's annotation), default,
unit, range, description and whether it is read-only. From the table come

* the ``declare_parameter`` calls with their descriptors (:mod:`rcerrt_ros.nodes.parameters`),
* the parameter file ``config/<node>.yaml`` (:func:`config_document`),
* the table in ``docs/ros-interface.md`` (:func:`docs_table`),
* the node class's ``Parameters:`` docstring section (:func:`docstring_section`).

``python -m rcerrt_ros.parameters --write`` writes the file and the docs table from the tables,
and a test checks that they agree, so a default is written once. A parameter file may set a value
other than the node's default where a launched system needs it (``config``, with the reason in
``config_note``): a node started without the file keeps the table's default.
"""

from __future__ import annotations

from dataclasses import dataclass, Field, field, fields, MISSING
import functools
import json
import math
import re
import textwrap
import typing
from typing import Any

import yaml

#: Python types of parameter values, and the ROS parameter type each one is declared as.
ROS_TYPES = {bool: 'bool', int: 'integer', float: 'double', str: 'string',
             tuple[float, ...]: 'double_array'}
#: Column of the comments in a parameter file, and its line width.
_COMMENT_COLUMN = 32
_LINE_WIDTH = 99


class _Unset:
    """The type of :data:`UNSET`."""

    def __repr__(self) -> str:
        return 'UNSET'


#: A parameter file value that is the node's default.
UNSET = _Unset()


@dataclass(frozen=True)
class ParameterSpec:
    """
    One parameter of a node, as its table states it.

    Attributes:
        name: Parameter name.
        value_type: Python type of its value (a key of :data:`ROS_TYPES`).
        default: The node's default.
        description: What it does, plain text, one sentence or a few (descriptor, file comment,
            docs).
        unit: Unit in brackets' words, e.g. ``Hz`` or ``s, wall clock``; empty for none.
        low: Smallest value allowed (numbers), or None.
        high: Largest value allowed (numbers), or None.
        read_only: Whether it can only be set at start-up.
        details: More for the docs table (Markdown), empty for none.
        config: Value in ``config/<node>.yaml`` when it differs from ``default``, else
            :data:`UNSET`.
        config_note: Why the file sets ``config`` (its comment there).
    """

    name: str
    value_type: type
    default: Any
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    read_only: bool = True
    details: str = ''
    config: Any = UNSET
    config_note: str = ''

    @property
    def ros_type(self) -> str:
        """Return the ROS parameter type name (``double``, ``double_array``...)."""
        return ROS_TYPES[self.value_type]

    @property
    def config_value(self) -> Any:
        """Return the value in the parameter file."""
        return self.default if self.config is UNSET else self.config

    @property
    def summary(self) -> str:
        """Return the unit in brackets, then the description: the descriptor's text."""
        return f'[{self.unit}] {self.description}' if self.unit else self.description

    def range_text(self) -> str:
        """Return the range in words (``10 to 1000``, ``at least 0``), empty without one."""
        if self.low is not None and self.high is not None:
            return f'{_number(self.low)} to {_number(self.high)}'
        if self.low is not None:
            return f'at least {_number(self.low)}'
        if self.high is not None:
            return f'at most {_number(self.high)}'
        return ''


def parameter(default: Any, description: str, *, unit: str = '', low: float | None = None,
              high: float | None = None, settable: bool = False, details: str = '',
              config: Any = UNSET, config_note: str = '') -> Any:
    """
    Return a table field: one parameter with its default and metadata.

    Args:
        default: The node's default (a tuple for an array).
        description: What it does (plain text: it goes into descriptors and YAML comments).
        unit: Unit, e.g. ``Hz``; empty for none.
        low: Smallest allowed value (numbers only).
        high: Largest allowed value (numbers only).
        settable: Whether it can be set while the node runs (else read-only).
        details: More for the docs table (Markdown).
        config: Value in the node's parameter file when it differs from ``default``.
        config_note: Why the parameter file sets ``config``.

    Returns:
        A dataclass field.
    """
    if (config is UNSET) != (not config_note):
        raise ValueError(f'{description!r}: config and config_note go together')
    metadata = {'description': description, 'unit': unit, 'low': low, 'high': high,
                'read_only': not settable, 'details': details, 'config': config,
                'config_note': config_note}
    return field(default=default, metadata=metadata)


@functools.cache
def parameter_specs(table: type) -> tuple[ParameterSpec, ...]:
    """
    Return the parameters of a table class, in field order.

    Raises:
        TypeError: for a field without parameter metadata or of a type ROS has no parameter for.
    """
    hints = typing.get_type_hints(table)
    specs = []
    for item in fields(table):
        if 'description' not in item.metadata:
            raise TypeError(f'{table.__name__}.{item.name} is not declared with parameter()')
        value_type = hints[item.name]
        if value_type not in ROS_TYPES:
            raise TypeError(f'{table.__name__}.{item.name}: no ROS parameter type for '
                            f'{value_type!r}')
        specs.append(ParameterSpec(name=item.name, value_type=value_type,
                                   default=_field_default(item), **item.metadata))
    return tuple(specs)


def _field_default(item: Field) -> Any:
    if item.default is MISSING:
        raise TypeError(f'parameter {item.name} has no default')
    return item.default


def coerce(spec: ParameterSpec, value: Any) -> Any:
    """Return a parameter value as the table's type (ROS arrays come as lists or arrays)."""
    if spec.value_type is tuple[float, ...]:
        return tuple(float(item) for item in value)
    return spec.value_type(value)


@dataclass(frozen=True)
class NodeTable:
    """
    The parameter table of one node, with what its parameter file adds.

    Attributes:
        node: Node name, also the file name ``config/<node>.yaml`` and its top-level key.
        parameters: The table class (a frozen dataclass of :func:`parameter` fields).
        config_header: Comment lines at the top of the parameter file (without ``#``).
        standard: Standard parameters the file sets (``use_sim_time``): name -> (value,
            comment).
    """

    node: str
    parameters: type
    config_header: tuple[str, ...]
    standard: dict[str, tuple[Any, str]] = field(default_factory=dict)

    @property
    def specs(self) -> tuple[ParameterSpec, ...]:
        """Return the parameters, in table order."""
        return parameter_specs(self.parameters)


def yaml_value(value: Any) -> str:
    """Return a value as it is written in a parameter file (flow style, YAML 1.1 safe)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f'a parameter file cannot hold {value!r}')
        return repr(value)
    if isinstance(value, (tuple, list)):
        return '[' + ', '.join(yaml_value(item) for item in value) + ']'
    if isinstance(value, str) and value and yaml.safe_load(value) == value and ':' not in value:
        return value
    if isinstance(value, int):
        return str(value)
    return json.dumps(value)


def _commented(code: str, comment: str) -> list[str]:
    """One ``code  # comment`` entry, the comment wrapped onto aligned continuation lines."""
    if not comment:
        return [code]
    column = max(_COMMENT_COLUMN, len(code) + 1)
    lines = textwrap.wrap(comment, width=_LINE_WIDTH - column - 2) or ['']
    return [f'{code:<{column}}# {lines[0]}'] + [f'{"":<{column}}# {line}' for line in lines[1:]]


def config_document(table: NodeTable) -> str:
    """
    Return the text of ``config/<node>.yaml``: every parameter of the table with a comment.

    A value that differs from the node's default says why, and what the default is.
    """
    lines = [f'# {line}'.rstrip() for line in table.config_header]
    lines += [f'{table.node}:', '  ros__parameters:']
    for name, (value, comment) in table.standard.items():
        lines += _commented(f'    {name}: {yaml_value(value)}', comment)
    for spec in table.specs:
        comment = spec.summary
        if spec.config is not UNSET:
            comment += f'. Set here: {spec.config_note} (node default {yaml_value(spec.default)})'
        lines += _commented(f'    {spec.name}: {yaml_value(spec.config_value)}', comment)
    return '\n'.join(lines) + '\n'


def docs_table(table: NodeTable) -> str:
    """
    Return the Markdown table of a node's parameters, as in ``docs/ros-interface.md``.

    Names in the plain-text descriptions (parameters, topics, files, error codes) are set as code.
    """
    names = {spec.name for spec in table.specs} | set(table.standard) | {'use_sim_time'}
    rows = ['| parameter | default | what |', '| --- | --- | --- |']
    for spec in table.specs:
        what = spec.summary.rstrip('.')
        extra = [part for part in (spec.range_text(),
                                   '' if spec.read_only else 'settable') if part]
        if extra:
            what += f' ({"; ".join(extra)})'
        if spec.config is not UNSET:
            what += f'. `config/{table.node}.yaml` sets `{yaml_value(spec.config)}`: ' + (
                spec.config_note)
        what = _code_spans(what, names)
        if spec.details:
            what += f'. {spec.details[0].upper()}{spec.details[1:]}'
        rows.append(f'| `{spec.name}` | `{yaml_value(spec.default)}` | {what} |')
    return '\n'.join(rows) + '\n'


def _code_spans(text: str, names: set[str]) -> str:
    """Set as code the parameter names with an underscore, topics, files and error codes."""
    words = sorted((name for name in names if '_' in name), key=len, reverse=True)
    pattern = '|'.join([r'/[A-Za-z_][\w/]*', r'config/[\w.]+', r'(?:planner|gripper|options|start)'
                        r'\.[a-z_]+', r'[A-Z][A-Z_]{4,}'] + [re.escape(word) for word in words])
    return re.sub(rf'(?<![\w`/.])(?:{pattern})(?![\w`/])', lambda match: f'`{match[0]}`', text)


def docstring_section(table: NodeTable, indent: str = '    ') -> str:
    """
    Return a Google-style ``Parameters:`` section listing the table, for a node's docstring.

    Args:
        table: The node's table.
        indent: Indentation of the section's heading.
    """
    lines = ['', f'{indent}Parameters (:class:`{table.parameters.__module__}.'
                 f'{table.parameters.__name__}`; defaults in ``config/{table.node}.yaml``):']
    for spec in table.specs:
        access = 'read-only' if spec.read_only else 'settable'
        head = f'{spec.name} ({spec.ros_type}, default {yaml_value(spec.default)}, {access}): '
        body = textwrap.wrap(head + spec.summary, width=_LINE_WIDTH - len(indent) - 8)
        lines.append(f'{indent}    {body[0]}')
        lines += [f'{indent}        {line}' for line in body[1:]]
    return '\n'.join(lines) + '\n'


def _number(value: float) -> str:
    return str(value) if isinstance(value, int) else f'{value:g}'
