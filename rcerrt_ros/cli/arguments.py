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


def positive_float(text: str) -> float:
    """Parse a finite number > 0 (an argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not np.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f'must be a positive number, got {text}')
    return value


def int_at_least(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    """Make an argparse type: an integer >= ``minimum`` (and <= ``maximum`` if given)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f'must be >= {minimum}, got {value}')
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f'must be <= {maximum}, got {value}')
        return value

    parse.__name__ = f'integer >= {minimum}'
    return parse


def non_negative_float(text: str) -> float:
    """Parse a finite number >= 0 (an argparse type)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not np.isfinite(value) or value < 0.0:
        raise argparse.ArgumentTypeError(f'must be a non-negative number, got {text}')
    return value


def worker_count(text: str) -> int:
    """Parse a number of racing planner instances (an argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if not 1 <= value <= MAX_WORKERS:
        raise argparse.ArgumentTypeError(f'must be in [1, {MAX_WORKERS}], got {text}')
    return value
