"""Design proposals of a study: the parameter changes that raise V_cr most, from eigenvalue
sensitivities at the base case, each checked by recomputation (docs/studies.md, "Design proposals").

For each of the study's parameters p (a component's parameter, by its case-file path) at the base
case:

1. ``dV_cr/dp`` and the elasticity ``e = (p / V_cr) dV_cr/dp`` from the left and right
   eigenvectors of the critical crossing (:func:`validation.vehicle_analysis.vehicle_sensitivities`,
   :func:`railcore.sensitivity.critical_speed_sensitivities`; docs/sensitivity.md);
2. the favourable direction ``sign(dV_cr/dp)`` and the proposed value: the end of the study's
   range in that direction (a normal distribution: the mean +- 2 sd), eq. (D1);
3. a check by recomputation: the critical speed recomputed at ``p + h``, ``h`` a step of
   :data:`CHECK_REL_STEP` of ``|p|`` in the favourable direction (at most to the range end),
   against the first-order prediction ``dV_cr/dp h``, eq. (D2), and at ``p - h``; a proposal is
   *confirmed* when the first agrees within :data:`CHECK_RTOL` and the second changes V_cr the
   other way (V_cr has a slope at the base, not a minimum);
4. the critical speed recomputed with the parameter alone at its proposed value.

The proposals are ranked by ``|e|`` (the rise of V_cr per unit relative change; among the
confirmed ones first); the top ``n_apply`` confirmed proposals are applied together and the
critical speed of that case is recomputed (not predicted), with its mode class.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Callable

#: Relative step of the recomputation check (eq. D2): small enough that the second-order term,
#: (h / 2) V_cr'' / V_cr' relative to the first, is a fraction of a per cent for a dependence
#: smooth on the parameter's own scale; large enough that the recomputed change (e.g. 0.01 x an
#: elasticity of 0.01 x 100 m/s = 0.01 m/s) stands far above the critical-speed search's
#: resolution (its crossings are refined to 1e-6 m/s, Brent's xtol).
CHECK_REL_STEP = 0.01
#: A proposal is confirmed when |recomputed - predicted| <= CHECK_RTOL |predicted| (eq. D2):
#: ten times the truncation expected at CHECK_REL_STEP, so that a wrong sign, a wrong scale or a
#: kink (a table interpolated linearly) fails it and a smooth dependence passes.
CHECK_RTOL = 0.1
#: How many confirmed proposals the report applies together by default.
N_APPLY = 3


@dataclass(frozen=True)
class Proposal:
    """One proposed change: a parameter moved in the direction that raises V_cr.

    Attributes
    ----------
    rank : int
        1 = largest |elasticity| (confirmed proposals first).
    path, component : str
        The parameter's case-file path and its component (``"primary.w2"``).
    base : float
        Its base value (SI).
    dV_dp : float
        dV_cr/dp at the base case (m/s per SI unit), from the eigenvalue derivatives.
    elasticity : float
        (p / V_cr) dV_cr/dp (-): per cent of V_cr per per cent of p.
    direction : int
        +1: raise the parameter; -1: lower it.
    target : float
        The proposed value (SI): the end of the study's range in ``direction`` (eq. D1).
    target_how : str
        "range end" or "mean + 2 sd" / "mean - 2 sd" (a normal distribution).
    predicted_gain_m_s : float
        dV_cr/dp (target - base), first order (m/s).
    check_step : float
        h of the check (SI, signed).
    check_predicted_m_s, check_recomputed_m_s : float
        dV_cr/dp h, and V_cr(p + h) - V_cr(p) recomputed (m/s).
    check_rel_error : float
        |recomputed - predicted| / |predicted| (-).
    check_opposite_m_s : float
        V_cr(p - h) - V_cr(p), recomputed (m/s): of the opposite sign for a slope; of the same sign
        as ``check_recomputed_m_s`` where V_cr has a minimum at the base (a kink: e.g. two modes of
        nearly equal frequency, a nearly double eigenvalue, whose first-order derivative does not
        hold over a finite step).
    confirmed : bool
        ``check_rel_error <= CHECK_RTOL`` and the opposite step changes V_cr the other way.
    recomputed_gain_m_s : float
        V_cr with this parameter alone at ``target`` minus the base V_cr, recomputed (m/s; NaN
        if that case has no critical speed).
    target_mode_class : str or None
        The critical mode's class there.
    """

    rank: int
    path: str
    component: str
    base: float
    dV_dp: float
    elasticity: float
    direction: int
    target: float
    target_how: str
    predicted_gain_m_s: float
    check_step: float
    check_predicted_m_s: float
    check_recomputed_m_s: float
    check_rel_error: float
    check_opposite_m_s: float
    confirmed: bool
    recomputed_gain_m_s: float
    target_mode_class: str | None


@dataclass(frozen=True)
class DesignProposals:
    """The ranked proposals of a study and the top ones applied together.

    Attributes
    ----------
    base_V_cr_m_s : float
        The base case's critical speed (m/s), its frequency (Hz) and mode class.
    proposals : tuple of Proposal
        Ranked.
    skipped : tuple of (str, str)
        Parameters without a proposal and why (no effect, no room in the favourable direction
        within the range, a value 0 with no relative step, ...).
    applied : dict of str to float
        The top confirmed proposals applied together: path -> proposed value (SI).
    combined : dict
        The recomputed result of that case: status, V_cr_m_s, frequency_hz, mode_class; and
        ``predicted_gain_m_s``, the sum of the applied proposals' first-order gains.
    check_rel_step, check_rtol : float
        As :data:`CHECK_REL_STEP`, :data:`CHECK_RTOL`.
    """

    base_V_cr_m_s: float
    base_frequency_hz: float
    base_mode_class: str | None
    proposals: tuple[Proposal, ...]
    skipped: tuple[tuple[str, str], ...]
    applied: dict = field(default_factory=dict)
    combined: dict = field(default_factory=dict)
    check_rel_step: float = CHECK_REL_STEP
    check_rtol: float = CHECK_RTOL

    def to_dict(self) -> dict:
        out = asdict(self)
        out["skipped"] = [{"path": p, "reason": r} for p, r in self.skipped]
        return out


def _sensitivity_rows(case, model: str, zeta_min: float, paths: list[str]):
    """{path: (dV_dp, elasticity)} of the first destabilising crossing, and the base analysis row."""
    from railcore.vehicle import VehicleCase

    if isinstance(case, VehicleCase):
        from validation.study.evaluate import sample_scan
        from validation.vehicle_analysis import vehicle_critical_speed, vehicle_sensitivities

        analysis = vehicle_critical_speed(case, model, zeta_min, scan=sample_scan(model))
        crit = analysis.result.critical_speed
        if crit is None:
            return None, analysis.result.status
        table, _ = vehicle_sensitivities(case, model, paths, analysis=analysis)
    else:
        from railcore.sensitivity import case_sensitivities
        from validation.api import critical_speed

        if model == "exudyn":
            from exudyn_models.wheelset.linearization import speed_family
        else:
            from native_model.wheelset.linearization import speed_family
        crit = critical_speed(case, model=model, zeta_min=zeta_min).critical_speed
        if crit is None:
            return None, "stable"
        table = case_sensitivities(case, paths, speed_family, V_cr=crit.speed, frequency_hz=crit.frequency_hz,
                                   zeta_min=zeta_min)
    return {r.path: (r.dV_dp, r.elasticity) for r in table.rows}, None


def _target(p, direction: int) -> tuple[float, str]:
    """The proposed value of a study parameter in ``direction`` (eq. D1)."""
    if p.bounded:
        return (p.upper if direction > 0 else p.lower), "range end"
    return p.mean + 2.0 * direction * p.sd, f"mean {'+' if direction > 0 else '-'} 2 sd"


def design_proposals(study, n_apply: int = N_APPLY, *, progress: Callable[[str], None] | None = None,
                     evaluate: Callable | None = None) -> DesignProposals:
    """The design proposals of ``study`` at its base case (see the module notes).

    Parameters
    ----------
    study : validation.study.spec.Study
    n_apply : int
        How many of the top confirmed proposals to apply together.
    progress : callable, optional
        Receives a line per recomputation.
    evaluate : callable, optional
        ``case -> result row`` (default :func:`validation.study.evaluate.critical_speed_row` with the
        study's model and zeta_min): how a case's critical speed is recomputed.

    Returns
    -------
    DesignProposals

    Raises
    ------
    ValueError
        The base case has no critical speed in the speed range (nothing to raise).
    """
    from railcore.case_file import with_parameters
    from validation.study.evaluate import critical_speed_row
    from validation.study.spec import base_case

    case = base_case(study)
    say = progress or (lambda _line: None)
    if evaluate is None:
        def evaluate(c):
            return critical_speed_row(c, study.model, study.zeta_min)

    base_row = evaluate(case)
    if base_row["status"] != "crossings" or not math.isfinite(base_row["V_cr_m_s"]):
        raise ValueError(f"{study.name}: the base case has no critical speed in the speed range (status "
                         f"{base_row['status']}): no proposal to raise it")
    v0 = float(base_row["V_cr_m_s"])
    skipped: list[tuple[str, str]] = []
    params = []
    for p in study.parameters:
        if p.base == 0.0:
            skipped.append((p.path, "base value 0: no relative step for the eigenvalue derivative"))
        else:
            params.append(p)
    say(f"proposals: eigenvalue sensitivities of {len(params)} parameters at the base case")
    rows, why = _sensitivity_rows(case, study.model, study.zeta_min, [p.path for p in params]) if params else ({}, None)
    if rows is None:
        raise ValueError(f"{study.name}: the base case has no critical speed ({why})")

    def v_cr(changes: dict) -> dict:
        r = evaluate(with_parameters(case, changes))
        return r

    found = []
    for i, p in enumerate(params, 1):
        dV, el = rows[p.path]
        if dV == 0.0 or not math.isfinite(dV):
            skipped.append((p.path, f"dV_cr/dp = {dV:g}: no effect on the critical crossing"))
            continue
        direction = 1 if dV > 0 else -1
        target, how = _target(p, direction)
        if (target - p.base) * direction <= 0.0:
            skipped.append((p.path, f"V_cr rises when it is {'raised' if direction > 0 else 'lowered'}, which the "
                            f"study's range [{p.lower:g}, {p.upper:g}] does not allow from the base {p.base:g}"))
            continue
        h = direction * min(CHECK_REL_STEP * abs(p.base), abs(target - p.base))
        say(f"proposals: check {i} of {len(params)}: {p.path}")
        r_step = v_cr({p.path: p.base + h})
        r_back = v_cr({p.path: p.base - h})
        r_end = v_cr({p.path: target})
        predicted = dV * h
        recomputed = float(r_step["V_cr_m_s"]) - v0
        rel = abs(recomputed - predicted) / abs(predicted) if predicted else math.inf
        opposite = float(r_back["V_cr_m_s"]) - v0
        found.append(dict(path=p.path, component=p.component, base=p.base, dV_dp=dV, elasticity=el,
                          direction=direction, target=float(target), target_how=how,
                          predicted_gain_m_s=dV * (target - p.base), check_step=h, check_predicted_m_s=predicted,
                          check_recomputed_m_s=recomputed, check_rel_error=rel, check_opposite_m_s=opposite,
                          confirmed=bool(math.isfinite(rel) and rel <= CHECK_RTOL and opposite * recomputed < 0),
                          recomputed_gain_m_s=float(r_end["V_cr_m_s"]) - v0,
                          target_mode_class=r_end["mode_class"]))
    # confirmed first, then by |elasticity| (stable: ties keep the study's order)
    found.sort(key=lambda f: (not f["confirmed"], -abs(f["elasticity"])))
    proposals = tuple(Proposal(rank=k, **f) for k, f in enumerate(found, 1))
    applied: dict[str, float] = {}
    for q in proposals:
        if q.confirmed and len(applied) < n_apply:
            applied[q.path] = q.target
    combined: dict = {}
    if applied:
        say(f"proposals: the top {len(applied)} applied together")
        r = v_cr(applied)
        combined = {k: r[k] for k in ("status", "V_cr_m_s", "frequency_hz", "mode_class")}
        combined["gain_m_s"] = float(r["V_cr_m_s"]) - v0
        combined["predicted_gain_m_s"] = sum(q.predicted_gain_m_s for q in proposals if q.path in applied)
        combined["sum_of_alone_gains_m_s"] = sum(q.recomputed_gain_m_s for q in proposals if q.path in applied)
    return DesignProposals(v0, float(base_row["frequency_hz"]), base_row["mode_class"], proposals, tuple(skipped),
                           applied, combined)


def proposals_markdown(d: dict) -> list[str]:
    """The SUMMARY.md section of :meth:`DesignProposals.to_dict`."""
    lines = ["## Design proposals", "",
             f"From the eigenvalue sensitivities at the base case (V_cr = {d['base_V_cr_m_s']:.3f} m/s, "
             f"{d['base_mode_class']}); each checked by recomputing V_cr after a step of "
             f"{d['check_rel_step'] * 100:g} % of the parameter in its favourable direction (confirmed: recomputed "
             f"and predicted change within {d['check_rtol'] * 100:g} %, and the opposite step changing V_cr the "
             "other way). Proposed value: the end of the study's range "
             "in the direction that raises V_cr.", "",
             ]
    if d["proposals"]:
        lines += ["| rank | parameter | change | base | proposed | elasticity | dV_cr/dp | check: predicted / "
                  "recomputed (m/s) | gain at proposed, first order / recomputed (m/s) | class there |",
                  "|---:|---|---|---:|---:|---:|---:|---|---|---|"]
    for q in d["proposals"][:15]:
        check = f"{q['check_predicted_m_s']:+.4g} / {q['check_recomputed_m_s']:+.4g}" + (
            "" if q["confirmed"] else f" **not confirmed** (at p - h: {q['check_opposite_m_s']:+.4g})")
        lines.append(f"| {q['rank']} | {q['path']} | {'raise' if q['direction'] > 0 else 'lower'} | {q['base']:.6g} | "
                     f"{q['target']:.6g} | {q['elasticity']:+.4f} | {q['dV_dp']:+.4g} | {check} | "
                     f"{q['predicted_gain_m_s']:+.3f} / {q['recomputed_gain_m_s']:+.3f} | {q['target_mode_class']} |")
    lines.append("")
    c = d["combined"]
    if c:
        applied = ", ".join(f"{p} = {v:.6g}" for p, v in d["applied"].items())
        after = "no critical speed in the range" if c["V_cr_m_s"] is None else \
            f"{c['V_cr_m_s']:.3f} m/s ({c['V_cr_m_s'] * 3.6:.1f} km/h), {c['mode_class']}"
        gain = "" if c["V_cr_m_s"] is None else (
            f" ({c['gain_m_s']:+.3f} m/s recomputed; first-order sum {c['predicted_gain_m_s']:+.3f} m/s, sum of the "
            f"gains alone {c['sum_of_alone_gains_m_s']:+.3f} m/s)")
        top = "The top proposal applied" if len(d["applied"]) == 1 else f"The top {len(d['applied'])} applied together"
        lines += [f"{top} ({applied}): V_cr before "
                  f"{d['base_V_cr_m_s']:.3f} m/s ({d['base_mode_class']}), after {after}{gain}.", ""]
    else:
        lines += ["No confirmed proposal to apply.", ""]
    if d["skipped"]:
        lines += ["Without a proposal: " + "; ".join(f"{s['path']} ({s['reason']})" for s in d["skipped"][:12]), ""]
    return lines


__all__ = ["CHECK_REL_STEP", "CHECK_RTOL", "DesignProposals", "N_APPLY", "Proposal", "design_proposals",
           "proposals_markdown"]
