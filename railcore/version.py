"""The railhunt version, single-sourced from ``pyproject.toml``.

The installed distribution's metadata (``importlib.metadata.version("railhunt")``) is
the one source; a source tree that is not installed falls back to reading
``version`` from the ``pyproject.toml`` beside the packages, and anything else to
``"0+unknown"``. Nothing here raises.
"""

from __future__ import annotations

import sys
from importlib import metadata
from pathlib import Path

#: Distribution name of railhunt (``[project] name`` in pyproject.toml).
DISTRIBUTION = "railhunt"


def read_version() -> str:
    """The railhunt version string, e.g. ``"0.1.0"``.

    Returns
    -------
    str
        The installed distribution's version; else ``[project] version`` of the
        ``pyproject.toml`` in the source tree; else ``"0+unknown"``.
    """
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        pass
    pyproject = Path(__file__).resolve().parent.parent / "pyproject.toml"
    try:
        if sys.version_info >= (3, 11):
            import tomllib
        else:  # pragma: no cover - Python 3.10 only
            import tomli as tomllib
        project = tomllib.loads(pyproject.read_text(encoding="utf-8")).get("project", {})
        if project.get("name") == DISTRIBUTION and isinstance(project.get("version"), str):
            return project["version"]
    except Exception:  # no pyproject.toml, unreadable, not TOML: never fail on a version
        pass
    return "0+unknown"


__version__ = read_version()

__all__ = ["DISTRIBUTION", "__version__", "read_version"]
