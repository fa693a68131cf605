"""Trainset studies on the sparse path (``docs/trainsets.md``, "Studies"): V_cr against the number
of cars N, against the couplers' stiffness and damping, and with one car different from the others
at the front, middle or rear, with the crossing mode's share per car along the train.

    python -m validation.trainset_studies [--out docs/figures] [--only n,yaw,coupler,different] [--new]

Every result is appended to ``trainset_studies.json`` in OUT as it finishes (one line of progress
each); a second run skips what the JSON holds (resumable after Ctrl-C; ``--new`` starts again).
A failed evaluation is recorded with its error and named at the end, and the exit code is 1.
Plots: ``trainset_vcr_vs_n_large.png``, ``trainset_coupler_sweep.png``,
``trainset_one_car_different.png``, ``trainset_mode_along_train.png``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

CASE = "manchester_trainset_3"
#: the numbers of cars of the V_cr-vs-N study
CARS = (1, 2, 3, 5, 10, 20, 50, 100)
#: the coupler series: the case's chosen couplers and couplers 100 times stiffer (trainset_convergence's)
SERIES = {"chosen couplers": {}, "couplers 100x stiffer": {"coupler.k_y": 1e7, "coupler.k_psi": 5e7}}
#: the series whose critical mode is the carbodies' collective hunting (yaw couplers 2000 times the
#: case's), to N = 20 (``--only yaw``)
YAW_SERIES = {"yaw couplers 2000x stiffer": {"coupler.k_psi": 1e9}}
YAW_CARS = (1, 2, 3, 5, 10, 20)
#: the sweeps over decades (N = 5), each one coupler value with the others at the case's
SWEEPS = {"coupler.k_y": (1e3, 1e4, 1e5, 1e6, 1e7, 1e8), "coupler.k_psi": (1e4, 1e5, 1e6, 1e7, 1e8, 1e9),
          "coupler.c_y": (0.0, 1e3, 1e4, 1e5, 1e6), "coupler.c_psi": (0.0, 1e4, 1e5, 1e6, 1e7)}
SWEEP_CARS = 5
#: one car different (N = 5 cars, at the front c1, the middle c3, the rear c5): the parameter and
#: its value (a softer primary longitudinal stiffness: the wheelsets' yaw guidance, as worn
#: bushes; half the car's 31.4 MN/m)
DIFFERENT = {"primary.k_x_p": 0.5 * 31391000.0}
DIFFERENT_CARS = 5


def _trainset(n: int, changes=None):
    from railcore.case_file import load_case, with_parameters
    from validation.trainset_convergence import trainset_of

    case = trainset_of(load_case(CASE), n)
    return with_parameters(case, changes) if changes else case


def car_shares(family, crossing) -> list[float]:
    """Each car's share of the crossing mode's kinetic energy (:func:`railcore.modal_energy.
    modal_energy` per car on its mass block; the cars' absolute energies normalised to 1)."""
    from railcore.linear_system import LinearSystem
    from railcore.modal_energy import modal_energy

    u = np.asarray(crossing.mode)
    energies = []
    for where, M in family.mass_blocks:
        coords = family.coordinates[where]
        z = np.zeros_like(M)
        e = modal_energy(LinearSystem(M, z, z, coords, crossing.speed), crossing.eigenvalue, u[where])
        energies.append(e.kinetic_energy)
    total = sum(energies)
    return [e / total for e in energies]


def evaluate(n: int, changes=None) -> dict:
    """The sparse critical speed of the trainset with n cars and ``changes``, its crossing's
    frequency and per-car shares."""
    from native_model.vehicle.trainset_linearization import trainset_critical_speed

    t0 = time.perf_counter()
    result, family, info = trainset_critical_speed(_trainset(n, changes))
    crit = result.critical_speed
    return {"n_cars": n, "changes": changes or {}, "V_cr_m_s": None if crit is None else crit.speed,
            "frequency_hz": None if crit is None else crit.frequency_hz,
            "car_shares": None if crit is None else car_shares(family, crit),
            "crossings_m_s": [c.speed for c in result.crossings], "runs": result.n_evaluations,
            "seconds": time.perf_counter() - t0}


def single_car(changes=None) -> dict:
    """The car alone (N = 1), the reference of the one-car-different study."""
    return evaluate(1, {f"car.{k}": v for k, v in (changes or {}).items()})


def plan(only) -> list[tuple[str, dict]]:
    """(key, job) of every evaluation of the studies in ``only``."""
    jobs = []
    if "n" in only:
        for label, ch in SERIES.items():
            jobs += [(f"n|{label}|{n}", {"n": n, "changes": ch}) for n in CARS]
    if "yaw" in only:
        for label, ch in YAW_SERIES.items():
            jobs += [(f"n|{label}|{n}", {"n": n, "changes": ch}) for n in YAW_CARS]
    if "coupler" in only:
        for path, values in SWEEPS.items():
            jobs += [(f"coupler|{path}|{v:g}", {"n": SWEEP_CARS, "changes": {path: v}}) for v in values]
    if "different" in only:
        (path, value), = DIFFERENT.items()
        jobs.append(("different|uniform", {"n": DIFFERENT_CARS, "changes": {}}))
        jobs.append(("different|alone", {"n": 1, "changes": {f"car.{path}": value}}))
        for where, i in (("front", 1), ("middle", (DIFFERENT_CARS + 1) // 2), ("rear", DIFFERENT_CARS)):
            jobs.append((f"different|{where}", {"n": DIFFERENT_CARS, "changes": {f"car.c{i}.{path}": value}}))
    return jobs


def run(out: Path, only, new: bool = False, merge=()) -> tuple[dict, list[str]]:
    path = out / "trainset_studies.json"
    record = {} if new or not path.exists() else json.loads(path.read_text())
    for other in merge:  # the JSON of runs made elsewhere (parallel processes), theirs where both have a key
        record.update(json.loads(Path(other).read_text()))
    failed = []
    for key, job in plan(only):
        if key in record and "error" not in record[key]:
            continue
        try:
            record[key] = evaluate(job["n"], job["changes"])
            r = record[key]
            print(f"{key:45s} V_cr {r['V_cr_m_s']:.6f} m/s  {r['seconds']:6.1f} s", flush=True)
        except Exception as exc:  # recorded, named at the end, exit code 1
            record[key] = {"error": f"{type(exc).__name__}: {exc}", **job}
            failed.append(f"{key}: {record[key]['error']}")
            print(f"{key:45s} FAILED {record[key]['error']}", flush=True)
        path.write_text(json.dumps(record, indent=1))
    return record, failed


# --------------------------------------------------------------------------------------------------
# Plots
# --------------------------------------------------------------------------------------------------

def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    """Lay out, write (PNG, 120 dpi) and close ``fig``."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_vcr_vs_n(record: dict, out: Path) -> Path | None:
    """V_cr(N) / V_cr(1) - 1 of the coupler series (left) and of the stiff yaw couplers' collective
    carbody hunting (right: a hundred times larger scale)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.2))
    v1 = None
    for ax, series, markers in ((axes[0], SERIES, "os"), (axes[1], YAW_SERIES, "^")):
        for (label, _), marker in zip(series.items(), markers):
            pts = [(n, record[f"n|{label}|{n}"]["V_cr_m_s"]) for n in CARS
                   if record.get(f"n|{label}|{n}", {}).get("V_cr_m_s")]
            if not pts or 1 not in dict(pts):
                continue
            v1 = dict(pts)[1]
            ax.semilogx([p[0] for p in pts], [100.0 * (p[1] / v1 - 1.0) for p in pts], marker=marker, label=label)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xticks(CARS, [str(n) for n in CARS])
        ax.set_xlabel("number of cars N")
        ax.set_ylabel("V_cr(N) / V_cr(1) - 1 (%)")
        ax.grid(True, which="both", alpha=0.3)
        if ax.lines[1:]:
            ax.legend(fontsize=8)
    if v1 is None:
        plt.close(fig)
        return None
    axes[0].set_title("bogie hunting (the case's couplers, and k_y, k_psi x 100)", fontsize=9)
    axes[1].set_title("yaw couplers k_psi = 1e9 N m/rad (N to 20): another critical mode", fontsize=9)
    fig.suptitle(f"{CASE} cars: V_cr against N (native, sparse path); single car V_cr(1) = {v1:.4f} m/s "
                 f"= {3.6 * v1:.2f} km/h", fontsize=10)
    return _save(fig, out / "trainset_vcr_vs_n_large.png")


def plot_coupler_sweep(record: dict, out: Path) -> Path | None:
    plt = _plt()
    base = record.get("n|chosen couplers|1", {}).get("V_cr_m_s")
    fig, axes = plt.subplots(2, 2, figsize=(9.0, 6.4))
    units = {"coupler.k_y": "N/m", "coupler.k_psi": "N m/rad", "coupler.c_y": "N s/m", "coupler.c_psi": "N m s/rad"}
    drawn = False
    for ax, (path, values) in zip(axes.ravel(), SWEEPS.items()):
        pts = [(v, record[f"coupler|{path}|{v:g}"]["V_cr_m_s"]) for v in values
               if record.get(f"coupler|{path}|{v:g}", {}).get("V_cr_m_s")]
        if not pts:
            continue
        drawn = True
        # zero damping drawn at a decade below the smallest non-zero value, marked
        xs = [v if v > 0 else min(x for x in values if x > 0) / 10.0 for v, _ in pts]
        ax.semilogx(xs, [v for _, v in pts], "o-")
        for (v, y), x in zip(pts, xs):
            if v == 0:
                ax.annotate("0", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
        if base:
            ax.axhline(base, color="tab:red", ls="--", lw=1.0, label=f"single car {base:.3f} m/s")
            ax.legend(fontsize=8)
        ax.set_xlabel(f"{path.split('.')[1]} ({units[path]})")
        ax.set_ylabel("V_cr (m/s)")
        ax.grid(True, which="both", alpha=0.3)
    if not drawn:
        plt.close(fig)
        return None
    fig.suptitle(f"{CASE} cars, N = {SWEEP_CARS}: V_cr against one coupler value\n"
                 "(the others at the case's: k_y 1e5 N/m, k_psi 5e5 N m/rad, c_y 0, c_psi 5e4 N m s/rad)", fontsize=10)
    return _save(fig, out / "trainset_coupler_sweep.png")


def plot_one_car_different(record: dict, out: Path) -> Path | None:
    plt = _plt()
    keys = ["uniform", "alone", "front", "middle", "rear"]
    got = {k: record.get(f"different|{k}", {}) for k in keys}
    if not all(g.get("V_cr_m_s") for g in got.values()):
        return None
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.0, 4.2), gridspec_kw={"width_ratios": [1, 1.3]})
    (path, value), = DIFFERENT.items()
    labels = [f"{DIFFERENT_CARS} equal\ncars", "the different\ncar alone", "different car\nat front (c1)",
              "different car\nin middle (c3)", "different car\nat rear (c5)"]
    v = [got[k]["V_cr_m_s"] for k in keys]
    ax.bar(range(5), v, color=["tab:gray", "tab:red", "tab:blue", "tab:blue", "tab:blue"])
    lo = min(v)
    ax.set_ylim(lo - 0.3 * (max(v) - lo) - 0.05, max(v) + 0.2 * (max(v) - lo) + 0.05)
    for i, x in enumerate(v):
        ax.text(i, x, f"{x:.3f}", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(range(5), labels, fontsize=8)
    ax.set_ylabel("V_cr (m/s)")
    ax.set_title(f"{path} x 0.5 on one car", fontsize=9)
    ax.grid(True, axis="y", alpha=0.3)
    for k, marker in zip(("front", "middle", "rear"), "o^s"):
        shares = got[k]["car_shares"]
        bx.plot(range(1, len(shares) + 1), shares, marker=marker, label=f"different car at the {k}")
    bx.plot(range(1, DIFFERENT_CARS + 1), got["uniform"]["car_shares"], "k--", marker=".", label="equal cars")
    bx.axhline(0.5, color="tab:red", ls=":", lw=1.0, label="localized above 0.5")
    bx.set_xticks(range(1, DIFFERENT_CARS + 1), [f"c{i}" for i in range(1, DIFFERENT_CARS + 1)])
    bx.set_xlabel("car (c1 leading)")
    bx.set_ylabel("share of the crossing mode's kinetic energy")
    bx.set_ylim(0.0, 1.0)
    bx.legend(fontsize=7)
    bx.grid(True, alpha=0.3)
    fig.suptitle(f"{CASE} cars, N = {DIFFERENT_CARS}, one car with a softer primary longitudinal stiffness",
                 fontsize=10)
    return _save(fig, out / "trainset_one_car_different.png")


def plot_mode_along_train(record: dict, out: Path) -> Path | None:
    """Each car's share of the crossing mode's kinetic energy against its place from the front."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8.0, 4.0))
    drawn = False
    for n, marker in zip((5, 10, 20, 50, 100), ".o^sd"):
        r = record.get(f"n|chosen couplers|{n}", {})
        if not r.get("car_shares"):
            continue
        drawn = True
        ax.semilogx(np.arange(1, n + 1), r["car_shares"], marker=marker, ms=3, lw=1,
                    label=f"N = {n} (V_cr {r['V_cr_m_s']:.5f} m/s)")
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xticks([1, 2, 3, 5, 10, 20, 50, 100], ["1", "2", "3", "5", "10", "20", "50", "100"])
    ax.set_xlabel("car i from the front (c1 leading)")
    ax.set_ylabel("share of the crossing mode's kinetic energy")
    ax.set_title(f"{CASE} cars, chosen couplers: the crossing mode along the train", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out / "trainset_mode_along_train.png")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/figures")
    ap.add_argument("--only", default="n,yaw,coupler,different", help="comma list of: n, yaw, coupler, different")
    ap.add_argument("--new", action="store_true", help="ignore the JSON of an earlier run")
    ap.add_argument("--merge", nargs="*", default=(), help="JSON files of other runs to take results from")
    args = ap.parse_args(argv)
    only = {s.strip() for s in args.only.split(",") if s.strip()}
    unknown = only - {"n", "yaw", "coupler", "different"}
    if unknown:
        print(f"--only: unknown {', '.join(sorted(unknown))}; allowed: n, yaw, coupler, different", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        record, failed = run(out, only, args.new, args.merge)
    except KeyboardInterrupt:
        print("interrupted: the finished evaluations are in trainset_studies.json; run again to resume",
              file=sys.stderr)
        return 130
    for f in (plot_vcr_vs_n, plot_coupler_sweep, plot_one_car_different, plot_mode_along_train):
        p = f(record, out)
        if p is not None:
            print(p)
    if failed:
        print(f"{len(failed)} evaluation(s) failed:\n  " + "\n  ".join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
