"""Figures of the stability results (matplotlib, Agg backend, PNG files).

Conventions shared by every figure, so that they read alike in a report:

* speed axes in km/h, with m/s on a secondary axis (SI inside, km/h for the reader);
* no offset or scientific multiplier on any axis (:func:`plain_ticks`): a reader must not have
  to add "+2.438e2" to every tick;
* every label inside the frame: reference lines (critical speeds) are named in the legend, the
  legend sits outside the axes when there are many entries;
* eigenvalue plots zoom on the least damped modes (the heavily creep-damped ones reach
  -1e4 1/s at low speed and would flatten the hunting branch onto zero) and say how many modes
  lie off-scale; ``all_modes=True`` shows them all;
* each eigenvalue branch keeps one colour over the speed range (the modes are tracked by
  :mod:`railcore.mode_tracking`) and is named by its motion.

Each ``plot_*`` function writes its PNG and returns the (closed) Figure for inspection.
"""

from __future__ import annotations

import itertools
import math
import textwrap
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402
from matplotlib.ticker import ScalarFormatter  # noqa: E402
from matplotlib.transforms import blended_transform_factory  # noqa: E402

from railcore.mode_tracking import name_modes  # noqa: E402
from railcore.parameters import KMH_PER_M_S  # noqa: E402

__all__ = ["ModeBranch", "mode_branches", "plain_ticks", "add_speed_axis", "plot_real_parts",
           "plot_root_locus", "plot_eigen_comparison", "plot_time_histories", "plot_stiffness_convergence",
           "plot_bifurcation", "plot_nonlinear_comparison", "plot_contact_summary"]

DPI = 130
#: The frame of the eigenvalue plots holds the branches whose largest real part lies within
#: ZOOM times the hunting branch's largest |Re lambda| below zero.
ZOOM = 3.0
_LAMBDA = r"$\lambda$"
_HUNTING_COLOUR = "C3"
_OTHER_COLOURS = ("C0", "C2", "C1", "C4", "C5", "C6", "C7", "C8", "C9")
#: Amplitude frame top over the largest amplitude: the failed-run row (at 0.96 of the frame)
#: stays clear of the data.
_HEADROOM = 1.25
_FAILURE_STYLE = {  # verdict.failure_kind -> (marker, colour, legend text)
    "flange_climb": ("^", "tab:red", "flange climb (failed run, in the top band)"),
    "numerical": ("X", "0.35", "numerical failure (failed run, in the top band)"),
}


# ----------------------------------------------------------------------------- shared helpers
#: Legend entries of modes in one eigenvalue plot: the least damped are named, the rest counted.
MAX_NAMED_MODES = 10


def plain_ticks(*axes) -> None:
    """Plain tick labels on every linear axis: no offset ("+2.438e2"), no "1e-9" multiplier."""
    for ax in axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "linear":
                fmt = ScalarFormatter(useOffset=False)
                fmt.set_scientific(False)
                axis.set_major_formatter(fmt)


def add_speed_axis(ax, which: str = "x"):
    """A secondary axis in m/s for a main speed axis in km/h (top for x, right for y)."""
    funcs = (lambda v: np.asarray(v) / KMH_PER_M_S, lambda v: np.asarray(v) * KMH_PER_M_S)
    if which == "x":
        sec = ax.secondary_xaxis("top", functions=funcs)
        sec.set_xlabel("V (m/s)")
    else:
        sec = ax.secondary_yaxis("right", functions=funcs)
        sec.set_ylabel("(m/s)")
    plain_ticks(sec)
    return sec


def _title(ax, title: str, width: int | None = None) -> None:
    """Title wrapped to the axes width (about 12 characters per inch at 10 pt)."""
    if width is None:  # the constrained layout widens the axes from the default 0.775 of the figure
        share = min(1.0, ax.get_position().width / 0.775) * 0.9
        width = max(40, int(12 * ax.get_figure().get_figwidth() * share))
    ax.set_title("\n".join(textwrap.fill(line, width) for line in title.split("\n")), fontsize=10)


def _save(fig, path: str | Path):
    fig.savefig(Path(path), dpi=DPI)
    plt.close(fig)
    return fig


def _finish(fig, ax, path: Path, xlabel: str, ylabel: str, title: str):
    """Labels, grid, plain ticks, save; returns the Figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    _title(ax, title)
    ax.grid(alpha=0.3)
    plain_ticks(ax)
    return _save(fig, path)


def _speed_label(V: float) -> str:
    return f"{V * KMH_PER_M_S:.1f} km/h ({V:.2f} m/s)"


# ----------------------------------------------------------------------------- eigenvalue branches
@dataclass(frozen=True)
class ModeBranch:
    """One mode followed over the scanned speeds, as drawn.

    Attributes
    ----------
    name : str
        Its motion ("hunting", "creep-damped lateral", "yaw", ...).
    column : int
        Its column in ``CriticalSpeedResult.scan_eigenvalues``.
    eigenvalues : (n_scan,) complex ndarray
        1/s; NaN where it is the ``Im < 0`` member of a pair (each pair drawn once; two real
        modes that merge into a pair continue as one line).
    colour : str
        Matplotlib colour, the same in every figure of the result.
    """

    name: str
    column: int
    eigenvalues: np.ndarray
    colour: str

    @property
    def hunting(self) -> bool:
        return self.name == "hunting"


def mode_branches(result) -> list[ModeBranch]:
    """The physical modes of a critical-speed result, named, coloured and ready to draw."""
    lam = np.asarray(result.scan_eigenvalues)
    names = name_modes(result.scan_speeds, lam, getattr(result, "scan_mode_shapes", None),
                       tuple(getattr(result, "coordinates", ())), [c.speed for c in result.crossings],
                       [c.eigenvalue for c in result.crossings])
    skip = {int(e.index) for e in result.excluded_modes}
    branches = []
    for j in range(lam.shape[1]):
        shown = _upper_member(lam[:, j])
        if j not in skip and not np.all(np.isnan(shown)):
            branches.append((names[j], j, shown))
    # legend order: hunting first, then the least damped
    branches.sort(key=lambda b: (b[0] != "hunting", -np.nanmax(b[2].real)))
    others = itertools.cycle(_OTHER_COLOURS)  # a car has more modes than a palette has colours
    return [ModeBranch(name, j, shown, _HUNTING_COLOUR if name == "hunting" else next(others))
            for name, j, shown in branches]


def _upper_member(column: np.ndarray) -> np.ndarray:
    """The branch where it is real or the ``Im >= 0`` member of its pair, NaN elsewhere.

    Where a real mode merges with another into a pair and becomes the ``Im < 0`` member, its
    line ends on the pair (the conjugate of its first complex value) instead of short of it.
    """
    upper = column.imag >= 0.0
    shown = np.where(upper, column, np.nan + 0j)
    joins = np.flatnonzero(~upper[1:] & upper[:-1]) + 1
    shown[joins] = np.conj(column[joins])
    return shown


def _reference(branches: list[ModeBranch]) -> ModeBranch:
    """The hunting branch, or else the least damped one."""
    for b in branches:
        if b.hunting:
            return b
    return max(branches, key=lambda b: np.nanmax(b.eigenvalues.real))


def _zoom(branches: list[ModeBranch], zoom: float = ZOOM) -> tuple[list[ModeBranch], tuple[float, float]]:
    """The least damped branches and the Re(lambda) range (1/s) that holds them, with margin."""
    ref = _reference(branches)
    scale = float(np.nanmax(np.abs(ref.eigenvalues.real)))
    scale = max(scale, 1e-6 * max(float(np.nanmax(np.abs(b.eigenvalues))) for b in branches), 1e-12)
    cut = -zoom * scale
    inside = [b for b in branches if np.nanmax(b.eigenvalues.real) >= cut]
    lo = max(min(float(np.nanmin(b.eigenvalues.real)) for b in inside), 1.5 * cut)
    hi = max(max(float(np.nanmax(b.eigenvalues.real)) for b in inside), 0.0)
    pad = 0.08 * (hi - lo)
    return inside, (lo - pad, hi + pad)


def _off_scale_note(branches, lo: float) -> Line2D | None:
    """A legend entry (no handle) naming the modes wholly below ``lo`` (off-scale)."""
    out = [b for b in branches if not _visible(b, lo)]
    if not out:
        return None
    deepest = min(float(np.nanmin(b.eigenvalues.real)) for b in branches)
    names = ",\n  ".join(b.name for b in out[:MAX_NAMED_MODES])
    if len(out) > MAX_NAMED_MODES:
        names += f",\n  and {len(out) - MAX_NAMED_MODES} more"
    return Line2D([], [], ls="none", label=f"off-scale ({len(out)}), Re {_LAMBDA} down to {deepest:.0f} 1/s:\n"
                                           f"  {names}")


def _visible(b: ModeBranch, lo: float) -> bool:
    return bool(np.nanmax(b.eigenvalues.real) >= lo)


def _legend_roles(branches: list[ModeBranch], visible: list[bool]) -> list[str]:
    """Per branch: "named" (in the legend: the hunting branch and the least damped visible ones, at
    most :data:`MAX_NAMED_MODES`), "grey" (visible beyond that cap: drawn grey, counted in one
    entry; a car has dozens of modes) or "off" (outside the frame, named by the off-scale note).
    ``branches`` are in :func:`mode_branches`' order, hunting first, then the least damped."""
    roles, n_named = [], 0
    for b, shown in zip(branches, visible):
        if shown and (n_named < MAX_NAMED_MODES or b.hunting):
            roles.append("named")
            n_named += 1
        else:
            roles.append("grey" if shown else "off")
    return roles


def _unnamed_entry(roles: list[str]) -> list[Line2D]:
    """The legend entry counting the grey branches (none when there are none)."""
    n = roles.count("grey")
    return [Line2D([], [], color="0.7", lw=0.8, label=f"{n} more damped modes")] if n else []


def _crossing_label(c) -> str:
    word = "" if c.direction > 0 else ", restabilising"
    return f"V_cr {_speed_label(c.speed)}, {c.frequency_hz:.2f} Hz{word}"


def plot_real_parts(result, path: str | Path, title: str = "", *, all_modes: bool = False,
                    zoom: float = ZOOM):
    """Real part of each physical mode against speed, one colour and name per mode.

    Parameters
    ----------
    result : CriticalSpeedResult
        From :func:`railcore.critical_speed.find_critical_speeds`.
    path : str or Path
        PNG to write.
    title : str, optional
    all_modes : bool, optional
        Frame every mode; by default the frame holds the least damped ones (see :data:`ZOOM`)
        and the legend says how many leave it.
    zoom : float, optional
        Frame factor on the hunting branch's largest |Re lambda| (default :data:`ZOOM`).

    Returns
    -------
    matplotlib.figure.Figure
        The saved (closed) figure.
    """
    branches = mode_branches(result)
    V = np.asarray(result.scan_speeds) * KMH_PER_M_S
    fig, ax = plt.subplots(figsize=(9, 4.8), layout="constrained")
    lo, hi = None, None
    if branches and not all_modes:
        _, (lo, hi) = _zoom(branches, zoom)
    roles = _legend_roles(branches, [lo is None or _visible(b, lo) for b in branches])
    handles = []
    for b, role in zip(branches, roles):
        line, = ax.plot(V, b.eigenvalues.real, color="0.7" if role == "grey" else b.colour,
                        lw=2.0 if b.hunting else (0.8 if role == "grey" else 1.2), label=b.name,
                        zorder=3 if b.hunting else 2)
        if role == "named":
            handles.append(line)
    handles += _unnamed_entry(roles)
    ax.axhline(0.0, color="0.3", lw=0.8)
    for c in result.crossings:
        handles.append(ax.axvline(c.speed_kmh, color="k", ls="--", lw=0.8, label=_crossing_label(c)))
        ax.plot([c.speed_kmh], [0.0], "o", color="k", ms=5)
    if lo is not None:
        ax.set_ylim(lo, hi)
        note = _off_scale_note(branches, lo)
        if note is not None:
            handles.append(note)
    ax.set_xlim(V[0], V[-1])
    fig.legend(handles=handles, loc="outside right upper", fontsize=8, title="modes", title_fontsize=8)
    add_speed_axis(ax)
    return _finish(fig, ax, path, "V (km/h)", f"Re {_LAMBDA} (1/s)",
                   title or "Real parts of the eigenvalues")


def _zeta_lines(ax, x0: float, x1: float, y1: float) -> None:
    """Rays of constant damping ratio, labelled where they leave the frame, never on each other."""
    placed: list[tuple[float, float]] = []
    for zeta in (0.0, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7):
        c, s = -zeta, math.sqrt(1.0 - zeta ** 2)
        t = min(y1 / s, -x0 / -c if c < 0 and x0 < 0 else math.inf)
        ex, ey = c * t, s * t
        fx, fy = (ex - x0) / (x1 - x0), ey / y1
        if any(math.hypot(fx - px, fy - py) < 0.11 for px, py in placed):
            continue  # too close to a drawn ray to read: leave it out
        placed.append((fx, fy))
        ax.plot([0.0, 2 * ex], [0.0, 2 * ey], color="0.6", lw=0.7, ls=":", zorder=0)
        at_top = fy > 0.99
        ha = "left" if not at_top or fx < 0.06 else "center"  # a label at a corner stays in the frame
        ax.annotate(rf"$\zeta$ = {zeta:g}", (ex, ey), xytext=(0 if ha == "center" else 3, -3 if at_top else 0),
                    textcoords="offset points", ha=ha, va="top" if at_top else "center", fontsize=7,
                    color="0.4", annotation_clip=True)


def plot_root_locus(result, path: str | Path, title: str = "", *, all_modes: bool = False,
                    zoom: float = ZOOM):
    """Root locus of the physical modes over the scanned speeds (upper half plane).

    Branches carry the colours and names of :func:`plot_real_parts`; speeds are marked along
    the hunting branch; rays of constant damping ratio ``zeta`` in grey. Parameters and return
    as :func:`plot_real_parts`.
    """
    branches = mode_branches(result)
    V = np.asarray(result.scan_speeds)
    fig, ax = plt.subplots(figsize=(8.5, 5.5), layout="constrained")
    if not branches:
        return _finish(fig, ax, path, f"Re {_LAMBDA} (1/s)", f"Im {_LAMBDA} (1/s)", title or "Root locus")
    if all_modes:
        inside = branches
        re = np.concatenate([b.eigenvalues.real for b in branches])
        x0, x1 = float(np.nanmin(re)), max(float(np.nanmax(re)), 0.0)
        x0, x1 = x0 - 0.05 * (x1 - x0), x1 + 0.05 * (x1 - x0)
    else:
        inside, (x0, x1) = _zoom(branches, zoom)
    y1 = 1.1 * max(max(float(np.nanmax(b.eigenvalues.imag)) for b in inside), 1e-9)
    roles = _legend_roles(branches, [all_modes or _visible(b, x0) for b in branches])
    handles = []
    for b, role in zip(branches, roles):
        line, = ax.plot(b.eigenvalues.real, b.eigenvalues.imag, ".-", color="0.7" if role == "grey" else b.colour,
                        ms=3, lw=2.0 if b.hunting else (0.8 if role == "grey" else 1.0), label=b.name)
        if role == "named":
            handles.append(line)
    handles += _unnamed_entry(roles)
    _mark_speeds(ax, _reference(branches), V)
    for c in result.crossings:
        handles.append(ax.plot([c.eigenvalue.real], [abs(c.eigenvalue.imag)], "kx", ms=9, mew=1.5,
                               label=_crossing_label(c))[0])
    ax.axvline(0.0, color="0.3", lw=0.8)
    _zeta_lines(ax, x0, x1, y1)
    ax.set_xlim(x0, x1)
    ax.set_ylim(-0.03 * y1, y1)  # real modes on the axis stay visible
    if not all_modes:
        note = _off_scale_note(branches, x0)
        if note is not None:
            handles.append(note)
    handles.append(Line2D([], [], ls="none", label="(conjugates not drawn)"))
    fig.legend(handles=handles, loc="outside right upper", fontsize=8, title="modes", title_fontsize=8)
    return _finish(fig, ax, path, f"Re {_LAMBDA} (1/s)", f"Im {_LAMBDA} (1/s)", title or "Root locus")


def _mark_speeds(ax, branch: ModeBranch, V: np.ndarray) -> None:
    """Round speeds (km/h) along one branch, interpolated between scan speeds."""
    kmh = V * KMH_PER_M_S
    span = kmh[-1] - kmh[0]
    step = next(s for s in (10, 20, 25, 50, 100, 200, 250, 500, 1000) if span / s <= 6)
    lam = branch.eigenvalues
    for mark in np.arange(math.ceil(kmh[0] / step) * step, kmh[-1] + 1e-9, step):
        re, im = np.interp(mark, kmh, lam.real), np.interp(mark, kmh, lam.imag)
        if not (np.isfinite(re) and np.isfinite(im)):
            continue
        ax.plot([re], [im], "o", mfc="white", mec=branch.colour, ms=5, zorder=3)
        ax.annotate(f"{mark:g} km/h", (re, im), xytext=(6, -2), textcoords="offset points", fontsize=7,
                    color=branch.colour, annotation_clip=True)


def plot_eigen_comparison(native, other, path: str | Path, title: str = "", *, all_modes: bool = False,
                          zoom: float = ZOOM):
    """Real parts against speed and root loci of two models, overlaid (native lines, Exudyn dots).

    The frame is set by the native model's least damped modes (see :func:`plot_real_parts`).
    Returns the saved (closed) Figure.
    """
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 5), layout="constrained")
    native_branches = mode_branches(native)
    for result, style, colour, label in ((native, "-", "C0", "native DeNOC"), (other, ".", "C3", "Exudyn")):
        V = np.asarray(result.scan_speeds) * KMH_PER_M_S
        for k, b in enumerate(mode_branches(result)):
            kw = {"label": label} if k == 0 else {}
            ax1.plot(V, b.eigenvalues.real, style, color=colour, ms=4, lw=1.2, **kw)
            ax2.plot(b.eigenvalues.real, b.eigenvalues.imag, style, color=colour, ms=4, lw=1.2)
    handles, _ = ax1.get_legend_handles_labels()
    if native_branches and not all_modes:
        inside, (lo, hi) = _zoom(native_branches, zoom)
        ax1.set_ylim(lo, hi)
        ax2.set_xlim(lo, hi)
        top = 1.1 * max(float(np.nanmax(b.eigenvalues.imag)) for b in inside)
        ax2.set_ylim(-0.03 * top, top)  # real modes on the axis stay visible
        note = _off_scale_note(native_branches, lo)
        if note is not None:
            handles.append(note)
    else:
        ax2.set_ylim(bottom=0.0)
    for c in native.crossings:
        handles.append(ax1.axvline(c.speed_kmh, color="k", ls="--", lw=0.8,
                                   label="native " + _crossing_label(c)))
    ax1.axhline(0.0, color="0.3", lw=0.8)
    ax2.axvline(0.0, color="0.3", lw=0.8)
    ax1.set_xlim(native.V_min * KMH_PER_M_S, native.V_max * KMH_PER_M_S)
    ax1.legend(handles=handles, fontsize=7, loc="best")
    ax1.set_xlabel("V (km/h)")
    ax1.set_ylabel(f"Re {_LAMBDA} (1/s)")
    _title(ax1, "real parts" + ("" if all_modes else " (zoom on the least damped modes)"))
    ax1.grid(alpha=0.3)
    add_speed_axis(ax1)
    plain_ticks(ax1)
    fig.suptitle(f"{title}: eigenvalues, native DeNOC vs Exudyn" if title else "eigenvalues, native DeNOC vs Exudyn",
                 fontsize=11)
    return _finish(fig, ax2, path, f"Re {_LAMBDA} (1/s)", f"Im {_LAMBDA} (1/s)", "root loci (upper half)")


# ----------------------------------------------------------------------------- time responses, contact stiffness
def plot_time_histories(histories: dict, path: str | Path, title: str = ""):
    """Lateral displacement of both models, one panel per run (dict label -> (native, other))."""
    fig, axes = plt.subplots(len(histories), 1, figsize=(9, 3.2 * len(histories)), squeeze=False,
                             layout="constrained")
    for ax, (label, (rn, re)) in zip(axes[:, 0], histories.items()):
        ax.plot(rn.t, rn.y * 1e3, "-", color="C0", lw=1.2, label="native DeNOC")
        ax.plot(re.t, re.y * 1e3, "--", color="C3", lw=1.0, label="Exudyn")
        ax.set_ylabel("y (mm)")
        _title(ax, f"{title + ': ' if title else ''}{label} the critical speed, V = {_speed_label(rn.speed)}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        plain_ticks(ax)
    ax = axes[-1, 0]
    return _finish(fig, ax, path, "t (s)", "y (mm)", ax.get_title())


def _compliance_unit(x_max: float) -> tuple[float, str]:
    """SI prefix for a compliance (m/N) so that the ticks read 1 .. 999."""
    for scale, unit in ((1.0, "m/N"), (1e-3, "mm/N"), (1e-6, "um/N"), (1e-9, "nm/N"), (1e-12, "pm/N")):
        if x_max >= scale:
            return scale, unit
    return 1e-15, "fm/N"


def plot_stiffness_convergence(k_n, speeds, native, v_inf, c, path: str | Path, title: str = ""):
    """Exudyn critical speed against the contact compliance 1/k_n, with the fit and the native value.

    Parameters
    ----------
    k_n : sequence of float
        Contact stiffnesses (N/m).
    speeds : sequence of float
        Exudyn critical speeds at each (m/s).
    native : float
        Native (rigid, constrained contact) critical speed (m/s).
    v_inf, c : float
        Fit ``V = v_inf + c / k_n`` (m/s, m/s N/m).
    path : str or Path
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        The saved (closed) figure; speeds in km/h with m/s on the right.
    """
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    inv = 1.0 / np.asarray(k_n, float)
    scale, unit = _compliance_unit(float(inv.max()))
    ax.plot(inv / scale, np.asarray(speeds) * KMH_PER_M_S, "o", color="C3", label="Exudyn, elastic contact")
    xs = np.linspace(0.0, inv.max() * 1.05, 50)
    # the speeds differ in the 5th digit: labels with the digits that tell them apart
    ax.plot(xs / scale, (v_inf + c * xs) * KMH_PER_M_S, "-", color="C3", lw=0.8,
            label=f"fit V_inf + c / k_n, V_inf = {v_inf * KMH_PER_M_S:.3f} km/h ({v_inf:.4f} m/s)")
    ax.plot([0.0], [native * KMH_PER_M_S], "s", color="C0",
            label=f"native, constrained contact: {native * KMH_PER_M_S:.3f} km/h ({native:.4f} m/s)")
    ax.legend(fontsize=8, loc="best")
    add_speed_axis(ax, "y").set_ylabel("V_cr (m/s)")
    return _finish(fig, ax, path, f"contact compliance 1 / k_n ({unit})", "critical speed V_cr (km/h)",
                   f"{title}: contact-stiffness convergence" if title else "contact-stiffness convergence")


# ----------------------------------------------------------------------------- bifurcation diagrams
def _failure_kind(verdict) -> str:
    kind = getattr(verdict, "failure_kind", None) or "numerical"
    return kind if kind in _FAILURE_STYLE else "numerical"


def _failed_runs(ax, runs: list[tuple[float, str]], prefix: str = "", hollow: bool = False) -> None:
    """Failed runs (speed m/s, failure kind) as their own markers in a band at the top of the frame.

    A failed run has no amplitude (NaN): drawn at 0 mm it would read as a decaying run.
    ``hollow``: open markers (a second model's runs).
    """
    top = blended_transform_factory(ax.transData, ax.transAxes)
    if runs and not any(p.get_gid() == "failed-runs" for p in ax.patches):
        # grey: the row is not on the amplitude scale
        ax.add_patch(Rectangle((0.0, 0.925), 1.0, 0.075, transform=ax.transAxes, color="0.93", lw=0, zorder=0,
                               gid="failed-runs"))
    for kind, (marker, colour, text) in _FAILURE_STYLE.items():
        V = [v for v, k in runs if k == kind]
        if V:
            ax.plot(np.asarray(V) * KMH_PER_M_S, [0.96] * len(V), marker, color=colour, ms=8, ls="none",
                    mfc="none" if hollow else colour, mew=1.5, transform=top, clip_on=False, label=prefix + text)


def _speed_lines(axes, V_lin, extra=()) -> None:
    """The linear critical speed dashed (and named in the legend of the first axes), ``extra``
    as (V m/s, label, style) dotted."""
    for k, ax in enumerate(axes):
        if V_lin is not None:
            ax.axvline(V_lin * KMH_PER_M_S, ls="--", color="k", lw=1,
                       label=f"linear V_cr {_speed_label(V_lin)}" if k == 0 else None)
        for V, label, style in extra:
            if V is not None:  # close lines: named in the legend, not by labels on top of each other
                ax.axvline(V * KMH_PER_M_S, ls=style, color="0.4", lw=1, label=label if k == 0 else None)


def plot_bifurcation(diagram, V_lin, path: str | Path, title: str = ""):
    """Hunting amplitude and frequency against speed, one marker series per disturbance.

    Parameters
    ----------
    diagram : railcore.nonlinear_speed.BifurcationDiagram
    V_lin : float or None
        Linear critical speed (m/s), dashed.
    path : str or Path
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        The saved (closed) figure: amplitude (mm) above, hunting frequency (Hz) below, speed in
        km/h with m/s on top; failed runs marked at the top of the amplitude frame by kind.
    """
    fig, (ax, axf) = plt.subplots(2, 1, figsize=(8, 7.5), sharex=True, layout="constrained",
                                  gridspec_kw={"height_ratios": [3, 1.3]})
    markers = "osD^v"
    failed = []
    for i, y0 in enumerate(diagram.y0s):
        pts = diagram.branch(y0)
        m = markers[i % len(markers)]
        hunt = [p for p in pts if p.verdict.hunting]
        stable = [p for p in pts if p.verdict.verdict == "decaying"]
        failed += [(p.speed, _failure_kind(p.verdict)) for p in pts if p.verdict.verdict == "failed"]
        colour = f"C{i}"
        ax.plot([p.speed * KMH_PER_M_S for p in hunt], [p.amplitude * 1e3 for p in hunt], m + "-", color=colour,
                label=f"from y0 = {y0 * 1e3:g} mm: hunting")
        ax.plot([p.speed * KMH_PER_M_S for p in stable], [p.amplitude * 1e3 for p in stable], m, mfc="none",
                color=colour, label=f"from y0 = {y0 * 1e3:g} mm: decaying")
        axf.plot([p.speed * KMH_PER_M_S for p in hunt], [p.verdict.frequency or float("nan") for p in hunt], m,
                 color=colour)
    ax.set_ylim(bottom=0.0, top=_amplitude_top(diagram.points))
    _failed_runs(ax, failed)
    _speed_lines((ax, axf), V_lin)
    ax.set_ylabel("max |y| over the last window (mm)")
    _title(ax, title or "Bifurcation diagram")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, 0.92))  # under the failed-run band
    ax.grid(alpha=0.3)
    add_speed_axis(ax)
    plain_ticks(ax)
    return _finish(fig, axf, path, "V (km/h)", "hunting f (Hz)", "")


def _amplitude_top(points) -> float:
    """Frame top (mm) with room above the largest cycle for the failed-run markers."""
    amps = [p.amplitude * 1e3 for p in points if math.isfinite(p.amplitude)]
    return _HEADROOM * max(amps) if amps and max(amps) > 0 else 1.0


def plot_nonlinear_comparison(diagram, exudyn_points, V_lin, V_nl_native, V_nl_exudyn, path: str | Path,
                              title: str = ""):
    """Native bifurcation diagram with the Exudyn runs, the linear and both nonlinear critical speeds.

    Parameters
    ----------
    diagram : railcore.nonlinear_speed.BifurcationDiagram
        Native runs, one series per disturbance.
    exudyn_points : sequence of tuple
        ``(V m/s, amplitude m, verdict)`` or ``(V, amplitude, verdict, failure_kind)``.
    V_lin, V_nl_native, V_nl_exudyn : float or None
        m/s: dashed, dotted, dash-dotted.
    path : str or Path
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        The saved (closed) figure, speed in km/h with m/s on top; failed runs marked at the top
        of the frame by kind.
    """
    fig, ax = plt.subplots(figsize=(8.5, 5.5), layout="constrained")
    failed_native = []
    for i, (y0, marker) in enumerate(zip(diagram.y0s, "os^Dv")):
        pts = diagram.branch(y0)
        hunt = [p for p in pts if p.verdict.hunting]
        colour = f"C{i}"
        ax.plot([p.speed * KMH_PER_M_S for p in hunt], [p.amplitude * 1e3 for p in hunt], marker + "-",
                color=colour, label=f"native from y0 = {y0 * 1e3:g} mm, hunting")
        rest = [p for p in pts if p.verdict.verdict == "decaying"]
        ax.plot([p.speed * KMH_PER_M_S for p in rest], [p.amplitude * 1e3 for p in rest], marker, mfc="none",
                color=colour, label=f"native from y0 = {y0 * 1e3:g} mm, decaying")
        failed_native += [(p.speed, _failure_kind(p.verdict)) for p in pts if p.verdict.verdict == "failed"]
    points = [tuple(p) + ("numerical",) * (4 - len(p)) for p in exudyn_points]
    for verdicts, marker, text in ((("persisting", "growing"), "x", "Exudyn, hunting"),
                                   (("decaying",), "+", "Exudyn, decaying")):
        sel = [(V * KMH_PER_M_S, a * 1e3) for V, a, v, _ in points if v in verdicts]
        if sel:
            ax.plot(*np.array(sel).T, marker, color="k", ms=8, ls="none", label=text)
    amps = [p.amplitude * 1e3 for p in diagram.points if math.isfinite(p.amplitude)]
    amps += [a * 1e3 for _, a, v, _ in points if v != "failed" and a is not None and math.isfinite(a)]
    ax.set_ylim(0.0, _HEADROOM * max(amps) if amps and max(amps) > 0 else 1.0)
    _failed_runs(ax, failed_native, "native: ")
    _failed_runs(ax, [(V, k or "numerical") for V, _, v, k in points if v == "failed"], "Exudyn: ", hollow=True)
    _speed_lines([ax], V_lin, ((V_nl_native, f"V_nl native {_speed_label(V_nl_native)}" if V_nl_native else "", ":"),
                               (V_nl_exudyn, f"V_nl Exudyn {_speed_label(V_nl_exudyn)}" if V_nl_exudyn else "", "-.")))
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, 0.92))  # under the failed-run band
    add_speed_axis(ax)
    return _finish(fig, ax, path, "V (km/h)", "max |y| over the last window (mm)", title or "Limit cycles")


# ----------------------------------------------------------------------------- contact functions
def _broken(x: np.ndarray, v: np.ndarray, cuts) -> tuple[np.ndarray, np.ndarray]:
    """Insert NaN between neighbouring points that straddle a jump (no line across it)."""
    xs, vs = [x[0]], [v[0]]
    for k in range(1, x.size):
        if any(min(x[k - 1], x[k]) < c < max(x[k - 1], x[k]) for c in cuts):
            xs.append(np.nan)
            vs.append(np.nan)
        xs.append(x[k])
        vs.append(v[k])
    return np.array(xs), np.array(vs)


def plot_contact_summary(s: dict, out: str | Path) -> dict:
    """PNGs of Delta r, the contact angles, the roll angle and the creep coefficients against y,
    and gamma_e against amplitude, from :func:`validation.contact_cli.contact_summary`.

    Returns
    -------
    dict
        PNG path -> its saved (closed) Figure.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t = s["table"]
    ymm = np.array(t["y_m"]) * 1e3
    cuts = [j["y_m"] * 1e3 for j in s["jumps"]]
    cuts_l = [j["y_m"] * 1e3 for j in s["jumps"] if j["side"] == "left"]
    cuts_r = [j["y_m"] * 1e3 for j in s["jumps"] if j["side"] == "right"]
    title = f"{s['case']} ({s['wheel']} on {s['rail']})\n"
    figures = {}

    def marks(ax):
        for c in cuts:
            ax.axvline(c, color="0.6", lw=0.6, ls=":")

    def finish(fig, ax, name, xlabel, ylabel, what):
        path = out / f"{s['case']}_{name}.png"
        figures[path] = _finish(fig, ax, path, xlabel, ylabel, title + what)

    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    ax.plot(*_broken(ymm, np.array(t["rolling_radius_difference_m"]) * 1e3, cuts), lw=1.2)
    marks(ax)
    finish(fig, ax, "delta_r", "y (mm)", "Delta r = r_l - r_r (mm)", "rolling-radius difference (dotted: jumps)")
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    ax.plot(*_broken(ymm, np.degrees(t["contact_angle_l_rad"]), cuts_l), lw=1.2, label="left")
    ax.plot(*_broken(ymm, np.degrees(t["contact_angle_r_rad"]), cuts_r), lw=1.2, ls="--", label="right")
    marks(ax)
    ax.legend(loc="upper center")
    finish(fig, ax, "contact_angles", "y (mm)", "contact angle (deg)", "contact angles (track frame)")
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    ax.plot(ymm, np.array(t["roll_rad"]) * 1e3, lw=1.2)
    finish(fig, ax, "roll", "y (mm)", "roll angle phi (mrad)", "roll angle")
    cc = s.get("creep_coefficients")
    if cc:
        fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
        for name, label, scale in (("f11_l_N", "f11 (MN)", 1e-6), ("f33_l_N", "f33 (MN)", 1e-6),
                                   ("f12_l_Nm", "f12 (10 kN m)", 1e-4), ("f22_l_Nm2", "f22 (100 N m^2)", 1e-2)):
            ax.plot(*_broken(ymm, np.array(cc[name]) * scale, cuts_l), lw=1.2, label=label)
        marks(ax)
        ax.legend(fontsize=8, loc="best")
        finish(fig, ax, "creep_coefficients", "y (mm)", "creep coefficient, left wheel (unit per curve)",
               f"creep coefficients following the contact (N0 = {cc['normal_load_N'] / 1e3:.1f} kN)")
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    res = [r for r in s["equivalent_conicity"]["results"] if r["status"] == "ok"]
    ax.plot([r["amplitude_m"] * 1e3 for r in res], [r["equivalent_conicity"] for r in res], "o-", lw=1.2)
    finish(fig, ax, "equivalent_conicity", "amplitude (mm)", "equivalent conicity gamma_e (-)",
           "equivalent conicity (EN 15302)")
    return figures
