"""Start-up cost of the command line: wall time of whole ``railhunt`` processes.

    .venv/bin/python benchmarks/bench_startup.py               # 3 repeats per line
    .venv/bin/python benchmarks/bench_startup.py --repeats 5

Each line runs the ``railhunt`` console script of this environment (next to the Python running
this script) as a subprocess and takes the wall clock from start to exit; the median of
``--repeats`` runs is compared with its target. Every run gets the disk cache of
:mod:`railcore.disk_cache` through ``RAILHUNT_CACHE_DIR``: *cold* is a new, empty cache folder for
each run (what the first run after installing, or after a code change, costs); *warm* is a
folder filled by one untimed run of the same command beforehand.

Commands:

(a) ``railhunt cases`` (lists the built-in cases; target 1.5 s, cold or warm: it computes no
    contact table);
(b) ``railhunt critical-speed s1002_uic60_wheelset`` (target 3 s with a warm cache);
(c) ``railhunt nonlinear-speed s1002_uic60_wheelset --store STORE`` resumed with nothing left to
    run: the store is filled by one untimed full run first (about 11 runs of 10 s); target 3 s
    with a warm cache. Each timed run must report "0 new simulations".

Every run's standard output must equal that of the other runs of its command (cold and warm): the
cache changes the time, not the numbers (the resumed run's last line is the same too, "0 new
simulations, 0.0 s"). The machine's load average is printed before and after: the development
machine has 2 cores shared with other work, so rerun when it is high.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

CASE = "s1002_uic60_wheelset"


@dataclass(frozen=True)
class Line:
    """One benchmarked command: its arguments, label and target (s; None: reported only)."""

    label: str
    args: tuple[str, ...]
    target_cold: float | None
    target_warm: float | None
    resumed: bool = False


def railhunt_command() -> list[str]:
    """The ``railhunt`` console script beside this Python, else ``python -m validation.cli``."""
    script = Path(sys.executable).parent / "railhunt"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "validation.cli"]


def run(args, cache_dir: Path, cwd: Path) -> tuple[float, str]:
    """Wall time (s) and stdout of one ``railhunt`` process; raises on a non-zero exit."""
    env = dict(os.environ, RAILHUNT_CACHE_DIR=str(cache_dir))
    t0 = time.perf_counter()
    proc = subprocess.run(railhunt_command() + list(args), cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"railhunt {' '.join(args)} exited with {proc.returncode}:\n{proc.stderr}")
    return wall, proc.stdout


def measure(line: Line, repeats: int, work: Path) -> dict:
    """Cold and warm medians (s) of ``line`` and whether all its outputs agree."""
    outputs = []
    times = {"cold": [], "warm": []}
    warm_dir = work / f"warm-{line.label}"
    _, out = run(line.args, warm_dir, work)          # fills the warm cache (and, resumed, nothing else)
    for k in range(repeats):
        cold_dir = Path(tempfile.mkdtemp(prefix="cold-", dir=work))
        t, out_cold = run(line.args, cold_dir, work)
        times["cold"].append(t)
        t, out_warm = run(line.args, warm_dir, work)
        times["warm"].append(t)
        outputs += [out_cold, out_warm]
    if line.resumed:
        for out in outputs:
            if "\n0 new simulations" not in "\n" + out:
                raise RuntimeError(f"the resumed run ran simulations:\n{out}")
    return {"times": times, "same_output": all(o == outputs[0] for o in outputs), "output": outputs[0]}


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover - not on POSIX
        return "n/a"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per line and cache state (default 3)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")

    lines = [
        Line("railhunt cases", ("cases",), 1.5, 1.5),
        Line(f"railhunt critical-speed {CASE}", ("critical-speed", CASE), None, 3.0),
        Line(f"railhunt nonlinear-speed {CASE} (resumed)", ("nonlinear-speed", CASE, "--store", "STORE"),
             None, 3.0, resumed=True),
    ]
    print(f"railhunt start-up benchmark, {datetime.date.today().isoformat()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, {platform.machine()}; medians of {args.repeats} runs (wall clock)")
    print(f"load average before: {_load()}", flush=True)
    rows = []
    with tempfile.TemporaryDirectory(prefix="railhunt-bench-startup-") as tmp:
        work = Path(tmp)
        for line in lines:
            if line.resumed:
                store = work / "nonlinear-store.json"
                line = Line(line.label, tuple(str(store) if a == "STORE" else a for a in line.args),
                            line.target_cold, line.target_warm, line.resumed)
                print(f"filling the resume store ({line.label}) ...", file=sys.stderr, flush=True)
                t, _ = run(line.args, work / "fill-cache", work)
                print(f"  full run: {t:.1f} s", file=sys.stderr, flush=True)
            print(f"timing {line.label} ...", file=sys.stderr, flush=True)
            rows.append((line, measure(line, args.repeats, work)))
    print(f"load average after:  {_load()}\n")

    header = f"{'command':52s} {'cache':5s} {'median':>8s} {'min':>8s} {'max':>8s}  {'target':>7s}  result"
    print(header)
    print("-" * len(header))
    ok = True
    for line, res in rows:
        for state, target in (("cold", line.target_cold), ("warm", line.target_warm)):
            ts = res["times"][state]
            med = statistics.median(ts)
            verdict = "-" if target is None else ("PASS" if med <= target else "MISS")
            ok &= verdict != "MISS"
            tgt = "-" if target is None else f"{target:.1f} s"
            print(f"{line.label:52s} {state:5s} {med:7.2f}s {min(ts):7.2f}s {max(ts):7.2f}s  {tgt:>7s}  {verdict}")
    print()
    for line, res in rows:
        print(f"{line.label}: outputs of all runs identical: {'yes' if res['same_output'] else 'NO'}")
        ok &= res["same_output"]
    crit = next(res for line, res in rows if line.args[0] == "critical-speed")["output"]
    row = [ln for ln in crit.splitlines() if "destabilizing" in ln or "restabilizing" in ln]
    if row:
        print(f"critical speed (m/s) printed: {row[0].split()[0]}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
