"""Figures of ``railhunt ride`` (matplotlib, Agg, PNG), in the conventions of
:mod:`validation.plots` (speeds in km/h with m/s on a secondary axis, plain ticks, reference
lines named in the legend).

- :func:`plot_floor_psd`: the floor accelerations' Welch PSDs at one speed, lateral and vertical,
  with the weightings Wd and Wb (|W|^2 on a right axis: the PSD the weighted r.m.s. integrates);
- :func:`plot_comfort`: N_MV and Sperling Wz against speed over their scales' bands;
- :func:`plot_sliding`: the EN 14363 sliding r.m.s. along the track against its limit, per
  wheelset (normal method) and per frame point (simplified);
- :func:`plot_criteria`: every criterion's value / limit against speed, with the linear and
  nonlinear critical speeds: at which speed each criterion fails.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import NullLocator  # noqa: E402
from matplotlib.transforms import blended_transform_factory  # noqa: E402

from railcore.parameters import KMH_PER_M_S  # noqa: E402
from railcore.ride.comfort import COMFORT_SCALE  # noqa: E402
from railcore.ride.weighting import gain  # noqa: E402
from validation.plots import _save, _speed_label, _title, add_speed_axis, plain_ticks  # noqa: E402

#: Sperling's scale (Wz, words) as read in a Springer table (docs/ride_quality.md).
SPERLING_SCALE = ((1.0, "just noticeable"), (2.0, "clearly noticeable"), (2.5, "more pronounced, not unpleasant"),
                  (3.0, "strong, irregular, tolerable"), (3.25, "very irregular"), (3.5, "extremely irregular"),
                  (4.0, "extremely unpleasant"))
_BAND_COLOURS = ("#d8f0d8", "#eaf6d0", "#fbf3c8", "#fbe0c0", "#f6c8c8")
_FOOT = "limits and scales unverified: docs/ride_quality.md"
#: One colour per speed; red is kept for the limits.
_SPEED_COLOURS = ("C0", "C1", "C2", "C4", "C5", "C6", "C7", "C8", "C9")


def _foot(fig, text: str = _FOOT) -> None:
    # a strip kept free below the constrained layout, so that the note never meets an axis label
    fig.get_layout_engine().set(rect=(0.0, 0.035, 1.0, 0.965))
    fig.text(0.01, 0.008, text, fontsize=7, color="0.35", ha="left", va="bottom")


def _worst_point(a):
    return max(a.comfort, key=lambda p: p.N_MV)


def plot_floor_psd(results, path, title: str = ""):
    """Floor-acceleration PSDs against frequency, lateral and vertical panels, one line per speed
    (``results``: :class:`validation.ride_runs.SpeedResult` with assessments) at the floor point
    of that speed's largest N_MV, and the weightings |Wd|^2, |Wb|^2 on the right axes."""
    ok = [r for r in results if r.assessment is not None and r.assessment.comfort]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), layout="constrained")
    for ax, axis in ((axes[0], "y"), (axes[1], "z")):
        for k, r in enumerate(ok):
            c, p = r.assessment.curves, _worst_point(r.assessment)
            pos = c.psd_f > 0
            ax.loglog(c.psd_f[pos], c.psd[f"{p.point}.a{axis}"][pos], color=_SPEED_COLOURS[k % 9], lw=1.1,
                      label=f"{r.speed * KMH_PER_M_S:.0f} km/h, floor {p.point}")
        tops = [float(np.max(r.assessment.curves.psd[f"{_worst_point(r.assessment).point}.a{axis}"])) for r in ok]
        if tops and max(tops) > 0.0:
            ax.set_ylim(max(tops) * 1e-7, max(tops) * 3.0)  # seven decades: the weighted band and its tails
        ax.set_xlabel("f (Hz)")
        ax.set_ylabel(f"PSD of a_{axis} ((m/s$^2$)$^2$/Hz)")
        ax.grid(alpha=0.3)  # major lines only: minor ones on log axes cost seconds to lay out
        ax.set_xlim(0.3, 40.0)
        w_name = (ok[0].assessment.settings.vertical_weighting if ok else "Wb") if axis == "z" else "Wd"
        ax2 = ax.twinx()
        ff = np.geomspace(0.3, 40.0, 300)
        ax2.loglog(ff, gain(w_name, ff) ** 2, "k--", lw=1.2, label=f"|{w_name}|$^2$ (right axis)")
        ax2.set_ylabel(f"|{w_name}(f)|$^2$ (weighting, ISO 8041)")
        ax2.set_ylim(1e-4, 3.0)
        for a in (ax, ax2):  # minor ticks on many decades: seconds of layout for nothing read
            a.yaxis.set_minor_locator(NullLocator())
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="lower left")
        _title(ax, f"{'lateral' if axis == 'y' else 'vertical'} floor acceleration (Welch, 0.1 Hz)", 50)
    fig.suptitle(title or "floor accelerations", fontsize=11)
    return _save(fig, path)


def _bands(ax, scale, top, colours=_BAND_COLOURS, label_x=None):
    lo = 0.0
    for k, (hi, word) in enumerate(scale):
        h = min(hi, top)
        if h > lo:
            ax.axhspan(lo, h, color=colours[min(k, len(colours) - 1)], zorder=0)
            if label_x is not None:
                ax.text(label_x, 0.5 * (lo + h), word, fontsize=7, color="0.3", va="center", ha="left")
        lo = hi
        if lo >= top:
            break


def _speeds_kmh(results):
    return np.array([r.speed * KMH_PER_M_S for r in results])


def _crit_lines(ax, crit, first: bool):
    if not crit:
        return
    for key, style, name in (("linear_m_s", "--", "linear V_cr"), ("nonlinear_m_s", ":", "nonlinear V_nl")):
        V = crit.get(key)
        if V is not None:
            ax.axvline(V * KMH_PER_M_S, ls=style, color="k", lw=1.1,
                       label=f"{name} {_speed_label(V)} (native)" if first else None)


def plot_comfort(results, path, crit=None, title: str = ""):
    """N_MV (worst floor point, and each point) and the largest block Wz against speed, over the
    comfort scale's and Sperling's bands."""
    ok = [r for r in results if r.assessment is not None and r.assessment.comfort]
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.6), layout="constrained")
    V = _speeds_kmh(ok)
    names = [p.point for p in ok[0].assessment.comfort] if ok else []
    nmv_top = max([2.2] + [1.15 * r.assessment.N_MV for r in ok])
    wz_top = max([3.0] + [1.1 * r.assessment.wz_max for r in ok])
    x_lo = (V.min() if V.size else 0.0)
    for ax, top, scale in ((axes[0], nmv_top, COMFORT_SCALE), (axes[1], wz_top, SPERLING_SCALE)):
        _bands(ax, scale, top, label_x=None)
        ax.set_ylim(0.0, top)
    for k, name in enumerate(names):
        axes[0].plot(V, [next(p.N_MV for p in r.assessment.comfort if p.point == name) for r in ok], "o-",
                     color=f"C{k}", label=f"N_MV at {name}")
        axes[1].plot(V, [next(p.wz_lateral[1] for p in r.assessment.comfort if p.point == name) for r in ok], "o-",
                     color=f"C{k}", label=f"Wz lateral at {name}")
        axes[1].plot(V, [next(p.wz_vertical[1] for p in r.assessment.comfort if p.point == name) for r in ok], "s--",
                     color=f"C{k}", mfc="none", label=f"Wz vertical at {name}")
    if ok:
        s = ok[0].assessment.settings
        axes[0].axhline(s.nmv_limit, color="tab:red", lw=1, label=f"verdict limit N_MV = {s.nmv_limit:g}")
        axes[1].axhline(s.wz_limit, color="tab:red", lw=1, label=f"verdict limit Wz = {s.wz_limit:g}")
    # the scale's words at the right edge, inside the frame
    for ax, scale, top in ((axes[0], COMFORT_SCALE, nmv_top), (axes[1], SPERLING_SCALE, wz_top)):
        lo = 0.0
        for hi, word in scale:
            h = min(hi, top)
            if h > lo and (h - lo) > 0.04 * top:
                ax.text(0.99, 0.5 * (lo + h) / top, word, transform=ax.transAxes, fontsize=7, color="0.3",
                        ha="right", va="center")
            lo = hi
            if lo >= top:
                break
    failed = [r for r in results if r.failure is not None]
    for ax in axes:  # a failed run has no comfort figure: marked at the top of the frame
        if failed:
            top = blended_transform_factory(ax.transData, ax.transAxes)
            ax.plot([r.speed * KMH_PER_M_S for r in failed], [0.96] * len(failed), "X", color="0.3", ms=8,
                    transform=top, clip_on=False, ls="none",
                    label="failed run (" + ", ".join(sorted({r.failure.kind.replace("_", " ") for r in failed})) + ")")
    for k, ax in enumerate(axes):
        _crit_lines(ax, crit, True)
        ax.set_xlabel("V (km/h)")
        ax.grid(alpha=0.3)
        plain_ticks(ax)
        add_speed_axis(ax)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
        if V.size:
            right = max(V.max(), *(crit.get(key) * KMH_PER_M_S for key in ("linear_m_s", "nonlinear_m_s")
                                   if crit and crit.get(key) is not None)) if crit else V.max()
            ax.set_xlim(0.9 * x_lo, 1.05 * right)
    axes[0].set_ylabel("N_MV (EN 12299, worst 95th percentile)")
    axes[1].set_ylabel("Sperling Wz (largest 5 s block)")
    _title(axes[0], "EN 12299 mean comfort over its scale", 50)
    _title(axes[1], "Sperling ride index over its scale", 50)
    if title:
        fig.suptitle(title, fontsize=11)
    _foot(fig)
    return _save(fig, path)


def plot_sliding(results, path, title: str = ""):
    """The EN 14363 sliding r.m.s. along the track against its limit, one line per speed: the
    wheelset with the largest (Sum Y) r.m.s. (left) and the frame point with the largest
    acceleration r.m.s. (right)."""
    ok = [r for r in results if r.assessment is not None]
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.6), layout="constrained")
    for ax, method, unit, scale, what in ((axes[0], "normal", "kN", 1e-3, "(Sum Y) r.m.s."),
                                          (axes[1], "simplified", "m/s$^2$", 1.0, "frame y'' r.m.s.")):
        top, limits = 1e-9, set()
        for k, r in enumerate(ok):
            crits = r.assessment.normal if method == "normal" else r.assessment.simplified
            if not crits:
                continue
            c = max(crits, key=lambda c: c.ratio)
            s, rms = r.assessment.curves.sliding[c.signal]
            ax.plot(s, rms * scale, color=_SPEED_COLOURS[k % 9], lw=1.1,
                    label=f"{r.speed * KMH_PER_M_S:.0f} km/h: {c.signal}, f0 {c.f0:.2f} Hz, max {c.ratio:.2f} x limit")
            limits.add(round(c.limit * scale, 6))
            top = max(top, c.limit * scale, float(np.max(rms)) * scale)
        for lim in sorted(limits):
            ax.axhline(lim, color="tab:red", lw=1.3, label=f"limit {lim:.3g} {unit}")
        ax.set_ylim(0.0, 1.1 * top)
        ax.set_xlabel("distance run V t at the 100 m window's end (m)")
        ax.set_ylabel(f"{what} ({unit}), band f0 $\\pm$ 2 Hz")
        ax.grid(alpha=0.3)
        plain_ticks(ax)
        if limits:
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14))
        else:
            ax.text(0.5, 0.5, "not assessed (no such series in the responses)", transform=ax.transAxes,
                    ha="center")
    _title(axes[0], "EN 14363 normal method: guiding-force sum (worst wheelset)", 50)
    _title(axes[1], "EN 14363 simplified method: bogie-frame lateral acceleration (worst point)", 50)
    fig.suptitle(title or "running stability along the track", fontsize=11)
    _foot(fig)
    return _save(fig, path)


def plot_criteria(results, path, crit=None, title: str = ""):
    """Each criterion's value over its limit against speed (1: the limit), with V_cr and V_nl."""
    from validation.ride import CRITERIA, criterion_ratio

    ok = [r for r in results if r.assessment is not None]
    fig, ax = plt.subplots(figsize=(10.5, 4.8), layout="constrained")
    V = _speeds_kmh(ok)
    markers = ("o", "s", "^", "D")
    for (key, label), m in zip(CRITERIA, markers):
        q = [criterion_ratio(r.assessment, key) for r in ok]
        if any(x is not None for x in q):
            ax.plot(V, [np.nan if x is None else x for x in q], marker=m, label=label)
    failed = [r for r in results if r.failure is not None]
    if failed:
        ax.plot([r.speed * KMH_PER_M_S for r in failed], [1.0] * len(failed), "X", color="0.3", ms=9, ls="none",
                label="failed run, drawn at the limit (" + ", ".join(sorted({r.failure.kind.replace("_", " ")
                                                                              for r in failed})) + ")")
    ax.axhline(1.0, color="tab:red", lw=1.2, label="limit (value / limit = 1)")
    _crit_lines(ax, crit, True)
    ax.set_xlabel("V (km/h)")
    ax.set_ylabel("criterion value / its limit")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    plain_ticks(ax)
    add_speed_axis(ax)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    _title(ax, title or "ride and stability criteria against speed, with the critical speeds")
    _foot(fig)
    return _save(fig, path)


def plot_ride(case: str, model: str, results, crit, out: Path) -> list[Path]:
    """Every figure of a sweep into ``out``; returns the paths."""
    out = Path(out)
    ok = [r for r in results if r.assessment is not None]
    base = f"{case}_ride_{model}"
    jobs = []
    if any(r.assessment.comfort for r in ok):
        jobs += [(plot_floor_psd, "psd", f"{case} ({model}): floor accelerations"),
                 (plot_comfort, "comfort", f"{case} ({model}): comfort against speed")]
    if any(r.assessment.normal or r.assessment.simplified for r in ok):
        jobs.append((plot_sliding, "sliding", f"{case} ({model}): EN 14363 sliding r.m.s. along the track"))
    if ok:
        jobs.append((plot_criteria, "criteria", f"{case} ({model}): criteria against speed, V_cr and V_nl marked"))
    paths = []
    for fn, tag, title in jobs:
        p = out / f"{base}_{tag}.png"
        if fn in (plot_comfort, plot_criteria):
            fn(results, p, crit, title)
        else:
            fn(results, p, title)
        paths.append(p)
    return paths


__all__ = ["SPERLING_SCALE", "plot_comfort", "plot_criteria", "plot_floor_psd", "plot_ride", "plot_sliding"]
