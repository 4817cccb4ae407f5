"""
Pictures of plans and executions with matplotlib (Agg canvas, no display needed).

Library API:

* :func:`render_plan` (``plan, scenario, path, size=(w, h), tree=None``) writes the PNG of a
  branching plan; :func:`plan_figure` returns the figure and a :class:`PlanDrawing` (e.g. the
  drawn :class:`BranchLabel` list, one per sibling) instead.
* :func:`render_trace` (``trace, scenario, path, size, gif_path=None``) writes the PNG of one
  execution (and its animated GIF); :func:`trace_figure` and :func:`animate_trace` are the parts.
  They live in :mod:`rcerrt_ros.rendering.trace_view`, imported on first use, so that plan
  pictures do not need the execution package.

Every function returns the path it wrote, honours the requested pixel size exactly and raises
:class:`RenderError` (a :class:`~rcerrt_ros.exceptions.RcerrtError`) for bad sizes or unwritable
files, and :class:`~rcerrt_ros.exceptions.PlanFormatError` (or its subclass
:class:`~rcerrt_ros.execution.trace.TraceFormatError`) for malformed input.
"""

import importlib
from typing import Any

from rcerrt_ros.rendering.canvas import new_figure, RenderError, save_figure
from rcerrt_ros.rendering.plan_view import (BranchLabel, draw_plan, plan_figure, PlanDrawing,
                                            render_plan, SearchTree)

#: Names served from :mod:`rcerrt_ros.rendering.trace_view` on first use.
_TRACE_NAMES = ('TraceDrawing', 'animate_trace', 'draw_trace', 'render_trace', 'trace_figure')

__all__ = ['BranchLabel', 'PlanDrawing', 'RenderError', 'SearchTree', 'draw_plan', 'new_figure',
           'plan_figure',
           'render_plan', 'save_figure', *_TRACE_NAMES]


def __getattr__(name: str) -> Any:
    """Import the execution pictures when one of their names is first asked for."""
    if name in _TRACE_NAMES:
        return getattr(importlib.import_module('rcerrt_ros.rendering.trace_view'), name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
