"""The report of a study (``railhunt study ... --report DIR``): figures, SUMMARY.md, summary.json.

What it tells (docs/studies.md, "Report"): the status counts and the failures; the tornado of a
one-at-a-time design; Morris mu*/sigma; Sobol first-order and total indices with their confidence
intervals; V_cr against each parameter; the distribution of V_cr under the random designs
(histogram, CDF, the probability of V_cr below the study's design speed with its Clopper-Pearson
interval); which component most lowers V_cr; how the critical mode changes class; the design
proposals from the eigenvalue sensitivities at the base case, checked by recomputation
(:mod:`validation.study.proposals`); the nonlinear V_nl against each parameter (a study with
``compute = "nonlinear"``); the interactive page ``study.html`` (:mod:`validation.study.html_page`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from validation.study.spec import Study

#: Colours of the mode classes in the scatter plots (others grey).
CLASS_COLOURS = {"bogie hunting": "tab:blue", "carbody hunting": "tab:orange", None: "tab:grey"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finite(frame) -> np.ndarray:
    return np.isfinite(frame["V_cr_m_s"].to_numpy(dtype=float))


def base_result(study: Study, frame) -> dict:
    """The base case's result columns: the oat design's sample 0, else computed now."""
    if study.design == "oat" and (frame["sample"] == 0).any():
        row = frame.loc[frame["sample"] == 0].iloc[0]
        return {k: row[k] for k in ("status", "V_cr_m_s", "frequency_hz", "wavelength_m", "mode_class")}
    from validation.study.evaluate import critical_speed_row
    from validation.study.spec import base_case

    r = critical_speed_row(base_case(study), study.model, study.zeta_min)
    return {k: r[k] for k in ("status", "V_cr_m_s", "frequency_hz", "wavelength_m", "mode_class")}


def independent_draws(study: Study, frame):
    """The rows that are independent draws of the parameters' distribution: every row of a Latin
    hypercube; of Saltelli's N (k + 2) rows only the 2N of the matrices A and B (each AB_i row
    repeats k - 1 columns of A: counting them would make an interval of P too narrow)."""
    if study.design != "sobol":
        return frame
    k = len(study.parameters)
    return frame[frame["sample"].mod(k + 2).isin((0, k + 1))]


def probability_below(frame, speed: float, V_min: float) -> dict:
    """P(V_cr < ``speed``) over the samples that did not fail, with its 95 % Clopper-Pearson interval
    (docs/studies.md, eqs. P3, P4).

    A sample unstable at V_min (<= ``speed``) counts as below, a stable one (no crossing up to
    V_max >= ``speed``) as above: both are censored values, not missing ones.
    """
    from scipy.stats import beta

    ok = frame[frame["status"] != "failed"]
    below = int(((ok["status"] == "unstable_at_V_min") & (V_min <= speed)).sum()
                + ((ok["V_cr_m_s"] < speed) & (ok["status"] == "crossings")).sum())
    n = len(ok)
    if n == 0:
        return {"speed_m_s": speed, "n": 0, "below": 0, "p": None, "ci95": None}
    lo = 0.0 if below == 0 else float(beta.ppf(0.025, below, n - below + 1))
    hi = 1.0 if below == n else float(beta.ppf(0.975, below + 1, n - below))
    return {"speed_m_s": speed, "n": n, "below": below, "p": below / n, "ci95": [lo, hi]}


def oat_effects(study: Study, frame, base_v: float) -> list[dict]:
    """One-at-a-time: per parameter V_cr at each level, and its lowest and highest against the base."""
    out = []
    levels = study.levels
    for i, p in enumerate(study.parameters):
        ids = list(range(1 + i * levels, 1 + (i + 1) * levels))
        rows = frame.set_index("sample").reindex(ids)
        v = rows["V_cr_m_s"].to_numpy(dtype=float)
        x = rows[p.path].to_numpy(dtype=float)
        ok = np.isfinite(v)
        out.append({"path": p.path, "component": p.component, "values": x.tolist(), "V_cr_m_s": v.tolist(),
                    "classes": [None if (c is None or (isinstance(c, float) and math.isnan(c))) else c
                                for c in rows["mode_class"].tolist()],
                    "V_low_end": float(v[0]), "V_high_end": float(v[-1]),
                    "lowest": float(np.min(v[ok])) if ok.any() else math.nan,
                    "drop_m_s": float(base_v - np.min(v[ok])) if ok.any() else math.nan})
    return out


def regression_effects(study: Study, frame) -> dict:
    """Random and grid designs: V_cr linear in the parameters, fitted by least squares; each
    parameter's effect at its worse end (range end, or 2 sd of a normal) against its base value
    (docs/studies.md, eq. P5).

    A first-order estimate, its coefficient of determination R^2 given with it.
    """
    ok = frame[_finite(frame)]
    if len(ok) <= len(study.parameters) + 1:
        return {"r2": None, "effects": []}
    x = ok[study.paths].to_numpy(dtype=float)
    y = ok["V_cr_m_s"].to_numpy(dtype=float)
    a = np.column_stack([np.ones(len(y)), x - x.mean(axis=0)])
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    r2 = 1.0 - float(np.sum((y - a @ coef) ** 2) / np.sum((y - y.mean()) ** 2)) if np.ptp(y) > 0 else None
    effects = []
    for p, slope in zip(study.parameters, coef[1:]):
        lo, hi = (p.lower, p.upper) if p.bounded else (p.mean - 2 * p.sd, p.mean + 2 * p.sd)
        ends = (float(slope * (lo - p.base)), float(slope * (hi - p.base)))
        effects.append({"path": p.path, "component": p.component, "slope_m_s_per_unit": float(slope),
                        "effect_low_end_m_s": ends[0], "effect_high_end_m_s": ends[1],
                        "drop_m_s": float(-min(ends))})
    return {"r2": r2, "effects": effects}


def component_ranking(effects: list[dict], how: str) -> list[dict]:
    """Components ranked by how much they lower V_cr: the largest single-parameter drop ("oat"),
    or the sum of their parameters' drops at the worse ends (the linear estimate, "regression")."""
    comps: dict[str, dict] = {}
    for e in effects:
        c = comps.setdefault(e["component"], {"component": e["component"], "drop_m_s": 0.0, "by": None})
        drop = e["drop_m_s"] if math.isfinite(e["drop_m_s"]) else 0.0
        if how == "oat":
            if drop > c["drop_m_s"] or c["by"] is None:
                c["drop_m_s"], c["by"] = max(drop, 0.0), e["path"]
        else:
            c["drop_m_s"] += max(drop, 0.0)
            if c["by"] is None or drop > next(x["drop_m_s"] for x in effects if x["path"] == c["by"]):
                c["by"] = e["path"]
    return sorted(comps.values(), key=lambda c: -c["drop_m_s"])


def mode_classes(frame, base_class) -> dict:
    """Counts of the critical mode's class, and the samples whose class differs from the base's."""
    # "none": not classified (a suspended wheelset) or no critical crossing
    cls = frame["mode_class"].fillna("none")
    counts = {str(k): int(v) for k, v in cls.value_counts().items()}
    changed = frame[(frame["status"] == "crossings") & (cls != (base_class or "none"))]
    out = {"base_class": base_class, "counts": counts, "n_changed": int(len(changed)),
           "changed_samples": [int(s) for s in changed["sample"].head(20)]}
    ok = frame[_finite(frame)]
    out["V_cr_range_by_class"] = {str(k): [float(g["V_cr_m_s"].min()), float(g["V_cr_m_s"].max())]
                                  for k, g in ok.groupby(ok["mode_class"].fillna("none"))}
    return out


# ---------------------------------------------------------------------------------------------- figures
def _paired_bars(labels, first: tuple, second: tuple, xlabel: str, path: Path, title: str) -> Path:
    """Two horizontal bars per label, side by side (not overlaid: both may point the same way);
    ``first``/``second`` are (values, errors or None, colour, legend label)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 0.3 * len(labels) + 1.6))
    y = np.arange(len(labels))
    for offset, (values, err, colour, label) in ((-0.2, first), (0.2, second)):
        ax.barh(y + offset, values, 0.4, xerr=err, color=colour, alpha=0.85, ecolor="0.3", capsize=2, label=label)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(y, labels, fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="best")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_tornado(effects: list[dict], base_v: float, path: Path, title: str) -> Path:
    """V_cr - V_cr,base at each parameter's range ends, the largest change on top."""
    order = sorted(effects, key=lambda e: max(abs(e["V_low_end"] - base_v), abs(e["V_high_end"] - base_v)))
    return _paired_bars([e["path"] for e in order],
                        ([e["V_low_end"] - base_v for e in order], None, "tab:red",
                         "parameter at the lower end of its range"),
                        ([e["V_high_end"] - base_v for e in order], None, "tab:blue",
                         "parameter at the upper end of its range"),
                        f"V_cr - V_cr,base (m/s); V_cr,base = {base_v:.2f} m/s ({base_v * 3.6:.1f} km/h)", path, title)


def plot_proposals(dp: DesignProposals, path, title: str, n: int = 15):
    """Bars: the elasticities of the ranked proposals (left) and their gains at the proposed
    values, first order and recomputed, with the top ones together (right)."""
    plt = _plt()
    props = list(dp.proposals[:n])[::-1]  # the first rank on top
    labels = [f"{q.rank}. {'raise' if q.direction > 0 else 'lower'} {q.path} to {q.target:.4g}"
              + ("" if q.confirmed else " (check failed)") for q in props]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 0.32 * len(props) + 2.2), sharey=True)
    y = np.arange(len(props))
    a1.barh(y, [abs(q.elasticity) for q in props], color=["tab:green" if q.confirmed else "tab:grey" for q in props])
    a1.set_yticks(y, labels, fontsize=8)
    a1.set_xlabel("|elasticity| (p / V_cr) |dV_cr/dp| (-)")
    a1.set_title("V_cr rise per unit relative change (eigenvalue sensitivity)", fontsize=9)
    a2.barh(y - 0.2, [q.predicted_gain_m_s for q in props], 0.4, color="tab:blue",
            label="first order, dV_cr/dp (end - base)")
    a2.barh(y + 0.2, [q.recomputed_gain_m_s for q in props], 0.4, color="tab:orange",
            label="recomputed, parameter alone")
    if dp.combined:
        a2.axvline(dp.combined["gain_m_s"], color="tab:red", ls="--", lw=1.2,
                   label=f"top {len(dp.applied)} together, recomputed: {dp.combined['gain_m_s']:+.2f} m/s")
    a2.axvline(0.0, color="k", lw=0.8)
    a2.set_xlabel("V_cr gain at the proposed value (m/s)")
    a2.set_title(f"gain at the end of its range (base V_cr {dp.base_V_cr_m_s:.2f} m/s)", fontsize=9)
    a2.legend(fontsize=7, loc="best")
    for ax in (a1, a2):
        ax.grid(axis="x", alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_morris(m: dict, path: Path, title: str, n_labels: int = 10) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 5.5))
    mu, sg = np.array(m["mu_star"]), np.array(m["sigma"])
    ax.errorbar(mu, sg, xerr=m["mu_star_conf"], fmt="o", ms=4, color="tab:blue", ecolor="0.7", lw=0.8)
    for i in np.argsort(-mu)[:n_labels]:
        ax.annotate(m["names"][i], (mu[i], sg[i]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("mu* (m/s): mean |elementary effect| over the range (bars: 95 % CI)")
    ax.set_ylabel("sigma (m/s): spread of the elementary effects")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_sobol(s: dict, path: Path, title: str) -> Path:
    """First-order and total indices with their 95 % intervals, the largest total on top."""
    order = np.argsort(s["ST"])
    pick = lambda key: np.array(s[key])[order]  # noqa: E731
    return _paired_bars([s["names"][i] for i in order], (pick("S1"), pick("S1_conf"), "tab:blue", "first order S1"),
                        (pick("ST"), pick("ST_conf"), "tab:orange", "total ST"),
                        "Sobol index of V_cr (bars: 95 % confidence interval, SALib bootstrap)", path, title)


def plot_against_parameters(study: Study, frame, path: Path, title: str, base_v: float,
                            column: str = "V_cr_m_s", label: str = "V_cr (m/s)") -> Path:
    """One panel per parameter: ``column`` (V_cr, or the nonlinear V_nl) of every sample against it."""
    plt = _plt()
    k = len(study.parameters)
    cols = min(k, 6)
    rows = math.ceil(k / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.2 * rows + 0.8), squeeze=False, sharey=True)
    ok = frame[np.isfinite(frame[column].to_numpy(dtype=float))]
    classes = ok["mode_class"].where(ok["mode_class"].notna(), None)
    for i, p in enumerate(study.parameters):
        ax = axes[i // cols][i % cols]
        if study.design == "oat":
            sel = ok[((ok["sample"] >= 1 + i * study.levels) & (ok["sample"] < 1 + (i + 1) * study.levels))
                     | (ok["sample"] == 0)].sort_values(p.path)  # its levels and the base sample
            ax.plot(sel[p.path], sel[column], "-o", ms=3, color="tab:blue")
        else:
            for c in classes.unique():
                m = (classes == c).to_numpy()
                ax.plot(ok[p.path].to_numpy()[m], ok[column].to_numpy()[m], ".", ms=2.5 if len(ok) > 200 else 5,
                        alpha=0.6,
                        color=CLASS_COLOURS.get(c, "tab:grey"), label=str(c) if i == 0 else None)
        if math.isfinite(base_v):
            ax.axhline(base_v, color="k", lw=0.6, ls=":")
        ax.axvline(p.base, color="k", lw=0.6, ls=":")
        ax.set_title(p.path, fontsize=7)
        ax.tick_params(labelsize=6)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useOffset=False)
        ax.xaxis.get_offset_text().set_fontsize(6)
        if i % cols == 0:
            ax.set_ylabel(label, fontsize=7)
    for j in range(k, rows * cols):
        axes[j // cols][j % cols].set_visible(False)
    what = label.split()[0]  # "V_cr", "V_nl"
    fig.suptitle(title + f" (dotted: base value{' and base ' + what if math.isfinite(base_v) else ''})", fontsize=9)
    if study.design != "oat":
        # below the panels: above them it would cover the title of a narrow figure
        fig.legend(loc="lower center", ncol=4, fontsize=7, markerscale=4 if len(ok) > 200 else 2)
        fig.tight_layout(rect=(0, 0.06, 1, 1))
    else:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_distribution(frame, prob: dict | None, path: Path, title: str, base_v: float, V_min: float,
                      V_max: float) -> Path:
    plt = _plt()
    ok = frame[_finite(frame)]
    v = np.sort(ok["V_cr_m_s"].to_numpy(dtype=float))
    n_ok = int((frame["status"] != "failed").sum())
    n_low = int((frame["status"] == "unstable_at_V_min").sum())
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    a1.hist(v, bins=min(40, max(8, int(np.sqrt(len(v))))), color="tab:blue", alpha=0.8)
    a1.set_xlabel("V_cr (m/s)")
    a1.set_ylabel("samples")
    # the CDF over every sample that did not fail: those unstable at V_min start it, stable ones never reach 1
    cdf = (n_low + np.arange(1, len(v) + 1)) / max(n_ok, 1)
    a2.step(np.concatenate([[v[0]], v]) if len(v) else [], np.concatenate([[n_low / max(n_ok, 1)], cdf])
            if len(v) else [], where="post", color="tab:blue")
    a2.set_xlabel("V_cr (m/s)")
    a2.set_ylabel("P(V_cr <= v)")
    a2.set_ylim(0, 1.02)
    for ax in (a1, a2):
        ax.axvline(base_v, color="k", lw=0.8, ls=":", label=f"base {base_v:.2f} m/s")
        if prob is not None:
            ax.axvline(prob["speed_m_s"], color="tab:red", lw=1.0, ls="--",
                       label=f"design speed {prob['speed_m_s']:.1f} m/s")
        ax.grid(alpha=0.3)
    if prob is not None and prob["p"] is not None:
        a2.set_title(f"P(V_cr < {prob['speed_m_s']:g} m/s) = {prob['p']:.3f} "
                     f"(95 % CI {prob['ci95'][0]:.3f}..{prob['ci95'][1]:.3f}; {prob['below']} of {prob['n']})",
                     fontsize=9)
    a1.set_title(f"{len(v)} samples with a crossing in [{V_min:g}, {V_max:g}] m/s", fontsize=9)
    a1.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------------- report
def _clean(x):
    """JSON-ready: NaN as None, NumPy scalars as Python ones."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def nonlinear_summary(frame) -> dict:
    """Counts of ``nl_status``, the range of V_nl and of V_nl / V_cr, and the per-sample cost (s)."""
    nl = frame[frame["nl_status"].notna()]
    v = nl["V_nl_m_s"].to_numpy(dtype=float)
    ok = np.isfinite(v)
    ratio = v[ok] / nl["V_cr_m_s"].to_numpy(dtype=float)[ok]
    out = {"statuses": {str(k): int(n) for k, n in nl["nl_status"].value_counts().items()},
           "n_with_V_nl": int(ok.sum())}
    if ok.any():
        out.update(V_nl_m_s={"min": float(v[ok].min()), "median": float(np.median(v[ok])), "max": float(v[ok].max())},
                   V_nl_over_V_cr={"min": float(ratio.min()), "median": float(np.median(ratio)),
                                   "max": float(ratio.max())})
    t = nl["nl_elapsed_s"].to_numpy(dtype=float)
    t = t[np.isfinite(t) & (nl["nl_status"] != "skipped").to_numpy()]
    if t.size:
        out["elapsed_s"] = {"median": float(np.median(t)), "max": float(t.max()), "total": float(t.sum())}
    out["failures"] = [{"sample": int(r["sample"]), "nl_status": r["nl_status"], "nl_error": r["nl_error"]}
                       for r in nl[nl["nl_status"].isin(("failed", "error"))].head(20).to_dict("records")]
    return out


def write_report(study: Study, frame, out: Path, folder: Path | None = None, *, proposals: bool = True,
                 n_apply: int | None = None, page: bool = True, progress=None) -> dict:
    """Write the figures, ``summary.json``, ``SUMMARY.md`` and the interactive ``study.html`` of
    ``frame`` (the study's rows) to ``out``.

    Parameters
    ----------
    proposals : bool
        Also the design proposals (:func:`validation.study.proposals.design_proposals`: about
        four critical speeds per parameter at the base case).
    n_apply : int, optional
        How many proposals to apply together (default :data:`validation.study.proposals.N_APPLY`).
    page : bool
        Also the interactive page ``study.html``.
    progress : callable, optional
        Receives a line per step of the proposals.

    Returns
    -------
    dict
        The summary (as in summary.json); ``figures`` lists the PNG files written, ``page`` the
        HTML file.
    """
    from validation.study.designs import morris_indices, sample_count, sobol_indices
    from validation.study.spec import base_case

    out.mkdir(parents=True, exist_ok=True)
    case = base_case(study)
    V_min, V_max = case.speed.V_min, case.speed.V_max
    n = sample_count(study)
    base = base_result(study, frame)
    base_v = float(base["V_cr_m_s"])
    statuses = {str(k): int(v) for k, v in frame["status"].value_counts().items()}
    failed = frame[frame["status"] == "failed"]
    summary: dict = {
        "study": study.name, "source": study.source, "digest": study.digest, "case": study.case,
        "design": study.design, "n_samples": n, "n_rows": int(len(frame)), "complete": len(frame) == n,
        "folder": None if folder is None else str(folder), "speed_range_m_s": [V_min, V_max],
        "statuses": statuses,
        "failures": [{"sample": int(r.sample), "error": r.error} for r in failed.head(20).itertuples()],
        "base": base, "figures": [], "notes": []}
    finite = frame[_finite(frame)]
    if len(finite):
        lowest = finite.loc[finite["V_cr_m_s"].idxmin()]
        summary["lowest"] = {"sample": int(lowest["sample"]), "V_cr_m_s": float(lowest["V_cr_m_s"]),
                             "mode_class": lowest["mode_class"],
                             "parameters": {p: float(lowest[p]) for p in study.paths}}
        v = finite["V_cr_m_s"].to_numpy(dtype=float)
        summary["V_cr_m_s"] = {"min": float(v.min()), "median": float(np.median(v)), "max": float(v.max()),
                               "mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else None}
    name = study.name
    figs = summary["figures"]
    if study.design == "oat":
        effects = oat_effects(study, frame, base_v)
        summary["oat"] = effects
        summary["components"] = component_ranking(effects, "oat")
        if all(math.isfinite(e["V_low_end"]) and math.isfinite(e["V_high_end"]) for e in effects):
            figs.append(plot_tornado(effects, base_v, out / f"{name}_tornado.png",
                                     f"{name}: V_cr with one parameter at an end of its range"))
        else:
            summary["notes"].append("tornado not drawn: some range ends have no V_cr (see statuses)")
    else:
        reg = regression_effects(study, frame)
        summary["regression"] = reg
        summary["components"] = component_ranking(reg["effects"], "regression") if reg["effects"] else []
    complete_y = len(frame) == n and len(finite) == n
    if study.design in ("morris", "sobol"):
        if complete_y:
            y = frame.sort_values("sample")["V_cr_m_s"].to_numpy(dtype=float)
            if study.design == "morris":
                x = frame.sort_values("sample")[study.paths].to_numpy(dtype=float)
                m = morris_indices(study, x, y)
                summary["morris"] = m
                figs.append(plot_morris(m, out / f"{name}_morris.png", f"{name}: Morris screening of V_cr"))
            else:
                s = sobol_indices(study, y)
                summary["sobol"] = s
                figs.append(plot_sobol(s, out / f"{name}_sobol.png", f"{name}: Sobol indices of V_cr"))
        else:
            summary["notes"].append(f"{study.design} indices need V_cr of all {n} samples: {len(finite)} have one "
                                    f"({len(frame)} rows; statuses {statuses}); not computed")
    if len(finite):
        figs.append(plot_against_parameters(study, frame, out / f"{name}_vcr_vs_parameters.png",
                                            f"{name}: V_cr against each parameter", base_v))
    if study.design in ("lhs", "sobol") and len(finite):
        draws = independent_draws(study, frame)
        prob = None if study.design_speed is None else probability_below(draws, study.design_speed, V_min)
        summary["probability_below_design_speed"] = prob
        summary["distribution_samples"] = int(len(draws))
        figs.append(plot_distribution(draws, prob, out / f"{name}_vcr_distribution.png",
                                      f"{name}: V_cr under random uneven wear", base_v, V_min, V_max))
    summary["mode_classes"] = mode_classes(frame, base["mode_class"])
    if "nl_status" in frame.columns and frame["nl_status"].notna().any():
        summary["nonlinear"] = nonlinear_summary(frame)
        base_nl = frame.loc[frame["sample"] == 0, "V_nl_m_s"] if study.design == "oat" else frame["V_nl_m_s"].iloc[:0]
        if np.isfinite(frame["V_nl_m_s"].to_numpy(dtype=float)).any():
            figs.append(plot_against_parameters(
                study, frame, out / f"{name}_vnl_vs_parameters.png", f"{name}: nonlinear V_nl against each parameter",
                float(base_nl.iloc[0]) if len(base_nl) else math.nan, column="V_nl_m_s", label="V_nl (m/s)"))
    if proposals and math.isfinite(base_v):
        from validation.study.proposals import N_APPLY, design_proposals

        try:
            dp = design_proposals(study, N_APPLY if n_apply is None else n_apply, progress=progress)
        except (ValueError, ArithmeticError) as exc:  # e.g. a crossing that does not move with a parameter
            summary["notes"].append(f"design proposals not computed: {type(exc).__name__}: {exc}")
        else:
            summary["proposals"] = dp.to_dict()
            if dp.proposals:
                figs.append(plot_proposals(dp, out / f"{name}_proposals.png",
                                           f"{name}: design proposals against hunting"))
    elif proposals:
        summary["notes"].append("design proposals not computed: the base case has no critical speed in the range")
    if page:
        from validation.study.html_page import write_page

        summary["page"] = write_page(study, frame, base, out / "study.html").name
    summary["figures"] = [p.name for p in figs]
    summary = _clean(summary)
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    (out / "SUMMARY.md").write_text(summary_markdown(summary))
    return summary


def _index_table(indices: dict, title: str, rank: str, columns: tuple) -> list[str]:
    """A Markdown section of the ten parameters with the largest ``indices[rank]``."""
    order = sorted(range(len(indices["names"])), key=lambda i: -indices[rank][i])[:10]
    lines = [f"## {title}", "", "| parameter | " + " | ".join(c for c, _ in columns) + " |",
             "|---|" + "---:|" * len(columns)]
    lines += ["| " + " | ".join([indices["names"][i]] + [f"{indices[k][i]:.4f}" for _, k in columns]) + " |"
              for i in order]
    return lines + [""]


def summary_markdown(s: dict) -> str:
    """SUMMARY.md of a summary dict."""
    kmh = 3.6
    b = s["base"]
    lines = [f"# Study {s['study']}", "",
             f"Base case `{s['case']}`, design `{s['design']}`: {s['n_rows']} of {s['n_samples']} samples "
             f"({', '.join(f'{k} {v}' for k, v in sorted(s['statuses'].items()))}). Speed range "
             f"{s['speed_range_m_s'][0]:g}..{s['speed_range_m_s'][1]:g} m/s. Study digest `{s['digest'][:12]}`.", ""]
    if b.get("V_cr_m_s") is not None:
        lines.append(f"Base case: V_cr = {b['V_cr_m_s']:.3f} m/s ({b['V_cr_m_s'] * kmh:.1f} km/h), "
                     f"{b['frequency_hz']:.3f} Hz, {b['wavelength_m']:.2f} m, mode class {b['mode_class']}.")
    else:
        lines.append(f"Base case: status {b['status']} (no critical speed in the range).")
    if "V_cr_m_s" in s:
        v = s["V_cr_m_s"]
        lines.append(f"V_cr over the samples with a crossing: min {v['min']:.3f}, median {v['median']:.3f}, "
                     f"max {v['max']:.3f} m/s.")
    if "lowest" in s:
        lo = s["lowest"]
        lines.append(f"Lowest: sample {lo['sample']}, V_cr = {lo['V_cr_m_s']:.3f} m/s ({lo['mode_class']}).")
    p = s.get("probability_below_design_speed")
    if p and p.get("p") is not None:
        lines.append(f"P(V_cr < {p['speed_m_s']:g} m/s) = {p['p']:.4f} ({p['below']} of {p['n']} samples; 95 % "
                     f"Clopper-Pearson interval {p['ci95'][0]:.4f}..{p['ci95'][1]:.4f}).")
    lines.append("")
    comps = [c for c in s.get("components", []) if c["drop_m_s"] > 0][:8]
    if comps:
        how = ("largest drop from one of its parameters at a range end" if s["design"] == "oat" else
               "sum of its parameters' drops at their worse range ends, linear fit"
               + (f" (R^2 = {s['regression']['r2']:.3f})" if s.get("regression", {}).get("r2") is not None else ""))
        lines += ["## Components that lower V_cr most", "", f"Ranked by the {how}.", "",
                  "| component | V_cr drop (m/s) | by |", "|---|---:|---|"]
        lines += [f"| {c['component']} | {c['drop_m_s']:.3f} | {c['by']} |" for c in comps]
        lines.append("")
    for key, title, rank, columns in (("sobol", "Sobol indices (largest total first)", "ST",
                                       (("S1", "S1"), ("+-", "S1_conf"), ("ST", "ST"), ("+-", "ST_conf"))),
                                      ("morris", "Morris screening (largest mu* first)", "mu_star",
                                       (("mu* (m/s)", "mu_star"), ("+-", "mu_star_conf"), ("sigma (m/s)", "sigma")))):
        if key in s:
            lines += _index_table(s[key], title, rank, columns)
    mc = s["mode_classes"]
    lines += ["## Mode class of the critical crossing", "",
              f"Base: {mc['base_class']}. Counts: " + ", ".join(f"{k} {v}" for k, v in mc["counts"].items())
              + f". Samples whose class differs from the base's: {mc['n_changed']}.", ""]
    for k, r in mc["V_cr_range_by_class"].items():
        lines.append(f"- {k}: V_cr {r[0]:.3f}..{r[1]:.3f} m/s")
    lines.append("")
    if "nonlinear" in s:
        nl = s["nonlinear"]
        lines += ["## Nonlinear critical speed", "",
                  "Statuses: " + ", ".join(f"{k} {v}" for k, v in sorted(nl["statuses"].items())) + "."]
        if "V_nl_m_s" in nl:
            v, r = nl["V_nl_m_s"], nl["V_nl_over_V_cr"]
            lines.append(f"V_nl over {nl['n_with_V_nl']} samples: min {v['min']:.3f}, median {v['median']:.3f}, max "
                         f"{v['max']:.3f} m/s; V_nl / V_cr from {r['min']:.3f} to {r['max']:.3f} (median "
                         f"{r['median']:.3f}).")
        if "elapsed_s" in nl:
            lines.append(f"Cost of the nonlinear search: median {nl['elapsed_s']['median']:.2f} s a sample.")
        lines += [f"- sample {f['sample']}: {f['nl_status']}: {f['nl_error']}" for f in nl["failures"]] + [""]
    if "proposals" in s:
        from validation.study.proposals import proposals_markdown

        lines += proposals_markdown(s["proposals"])
    if s["failures"]:
        lines += ["## Failed samples", ""] + [f"- sample {f['sample']}: {f['error']}" for f in s["failures"]] + [""]
    if s["notes"]:
        lines += ["## Notes", ""] + [f"- {n}" for n in s["notes"]] + [""]
    if s.get("page"):
        lines += ["## Interactive page", "", f"[{s['page']}]({s['page']}): V_cr against a chosen parameter, filtered "
                  "by mode class and status, each point's sample on hover (one file, no server).", ""]
    lines += ["## Figures", ""] + [f"![{f}]({f})" for f in s["figures"]] + [""]
    return "\n".join(lines)


__all__ = ["base_result", "component_ranking", "independent_draws", "mode_classes", "nonlinear_summary", "oat_effects",
           "plot_proposals", "probability_below", "regression_effects", "summary_markdown", "write_report"]
