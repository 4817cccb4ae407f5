"""
``python -m rcerrt_ros render``: pictures of a plan (PNG) or of one execution (PNG and GIF).

Usage::

    python -m rcerrt_ros render plan.json --out plan.png [--tree tree.json] [--scenario grasp]
    python -m rcerrt_ros render --trace run.json --out run.png [--gif run.gif]

The scenario is the one named in the plan or trace (a shipped name or a YAML path) unless
``--scenario`` is given. ``--width`` and ``--height`` set the exact pixel size (default 1200 x
1000). Exit codes: 0 written, 2 bad input (missing or malformed file, bad option, unwritable
output).

The drawing itself lives in :mod:`rcerrt_ros.rendering` (``render_plan``, ``render_trace``), which
needs matplotlib; this module imports it only when the subcommand runs, so that the rest of the
command line works without it.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Callable

from rcerrt_ros.cli.arguments import EXIT_OK, int_at_least, positive_float
from rcerrt_ros.exceptions import PlanFormatError, RcerrtError
from rcerrt_ros.planning.scenario import load_scenario, resolve_scenario_path, Scenario


class RenderUsageError(RcerrtError):
    """The ``render`` options do not fit together (exit code 2)."""


def configure_render_parser(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``render``."""
    parser.add_argument('plan', nargs='?', default=None, help='plan JSON file (from "plan --out")')
    parser.add_argument('--trace', default=None,
                        help='execution trace JSON file instead of a plan')
    parser.add_argument('--out', required=True, help='output PNG file')
    parser.add_argument('--gif', default=None,
                        help='with --trace: also write an animated GIF here')
    parser.add_argument('--scenario', default=None,
                        help='scenario YAML file or shipped name (default: the one named in the '
                             'input)')
    parser.add_argument('--width', type=int_at_least(1), default=1200,
                        help='picture width [px] (default 1200)')
    parser.add_argument('--height', type=int_at_least(1), default=1000,
                        help='picture height [px] (default 1000)')
    parser.add_argument('--tree', default=None,
                        help='with a plan: search tree JSON (from "plan --tree") underneath')
    parser.add_argument('--max-outlines', type=int_at_least(1), default=8,
                        help='with a plan: gripper outlines per node at most (default 8)')
    parser.add_argument('--ids', action='store_true', help='with a plan: write the node ids')
    parser.add_argument('--outline-every', type=int_at_least(1), default=None,
                        help='with --trace: gripper outline every N samples (default: about 36 by '
                             'distance)')
    parser.add_argument('--gif-frames', type=int_at_least(1), default=60,
                        help='frames of the GIF (default 60)')
    parser.add_argument('--gif-fps', type=positive_float, default=12.0,
                        help='GIF frames per second (default 12)')
    parser.add_argument('--compact', action='store_true',
                        help='write a 256-colour PNG (about a quarter of the size, e.g. for the '
                             'README)')


def _scenario(option: str | None, named: str) -> Scenario:
    return load_scenario(resolve_scenario_path(option if option is not None else named))


def _check_options(args: argparse.Namespace) -> None:
    if (args.plan is None) == (args.trace is None):
        raise RenderUsageError('render: give either a plan file or --trace TRACE (exactly one)')
    if args.trace is None and args.gif is not None:
        raise RenderUsageError('render: --gif needs --trace')
    if args.trace is not None and args.tree is not None:
        raise RenderUsageError('render: --tree goes with a plan, not with --trace')


def _make_parent(path: str | None) -> None:
    if path is not None:
        try:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise RenderUsageError(
                f'{path}: cannot create its folder: {error.strerror or error}') from error


def _named(path: str, error: PlanFormatError) -> PlanFormatError:
    """Return the error with the file name in front when its message lacks it."""
    return error if path in str(error) else type(error)(f'{path}: {error}')


def run_render(args: argparse.Namespace) -> int:
    """
    ``render``: write the picture; print one line per file written.

    Raises:
        RcerrtError: on bad input (the command line turns it into exit code 2).
    """
    _check_options(args)
    try:
        from rcerrt_ros.rendering import render_plan, SearchTree
    except ImportError as error:
        raise RenderUsageError(
            f'render needs matplotlib ({error}); install the pinned one from requirements.txt') \
            from error
    from rcerrt_ros.planning.plan import Plan
    size = (args.width, args.height)
    _make_parent(args.out)
    _make_parent(args.gif)
    if args.trace is None:
        try:
            plan = Plan.load(args.plan)
        except PlanFormatError as error:
            raise _named(args.plan, error) from error
        tree = SearchTree.load(args.tree) if args.tree is not None else None
        written = render_plan(plan, _scenario(args.scenario, plan.scenario), args.out, size, tree,
                              max_outlines=args.max_outlines, node_ids=args.ids,
                              compact=args.compact)
        print(f'plan picture written to {written}')
        return EXIT_OK
    from rcerrt_ros.execution.trace import ExecutionTrace
    from rcerrt_ros.rendering.trace_view import render_trace
    try:
        trace = ExecutionTrace.load(args.trace)
    except PlanFormatError as error:
        raise _named(args.trace, error) from error
    written = render_trace(trace, _scenario(args.scenario, trace.scenario), args.out, size,
                           args.gif, outline_every=args.outline_every, compact=args.compact,
                           gif_frames=args.gif_frames,
                           gif_fps=args.gif_fps)
    print(f'execution picture written to {written}'
          + (f', animation to {args.gif}' if args.gif else ''))
    return EXIT_OK


#: name -> (help, configure parser, run); merged into the command line by rcerrt_ros.cli.
SUBCOMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None],
                             Callable[[argparse.Namespace], int]]] = {
    'render': ('draw a plan or an execution trace as PNG (and GIF)', configure_render_parser,
               run_render),
}
