"""A small bounded least-recently-used cache keyed on objects by identity and on plain values.

The per-process caches a study's samples rely on (docs/studies.md, "Cost") look a value up by
objects that are constant descriptions shared across samples (a profile pair, a contact
kinematics object: equal objects are the same object while they live) and by plain values (the
settings, a pose). An object's ``id`` alone is not a key (it is reused once the object dies), so
each entry keeps its objects alive and a hit checks them by ``is``; a value that cannot be hashed
is built and not kept. One type, so that every such cache evicts alike: the least recently used
entry goes once ``size`` is reached. The look-ups and updates hold a lock (a Dask worker of
several threads shares the caches); a value is built outside it.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Any, Callable, Hashable


class IdentityCache:
    """A bounded LRU of values by (objects by identity, hashable values).

    Parameters
    ----------
    size : int
        Entries kept (>= 1); the least recently used one goes first.
    name : str
        For ``repr`` (what the cache holds).

    Attributes
    ----------
    hits, misses : int
        Look-ups answered from the cache, and built (unhashable values included).
    """

    def __init__(self, size: int = 64, name: str = ""):
        if int(size) < 1:
            raise ValueError(f"IdentityCache {name!r}: size must be >= 1, got {size!r}")
        self.size = int(size)
        self.name = name
        self.hits = 0
        self.misses = 0
        self._entries: "OrderedDict[tuple, tuple]" = OrderedDict()
        self._lock = threading.Lock()

    def get(self, objects: tuple, values: Hashable, build: Callable[[], Any]) -> Any:
        """The value kept for ``objects`` (compared by identity) and ``values`` (by equality), or
        ``build()`` kept for them (not kept when ``values`` cannot be hashed)."""
        objects = tuple(objects)
        key = (tuple(id(o) for o in objects), values)
        try:
            hash(key)
        except TypeError:  # an unhashable value: built, not kept
            with self._lock:
                self.misses += 1
            return build()
        with self._lock:
            hit = self._entries.get(key)
            if hit is not None and all(a is b for a, b in zip(hit[0], objects)):
                self._entries.move_to_end(key)
                self.hits += 1
                return hit[1]
            self.misses += 1
        value = build()
        with self._lock:
            self._entries[key] = (objects, value)  # the objects kept alive with their ids
            self._entries.move_to_end(key)
            while len(self._entries) > self.size:
                self._entries.popitem(last=False)
        return value

    def clear(self) -> None:
        """Forget every entry (the counters too)."""
        with self._lock:
            self._entries.clear()
            self.hits = self.misses = 0

    def snapshot(self) -> "OrderedDict[tuple, tuple]":
        """A copy of the entries, for :meth:`restore` (tests that need an empty cache for a while)."""
        with self._lock:
            return OrderedDict(self._entries)

    def restore(self, entries: "OrderedDict[tuple, tuple]") -> None:
        """The entries of an earlier :meth:`snapshot` back."""
        with self._lock:
            self._entries = OrderedDict(entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"IdentityCache({self.name!r}, {len(self)}/{self.size} entries, {self.hits} hits, {self.misses} misses)"


__all__ = ["IdentityCache"]
