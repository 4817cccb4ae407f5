"""
What every subcommand shares: argparse value types and the exit statuses.

Exit statuses: 0 success, 1 the job ran but failed (no plan found, execution failed), 2 bad input.
"""

from __future__ import annotations

import argparse
from typing import Callable

import numpy as np
from rcerrt_ros.planning.parallel import MAX_WORKERS

#: Exit statuses of every subcommand: done, failed (no plan, an execution failed), bad input.
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def parse_number(text: str, kind: type = float) -> float | int:
    """
    Parse a number of ``kind`` (``float`` or ``int``) for an argparse type.

    Raises:
        argparse.ArgumentTypeError: naming the text that is not one.
    """
    try:
        return kind(text)
    except ValueError:
        what = 'an integer' if kind is int else 'a number'
        raise argparse.ArgumentTypeError(f'{text!r} is not {what}') from None


def positive_float(text: str) -> float:
    """Parse a finite number > 0 (an argparse type)."""
    value = parse_number(text)
    if not np.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f'must be a positive number, got {text}')
    return value


def int_at_least(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    """Make an argparse type: an integer >= ``minimum`` (and <= ``maximum`` if given)."""
    def parse(text: str) -> int:
        value = parse_number(text, int)
        if value < minimum:
            raise argparse.ArgumentTypeError(f'must be >= {minimum}, got {value}')
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f'must be <= {maximum}, got {value}')
        return value

    parse.__name__ = f'integer >= {minimum}'
    return parse


def non_negative_float(text: str) -> float:
    """Parse a finite number >= 0 (an argparse type)."""
    value = parse_number(text)
    if not np.isfinite(value) or value < 0.0:
        raise argparse.ArgumentTypeError(f'must be a non-negative number, got {text}')
    return value


def worker_count(text: str) -> int:
    """Parse a number of racing planner instances (an argparse type)."""
    value = parse_number(text, int)
    if not 1 <= value <= MAX_WORKERS:
        raise argparse.ArgumentTypeError(f'must be in [1, {MAX_WORKERS}], got {text}')
    return value
