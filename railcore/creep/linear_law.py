"""Kalker's linear creep law in thesis notation.

Forces of the rail on the wheel in the contact frame (t_x rolling direction,
t_y lateral tangent, n normal), for creepages xi_x, xi_y and spin phi_sp (1/m):

    F_x = -f33 xi_x
    F_y = -f11 xi_y - f12 phi_sp
    M_z = +f12 xi_y - f22 phi_sp

(Kalker 1967; Garg & Dukkipati, "Dynamics of Railway Vehicle Systems", 1984,
ch. 5; ``docs/references.md``, Garg & Dukkipati). The creepages are the relative velocity of the
wheel's material point at the contact with respect to the rail, divided by V.

The law itself is :func:`railcore.contact_law.creep_forces` (the one per-contact law of every
model path); this is its array-capable form on a :class:`CreepCoefficients`.
"""

from __future__ import annotations

from railcore.contact_law import LINEAR, creep_forces
from railcore.creep.coefficients import CreepCoefficients


def linear_creep_forces(c: CreepCoefficients, xi_x, xi_y, phi_sp):
    """Linear creep forces (N) and spin moment (N m) for the given creepages.

    Parameters
    ----------
    c : CreepCoefficients
        f11 (N), f12 (N m), f22 (N m^2), f33 (N).
    xi_x, xi_y : float or complex
        Longitudinal and lateral creepage, -.
    phi_sp : float or complex
        Spin creepage, 1/m.

    Returns
    -------
    F_x, F_y, M_z
    """
    return creep_forces(c.f11, c.f12, c.f22, c.f33, xi_x, xi_y, phi_sp, 0.0, 0.0, LINEAR)
