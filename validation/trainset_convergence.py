"""V_cr against the number of cars N of a trainset (``docs/trainsets.md``, "V_cr against N").

``python -m validation.trainset_convergence [CASE] [--cars 1,2,3,5] [--out DIR]``: the trainset
``CASE`` (default ``manchester_trainset_3``) rebuilt with N cars (``trainset.n_cars``), its linear
critical speed with every crossing (native model), the crossing modes' largest car share; one
line per N as it finishes (progress), a JSON file and the plot ``trainset_vcr_vs_n.png``, the
single car's V_cr as the reference line. Stop it with Ctrl-C: finished N are in the JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def trainset_of(case, n: int):
    """``case`` with ``n`` cars (the same car and coupler tables)."""
    from railcore.case_file import read_trainset

    tables = case.document.to_dict() if hasattr(case.document, "to_dict") else dict(case.document.tables)
    tables["trainset"] = {**tables["trainset"], "n_cars": int(n)}
    tables["case"] = {**tables["case"], "name": f"{tables['case']['name']}_n{n}"}
    return read_trainset(tables, case.origin, Path(case.document.base_dir))


def run(case_name: str, cars, out: Path, variants=None) -> dict:
    from railcore.case_file import load_case, with_parameters
    from validation.vehicle_analysis import vehicle_critical_speed

    base = load_case(case_name)
    variants = variants or {"chosen couplers": {}}
    record: dict = {"case": case_name, "series": {}}
    path = out / "trainset_vcr_vs_n.json"
    for label, changes in variants.items():
        series = record["series"].setdefault(label, [])
        for n in cars:
            case = with_parameters(trainset_of(base, n), changes) if changes else trainset_of(base, n)
            t0 = time.perf_counter()
            a = vehicle_critical_speed(case, "native", scan="adaptive")
            crossings = [{"speed_m_s": c.speed, "frequency_hz": c.frequency_hz, "direction": c.direction,
                          "label": m.label, "largest_car": None if m.largest_car is None else list(m.largest_car)}
                         for c, m in zip(a.result.crossings, a.modes)]
            crit = a.result.critical_speed
            series.append({"n_cars": n, "critical_speed_m_s": None if crit is None else crit.speed,
                           "crossings": crossings, "wall_time_s": time.perf_counter() - t0})
            print(f"{label:22s} N = {n:2d}: V_cr = {series[-1]['critical_speed_m_s']} m/s, "
                  f"{len(crossings)} crossings, {series[-1]['wall_time_s']:.1f} s", flush=True)
            path.write_text(json.dumps(record, indent=1))
    return record


def plot(record: dict, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # relative to the single car: the changes are small (a bogie-hunting car), and an absolute
    # axis would hide how small behind an auto-scaled range
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    v1 = None
    for (label, series), marker in zip(record["series"].items(), "osd^v"):
        one = [s["critical_speed_m_s"] for s in series if s["n_cars"] == 1 and s["critical_speed_m_s"]]
        v1 = one[0] if one else v1
        pts = [(s["n_cars"], 100.0 * (s["critical_speed_m_s"] / v1 - 1.0)) for s in series if s["critical_speed_m_s"]]
        ax.plot(*zip(*pts), marker=marker, label=label)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("number of cars N")
    ax.set_ylabel("V_cr(N) / V_cr(1) - 1 (%)")
    ax.set_title(f"{record['case']}: V_cr against N (native, linear creep)\n"
                 f"single car V_cr(1) = {v1:.3f} m/s = {v1 * 3.6:.2f} km/h", fontsize=10)
    ax.set_xticks(sorted({s["n_cars"] for ser in record["series"].values() for s in ser}))
    ax.grid(True, alpha=0.3)
    ax.legend()
    p = out / "trainset_vcr_vs_n.png"
    fig.tight_layout()
    fig.savefig(p, dpi=120)
    plt.close(fig)
    return p


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", nargs="?", default="manchester_trainset_3")
    ap.add_argument("--cars", default="1,2,3,5")
    ap.add_argument("--out", default="docs/figures")
    ap.add_argument("--stiff", action="store_true", help="add the series with couplers 100x stiffer")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cars = [int(c) for c in args.cars.split(",")]
    variants = {"chosen couplers": {}}
    if args.stiff:
        variants["couplers 100x stiffer"] = {"coupler.k_y": 1e7, "coupler.k_psi": 5e7}
    try:
        record = run(args.case, cars, out, variants)
    except KeyboardInterrupt:
        print("interrupted: the finished N are in trainset_vcr_vs_n.json", file=sys.stderr)
        return 130
    print(plot(record, out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
