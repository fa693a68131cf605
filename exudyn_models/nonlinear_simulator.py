"""The Exudyn wheelset and vehicle as :class:`railcore.nonlinear_speed.Simulator` (constant speed).

Each run builds the model at the speed asked for and integrates it with Exudyn's
generalized-alpha from the lateral disturbance y0 on the contact manifold. A speed ramp or a
continuation from a previous run's final state is not offered (the model is rebuilt per
run): the ramp-down method needs the native simulator. The fingerprint that keys the resume
store hashes the case, the contact and contact-force models, the step and, for profile cases,
the profile files' bytes.

Flange climb (:mod:`railcore.nonlinear_speed`, "Flange climb"), as on the native side: on a
contact table, a run that leaves the table at an end where the leading wheel's contact is on its
flange (Exudyn reports the table's range error from the contact user function, with the y it
was asked for); on cones with the dead-band flange spring, a run whose |y| passes
:func:`railcore.nonlinear_speed.flange_climb_limit` (found in the history: the fixed-step run is
not stopped there). Both raise ``SimulationFailure(kind="flange_climb")``.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from railcore.contact_model import ContactForceModel
from railcore.errors import ModelError, SimulationError
from railcore.nonlinear_speed import (History, SimulationFailure, _failure_time, flange_climb_limit,
                                      fraction_progress, table_flange_edges)
from railcore.parameters import WheelRailProfiles

from exudyn_models.wheelset import ContactSettings, check_case, newton_tolerance, simulate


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
    #: contact tables: whether leaving the table at its low / high end is a flange climb
    flange_edges: tuple[bool, bool] = (False, False)
    #: cones with a flange spring: |y| at which the wheel has climbed its flange, m (else None)
    climb_limit: float | None = None

    def _failure(self, exc, V):
        """SimulationError -> SimulationFailure, a flange climb when it left the table on a flange."""
        message, kind = str(exc), "numerical"
        m = _TABLE_EXIT.search(message)
        if m is not None:
            high = float(m.group(1)) > 0.0
            if self.flange_edges[int(high)]:
                kind = "flange_climb"
                message += f" with the {'left' if high else 'right'} wheel on its flange"
        return SimulationFailure(message, V, _failure_time(exc), kind=kind)

    def _run(self, V: float, y0: float, t_end: float, report):
        """(t, lateral history of the search, every lateral history for the climb test, stats)."""
        r = simulate(self.case, V, y0, t_end, self.contact, step=self.step, output_period=self.output_period,
                     user_functions=self.user_functions, forces=self.forces, progress=report)
        y = np.asarray(r.y)
        return np.asarray(r.t), y, (y,), r.stats

    def simulate(self, V, y0, t_end, *, ramp=None, progress=None):
        if ramp is not None or isinstance(y0, History):
            raise ModelError("the Exudyn simulator runs at constant speed from a lateral disturbance only; "
                             "use the native model for the ramp-down method")
        report = fraction_progress(progress, float(t_end), lambda t: float(V), y0)
        try:
            t, y, every, stats = self._run(float(V), float(y0), float(t_end), report)
        except SimulationError as exc:
            raise self._failure(exc, float(V)) from None
        if not np.all(np.isfinite(y)):
            raise SimulationFailure(f"Exudyn run at V = {V:g} m/s produced non-finite y", float(V), None)
        if self.climb_limit is not None:
            past = [np.nonzero(np.abs(h) > self.climb_limit)[0] for h in every]
            first = min((int(p[0]) for p in past if p.size), default=None)
            if first is not None:
                t_climb = float(t[first])
                raise SimulationFailure(f"Exudyn run at V = {V:g} m/s, t = {t_climb:.4f} s: |y| passed "
                                        f"{self.climb_limit * 1e3:.1f} mm, past the flange",
                                        float(V), t_climb, kind="flange_climb")
        return History(t=t, y=y, speed=np.full(np.shape(t), float(V)), final_state=None, stopped=False,
                       stats=dict(stats))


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
    climb = None if forces.flange is None or not case.wheelset.is_conical else flange_climb_limit(forces.flange)
    if step is None:
        step = 5e-4 if case.wheelset.is_conical else 2.5e-4
    contact = ContactSettings() if contact is None else contact
    parts = [repr((case, forces, contact, step, output_period, user_functions))]
    if climb is not None:  # runs past it are failures now, not results: part of the key
        parts.append(f"flange_climb_at={climb!r}")
    # the runs' Newton tolerance (exudyn_models.wheelset.newton_tolerance; 1e-5 N before it scaled)
    parts.append(f"newton_abs_tol={newton_tolerance(case)!r}")
    profile = case.wheelset.profile
    if isinstance(profile, WheelRailProfiles):
        parts += [hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in (profile.wheel_path, profile.rail_path)]
    fp = "exudyn:" + hashlib.sha256("|".join(parts).encode()).hexdigest()[:16]
    if isinstance(profile, WheelRailProfiles):  # disturbances within the contact table's range
        y = np.asarray(profile.y_values)
        return ExudynSimulator(case, contact, forces, step, output_period, user_functions, fp,
                               max_disturbance=float(min(-y[0], y[-1])),
                               flange_edges=table_flange_edges(profile.table()))
    if climb is not None:
        return ExudynSimulator(case, contact, forces, step, output_period, user_functions, fp,
                               max_disturbance=min(0.02, climb), climb_limit=climb)
    return ExudynSimulator(case, contact, forces, step, output_period, user_functions, fp)


@dataclass(frozen=True, eq=False)
class ExudynVehicleSimulator(ExudynSimulator):
    """Constant-speed Exudyn runs of a bogie or car (:func:`exudyn_models.vehicle.simulate`) from
    a lateral offset of the leading wheelset; the history is w1's lateral displacement. Flange
    climb as for the wheelset, judged on w1's contact table (every wheelset of the built-in
    vehicles runs on the same profiles; a wheelset that leaves its table raises the same error).
    Maxwell yaw dampers run as in :func:`exudyn_models.vehicle.simulate` (their massless
    junctions integrated as they are, each dashpot at rest at the start); the fingerprint keys
    them through the vehicle, and the runs' Newton tolerance
    (:func:`exudyn_models.wheelset.newton_tolerance`).

    An uneven vehicle (different wheels or creep per side) runs about its steady state, not the
    centred pose: ``y0`` displaces w1 from its steady lateral position y_ss (the rest pose of the
    run's own contact forces, :func:`exudyn_models.vehicle.steady_state` with ``forces``, where
    :func:`exudyn_models.vehicle.simulate` starts the other bodies), and the history is
    w1.y - y_ss, so that the verdict's amplitudes and zero crossings are those of the oscillation
    about the steady run (the native simulator's convention). A centred vehicle has y_ss = 0
    exactly. The flange-climb test reads the absolute lateral positions."""

    def steady_lateral(self, V: float) -> float:
        """w1's lateral position in the steady run at ``V`` with the run's contact forces, m (0 when
        the run is centred)."""
        from exudyn_models.vehicle import steady_state

        steady = steady_state(self.case, float(V), self.contact, forces=self.forces)
        # the leading wheelset first (w1; a trainset's c1.w1)
        return 0.0 if steady.centred else float(next(iter(steady.wheelset_offsets().values()))["y"])

    def _run(self, V: float, y0: float, t_end: float, report):
        from exudyn_models.vehicle import simulate as simulate_vehicle

        y_ss = self.steady_lateral(V)
        r = simulate_vehicle(self.case, V, y_ss + y0, t_end, self.contact, step=self.step,
                             output_period=self.output_period, forces=self.forces, progress=report)
        every = tuple(np.asarray(v) for v in r.y.values())
        lead = next(iter(r.y))  # front first: w1, or a trainset's c1.w1
        return np.asarray(r.t), np.asarray(r.y[lead]) - y_ss, every, {**r.stats, "steady_lead_y": y_ss}


def exudyn_vehicle_simulator(case, forces: ContactForceModel, *, contact: ContactSettings | None = None,
                             step: float | None = None, output_period: float = 2e-3) -> ExudynVehicleSimulator:
    """An :class:`ExudynVehicleSimulator` for a bogie or car ``case`` with ``forces``; the steps
    are the wheelset simulator's (:func:`exudyn_simulator`), from the leading wheelset's profile."""
    w = case.vehicle.wheelset(1)
    climb = None if forces.flange is None or not w.is_conical else flange_climb_limit(forces.flange)
    if step is None:
        step = 5e-4 if w.is_conical else 2.5e-4
    contact = ContactSettings() if contact is None else contact
    parts = [repr((case.name, case.vehicle, forces, contact, step, output_period))]
    if climb is not None:
        parts.append(f"flange_climb_at={climb!r}")
    # the runs' Newton tolerance (exudyn_models.wheelset.newton_tolerance; 1e-5 N before it scaled)
    parts.append(f"newton_abs_tol={newton_tolerance(case)!r}")
    profiles = {repr(v.profile): v.profile for v in case.vehicle.wheelsets}.values()
    for profile in profiles:
        if isinstance(profile, WheelRailProfiles):
            parts += [hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in (profile.wheel_path, profile.rail_path)]
    fp = "exudyn-vehicle:" + hashlib.sha256("|".join(parts).encode()).hexdigest()[:16]
    if isinstance(w.profile, WheelRailProfiles):
        y = np.asarray(w.profile.y_values)
        return ExudynVehicleSimulator(case, contact, forces, step, output_period, "python", fp,
                                      max_disturbance=float(min(-y[0], y[-1])),
                                      flange_edges=table_flange_edges(w.profile.table()))
    if climb is not None:
        return ExudynVehicleSimulator(case, contact, forces, step, output_period, "python", fp,
                                      max_disturbance=min(0.02, climb), climb_limit=climb)
    return ExudynVehicleSimulator(case, contact, forces, step, output_period, "python", fp)


#: The contact table's range error (railcore.errors.ContactTableRangeError) inside Exudyn's report
_TABLE_EXIT = re.compile(r"y = ([-+0-9.eE]+) m is outside the contact table")
