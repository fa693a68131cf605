"""Hertz theory of elliptic point contact, for wheel-rail contact (:mod:`railcore.contact.hertz`).

:func:`hertz_contact` gives the contact ellipse (:class:`HertzContact`: semi-axes, approach,
maximum pressure) for a normal load, the half curvature sums of :func:`principal_curvature_sums`
and the materials of :class:`ElasticMaterials`; :func:`hertz_coefficients` are Hertz's m and n
from complete elliptic integrals. SI units. The contact *geometry* (where the wheel touches the rail) is in
:mod:`railcore.geometry`.
"""

from railcore.contact.hertz import (
    ElasticMaterials,
    HertzContact,
    hertz_axis_ratio,
    hertz_coefficients,
    hertz_contact,
    principal_curvature_sums,
)

__all__ = [
    "ElasticMaterials",
    "HertzContact",
    "hertz_axis_ratio",
    "hertz_coefficients",
    "hertz_contact",
    "principal_curvature_sums",
]
