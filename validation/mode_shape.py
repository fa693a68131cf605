"""Plan view of a vehicle mode: every body's lateral and yaw motion, amplitude and phase.

A linear mode q(t) = Re(v e^{lambda t}) moves each body in the plan (x-y) plane by its lateral
displacement y_b and yaw psi_b: a point at x on the body moves laterally by y_b + psi_b (x - x_b).
The figure draws each body's outline in the reference pose (grey) and displaced at the phases 0
and 90 deg of the mode (solid, dashed), with the lateral displacements exaggerated to a common
scale, and lists per body the amplitude and phase of y and psi relative to the body that moves
most. The body geometry is read from :class:`railcore.vehicle_assembly.VehicleAssembly`.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from railcore.vehicle_assembly import CARBODY, FRAME, WHEELSET, VehicleAssembly  # noqa: E402

#: Plotted lateral offset of a unit lateral amplitude of the reference body, m.
_EXAGGERATION = 0.6
#: Half-length of the outline drawn beyond the outermost axle or bogie centre, m.
_FRAME_OVERHANG, _CARBODY_OVERHANG = 0.45, 3.0


def _outline(assembly: VehicleAssembly, body) -> tuple[np.ndarray, np.ndarray]:
    """Closed polyline (x, y) of a body's plan outline in the reference pose, m."""
    v = assembly.vehicle
    x0 = body.position[0]
    if body.kind == WHEELSET:
        half = 0.75  # nominal half gauge: the axle drawn between the wheels
        return np.array([x0, x0]), np.array([-half, half])
    if body.kind == FRAME:
        b = v.bogie(body.index)
        hx, hy = b.l_x_b + _FRAME_OVERHANG, b.l_y_b
        x0 = b.x
    else:
        c = v.carbody
        hx, hy = c.l_x_c + _CARBODY_OVERHANG, max(c.l_y_c + 0.25, 1.4)
        x0 = 0.0
    xs = x0 + np.array([-hx, hx, hx, -hx, -hx])
    ys = np.array([-hy, -hy, hy, hy, -hy])
    return xs, ys


def body_motion(coordinates, mode, body: str) -> tuple[complex, complex]:
    """(y, psi) complex amplitudes of ``body`` in ``mode`` (0 for a coordinate it does not have)."""
    idx = {name: i for i, name in enumerate(coordinates)}
    y = mode[idx[f"{body}.y"]] if f"{body}.y" in idx else 0.0
    psi = mode[idx[f"{body}.psi"]] if f"{body}.psi" in idx else 0.0
    return complex(y), complex(psi)


def plot_mode_shape(assembly: VehicleAssembly, coordinates, mode, path: str | Path, title: str = "",
                    *, eigenvalue: complex | None = None):
    """Plan view of ``mode`` on the bodies of ``assembly``; writes ``path`` and returns the Figure.

    Parameters
    ----------
    assembly : railcore.vehicle_assembly.VehicleAssembly
        Bodies and their reference positions.
    coordinates : sequence of str
        Names of the mode's entries (``"w1.y"``, ``"b1.psi"``, ``"c.y"``, ...).
    mode : array_like of complex
        The displacement part of the right eigenvector (any scaling).
    path : str or Path
        PNG file to write.
    title : str
    eigenvalue : complex, optional
        lambda (1/s), for the frequency in the title.
    """
    mode = np.asarray(mode, dtype=complex)
    motions = {b.name: body_motion(coordinates, mode, b.name) for b in assembly.bodies}
    # Reference: the body with the largest lateral amplitude sets phase 0 and the unit.
    ref = max(motions, key=lambda n: abs(motions[n][0]))
    y_ref = motions[ref][0]
    if abs(y_ref) == 0.0:
        raise ValueError("the mode has no lateral displacement on any body")
    scale_to = 1.0 / y_ref  # complex: rotates the phase to the reference body and normalizes
    motions = {n: (y * scale_to, p * scale_to) for n, (y, p) in motions.items()}

    length = max(abs(b.position[0]) for b in assembly.bodies) + 4.0
    # One layer per body kind, carbody on top, so that outlines do not overlap; a unit lateral
    # amplitude (of the reference body) is drawn as _EXAGGERATION m, yaw with the same factor.
    kinds = [k for k in (CARBODY, FRAME, WHEELSET) if any(b.kind == k for b in assembly.bodies)]
    offset = {k: 5.5 * (len(kinds) - 1 - i) for i, k in enumerate(kinds)}
    fig, ax = plt.subplots(figsize=(10.0, 1.2 + 2.0 * len(kinds)))
    colours = {WHEELSET: "tab:blue", FRAME: "tab:orange", CARBODY: "tab:green"}
    for b in assembly.bodies:
        xs, ys = _outline(assembly, b)
        base = offset[b.kind]
        ax.plot(xs, ys + base, color="0.7", lw=1.0, zorder=1)
        y, psi = motions[b.name]
        for phase, style in ((0.0, "-"), (0.5 * math.pi, "--")):
            rot = np.exp(1j * phase)
            yb, pb = _EXAGGERATION * (y * rot).real, _EXAGGERATION * (psi * rot).real
            # small rotation about the body's CG plus the lateral shift
            ax.plot(xs - pb * ys, base + ys + yb + pb * (xs - b.position[0]), style, color=colours[b.kind],
                    lw=1.6, zorder=2)
        psi_phase = math.degrees(np.angle(psi)) if abs(psi) else 0.0
        # neighbouring axles are closer than a label is wide: alternate the wheelsets' rows
        drop = 0.8 if b.kind == WHEELSET and b.index % 2 == 0 else 0.0
        ax.text(b.position[0] if b.kind != CARBODY else 0.0, base + min(ys.min(), -0.75) - 0.35 - drop,
                f"{b.name}: y {abs(y):.2f} @ {math.degrees(np.angle(y)):+.0f} deg\n"
                f"psi {abs(psi):.3f} rad/m @ {psi_phase:+.0f} deg", ha="center", va="top", fontsize=7)
    ax.set_yticks([offset[k] for k in kinds], [{CARBODY: "carbody", FRAME: "bogie frames",
                                                 WHEELSET: "wheelsets"}[k] for k in kinds])
    ax.set_xlabel("x along the vehicle (m), front to the right")
    ax.set_xlim(-length, length)
    ax.set_ylim(-3.2, offset[kinds[0]] + 2.4)
    ax.grid(True, axis="x", alpha=0.3)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color="0.7", label="reference pose"),
               Line2D([], [], color="k", ls="-", label="mode at phase 0 deg"),
               Line2D([], [], color="k", ls="--", label="at phase 90 deg")]
    ax.legend(handles=handles, loc="upper right", fontsize=8, ncol=3, framealpha=0.9)
    head = title
    if eigenvalue is not None:
        head += f"  (f = {abs(eigenvalue.imag) / (2 * math.pi):.3f} Hz, Re lambda = {eigenvalue.real:.3g} 1/s)"
    ax.set_title(f"{head}\nplan view; amplitudes relative to {ref}.y, lateral motion drawn "
                 f"{_EXAGGERATION:g} m per unit", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return fig
