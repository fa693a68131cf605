"""A small on-disk cache for results that are expensive to compute and cheap to key.

Where it lives (:func:`cache_dir`): ``$RAILHUNT_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/railhunt`` (XDG base-directory spec; a relative value is ignored), else
``~/.cache/railhunt``. ``RAILHUNT_CACHE_DIR=off`` (also ``none``, ``0``, ``false``;
case-insensitive) disables the disk cache: :func:`load` then always misses and :func:`store`
writes nothing. Clearing it is deleting the directory (or :func:`clear`).

Key. A key is a flat mapping of strings (:func:`entry_key` builds one from a namespace and
named parts, adding the Python, NumPy and SciPy versions, which can change the last bits of a
result). The file name is the SHA-256 of the key's canonical JSON; the full key is also stored
inside the entry and compared on load, so a hash collision or a renamed file cannot return
another key's value. Whatever the result depends on must be in the key: the callers add the
digests of the input data and of the source files that compute the result
(:func:`source_digest`), so an edited module misses instead of returning a stale value.

Entry format: a magic line, one JSON header line (key, payload length, payload SHA-256) and the
pickled payload. :func:`load` checks the magic, the key, the length and the checksum *before*
unpickling, so a truncated, corrupted or foreign file is a miss (the caller recomputes and
:func:`store` overwrites it), never a value. Writes go to a temporary file in the same
directory, are flushed to disk and then renamed over the entry (``os.replace``, atomic on POSIX
and Windows): a concurrent reader sees the old entry or the new one, never half of one, and a
killed writer leaves at most a ``.tmp-*`` file, which :func:`load` never reads and a later
:func:`store` in the same folder removes once it is an hour old.

The cache is best effort: any OS error while reading or writing (read-only or full disk,
permissions) is a miss or a skipped write, never a failure of the computation.

Pickle runs code from the file it loads; the cache directory has the trust of the user's own
files (the same as their case and profile files), and only entries whose key and checksum match
are unpickled.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import sys
import tempfile
import time
from importlib import util as importlib_util
from pathlib import Path
from typing import Callable, Mapping, TypeVar

T = TypeVar("T")

#: Environment variable naming the cache directory (or disabling the cache).
CACHE_ENV = "RAILHUNT_CACHE_DIR"

#: Values of :data:`CACHE_ENV` that disable the disk cache (compared lower-case).
DISABLED_VALUES = frozenset({"off", "none", "0", "false"})

#: First line of every entry; the trailing number is the entry format version.
MAGIC = b"railhunt-disk-cache 1\n"

#: Prefix of the temporary files of unfinished writes.
TMP_PREFIX = ".tmp-"

#: Age after which a temporary file counts as left by a killed writer and is removed, s.
STALE_TMP_AGE_S = 3600.0

_SUFFIX = ".pkl"

#: Per-process memo of :func:`source_digest` (module name -> digest): source files are read once.
_SOURCE_DIGESTS: dict[str, str] = {}


# --------------------------------------------------------------------------------------------------
# Location
# --------------------------------------------------------------------------------------------------


def cache_dir(environ: Mapping[str, str] | None = None) -> Path | None:
    """The cache directory, or None when the disk cache is disabled.

    Parameters
    ----------
    environ : mapping, optional
        The environment to read (default ``os.environ``; read on every call, so a test can
        point the cache elsewhere with ``monkeypatch.setenv``).
    """
    env = os.environ if environ is None else environ
    value = env.get(CACHE_ENV, "").strip()
    if value:
        if value.lower() in DISABLED_VALUES:
            return None
        return Path(value).expanduser()
    xdg = env.get("XDG_CACHE_HOME", "").strip()
    if xdg and os.path.isabs(xdg):  # the XDG spec: relative paths are invalid and ignored
        return Path(xdg) / "railhunt"
    return Path("~").expanduser() / ".cache" / "railhunt"


def entry_path(namespace: str, key: Mapping[str, str], root: Path) -> Path:
    """File of the entry ``key`` of ``namespace`` under ``root``."""
    return root / namespace / (key_digest(key) + _SUFFIX)


# --------------------------------------------------------------------------------------------------
# Keys
# --------------------------------------------------------------------------------------------------


def key_digest(key: Mapping[str, str]) -> str:
    """SHA-256 (hex) of the canonical JSON of ``key`` (sorted keys, no whitespace)."""
    return hashlib.sha256(_canonical(key)).hexdigest()


def _canonical(key: Mapping[str, str]) -> bytes:
    return json.dumps(dict(key), sort_keys=True, separators=(",", ":"), ensure_ascii=True).encode()


def entry_key(namespace: str, **parts: str) -> dict[str, str]:
    """A cache key: ``namespace``, the named ``parts`` (strings) and the numeric stack's versions.

    The Python, NumPy and SciPy versions are part of every key because a different version can
    round a spline, a root finder or an eigensolver differently; the cached value must be the one
    this process would compute.
    """
    import numpy
    import scipy

    for name, value in parts.items():
        if not isinstance(value, str):
            raise TypeError(f"key part {name!r} must be a str, got {type(value).__name__}")
    key = {"namespace": namespace, "python": sys.version.split()[0], "numpy": numpy.__version__,
           "scipy": scipy.__version__}
    clash = set(parts) & set(key)
    if clash:
        raise ValueError(f"key parts {sorted(clash)} are reserved")
    key.update(parts)
    return key


def source_digest(*modules: str) -> str:
    """SHA-256 of the source files of the named modules (e.g. ``"railcore.profiles"``).

    A package name covers every ``.py`` file below the package directory. Each file enters the
    hash with its path relative to its top-level package, so moving code between files changes
    the digest too. Digests are memoised per module for the life of the process.
    """
    h = hashlib.sha256()
    for name in sorted(set(modules)):
        digest = _SOURCE_DIGESTS.get(name)
        if digest is None:
            digest = _SOURCE_DIGESTS[name] = _module_source_digest(name)
        h.update(f"{name}={digest};".encode())
    return h.hexdigest()


def _module_source_digest(name: str) -> str:
    spec = importlib_util.find_spec(name)
    if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
        raise ValueError(f"{name!r} is not a module or package with Python source")
    origin = Path(spec.origin)
    if spec.submodule_search_locations:  # a package: all its source files
        files = sorted(origin.parent.rglob("*.py"))
        base = origin.parent.parent
    else:
        files = [origin]
        base = origin.parent
    h = hashlib.sha256()
    for f in files:
        h.update(f.relative_to(base).as_posix().encode() + b"\0")
        h.update(hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()


# --------------------------------------------------------------------------------------------------
# Entries
# --------------------------------------------------------------------------------------------------


def encode_entry(key: Mapping[str, str], value: object) -> bytes:
    """The bytes of an entry holding ``value`` under ``key``."""
    payload = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
    header = {"key": dict(key), "size": len(payload), "sha256": hashlib.sha256(payload).hexdigest()}
    return MAGIC + json.dumps(header, sort_keys=True).encode() + b"\n" + payload


def decode_entry(data: bytes, key: Mapping[str, str]) -> tuple[bool, object]:
    """``(True, value)`` if ``data`` is an intact entry for ``key``, else ``(False, None)``.

    Nothing is unpickled unless the magic line, the stored key, the payload length and its
    SHA-256 all match.
    """
    if not data.startswith(MAGIC):
        return False, None
    end = data.find(b"\n", len(MAGIC))
    if end < 0:
        return False, None
    try:
        header = json.loads(data[len(MAGIC):end])
    except ValueError:  # includes UnicodeDecodeError
        return False, None
    payload = data[end + 1:]
    if (not isinstance(header, dict) or header.get("key") != dict(key) or header.get("size") != len(payload)
            or header.get("sha256") != hashlib.sha256(payload).hexdigest()):
        return False, None
    try:
        return True, pickle.loads(payload)
    except Exception:  # an intact payload the running code cannot rebuild (e.g. a removed class)
        return False, None


def load(namespace: str, key: Mapping[str, str]) -> tuple[bool, object]:
    """``(True, value)`` on a hit, ``(False, None)`` on a miss (or with the cache disabled)."""
    root = cache_dir()
    if root is None:
        return False, None
    try:
        data = entry_path(namespace, key, root).read_bytes()
    except OSError:
        return False, None
    return decode_entry(data, key)


def store(namespace: str, key: Mapping[str, str], value: object) -> Path | None:
    """Write ``value`` under ``key`` atomically; the entry's path, or None if nothing was written.

    The entry is written to a temporary file in its own directory, flushed and fsync'ed, then
    renamed over the entry, so no reader ever sees a partial entry. On an OS error the
    temporary file is removed and None returned.
    """
    root = cache_dir()
    if root is None:
        return None
    path = entry_path(namespace, key, root)
    data = encode_entry(key, value)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=TMP_PREFIX, suffix=_SUFFIX, dir=path.parent)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        tmp = None
        _remove_stale_temporaries(path.parent)
        return path
    except OSError:
        return None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def _remove_stale_temporaries(folder: Path, max_age_s: float = STALE_TMP_AGE_S) -> None:
    """Remove temporary files of writers killed more than ``max_age_s`` ago (a live writer's file
    is seconds old; one table takes under a minute to compute and milliseconds to write)."""
    now = time.time()
    for f in folder.glob(TMP_PREFIX + "*"):
        try:
            if now - f.stat().st_mtime > max_age_s:
                f.unlink()
        except OSError:  # removed meanwhile by another process
            pass


def cached(namespace: str, key: Mapping[str, str], compute: Callable[[], T]) -> T:
    """The value under ``key``: loaded if an intact entry exists, else ``compute()`` stored."""
    hit, value = load(namespace, key)
    if hit:
        return value  # type: ignore[return-value]
    value = compute()
    store(namespace, key, value)
    return value


def clear(namespace: str | None = None) -> int:
    """Delete the cache's entries (of one ``namespace``, or all); the number of files removed.

    Only entry and temporary files (``*.pkl``) in the namespace folders are removed, then the
    folders if empty: pointing :data:`CACHE_ENV` at a folder that holds other files is not fatal.
    """
    root = cache_dir()
    if root is None or not root.is_dir():
        return 0
    folders = [root / namespace] if namespace is not None else [p for p in root.iterdir() if p.is_dir()]
    removed = 0
    for folder in folders:
        for f in folder.glob("*" + _SUFFIX) if folder.is_dir() else ():
            try:
                f.unlink()
                removed += 1
            except OSError:
                pass
        try:
            folder.rmdir()
        except OSError:  # not empty (foreign files) or already gone
            pass
    return removed
