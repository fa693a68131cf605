"""The Exudyn wheelset as a :class:`railcore.nonlinear_speed.Simulator` (constant speed).

Each run builds the model at the speed asked for and integrates it with Exudyn's
generalized-alpha from the lateral disturbance y0 on the contact manifold. A speed ramp or a
continuation from a previous run's final state is not offered (the model is rebuilt per
run): the ramp-down method needs the native simulator. The fingerprint that keys the resume
store hashes the case, the contact and contact-force models, the step and, for profile cases,
the profile files' bytes.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from railcore.contact_model import ContactForceModel
from railcore.errors import ModelError, SimulationError
from railcore.nonlinear_speed import History, SimulationFailure
from railcore.parameters import WheelRailProfiles

from exudyn_models.wheelset import ContactSettings, check_case, simulate


@dataclass(frozen=True, eq=False)
class ExudynSimulator:
    """Constant-speed Exudyn runs for the nonlinear critical-speed search."""

    case: object
    contact: ContactSettings
    forces: ContactForceModel
    step: float
    output_period: float
    user_functions: str
    fingerprint: str
    #: largest initial lateral disturbance, m (as for the native simulator)
    max_disturbance: float = 0.02

    def simulate(self, V, y0, t_end, *, ramp=None):
        if ramp is not None or isinstance(y0, History):
            raise ModelError("the Exudyn simulator runs at constant speed from a lateral disturbance only; "
                             "use the native model for the ramp-down method")
        try:
            r = simulate(self.case, float(V), float(y0), float(t_end), self.contact, step=self.step,
                         output_period=self.output_period, user_functions=self.user_functions,
                         forces=self.forces)
        except SimulationError as exc:
            raise SimulationFailure(str(exc), float(V), None) from None
        if not np.all(np.isfinite(r.y)):
            raise SimulationFailure(f"Exudyn run at V = {V:g} m/s produced non-finite y", float(V), None)
        return History(t=np.asarray(r.t), y=np.asarray(r.y), speed=np.full(np.shape(r.t), float(V)),
                       final_state=None, stopped=False, stats=dict(r.stats))


def exudyn_simulator(case, forces: ContactForceModel, *, contact: ContactSettings | None = None,
                     step: float | None = None, output_period: float = 2e-3,
                     user_functions: str = "python") -> ExudynSimulator:
    """An :class:`ExudynSimulator` for ``case`` with the nonlinear contact forces ``forces``.

    Default step: 0.5 ms for conical treads (the y history within NRMS 1e-3 of a 0.1 ms reference
    over 10 s), 0.25 ms for tabulated profiles, whose contact jumps the fixed step crosses without
    locating them (S1002 at 1.1 V_nl: limit-cycle amplitude +1.8 % at 0.5 ms, -0.28 % at 0.25 ms
    against 0.1 ms; benchmarks/README.md).
    """
    check_case(case, allow_profiles=True)
    if step is None:
        step = 5e-4 if case.wheelset.is_conical else 2.5e-4
    contact = ContactSettings() if contact is None else contact
    parts = [repr((case, forces, contact, step, output_period, user_functions))]
    profile = case.wheelset.profile
    if isinstance(profile, WheelRailProfiles):
        parts += [hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in (profile.wheel_path, profile.rail_path)]
    fp = "exudyn:" + hashlib.sha256("|".join(parts).encode()).hexdigest()[:16]
    if isinstance(profile, WheelRailProfiles):  # disturbances within the contact table's range
        y = np.asarray(profile.y_values)
        return ExudynSimulator(case, contact, forces, step, output_period, user_functions, fp,
                               max_disturbance=float(min(-y[0], y[-1])))
    return ExudynSimulator(case, contact, forces, step, output_period, user_functions, fp)
