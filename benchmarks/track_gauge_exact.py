"""The widened gauge on S1002/UIC60: the rigid wheelset's height and roll by each model's gauge law
against the exact per-side contact (measured once; ``docs/track_irregularities.md``, "On real
profiles").

For a ``manchester_bogie`` wheelset at lateral position y on rails moved apart by g (each g/2
out), the pose (z, phi) where both wheels touch their rails (zero gaps), three ways:

- the Exudyn per-side table law (``exudyn_models.track_contact``: each wheel's gap T1 from the
  pair's table at y -+ g/2), solved by Newton;
- the exact 3-D per-side contact (``railcore.geometry.yawed_contact.PoseContact`` through
  ``exudyn_models.pose_contact``: each wheel's least gap against its own rail at y -+ g/2, no
  table), solved by Newton;
- the native simplification (T13, ``gauge_pose="pair"``): the pair's tabulated pose at y, as on
  nominal gauge;
- the native exact twin (T16, ``gauge_pose="per_side"``,
  :class:`native_model.vehicle.gauge_kinematics.WidenedGaugeKinematics`: both wheels' gaps at
  their own rails from the native model's table).

    .venv/bin/python benchmarks/track_gauge_exact.py

and the cost of the twin: one compiled evaluation of ``manchester_car``'s dynamics on ERRI low
track with either gauge pose.
"""

from __future__ import annotations

import numpy as np


def main() -> int:
    import exudyn_models.vehicle as ev
    from exudyn_models.pose_contact import PoseProfileContact
    from native_model.vehicle.gauge_kinematics import WidenedGaugeKinematics
    from native_model.vehicle.model import vehicle_model
    from railcore.case_file import load_case
    from validation.gauge_references import exact_gaps, table_gaps, zero_gap_pose

    V = 40.0
    case = load_case("manchester_bogie")
    w = ev.build_vehicle(case, V).wheelsets[0]
    native = next(p for p in vehicle_model(case).parts if p.is_wheelset).wheelset.kinematics
    z_ref, table = w.setup.z_ref, w.setup.table
    contact = PoseProfileContact(w.case)
    print("y (mm)  g (mm)   z - z_ref (um): per-side table   exact   native pair  native per-side  |  roll (urad): "
          "per-side table   exact   native pair  native per-side")
    worst = worst_native = worst_laws = 0.0
    for y in (0.0, 1e-3, 2e-3, 3e-3, -2e-3):
        for g in (1e-3, 2e-3):
            za, pa = zero_gap_pose(table_gaps(w, y, g, V), z_ref, 0.0, tol=1e-13)
            zb, pb = zero_gap_pose(exact_gaps(contact, y, g), z_ref, 0.0, tol=1e-13)
            zn, pn = table.rigid_pose(y)
            zs, ps = WidenedGaugeKinematics(native, g).pose(y)[:2]
            worst = max(worst, abs(za - zb), 0.75 * abs(pa - pb))
            worst_native = max(worst_native, abs(zs - zb), 0.75 * abs(ps - pb))
            worst_laws = max(worst_laws, abs(zs - za), 0.75 * abs(ps - pa))
            print(f"{y * 1e3:6.1f}  {g * 1e3:6.1f}   {1e6 * (za - z_ref):26.2f} {1e6 * (zb - z_ref):8.2f} "
                  f"{1e6 * (zn - z_ref):12.2f} {1e6 * (zs - z_ref):16.2f}  |  {1e6 * pa:23.2f} {1e6 * pb:7.2f} "
                  f"{1e6 * pn:12.2f} {1e6 * ps:16.2f}")
    print(f"largest difference per-side table vs exact: {worst * 1e9:.1f} nm (height, or roll times 0.75 m)")
    print(f"largest difference native per-side vs exact: {worst_native * 1e9:.1f} nm (height, or roll times 0.75 m)")
    print(f"largest difference native per-side vs the Exudyn per-side table law: {worst_laws * 1e12:.1f} pm")
    _cost()
    return 0


def _cost(repeats: int = 7, calls: int = 200) -> None:
    """CPU time of one compiled evaluation of ``manchester_car``'s dynamics on ERRI low track (all
    four channels), the two gauge poses: medians of ``repeats`` blocks of ``calls`` evaluations at
    a fixed state (the load average beside it)."""
    import os
    import time

    from native_model.vehicle.compiled_dynamics import kernel_track
    from native_model.vehicle.compiled_simulation import compiled
    from native_model.vehicle.model import vehicle_model
    from railcore.case_file import load_case
    from railcore.track_input import track_input
    from railcore.track_irregularity import realize, spectrum

    model = vehicle_model(load_case("manchester_car"))
    track = track_input(realize(spectrum("german_low"), 400.0, seed=0), fade_in=0.0)
    cv = compiled(model)
    q, qd = np.zeros(model.n_dof), np.zeros(model.n_dof)
    for p in model.parts:
        if p.is_wheelset:
            q[model.coordinates.index(f"{p.body.name}.y")] = 1e-3
            qd[model.coordinates.index(f"{p.body.name}.y")] = 1e-2
    print("\ncompiled evaluation of manchester_car's dynamics on ERRI low track (CPU time, median of "
          f"{repeats} x {calls} calls; load average {os.getloadavg()[0]:.1f})")
    for gauge_pose in ("pair", "per_side"):
        tr = kernel_track(model, track, gauge_pose)
        arrays = cv.track_arrays(tr)
        cv.dynamics(q, qd, 44.4, track=tr, x=50.0, track_arrays=arrays)  # compiled before the clock
        times = []
        for _ in range(repeats):
            t0 = time.process_time()
            for k in range(calls):
                cv.dynamics(q, qd, 44.4, track=tr, x=50.0 + 0.1 * k, track_arrays=arrays)
            times.append((time.process_time() - t0) / calls)
        print(f"  gauge_pose={gauge_pose!r:11s} {1e6 * float(np.median(times)):8.1f} us per evaluation")


if __name__ == "__main__":
    raise SystemExit(main())
