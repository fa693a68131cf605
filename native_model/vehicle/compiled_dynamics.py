"""The vehicle's forward dynamics (V2, D1-D2) compiled: the forest packed into arrays for numba.

:func:`native_model.vehicle.dynamics.dynamics` evaluates the equations of every chain of the forest
with the general DeNOC algorithms (``native_model.denoc``) and costs 10-30 ms per evaluation on the
Manchester bogie and car. This module evaluates **the same equations** in one numba kernel
(:mod:`native_model.vehicle.compiled_kernels`), general over the forest: the kernel reads arrays
describing the bodies (kind, coordinates and the joints they drive, mass, inertia, reference CG),
the wheelsets (kinematics, rolling radius, creep law and coefficients per contact, flange, contact
table), and the force elements (bodies, arms, k, c, preload), for any number of each. Nothing is
multiplied out per topology. Per evaluation:

1. every body's carrying link: a wheelset's frame link from its linkage (the suspended wheelset's
   compiled pieces: the tabulated linkage with its region's polynomials, or the exact cone linkage
   by Newton; S, S' q' by complex step, the contact frames), a floating body's last link from its
   Z-Y-X joints (R = R_z(psi) R_y(chi) R_x(phi), eq. V1), locked joints at the reference (V3);
2. gravity (V6) and every force element (V4-V5, law A1) as wrenches about the carrying links' CGs,
   the wheelsets' dead-band flange springs, and every Maxwell yaw damper (Y1-Y2, law A2) at the
   state's dashpot elongations s, whose rates (Y3) are the last part of the state derivative;
3. each wheelset: the linkage equations (C1-C3 of ``docs/compiled_dynamics.md``) with those
   wrenches on its frame link in place of the suspended wheelset's axle load and primary, its
   normal loads as the contact reactions iterated with the saturating law (D2; the vehicle's budget
   of 20 passes, 1e-9 relative);
4. each floating body: rigid-body Newton-Euler in its Z-Y-X coordinates, which is the floating
   chain's DeNOC equation (all six joints at the CG: I = blockdiag(m 1, E^T J E),
   h = [0; E^T (J alpha_b + omega x J omega)], tau = [F; E^T M], E the three rotation axes), on
   the free coordinates only.

The mass matrix being block diagonal, each body is one small solve: an evaluation is O(n_b + n_e),
each loop over the bodies and elements once without temporaries per element
(``docs/compiled_dynamics.md``, "Cost of a vehicle evaluation"). ``tests/test_vehicle_compiled.py``
holds the kernel to the reference at random states (cone and S1002 bogie and car, linear and
saturating creep) to 1e-12 relative.

The state is [q; q'; s] as the reference path's (s: the yaw dampers' dashpot elongations, m).

What the compiled path takes: exact kinematics (the textbook twin runs on the reference path),
wheelsets on tabulated profiles or exact cones, every wheelset carrying (x, y, psi), a spin
coefficient f22 (:func:`compiled_path_refusal`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from native_model.vehicle.compiled_kernels import _vderived, _vdynamics_t
from native_model.vehicle.dynamics import VehicleDynamics, loads_iterate, static_normal_loads
from native_model.vehicle.model import VehicleModel
from native_model.wheelset.compiled_dynamics import _flange_branch, compile_wheelset
from native_model.wheelset.mechanism import ExactConeKinematics
from native_model.wheelset.profile_kinematics import TabulatedProfileKinematics
from railcore.contact_law import LAW_IDS
from railcore.errors import ContactTableRangeError, ModelError
from railcore.track_input import wheelset_arms

#: body kinds of the packed model
WHEELSET_BODY, FLOATING_BODY = 0, 1
#: wheelset kinematics codes
TABULATED, CONE = 0, 1


def compiled_path_refusal(model: VehicleModel) -> str | None:
    """Why ``model`` cannot run on the compiled path (None: it can)."""
    if model.assembly.kinematics != "exact":
        return f"{model.name}: the compiled vehicle takes exact kinematics; the textbook twin runs on the reference path"
    for p in model.parts:
        if not p.is_wheelset:
            continue
        kin = p.wheelset.kinematics
        if not isinstance(kin, (TabulatedProfileKinematics, ExactConeKinematics)):
            return (f"{model.name}: wheelset {p.body.name} has kinematics {type(kin).__name__}; the compiled vehicle "
                    "takes tabulated profiles or exact cones")
        if tuple(p.free) != (0, 1, 2):
            return f"{model.name}: wheelset {p.body.name} does not carry x, y, psi; the compiled vehicle needs all three"
        for side in p.wheelset.side_creep or (p.wheelset.case.creep.coefficients,) * 2:
            if side.f22 is None:
                return f"{model.name}: wheelset {p.body.name} has no spin coefficient f22 (C33)"
    return None


@dataclass(frozen=True, eq=False)
class CompiledVehicle:
    """A :class:`~native_model.vehicle.model.VehicleModel` packed for the compiled kernels.

    Build it with :func:`compile_vehicle`. ``arrays`` is the kernels' packed model (layout in
    :mod:`native_model.vehicle.compiled_kernels`). Each wheelset's y axis is cut at its breakpoints
    (contact jumps and flange corners) into regions, in which its equations are analytic.
    """

    model: VehicleModel
    arrays: tuple
    breakpoints: tuple  #: per wheelset, the sorted y of its region boundaries, m
    y_index: np.ndarray  #: position of each wheelset's y in q
    y_range: np.ndarray  #: (n_w, 2) each wheelset's table range, m (infinite for cones)
    loads_iterate: bool  #: the contact law needs the normal loads (they are iterated)

    @property
    def n_dof(self) -> int:
        return self.model.n_dof

    @property
    def n_wheelsets(self) -> int:
        return len(self.breakpoints)

    @property
    def n_dampers(self) -> int:
        return len(self.model.dampers)

    def regions(self, q) -> np.ndarray:
        """Each wheelset's region at the coordinates q (a y on a breakpoint belongs to the region below)."""
        q = np.asarray(q, dtype=float)
        return np.array([int(np.searchsorted(b, q[i])) for b, i in zip(self.breakpoints, self.y_index)], np.int64)

    def check_range(self, q) -> None:
        """ContactTableRangeError if a wheelset's y is outside its contact table (as the reference)."""
        q = np.asarray(q, dtype=float)
        for (lo, hi), i in zip(self.y_range, self.y_index):
            if not (lo <= q[i] <= hi):
                raise ContactTableRangeError(f"lateral displacement y = {q[i]:.6g} m is outside the contact table "
                                             f"[{lo:.6g}, {hi:.6g}] m")

    def track_arrays(self, track) -> tuple:
        """The kernels' track argument (coef, grid, arms, on) of a
        :class:`railcore.track_input.TrackInput` (None: nominal track)."""
        if track is None:
            return (np.zeros((4, 1, 4)), np.zeros(7), np.zeros(self.n_wheelsets), np.zeros(1))
        return (np.ascontiguousarray(track.coef), np.ascontiguousarray(track.grid),
                np.ascontiguousarray(wheelset_arms(self.model.assembly), dtype=float), np.ones(1))

    def dynamics(self, q, q_dot, V: float, normal_loads=None, solve_loads: bool | None = None,
                 s=None, track=None, x: float = 0.0, rate: float = 0.0, track_arrays=None) -> VehicleDynamics:
        """:func:`native_model.vehicle.dynamics.dynamics` on the compiled kernel (same arguments
        and result; the load budget and tolerance are the reference's defaults, 20 and 1e-9).

        Parameters
        ----------
        q, q_dot : array_like (n_dof,)
            m, rad and m/s, rad/s, ``model.coordinates`` order.
        V : float
            Speed, m/s.
        normal_loads : array_like (n_wheelsets, 2), optional
            Start of the load iteration, N (default W_j / 2).
        solve_loads : bool, optional
            Default: when the contact law needs them.
        s : array_like (n_dampers,), optional
            The yaw dampers' dashpot elongations, m (default 0).
        track, x, rate : optional
            Irregular track, the distance run (m) and dV/dt (m/s^2), as the reference's.
        track_arrays : tuple, optional
            :meth:`track_arrays` of ``track``, when the caller evaluates many samples.
        """
        q, q_dot = np.asarray(q, dtype=float), np.asarray(q_dot, dtype=float)
        s = np.zeros(self.n_dampers) if s is None else np.asarray(s, dtype=float).reshape(self.n_dampers)
        self.check_range(q)
        guess = static_normal_loads(self.model) if normal_loads is None else np.array(normal_loads, dtype=float)
        solve = self.loads_iterate if solve_loads is None else bool(solve_loads)
        qdd = np.empty(self.n_dof)
        wout = np.empty((self.n_wheelsets, 7))
        sdot, force = np.empty(self.n_dampers), np.empty(self.n_dampers)
        T = self.track_arrays(track) if track_arrays is None else track_arrays
        _vdynamics_t(np.concatenate([q, q_dot, s]), float(V), self.regions(q), self.arrays,
                     np.ascontiguousarray(guess), solve, qdd, wout, sdot, force, T[0], T[1], T[2], float(x),
                     float(rate), track is not None)
        return VehicleDynamics(q_ddot=qdd, normal_loads=wout[:, :2].copy(), balance=wout[:, 2].copy(),
                               iterations=wout[:, 3].astype(int), converged=bool(np.all(wout[:, 4] != 0.0)),
                               s_dot=sdot, damper_force=force, guiding=wout[:, 5:7].copy() if solve else None)


    def derived(self, states, speeds, xs, rate: float = 0.0, track=None, loads: str = "plain") -> list:
        """:meth:`dynamics` with the loads solved at every sample of a run, in one compiled loop:
        ``states`` ([q; q_dot; s], n_t columns), ``speeds`` (m/s), ``xs`` (distances run, m); the
        loads warm-started from sample to sample (as the reference's derived outputs). ``loads``:
        ``"plain"`` the reference's load loop, ``"fast"`` the same passes with the systems inverted
        once (equal to rounding; ``simulate_compiled(loads=...)``). A list of
        :class:`VehicleDynamics`."""
        X = np.ascontiguousarray(np.asarray(states, dtype=float).T)
        n_t, n, nw, nd = X.shape[0], self.n_dof, self.n_wheelsets, self.n_dampers
        # the range check and the regions for all samples at once (per sample they cost more than
        # the compiled evaluation): the first sample out of range raises as check_range would
        ys = X[:, np.asarray(self.y_index, dtype=np.int64)].reshape(n_t, nw)
        out = ~np.all((ys >= self.y_range[:, 0]) & (ys <= self.y_range[:, 1]), axis=1)  # NaN is out, as there
        if out.any():
            self.check_range(X[int(np.argmax(out)), :n])
        regions = np.empty((n_t, nw), np.int64)
        for j, b in enumerate(self.breakpoints):
            regions[:, j] = np.searchsorted(b, ys[:, j])
        qdd, wout = np.empty((n_t, n)), np.empty((n_t, nw, 7))
        sdot, force = np.empty((n_t, nd)), np.empty((n_t, nd))
        guess = np.ascontiguousarray(static_normal_loads(self.model))
        _vderived(X, np.ascontiguousarray(speeds, dtype=float), np.ascontiguousarray(xs, dtype=float), float(rate),
                  regions, self.arrays, guess, self.track_arrays(track), qdd, wout, sdot, force,
                  2 if loads == "fast" else 1)
        iterations = wout[:, :, 3].astype(int)
        converged = np.all(wout[:, :, 4] != 0.0, axis=1)
        return [VehicleDynamics(q_ddot=qdd[k], normal_loads=wout[k, :, :2], balance=wout[k, :, 2],
                                iterations=iterations[k], converged=bool(converged[k]),
                                s_dot=sdot[k], damper_force=force[k], guiding=wout[k, :, 5:7]) for k in range(n_t)]


def _cone_regions(flange):
    """Breakpoints (the flange corners), region intervals (unused) and flange branches of a cone."""
    if flange is None:
        return np.zeros(0), np.zeros((1, 2), np.int64), np.zeros((1, 2), np.int64)
    h = 0.5 * flange.smoothing_width
    cuts = sorted({s * flange.clearance + d for s in (1.0, -1.0) for d in ({0.0} if h == 0.0 else {-h, h})})
    bounds = np.concatenate([[-1.0], cuts, [1.0]])  # the cones have no table: any outer bound will do
    mid = 0.5 * (bounds[:-1] + bounds[1:])
    mid[0], mid[-1] = cuts[0] - 1.0, cuts[-1] + 1.0
    w, dl = flange.smoothing_width, flange.clearance
    reg_flange = np.array([[_flange_branch(m - dl, w), _flange_branch(-m - dl, w)] for m in mid], np.int64)
    return np.array(cuts, float), np.zeros((len(mid), 2), np.int64), reg_flange


def compile_vehicle(model: VehicleModel) -> CompiledVehicle:
    """Pack ``model`` for the compiled kernels.

    Raises
    ------
    ModelError
        What :func:`compiled_path_refusal` names: textbook kinematics, other wheelset kinematics,
        a wheelset without x, y or psi, no f22.
    """
    why = compiled_path_refusal(model)
    if why is not None:
        raise ModelError(why)
    sl = model.slices()
    f = model.forces
    fl = f.flange
    bi, bf, wi, wf, wcf, wr = [], [], [], [], [], []
    brk, reg_int, reg_fl, edges, origin, coef = [], [], [], [], [], []
    n_int, n_brk, n_reg = 0, 0, 0
    breakpoints, y_index, y_range = [], [], []
    j = 0
    for p in model.parts:
        b = p.body
        start, nc = sl[b.name].start, len(b.coordinates)
        joints = list(p.free) + [0] * (6 - nc)
        I_x, I_y, I_z = b.inertia
        bf.append([b.mass, I_x, I_y, I_z, *np.asarray(p.c_ref, float)])
        if not p.is_wheelset:
            bi.append([FLOATING_BODY, start, nc, -1, *joints])
            continue
        bi.append([WHEELSET_BODY, start, nc, j, *joints])
        wm = p.wheelset
        kin = wm.kinematics
        hertz = wm.creep_table is not None
        if isinstance(kin, TabulatedProfileKinematics):
            cw = compile_wheelset(wm)
            b_j, ri, rf = cw.breakpoints, cw.reg_interval + n_int, cw.reg_flange
            edges.append(cw.edges)
            origin.append(cw.origin)
            coef.append(cw.coef)
            n_int += cw.edges.size
            lo, hi = cw.y_range
            code, N_ref = TABULATED, cw.params[25]
            cone = (0.0, 0.0, 0.0)
        else:
            b_j, ri, rf = _cone_regions(fl)
            lo, hi = -np.inf, np.inf
            code, N_ref = CONE, 1.0
            cone = (kin.r_0, kin.a, kin.gamma)
        w = wm.case.wheelset
        wi.append([len(bi) - 1, code, LAW_IDS[f.saturation], 1 if hertz else 0])
        wf.append([wm.rolling_radius or w.r_0, *cone, f.mu, N_ref, 0.0 if fl is None else 1.0,
                   0.0 if fl is None else fl.clearance, 0.0 if fl is None else fl.stiffness,
                   0.0 if fl is None else fl.smoothing_width, lo, hi, w.W])
        sides = wm.side_creep or (wm.case.creep.coefficients,) * 2
        wcf.append([[c.f11, c.f12, c.f22, c.f33] for c in sides])
        wr.append([n_brk, b_j.size, n_reg])
        brk.append(b_j)
        reg_int.append(ri)
        reg_fl.append(rf)
        n_brk += b_j.size
        n_reg += ri.shape[0]
        breakpoints.append(np.asarray(b_j, float))
        y_index.append(start + 1)
        y_range.append((lo, hi))
        j += 1
    n_q = coef[0].shape[2] if coef else 12
    ei = [[model.index(e.lower), -1 if e.upper is None else model.index(e.upper)] for e in model.elements]
    ef = [[*e.arm_lower, *e.arm_upper, *e.k, *e.c, *e.preload] for e in model.elements]
    arrays = (
        np.array(bi, np.int64), np.array(bf, float), np.array(wi, np.int64), np.array(wf, float),
        np.ascontiguousarray(np.array(wcf, float)), np.array(wr, np.int64),
        np.array(ei, np.int64).reshape(-1, 2), np.array(ef, float).reshape(-1, 15),
        np.concatenate(brk) if n_brk else np.zeros(0),
        np.ascontiguousarray(np.concatenate(reg_int).astype(np.int64)),
        np.ascontiguousarray(np.concatenate(reg_fl).astype(np.int64)),
        np.concatenate(edges) if edges else np.zeros(1),
        np.concatenate(origin) if origin else np.zeros(1),
        np.ascontiguousarray(np.concatenate(coef) if coef else np.zeros((1, 4, n_q))),
        np.array([model.g], float),
        np.array([[model.index(d.lower), -1 if d.upper is None else model.index(d.upper)] for d in model.dampers],
                 np.int64).reshape(-1, 2),
        np.array([[*d.arm_lower, *d.arm_upper, *d.axis, d.c, d.k] for d in model.dampers], float).reshape(-1, 11),
    )
    return CompiledVehicle(model=model, arrays=arrays, breakpoints=tuple(breakpoints),
                           y_index=np.array(y_index, np.int64), y_range=np.array(y_range, float),
                           loads_iterate=loads_iterate(model))


def kernel_track(model: VehicleModel, track, gauge_pose: str = "pair", creep_velocity: str = "material"):
    """``track`` for the compiled kernels with the options of the run on it: the gauge pose of the
    tabulated wheelsets, "pair" (the simplification T13) or "per_side" (the exact twin T16-T18),
    and the rails' velocity the creepages are measured against, "material" or "rail_geometry"
    (the twin, T15). The defaults give ``track`` itself; otherwise a copy whose grid carries an 8th
    entry (1: per side) and a 9th (the :mod:`railcore.rail_velocity` code), which the kernels read
    (:func:`railcore.track_input.rail_pose` reads the first seven only).

    Raises
    ------
    railcore.errors.ModelError
        An unknown ``gauge_pose`` or ``creep_velocity``, or "per_side" for a wheelset on cone
        kinematics (as the reference path,
        :class:`native_model.vehicle.gauge_kinematics.WidenedGaugeKinematics`).
    """
    from dataclasses import replace

    from native_model.vehicle.wheelset_linkage import GAUGE_POSES
    from railcore.rail_velocity import MATERIAL, creep_velocity_code

    if gauge_pose not in GAUGE_POSES:
        raise ModelError(f"gauge_pose must be one of {GAUGE_POSES}, got {gauge_pose!r}")
    creep = creep_velocity_code(creep_velocity)
    if track is None or (gauge_pose == "pair" and creep == MATERIAL):
        return track
    if gauge_pose == "per_side" and any(p.is_wheelset and not hasattr(p.wheelset.kinematics, "segments")
                                        for p in model.parts):
        raise ModelError("gauge_pose='per_side' needs tabulated contact kinematics (real profiles); the cone "
                         "kinematics keeps gauge_pose='pair'")
    return replace(track, grid=np.append(np.asarray(track.grid, dtype=float)[:7],
                                         [1.0 if gauge_pose == "per_side" else 0.0, float(creep)]))


__all__ = ["CompiledVehicle", "compile_vehicle", "compiled_path_refusal", "kernel_track"]
