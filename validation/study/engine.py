"""Running a study on Dask distributed, into a resumable Parquet dataset (docs/studies.md).

The study folder holds::

    study.toml       the study file as given (its text)
    study.json       its digest, the base case, the design, the software versions, every run
    design.parquet   the design: one row per sample (sample id, parameter values)
    results/         the dataset: one Parquet file per finished batch, one row per sample
    lock             while a run is on (host and process id)

Batches of samples are Dask tasks (:func:`validation.study.evaluate.run_batch`). The client
writes each finished batch as one file, atomically (a temporary name, then a rename), so an
interruption at any moment (Ctrl-C, a killed client, a killed worker) leaves only whole batches;
the same command then runs only the samples without a row. A worker killed mid-batch costs that
batch only: the scheduler runs it again elsewhere; a batch that kills its worker
``distributed.scheduler.allowed-failures`` times is written as failed rows that say so.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import sys
import threading
import time
import uuid
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import TextIO

import numpy as np

from validation.cli_common import Interrupted, UsageError, format_duration
from validation.study.designs import design_samples
from validation.study.evaluate import failed_row, recipe_of, run_batch
from validation.study.spec import Study

#: Result columns after the sample id and the parameters, with their Arrow types (one schema for
#: every batch file, so that an all-None column of one batch does not clash with another's).
def _result_fields():
    import pyarrow as pa

    return [("status", pa.string()), ("V_cr_m_s", pa.float64()), ("frequency_hz", pa.float64()),
            ("wavelength_m", pa.float64()), ("mode_class", pa.string()), ("n_crossings", pa.int64()),
            ("crossing_speeds_m_s", pa.list_(pa.float64())), ("crossing_frequencies_hz", pa.list_(pa.float64())),
            ("crossing_wavelengths_m", pa.list_(pa.float64())), ("crossing_directions", pa.list_(pa.int64())),
            ("crossing_classes", pa.list_(pa.string())), ("error", pa.string()),
            # the nonlinear critical speed (compute = "nonlinear"; null otherwise): validation/study/nonlinear.py
            ("V_nl_m_s", pa.float64()), ("nl_status", pa.string()), ("nl_bracket_m_s", pa.list_(pa.float64())),
            ("nl_runs", pa.int64()), ("nl_error", pa.string()), ("nl_elapsed_s", pa.float64()),
            ("elapsed_s", pa.float64()), ("worker", pa.string()), ("run", pa.int64()), ("batch", pa.int64())]


#: Columns that say where and how fast a row ran (they differ between runs of equal results).
RUN_COLUMNS = ("elapsed_s", "worker", "run", "batch")
#: Largest automatic batch (samples per task): small enough for progress and for what a killed
#: worker costs, large enough that the scheduling (a few ms per task) stays small.
MAX_AUTO_BATCH = 32


def default_folder(study: Study) -> Path:
    """``./<name>.study`` in the current directory."""
    return Path.cwd() / f"{study.name}.study"


#: Largest automatic batch of a linear study: its samples cost ~20-50 ms, so that 128 of them are a
#: few seconds of work against the client's ~25 ms of Parquet per batch (1 % instead of 4 % of a
#: 2-core machine at 32 per batch); a nonlinear sample costs seconds, its batches stay at
#: :data:`MAX_AUTO_BATCH`.
MAX_AUTO_BATCH_LINEAR = 128


def auto_batch_size(n_missing: int, n_workers: int, largest: int = MAX_AUTO_BATCH) -> int:
    """About eight tasks per worker, at most ``largest`` samples each (:data:`MAX_AUTO_BATCH`,
    :data:`MAX_AUTO_BATCH_LINEAR` for a linear study): the first batch of :func:`batch_sizes`."""
    return max(1, min(largest, math.ceil(n_missing / (8 * max(n_workers, 1)))))


def batch_sizes(n_missing: int, n_workers: int, largest: int = MAX_AUTO_BATCH) -> list[int]:
    """The automatic batches of ``n_missing`` samples on ``n_workers``, in the order submitted.

    Guided self-scheduling: each batch is a 1/(8 workers) share of the samples still unassigned
    (the first :func:`auto_batch_size`), at most ``largest`` and at least ``n_missing`` /
    (64 workers), so that the batches shrink towards the end and the workers finish together: with
    equal batches the last one ran while the other workers idled, on average half a batch each.
    """
    w = max(n_workers, 1)
    smallest = max(1, math.ceil(n_missing / (64 * w)))
    sizes, left = [], int(n_missing)
    while left > 0:
        size = min(left, largest, max(smallest, auto_batch_size(left, w, largest)))
        sizes.append(size)
        left -= size
    return sizes


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".tmp-{uuid.uuid4().hex}-{path.name}")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _now() -> str:
    return datetime.now(timezone.utc).replace(microsecond=0).isoformat()


class StudyFolder:
    """The files of one study (see the module docstring)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.results = self.path / "results"
        self.meta_path = self.path / "study.json"
        self.design_path = self.path / "design.parquet"
        self.lock_path = self.path / "lock"

    # -- binding the folder to its study ------------------------------------------------------
    def meta(self) -> dict | None:
        try:
            return json.loads(self.meta_path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            raise UsageError(f"{self.meta_path}: unreadable ({exc}); remove the folder or run with --new") from None

    def prepare(self, study: Study, new: bool = False) -> dict:
        """Create the folder for ``study`` or check that it holds ``study``'s results.

        Raises
        ------
        UsageError
            The folder holds another study's results (a changed study or base-case file) and
            ``new`` is false; or it is not a study folder and not empty.
        """
        meta = self.meta()
        if meta is not None and new:
            self.discard()
            meta = None
        if meta is None and self.path.exists() and any(self.path.iterdir()) and not new:
            raise UsageError(f"{self.path}: not a study folder (no study.json) and not empty; choose another folder")
        if meta is not None:
            if meta.get("digest") != study.digest:
                raise UsageError(
                    f"{self.path} holds the results of a different study (digest {str(meta.get('digest'))[:12]} of "
                    f"{meta.get('source')}; {study.source} is now {study.digest[:12]}: the study file or its base "
                    "case changed); run with --new to discard those results and start again, or use another "
                    "--folder")
            return meta
        from validation.provenance import provenance

        self.path.mkdir(parents=True, exist_ok=True)
        self.results.mkdir(exist_ok=True)
        x = design_samples(study)
        self._write_design(study, x)
        (self.path / "study.toml").write_text(study.text, encoding="utf-8")
        meta = {"name": study.name, "source": study.source, "digest": study.digest, "case": study.case,
                "design": study.design, "n_samples": int(x.shape[0]), "parameters": study.paths,
                "created_utc": _now(), "provenance": provenance().to_dict(), "runs": []}
        self.write_meta(meta)
        return meta

    def discard(self) -> None:
        """Remove this folder's study files (only those this module writes)."""
        shutil.rmtree(self.results, ignore_errors=True)
        for p in (self.meta_path, self.design_path, self.path / "study.toml"):
            p.unlink(missing_ok=True)

    def write_meta(self, meta: dict) -> None:
        _write_atomic(self.meta_path, (json.dumps(meta, indent=1) + "\n").encode())

    def _write_design(self, study: Study, x: np.ndarray) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table({"sample": np.arange(x.shape[0], dtype=np.int64),
                          **{p: x[:, i] for i, p in enumerate(study.paths)}})
        tmp = self.design_path.with_name(f".tmp-{uuid.uuid4().hex}-design.parquet")
        pq.write_table(table, tmp)
        os.replace(tmp, self.design_path)

    def design(self):
        """The design as a DataFrame (``sample`` and one column per parameter)."""
        import pandas as pd

        return pd.read_parquet(self.design_path)

    # -- the dataset -----------------------------------------------------------------------------
    def part_files(self) -> list[Path]:
        return sorted(p for p in self.results.glob("part-*.parquet")) if self.results.exists() else []

    def schema(self, paths: list[str]):
        import pyarrow as pa

        return pa.schema([("sample", pa.int64()), *[(p, pa.float64()) for p in paths], *_result_fields()])

    def write_part(self, rows: list[dict], paths: list[str], run: int, batch: int) -> Path:
        """Write one finished batch (atomically): ``results/part-<run>-<batch>-<first sample>.parquet``."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        for r in rows:
            r["run"], r["batch"] = run, batch
        table = pa.Table.from_pylist(rows, schema=self.schema(paths))
        path = self.results / f"part-{run:04d}-{batch:06d}-{rows[0]['sample']:08d}.parquet"
        tmp = self.results / f".tmp-{uuid.uuid4().hex}.parquet"
        pq.write_table(table, tmp)
        os.replace(tmp, path)
        return path

    def read_results(self, paths: list[str]):
        """Every row written so far, one per sample, sorted by sample.

        A sample written twice (two clients on one folder despite the lock) keeps its first row;
        the count dropped is in ``frame.attrs["duplicates"]``.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        schema = self.schema(paths)
        parts = [pq.read_table(p, schema=schema) for p in self.part_files()]
        table = pa.concat_tables(parts) if parts else schema.empty_table()
        frame = table.to_pandas()
        n = len(frame)
        frame = frame.sort_values(["sample", "run", "batch"], kind="stable").drop_duplicates("sample", keep="first")
        frame = frame.reset_index(drop=True)
        frame.attrs["duplicates"] = n - len(frame)
        return frame

    def clean_temporaries(self) -> None:
        """Remove half-written files of an interrupted run (never renamed into the dataset)."""
        for folder in (self.path, self.results):
            for p in folder.glob(".tmp-*") if folder.exists() else ():
                p.unlink(missing_ok=True)

    # -- one run at a time -----------------------------------------------------------------------
    def acquire(self) -> None:
        """Take the folder's lock, or say who holds it (a stale lock of a dead process is taken over)."""
        me = f"{socket.gethostname()} {os.getpid()}"
        for _ in range(2):
            try:
                fd = os.open(self.lock_path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                try:
                    host, pid = self.lock_path.read_text().split()
                except (OSError, ValueError):
                    host, pid = "", "0"
                if host == socket.gethostname() and not _alive(int(pid)):
                    self.lock_path.unlink(missing_ok=True)  # its process is gone: an interrupted run
                    continue
                raise UsageError(f"{self.path}: another run holds it ({self.lock_path}: {host} process {pid}); "
                                 "wait for it, or remove the lock file if that process is gone")
            with os.fdopen(fd, "w") as f:
                f.write(me)
            return
        raise UsageError(f"{self.path}: cannot take the lock {self.lock_path}")

    def release(self) -> None:
        self.lock_path.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return pid > 0


# ----------------------------------------------------------------------------------------------
class StudyProgress:
    """done / total, rate, estimated remaining time and failures so far, on a stream (stderr).

    On a terminal one line rewritten in place (every ``tty_period`` s); on a file or pipe a line
    every ``period`` s; always a last line from :meth:`finish`.
    """

    def __init__(self, name: str, total: int, done: int, failed: int, stream: TextIO | None = None,
                 period: float = 5.0, tty_period: float = 0.5, clock=time.monotonic):
        self.name, self.total, self.done, self.failed = name, total, done, failed
        self.start_done = done
        self._stream, self.period, self.tty_period, self.clock = stream, period, tty_period, clock
        self.t0 = clock()
        self._last = -math.inf

    @property
    def stream(self) -> TextIO:
        return sys.stderr if self._stream is None else self._stream

    def text(self) -> str:
        elapsed = self.clock() - self.t0
        new = self.done - self.start_done
        rate = new / elapsed if elapsed > 0 else math.nan
        left = (self.total - self.done) / rate if new > 0 and rate > 0 else math.inf
        pct = 100.0 * self.done / self.total if self.total else 100.0
        return (f"study {self.name}: {self.done} of {self.total} samples ({pct:.1f} %), "
                f"{rate:.3g} samples/s, about {format_duration(left)} left, {self.failed} failed")

    def update(self, n_new: int, n_failed: int) -> None:
        self.done += n_new
        self.failed += n_failed
        now = self.clock()
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        if now - self._last < (self.tty_period if tty else self.period) or self.done >= self.total:
            return  # the last line is finish()'s
        self._last = now
        self.stream.write(("\r\033[K" if tty else "") + self.text() + ("" if tty else "\n"))
        self.stream.flush()

    def finish(self, what: str = "") -> None:
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.stream.write(("\r\033[K" if tty else "") + self.text() + (f"; {what}" if what else "") + "\n")
        self.stream.flush()


@dataclass(frozen=True)
class StudyRun:
    """What :func:`run_study` did.

    Attributes
    ----------
    folder : Path
    frame : pandas.DataFrame
        Every row of the dataset, one per sample, sorted by sample.
    n_samples : int
        The design's size.
    n_run : int
        Samples computed by this call (the others were in the folder already).
    n_failed : int
        Failed rows in the whole dataset.
    """

    folder: Path
    frame: object
    n_samples: int
    n_run: int
    n_failed: int

    @property
    def complete(self) -> bool:
        return len(self.frame) == self.n_samples


#: Dask settings of the LocalCluster (a scheduler given by address keeps its own). A sample is
#: ~20 ms of small NumPy arrays and eigenproblems in one thread, and two of the workers' defaults
#: cost it ~10 % (per 145 samples in one worker, against the same loop in one process): the
#: statistical profiler, which stops the computing thread every 10 ms to walk its stack (for a
#: dashboard this cluster does not start), ~1 400 thread switches; and glibc's trim threshold of
#: 64 kB (``MALLOC_TRIM_THRESHOLD_``, set to return a long-lived worker's memory), which made the
#: heap give back and fault in its pages again sample after sample: ~70 000 page faults against
#: ~500. The event loops' health check every 20 ms (``admin.tick``, which warns when a loop is
#: blocked for 3 s) every 1 s instead: an idle cluster of two workers then takes ~3.5 % of a core
#: instead of ~8.5 % (this process 4.4 -> 2 %, each worker 2.2 -> 0.8 %). None changes a result.
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                       "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                       "distributed.admin.tick.interval": "1s"}


def _connect(scheduler: str | None, workers: int | None):
    """(client, cluster or None): an existing scheduler, or a LocalCluster of ``workers`` processes
    (default: one per core) with one thread each (the eigenvalue solver is not thread-safe to share)."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise UsageError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        if workers:
            try:
                client.wait_for_workers(workers, timeout=120)
            except TimeoutError:
                have = len(client.scheduler_info().get("workers", {}))
                client.close()
                raise UsageError(f"--workers {workers}: {have} worker{'s' if have != 1 else ''} joined "
                                 f"{scheduler} within 120 s") from None
        return client, None
    n = workers or os.cpu_count() or 1
    # The worker processes are started with SIGINT ignored (inherited through exec), so that a
    # Ctrl-C at the terminal, which reaches the whole process group, stops the client only: it
    # cancels the batches and closes the cluster, instead of every worker printing a traceback.
    ignore = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if ignore else None
    try:
        with dask.config.set(LOCAL_WORKER_CONFIG):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR)
    finally:
        if ignore:
            signal.signal(signal.SIGINT, previous)
    return Client(cluster), cluster


def _n_threads(client) -> int:
    return sum(w.get("nthreads", 1) for w in client.scheduler_info().get("workers", {}).values()) or 1


def run_study(study: Study, folder: str | Path | None = None, *, scheduler: str | None = None,
              workers: int | None = None, new: bool = False, stream: TextIO | None = None) -> StudyRun:
    """Run the samples of ``study`` that its folder does not hold yet, on Dask distributed.

    Parameters
    ----------
    study : Study
        From :func:`validation.study.spec.read_study`.
    folder : path, optional
        The study folder (default ``./<name>.study``).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); default a LocalCluster.
    workers : int, optional
        LocalCluster: its worker processes (default one per core); with ``scheduler``: wait
        for this many workers before starting.
    new : bool
        Discard the folder's results first (also those of a different study).
    stream : text stream, optional
        Progress (default stderr).

    Returns
    -------
    StudyRun

    Raises
    ------
    UsageError
        The folder holds another study's results (without ``new``), or is locked by a run.
    validation.cli_common.Interrupted
        Ctrl-C: the finished batches are kept; the message says how many samples and how to resume.
    """
    sf = StudyFolder(default_folder(study) if folder is None else folder)
    meta = sf.prepare(study, new)
    sf.acquire()
    try:
        return _run(study, sf, meta, scheduler, workers, stream)
    finally:
        sf.release()


def _run(study: Study, sf: StudyFolder, meta: dict, scheduler, workers, stream) -> StudyRun:
    from validation.provenance import provenance

    sf.clean_temporaries()
    paths = study.paths
    design = sf.design()
    frame = sf.read_results(paths)
    done = set(frame["sample"].tolist())
    missing = design[~design["sample"].isin(done)]
    n_total = len(design)
    n_failed = int((frame["status"] == "failed").sum())
    out = sys.stderr if stream is None else stream
    if missing.empty:
        return StudyRun(sf.path, frame, n_total, 0, n_failed)
    prov = provenance().to_dict()
    first = meta.get("provenance", {})
    if (prov.get("railhunt"), prov.get("git_commit")) != (first.get("railhunt"), first.get("git_commit")):
        out.write(f"study {study.name}: resuming with railhunt {prov.get('railhunt')} ({prov.get('git_commit')}); "
                  f"the folder was started with {first.get('railhunt')} ({first.get('git_commit')})\n")
    run = len(meta.get("runs", [])) + 1
    progress = StudyProgress(study.name, n_total, len(done), n_failed, stream)
    futures, client, cluster = {}, None, None
    try:
        client, cluster = _connect(scheduler, workers)
        n_workers = _n_threads(client)
        if study.batch_size:
            sizes = [study.batch_size] * math.ceil(len(missing) / study.batch_size)
        else:
            sizes = batch_sizes(len(missing), n_workers,
                                MAX_AUTO_BATCH_LINEAR if study.compute == "linear" else MAX_AUTO_BATCH)
        size = sizes[0]
        meta.setdefault("runs", []).append({"run": run, "started_utc": _now(), "command": prov.get("command"),
                                            "railhunt": prov.get("railhunt"), "git_commit": prov.get("git_commit"),
                                            "scheduler": scheduler or "LocalCluster", "threads": n_workers,
                                            "batch_size": size, "batches": len(sizes), "to_run": int(len(missing))})
        sf.write_meta(meta)
        sized = f"{size}" if sizes[-1] == size or len(sizes) == 1 else f"{size} down to {min(sizes)}"
        out.write(f"study {study.name}: {len(missing)} of {n_total} samples to run in batches of {sized} on "
                  f"{n_workers} worker thread{'s' if n_workers != 1 else ''} "
                  f"({'scheduler ' + scheduler if scheduler else 'local cluster'}); results in {sf.path}\n")
        out.flush()
        recipe = recipe_of(study)
        ids = missing["sample"].to_numpy()
        values = np.ascontiguousarray(missing[paths].to_numpy(dtype=float))
        from distributed import as_completed

        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
        for b, (start, n) in enumerate(zip(starts, sizes)):
            s_ids = [int(i) for i in ids[start:start + n]]
            # the batch's values as one array: Dask walks a task's nested lists element by element
            # (looking for futures), ~0.5 ms a sample of the client's time at submission
            f = client.submit(run_batch, recipe, paths, s_ids, values[start:start + n].copy(), pure=False,
                              key=f"railhunt-study-{study.digest[:12]}-r{run}-b{b}")
            futures[f] = (b, s_ids, int(start))
        n_run = 0
        for f in as_completed(list(futures)):
            b, s_ids, start = futures.pop(f)
            s_vals = [[float(v) for v in row] for row in values[start:start + len(s_ids)]]
            try:
                rows = f.result()
            except Exception as exc:  # the task itself failed: a worker died on it, or it could not run
                reason = (f"worker died on this batch {_allowed_failures()} times (KilledWorker): {exc}"
                          if type(exc).__name__ == "KilledWorker" else f"task failed: {type(exc).__name__}: {exc}")
                rows = [{"sample": s, **dict(zip(paths, v)), **failed_row(reason), "elapsed_s": math.nan,
                         "worker": None} for s, v in zip(s_ids, s_vals)]
            sf.write_part(rows, paths, run, b)
            n_run += len(rows)
            progress.update(len(rows), sum(r["status"] == "failed" for r in rows))
        progress.finish("done")
    except KeyboardInterrupt:
        kept = progress.done
        raise Interrupted(f"study {study.name} interrupted; {kept} of {n_total} samples kept in {sf.path} "
                          "(run the same command to resume)") from None
    finally:
        for f in futures:
            f.cancel()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    frame = sf.read_results(paths)
    meta["runs"][-1]["finished_utc"] = _now()
    sf.write_meta(meta)
    return StudyRun(sf.path, frame, n_total, n_run, int((frame["status"] == "failed").sum()))


def run_plain(study: Study, samples=None):
    """The study's samples in this process, one after the other, no Dask and no folder: the
    reference an executed study is checked against, and the benchmark's plain loop.

    Returns a DataFrame with the dataset's columns (``run`` 0, ``batch`` 0), sorted by sample.
    """
    import pandas as pd

    x = design_samples(study)
    ids = list(range(len(x))) if samples is None else [int(i) for i in samples]
    recipe = recipe_of(study)
    rows = run_batch(recipe, study.paths, ids, [[float(v) for v in x[i]] for i in ids])
    for r in rows:
        r["run"], r["batch"] = 0, 0
    return pd.DataFrame(rows)


def _allowed_failures() -> int:
    import dask

    return int(dask.config.get("distributed.scheduler.allowed-failures", 3))


__all__ = ["MAX_AUTO_BATCH", "MAX_AUTO_BATCH_LINEAR", "RUN_COLUMNS", "StudyFolder", "StudyProgress", "StudyRun", "auto_batch_size",
           "batch_sizes", "default_folder", "run_plain", "run_study"]
