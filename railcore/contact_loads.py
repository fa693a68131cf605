"""Static contact loads of the centred wheelset and the creep coefficients at them.

Normal load. At the centred run each contact carries N0 = W / (2 cos delta0)
from vertical equilibrium of the axle load W with the two tilted normals
(the small vertical components of the steady spin-creep forces are neglected
here; the native model reports the exact constrained normal loads, see
``native_model.wheelset.static``). The contact angle delta0 is

* conical treads on knife-edge rails: atan(gamma);
* real profiles (``WheelRailProfiles``): the contact angle of the centred
  wheelset from the contact table at y = 0 (``WheelRailProfiles.contact_angle``).

Curvatures for Hertz (half sums of principal curvatures, ``railcore.contact.hertz``;
a concave radius counts negative, as in ``principal_curvature_sums``):

* conical: rolling direction A = cos(delta0) / (2 r_0) (wheel; the rail is
  straight), lateral B = 1 / (2 R_r) (rail crown, ``material.R_r``; a cone is
  straight across);
* profiles, from the table entry at y = 0: A = kappa_roll / 2 with kappa_roll =
  cos(delta_wheel) / r the wheel's rolling-direction curvature (Meusnier, the
  same as ``principal_curvature_sums``' cos(delta)/r; the rail is straight), and
  B = (kappa_wheel + kappa_rail) / 2 with the transverse profile curvatures in the
  Hertz sign convention of the contact tables (positive where the body is convex:
  ``Profile.convex_curvature``), i.e. exactly ``principal_curvature_sums``'
  1/2 (1/R_wy + 1/R_ry). ``material.R_r`` is not used (and not allowed).
"""

from __future__ import annotations

import math

from railcore.contact import ElasticMaterials
from railcore.creep import CreepCoefficients, creep_coefficients_for_contact
from railcore.creep.contact_coefficients import TabulatedCreepCoefficients, contact_creep_table
from railcore.errors import ModelError
from railcore.parameters import ConicalProfile, Material, Wheelset


def static_normal_load(wheelset: Wheelset) -> float:
    """Normal load per contact of the centred wheelset, N."""
    return wheelset.W / (2.0 * math.cos(wheelset.profile.contact_angle))


def hertz_curvature_sums(wheelset: Wheelset, material: Material) -> tuple[float, float]:
    """Half sums (A, B) of the principal curvatures at the centred contact, 1/m (see the module docstring)."""
    profile = wheelset.profile
    if isinstance(profile, ConicalProfile):
        if material.R_r is None:
            raise ValueError("conical treads on knife-edge rails need the rail crown radius R_r for Hertz")
        A = math.cos(profile.contact_angle) / (2.0 * wheelset.r_0)
        B = 1.0 / (2.0 * material.R_r)
        return A, B
    c = profile.centred
    A = 0.25 * (c.left.kappa_wheel_rolling + c.right.kappa_wheel_rolling)
    B = 0.25 * (c.left.kappa_wheel + c.left.kappa_rail + c.right.kappa_wheel + c.right.kappa_rail)
    return A, B


def static_creep_coefficients(wheelset: Wheelset, material: Material) -> CreepCoefficients:
    """Kalker's linear creep coefficients at the static normal load (no reduction).

    Parameters
    ----------
    wheelset : Wheelset
        Provides W, r_0 and the profile pair (conicity, or the contact table).
    material : Material
        Elastic constants, and for conical cases the rail crown radius R_r.
    """
    A, B = hertz_curvature_sums(wheelset, material)
    materials = ElasticMaterials(E_w=material.E_w, nu_w=material.nu_w, E_r=material.E_r, nu_r=material.nu_r)
    return creep_coefficients_for_contact(static_normal_load(wheelset), A, B, materials)


def case_creep_coefficients(case, table) -> TabulatedCreepCoefficients:
    """The coefficients that follow the contact for a profile case on its (refined) contact table:
    Hertz and Kalker at the static load N_0 = W / (2 cos delta_0) (:func:`static_normal_load`), the
    case's creep reduction, C33 clamped at the edge of Kalker's table where the ellipse is more
    elongated (listed); see :mod:`railcore.creep.contact_coefficients`.

    Raises
    ------
    ModelError
        If the case gives f11 .. f33 instead of ``[material]`` (there is no Hertz to follow).
    """
    if case.creep.material is None:
        raise ModelError(f"case {case.name!r}: creep coefficients that follow the contact need the "
                         "[material] table (Hertz), not given f11 .. f33")
    result = contact_creep_table(table, case.creep.material, static_normal_load(case.wheelset),
                                 case.creep.reduction, c33_beyond_table="clamp")
    return TabulatedCreepCoefficients(table, result)
