"""The native wheelset as a :class:`railcore.nonlinear_speed.Simulator`.

Constant-speed runs go through :func:`native_model.wheelset.simulation.simulate`; a speed
ramp passes V(t) into the equations of motion at every evaluation. The fingerprint that keys
the resume store hashes the case, the contact-force model, the integrator settings and, for
profile cases, the bytes of the profile files, so an edited profile never reuses old verdicts.

Flange climb (:mod:`railcore.nonlinear_speed`, "Flange climb"): on a contact table, a run that
leaves the table at an end where the leading wheel's contact is on its flange; on cones with
the dead-band flange spring, a run that reaches :func:`railcore.nonlinear_speed.flange_climb_limit`
(stopped there by an event). Both raise ``SimulationFailure(kind="flange_climb")``; every other
failure is ``kind="numerical"``.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from railcore.nonlinear_speed import (History, SimulationFailure, Simulator, _failure_time, flange_climb_limit,
                                      fraction_progress, table_flange_edges)
from railcore.parameters import WheelRailProfiles


def native_fingerprint(model, **settings) -> str:
    """sha256 (16 hex digits) of the case, contact-force model, integrator settings and profile files."""
    parts = [repr((model.case, model.forces, getattr(model.kinematics, "name", None), sorted(settings.items())))]
    profile = model.case.wheelset.profile
    if isinstance(profile, WheelRailProfiles):  # the file contents, not only their names
        parts += [hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in (profile.wheel_path, profile.rail_path)]
    text = "|".join(parts)
    return "native:" + hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True, eq=False)
class _NativeSimulator:
    model: Any
    output_period: float
    rtol: float
    atol: float
    y_stop: float | None
    method: str
    engine: str
    fingerprint: str
    #: largest initial lateral disturbance the contact model carries, m (cones leave their treads,
    #: tables their range, beyond a couple of centimetres)
    max_disturbance: float = 0.02
    #: contact tables: whether leaving the table at its low / high end is a flange climb
    flange_edges: tuple[bool, bool] = (False, False)
    #: cones with a flange spring: |y| at which the wheel has climbed its flange, m (else None)
    climb_limit: float | None = None

    def _state0(self, y0):
        if isinstance(y0, History):
            return np.asarray(y0.final_state, float)
        return np.array([0.0, float(y0), 0.0, 0.0, 0.0, 0.0])

    def _y_stop(self) -> float | None:
        """The event of the run: the user's amplitude limit or the flange climb, the nearer."""
        if self.climb_limit is None:
            return self.y_stop
        return self.climb_limit if self.y_stop is None else min(self.y_stop, self.climb_limit)

    def _climbed(self, stopped: bool) -> bool:
        return stopped and self.climb_limit is not None and self._y_stop() == self.climb_limit

    def _climb_failure(self, what, V, t):
        return SimulationFailure(f"native {what} stopped at V = {V:g} m/s, t = {t:.4f} s: |y| reached "
                                 f"{self.climb_limit * 1e3:.1f} mm, past the flange",
                                 V, t, kind="flange_climb")

    def _failure(self, exc, V, what="simulation"):
        """SimulationError -> SimulationFailure, a flange climb when it left the table on a flange."""
        message = str(exc).replace("simulation", what, 1)
        kind = "numerical"
        if getattr(exc, "reason", "") == "left_table" and getattr(exc, "y", None) is not None:
            high = exc.y > 0.0
            if self.flange_edges[int(high)]:
                kind = "flange_climb"
                message += f" with the {'left' if high else 'right'} wheel on its flange"
        return SimulationFailure(message, V, _failure_time(exc), kind=kind)

    def simulate(self, V, y0, t_end, *, ramp=None, progress=None):
        from native_model.wheelset.simulation import SimulationError, simulate

        s0 = self._state0(y0)
        if ramp is None:
            report = fraction_progress(progress, float(t_end), lambda t: float(V), y0)
            try:
                r = simulate(self.model, float(V), s0[:3], s0[3:], t_end=float(t_end),
                             output_period=self.output_period, rtol=self.rtol, atol=self.atol,
                             y_stop=self._y_stop(), method=self.method, engine=self.engine, progress=report)
            except SimulationError as exc:
                raise self._failure(exc, float(V)) from None
            if self._climbed(r.stopped_by_event):
                raise self._climb_failure("simulation", float(V), float(r.t[-1]))
            return History(t=r.t, y=r.y, speed=np.full(r.t.shape, float(V)),
                           final_state=np.concatenate([[r.x[-1], r.y[-1], r.psi[-1]], r.q_dot[:, -1]]),
                           stopped=r.stopped_by_event, stats=r.stats)
        V_start, V_end = float(ramp[0]), float(ramp[1])
        report = fraction_progress(progress, float(t_end),
                                   lambda t: V_start + (V_end - V_start) * t / float(t_end), y0)
        return self._ramp(s0, V_start, V_end, float(t_end), report)

    def _ramp(self, s0, V_start, V_end, t_end, progress=None):
        """Exact linear ramp: V(t) enters the equations of motion at every evaluation."""
        from scipy.integrate import solve_ivp

        from native_model.wheelset.equations_of_motion import accelerations
        from native_model.wheelset.simulation import SimulationError, compiled_run, output_grid, resolve_engine

        rate = (V_end - V_start) / t_end
        if resolve_engine(self.model, self.engine) == "compiled":
            try:
                t, states, _, final, stats = compiled_run(self.model, s0, t_end, V0=V_start, rate=rate,
                                                          output_period=self.output_period, rtol=self.rtol,
                                                          atol=self.atol, progress=progress)
            except SimulationError as exc:
                t_fail = _failure_time(exc) or 0.0
                raise self._failure(exc, V_start + rate * t_fail, "ramp") from None
            return History(t=t, y=states[:, 1], speed=V_start + rate * t, final_state=final,
                           stats={**stats, "engine": "compiled"})
        last = [0.0]
        reported = [0.0]

        def rhs(t, s):
            last[0] = t
            if progress is not None and t - reported[0] >= 0.01 * t_end:
                reported[0] = t
                progress(t / t_end)
            return np.concatenate([s[3:], accelerations(self.model, s[:3], s[3:], V_start + rate * t)])

        events = None
        if self.climb_limit is not None:
            def climb(t, s):
                return abs(s[1]) - self.climb_limit
            climb.terminal = True
            events = climb
        t_eval = output_grid(t_end, self.output_period)
        wall = time.perf_counter()
        try:
            sol = solve_ivp(rhs, (0.0, t_end), s0, method=self.method, t_eval=t_eval, rtol=self.rtol,
                            atol=self.atol, events=events)
        except (RuntimeError, ArithmeticError, np.linalg.LinAlgError) as exc:
            V = V_start + rate * last[0]
            raise SimulationFailure(f"native ramp failed at V = {V:g} m/s, t = {last[0]:.4f} s: {exc}", V,
                                    last[0]) from None
        if sol.status < 0:
            V = V_start + rate * sol.t[-1]
            raise SimulationFailure(f"native ramp failed at V = {V:g} m/s, t = {sol.t[-1]:.4f} s: {sol.message}",
                                    V, float(sol.t[-1]))
        if sol.status == 1:
            t_climb = float(sol.t_events[0][0])
            raise self._climb_failure("ramp", V_start + rate * t_climb, t_climb)
        return History(t=sol.t, y=sol.y[1], speed=V_start + rate * sol.t, final_state=sol.y[:, -1],
                       stats={"method": self.method, "rtol": self.rtol, "nfev": int(sol.nfev),
                              "wall_time_s": time.perf_counter() - wall})


def native_simulator(model, *, output_period: float = 2e-3, rtol: float = 1e-8, atol: float = 1e-11,
                     y_stop: float | None = None, method: str = "DOP853", engine: str = "auto",
                     fingerprint: str | None = None) -> Simulator:
    """A :class:`Simulator` for the native DeNOC wheelset (``native_model.wheelset``).

    A float ``y0`` starts from q = (0, y0, 0) at rest. Constant speed runs
    :func:`native_model.wheelset.simulation.simulate`. The ramp is exact in the sense
    that V(t) = V_start + rate t is passed to ``accelerations(model, q, q_dot, V(t))`` at
    every right-hand-side evaluation (creepages, spin rate V/r_0); the equations are
    those of a frame moving at constant speed, so the d'Alembert force -m dV/dt of the
    decelerating frame (longitudinal) and the spin acceleration torque are not included
    (for 1 m/s^2 the former is ~1 kN on the 1022 kg wheelset, a 1 mm shift of x on the
    longitudinal primary springs). ``SimulationError`` becomes :class:`SimulationFailure`
    with the speed and time.

    Parameters
    ----------
    model : native_model.wheelset.equations_of_motion.WheelsetModel
    output_period : float
        Output grid, s (default 2 ms: ~80 samples per period at 6 Hz).
    rtol, atol : float
        Integrator tolerances.
    y_stop : float, optional
        End a constant-speed run when |y| reaches it, m (verdict "growing").
    method : str
        solve_ivp method of the reference engine (default DOP853).
    engine : {"auto", "reference", "compiled"}
        :func:`native_model.wheelset.simulation.simulate`'s engine: "auto" runs tabulated profile
        cases on the compiled equations (~100 times faster), cones on the reference DeNOC path.
    fingerprint : str, optional
        Default: :func:`native_fingerprint` of the model and these settings.
    """
    from native_model.wheelset.simulation import resolve_engine

    settings = dict(output_period=output_period, rtol=rtol, atol=atol, y_stop=y_stop, method=method,
                    engine=resolve_engine(model, engine))
    kin = model.kinematics
    flange = getattr(model.forces, "flange", None)
    climb = None if hasattr(kin, "y_min") or flange is None else flange_climb_limit(flange)
    # the climb limit stops runs that a simulator without it would have carried on: part of the key
    keyed = settings if climb is None else {**settings, "flange_climb_at": climb}
    if settings["engine"] == "compiled":  # how it crosses the contact jumps moves a verdict near V_nl
        from native_model.wheelset.compiled_kernels import DEFAULT_CROSSING

        keyed = {**keyed, "crossing": DEFAULT_CROSSING}
    fp = fingerprint if fingerprint is not None else native_fingerprint(model, **keyed)
    if hasattr(kin, "y_min"):  # a contact table: disturbances within its range
        return _NativeSimulator(model=model, fingerprint=fp, max_disturbance=min(-kin.y_min, kin.y_max),
                                flange_edges=table_flange_edges(kin.table), **settings)
    if climb is not None:  # a start past the flange would be a climb at t = 0
        return _NativeSimulator(model=model, fingerprint=fp, max_disturbance=min(0.02, climb), climb_limit=climb,
                                **settings)
    return _NativeSimulator(model=model, fingerprint=fp, **settings)
