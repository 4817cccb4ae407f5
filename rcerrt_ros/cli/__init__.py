"""
The ROS-free command line: ``python -m rcerrt_ros <subcommand>``.

One module per subcommand (:mod:`~rcerrt_ros.cli.plan`, :mod:`~rcerrt_ros.cli.demo`,
:mod:`~rcerrt_ros.cli.bench`, :mod:`~rcerrt_ros.cli.render`), each registering itself in its
``SUBCOMMANDS``; what they share is in :mod:`~rcerrt_ros.cli.arguments`. Exit codes: 0 success,
1 the job ran but failed (no plan found, execution failed), 2 bad input.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from typing import Callable

from rcerrt_ros.cli.arguments import EXIT_BAD_INPUT
from rcerrt_ros.exceptions import RcerrtError

#: The subcommands' modules; ``plan`` needs nothing beyond the core, the others may be absent.
SUBCOMMAND_MODULES = ('rcerrt_ros.cli.plan', 'rcerrt_ros.cli.demo', 'rcerrt_ros.cli.bench',
                      'rcerrt_ros.cli.render')
#: name -> (help, configure parser, run), filled by :func:`register_subcommands`.
SUBCOMMANDS: dict[str, tuple[str, Callable[[argparse.ArgumentParser], None],
                             Callable[[argparse.Namespace], int]]] = {}


def register_subcommands() -> None:
    """Add the subcommands whose modules exist (a package built without one goes on)."""
    for module_name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as error:
            if error.name != module_name:
                raise
            continue
        SUBCOMMANDS.update(module.SUBCOMMANDS)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m rcerrt_ros``."""
    logging.basicConfig(level=logging.WARNING, format='%(levelname)s %(name)s: %(message)s')
    register_subcommands()
    parser = argparse.ArgumentParser(prog='python -m rcerrt_ros',
                                     description=__doc__.strip().splitlines()[0])
    commands = parser.add_subparsers(dest='command', required=True)
    for name, (help_text, configure, _) in SUBCOMMANDS.items():
        configure(commands.add_parser(name, help=help_text))
    args = parser.parse_args(argv)
    try:
        return SUBCOMMANDS[args.command][2](args)
    except RcerrtError as error:
        print(f'error: {error}', file=sys.stderr)
        return EXIT_BAD_INPUT
