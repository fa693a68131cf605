"""The numba kernels of the compiled vehicle: its equations of motion and their integrator.

:mod:`native_model.vehicle.compiled_dynamics` packs a :class:`~native_model.vehicle.model.VehicleModel`
into arrays (bodies, wheelsets, force elements, contact tables) and explains the equations;
:mod:`native_model.vehicle.compiled_simulation` drives the integrator. All of the vehicle's jitted
code lives here, in one file, for numba's on-disk cache (``docs/compiled_dynamics.md``: a cached
kernel keeps a stale copy of a jitted function it calls from another file).

The wheelset linkage is not written again: every wheelset calls the suspended wheelset's own
pieces in :mod:`native_model.wheelset.compiled_kernels` (tabulated and exact-cone kinematics, the
chain's motion, the equations C1-C3 with the creep law and the load iteration). Those live in
another file, so this file's cache is stamped with it, as that file's is with the contact law:
:data:`WHEELSET_KERNELS_SHA256` is the SHA-256 of ``native_model/wheelset/compiled_kernels.py``
(which carries the contact law's stamp in turn). The kernels here are cached only while the
wheelset kernels match it and are themselves cached (the law matches its stamp); otherwise they
are compiled in every process, with a warning, until the stamp is updated (which edits this file
and so invalidates its cache; ``tests/test_vehicle_compiled.py`` fails on a stale stamp).

Packed model ``M`` (a tuple; the layout is :func:`native_model.vehicle.compiled_dynamics.compile_vehicle`'s):

- ``bi`` (n_b x 10, int): kind (0 wheelset, 1 floating body), offset of its coordinates in q,
  their number, wheelset index (or -1), then the joint of each coordinate (a floating body's
  x, y, z, psi, chi, phi = 0..5; a wheelset's x, y, psi = 0..2);
- ``bf`` (n_b x 7): mass (kg), I_x, I_y, I_z (kg m^2), reference CG of the carrying link (m);
- ``wi`` (n_w x 4, int): body, kinematics (0 tabulated, 1 exact cone), law code, per-contact
  creep coefficients (1/0);
- ``wf`` (n_w x 13): r_c, r_0, a, gamma (m, m, m, -), mu, N_ref (N), flange on, clearance (m),
  stiffness (N/m), smoothing width (m), table y_min, y_max (m), axle load W (N);
- ``wcf`` (n_w x 2 x 4): frozen (f11, f12, f22, f33) per contact (left, right);
- ``wr`` (n_w x 3, int): first breakpoint, number of breakpoints, first region (rows of
  ``reg_interval`` / ``reg_flange``);
- ``ei`` (n_e x 2, int): lower, upper body (-1: the moving frame);
- ``ef`` (n_e x 15): arm_lower, arm_upper (body axes, m), k (N/m), c (N s/m), f_0 (N);
- ``brk``, ``reg_interval``, ``reg_flange``, ``edges``, ``origin``, ``coef``: every wheelset's
  breakpoints and table polynomials, concatenated;
- ``gv`` (1,): gravity, m/s^2;
- ``di`` (n_d x 2, int): each Maxwell yaw damper's lower, upper body (-1: the moving frame);
- ``df`` (n_d x 11): arm_lower, arm_upper (body axes, m), axis e (vehicle axes), c (N s/m), k (N/m).

The state is [q; q'; s] (n_dof + n_dof + n_d): s, the dampers' dashpot elongations (m), follows
law A2 (``docs/vehicle_model.md``, Y1-Y3) in :func:`_maxwell_force` and :func:`_maxwell_rate`,
scalar twins of :func:`railcore.vehicle_assembly.maxwell_force` and
:func:`~railcore.vehicle_assembly.maxwell_rate` held to them entry by entry by the tests.
"""

from __future__ import annotations

import hashlib
import math
import warnings

import numba
import numpy as np

from native_model.wheelset import compiled_kernels as _wk
from native_model.wheelset.compiled_dynamics import _flange_branch as _flange_branch_py
from railcore import track_input as _track_input
from numba.extending import register_jitable

from railcore import gauge_pose as _gauge_pose
from railcore.gauge_pose import side_gap as _side_gap
from railcore.gauge_pose import widened_gauge_pose
from railcore.track_input import rail_pose
from railcore import rail_velocity as _rail_velocity_module
from railcore.rail_velocity import MATERIAL, RAIL_GEOMETRY, rail_velocity
from native_model.wheelset.compiled_kernels import _STEP
from native_model.wheelset.compiled_kernels import (CHUNK_END, DONE, LEFT_TABLE, NOT_FINITE, STEP_COLLAPSE,
                                                     STOPPED, _CUT_BACK, _DENSE_CROSS, _STOP, _SWITCH_NOW,
                                                     _accepted_end, _cone_linkage, _cut_back, _dense, _dense_rate,
                                                     _end_state, _event_action,
                                                     _first_exit_at, _interval, _linkage_motion_into, _linkage_solve,
                                                     _next_h, _ramp, _rejected_h, _rk_dense_coefficients,
                                                     _rk_error_norm, _rk_solution, _solve, _step_checks, _table,
                                                     _table_contact_side, _table_linkage_into, _table_row,
                                                     _write_outputs)

#: SHA-256 of native_model/wheelset/compiled_kernels.py, whose jitted pieces are compiled into these kernels
WHEELSET_KERNELS_SHA256 = "81cab257f8227a12923648bf09667a2e22a2e8f0fe5c4fc61b51aec31de57cfb"


#: SHA-256 of railcore/track_input.py, whose evaluator rail_pose is compiled into these kernels
TRACK_INPUT_SHA256 = "857468f8443810d48aaf6eb8d2d24394c9540bb30ae512e3cd2f5992861f9fe0"


#: SHA-256 of railcore/rail_velocity.py, whose law of the rails' velocity is compiled into these kernels
RAIL_VELOCITY_SHA256 = "9cc0665df6e5f5b3085df33a84c43ec0de68397b1803633700ec70cea2337a14"


def rail_velocity_source_hash() -> str:
    """SHA-256 of the source of :mod:`railcore.rail_velocity` as it is now."""
    with open(_rail_velocity_module.__file__, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


#: SHA-256 of railcore/gauge_pose.py, whose widened-gauge pose is compiled into these kernels
GAUGE_POSE_SHA256 = "6438306c7e4ec2fd2eac069b3c8842d0237d0c182de77f3b97557d7a0ec3aea6"


def gauge_pose_source_hash() -> str:
    """SHA-256 of the source of :mod:`railcore.gauge_pose` as it is now."""
    with open(_gauge_pose.__file__, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def track_input_source_hash() -> str:
    """SHA-256 of the source of :mod:`railcore.track_input` as it is now."""
    with open(_track_input.__file__, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def wheelset_kernels_source_hash() -> str:
    """SHA-256 of the source of :mod:`native_model.wheelset.compiled_kernels` as it is now."""
    with open(_wk.__file__, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


#: the on-disk cache is used only while the wheelset pieces (and the law in them) are the ones on disk
CACHE = (_wk.CACHE and wheelset_kernels_source_hash() == WHEELSET_KERNELS_SHA256
         and track_input_source_hash() == TRACK_INPUT_SHA256 and gauge_pose_source_hash() == GAUGE_POSE_SHA256
         and rail_velocity_source_hash() == RAIL_VELOCITY_SHA256)
if _wk.CACHE and not CACHE:
    warnings.warn("native_model/wheelset/compiled_kernels.py, railcore/track_input.py, railcore/gauge_pose.py or "
                  "railcore/rail_velocity.py does not match its stamp (WHEELSET_KERNELS_SHA256, TRACK_INPUT_SHA256, "
                  "GAUGE_POSE_SHA256, RAIL_VELOCITY_SHA256) in native_model/vehicle/compiled_kernels.py: the "
                  "vehicle kernels are not cached (compiled in every process) until the stamp is updated",
                  RuntimeWarning, stacklevel=2)

#: a run stopped at the flange-climb limit of a cone's dead-band flange spring
CLIMBED = 3

#: load fixed-point budget per wheelset (native_model.vehicle.dynamics.MAX_ITER)
MAX_ITER = 20
#: exact cone linkage: Newton tolerance (times a) and budget (ExactConeKinematics' defaults)
CONE_TOL, CONE_MAX_ITER = 1e-14, 30

_jit = numba.njit(cache=CACHE, nogil=True, error_model="numpy")

#: the one evaluator of the rails (railcore.track_input.rail_pose), compiled into these kernels
_rail_pose = _jit(rail_pose)
#: the one law of the rails' velocity under the wheels (railcore.rail_velocity, T15), compiled
_rail_velocity = _jit(rail_velocity)
#: the flange's branch at x (native_model.wheelset.compiled_dynamics._flange_branch), compiled
_flange_branch = _jit(_flange_branch_py)
register_jitable(_side_gap)  # called by widened_gauge_pose: compiled where a kernel calls it
#: the one widened-gauge pose (railcore.gauge_pose, T16-T17), compiled into these kernels
_widened_gauge_pose = _jit(widened_gauge_pose)
#: (z_t, phi_t, Y, Z, delta) of each side among the table's columns (left, right)
_SIDE_COLUMNS_L, _SIDE_COLUMNS_R = (0, 1, 4, 5, 2), (0, 1, 6, 7, 3)
#: a track input of nothing, for the kernels' nominal-track entry points
_NO_COEF = np.zeros((4, 1, 4))
_NO_GRID = np.zeros(7)
#: a rail pose and a point for the material rails' velocity, which depends on neither
_NO_POSE, _NO_POINT = np.zeros((4, 3)), np.zeros(3)


@_jit
def _spring_damper_force_into(f0, k, c, u_l, u_u, v_l, v_u, out):
    """Law (A1), railcore.vehicle_assembly.spring_damper_force: the force on the lower body (N)
    into ``out`` (3; no allocation: the evaluation's inner loop over the elements)."""
    for i in range(3):
        out[i] = f0[i] - k[i] * (u_l[i] - u_u[i]) - c[i] * (v_l[i] - v_u[i])


@_jit
def _spring_damper_force(f0, k, c, u_l, u_u, v_l, v_u):
    """Law (A1), railcore.vehicle_assembly.spring_damper_force: the force on the lower body, N."""
    out = np.empty(3)
    _spring_damper_force_into(f0, k, c, u_l, u_u, v_l, v_u, out)
    return out


@_jit
def _maxwell_force(k, d, s):
    """Law (A2), railcore.vehicle_assembly.maxwell_force along the axis: -k (d - s), N."""
    return -k * (d - s)


@_jit
def _maxwell_rate(c, k, d, s):
    """Law (A2), railcore.vehicle_assembly.maxwell_rate: s' = k (d - s) / c, m/s."""
    return k * (d - s) / c


@_jit
def _n_dof(bi):
    """Number of vehicle coordinates (the state is [q; q'; s])."""
    n = 0
    for b in range(bi.shape[0]):
        n += bi[b, 2]
    return n


@_jit
def _point_motion(dc, R, om, cd, b, a, r, u, v):
    """Arm r = R a (m), displacement u = dc + r - a (m) and velocity v = c' + omega x r (m/s) of
    body b's point at body-axes arm ``a`` (eq. V4), into r, u, v (3 each). Written out in scalars
    (the products and sums of _matvec and _cross in their order: the same rounding) because it
    runs for every force element at every evaluation, where temporaries cost more than the
    arithmetic."""
    for i in range(3):
        r[i] = R[b, i, 0] * a[0] + R[b, i, 1] * a[1] + R[b, i, 2] * a[2]
    w0, w1, w2 = om[b, 0], om[b, 1], om[b, 2]
    v[0] = cd[b, 0] + (w1 * r[2] - w2 * r[1])
    v[1] = cd[b, 1] + (w2 * r[0] - w0 * r[2])
    v[2] = cd[b, 2] + (w0 * r[1] - w1 * r[0])
    for i in range(3):
        u[i] = (dc[b, i] + r[i]) - a[i]


@_jit
def _add_wrench(Mw, Fw, b, r, f, sign):
    """Mw[b] += sign r x f, Fw[b] += sign f (sign +-1: the lower, upper body of an element)."""
    if sign > 0.0:
        Mw[b, 0] += r[1] * f[2] - r[2] * f[1]
        Mw[b, 1] += r[2] * f[0] - r[0] * f[2]
        Mw[b, 2] += r[0] * f[1] - r[1] * f[0]
        for i in range(3):
            Fw[b, i] += f[i]
    else:
        Mw[b, 0] -= r[1] * f[2] - r[2] * f[1]
        Mw[b, 1] -= r[2] * f[0] - r[0] * f[2]
        Mw[b, 2] -= r[0] * f[1] - r[1] * f[0]
        for i in range(3):
            Fw[b, i] -= f[i]


@_jit
def _floating_pose(th, thd):
    """R = R_z(psi) R_y(chi) R_x(phi) (eq. V1) and omega of a floating body from its six joint
    values and rates (x, y, z, psi, chi, phi), with the rotation axes e_z, e_y' = R_z e_y and
    e_x'' = R_z R_y e_x."""
    R, E, om = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    _floating_pose_into(th, thd, R, E, om)
    return R, E, om


@_jit
def _floating_pose_into(th, thd, R, E, om):
    """:func:`_floating_pose` into R, E (3 x 3) and om (3), the same products."""
    psi, chi, phi = th[3], th[4], th[5]
    cps, sps = np.cos(psi), np.sin(psi)
    cch, sch = np.cos(chi), np.sin(chi)
    cph, sph = np.cos(phi), np.sin(phi)
    R[0, 0], R[0, 1], R[0, 2] = cps * cch, cps * sch * sph - sps * cph, cps * sch * cph + sps * sph
    R[1, 0], R[1, 1], R[1, 2] = sps * cch, sps * sch * sph + cps * cph, sps * sch * cph - cps * sph
    R[2, 0], R[2, 1], R[2, 2] = -sch, cch * sph, cch * cph
    _euler_axes(cps, sps, cch, sch, E)
    for i in range(3):  # thd[3] E[:, 0] + thd[4] E[:, 1] + thd[5] E[:, 2], elementwise in that order
        om[i] = thd[3] * E[i, 0] + thd[4] * E[i, 1] + thd[5] * E[i, 2]


@_jit
def _euler_axes(cps, sps, cch, sch, E):
    """The rotation axes of the Z-Y-X joints into E's columns (3 x 3): the psi, chi, phi axes e_z,
    R_z e_y, R_z R_y e_x, from cos and sin of psi and chi."""
    E[0, 0], E[1, 0], E[2, 0] = 0.0, 0.0, 1.0
    E[0, 1], E[1, 1], E[2, 1] = -sps, cps, 0.0
    E[0, 2], E[1, 2], E[2, 2] = cps * cch, sps * cch, -sch


@_jit
def _vkinematics(state, V, regions, M):
    """:func:`_vkinematics_t` on nominal track (its first 11 results)."""
    out = _vkinematics_t(state, V, regions, M, _NO_COEF, _NO_GRID, np.zeros(M[2].shape[0]), 0.0, 0.0, False)
    return out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7], out[8], out[9], out[10]


@_jit
def _rail(tc, tg, s, V, a):
    """The rails at distance s (railcore.track_input.rail_pose, T5-T6) and their motion (T8):
    [y_t, z_t, y_t', z_t' (times V: rates), y_t'', z_t'' (accelerations), phi_t, phi_t', phi_t'',
    psi_t, psi_t', g, g', g''], for a vehicle at V (m/s) accelerating at a (m/s^2)."""
    out = np.empty(14)
    _rail_into(tc, tg, s, V, a, np.empty((4, 3)), out)
    return out


@_jit
def _rail_into(tc, tg, s, V, a, P, out):
    """:func:`_rail` into ``out`` (14), with ``P`` (4 x 3) the rail pose's scratch."""
    _rail_pose(tc, tg, s, P)
    for c in range(2):
        out[c] = P[c, 0]
        out[2 + c] = V * P[c, 1]
        out[4 + c] = V * V * P[c, 2] + a * P[c, 1]
    out[6], out[7], out[8] = P[2, 0], V * P[2, 1], V * V * P[2, 2] + a * P[2, 1]
    out[9], out[10], out[11] = P[0, 1], V * P[0, 2], P[3, 0]
    out[12], out[13] = V * P[3, 1], V * V * P[3, 2] + a * P[3, 1]


@_jit
def _table_slope(y, i, origin, coef):
    """d/dy of every table quantity at real or complex y from the polynomial of interval i."""
    d = y - origin[i]
    c = coef[i]
    return (3.0 * c[0] * d + 2.0 * c[1]) * d + c[2]


@_jit
def _side_interval(y_s, wr_j, reg_interval, edges):
    """The table interval of a side's own lateral position y_s (m) against its rail, over all the
    wheelset's regions (``wr_j`` its row of the region map): a side on a moved rail may sit in
    another region than the wheelset's own y."""
    lo = reg_interval[wr_j[2], 0]
    hi = reg_interval[wr_j[2] + wr_j[1], 1]
    return min(lo + np.searchsorted(edges[lo:hi], y_s), hi)


@_jit
def _per_side_pose(y, g, iv, iv_l, iv_r, origin, coef, out):
    """railcore.gauge_pose.widened_gauge_pose (T16-T17) on the compiled table at complex (y, g):
    out (6, complex) = (z, phi, z_y, phi_y, z_g, phi_g); the left side's entry at y - g/2 on
    interval iv_l, the right one's at y + g/2 on iv_r, Newton from the pair's pose at y (iv)."""
    gl = _table(y - 0.5 * g, iv_l, origin, coef)
    dl = _table_slope(y - 0.5 * g, iv_l, origin, coef)
    gr = _table(y + 0.5 * g, iv_r, origin, coef)
    dr = _table_slope(y + 0.5 * g, iv_r, origin, coef)
    vl, dvl = np.empty(5, np.complex128), np.empty(5, np.complex128)
    vr, dvr = np.empty(5, np.complex128), np.empty(5, np.complex128)
    for k in range(5):  # (z_t, phi_t, Y, Z, delta) of each side: table columns z, phi, Y_s, Z_s, delta_s
        kl, kr = _SIDE_COLUMNS_L[k], _SIDE_COLUMNS_R[k]
        vl[k], dvl[k], vr[k], dvr[k] = gl[kl], dl[kl], gr[kr], dr[kr]
    g0 = _table(y, iv, origin, coef)
    _widened_gauge_pose(vl, dvl, vr, dvr, y, g, g0[0], g0[1], out)


@_jit
def _per_side_linkage(y, yd, g, gd, gdd, iv, iv_l, iv_r, origin, coef):
    """The tabulated linkage relative to rails g apart with both wheels' gaps at their rails
    (T16-T18), as native_model.vehicle.wheelset_linkage._per_side_state: z, phi, S (6 x 3), the
    joint accelerations at q'' = 0 (6: d/dt(S) q' + d/dt(u_g) g' + u_g g'', by the complex step
    along (y', g')) and the rheonomic joint rates u_g g' (6)."""
    out = np.empty(6, np.complex128)
    _per_side_pose(y + 0j, g + 0j, iv, iv_l, iv_r, origin, coef, out)
    z, phi, z_y, phi_y, z_g, phi_g = (out[0].real, out[1].real, out[2].real, out[3].real, out[4].real,
                                      out[5].real)
    oc = np.empty(6, np.complex128)
    _per_side_pose(y + 1j * _STEP * yd, g + 1j * _STEP * gd, iv, iv_l, iv_r, origin, coef, oc)
    S = np.zeros((6, 3))
    S[0, 0], S[1, 1], S[3, 2] = 1.0, 1.0, 1.0
    S[2, 1], S[4, 1] = z_y, phi_y
    sdot = np.zeros(6)
    sdot[2] = oc[2].imag / _STEP * yd + oc[4].imag / _STEP * gd + z_g * gdd
    sdot[4] = oc[3].imag / _STEP * yd + oc[5].imag / _STEP * gd + phi_g * gdd
    col = np.zeros(6)
    col[2], col[4] = z_g * gd, phi_g * gd
    return z, phi, S, sdot, col  # NaN where Newton did not converge: the run stops as not finite


@_jit
def _vkinematics_t(state, V, regions, M, tc, tg, ta, x, a, track):
    """Every body's carrying link at ``state`` = (q, q') and speed V (m/s).

    Returns per body the CG displacement from its reference (m), R (3 x 3), omega (rad/s), CG
    velocity (m/s), and per wheelset the linkage pieces its solve needs: S (6 x 3), S' q' (6),
    joint axes (6 x 3), vectors [e_phi, e_s, e_3, G, v_G, omega_f, omega_r], scalars
    [phi', psi', Omega, flange force (N)], contacts [points, t_y, normals] (2 x 3 each), the
    per-contact creep coefficients of the table (2 x 4; zero when frozen), the contacts' t_x
    (2 x 3), the track plane's lateral axis (3), the flange force of each side (2, N) and the
    rails' velocity and angular velocity the creepages are measured against (6; T15).

    ``track``: the wheelsets on the displaced rails of the track input (tc, tg) = (coef, grid) of
    :class:`railcore.track_input.TrackInput`, wheelset j at s0 + x + ta[j] (T7), the vehicle
    accelerating at ``a`` (m/s^2): eqs. (T9)-(T13), as
    :func:`native_model.vehicle.wheelset_linkage.linkage_on_track`."""
    bi, bf, wi, wf, wcf, wr, ei, ef, brk, reg_interval, reg_flange, edges, origin, coef, gv, di, df = M
    n = _n_dof(bi)
    nb, nw = bi.shape[0], wi.shape[0]
    # the gauge pose of the tabulated wheelsets: an 8th grid entry 1 (compiled_dynamics.kernel_track)
    per_side = track and tg.shape[0] > 7 and tg[7] == 1.0
    # the creepages against the rails' moving shape: a 9th grid entry RAIL_GEOMETRY (compiled_dynamics.kernel_track)
    rail_geometry = track and tg.shape[0] > 8 and tg[8] == RAIL_GEOMETRY
    dc = np.zeros((nb, 3))
    R = np.zeros((nb, 3, 3))
    om = np.zeros((nb, 3))
    cd = np.zeros((nb, 3))
    WS = np.zeros((nw, 6, 3))
    Wsd = np.zeros((nw, 6))
    Wax = np.zeros((nw, 6, 3))
    Wvec = np.zeros((nw, 7, 3))
    Wsc = np.zeros((nw, 4))
    Wpts = np.zeros((nw, 3, 2, 3))
    Whz = np.zeros((nw, 2, 4))
    Wtx = np.zeros((nw, 2, 3))
    Wlat = np.zeros((nw, 3))
    Wfl = np.zeros((nw, 2))
    Wrv = np.empty((nw, 6))
    # one set of buffers for every wheelset's pieces (the loop ran on ~25 temporaries a wheelset)
    q, qd, rl, P4, gcol = np.empty(3), np.empty(3), np.empty(14), np.empty((4, 3)), np.empty(6)
    S_t, sd_t, g_row = np.empty((6, 3)), np.empty(6), np.empty(coef.shape[2])
    pts_t, ty_t, nrm_t = np.empty((2, 3)), np.empty((2, 3)), np.empty((2, 3))
    S_a, sd_a, qa, qda, RT = np.empty((6, 4)), np.empty(6), np.empty(3), np.empty(4), np.empty((3, 3))
    for j in range(nw):
        b = wi[j, 0]
        off = bi[b, 1]
        for i in range(3):  # x, y, psi: a wheelset carries all three (compile_vehicle checks)
            q[i], qd[i] = state[off + i], state[n + off + i]
        Omega = V / wf[j, 0]
        _rail_velocity(MATERIAL, _NO_POSE, V, _NO_POINT, Wrv[j])  # the rails fixed in space; moving below
        Wtx[j, 0, 0], Wtx[j, 1, 0], Wlat[j, 1] = 1.0, 1.0, 1.0
        rl[:] = 0.0
        if track:  # the pose relative to the rails: yaw against the track's (T10)
            _rail_into(tc, tg, tg[4] + x + ta[j], V, a, P4, rl)
            q[2] -= rl[9]
            qd[2] -= rl[10]
        g_t = rl[11]
        gcol[:] = 0.0  # the rheonomic joint rates of the per-side gauge pose (T18)
        if wi[j, 1] == 0:
            iv = _interval(q[1], wr[j, 2] + regions[j], reg_interval, edges)
            if per_side and (g_t != 0.0 or rl[12] != 0.0):  # both wheels' gaps at their own rails (T16-T18)
                iv_l = _side_interval(q[1] - 0.5 * g_t, wr[j], reg_interval, edges)
                iv_r = _side_interval(q[1] + 0.5 * g_t, wr[j], reg_interval, edges)
                z, phi, S, sdot, gcol = _per_side_linkage(q[1], qd[1], g_t, rl[12], rl[13], iv, iv_l, iv_r, origin,
                                                         coef)
                gt = _table_row(q[1], iv, origin, coef)
            else:
                z, phi = _table_linkage_into(q[1], qd[1], iv, origin, coef, S_t, sd_t, g_row)
                S, sdot, gt = S_t, sd_t, g_row
            pts, t_y, nrm = pts_t, ty_t, nrm_t
            if g_t == 0.0:
                for k in range(2):
                    _table_contact_side(q[0], q[1], q[2], gt, k, pts, t_y, nrm)
            else:  # each wheel on its own rail moved out by g / 2: that side's table at y -+ g / 2 (T13)
                for k in range(2):
                    side = 1.0 if k == 0 else -1.0
                    y_s = q[1] - side * 0.5 * g_t
                    iv_s = _side_interval(y_s, wr[j], reg_interval, edges)
                    g_s = _table_row(y_s, iv_s, origin, coef)
                    _table_contact_side(q[0], y_s, q[2], g_s, k, pts, t_y, nrm)
                    pts[k, 1] += side * 0.5 * g_t
                    if wi[j, 3] != 0:
                        for i in range(4):
                            gt[12 + 4 * k + i] = g_s[12 + 4 * k + i]
            if wi[j, 3] != 0:
                for s in range(2):
                    for i in range(4):
                        Whz[j, s, i] = gt[12 + 4 * s + i]
        else:
            z, phi, S, sdot, pts, t_y, nrm = _cone_linkage(q, qd, wf[j, 1], wf[j, 2], wf[j, 3], CONE_TOL,
                                                           CONE_MAX_ITER)
            if g_t != 0.0:
                for k in range(2):
                    side = 1.0 if k == 0 else -1.0
                    q_s = q.copy()
                    q_s[1] -= side * 0.5 * g_t
                    _, _, _, _, p_s, ty_s, n_s = _cone_linkage(q_s, qd, wf[j, 1], wf[j, 2], wf[j, 3], CONE_TOL,
                                                               CONE_MAX_ITER)
                    pts[k], t_y[k], nrm[k] = p_s[k], ty_s[k], n_s[k]
                    pts[k, 1] += side * 0.5 * g_t
        if track:
            # the chain in the vehicle axes: (y, z) turned by the rails' roll and moved with them,
            # roll and yaw added (T9); the rheonomic rates and accelerations (T10, T11)
            c, sn = np.cos(rl[6]), np.sin(rl[6])
            phd, phdd = rl[7], rl[8]
            th_r1 = S[1, 0] * qd[0] + S[1, 1] * qd[1] + S[1, 2] * qd[2]  # (S q')[1:3], _matvec's sums
            th_r2 = S[2, 0] * qd[0] + S[2, 1] * qd[1] + S[2, 2] * qd[2]
            y_r, z_r, yd_r, zd_r = q[1], z, th_r1, th_r2 + gcol[2]
            G_y = rl[0] + c * y_r - sn * z_r
            G_z = rl[1] + sn * y_r + c * z_r
            for col in range(3):
                S_a[0, col], S_a[3, col], S_a[4, col], S_a[5, col] = S[0, col], S[3, col], S[4, col], S[5, col]
                S_a[1, col] = c * S[1, col] - sn * S[2, col]
                S_a[2, col] = sn * S[1, col] + c * S[2, col]
            S_a[0, 3], S_a[5, 3] = 0.0, 0.0
            S_a[1, 3] = rl[2] + phd * (-sn * y_r - c * z_r) - sn * gcol[2]
            S_a[2, 3] = rl[3] + phd * (c * y_r - sn * z_r) + c * gcol[2]
            S_a[3, 3], S_a[4, 3] = rl[10], phd + gcol[4]
            sd = sd_a
            sd[:] = sdot
            sd[1] = c * sdot[1] - sn * sdot[2] + rl[4] + 2.0 * phd * (-sn * yd_r - c * zd_r) \
                + phdd * (-sn * y_r - c * z_r) - phd * phd * (c * y_r - sn * z_r)
            sd[2] = sn * sdot[1] + c * sdot[2] + rl[5] + 2.0 * phd * (c * yd_r - sn * zd_r) \
                + phdd * (c * y_r - sn * z_r) - phd * phd * (sn * y_r + c * z_r)
            sd[4] = sdot[4] + phdd
            S = S_t
            S[:, :] = S_a[:, :3]
            sdot = sd
            qa[0], qa[1], qa[2] = q[0], G_y, q[2] + rl[9]
            qda[0], qda[1], qda[2], qda[3] = qd[0], qd[1], qd[2], 1.0
            phid, psid = _linkage_motion_into(qa, qda, S_a, G_z, phi + rl[6], Omega, Wvec[j], Wax[j])
            G = Wvec[j, 3]
            # the contacts carried by R = R_z(psi_t) R_x(phi_t) about the wheelset's centre (T12)
            cps, sps = np.cos(rl[9]), np.sin(rl[9])
            RT[0, 0], RT[0, 1], RT[0, 2] = cps, -sps * c, sps * sn
            RT[1, 0], RT[1, 1], RT[1, 2] = sps, cps * c, -cps * sn
            RT[2, 0], RT[2, 1], RT[2, 2] = 0.0, sn, c
            G_r0, G_r1, G_r2 = q[0], y_r, z_r
            for k in range(2):  # pts = G + RT (pts - G_r), t_y = RT t_y, n = RT n (_matvec's sums)
                d0, d1, d2 = pts[k, 0] - G_r0, pts[k, 1] - G_r1, pts[k, 2] - G_r2
                ty0, ty1, ty2 = t_y[k, 0], t_y[k, 1], t_y[k, 2]
                n0, n1, n2 = nrm[k, 0], nrm[k, 1], nrm[k, 2]
                for i in range(3):
                    pts[k, i] = G[i] + (RT[i, 0] * d0 + RT[i, 1] * d1 + RT[i, 2] * d2)
                    t_y[k, i] = RT[i, 0] * ty0 + RT[i, 1] * ty1 + RT[i, 2] * ty2
                    nrm[k, i] = RT[i, 0] * n0 + RT[i, 1] * n1 + RT[i, 2] * n2
                    Wtx[j, k, i] = RT[i, 0]
            for i in range(3):
                Wlat[j, i] = RT[i, 1]
            if rail_geometry:
                P = np.empty((4, 3))
                _rail_pose(tc, tg, tg[4] + x + ta[j], P)
                _rail_velocity(RAIL_GEOMETRY, P, V, np.array([G[0], G[1] - rl[0], G[2] - rl[1]]), Wrv[j])
        else:
            phid, psid = _linkage_motion_into(q, qd, S, z, phi, Omega, Wvec[j], Wax[j])
        e_phi, e_s, e_3, G, v_G, w_f = Wvec[j, 0], Wvec[j, 1], Wvec[j, 2], Wvec[j, 3], Wvec[j, 4], Wvec[j, 5]
        WS[j] = S
        Wsd[j] = sdot
        Wpts[j, 0], Wpts[j, 1], Wpts[j, 2] = pts, t_y, nrm
        Wsc[j, 0], Wsc[j, 1], Wsc[j, 2] = phid, psid, Omega
        if wf[j, 6] != 0.0:  # the dead-band flange spring of railcore.flange on the frame link
            dlt, kf, wfl = wf[j, 7], wf[j, 8], wf[j, 9]
            if track:  # each flange against its own rail, its branch where it is
                y_l, y_rr = q[1] - 0.5 * g_t, q[1] + 0.5 * g_t
                Wfl[j, 0] = -kf * _ramp(y_l - dlt, wfl, _flange_branch(y_l - dlt, wfl)) if y_l > 0.0 else 0.0
                Wfl[j, 1] = kf * _ramp(-y_rr - dlt, wfl, _flange_branch(-y_rr - dlt, wfl)) if y_rr < 0.0 else 0.0
            else:
                reg = wr[j, 2] + regions[j]
                Wfl[j, 0] = -kf * _ramp(q[1] - dlt, wfl, reg_flange[reg, 0])
                Wfl[j, 1] = kf * _ramp(-q[1] - dlt, wfl, reg_flange[reg, 1])
                if q[1] > 0.0:
                    Wfl[j, 0], Wfl[j, 1] = Wfl[j, 0] + Wfl[j, 1], 0.0
                else:
                    Wfl[j, 0], Wfl[j, 1] = 0.0, Wfl[j, 0] + Wfl[j, 1]
            Wsc[j, 3] = -kf * (_ramp(q[1] - dlt, wfl, reg_flange[wr[j, 2] + regions[j], 0])
                               - _ramp(-q[1] - dlt, wfl, reg_flange[wr[j, 2] + regions[j], 1])) if not track \
                else Wfl[j, 0] + Wfl[j, 1]
        for i in range(3):
            dc[b, i] = G[i] - bf[b, 4 + i]
            R[b, i, 0], R[b, i, 1], R[b, i, 2] = e_phi[i], e_s[i], e_3[i]  # R_z(psi) R_x(phi)
        om[b] = w_f
        cd[b] = v_G
    th, thd, E = np.empty(6), np.empty(6), np.empty((3, 3))
    for b in range(nb):
        if bi[b, 0] == 1:
            _floating_motion_into(bi, bf, state, n, b, th, thd, E, R[b], om[b], dc[b], cd[b])
    return dc, R, om, cd, WS, Wsd, Wax, Wvec, Wsc, Wpts, Whz, Wtx, Wlat, Wfl, Wrv


@_jit
def _floating_motion_into(bi, bf, state, n, b, th, thd, E, R_b, om_b, dc_b, cd_b):
    """Floating body b's pose and motion at ``state`` = [q; q'; ...] (n coordinates): its rotation
    R_b, angular velocity om_b, displacement dc_b and velocity cd_b of the CG (eq. V1), with
    ``th``, ``thd`` (6) its six joint values and rates and ``E`` (3 x 3) as scratch."""
    th[:], thd[:] = 0.0, 0.0
    off = bi[b, 1]
    for k in range(bi[b, 2]):  # locked joints stay at the reference (eq. V3)
        th[bi[b, 4 + k]] = state[off + k]
        thd[bi[b, 4 + k]] = state[n + off + k]
    _floating_pose_into(th, thd, R_b, E, om_b)
    for i in range(3):
        # the displacement as the floating chain forms it, (c_ref + x) - c_ref: the same rounding
        # as the reference (1e-15 m at a 9.5 m bogie position, which the 3e7 N/m longitudinal
        # primary turns into 1e-11 m/s^2 of the wheelsets' x'' otherwise)
        dc_b[i] = (bf[b, 4 + i] + th[i]) - bf[b, 4 + i]
        cd_b[i] = thd[i]


@_jit
def _vloads(M, dc, R, om, cd, sd, sdot, dforce):
    """Moments about the CG (N m) and forces (N) on every body's carrying link of gravity (V6),
    the force elements (V4-V5, law A1) and the Maxwell yaw dampers at dashpot elongations ``sd``
    (Y1-Y2, law A2): (n_b x 3, n_b x 3). Each damper's s' (Y3, m/s) goes into ``sdot`` and its
    axial force on the lower body (N) into ``dforce``."""
    bi, bf, wi, wf, wcf, wr, ei, ef, brk, reg_interval, reg_flange, edges, origin, coef, gv, di, df = M
    nb = bi.shape[0]
    Mw = np.zeros((nb, 3))
    Fw = np.zeros((nb, 3))
    for b in range(nb):
        Fw[b, 2] = -bf[b, 0] * gv[0]
    # one set of point buffers for all elements (no temporaries in the loop: it is O(n_e) per
    # evaluation and its cost was the allocations, not the arithmetic)
    r_l, u_l, v_l = np.empty(3), np.empty(3), np.empty(3)
    r_u, u_u, v_u = np.zeros(3), np.zeros(3), np.zeros(3)  # zero: the moving frame's fixed point
    f = np.empty(3)
    for e in range(ei.shape[0]):
        lo, up = ei[e, 0], ei[e, 1]
        _point_motion(dc, R, om, cd, lo, ef[e, 0:3], r_l, u_l, v_l)
        if up >= 0:
            _point_motion(dc, R, om, cd, up, ef[e, 3:6], r_u, u_u, v_u)
        else:
            r_u[:], u_u[:], v_u[:] = 0.0, 0.0, 0.0
        _spring_damper_force_into(ef[e, 12:15], ef[e, 6:9], ef[e, 9:12], u_l, u_u, v_l, v_u, f)
        _add_wrench(Mw, Fw, lo, r_l, f, 1.0)
        if up >= 0:
            _add_wrench(Mw, Fw, up, r_u, f, -1.0)
    for e in range(di.shape[0]):
        lo, up = di[e, 0], di[e, 1]
        _point_motion(dc, R, om, cd, lo, df[e, 0:3], r_l, u_l, v_l)
        if up >= 0:
            _point_motion(dc, R, om, cd, up, df[e, 3:6], r_u, u_u, v_u)
        else:
            r_u[:], u_u[:], v_u[:] = 0.0, 0.0, 0.0
        ax = df[e, 6:9]
        d = ax[0] * (u_l[0] - u_u[0]) + ax[1] * (u_l[1] - u_u[1]) + ax[2] * (u_l[2] - u_u[2])  # (Y1)
        fa = _maxwell_force(df[e, 10], d, sd[e])
        sdot[e] = _maxwell_rate(df[e, 9], df[e, 10], d, sd[e])
        dforce[e] = fa
        for i in range(3):
            f[i] = fa * ax[i]
        _add_wrench(Mw, Fw, lo, r_l, f, 1.0)
        if up >= 0:
            _add_wrench(Mw, Fw, up, r_u, f, -1.0)
    return Mw, Fw


@_jit
def _vdynamics(state, V, regions, M, guess, solve, qdd, wout, sdot, dforce):
    """:func:`_vdynamics_t` on nominal track."""
    _vdynamics_t(state, V, regions, M, guess, solve, qdd, wout, sdot, dforce, _NO_COEF, _NO_GRID,
                 np.zeros(M[2].shape[0]), 0.0, 0.0, False)


@_jit
def _vdynamics_rows(X, V, regions, M, guess, qdd, wout, sdot, dforce, out):
    """:func:`_vdynamics` (loads not solved) at every row of ``X`` (k x [q; q'; s]): row i of ``out``
    (k x (n + n_d)) is [q''; s'] there, ``qdd``, ``wout``, ``sdot``, ``dforce`` the scratch of each
    call (the linearization's many evaluations in one call instead of one dispatch each)."""
    n = qdd.shape[0]
    for i in range(X.shape[0]):
        _vdynamics(X[i], V, regions, M, guess, False, qdd, wout, sdot, dforce)
        for j in range(n):
            out[i, j] = qdd[j]
        for j in range(sdot.shape[0]):
            out[i, n + j] = sdot[j]


@_jit
def _vdynamics_t(state, V, regions, M, guess, solve, qdd, wout, sdot, dforce, tc, tg, ta, x, a, track):
    """The vehicle's forward dynamics at ``state`` = [q; q'; s]: q'' into ``qdd`` (n), and per
    wheelset into ``wout`` (n_w x 5, or 7) its normal loads (left, right; N), the balance residual of
    (D2) (N), the load passes and whether they converged (1/0) (and, with 7 columns, its guiding
    forces Y_left, Y_right, N, eq. T14); per yaw damper s' (m/s) into ``sdot`` and its axial force
    (N) into ``dforce``.

    ``regions`` (n_w): each wheelset's region (its table interval and flange branches);
    ``guess`` (n_w x 2) starts the load iteration; ``solve``: solve the loads (iterated with a
    load-dependent law, once otherwise; else they stay at ``guess``). ``track``, (tc, tg, ta), x,
    a: the displaced rails (:func:`_vkinematics_t`)."""
    bi, bf, wi, wf, wcf, wr, ei, ef, brk, reg_interval, reg_flange, edges, origin, coef, gv, di, df = M
    dc, R, om, cd, WS, Wsd, Wax, Wvec, Wsc, Wpts, Whz, Wtx, Wlat, Wfl, Wrv = _vkinematics_t(
        state, V, regions, M, tc, tg, ta, x, a, track)
    Mw, Fw = _vloads(M, dc, R, om, cd, state[2 * _n_dof(bi):], sdot, dforce)
    tmp = np.empty(14)
    for j in range(wi.shape[0]):
        b = wi[j, 0]
        off = bi[b, 1]
        F_f = Fw[b].copy()
        F_f[1] += Wsc[j, 3]
        _linkage_solve(bf[b, 0], bf[b, 1], bf[b, 2], bf[b, 3], Wsc[j, 2], V, WS[j], Wsd[j], Wax[j],
                       Wvec[j, 0], Wvec[j, 1], Wvec[j, 2], Wvec[j, 3], Wvec[j, 4], Wvec[j, 5], Wvec[j, 6],
                       Wsc[j, 0], Wsc[j, 1], Wpts[j, 0], Wtx[j], Wpts[j, 1], Wpts[j, 2], wcf[j], wi[j, 3] != 0, Whz[j],
                       wf[j, 5], wi[j, 2], wf[j, 4], Mw[b], F_f, guess[j], MAX_ITER, solve, Wrv[j], tmp)
        qdd[off], qdd[off + 1], qdd[off + 2] = tmp[0], tmp[1], tmp[2]
        for i in range(5):
            wout[j, i] = tmp[3 + i]
        if wout.shape[1] >= 7:  # (T14): each wheel's rail force along the track plane's lateral axis
            for k in range(2):
                Y = Wfl[j, k] * Wlat[j, 1]
                for i in range(3):
                    Y += (tmp[3 + k] * Wpts[j, 2, k, i] + tmp[8 + 3 * k + i]) * Wlat[j, i]
                wout[j, 5 + k] = Y
    n = _n_dof(bi)
    # one set of buffers for all floating bodies (no temporaries per body: see _vloads)
    thd = np.empty(6)
    E = np.empty((3, 3))
    J = np.empty((3, 3))
    M6 = np.zeros((6, 6))
    r6 = np.empty(6)
    Mf = np.empty((6, 6))
    rf = np.empty(6)
    for b in range(bi.shape[0]):
        if bi[b, 0] != 1:
            continue
        # rigid-body Newton-Euler in the Z-Y-X joints, all at the CG (the floating chain's DeNOC
        # equations): blockdiag(m 1, E^T J E) theta'' = [F; E^T (M - J alpha_b - omega x J omega)];
        # R and omega are the carrying link's of the kinematics (_floating_pose of the same joints)
        off, nc = bi[b, 1], bi[b, 2]
        psi, chi = 0.0, 0.0  # locked joints stay at the reference (eq. V3)
        thd[:] = 0.0
        for k in range(nc):
            jt = bi[b, 4 + k]
            thd[jt] = state[n + off + k]
            if jt == 3:
                psi = state[off + k]
            elif jt == 4:
                chi = state[off + k]
        _euler_axes(np.cos(psi), np.sin(psi), np.cos(chi), np.sin(chi), E)
        Rb, omb = R[b], om[b]
        for i in range(3):
            for k in range(3):
                acc = 0.0
                for l in range(3):
                    acc += Rb[i, l] * bf[b, 1 + l] * Rb[k, l]
                J[i, k] = acc
        # the twist of the link before the roll joint, w_b = psi' e_psi + chi' e_chi, and
        # alpha_b = chi' psi' e_psi x e_chi + phi' w_b x e_phi (the products in _cross's order)
        w0 = thd[3] * E[0, 0] + thd[4] * E[0, 1]
        w1 = thd[3] * E[1, 0] + thd[4] * E[1, 1]
        w2 = thd[3] * E[2, 0] + thd[4] * E[2, 1]
        pc = thd[4] * thd[3]
        a0 = pc * (E[1, 0] * E[2, 1] - E[2, 0] * E[1, 1]) + thd[5] * (w1 * E[2, 2] - w2 * E[1, 2])
        a1 = pc * (E[2, 0] * E[0, 1] - E[0, 0] * E[2, 1]) + thd[5] * (w2 * E[0, 2] - w0 * E[2, 2])
        a2 = pc * (E[0, 0] * E[1, 1] - E[1, 0] * E[0, 1]) + thd[5] * (w0 * E[1, 2] - w1 * E[0, 2])
        # rest = M - (J alpha_b + omega x J omega)
        Ja0 = J[0, 0] * a0 + J[0, 1] * a1 + J[0, 2] * a2
        Ja1 = J[1, 0] * a0 + J[1, 1] * a1 + J[1, 2] * a2
        Ja2 = J[2, 0] * a0 + J[2, 1] * a1 + J[2, 2] * a2
        Jw0 = J[0, 0] * omb[0] + J[0, 1] * omb[1] + J[0, 2] * omb[2]
        Jw1 = J[1, 0] * omb[0] + J[1, 1] * omb[1] + J[1, 2] * omb[2]
        Jw2 = J[2, 0] * omb[0] + J[2, 1] * omb[1] + J[2, 2] * omb[2]
        rest0 = Mw[b, 0] - (Ja0 + (omb[1] * Jw2 - omb[2] * Jw1))
        rest1 = Mw[b, 1] - (Ja1 + (omb[2] * Jw0 - omb[0] * Jw2))
        rest2 = Mw[b, 2] - (Ja2 + (omb[0] * Jw1 - omb[1] * Jw0))
        for i in range(3):
            M6[i, i] = bf[b, 0]
            r6[i] = Fw[b, i]
            JE0 = J[0, 0] * E[0, i] + J[0, 1] * E[1, i] + J[0, 2] * E[2, i]
            JE1 = J[1, 0] * E[0, i] + J[1, 1] * E[1, i] + J[1, 2] * E[2, i]
            JE2 = J[2, 0] * E[0, i] + J[2, 1] * E[1, i] + J[2, 2] * E[2, i]
            for k in range(3):
                M6[3 + k, 3 + i] = E[0, k] * JE0 + E[1, k] * JE1 + E[2, k] * JE2
            r6[3 + i] = E[0, i] * rest0 + E[1, i] * rest1 + E[2, i] * rest2
        for k in range(nc):
            rf[k] = r6[bi[b, 4 + k]]
            for l in range(nc):
                Mf[k, l] = M6[bi[b, 4 + k], bi[b, 4 + l]]
        x = _solve(Mf[:nc, :nc], rf[:nc])
        for k in range(nc):
            qdd[off + k] = x[k]


@_jit
def _vderived(states, speeds, xs, rate, regions, M, guess, T, qdd, wout, sdot, dforce, solve):
    """:func:`_vdynamics_t` with the loads solved at every output sample (a run's derived outputs):
    ``states`` (n_t x n_s), ``speeds``, ``xs`` (distances run, m), ``regions`` (n_t x n_w); into
    ``qdd`` (n_t x n), ``wout`` (n_t x n_w x 7), ``sdot``, ``dforce`` (n_t x n_d). Each sample's
    load iteration starts from the previous one's (``guess``, updated); ``solve`` 1 the plain
    load loop, 2 its cheaper equal (:func:`native_model.wheelset.compiled_kernels._load_passes`)."""
    for k in range(states.shape[0]):
        _vdynamics_t(states[k], speeds[k], regions[k], M, guess, solve, qdd[k], wout[k], sdot[k], dforce[k],
                     T[0], T[1], T[2], xs[k], rate, T[3][0] != 0.0)
        for j in range(guess.shape[0]):
            guess[j, 0], guess[j, 1] = wout[k, j, 0], wout[k, j, 1]


@_jit
def _vrhs(state, V, regions, M, guess, solve, out, T, x, a):
    """d/dt [q; q'; s] into ``out`` (2 n + n_d); with ``solve`` the converged normal loads replace
    ``guess`` (the next evaluation starts from them). ``T`` = (coef, grid, arms, on): the track
    input (on: a 1-array, 1.0 with irregular track), ``x`` the distance run (m), ``a`` dV/dt."""
    n = _n_dof(M[0])
    nw = M[2].shape[0]
    nd = M[15].shape[0]
    qdd = np.empty(n)
    wout = np.empty((nw, 5))
    sdot = np.empty(nd)
    dforce = np.empty(nd)
    _vdynamics_t(state, V, regions, M, guess, solve, qdd, wout, sdot, dforce, T[0], T[1], T[2], x, a, T[3][0] != 0.0)
    if solve:
        for j in range(nw):
            guess[j, 0], guess[j, 1] = wout[j, 0], wout[j, 1]
    for i in range(n):
        out[i] = state[n + i]
        out[n + i] = qdd[i]
    for i in range(nd):
        out[2 * n + i] = sdot[i]
    return wout


@_jit
def _held_value(hold, i, d, tau):
    """Row i's held cubic (eq. P2; ``hold`` n_r x 4 x 3 monomial coefficients) in direction d at
    tau = t - t0, s (Horner)."""
    return hold[i, 0, d] + tau * (hold[i, 1, d] + tau * (hold[i, 2, d] + tau * hold[i, 3, d]))


@_jit
def _hold_couplers(M, rows, hold, t0, t):
    """Set the elements' (M[7]) rows ``rows`` to their held preloads at time t: the cubic ``hold``
    (n_r x 4 x 3; N, N/s, N/s^2, N/s^3) in t - t0 (eq. P2 of docs/trainsets.md, the partitioned
    trainset's couplers held at the neighbouring cars' motion). No rows (the monolithic run): nothing."""
    ef = M[7]
    tau = t - t0
    for i in range(rows.shape[0]):
        for d in range(3):
            ef[rows[i], 12 + d] = _held_value(hold, i, d, tau)


@_jit
def _vstages(t, s, h, V0, rate, regions, M, guess, solve, K, A, C, T, rows, hold, t0):
    """Stages 2..6 of one step from K[0] = f(t, s) (K[6] is left for f at the end); the held
    couplers (:func:`_hold_couplers`) at each stage's time."""
    n = s.size
    tmp = np.empty(n)
    ys = np.empty(n)
    for st in range(1, 6):
        ys[:] = s
        for j in range(st):
            a = A[st, j]
            if a != 0.0:
                for i in range(n):
                    ys[i] += h * a * K[j, i]
        ts = t + C[st] * h
        _hold_couplers(M, rows, hold, t0, ts)
        _vrhs(ys, V0 + rate * ts, regions, M, guess, solve, tmp, T, V0 * ts + 0.5 * rate * ts * ts, rate)
        K[st] = tmp


@_jit
def _group_error_norm(E, K, state, s_new, h, atol, rtol, group, n_groups, acc):
    """The largest over groups of state components of the RMS of the Dormand-Prince error
    estimate in the group, each component scaled as in :func:`_rk_error_norm` (SciPy's RK45
    norm), which it is for one group. ``group`` (n): each component's group (0 .. n_groups - 1),
    ``acc`` (2 n_groups): scratch.

    For a trainset with one group per car (its q, q' and dashpot elongations) this is a per-car
    norm: every car's local error is held to the tolerance as if it ran alone, whatever the
    number of cars (the whole state's RMS divides a disturbed car's error among the quiet cars'
    components, so its tolerance would widen as sqrt(N) with the number of cars)."""
    if n_groups <= 1:
        return _rk_error_norm(E, K, state, s_new, h, atol, rtol)
    acc[:] = 0.0
    for i in range(state.shape[0]):
        e = 0.0
        for j in range(7):
            e += E[j] * K[j, i]
        sc = atol + rtol * max(abs(state[i]), abs(s_new[i]))
        acc[group[i]] += (h * e / sc) ** 2
        acc[n_groups + group[i]] += 1.0
    norm = 0.0
    for g in range(n_groups):
        if acc[n_groups + g] > 0.0:
            norm = max(norm, acc[g] / acc[n_groups + g])
    return math.sqrt(norm)


@_jit
def _vintegrate(state, t, t_end, h, regions, V0, rate, rtol, atol, t_out, out, n_done, y_stop, climb,
                max_steps, M, solve, A, B, C, E, P, counters, carry, guess, f0, where, T, group, n_groups, crossing,
                ctrl, rows, hold, t0, t_pause, dout):
    """Advance ``state`` (in place) from t towards t_end, at most ``max_steps`` accepted steps:
    the suspended wheelset's integrator (native_model.wheelset.compiled_kernels._integrate) with
    one region per wheelset.

    Every accepted step's dense output is searched for the first event over all wheelsets: a
    wheelset's y leaving its region, |w1.y| reaching ``y_stop`` (> 0), or any |y| reaching
    ``climb`` (> 0, the cones' flange-climb limit). At a region's end ``crossing`` 1 ("dense")
    accepts the step up to the crossing on its dense output, 0 ("redo") cuts the step back to the
    crossing and redoes it; then that wheelset switches region and f0 is evaluated there.
    ``ctrl`` (5): the step-size controller's constants (compiled_simulation.CONTROL). Writes the dense output at the times
    ``t_out[n_done:]`` into ``out`` (n_out x 2n). Returns (code, t, h, n_done); ``where[0]`` is
    the wheelset of a LEFT_TABLE or stop. ``counters`` accumulates [evaluations, accepted,
    rejected, crossings, cut-backs, load passes]; ``carry`` = [error norm, last trial rejected, f0
    valid], ``guess`` (n_w x 2), ``f0`` (2n) and ``regions`` go from one call to the next (the
    results do not depend on the chunking). ``T``: the track input (:func:`_vrhs`). ``group``
    (2n + n_d), ``n_groups``: the error norm's groups of state components (one: SciPy's RMS norm
    of the whole state; :func:`_group_error_norm`). ``rows``, ``hold``, ``t0``: elements held at
    given preloads at every evaluation (:func:`_hold_couplers`; a partitioned trainset's car, its
    couplers to the neighbours; none in a monolithic run). ``t_pause``: the call also ends (CHUNK_END)
    after the first accepted step that ends at or past it, the step not cut to it (a partitioned
    car's macro boundary, read from the dense output; t_end for none). ``dout`` (n_out x 2n, or
    0 rows for none): the dense output's rate d/dt [q; q'; s] at the output times."""
    bi, bf, wi, wf, wcf, wr, ei, ef, brk, reg_interval, reg_flange, edges, origin, coef, gv, di, df = M
    n = state.size
    nw = wi.shape[0]
    yi = np.empty(nw, np.int64)
    for j in range(nw):
        yi[j] = bi[wi[j, 0], 1] + 1
    K = np.empty((7, n))
    s_new = np.empty(n)
    Q = np.empty((n, 4))
    tmp = np.empty(n)
    norm_acc = np.empty(2 * max(n_groups, 1))
    err_old = carry[0]
    rejected = carry[1] != 0.0
    if carry[2] == 0.0:
        _hold_couplers(M, rows, hold, t0, t)
        _vrhs(state, V0 + rate * t, regions, M, guess, solve, f0, T, V0 * t + 0.5 * rate * t * t, rate)
        counters[0] += 1
    steps = 0
    landing = False  # the current h was cut to reach a crossing of wheelset tj in direction tk
    tj, tk = -1, 0
    h_pre = h
    code = DONE
    while t < t_end:
        code, h, h_min = _step_checks(f0, t, t_end, h, steps, max_steps, t_pause, landing)
        if code != DONE:
            break
        K[0] = f0
        _vstages(t, state, h, V0, rate, regions, M, guess, solve, K, A, C, T, rows, hold, t0)
        _rk_solution(state, h, K, B, s_new)
        _hold_couplers(M, rows, hold, t0, t + h)
        wo = _vrhs(s_new, V0 + rate * (t + h), regions, M, guess, solve, tmp, T, V0 * (t + h) + 0.5 * rate * (t + h) ** 2,
                   rate)
        K[6] = tmp
        counters[0] += 6
        for j in range(nw):
            counters[5] += int(wo[j, 3])
        norm = _group_error_norm(E, K, state, s_new, h, atol, rtol, group, n_groups, norm_acc)
        if not math.isfinite(norm) or norm > 1.0:
            h = _rejected_h(norm, h, rejected, ctrl)
            counters[2] += 1
            landing = False
            rejected = True
            continue
        _rk_dense_coefficients(K, P, Q)
        # the first event along the step, over all wheelsets
        x_ev, kind_ev, j_ev, climb_ev = 1.0, 0, -1, False
        for j in range(nw):
            r, b0, nbrk = regions[j], wr[j, 0], wr[j, 1]
            lo = brk[b0 + r - 1] if r > 0 else -np.inf
            hi = brk[b0 + r] if r < nbrk else np.inf
            if landing and j == tj:
                lo, hi = -np.inf, np.inf  # cut back to its crossing: it switches, whatever the rounding
            else:
                # a step may start a rounding beyond its region (a landing ends at the crossing
                # only to rounding): the region extends to the start, so that moving back inside
                # is no exit and moving further out is one at once
                y0 = state[yi[j]]
                lo, hi = min(lo, y0), max(hi, y0)
            thr, is_climb = climb, climb > 0.0
            if j == 0 and y_stop > 0.0 and (climb <= 0.0 or y_stop < climb):
                thr, is_climb = y_stop, False
            x, kind = _first_exit_at(state, Q, h, yi[j], lo, hi, thr)
            if kind != 0 and x < x_ev:
                x_ev, kind_ev, j_ev, climb_ev = x, kind, j, is_climb
        act = _event_action(kind_ev, x_ev, h, h_min, crossing)
        if act == _SWITCH_NOW:  # on its boundary already (to rounding): switch now, redo
            regions[j_ev] += kind_ev
            _hold_couplers(M, rows, hold, t0, t)
            _vrhs(state, V0 + rate * t, regions, M, guess, solve, f0, T, V0 * t + 0.5 * rate * t * t, rate)
            counters[0] += 1
            continue
        if act == _CUT_BACK:  # redo the step up to the crossing on this region's polynomials
            h, h_pre = _cut_back(h, x_ev, h_pre, landing)
            landing, tj, tk = True, j_ev, kind_ev
            counters[4] += 1
            continue
        # "dense": the step was taken on the old region's smooth continuation and accepted by its
        # error estimate; its dense output up to the crossing is that solution: accept the step
        # up to there and go on in the next region from the crossing
        x_end, stop, dense_cross, switched = _accepted_end(act, x_ev, landing)
        if dense_cross:
            tj, tk = j_ev, kind_ev
        landing = False
        t_new = t + x_end * h
        n_done = _write_outputs(state, Q, t, h, t_new, t_out, out, n_done, tmp, dout)
        _end_state(state, s_new, Q, x_end, h, not (stop or dense_cross), tmp)
        t = t_new
        counters[1] += 1
        if stop:
            code = CLIMBED if climb_ev else STOPPED
            where[0] = j_ev
            break
        steps += 1
        left = -1
        for j in range(nw):
            if state[yi[j]] < wf[j, 10] or state[yi[j]] > wf[j, 11]:
                left = j
                break
        if left >= 0:
            code = LEFT_TABLE
            where[0] = left
            break
        if switched:
            regions[tj] += tk
            counters[3] += 1
            _hold_couplers(M, rows, hold, t0, t)
            _vrhs(state, V0 + rate * t, regions, M, guess, solve, f0, T, V0 * t + 0.5 * rate * t * t, rate)  # the new polynomials
            counters[0] += 1
        else:
            f0[:] = K[6]  # first same as last
        h = _next_h(h, h_pre, norm, err_old, rejected, switched, dense_cross, ctrl)
        err_old = max(norm, 1e-4)
        rejected = False
    carry[0] = err_old
    carry[1] = 1.0 if rejected else 0.0
    carry[2] = 1.0
    return code, t, h, n_done


@_jit
def _held_preload(bi, bf, state, b, arm, f0, k, c, out):
    """Eq. (P1) of docs/trainsets.md into ``out`` (3): f_0 + k o u + c o u' of the point at body-axes
    ``arm`` of the floating body ``b`` (a carbody) of the compiled model (bi, bf) at ``state`` =
    [q; q'; ...]: law (A1) with the lower end at rest. u, u' (eq. V4) by the kernels' kinematics of
    a floating body (its pose and :func:`_point_motion`), without the wheelsets' linkage solve."""
    th, thd, E = np.empty(6), np.empty(6), np.empty((3, 3))
    R, om, dc, cd = np.empty((1, 3, 3)), np.empty((1, 3)), np.empty((1, 3)), np.empty((1, 3))
    _floating_motion_into(bi, bf, state, _n_dof(bi), b, th, thd, E, R[0], om[0], dc[0], cd[0])
    r, u, v, rest = np.empty(3), np.empty(3), np.empty(3), np.zeros(3)
    _point_motion(dc, R, om, cd, 0, arm, r, u, v)
    _spring_damper_force_into(f0, k, c, rest, u, rest, v, out)


@_jit
def _held_cubic(bi, bf, path, b, arm, f0, k, c, Vinv, first, out):
    """Eq. (P2) into ``out`` (4 x 3): the monomial coefficients of the cubic through (P1) at the
    neighbour's states ``path`` (4 x n_s) at the nodes (``Vinv`` the inverse of their Vandermonde
    matrix); node 0's value ``first`` (3) instead when finite (the previous macro step's cubic
    there: the held force continuous, the integrator's first-same-as-last evaluation still valid)."""
    vals = np.empty((4, 3))
    given = math.isfinite(first[0])
    for j in range(4):
        if j == 0 and given:
            for d in range(3):
                vals[0, d] = first[d]
        else:
            _held_preload(bi, bf, path[j], b, arm, f0, k, c, vals[j])
    for i in range(4):
        for d in range(3):
            acc = 0.0
            for j in range(4):
                acc += Vinv[i, j] * vals[j, d]
            out[i, d] = acc


@_jit
def _predicted_path(hist, n, taus, H, W, hermite, out):
    """Eq. (P3) into ``out`` (4 x n_s): a car's states at T0 + ``taus`` from ``hist`` = [s(T0 - H);
    f(T0 - H); s(T0); f(T0)] (4 x n_s): the cubic Hermite (weights ``W``, 4 x 4) with ``hermite``,
    else the Taylor polynomial q + tau q' + tau^2 / 2 q'', q' + tau q'' from T0."""
    n_s = out.shape[1]
    for j in range(4):
        tau = taus[j]
        for i in range(n_s):
            if hermite:
                out[j, i] = W[j, 0] * hist[0, i] + W[j, 1] * H * hist[1, i] + W[j, 2] * hist[2, i] \
                    + W[j, 3] * H * hist[3, i]
            else:
                out[j, i] = hist[2, i] + tau * hist[3, i]
        if not hermite:
            for i in range(n):
                out[j, i] += 0.5 * tau * tau * hist[3, n + i]


@_jit
def _fit_holds(c, Ms, paths, holds, t0s, cpl_start, cpl_nc, cpl_nb, cpl_par, Vinv, T0, continuous):
    """Car c's held coupler cubics (eq. P2 at the neighbours' ``paths``) into ``holds[c]``, in t - T0;
    with ``continuous`` each one's value at T0 the car's previous cubic's there (in t - ``t0s[c]``)."""
    first = np.empty(3)
    hold = holds[c]
    for r in range(cpl_start[c], cpl_start[c + 1]):
        i = r - cpl_start[c]
        if continuous:
            tau = T0 - t0s[c]
            for d in range(3):
                first[d] = _held_value(hold, i, d, tau)
        else:
            first[0] = np.nan
        nc = cpl_nc[r]
        _held_cubic(Ms[nc][0], Ms[nc][1], paths[nc], cpl_nb[r], cpl_par[r, 9:12], cpl_par[r, 0:3],
                    cpl_par[r, 3:6], cpl_par[r, 6:9], Vinv, first, hold[i])
    t0s[c] = T0


@_jit
def _vpartitioned(Ms, states, regions, guesses, f0s, Ts, groups, rows, holds, outs, douts, hist, paths, solve,
                  carry, counters, where, ts, hs, t0s, n_done, cpl_start, cpl_nc, cpl_nb, cpl_par, index, full,
                  bounds, t_nodes, taus, W, Vinv, V0, rtol, atol, chunk_steps, crossing, iterations, A, B, C, E, P,
                  ctrl, saved):
    """The partitioned trainset's macro loop (docs/trainsets.md, "Partitioned time simulation", eqs.
    P1-P4): every car c its own :func:`_vintegrate` on its packed model ``Ms[c]``, its couplers
    held (``rows[c]``, ``holds[c]``) at the neighbours' predicted motion over the macro steps
    between ``bounds`` (n_macro + 1, s; H = bounds[1] - bounds[0]).

    Per car (typed lists): state, regions, load guess, f0, track arrays, error-norm groups, the held
    rows and cubics (n_r x 4 x 3), the dense output and its rate at ``t_nodes`` (T_k + (1, 2, 3) H
    / 3, 3 n_macro) of the current macro step and the next (6 x n_s, a window moved on by a macro
    step at each boundary, so that the cars' outputs stay in the caches), ``hist`` (4 x n_s: s, f at the last two boundaries), ``paths`` (4 x n_s,
    its states at T0 + ``taus``), and ``saved`` (its integrator's state for the relaxation
    passes). Per car (arrays, rows by car): ``solve``, ``carry`` (n x 3), ``counters`` (n x 6),
    ``where`` (n x 1), time ``ts``, step ``hs``, the held cubics' origin ``t0s``, ``n_done`` (rows
    of the window written).
    The couplers: car c's rows ``cpl_start[c]:cpl_start[c + 1]`` of the neighbour car ``cpl_nc``,
    its body ``cpl_nb`` and ``cpl_par`` (f0, k, c, arm; 12 each). ``index[c]``: the car's
    components in the trainset's state; ``full`` (n_macro + 1 x n_full) receives the boundaries'
    states (row 0 is the caller's). ``W``, ``Vinv``: the Hermite weights at T0 + taus and the inverse
    Vandermonde matrix of ``taus``. Returns (code, car, t, kernel calls): DONE, or a car's
    integrator's stop code, that car and its time."""
    N = len(Ms)
    n_macro = bounds.size - 1
    H = bounds[1] - bounds[0]
    calls = 0
    t_win = np.empty(6)  # the output times of the window: this macro step's nodes and the next one's
    for m in range(n_macro):
        T0, T1 = bounds[m], bounds[m + 1]
        last = m == n_macro - 1
        for j in range(6):
            t_win[j] = t_nodes[3 * m + j] if 3 * m + j < t_nodes.size else np.inf
        if m == 0:  # f at the start, the couplers held at the start's motion
            for c in range(N):
                for j in range(4):
                    paths[c][j] = states[c]
            for c in range(N):
                _fit_holds(c, Ms, paths, holds, t0s, cpl_start, cpl_nc, cpl_nb, cpl_par, Vinv, 0.0, False)
                _hold_couplers(Ms[c], rows[c], holds[c], 0.0, 0.0)
                _vrhs(states[c], V0, regions[c], Ms[c], guesses[c], solve[c], f0s[c], Ts[c], 0.0, 0.0)
                counters[c, 0] += 1
                carry[c, 2] = 1.0
                hist[c][2] = states[c]
                hist[c][3] = f0s[c]
        else:  # each car's state and rate at T0 from its dense output (it ran past T0, eq. P4)
            for c in range(N):
                hist[c][0] = hist[c][2]
                hist[c][1] = hist[c][3]
                hist[c][2] = outs[c][2]
                hist[c][3] = douts[c][2]
                for j in range(3, n_done[c]):  # the window moves on by a macro step
                    outs[c][j - 3] = outs[c][j]
                    douts[c][j - 3] = douts[c][j]
                n_done[c] -= 3
        for c in range(N):
            _predicted_path(hist[c], _n_dof(Ms[c][0]), taus, H, W, m > 0, paths[c])
        if iterations > 0:
            for c in range(N):
                sv = saved[c]
                n_s = states[c].size
                sv[0, :n_s] = states[c]
                sv[1, :n_s] = f0s[c]
                sv[2, :regions[c].size] = regions[c]
                sv[3, :2 * guesses[c].shape[0]] = guesses[c].ravel()
                sv[4, :holds[c].size] = holds[c].ravel()
                sv[5, :3] = carry[c]
                sv[5, 3], sv[5, 4], sv[5, 5], sv[5, 6] = ts[c], hs[c], t0s[c], n_done[c]
        for it in range(iterations + 1):
            if it > 0:
                for c in range(N):
                    sv = saved[c]
                    n_s = states[c].size
                    states[c][:] = sv[0, :n_s]
                    f0s[c][:] = sv[1, :n_s]
                    for j in range(regions[c].size):
                        regions[c][j] = int(sv[2, j])
                    g = guesses[c]
                    for j in range(g.shape[0]):
                        g[j, 0], g[j, 1] = sv[3, 2 * j], sv[3, 2 * j + 1]
                    hd = holds[c]
                    for j in range(hd.shape[0]):
                        for p in range(4):
                            for d in range(3):
                                hd[j, p, d] = sv[4, 12 * j + 3 * p + d]
                    carry[c, :] = sv[5, :3]
                    ts[c], hs[c], t0s[c], n_done[c] = sv[5, 3], sv[5, 4], sv[5, 5], int(sv[5, 6])
            for c in range(N):
                _fit_holds(c, Ms, paths, holds, t0s, cpl_start, cpl_nc, cpl_nb, cpl_par, Vinv, T0, m > 0)
                # the step that crosses T1 is not cut to it (it ends at most H past it), except at the end
                t_stop = T1 if last else min(T1 + H, bounds[n_macro])
                t, h, nd = ts[c], hs[c], n_done[c]
                h_before = h
                while True:
                    code, t, h, nd = _vintegrate(
                        states[c], t, t_stop, h, regions[c], V0, 0.0, rtol, atol, t_win, outs[c], nd, -1.0, -1.0,
                        chunk_steps, Ms[c], solve[c], A, B, C, E, P, counters[c], carry[c], guesses[c], f0s[c],
                        where[c], Ts[c], groups[c], 1, crossing, ctrl, rows[c], holds[c], T0, T1, douts[c])
                    calls += 1
                    if code != CHUNK_END or t >= T1:
                        break
                if code != DONE and code != CHUNK_END:
                    return code, c, t, calls
                if code == DONE and not last and h < 0.5 * h_before:
                    # the step was cut to H past T1: the next one starts from the controller's step
                    # before the cut, not from the cut's (that bound is not an accuracy limit)
                    h = h_before
                ts[c], hs[c], n_done[c] = t, h, nd
            if iterations > 0:  # the next pass holds the neighbours' dense output of this one
                for c in range(N):
                    paths[c][0] = hist[c][2]
                    for j in range(3):
                        paths[c][1 + j] = outs[c][j]
        for c in range(N):  # the boundary's state: the landed one, or the dense output's at T1
            src = states[c] if ts[c] == T1 else outs[c][2]
            ix = index[c]
            for i in range(ix.size):
                full[m + 1, ix[i]] = src[i]
    return DONE, -1, bounds[n_macro], calls


__all__ = ["CHUNK_END", "CLIMBED", "DONE", "GAUGE_POSE_SHA256", "LEFT_TABLE", "NOT_FINITE", "RAIL_VELOCITY_SHA256",
           "STEP_COLLAPSE", "STOPPED", "TRACK_INPUT_SHA256", "WHEELSET_KERNELS_SHA256", "gauge_pose_source_hash",
           "rail_velocity_source_hash", "track_input_source_hash", "wheelset_kernels_source_hash"]
