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


def compare_models(case, V: float, track, *, rtol: float = NMV_RTOL, progress=None, run_progress=None):
    """Both models' runs of ``case`` at ``V`` (m/s) on ``track`` (a
    :class:`validation.ride_cli.TrackSpec`), assessed alike and compared.

    Returns
    -------
    (RideComparison or None, dict)
        The comparison (None when a run failed) and the JSON of both runs.
    """
    from validation.ride import RideSettings
    from validation.ride_cli import RideRunner, run_sweep

    results = {}
    for model in ("native", "exudyn"):
        runner = RideRunner(case, model, track)

        def settings_of(V, runner=runner):
            return RideSettings(t_skip=runner.t_skip_distance / V)

        results[model] = run_sweep(runner, [V], settings_of, progress=progress, run_progress=run_progress)[0]
    doc = {m: r.to_json() for m, r in results.items()}
    if any(r.assessment is None for r in results.values()):
        return None, doc
    return compare_assessments(results["native"].assessment, results["exudyn"].assessment, rtol), doc


__all__ = ["NMV_RTOL", "QuantityDifference", "RideComparison", "compare_assessments", "compare_models"]
