"""Creep coefficients that follow the contact, on the native model's contact table.

:func:`railcore.creep.contact_coefficients.contact_creep_table` at the static load N_0 = W / (2 cos
delta_0) on the linkage's own (refined) table, interpolated like the contact functions (cubic
splines between the jumps, :func:`railcore.geometry.table_splines.piecewise_splines`),
and scaled to the contact's normal load by (H1). Where the ellipse is more elongated than
Kalker's C33 table (the flange flank of S1002, a/b ~ 20), f22 is taken at the table's edge ratio
and the entries are listed in ``clamped``.
"""

from __future__ import annotations

import numpy as np

from railcore.contact_loads import static_normal_load
from railcore.creep.contact_coefficients import coefficients_at_load, contact_creep_table
from railcore.errors import ModelError
from railcore.geometry.table_splines import piecewise_splines, segment_of


class TabulatedCreepCoefficients:
    """f11, f12, f22, f33 of each side along the table, at the reference load ``N_ref``.

    Columns of the splines: (f11, f12, f22, f33) left, then right.
    """

    def __init__(self, case, table):
        creep = case.creep
        if creep.material is None:
            raise ModelError(f"case {case.name!r}: creep coefficients that follow the contact need the "
                             "[material] table (Hertz), not given f11 .. f33")
        self.N_ref = static_normal_load(case.wheelset)
        result = contact_creep_table(table, creep.material, self.N_ref, creep.reduction, c33_beyond_table="clamp")
        #: entries (y, side) whose f22 is Kalker's at the edge of his C33 table (flange flank)
        self.clamped = result.clamped
        self.segments = piecewise_splines(table, result.f.reshape(result.f.shape[0], 8))

    def reference(self, y: float, side: int) -> np.ndarray:
        """(f11, f12, f22, f33) of side +1 (left) or -1 (right) at y, at the reference load."""
        seg = segment_of(self.segments, y)
        vals = seg.values(float(y), 0)
        return vals[:4] if side > 0 else vals[4:]

    def at(self, y: float, side: int, normal_load: float):
        """CreepCoefficients of that contact at its normal load (H1)."""
        return coefficients_at_load(self.reference(y, side), normal_load, self.N_ref)


__all__ = ["TabulatedCreepCoefficients"]
