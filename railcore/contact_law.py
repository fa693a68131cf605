"""The per-contact wheel-rail law, written once: creepages -> Kalker's linear creep forces ->
saturation -> the contact's wrench on the wheelset.

Every model path evaluates one contact with these functions: the native reference equations
(:mod:`native_model.wheelset.equations_of_motion`), the compiled kernel
(:mod:`native_model.wheelset.compiled_kernels` compiles these very functions with numba), the
Exudyn Python user functions (:mod:`exudyn_models.wheelset`, ``profile_contact``,
``pose_contact``) and the array laws of :mod:`railcore.creep.linear_law` and
:mod:`railcore.creep.saturation`. The Exudyn *symbolic* user function cannot call Python; it is
held to these functions entry by entry (``tests/test_contact_law.py``). Equations and sources:
``docs/contact_law.md``.

For one contact with the frame (t_x rolling direction, t_y lateral tangent, n normal, rail ->
wheel), the velocity v of the wheel's material point at the contact relative to the rail, the
wheel's angular velocity omega and the forward speed V (thesis notation, ``docs/references.md``,
Kalker; Garg & Dukkipati; Johnson-Vermeulen; Shen-Hedrick-Elkins):

    xi_x = v . t_x / V,   xi_y = v . t_y / V,   phi_sp = omega . n_sp / V              (L1)
    F_x = -f33 xi_x,  F_y = -f11 xi_y - f12 phi_sp,  M_z = f12 xi_y - f22 phi_sp       (L2)
    u = sqrt(F_x^2 + F_y^2) / (mu N),
    eps = 1 - u/3 + u^2/27 (u < 3),  1/u (u >= 3);  mu N <= 0: eps = 1 if F = 0 else 0  (L3)
    JV:  (eps F_x, eps F_y, M_z);   SHE: (eps F_x, eps F_y, eps M_z)
    force = N n + F_x t_x + F_y t_y,   moment about G = r x force + M_z n             (L4)

(n_sp = n in exact kinematics; the textbook linkage passes its own spin direction.)

Written for numba: plain scalar arithmetic, 3-vectors indexed element by element, the law chosen
by an integer (:data:`LAW_IDS`), no Python objects, and nothing called outside this file (the
compiled kernel's on-disk cache is stamped with this file's hash:
:data:`native_model.wheelset.compiled_kernels.CONTACT_LAW_SHA256`). The same functions take
Python floats, numpy scalars or complex numbers (complex-step derivatives: the square root is
``np.sqrt``, analytic on the principal branch, and every branch is chosen on the real part), and
(linear law only) numpy arrays.
"""

from __future__ import annotations

import numpy as np

__all__ = ["JOHNSON_VERMEULEN", "LAW_IDS", "LINEAR", "SHEN_HEDRICK_ELKINS", "contact_wrench",
           "creep_forces", "creepages", "saturate", "saturation_factor"]

#: saturation law codes
LINEAR, JOHNSON_VERMEULEN, SHEN_HEDRICK_ELKINS = 0, 1, 2
#: saturation law names (railcore.creep.saturation.SATURATION_LAWS) -> codes
LAW_IDS = {"linear": LINEAR, "johnson_vermeulen": JOHNSON_VERMEULEN, "shen_hedrick_elkins": SHEN_HEDRICK_ELKINS}


def creepages(v, omega, t_x, t_y, n_spin, V):
    """(L1): xi_x, xi_y (-) and phi_sp (1/m) from the wheel's material velocity ``v`` at the
    contact relative to the rail (m/s), its angular velocity ``omega`` (rad/s), the contact
    tangents ``t_x``, ``t_y``, the spin direction ``n_spin`` (3-vectors) and the speed ``V``."""
    xi_x = (v[0] * t_x[0] + v[1] * t_x[1] + v[2] * t_x[2]) / V
    xi_y = (v[0] * t_y[0] + v[1] * t_y[1] + v[2] * t_y[2]) / V
    phi_sp = (omega[0] * n_spin[0] + omega[1] * n_spin[1] + omega[2] * n_spin[2]) / V
    return xi_x, xi_y, phi_sp


def saturation_factor(F_L, mu_N):
    """(L3): the cubic law's eps = F_saturated / F_L for the linear resultant ``F_L`` (N) and the
    adhesion limit ``mu_N`` = mu N (N)."""
    if mu_N.real <= 0.0:
        return 1.0 if F_L.real == 0.0 else 0.0
    u = F_L / mu_N
    if u.real < 3.0:
        return 1.0 - u / 3.0 + u * u / 27.0
    return 1.0 / u


def saturate(F_x, F_y, M_z, normal_load, mu, law):
    """(L3) on the linear forces: the saturated (F_x, F_y, M_z) of law code ``law``
    (:data:`LAW_IDS`; Johnson-Vermeulen keeps M_z, Shen-Hedrick-Elkins scales it by eps)."""
    if law == LINEAR:
        return F_x, F_y, M_z
    eps = saturation_factor(np.sqrt(F_x * F_x + F_y * F_y), mu * normal_load)
    if law == SHEN_HEDRICK_ELKINS:
        return eps * F_x, eps * F_y, eps * M_z
    return eps * F_x, eps * F_y, M_z


def creep_forces(f11, f12, f22, f33, xi_x, xi_y, phi_sp, normal_load, mu, law):
    """(L2) and (L3): the creep forces F_x, F_y (N) and spin moment M_z (N m) of the rail on the
    wheel in the contact frame.

    ``f11`` lateral (N), ``f12`` lateral/spin (N m), ``f22`` spin (N m^2), ``f33`` longitudinal
    (N) creep coefficients (thesis notation); the creepages; the contact's normal load (N, >= 0;
    unused by the linear law) and friction coefficient; ``law`` a code of :data:`LAW_IDS`.
    """
    F_x = -f33 * xi_x
    F_y = -f11 * xi_y - f12 * phi_sp
    M_z = f12 * xi_y - f22 * phi_sp
    return saturate(F_x, F_y, M_z, normal_load, mu, law)


def contact_wrench(arm, t_x, t_y, normal, normal_force, F_x, F_y, M_z):
    """(L4): the force (N) of the rail on the wheel and its moment (N m) about the point from which
    ``arm`` (m) reaches the contact, as two 3-vectors. ``normal_force`` N along ``normal`` (0 where
    the normal load is a constraint reaction, as in the native model)."""
    f0 = normal_force * normal[0] + F_x * t_x[0] + F_y * t_y[0]
    f1 = normal_force * normal[1] + F_x * t_x[1] + F_y * t_y[1]
    f2 = normal_force * normal[2] + F_x * t_x[2] + F_y * t_y[2]
    force = np.array([f0, f1, f2])
    moment = np.array([arm[1] * f2 - arm[2] * f1 + M_z * normal[0],
                       arm[2] * f0 - arm[0] * f2 + M_z * normal[1],
                       arm[0] * f1 - arm[1] * f0 + M_z * normal[2]])
    return force, moment
