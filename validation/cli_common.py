"""Pieces shared by the ``railhunt`` subcommands: exit codes, usage errors, list options, path
checks, run progress on stderr and the report of an interrupted command.

Imported by :mod:`validation.cli`, :mod:`validation.nonlinear_cli` and
:mod:`validation.contact_cli`; imports none of them (no cycle).

Exit codes: :data:`EXIT_OK` (0) the command did what was asked; :data:`EXIT_FAILED` (1) it ran
but its answer is missing or partial (a run failed, a search did not converge, a check failed);
:data:`EXIT_BAD_INPUT` (2) bad input (an unknown case, an invalid file, an option out of range,
an unusable output path), nothing run; :data:`EXIT_INTERRUPTED` (130 = 128 + SIGINT) Ctrl-C.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, TextIO

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


class UsageError(ValueError):
    """A command-line option is out of range, or names an unusable path."""


class Interrupted(Exception):
    """Ctrl-C stopped a command; the message says what was interrupted and what is kept."""


class ExtendAction(argparse.Action):
    """A list option that accumulates when repeated: ``--y0 1 2 --y0 3`` gives [1, 2, 3].

    The first occurrence replaces the default (a default is never extended by what is typed);
    argparse's own ``append``/``extend`` keep the default's items, and the plain ``nargs="+"``
    silently keeps only the last occurrence.
    """

    def __call__(self, parser, namespace, values, option_string=None):
        current = getattr(namespace, self.dest, None)
        # argparse seeds the namespace with the default object itself: identity tells a default
        # from a list this action built
        if current is None or current is self.default:
            current = []
        setattr(namespace, self.dest, [*current, *values])


def _probe_directory(where: str, directory: Path) -> None:
    """Create ``directory`` (and parents) and write a temporary file in it; UsageError if not.

    ``where`` starts the message: the option and its path, e.g. "--plot out/".
    """
    folder = "this folder" if where.endswith(str(directory)) else f"its folder {directory}"
    try:
        directory.mkdir(parents=True, exist_ok=True)
        # permission bits say nothing for root or on /proc, read-only or full file systems: try it
        with tempfile.TemporaryFile(dir=directory):
            pass
    except (FileExistsError, NotADirectoryError):
        raise UsageError(f"{where}: a part of the path is a file, not a folder") from None
    except OSError as exc:
        raise UsageError(f"{where}: cannot create or write to {folder} ({exc.strerror or exc})") from None


def check_output_dir(option: str, path) -> Path:
    """The folder given to ``option`` (e.g. ``--plot``, ``--report``), created and writable.

    Raises
    ------
    UsageError
        One line naming the option and the path: an existing file, a path under a file, or a
        place that cannot be written.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option} {p}: exists and is not a folder (give a folder for the output files)")
    _probe_directory(f"{option} {p}", p)
    return p


def check_output_file(option: str, path) -> Path:
    """The file given to ``option`` (e.g. ``--store``): a regular file or absent, in a writable folder.

    Raises
    ------
    UsageError
        One line naming the option and the path.
    """
    p = Path(path)
    if p.exists() and not p.is_file():
        raise UsageError(f"{option} {p}: exists and is not a regular file")
    parent = p.parent
    if parent.exists() and not parent.is_dir():
        raise UsageError(f"{option} {p}: {parent} is a file, not a folder")
    _probe_directory(f"{option} {p}", parent)
    if p.exists() and not os.access(p, os.R_OK):
        raise UsageError(f"{option} {p}: cannot read it")
    return p


# ----------------------------------------------------------------------------- run progress
def format_duration(seconds: float) -> str:
    """``"45 s"``, ``"3 min 05 s"``, ``"1 h 02 min"`` (seconds of wall time)."""
    if not math.isfinite(seconds):
        return "?"
    s = int(round(max(seconds, 0.0)))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {(s % 3600) // 60:02d} min"


def format_run_progress(p) -> str:
    """One line for a :class:`railcore.nonlinear_speed.RunProgress`: speed, disturbance,
    simulated time, elapsed and estimated remaining wall time (at the run's mean pace so far)."""
    y0 = "" if p.y0 is None else f" from y0 = {p.y0 * 1e3:g} mm"
    left = p.elapsed * (p.t_end - p.t) / p.t if p.t > 0.0 else math.inf
    return (f"  run at V = {p.speed:.3f} m/s{y0}: t = {p.t:.2f} of {p.t_end:g} s simulated, "
            f"{format_duration(p.elapsed)} elapsed, about {format_duration(left)} left")


class ProgressPrinter:
    """Throttled progress of long runs on a stream (stderr), and the lines of finished runs.

    A run's progress shows once it has lasted ``first_after`` seconds, then at most every
    ``period`` seconds: periodic lines on a file or pipe, one line rewritten in place on a
    terminal (every ``tty_period`` seconds). :meth:`line` prints a finished run's line (after
    clearing a progress line in place); :meth:`clear` ends a progress line in place.

    Parameters
    ----------
    stream : text stream, optional
        Default ``sys.stderr`` (looked up at each write, so that tests can capture it).
    tty : bool, optional
        Rewrite one line in place (default: whether the stream is a terminal).
    first_after, period, tty_period : float
        Seconds (defaults 3, 10 and 1).
    clock : callable
        Wall clock, s (default ``time.monotonic``).
    """

    def __init__(self, stream: TextIO | None = None, *, tty: bool | None = None, first_after: float = 3.0,
                 period: float = 10.0, tty_period: float = 1.0, clock: Callable[[], float] = time.monotonic):
        self._stream = stream
        self._tty = tty
        self.first_after, self.period, self.tty_period = first_after, period, tty_period
        self.clock = clock
        self._last = -math.inf
        self._open = False  # a progress line rewritten in place is on the screen

    @property
    def stream(self) -> TextIO:
        return sys.stderr if self._stream is None else self._stream

    @property
    def tty(self) -> bool:
        if self._tty is None:
            return bool(getattr(self.stream, "isatty", lambda: False)())
        return self._tty

    def __call__(self, p) -> None:
        """Report a :class:`railcore.nonlinear_speed.RunProgress` (throttled)."""
        now = self.clock()
        if p.elapsed < self.first_after or now - self._last < (self.tty_period if self.tty else self.period):
            return
        self._last = now
        text = format_run_progress(p)
        if self.tty:
            self.stream.write("\r\033[K" + text)
            self._open = True
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def clear(self) -> None:
        """End a progress line rewritten in place (nothing to do for periodic lines)."""
        if self._open:
            self.stream.write("\r\033[K")
            self.stream.flush()
            self._open = False

    def line(self, text: str) -> None:
        """Print one line (a finished run), below no stale progress line."""
        self.clear()
        self.stream.write(text + "\n")
        self.stream.flush()

