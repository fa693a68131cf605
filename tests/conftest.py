"""Shared test set-up: every test session gets its own, initially empty, disk cache.

The contact tables are cached on disk (:mod:`railcore.disk_cache`). Pointing
``RAILHUNT_CACHE_DIR`` at a fresh temporary folder for the whole session, before collection
(module-level code may load cases) and in the environment (CLI tests run in subprocesses
inherit it), means the tests never read or write the user's cache, and a session never
passes on a table computed by an older version of the code: the first test that needs a
table computes it.
"""

from __future__ import annotations

import os
import shutil
import tempfile

from railcore.disk_cache import CACHE_ENV

_SAVED: dict[str, str | None] = {}


def pytest_configure(config):
    _SAVED["env"] = os.environ.get(CACHE_ENV)
    _SAVED["dir"] = tempfile.mkdtemp(prefix="railhunt-test-cache-")
    os.environ[CACHE_ENV] = _SAVED["dir"]


def pytest_unconfigure(config):
    if _SAVED.get("dir"):
        shutil.rmtree(_SAVED["dir"], ignore_errors=True)
    if _SAVED.get("env") is None:
        os.environ.pop(CACHE_ENV, None)
    else:
        os.environ[CACHE_ENV] = _SAVED["env"]
