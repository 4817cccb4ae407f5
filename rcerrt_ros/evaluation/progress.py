"""
A plain-text progress bar with an ETA (no dependency).

On a terminal the bar is redrawn in place (carriage return, padded to the previous width, cut to
the terminal's width); on
anything else (a log file, a pipe) every finished trial prints one line, so logs stay readable.
The ETA is the mean wall time per finished trial of this run times the trials left (the trials
run in parallel, so this already accounts for ``--jobs``).
"""

from __future__ import annotations

from collections.abc import Callable
import shutil
import sys
import time
from typing import TextIO


def format_duration(seconds: float) -> str:
    """``h:mm:ss`` or ``m:ss``."""
    seconds = max(0, int(round(seconds)))
    hours, rest = divmod(seconds, 3600)
    minutes, seconds = divmod(rest, 60)
    return f'{hours}:{minutes:02d}:{seconds:02d}' if hours else f'{minutes}:{seconds:02d}'


class ProgressBar:
    """
    Progress over a number of trials.

    Args:
        total: Trials to run.
        stream: Where to draw (stderr by default).
        interactive: Redraw in place; None: whether ``stream`` is a terminal.
        width: Characters of the bar itself.
        clock: Seconds, monotonic (injectable for tests).
        columns: Longest line on a terminal (None: the terminal's width).
    """

    def __init__(self, total: int, stream: TextIO | None = None, interactive: bool | None = None,
                 width: int = 24,
                 clock: Callable[[], float] = time.monotonic, columns: int | None = None) -> None:
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.interactive = bool(self.stream.isatty()) if interactive is None else interactive
        self.width = width
        self.clock = clock
        self.columns = columns
        self.done = 0
        self.running = 0
        self.last = ''
        self._started = clock()
        self._drawn = 0

    @property
    def elapsed(self) -> float:
        """Seconds since the bar was made."""
        return self.clock() - self._started

    def eta(self) -> float | None:
        """Estimated seconds left (None before the first trial finished)."""
        if self.done == 0:
            return None
        return self.elapsed / self.done * (self.total - self.done)

    def text(self) -> str:
        """Return the progress line (without the last trial's message)."""
        fraction = self.done / self.total if self.total else 1.0
        filled = int(round(fraction * self.width))
        eta = self.eta()
        return (f'[{"#" * filled}{"." * (self.width - filled)}] '
                f'{self.done:>{len(str(self.total))}}/{self.total} {100 * fraction:3.0f}%  '
                f'elapsed {format_duration(self.elapsed)}  ETA '
                f'{"?" if eta is None else format_duration(eta)}')

    def start_trial(self) -> None:
        """Count a started trial."""
        self.running += 1
        self.refresh()

    def set_running(self, count: int) -> None:
        """Set the trials running now (from an engine that starts them itself) and redraw."""
        self.running = max(0, int(count))
        self.refresh()

    def finish_trial(self, message: str) -> None:
        """Count a finished trial; ``message`` says how it ended."""
        self.running = max(0, self.running - 1)
        self.done += 1
        self.last = message
        if self.interactive:
            self.refresh()
        else:
            self.stream.write(f'{self.text()}  {message}\n')
            self.stream.flush()

    def refresh(self) -> None:
        """Redraw in place (terminals only; elsewhere a no-op)."""
        if not self.interactive:
            return
        line = f'{self.text()}  running {self.running}' + (f'  last: {self.last}' if self.last
                                                           else '')
        columns = (self.columns if self.columns is not None
                   else shutil.get_terminal_size().columns - 1)
        line = line[:max(20, columns)]
        self.stream.write('\r' + line.ljust(self._drawn))
        self.stream.flush()
        self._drawn = len(line)

    def close(self) -> None:
        """End the in-place line."""
        if self.interactive and self._drawn:
            self.stream.write('\n')
            self.stream.flush()
            self._drawn = 0
