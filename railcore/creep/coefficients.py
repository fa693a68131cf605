"""Linear creep coefficients in the **thesis** notation, from Hertz + Kalker.

WARNING: index clash between the thesis and Kalker.

* thesis (this module, :class:`CreepCoefficients`): f11 lateral [N], f12 lateral/spin [N m],
  f22 spin [N m^2], f33 longitudinal [N];
* Kalker (:mod:`railcore.creep.kalker`): C11 longitudinal, C22 lateral, C23 lateral/spin,
  C33 spin.

With G the combined shear modulus and a_e (rolling direction), b_e (lateral) the semi-axes
(``docs/references.md``, Kalker):

    f33 = G a_e b_e C11          (longitudinal)
    f11 = G a_e b_e C22          (lateral)
    f12 = G (a_e b_e)^1.5 C23    (lateral/spin)
    f22 = G (a_e b_e)^2 C33      (spin)

Force laws in the contact frame: F_x = -f33 xi_x, F_y = -f11 xi_y - f12 phi_sp,
M_z = f12 xi_y - f22 phi_sp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from railcore.contact.hertz import ElasticMaterials, HertzContact, hertz_contact
from railcore.creep.kalker import kalker_C33, kalker_coefficients

__all__ = [
    "CreepCoefficients",
    "creep_coefficients_from_hertz",
    "creep_coefficients_for_contact",
]


@dataclass(frozen=True)
class CreepCoefficients:
    """Thesis notation: ``f11`` lateral [N], ``f12`` lateral/spin [N m], ``f22`` spin [N m^2]
    (None if C33 was not available and not required), ``f33`` longitudinal [N]."""

    f11: float
    f12: float
    f22: float | None
    f33: float

    def scaled(self, factor: float) -> "CreepCoefficients":
        """All four coefficients multiplied by a creep reduction factor ``factor >= 0``."""
        try:
            k = float(factor)
        except (TypeError, ValueError):
            raise ValueError(f"factor must be a real number >= 0, got {factor!r}") from None
        if not (math.isfinite(k) and k >= 0.0):
            raise ValueError(f"factor (creep reduction factor) must be finite and >= 0, got {k!r}")
        return CreepCoefficients(
            f11=self.f11 * k,
            f12=self.f12 * k,
            f22=None if self.f22 is None else self.f22 * k,
            f33=self.f33 * k,
        )


def creep_coefficients_from_hertz(
    contact: HertzContact, G: float, nu: float, *, require_spin: bool = True
) -> CreepCoefficients:
    """Map Kalker's C11, C22, C23, C33 at the Hertz ellipse of ``contact`` to f11..f33.

    ``G`` combined shear modulus [Pa] (> 0), ``nu`` combined Poisson ratio in [0, 0.5]
    (:class:`~railcore.contact.hertz.ElasticMaterials` ``.G`` and ``.nu``).
    With ``require_spin=True`` (default) a ``ValueError`` is raised when C33 is not available
    (nu != 0.25, see :func:`railcore.creep.kalker.kalker_C33`); with ``False``, f22 is None.
    """
    if not isinstance(contact, HertzContact):
        raise ValueError(f"contact must be a HertzContact, got {type(contact).__name__}")
    try:
        Gf = float(G)
    except (TypeError, ValueError):
        raise ValueError(f"G must be a real number > 0 [Pa], got {G!r}") from None
    if not (math.isfinite(Gf) and Gf > 0.0):
        raise ValueError(f"G (combined shear modulus) must be finite and > 0 [Pa], got {Gf!r}")
    a, b = contact.a_e, contact.b_e
    kc = kalker_coefficients(a, b, nu)
    if kc.C33 is None and require_spin:
        kalker_C33(a, b, nu)  # raises the ValueError explaining why C33 is unavailable
    ab = a * b
    return CreepCoefficients(
        f11=Gf * ab * kc.C22,
        f12=Gf * ab**1.5 * kc.C23,
        f22=None if kc.C33 is None else Gf * ab**2 * kc.C33,
        f33=Gf * ab * kc.C11,
    )


def creep_coefficients_for_contact(
    normal_load: float,
    A: float,
    B: float,
    materials: ElasticMaterials,
    *,
    require_spin: bool = True,
) -> CreepCoefficients:
    """Hertz (:func:`~railcore.contact.hertz.hertz_contact`) + Kalker + mapping, using the
    combined ``materials.G`` and ``materials.nu``."""
    contact = hertz_contact(normal_load, A, B, materials)
    return creep_coefficients_from_hertz(contact, materials.G, materials.nu, require_spin=require_spin)
