"""How the contact forces beyond linear creep are modelled: saturation and flange.

Formulation-neutral options read by both models: the creep saturation law applied
to the linear Kalker forces (:mod:`railcore.creep.saturation`), the friction
coefficient, and an optional dead-band flange spring (:mod:`railcore.flange`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from railcore.creep.contact_coefficients import CREEP_COEFFICIENT_MODES
from railcore.creep.saturation import SATURATION_LAWS, get_saturation_law
from railcore.flange import FlangeContact


@dataclass(frozen=True)
class ContactForceModel:
    """Nonlinear contact-force options.

    Attributes
    ----------
    saturation : str
        A name in :data:`railcore.creep.saturation.SATURATION_LAWS` ("linear": none).
    mu : float
        Friction coefficient (used by the saturation laws), > 0.
    flange : FlangeContact or None
        Dead-band flange spring acting laterally on the wheelset, or None.
    creep_coefficients : str
        ``"frozen"``: the case's creep coefficients (the centred contact at the static load) at
        every contact and instant; ``"hertz"``: Hertz and Kalker at each contact's own curvatures
        (from the contact table) and its own normal load, the exact twin
        (:mod:`railcore.creep.contact_coefficients`; profile cases with ``[material]`` only).
    """

    saturation: str = "linear"
    mu: float = 0.3
    flange: FlangeContact | None = None
    creep_coefficients: str = "frozen"

    def __post_init__(self):
        if self.saturation not in SATURATION_LAWS:
            raise ValueError(f"saturation: got {self.saturation!r}, expected one of {sorted(SATURATION_LAWS)}")
        if self.creep_coefficients not in CREEP_COEFFICIENT_MODES:
            raise ValueError(f"creep_coefficients: got {self.creep_coefficients!r}, expected one of "
                             f"{list(CREEP_COEFFICIENT_MODES)}")
        if not (math.isfinite(self.mu) and self.mu > 0.0):
            raise ValueError(f"mu: got {self.mu!r}, expected a finite number > 0")

    @property
    def law(self):
        """The saturation function (F_x, F_y, M_z, N, mu) -> (F_x, F_y, M_z)."""
        return get_saturation_law(self.saturation)

    @property
    def needs_normal_loads(self) -> bool:
        """The creep forces depend on the normal loads (saturation, or load-dependent coefficients)."""
        return self.saturation != "linear" or self.creep_coefficients == "hertz"
