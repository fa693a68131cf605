"""Creep coefficients.

Beware the index clash: Kalker's C11/C22/C23/C33 are longitudinal/lateral/lateral-spin/spin,
the thesis's f11/f12/f22/f33 are lateral/lateral-spin/spin/longitudinal (see
:mod:`railcore.creep.coefficients`).

- :mod:`railcore.creep.kalker`: Kalker's C11, C22, C23, C33 of the linear theory (with CONTACT's
  interpolation in Poisson's ratio), :func:`kalker_coefficients`;
- :mod:`railcore.creep.coefficients`: the thesis coefficients f11, f12, f22, f33 from Hertz and
  Kalker (:func:`creep_coefficients_from_hertz`, :func:`creep_coefficients_for_contact`),
  :class:`CreepCoefficients`;
- :mod:`railcore.creep.contact_coefficients`: coefficients that follow the contact (Hertz and
  Kalker at every contact-table entry and normal load);
- :mod:`railcore.creep.linear_law`: the linear creep forces; :mod:`railcore.creep.saturation`:
  their saturation (Johnson-Vermeulen, Shen-Hedrick-Elkins).

Units: f11, f33 in N, f12 in N m, f22 in N m^2.
"""

from railcore.creep.coefficients import (
    CreepCoefficients,
    creep_coefficients_for_contact,
    creep_coefficients_from_hertz,
)
from railcore.creep.kalker import KalkerCoefficients, kalker_C33, kalker_coefficients, kalker_table

__all__ = [
    "CreepCoefficients",
    "KalkerCoefficients",
    "creep_coefficients_for_contact",
    "creep_coefficients_from_hertz",
    "kalker_C33",
    "kalker_coefficients",
    "kalker_table",
]
