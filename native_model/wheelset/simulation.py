"""Time integration of the native wheelset (nonlinear equations of motion, E1).

The state is (q, q_dot) with q = (x, y, psi); the linkage keeps both wheels on
the rails at every instant, so any initial q is on the contact manifold (z and
phi follow from it). Two engines evaluate the same equations:

* ``"reference"``: the general DeNOC algorithms (``equations_of_motion.dynamics``)
  under SciPy's ``solve_ivp`` (explicit DOP853 by default: the creep damping makes the
  system mildly stiff at low speed, eigenvalues ~ -f/(m V), which the step-size control
  handles at hunting speeds). Any kinematics.
* ``"compiled"``: the same equations multiplied out for this chain and compiled
  (:mod:`~native_model.wheelset.compiled_dynamics`, equal to the reference to rounding), under
  a Dormand-Prince 5(4) integrator that restarts at the contact jumps and flange corners
  (:mod:`~native_model.wheelset.compiled_simulation`). Tabulated profile contact only;
  ``method`` does not apply.

``engine="auto"`` (the default) takes the compiled engine where it applies.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from native_model.wheelset.equations_of_motion import WheelsetModel, accelerations
from native_model.wheelset.time_grid import output_grid
from railcore.errors import SimulationError


@dataclass(frozen=True)
class Response:
    """Time history of the native wheelset.

    Attributes
    ----------
    t : ndarray
        Output times, s.
    x, y, psi : ndarray
        Independent coordinates, m, m, rad.
    z, phi : ndarray
        Centre height (m) and roll (rad) from the linkage.
    q_dot : ndarray (3, n)
        Rates of (x, y, psi), m/s, m/s, rad/s.
    speed : float
        Forward speed, m/s.
    stopped_by_event : bool
        True when the run ended because |y| reached ``y_stop``.
    stats : dict
        Solver statistics (method, rtol, number of right-hand-side evaluations, wall time).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    z: np.ndarray
    phi: np.ndarray
    q_dot: np.ndarray
    speed: float
    stopped_by_event: bool
    stats: dict = field(default_factory=dict)


def simulate(model: WheelsetModel, V: float, q0, q_dot0=None, t_end: float = 5.0, *,
             output_period: float = 1e-3, rtol: float = 1e-9, atol: float = 1e-12,
             y_stop: float | None = None, method: str = "DOP853", progress=None,
             engine: str = "auto") -> Response:
    """Integrate the wheelset from (q0, q_dot0) at constant speed V.

    Parameters
    ----------
    model : WheelsetModel
    V : float
        Forward speed, m/s.
    q0, q_dot0 : array_like (3,)
        Initial (x, y, psi) and rates; the spin starts at V / r_0.
    t_end : float
        End time, s.
    output_period : float
        Spacing of the output grid, s.
    rtol, atol : float
        Integrator tolerances (atol in m and rad).
    y_stop : float, optional
        Stop when |y| reaches this value, m (growth window above the critical speed).
    progress : callable, optional
        Called with the fraction of t_end done: on the reference engine at most every 1 % of
        t_end (a 10 s cone run takes minutes there), on the compiled one after every chunk of
        steps. It may raise (e.g. KeyboardInterrupt) to stop the run.
    engine : {"auto", "reference", "compiled"}
        See the module docstring.

    Raises
    ------
    SimulationError
        With the speed and time, if the integrator or the linkage fails.
    """
    q0 = np.asarray(q0, dtype=float)
    q_dot0 = np.zeros(3) if q_dot0 is None else np.asarray(q_dot0, dtype=float)
    state0 = np.concatenate([q0, q_dot0])
    if resolve_engine(model, engine) == "compiled":
        return _simulate_compiled(model, V, state0, t_end, output_period, rtol, atol, y_stop, progress)
    last = [0.0, float(q0[1])]  # time and y of the last evaluation: where a failure happened
    reported = [0.0]

    def rhs(t, s):
        last[0], last[1] = t, s[1]
        if progress is not None and t - reported[0] >= 0.01 * t_end:
            reported[0] = t
            progress(t / t_end)
        return np.concatenate([s[3:], accelerations(model, s[:3], s[3:], V)])

    events = None
    if y_stop is not None:
        def reach(t, s):
            return abs(s[1]) - y_stop
        reach.terminal = True
        events = reach
    t_eval = output_grid(t_end, output_period)
    wall = time.perf_counter()
    try:
        sol = solve_ivp(rhs, (0.0, t_end), state0, method=method, t_eval=t_eval, rtol=rtol,
                        atol=atol, events=events)
    except RuntimeError as exc:
        from railcore.errors import ContactTableRangeError

        raise SimulationError(f"native simulation failed at V = {V:g} m/s, t = {last[0]:.4f} s: {exc}",
                              reason="left_table" if isinstance(exc, ContactTableRangeError) else "",
                              y=float(last[1])) from None
    wall = time.perf_counter() - wall
    if sol.status < 0:
        raise SimulationError(f"native simulation failed at V = {V:g} m/s, t = {sol.t[-1]:.4f} s: {sol.message}",
                              reason="step_collapse" if "step size" in sol.message else "", y=float(last[1]))
    q = sol.y[:3]
    z = np.empty(q.shape[1])
    phi = np.empty(q.shape[1])
    for k in range(q.shape[1]):
        z[k], phi[k] = model.kinematics.dependent(q[:, k])
    if progress is not None:
        progress(1.0)
    return Response(t=sol.t, x=q[0], y=q[1], psi=q[2], z=z, phi=phi, q_dot=sol.y[3:], speed=float(V),
                    stopped_by_event=bool(sol.status == 1),
                    stats={"method": method, "rtol": rtol, "atol": atol, "nfev": int(sol.nfev),
                           "wall_time_s": wall, "engine": "reference"})


ENGINES = ("auto", "reference", "compiled")


def resolve_engine(model: WheelsetModel, engine: str) -> str:
    """``"reference"`` or ``"compiled"`` for ``engine`` (see the module docstring)."""
    from native_model.wheelset.profile_kinematics import TabulatedProfileKinematics
    from railcore.errors import ModelError

    if engine not in ENGINES:
        raise ValueError(f"engine: got {engine!r}, expected one of {ENGINES}")
    tabulated = isinstance(model.kinematics, TabulatedProfileKinematics)
    if engine == "compiled" and not tabulated:
        raise ModelError("engine 'compiled' needs tabulated profile contact; this model's kinematics is "
                         f"{type(model.kinematics).__name__} (use engine 'reference')")
    if engine == "auto":
        return "compiled" if tabulated else "reference"
    return engine


def compiled_run(model: WheelsetModel, state0, t_end: float, *, V0: float, rate: float = 0.0,
                 output_period: float, rtol: float, atol: float, y_stop=None, progress=None):
    """One run of the compiled engine; failures become :class:`SimulationError` with V and t.

    Returns (t, states (n, 6), stopped_by_event, final_state, stats).
    """
    from native_model.wheelset import compiled_simulation as cs
    from native_model.wheelset.compiled_dynamics import compile_wheelset

    cw = compile_wheelset(model)
    t, states, code, t_final, final, stats = cs.integrate(
        cw, state0, t_end, V0=V0, rate=rate, output_period=output_period, rtol=rtol, atol=atol,
        y_stop=y_stop, progress=progress)
    if code < 0:
        V = V0 + rate * t_final
        why = {cs.STEP_COLLAPSE: "the step size collapsed",
               cs.NOT_FINITE: "the state became non-finite",
               cs.LEFT_TABLE: f"|y| = {abs(final[1]) * 1e3:.3f} mm left the contact table "
                              f"[{cw.y_range[0] * 1e3:.3f}, {cw.y_range[1] * 1e3:.3f}] mm"}[code]
        reason = {cs.STEP_COLLAPSE: "step_collapse", cs.NOT_FINITE: "not_finite", cs.LEFT_TABLE: "left_table"}[code]
        raise SimulationError(f"native simulation failed at V = {V:g} m/s, t = {t_final:.4f} s: {why}",
                              reason=reason, y=float(final[1]))
    return t, states, code == cs.STOPPED, final, stats


def _simulate_compiled(model, V, state0, t_end, output_period, rtol, atol, y_stop, progress) -> Response:
    t, states, stopped, _, stats = compiled_run(model, state0, t_end, V0=float(V), output_period=output_period,
                                                rtol=rtol, atol=atol, y_stop=y_stop, progress=progress)
    from native_model.wheelset.compiled_dynamics import compile_wheelset

    q = states[:, :3].T
    z, phi = compile_wheelset(model).heights(q[1])
    return Response(t=t, x=q[0], y=q[1], psi=q[2], z=z, phi=phi, q_dot=states[:, 3:].T, speed=float(V),
                    stopped_by_event=stopped, stats={**stats, "engine": "compiled"})
