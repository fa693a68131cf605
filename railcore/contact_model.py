"""How the contact forces beyond linear creep are modelled: saturation and flange.

Formulation-neutral options read by both models: the creep saturation law applied
to the linear Kalker forces (:mod:`railcore.creep.saturation`), the friction
coefficient, and an optional dead-band flange spring (:mod:`railcore.flange`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from railcore.contact_law import LAW_IDS, LINEAR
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

    def to_dict(self) -> dict:
        """The options as plain JSON values (SI: mu -, flange clearance m, stiffness N/m)."""
        flange = None if self.flange is None else {
            "clearance_m": self.flange.clearance, "stiffness_N_per_m": self.flange.stiffness,
            "smoothing_width_m": self.flange.smoothing_width}
        return {"saturation": self.saturation, "mu": self.mu, "flange": flange,
                "creep_coefficients": self.creep_coefficients}

    def describe(self, flange_in_table: bool = False) -> str:
        """One readable line, e.g. "creep saturation Shen-Hedrick-Elkins, mu 0.3, no flange spring
        (flange in the contact table), creep coefficients frozen".

        ``flange_in_table``: the case's contact table carries the flange (real profiles), so the
        absence of a flange spring is not an absence of the flange.
        """
        law = _SATURATION_NAMES.get(self.saturation, self.saturation)
        creep = "linear creep (no saturation)" if self.saturation == "linear" else f"creep saturation {law}"
        if self.flange is None:
            flange = "no flange spring" + (" (flange in the contact table)" if flange_in_table else "")
        else:
            f = self.flange
            smooth = "" if f.smoothing_width == 0.0 else f", smoothed over {f.smoothing_width * 1e3:g} mm"
            flange = (f"dead-band flange spring (clearance {f.clearance * 1e3:g} mm, "
                      f"{f.stiffness / 1e6:g} MN/m{smooth})")
        coeffs = {"frozen": "creep coefficients frozen",
                  "hertz": "creep coefficients following the contact (Hertz + Kalker)"}.get(
                      self.creep_coefficients, f"creep coefficients {self.creep_coefficients}")
        mu = "" if self.saturation == "linear" else f", mu {self.mu:g}"  # only the saturation laws use it
        return f"{creep}{mu}, {flange}, {coeffs}"

    @property
    def law(self):
        """The saturation function (F_x, F_y, M_z, N, mu) -> (F_x, F_y, M_z)."""
        return get_saturation_law(self.saturation)

    @property
    def needs_normal_loads(self) -> bool:
        """The creep forces depend on the normal loads (saturation, or load-dependent coefficients)."""
        return self.saturation != "linear" or self.creep_coefficients == "hertz"


def law_of(forces: ContactForceModel | None) -> tuple[int, float]:
    """(saturation law code of :mod:`railcore.contact_law`, mu) for ``forces``; None: linear."""
    if forces is None:
        return LINEAR, 0.0
    return LAW_IDS[forces.saturation], float(forces.mu)


#: Names of the saturation laws as written in the literature.
_SATURATION_NAMES = {"johnson_vermeulen": "Johnson-Vermeulen", "shen_hedrick_elkins": "Shen-Hedrick-Elkins"}
