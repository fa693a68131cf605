"""Where a result came from: the railhunt version and commit, the libraries, the date, the command.

:func:`provenance` collects it once per output file; :meth:`Provenance.to_dict` is the
JSON object that ``railhunt validate`` writes into metrics.json (and at the top of
REPORT.md), and that other commands can add to their JSON output. Collecting it never
fails: what cannot be found is recorded as None or ``"not installed"``.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

#: Distributions whose versions are recorded (import names differ for none of them).
LIBRARIES = ("numpy", "scipy", "matplotlib", "numba", "exudyn")

#: The folder holding the railhunt packages (railcore/, native_model/, ...): a git checkout's
#: top level for a source install, site-packages for a wheel.
SOURCE_DIR = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Provenance:
    """What produced a result.

    Attributes
    ----------
    railhunt : str
        railhunt version (:data:`railcore.__version__`).
    git_commit : str or None
        ``git rev-parse HEAD`` of the source checkout, with ``"-dirty"`` appended when
        tracked files have uncommitted changes; None when railhunt does not run from a git
        checkout (an installed wheel) or git is not available.
    date_utc : str
        When it was collected, UTC, ISO 8601 to the second (``"2025-01-31T12:00:00+00:00"``).
    command : tuple of str
        The command line (``sys.argv``).
    versions : dict of str to str
        Python and the libraries of :data:`LIBRARIES` (``"not installed"`` if absent).
    """

    railhunt: str
    git_commit: str | None
    date_utc: str
    command: tuple[str, ...]
    versions: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready: ``{"railhunt", "git_commit", "date_utc", "command", "versions"}``."""
        return {"railhunt": self.railhunt, "git_commit": self.git_commit, "date_utc": self.date_utc,
                "command": list(self.command), "versions": dict(self.versions)}


def git_commit(directory: str | Path = SOURCE_DIR, timeout: float = 10.0) -> str | None:
    """The commit of the git checkout at ``directory``, ``"<sha>-dirty"`` with uncommitted changes.

    Parameters
    ----------
    directory : path
        Must be the top level of the checkout (default :data:`SOURCE_DIR`), so that a
        railhunt installed into a virtual environment *inside* some git repository does not
        report that repository's commit.
    timeout : float
        Seconds allowed for each git call.

    Returns
    -------
    str or None
        None when ``directory`` is not the top level of a git checkout, git is missing, or
        any git call fails. Untracked files do not make it dirty (as ``git describe --dirty``).
    """
    env = dict(os.environ, GIT_OPTIONAL_LOCKS="0", LC_ALL="C")  # status must not take the index lock

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(directory), *args], capture_output=True, text=True,
                              timeout=timeout, check=True, env=env).stdout.strip()

    try:
        if Path(git("rev-parse", "--show-toplevel")).resolve() != Path(directory).resolve():
            return None
        head = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, ValueError, subprocess.SubprocessError):
        return None
    return head + ("-dirty" if dirty else "") if head else None


def library_versions() -> dict:
    """``{"python": ..., "numpy": ..., ...}``: Python and the installed :data:`LIBRARIES`."""
    versions = {"python": platform.python_version()}
    for name in LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def provenance(argv: list[str] | None = None) -> Provenance:
    """Collect the :class:`Provenance` of a result now.

    Parameters
    ----------
    argv : list of str, optional
        The command line to record (default ``sys.argv``).
    """
    from railcore import __version__

    date = datetime.now(timezone.utc).replace(microsecond=0).isoformat()
    return Provenance(railhunt=__version__, git_commit=git_commit(), date_utc=date,
                      command=tuple(sys.argv if argv is None else argv), versions=library_versions())


__all__ = ["LIBRARIES", "SOURCE_DIR", "Provenance", "git_commit", "library_versions", "provenance"]
