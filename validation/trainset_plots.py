"""The mode of a trainset along the train (``docs/trainsets.md``, "Analysis"): each body's lateral
amplitude against its place in the train, and each car's share of the mode's kinetic energy with
the localization threshold (:data:`railcore.modal_energy.LOCALIZED`)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from railcore.modal_energy import LOCALIZED  # noqa: E402
from railcore.vehicle_assembly import CARBODY, FRAME, WHEELSET  # noqa: E402
from validation.mode_shape import body_motion  # noqa: E402


def plot_trainset_mode(assembly, coordinates, mode, energy, path: str | Path, title: str = "") -> Path:
    """Write the figure of one trainset mode to ``path`` (PNG) and return the path.

    Parameters
    ----------
    assembly : railcore.vehicle_assembly.VehicleAssembly
        The trainset's (:func:`railcore.vehicle_assembly.assemble_trainset`).
    coordinates : sequence of str
        Names of the mode's entries.
    mode : array_like of complex
        The displacement part of the eigenvector (any scaling).
    energy : railcore.modal_energy.ModalEnergy
        Its kinetic-energy shares (per car in ``energy.cars``).
    """
    mode = np.asarray(mode, dtype=complex)
    motions = {b.name: body_motion(coordinates, mode, b.name)[0] for b in assembly.bodies}
    ref = max(motions, key=lambda n: abs(motions[n]))
    unit = 1.0 / motions[ref]  # phase 0 and unit amplitude at the body that moves most laterally
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(10.0, 5.6), gridspec_kw={"height_ratios": [3, 2]})
    style = {CARBODY: ("tab:green", "s", "carbodies"), FRAME: ("tab:orange", "o", "bogie frames"),
             WHEELSET: ("tab:blue", ".", "wheelsets")}
    for kind, (colour, marker, label) in style.items():
        bodies = [b for b in assembly.bodies if b.kind == kind]
        x = np.array([b.position[0] for b in bodies])
        y = np.array([motions[b.name] * unit for b in bodies])
        ax.plot(x, np.abs(y), marker, color=colour, label=f"{label}: |y|", ms=7 if kind != WHEELSET else 9)
        ax.plot(x, y.real, marker, color=colour, mfc="none", alpha=0.6,
                label=f"{label}: Re y (phase of {ref})")
    ax.axhline(0.0, color="k", lw=0.6)
    # each car's extent: boundaries midway between neighbouring carbodies, the car's name on top
    xc = [b.position[0] for b in assembly.bodies if b.kind == CARBODY]
    for a, b in zip(xc[:-1], xc[1:]):
        ax.axvline(0.5 * (a + b), color="0.5", ls=":", lw=1.0)
    for k, x in enumerate(xc, start=1):
        ax.text(x, 1.02, f"c{k}", transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=9)
    ax.set_xlabel("x along the train (m), front to the right")
    ax.set_ylabel(f"lateral amplitude / |{ref}.y|")
    ax.grid(True, alpha=0.3)
    ax.set_ylim(-1.05, 1.6)  # the legend above the unit amplitudes, off the data
    ax.legend(fontsize=7, ncol=3, loc="upper center")
    # the bars under their cars (front to the right, as above)
    width = 0.6 * (min(abs(np.diff(xc))) if len(xc) > 1 else 20.0)
    bx.bar(xc[:len(energy.cars)], [s for _, s in energy.cars], width=width, color="tab:gray")
    bx.set_xticks(xc[:len(energy.cars)], [c for c, _ in energy.cars])
    bx.set_xlim(ax.get_xlim())
    bx.axhline(LOCALIZED, color="tab:red", ls="--", lw=1.0, label=f"localized above {LOCALIZED:g}")
    bx.set_ylim(0.0, 1.0)
    bx.set_ylabel("share of kinetic energy")
    bx.set_xlabel("car (c1 leading, at the right)")
    bx.legend(fontsize=8, loc="upper right")
    where = f"localized on {energy.largest_car[0]}" if energy.localized else "spread along the train"
    f = abs(energy.eigenvalue.imag) / (2.0 * math.pi)
    fig.suptitle(f"{title}\n{energy.label}, {where}; f = {f:.3f} Hz", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


__all__ = ["plot_trainset_mode"]
