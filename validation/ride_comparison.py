"""Native against Exudyn on one case, one track realization and one speed: the ride and stability
figures of both models' runs compared (``docs/ride_quality.md``, "Native against Exudyn").

Tolerance on N_MV: 3 % relative at every floor point (:data:`NMV_RTOL`). Why 3 %: N_MV is 6 times
the root sum of squares of 95th percentiles of 5 s r.m.s. values of weighted accelerations, and an
r.m.s. moves by at most the relative misfit of its signal; the two models' floor accelerations
agree within NRMS 0.2-0.4 % on smooth track (tests/test_yaw_damper_simulation.py) and the Exudyn
contact's flexibility (k_n 1e10 N/m: a wheel-on-rail resonance near 400 Hz) lies far above the
weightings' band (Wd, Wb fall off above 2 and 16 Hz); so the models should agree to about 1 %,
and 3 % still catches every error of the track input that matters (a trailing wheelset's delay,
a sign of the cross level, a wrong floor point each change N_MV by tens of per cent). The other
figures (Wz, weighted r.m.s., the EN 14363 r.m.s.) are reported beside it with their differences;
only N_MV is judged.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

#: N_MV tolerance, relative (module docstring).
NMV_RTOL = 0.03


@dataclass(frozen=True)
class QuantityDifference:
    """One figure of both models: ``name``, native and Exudyn values, relative difference
    (Exudyn / native - 1), and whether it is judged (N_MV) or reported."""

    name: str
    native: float
    exudyn: float
    judged: bool

    @property
    def relative(self) -> float:
        return self.exudyn / self.native - 1.0 if self.native != 0.0 else float("inf")


@dataclass(frozen=True)
class RideComparison:
    """The comparison of two assessments of the same run (:func:`compare_assessments`)."""

    speed: float
    quantities: tuple[QuantityDifference, ...]
    rtol: float

    @property
    def worst_nmv(self) -> float:
        """The largest |relative difference| of N_MV over the floor points."""
        return max((abs(q.relative) for q in self.quantities if q.judged), default=float("nan"))

    @property
    def passed(self) -> bool:
        judged = [q for q in self.quantities if q.judged]
        return bool(judged) and all(abs(q.relative) <= self.rtol for q in judged)

    def to_json(self) -> dict:
        return {"speed_m_s": self.speed, "rtol": self.rtol, "worst_N_MV_relative": self.worst_nmv,
                "passed": self.passed,
                "quantities": [dict(asdict(q), relative=q.relative) for q in self.quantities]}


def compare_assessments(native, exudyn, rtol: float = NMV_RTOL) -> RideComparison:
    """N_MV per floor point (judged), Wz, weighted r.m.s. and the EN 14363 sliding r.m.s.
    (reported) of two :class:`validation.ride.RunAssessment` of the same run.

    Raises
    ------
    ValueError
        Assessments of different speeds or floor points.
    """
    if abs(native.speed - exudyn.speed) > 1e-9 * native.speed:
        raise ValueError(f"compare_assessments: speeds {native.speed:g} and {exudyn.speed:g} m/s differ")
    if [p.point for p in native.comfort] != [p.point for p in exudyn.comfort]:
        raise ValueError("compare_assessments: the floor points differ")
    q = []
    for a, b in zip(native.comfort, exudyn.comfort):
        q.append(QuantityDifference(f"N_MV {a.point}", a.N_MV, b.N_MV, True))
        q.append(QuantityDifference(f"Wz lateral {a.point} (largest block)", a.wz_lateral[1], b.wz_lateral[1], False))
        q.append(QuantityDifference(f"Wz vertical {a.point} (largest block)", a.wz_vertical[1], b.wz_vertical[1], False))
        for k, axis in enumerate("yz"):
            q.append(QuantityDifference(f"weighted r.m.s. a_{axis} {a.point}", a.rms_weighted[k + 1],
                                        b.rms_weighted[k + 1], False))
    by_signal = {c.signal: c for c in (*exudyn.normal, *exudyn.simplified)}
    for c in (*native.normal, *native.simplified):
        if c.signal in by_signal:
            q.append(QuantityDifference(f"EN 14363 {c.method} r.m.s. max {c.signal}", c.rms_max,
                                        by_signal[c.signal].rms_max, False))
    return RideComparison(native.speed, tuple(q), rtol)


def compare_models(case, V: float, track, *, rtol: float = NMV_RTOL, store=None, progress=None, run_progress=None):
    """Both models' runs of ``case`` at ``V`` (m/s) on ``track`` (a
    :class:`validation.ride_runs.TrackSpec`), assessed alike and compared; each finished run kept
    in ``store`` (a :class:`validation.ride_runs.RideStore`) and re-used from it.

    Returns
    -------
    (RideComparison or None, dict)
        The comparison (None when a run failed) and the JSON of both runs.
    """
    from validation.ride import RideSettings
    from validation.ride_runs import RideRunner, run_sweep

    results = {}
    for model in ("native", "exudyn"):
        runner = RideRunner(case, model, track)

        def settings_of(V, runner=runner):
            return RideSettings(t_skip=runner.t_skip_distance / V)

        results[model] = run_sweep(runner, [V], settings_of, store=store, progress=progress,
                                   run_progress=run_progress)[0]
    doc = {m: r.to_json() for m, r in results.items()}
    if any(r.assessment is None for r in results.values()):
        return None, doc
    return compare_assessments(results["native"].assessment, results["exudyn"].assessment, rtol), doc


#: ``validate --full``'s ride comparison: the built-in car at 160 km/h on 600 m of ERRI (German)
#: high-disturbance track, seed 0 (13.5 s simulated: two 5 s blocks after the fade-in; the Exudyn
#: car runs about 60 times slower than real time on a free core, some 14 minutes). Not 200 km/h:
#: there the car, above its nonlinear critical speed, climbs its flange on this track
#: (docs/ride_quality.md).
FULL_CASE, FULL_SPEED, FULL_TRACK, FULL_LENGTH = "manchester_car", 160.0 / 3.6, "german_high", 600.0


def validate_ride(cases, all_metrics: list, out, progress=print) -> None:
    """``railhunt validate --full``'s ride comparison (:data:`FULL_CASE` ...), if that case is among
    ``cases``: its check (N_MV within :data:`NMV_RTOL` at every floor point, native against
    Exudyn) and figures are added to that case's metrics (``metrics["ride"]``, ``["checks"]``)."""
    import json

    from validation.compare import check
    from validation.ride_runs import RideStore, build_track

    for case, metrics in zip(cases, all_metrics):
        if case.name != FULL_CASE:
            continue
        progress(f"  {case.name}: ride comfort on {FULL_TRACK} track at {FULL_SPEED:.2f} m/s, native and Exudyn")
        track = build_track(FULL_TRACK, length=FULL_LENGTH)
        store = RideStore(out / f"{case.name}_ride_validate_store.json")  # resumable, as the rest of --full
        comparison, runs = compare_models(case, FULL_SPEED, track, store=store, progress=progress)
        metrics["ride"] = {"track": track.to_json(), "runs": runs,
                           "comparison": None if comparison is None else comparison.to_json()}
        (out / f"{case.name}_ride_native_vs_exudyn.json").write_text(json.dumps(metrics["ride"], indent=1))
        if comparison is None:
            failed = "; ".join(f"{m}: {r['failure']['kind']} ({r['failure']['message']})"
                               for m, r in runs.items() if "failure" in r)
            metrics["checks"].append(check("ride N_MV (EN 12299), native vs Exudyn", None, None, None, NMV_RTOL,
                                           detail=f"a run failed: {failed}"))
            continue
        worst = max((q for q in comparison.quantities if q.judged), key=lambda q: abs(q.relative))
        metrics["checks"].append(check(
            f"ride N_MV (EN 12299) on {FULL_TRACK} track at {FULL_SPEED * 3.6:.0f} km/h, native vs Exudyn",
            worst.native, worst.exudyn, abs(worst.relative), NMV_RTOL,
            detail=f"worst floor point: {worst.name}"))


def ride_markdown(all_metrics: list) -> list[str]:
    """The report's lines of the ride comparison (``--full``), empty when it did not run."""
    lines = []
    for m in all_metrics:
        ride = m.get("ride")
        if not ride or not ride.get("comparison"):
            continue
        c = ride["comparison"]
        lines += [f"### {m['case']}: ride comfort and running stability, native vs Exudyn", "",
                  f"Track {ride['track']['source']}, {ride['track']['length_m']:g} m, at {c['speed_m_s']:.2f} m/s; "
                  f"N_MV judged at {100 * c['rtol']:g} % (docs/ride_quality.md), the rest reported.", "",
                  "| quantity | native | Exudyn | Exudyn / native - 1 |", "|---|---|---|---|"]
        lines += [f"| {q['name']}{' (judged)' if q['judged'] else ''} | {q['native']:.5g} | {q['exudyn']:.5g} | "
                  f"{100 * q['relative']:+.2f} % |" for q in c["quantities"]]
        lines.append("")
    return lines


__all__ = ["FULL_CASE", "NMV_RTOL", "QuantityDifference", "RideComparison", "compare_assessments", "compare_models",
           "ride_markdown", "validate_ride"]
