"""Plots of linear stability results (matplotlib, Agg backend, PNG files)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from railcore.parameters import KMH_PER_M_S  # noqa: E402


def _finish(fig, ax, path: Path, xlabel: str, ylabel: str, title: str) -> Path:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def _excluded_columns(result) -> set[int]:
    return {int(e.index) for e in result.excluded_modes}


def plot_real_parts(result, path: str | Path, title: str = "") -> Path:
    """Real part of every physical eigenvalue against speed, crossings marked."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    V = result.scan_speeds * KMH_PER_M_S
    skip = _excluded_columns(result)
    lam = result.scan_eigenvalues
    for j in range(lam.shape[1]):
        if j in skip or np.all(lam[:, j].imag < 0):
            continue  # each conjugate pair once
        ax.plot(V, lam[:, j].real, lw=1.2)
    for c in result.crossings:
        ax.axvline(c.speed_kmh, color="k", ls="--", lw=0.8)
        ax.annotate(f"{c.speed_kmh:.1f} km/h\n{c.frequency_hz:.2f} Hz", (c.speed_kmh, 0.0),
                    textcoords="offset points", xytext=(5, 8), fontsize=8)
    ax.axhline(0.0, color="0.3", lw=0.8)
    return _finish(fig, ax, path, "speed V (km/h)", "Re(lambda) (1/s)", title or "Real part of the eigenvalues")


def plot_root_locus(result, path: str | Path, title: str = "") -> Path:
    """Root locus over the scanned speeds, with lines of constant damping ratio."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    skip = _excluded_columns(result)
    lam = result.scan_eigenvalues
    finite = lam[:, [j for j in range(lam.shape[1]) if j not in skip]]
    r = max(float(np.max(np.abs(finite.imag))), 1.0) * 1.05
    x_left = min(float(np.min(finite.real)), -0.1 * r)
    for zeta in (0.0, 0.05, 0.1, 0.2, 0.5):
        ang = np.arccos(zeta)
        xs = -np.cos(ang) * np.array([0, 2 * r])
        ys = np.sin(ang) * np.array([0, 2 * r])
        ax.plot(xs, ys, color="0.7", lw=0.7, ls=":")
        ax.plot(xs, -ys, color="0.7", lw=0.7, ls=":")
        ax.annotate(f"zeta={zeta:g}", (xs[1] * 0.45, ys[1] * 0.45), fontsize=7, color="0.5")
    sc = None
    for j in range(finite.shape[1]):
        sc = ax.scatter(finite[:, j].real, finite[:, j].imag, c=result.scan_speeds * KMH_PER_M_S,
                        s=8, cmap="viridis")
    for c in result.crossings:
        ax.plot([c.eigenvalue.real], [abs(c.eigenvalue.imag)], "rx", ms=9)
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="speed V (km/h)")
    ax.set_xlim(x_left * 1.05, 0.15 * r)
    ax.set_ylim(-r, r)
    return _finish(fig, ax, path, "Re(lambda) (1/s)", "Im(lambda) (1/s)", title or "Root locus")


def plot_eigen_comparison(native, other, path: str | Path, title: str = "") -> Path:
    """Real parts against speed and root loci of two models, overlaid (native solid, Exudyn dots)."""
    path = Path(path)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.8))
    for result, style, label in ((native, "-", "native DeNOC"), (other, ".", "Exudyn")):
        skip = _excluded_columns(result)
        lam = result.scan_eigenvalues
        V = result.scan_speeds * KMH_PER_M_S
        first = True
        for j in range(lam.shape[1]):
            if j in skip or np.all(lam[:, j].imag < 0):
                continue
            kw = {"label": label} if first else {}
            first = False
            ax1.plot(V, lam[:, j].real, style, color="C0" if style == "-" else "C3", ms=4, lw=1.2, **kw)
            ax2.plot(lam[:, j].real, lam[:, j].imag, style, color="C0" if style == "-" else "C3", ms=4, lw=1.2)
    hunting = [abs(c.eigenvalue.imag) for c in native.crossings] or [50.0]
    ax1.set_ylim(-3 * max(hunting) / 10, max(hunting) / 10)
    ax1.axhline(0.0, color="0.3", lw=0.8)
    ax1.legend(fontsize=8)
    ax1.set_xlabel("speed V (km/h)")
    ax1.set_ylabel("Re(lambda) (1/s)")
    ax1.set_title("real parts (zoom on the slow modes)")
    ax2.set_xlim(-3 * max(hunting), 0.3 * max(hunting))
    ax2.set_ylim(0, 2 * max(hunting))
    return _finish(fig, ax2, path, "Re(lambda) (1/s)", "Im(lambda) (1/s)",
                   f"{title}: root loci" if title else "root loci")


def plot_time_histories(histories: dict, path: str | Path, title: str = "") -> Path:
    """Lateral displacement of both models, one panel per run (dict label -> (native, other))."""
    path = Path(path)
    fig, axes = plt.subplots(len(histories), 1, figsize=(9, 3.2 * len(histories)), squeeze=False)
    for ax, (label, (rn, re)) in zip(axes[:, 0], histories.items()):
        ax.plot(rn.t, rn.y * 1e3, "-", color="C0", lw=1.2, label="native DeNOC")
        ax.plot(re.t, re.y * 1e3, "--", color="C3", lw=1.0, label="Exudyn")
        ax.set_ylabel("y (mm)")
        ax.set_title(f"{label} the critical speed, V = {rn.speed * KMH_PER_M_S:.1f} km/h", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _finish(fig, axes[-1, 0], path, "t (s)", "y (mm)", axes[-1, 0].get_title())


def plot_stiffness_convergence(k_n, speeds, native, v_inf, c, path: str | Path, title: str = "") -> Path:
    """Exudyn critical speed against 1/k_n, with the 1/k fit and the native (rigid) value."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    inv = 1.0 / np.asarray(k_n)
    ax.plot(inv, np.asarray(speeds) * KMH_PER_M_S, "o", color="C3", label="Exudyn, elastic contact")
    xs = np.linspace(0.0, inv.max() * 1.05, 50)
    ax.plot(xs, (v_inf + c * xs) * KMH_PER_M_S, "-", color="C3", lw=0.8, label="fit V_inf + c / k_n")
    ax.plot([0.0], [native * KMH_PER_M_S], "s", color="C0", label="native, constrained")
    ax.legend(fontsize=8)
    return _finish(fig, ax, path, "1 / k_n (m/N)", "critical speed (km/h)",
                   f"{title}: contact-stiffness convergence" if title else "contact-stiffness convergence")


def plot_nonlinear_comparison(diagram, exudyn_points, V_lin, V_nl_native, V_nl_exudyn, path: str | Path,
                              title: str = "") -> Path:
    """Native bifurcation diagram (amplitude vs V, one series per disturbance) with the Exudyn runs
    as crosses, the linear critical speed dashed and both nonlinear critical speeds dotted."""
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for y0, marker in zip(diagram.y0s, "os^"):
        pts = diagram.branch(y0)
        hunt = [p for p in pts if p.verdict.hunting]
        line = ax.plot([p.speed for p in hunt], [p.amplitude * 1e3 for p in hunt], marker + "-",
                       label=f"native from y0 = {y0 * 1e3:g} mm, hunting")[0]
        rest = [p for p in pts if not p.verdict.hunting and p.verdict.verdict != "failed"]
        ax.plot([p.speed for p in rest], [p.amplitude * 1e3 for p in rest], marker, mfc="none",
                color=line.get_color(), label=f"native from y0 = {y0 * 1e3:g} mm, decaying")
    hunt = [(V, a) for V, a, v in exudyn_points if v in ("persisting", "growing")]
    rest = [(V, a) for V, a, v in exudyn_points if v == "decaying"]
    if hunt:
        ax.plot(*np.array(hunt).T * [[1.0], [1e3]], "x", color="k", ms=8, label="Exudyn, hunting")
    if rest:
        ax.plot(*np.array(rest).T * [[1.0], [1e3]], "+", color="k", ms=8, label="Exudyn, decaying")
    if V_lin is not None:
        ax.axvline(V_lin, ls="--", color="k", lw=1)
        ax.text(V_lin, 0.0, f" linear V_cr {V_lin:.2f} m/s", rotation=90, va="bottom", fontsize=8)
    for V, who, style in ((V_nl_native, "native", ":"), (V_nl_exudyn, "Exudyn", "-.")):
        if V is not None:  # two close lines: named in the legend, not by overlapping labels
            ax.axvline(V, ls=style, color="0.4", lw=1, label=f"V_nl {who} {V:.2f} m/s")
    failed = [p for p in diagram.points if p.verdict.verdict == "failed"]
    if failed:
        ax.plot([p.speed for p in failed], [0.0] * len(failed), "x", color="tab:red", ms=9,
                label="native, failed (left the contact table)")
    ax.legend(fontsize=7, loc="upper left")
    return _finish(fig, ax, Path(path), "V (m/s)", "max |y| over the last window (mm)", title)
