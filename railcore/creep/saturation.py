"""Creep-force saturation laws applied to the linear Kalker forces.

Every law is a pure function ``law(F_x, F_y, M_z, normal_load, mu) -> (F_x, F_y, M_z)``: it takes
the *linear* creep forces (N) and spin moment (N m) of :func:`railcore.creep.linear_law.
linear_creep_forces` (thesis notation, contact frame), the normal load N (N, >= 0) and the
friction coefficient mu (>= 0), and returns the saturated ones.  Inputs may be floats, complex
numbers or numpy arrays (element-wise).  :data:`SATURATION_LAWS` maps names to laws;
:func:`get_saturation_law` looks one up.

Cubic saturation (Vermeulen & Johnson 1964, with the linear forces; docs/references.md, Johnson-Vermeulen)
---------------------------------------------------------------------------------------------------------
With the resultant of the linear tangential force F_L = sqrt(F_x^2 + F_y^2) and u = F_L/(mu N):

    F = F_lin (1 - u/3 + u^2/27)       u < 3
    F = F_lin mu N / F_L               u >= 3

i.e. the resultant is mu N (u - u^2/3 + u^3/27) = mu N (1 - (1 - u/3)^3) below u = 3 and mu N above;
the direction of the tangential force is the linear one.  Properties (tested): linear for u -> 0
(slope 1), value mu N and zero slope *and* zero curvature at u = 3 (C2 there: the first
non-matching derivative is the third), and at the origin C1 but not C2 (the term -u/3 makes the
force depend on |F_lin|: matters for continuation).

* ``"johnson_vermeulen"``: the cubic law on (F_x, F_y).  Vermeulen & Johnson's theory has no
  spin: **M_z is returned unchanged**.  As used for the Cooperrider bogie, pass the linear forces
  without the spin contribution (F_y = -f11 xi_y) and M_z = 0.
* ``"shen_hedrick_elkins"``: Shen, Hedrick & Elkins (1983, "A comparison of alternative creep
  force models for rail vehicle dynamic analysis", Proc. 8th IAVSD Symposium, VSD 12 suppl.)
  apply the same cubic saturation of the resultant to Kalker's linear forces *including the spin
  contribution* (F_y = -f11 xi_y - f12 phi_sp) and scale the forces by
  epsilon = F_saturated / F_L.  Choice made here: **M_z is scaled by the same epsilon**, so that
  a saturated contact cannot carry an unbounded spin moment.  (Shen et al.'s paper was not
  available here to confirm their treatment of M_z; the choice is ours and is stated so.)
* ``"linear"``: no saturation (returns the inputs).

With linear forces as input, the two cubic laws differ only in M_z; the difference that matters is
which linear forces the caller passes in (with or without the spin part of F_y).

Polach (2005) is **not** implemented: its formulas (and the dry/wet parameter sets listed as
unverified in docs/references.md) could not be checked against an accessible source here, and it
needs the creepages, slip velocity and contact ellipse, which this ``(F_x, F_y, M_z, N, mu)``
signature does not carry.

Complex-step safety
-------------------
The resultant is computed as ``sqrt(F_x^2 + F_y^2)`` (analytic), not ``abs``, so a complex step
``F + i h v`` gives the directional derivative to O(h^2) (tested against central differences),
including at F_lin = 0 (where sqrt(-h^2 |v|^2) = i h |v| and the Jacobian is the identity).  The
branch u < 3 / u >= 3 is chosen on Re(u): a complex step that straddles u = 3 is still correct to
O(h^2) because value, slope and curvature match there.  The normal load and mu may carry a
complex step too.  Not differentiable, hence not complex-step safe: Shen-Hedrick-Elkins' scaled
spin moment ``epsilon M_z`` at F_lin = 0 with M_z != 0 (epsilon = 1 - F_L/(3 mu N) has a cone
kink there; the complex step returns the one-sided directional derivative -M_z |v|/(3 mu N),
a central difference 0: tested).  The forces themselves are C1 there (Jacobian = identity).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from railcore import contact_law as _law

__all__ = [
    "SATURATION_LAWS",
    "SaturationLaw",
    "get_saturation_law",
    "johnson_vermeulen",
    "linear",
    "saturation_factor",
    "shen_hedrick_elkins",
]

SaturationLaw = Callable[..., tuple]


def _check_load(normal_load, mu) -> None:
    n = np.real(np.asarray(normal_load))
    m = np.real(np.asarray(mu))
    if not (np.all(np.isfinite(n)) and np.all(n >= 0.0)):
        raise ValueError(f"normal_load must be finite and >= 0 [N], got {normal_load!r}")
    if not (np.all(np.isfinite(m)) and np.all(m >= 0.0)):
        raise ValueError(f"mu (friction coefficient) must be finite and >= 0, got {mu!r}")


def _elementwise(law_id, F_x, F_y, M_z, normal_load, mu):
    """The one law's saturation (:func:`railcore.contact_law.saturate`),
    element by element over the broadcast inputs; scalars for scalar inputs."""
    _check_load(normal_load, mu)
    args = np.broadcast_arrays(*(np.asarray(a) for a in (F_x, F_y, M_z, normal_load, mu)))
    dtype = np.result_type(*args, float)
    out = np.empty((3,) + args[0].shape, dtype=dtype)
    for idx in np.ndindex(args[0].shape):
        Fx, Fy, Mz, N, m = (a[idx] for a in args)
        out[(0,) + idx], out[(1,) + idx], out[(2,) + idx] = _law.saturate(Fx, Fy, Mz, N, m, law_id)
    if out.ndim == 1:
        return out[0][()], out[1][()], out[2][()]
    return out[0], out[1], out[2]


def saturation_factor(F_x, F_y, normal_load, mu):
    """epsilon = F_saturated / F_L of the cubic law, for the resultant of (F_x, F_y).

    epsilon = 1 - u/3 + u^2/27 for Re(u) < 3, 1/u for Re(u) >= 3, with u = F_L / (mu N);
    epsilon = 1 at F_L = 0 and 0 when mu N = 0 (no adhesion) with F_L > 0
    (:func:`railcore.contact_law.saturation_factor`, element by element).
    """
    _check_load(normal_load, mu)
    args = np.broadcast_arrays(*(np.asarray(a) for a in (F_x, F_y, normal_load, mu)))
    eps = np.empty(args[0].shape, dtype=np.result_type(*args, float))
    for idx in np.ndindex(eps.shape):
        Fx, Fy, N, m = (a[idx] for a in args)
        eps[idx] = _law.saturation_factor(np.sqrt(Fx * Fx + Fy * Fy), m * N)
    if eps.ndim == 0:
        eps = eps[()]
    return eps


def linear(F_x, F_y, M_z, normal_load, mu):
    """No saturation: returns ``(F_x, F_y, M_z)`` unchanged (``normal_load``, ``mu`` checked)."""
    _check_load(normal_load, mu)
    return F_x, F_y, M_z


def johnson_vermeulen(F_x, F_y, M_z, normal_load, mu):
    """Cubic (Vermeulen-Johnson) saturation of (F_x, F_y); M_z returned unchanged (no spin in the
    theory: pass M_z = 0 and the spin-free linear forces, as for the Cooperrider bogie)."""
    return _elementwise(_law.JOHNSON_VERMEULEN, F_x, F_y, M_z, normal_load, mu)


def shen_hedrick_elkins(F_x, F_y, M_z, normal_load, mu):
    """Shen-Hedrick-Elkins: the linear Kalker forces (spin included in F_y) and, by the choice
    documented in the module, the spin moment M_z, all scaled by the cubic-law factor epsilon."""
    return _elementwise(_law.SHEN_HEDRICK_ELKINS, F_x, F_y, M_z, normal_load, mu)


SATURATION_LAWS: dict[str, SaturationLaw] = {
    "linear": linear,
    "johnson_vermeulen": johnson_vermeulen,
    "shen_hedrick_elkins": shen_hedrick_elkins,
}


def get_saturation_law(name: str) -> SaturationLaw:
    """The law registered under ``name`` (see :data:`SATURATION_LAWS`); ``ValueError`` otherwise."""
    try:
        return SATURATION_LAWS[name]
    except (KeyError, TypeError):
        known = ", ".join(sorted(SATURATION_LAWS))
        raise ValueError(f"unknown creep saturation law {name!r}; known: {known} "
                         "(Polach is not implemented: see railcore.creep.saturation)") from None
