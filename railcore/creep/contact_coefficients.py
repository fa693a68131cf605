"""Creep coefficients that follow the contact: Hertz and Kalker at every table entry and load.

The case's creep coefficients (``case.creep.coefficients``) are *frozen*: Hertz and Kalker at the
centred contact under the static load W / (2 cos delta0) (:mod:`railcore.contact_loads`). On real
profiles the contact curvatures change along y, drastically across a contact jump (S1002/UIC60:
the lateral curvature sum B runs from 0.15 to 64 1/m), and the normal load changes with the
motion. This module gives the exact twin: at each entry of a contact table, per side, the Hertz
ellipse from that entry's curvatures (A = kappa_roll / 2, B = (kappa_wheel + kappa_rail) / 2, the
convention of :func:`railcore.contact_loads.hertz_curvature_sums`) and Kalker's coefficients,
at a reference load N_ref; and the exact scaling to any other load N,

    f_ij(N) = f_ij(N_ref) (N / N_ref)^p_ij,   p = 2/3 (f11, f33), 1 (f12), 4/3 (f22),        (H1)

because at fixed curvatures the Hertz semi-axes grow as N^(1/3) with a fixed ratio a/b, so
Kalker's C_ij stay put and f11, f33 ~ G ab, f12 ~ G (ab)^1.5, f22 ~ G (ab)^2
(:func:`railcore.creep.coefficients.creep_coefficients_from_hertz`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railcore.contact import ElasticMaterials
from railcore.contact.hertz import hertz_contact
from railcore.creep.coefficients import CreepCoefficients, creep_coefficients_from_hertz
from railcore.creep.kalker import kalker_C33

#: the smallest min(a/b, b/a) of Kalker's C33 table
_C33_EDGE = 0.1

#: exponents p_ij of (H1), in the order (f11, f12, f22, f33)
LOAD_EXPONENTS = (2.0 / 3.0, 1.0, 4.0 / 3.0, 2.0 / 3.0)
#: choices of ContactForceModel.creep_coefficients
CREEP_COEFFICIENT_MODES = ("frozen", "hertz")


@dataclass(frozen=True)
class ContactCreepTable:
    """Result of :func:`contact_creep_table`.

    Attributes
    ----------
    f : ndarray (n_y, 2, 4)
        [entry, side (0 left, 1 right), (f11, f12, f22, f33)] at N_ref, in N, N m, N m^2, N.
    N_ref : float
        The reference load, N.
    clamped : tuple of (y, side)
        Entries whose ellipse is more elongated than Kalker's C33 table (min(a/b, b/a) < 0.1) and
        whose f22 was taken at the table's edge ratio 0.1 (``c33_beyond_table="clamp"``).
    """

    f: np.ndarray
    N_ref: float
    clamped: tuple = ()


def contact_creep_table(table, material, N_ref: float, reduction: float = 1.0, *,
                        c33_beyond_table: str = "error") -> ContactCreepTable:
    """Kalker's f11, f12, f22, f33 at every entry and side of a contact table, at the load N_ref.

    Parameters
    ----------
    table : railcore.geometry.profile_contact.ContactTable
    material : railcore.parameters.Material
        Elastic constants (E, nu of wheel and rail).
    N_ref : float
        Reference normal load, N (> 0).
    reduction : float
        Creep reduction factor applied to all four, as the case's.

    c33_beyond_table : {"error", "clamp"}
        Kalker's spin coefficient C33 is tabulated for min(a/b, b/a) >= 0.1 only and no asymptote
        is implemented (:func:`railcore.creep.kalker.kalker_C33`); on S1002/UIC60 the flange-flank
        contact (y beyond the 6.25 mm jump, contact angle ~70 deg) has a/b ~ 20. "error" raises,
        "clamp" takes C33 at the edge ratio there and lists those entries in ``clamped``
        (f11, f12, f33 stay exact: C11, C22, C23 have asymptotes).

    Returns
    -------
    ContactCreepTable

    Raises
    ------
    ValueError
        If an entry is not Hertzian (a curvature sum <= 0), naming y and the side; if C33 is
        not available for the material's Poisson ratio; or (``"error"``) beyond C33's table.
    """
    if c33_beyond_table not in ("error", "clamp"):
        raise ValueError(f"c33_beyond_table: got {c33_beyond_table!r}, expected 'error' or 'clamp'")
    if not (math.isfinite(N_ref) and N_ref > 0.0):
        raise ValueError(f"N_ref: got {N_ref!r}, expected a finite load > 0 N")
    materials = ElasticMaterials(E_w=material.E_w, nu_w=material.nu_w, E_r=material.E_r, nu_r=material.nu_r)
    y = np.asarray(table.y, float)
    out = np.empty((y.size, 2, 4))
    clamped = []
    for j, s in enumerate("lr"):
        A = 0.5 * np.asarray(getattr(table, f"kappa_roll_{s}"), float)
        B = 0.5 * (np.asarray(getattr(table, f"kappa_wheel_{s}"), float)
                   + np.asarray(getattr(table, f"kappa_rail_{s}"), float))
        for i in range(y.size):
            if not (A[i] > 0.0 and B[i] > 0.0):
                raise ValueError(f"contact table: the {'left' if j == 0 else 'right'} contact at y = "
                                 f"{y[i] * 1e3:.4f} mm is not Hertzian (A = {A[i]:.6g}, B = {B[i]:.6g} 1/m); "
                                 "creep coefficients that follow the contact need A, B > 0")
            contact = hertz_contact(N_ref, float(A[i]), float(B[i]), materials)
            c = creep_coefficients_from_hertz(contact, materials.G, materials.nu, require_spin=False)
            f22 = c.f22
            if f22 is None:
                ratio = contact.a_e / contact.b_e
                if c33_beyond_table == "error" or _C33_EDGE <= min(ratio, 1.0 / ratio):
                    kalker_C33(contact.a_e, contact.b_e, materials.nu)  # raises the reason
                edge = (_C33_EDGE, 1.0) if ratio < 1.0 else (1.0, _C33_EDGE)
                f22 = materials.G * (contact.a_e * contact.b_e) ** 2 * kalker_C33(*edge, materials.nu)
                clamped.append((float(y[i]), "left" if j == 0 else "right"))
            out[i, j] = (c.f11 * reduction, c.f12 * reduction, f22 * reduction, c.f33 * reduction)
    return ContactCreepTable(f=out, N_ref=float(N_ref), clamped=tuple(clamped))


class TabulatedCreepCoefficients:
    """The coefficients of a :class:`ContactCreepTable` along y, interpolated like the contact
    functions (cubic splines between the jumps, :mod:`railcore.geometry.table_splines`: both models
    evaluate the same splines), and scaled to a contact's normal load by (H1).

    Attributes
    ----------
    N_ref : float
        Reference load of the table, N.
    clamped : tuple of (y, side)
        Entries whose f22 is Kalker's at the edge of his C33 table.
    f : ndarray (n_y, 2, 4)
        The tabulated values (:attr:`ContactCreepTable.f`).
    segments : list of TableSegment
        Columns (f11, f12, f22, f33) left, then right.
    """

    def __init__(self, table, creep_table: ContactCreepTable):
        from railcore.geometry.table_splines import piecewise_splines

        self.N_ref = creep_table.N_ref
        self.clamped = creep_table.clamped
        self.f = creep_table.f
        self.segments = piecewise_splines(table, creep_table.f.reshape(creep_table.f.shape[0], 8))

    def reference(self, y: float, side: int) -> np.ndarray:
        """(f11, f12, f22, f33) of side +1 (left) or -1 (right) at y, at the reference load."""
        from railcore.geometry.table_splines import segment_of

        vals = segment_of(self.segments, y).values(float(y))
        return vals[:4] if side > 0 else vals[4:]

    def at(self, y: float, side: int, normal_load: float) -> CreepCoefficients:
        """The coefficients of that contact at its normal load (H1)."""
        return coefficients_at_load(self.reference(y, side), normal_load, self.N_ref)


def scaled_to_load(f_ref, N, N_ref: float):
    """(H1): the coefficients (f11, f12, f22, f33) at load N from those at N_ref (N >= 0; 0 at N = 0)."""
    r = np.maximum(np.asarray(N, float), 0.0) / N_ref
    return tuple(f * r ** p for f, p in zip(f_ref, LOAD_EXPONENTS))


def coefficients_at_load(f_ref, N, N_ref: float) -> CreepCoefficients:
    """:func:`scaled_to_load` as a :class:`CreepCoefficients`."""
    f11, f12, f22, f33 = (float(v) for v in scaled_to_load(f_ref, N, N_ref))
    return CreepCoefficients(f11=f11, f12=f12, f22=f22, f33=f33)


__all__ = ["CREEP_COEFFICIENT_MODES", "ContactCreepTable", "LOAD_EXPONENTS", "TabulatedCreepCoefficients",
           "coefficients_at_load", "contact_creep_table", "scaled_to_load"]
