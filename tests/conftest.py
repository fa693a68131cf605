"""Shared test set-up: one, initially empty, disk cache per test session, and one BLAS thread.

The contact tables are cached on disk (:mod:`railcore.disk_cache`). Pointing
``RAILHUNT_CACHE_DIR`` at a fresh temporary folder for the whole session, before collection
(module-level code may load cases) and in the environment (CLI tests run in subprocesses
inherit it), means the tests never read or write the user's cache, and a session never
passes on a table computed by an older version of the code: the first test that needs a
table computes it. Under pytest-xdist the controller makes the folder and hands it to its
workers (``pytest_configure_node``), so a table one worker computes the other reads; the
cache's writes are atomic renames, safe for two writers.

The suite runs on two processes (``-n 2``) on two cores: a BLAS with a thread per core in each
of them would put four threads on two cores, and the linear algebra here (state matrices of at
most a few hundred rows) gains nothing from threads. Each process is limited to one BLAS thread
unless the environment says otherwise; set before NumPy is imported.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import shutil  # noqa: E402
import tempfile  # noqa: E402

import pytest  # noqa: E402

from railcore.disk_cache import CACHE_ENV  # noqa: E402

_WORKER_KEY = "railhunt_cache_dir"
_SAVED: dict[str, str | None] = {}


def pytest_configure(config):
    _SAVED["env"] = os.environ.get(CACHE_ENV)
    handed = getattr(config, "workerinput", {}).get(_WORKER_KEY)
    if handed:  # an xdist worker: the controller's folder, which the controller removes
        _SAVED["dir"], _SAVED["owner"] = handed, None
    else:
        _SAVED["dir"] = _SAVED["owner"] = tempfile.mkdtemp(prefix="railhunt-test-cache-")
    os.environ[CACHE_ENV] = _SAVED["dir"]


@pytest.hookimpl(optionalhook=True)  # an xdist hook: the suite also runs without xdist
def pytest_configure_node(node):
    """xdist controller: every worker uses this session's cache folder."""
    node.workerinput[_WORKER_KEY] = _SAVED["dir"]


def pytest_unconfigure(config):
    if _SAVED.get("owner"):
        shutil.rmtree(_SAVED["owner"], ignore_errors=True)
    if _SAVED.get("env") is None:
        os.environ.pop(CACHE_ENV, None)
    else:
        os.environ[CACHE_ENV] = _SAVED["env"]
