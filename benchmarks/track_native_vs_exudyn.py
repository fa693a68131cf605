"""Native against Exudyn on irregular track, the built-in car on real profiles (measured once, not
in CI: the Exudyn run takes tens of minutes).

``manchester_car`` (S1002/UIC60, its contact forces: Shen-Hedrick-Elkins saturation, flange in the
tables) at 160 km/h on an ERRI B176 low-disturbance realization of all four channels (3-70 m,
seed 0), 10 s, from the centred run (the track faded in over 20 m from the leading wheelset). The
native model on its compiled path (rtol 1e-8), the Exudyn model at k_n = 4e10 N/m (the validation's)
with its generalized-alpha step (default 0.25 ms, the tabulated profiles' step of the nonlinear
comparisons). Prints the NRMS of every wheelset's y (relative to its rails) and psi, guiding forces,
the frames' and the floor's lateral accelerations on the native 2 ms grid, the run times, and
writes a figure of w1.y, w1.sum_Y, b1.w1.ay and floor.mid.ay of both models.

    python benchmarks/track_native_vs_exudyn.py [--t-end 10] [--step 2.5e-4] [--out DIR]
        [--forces case|linear] [--fade-in 20] [--creep-velocity material|rail_geometry]
        [--gauge-pose pair|per_side]

``--creep-velocity`` is given to both models (``docs/track_irregularities.md``, T15; the native
model on its compiled engine for either);
``--gauge-pose per_side`` runs the native exact gauge twin (T16-T18).

Each model's run is kept in DIR (``track_<model>.npz``): a second call with the same settings
reuses it (Ctrl-C during the Exudyn run loses only that run).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

SPEED_KMH = 160.0


def _outputs(r, names):
    return {n: np.asarray(r.series(n), dtype=float) for n in names}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=10.0, help="simulated time, s")
    ap.add_argument("--step", type=float, default=2.5e-4, help="Exudyn generalized-alpha step, s")
    ap.add_argument("--out", type=Path, default=Path("track_native_vs_exudyn"), help="output folder")
    ap.add_argument("--forces", choices=("case", "linear"), default="case",
                    help="the case's contact forces or linear creep")
    ap.add_argument("--fade-in", type=float, default=20.0, help="fade-in length, m")
    ap.add_argument("--creep-velocity", choices=("material", "rail_geometry"), default="material")
    ap.add_argument("--gauge-pose", choices=("pair", "per_side"), default="pair")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    import exudyn_models.vehicle as ev
    from exudyn_models.wheelset import ContactSettings
    from native_model.vehicle.model import vehicle_model
    from native_model.vehicle.simulation import simulate
    from railcore.case_file import load_case
    from railcore.track_input import track_input
    from railcore.track_irregularity import realize, spectrum
    from validation.compare import nrms
    from validation.exudyn_comparison import CONTACT_STIFFNESS

    case = load_case("manchester_car")
    V = SPEED_KMH / 3.6
    length = 200.0 * np.ceil((V * args.t_end + 100.0) / 200.0)
    track = track_input(realize(spectrum("german_low"), length, seed=0), fade_in=args.fade_in)
    from railcore.contact_model import ContactForceModel

    forces = case.contact_forces if args.forces == "case" else ContactForceModel()
    wheelsets = ["w1", "w2", "w3", "w4"]
    names = [f"{w}.{c}" for w in wheelsets for c in ("y", "psi", "Y_left", "Y_right", "sum_Y")]
    names += ["b1.w1.ay", "b1.w2.ay", "b2.w3.ay", "b2.w4.ay", "floor.b1.ay", "floor.mid.ay", "floor.b2.ay"]
    settings = {"t_end": args.t_end, "step": args.step, "V": V, "track": track.source, "k_n": CONTACT_STIFFNESS,
                "forces": args.forces, "fade_in": args.fade_in, "creep_velocity": args.creep_velocity,
                "gauge_pose": args.gauge_pose}
    runs = {}
    for label in ("native", "exudyn"):
        path = args.out / f"track_{label}.npz"
        if path.exists():
            data = np.load(path, allow_pickle=False)
            if json.loads(str(data["settings"])) == settings:
                runs[label] = (data["t"], {n: data[n] for n in names}, float(data["wall"]))
                print(f"{label}: reused {path}")
                continue
        print(f"{label}: running {args.t_end:g} s at {SPEED_KMH:g} km/h on {track.source} ...", flush=True)
        t0 = time.perf_counter()

        def progress(f, t0=t0, label=label):
            print(f"  {label} {100 * f:5.1f} %  {time.perf_counter() - t0:7.1f} s", flush=True)

        if label == "native":
            r = simulate(vehicle_model(case, forces=forces), V, t_end=args.t_end, rtol=1e-8, atol=1e-11,
                         output_period=2e-3, engine="compiled", track=track, creep_velocity=args.creep_velocity,
                         gauge_pose=args.gauge_pose)
        else:
            step_progress = {"next": 0.0}

            def exudyn_progress(f):
                if f >= step_progress["next"]:
                    step_progress["next"] = f + 0.05
                    progress(f)

            r = ev.simulate(case, V, 0.0, args.t_end, ContactSettings(k_n=CONTACT_STIFFNESS), step=args.step,
                            output_period=2e-3, forces=forces, track=track, progress=exudyn_progress,
                            creep_velocity=args.creep_velocity)
        wall = time.perf_counter() - t0
        out = _outputs(r, names)
        np.savez(path, t=r.t, wall=wall, settings=json.dumps(settings), **out)
        runs[label] = (r.t, out, wall)
        print(f"{label}: {wall:.1f} s wall", flush=True)

    (tn, yn, wn), (te, ye, we) = runs["native"], runs["exudyn"]
    print(f"\nmanchester_car, {SPEED_KMH:g} km/h, {track.source}, {args.t_end:g} s; Exudyn step {args.step:g} s, "
          f"k_n {CONTACT_STIFFNESS:g} N/m")
    print(f"wall time: native {wn:.1f} s, Exudyn {we:.1f} s (ratio {we / wn:.0f})")
    print(f"{'output':14s} {'NRMS':>8s} {'RMS native':>12s} {'RMS Exudyn':>12s}")
    worst = 0.0
    for n in names:
        e = nrms(tn, yn[n], te, ye[n], step=2e-3)
        worst = max(worst, e)
        print(f"{n:14s} {e:8.3%} {np.sqrt(np.mean(yn[n] ** 2)):12.4g} {np.sqrt(np.mean(ye[n] ** 2)):12.4g}")
    print(f"largest NRMS {worst:.3%}")
    _plot(tn, yn, te, ye, args.out / "track_native_vs_exudyn.png", f"manchester_car, {SPEED_KMH:g} km/h, "
          f"{track.source}\nnative gauge_pose={args.gauge_pose!r}, creep_velocity={args.creep_velocity!r}, "
          f"{args.forces} creep forces; Exudyn step {args.step * 1e3:g} ms, k_n {CONTACT_STIFFNESS:g} N/m")
    return 0 if worst < 0.03 else 1


def _plot(tn, yn, te, ye, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("w1.y", 1e3, "w1 y relative to its rails (mm)"), ("w1.sum_Y", 1e-3, "w1 guiding force sum_Y (kN)"),
              ("b1.w1.ay", 1.0, "frame b1 above w1, a_y (m/s$^2$)"), ("floor.mid.ay", 1.0, "floor mid-car a_y (m/s$^2$)")]
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 9), sharex=True)
    for ax, (n, scale, label) in zip(axes, panels):
        ax.plot(tn, yn[n] * scale, lw=1.0, label="native")
        ax.plot(te, ye[n] * scale, "--", lw=1.0, label="Exudyn")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
