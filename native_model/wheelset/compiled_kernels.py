"""The numba kernels of the compiled wheelset: its equations of motion and their integrator.

:mod:`native_model.wheelset.compiled_dynamics` packs a model and explains the equations (C1-C3);
:mod:`native_model.wheelset.compiled_simulation` drives the integrator and explains it. The
jitted code of both lives here, in one file, because numba's on-disk cache is invalidated per
source file: an integrator cached in another file would keep calling a stale copy of the
equations after they change.

The per-contact law (creepages, Kalker's linear law, saturation, contact wrench) is not written
here: it is :mod:`railcore.contact_law`, plain Python, compiled below into numba twins that the
kernel calls (``_creepages``, ``_creep_forces``, ``_contact_wrench``). numba's cache of a kernel
does not notice an edit of a function it calls from another file (the stale copy above), so the
kernels' cache is stamped with that file: :data:`CONTACT_LAW_SHA256` is its SHA-256, and a
kernel is cached only while the file matches it (otherwise it is compiled afresh in every process,
with a warning, until the stamp is updated, which edits this file and so invalidates its cache;
``tests/test_contact_law.py`` fails on a stale stamp). See docs/compiled_dynamics.md.
"""

from __future__ import annotations

import hashlib
import math
import types
import warnings

import numba
import numpy as np

from railcore import contact_law as _contact_law

#: SHA-256 of railcore/contact_law.py, the per-contact law compiled into these kernels
CONTACT_LAW_SHA256 = "16f968b8d8d7a4a98e280eb71f9e187c260fd58b98103120b1e1eba3e1e88ef3"


def contact_law_source_hash() -> str:
    """SHA-256 of the source of :mod:`railcore.contact_law` as it is now."""
    with open(_contact_law.__file__, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


#: the on-disk cache is used only while the law compiled in is the law on disk
CACHE = contact_law_source_hash() == CONTACT_LAW_SHA256
if not CACHE:
    warnings.warn("railcore/contact_law.py does not match CONTACT_LAW_SHA256 in "
                  "native_model/wheelset/compiled_kernels.py: the compiled kernels are not cached "
                  "(compiled in every process) until the stamp is updated", RuntimeWarning, stacklevel=2)

#: complex step for S' q' (the table polynomials are analytic in y)
_STEP = 1e-30
#: rows of the z and phi columns of the table polynomials (native_model.wheelset.profile_kinematics)
_ZQ, _PHIQ = 0, 1

# ---------------------------------------------------------------------------------------------
# equations of motion (compiled_dynamics.py, eqs. C1-C3)

# error_model "numpy": a division by zero gives inf/nan (reported as NOT_FINITE with V and t), not a
# ZeroDivisionError from inside the kernel
_jit = numba.njit(cache=CACHE, nogil=True, error_model="numpy")


def _compiled_twins(module, names):
    """numba twins of the functions ``names`` of ``module``, each calling the others' twins (the
    same code objects, with globals in which the names are the twins). Not cached themselves: they
    are compiled into the kernels that call them, whose cache is stamped (module docstring)."""
    ns = dict(vars(module))
    twin = numba.njit(cache=False, nogil=True, error_model="numpy")
    for name in names:
        f = getattr(module, name)
        ns[name] = twin(types.FunctionType(f.__code__, ns, name, f.__defaults__, f.__closure__))
    return tuple(ns[name] for name in names)


_creepages, _creep_forces, _contact_wrench = _compiled_twins(
    _contact_law, ("creepages", "creep_forces", "contact_wrench", "saturate", "saturation_factor"))[:3]


@_jit
def _table(y, i, origin, coef):
    """All table quantities at real or complex y from the polynomial of interval i."""
    d = y - origin[i]
    c = coef[i]
    return ((c[0] * d + c[1]) * d + c[2]) * d + c[3]


@_jit
def _column(y, i, origin, coef, k):
    """Table quantity k at real or complex y from the polynomial of interval i (:func:`_table`'s
    entry k, the same operations, without the row)."""
    d = y - origin[i]
    c = coef[i]
    return ((c[0, k] * d + c[1, k]) * d + c[2, k]) * d + c[3, k]


@_jit
def _table_row(y, i, origin, coef):
    """:func:`_table` at real y, entry by entry into one row (no temporaries)."""
    nc = coef.shape[2]
    g = np.empty(nc)
    for k in range(nc):
        g[k] = _column(y, i, origin, coef, k)
    return g


@_jit
def _coupling(y, i, origin, coef):
    """(z, phi, z_y, phi_y) at y on interval i: table heights and the roll-centre links (P1)."""
    # contact points and normals (left s = +1, right s = -1), then the contact-triangle apex
    g2, g3 = _column(y, i, origin, coef, 2), _column(y, i, origin, coef, 3)
    g4, g5 = _column(y, i, origin, coef, 4), _column(y, i, origin, coef, 5)
    g6, g7 = _column(y, i, origin, coef, 6), _column(y, i, origin, coef, 7)
    sl, cl = np.sin(g2), np.cos(g2)
    sr, cr = np.sin(g3), np.cos(g3)
    nl0, nl1, nr0, nr1 = -sl, cl, sr, cr
    a, b, cc, e = nl0, -nr0, nl1, -nr1
    r0, r1 = g6 - g4, g7 - g5
    s = (r0 * e - b * r1) / (a * e - b * cc)
    yR, zR = g4 + s * nl0, g5 + s * nl1
    z, phi = _column(y, i, origin, coef, 0), _column(y, i, origin, coef, 1)
    phi_y = 1.0 / (zR - z)
    return z, phi, (y - yR) * phi_y, phi_y


@_jit
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@_jit
def _cross3(a0, a1, a2, b0, b1, b2):
    """a x b of two 3-vectors given by their components, as a tuple (no array: _cross's products)."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0

@_jit
def _dot(a, b):
    acc = 0.0
    for i in range(a.size):
        acc += a[i] * b[i]
    return acc


@_jit
def _matvec(M, v):
    out = np.zeros(M.shape[0])
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            out[i] += M[i, j] * v[j]
    return out


@_jit
def _tmatvec(M, v):
    """M^T v."""
    out = np.zeros(M.shape[1])
    for i in range(M.shape[0]):
        for j in range(M.shape[1]):
            out[j] += M[i, j] * v[i]
    return out


@_jit
def _tmatmat(A, B):
    """A^T B."""
    out = np.zeros((A.shape[1], B.shape[1]))
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            for k in range(B.shape[1]):
                out[j, k] += A[i, j] * B[i, k]
    return out


@_jit
def _solve(M, b):
    """M x = b by Gaussian elimination with partial pivoting (small dense systems)."""
    n = b.size
    a = M.copy()
    x = b.copy()
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(a[r, col]) > abs(a[piv, col]):
                piv = r
        if piv != col:
            for k in range(n):
                a[col, k], a[piv, k] = a[piv, k], a[col, k]
            x[col], x[piv] = x[piv], x[col]
        for r in range(col + 1, n):
            f = a[r, col] / a[col, col]
            for k in range(col, n):
                a[r, k] -= f * a[col, k]
            x[r] -= f * x[col]
    for col in range(n - 1, -1, -1):
        acc = x[col]
        for k in range(col + 1, n):
            acc -= a[col, k] * x[k]
        x[col] = acc / a[col, col]
    return x


@_jit
def _ramp(x, w, branch):
    """railcore.flange's ramp_w(x) on a given branch: 0 (zero), 1 (quadratic blend), 2 (x)."""
    if branch == 0:
        return 0.0
    if branch == 2:
        return x
    return (x + 0.5 * w) ** 2 / (2.0 * w)


# ---- the linkage's pieces, shared by the suspended wheelset (_dynamics) and every wheelset of a
# vehicle (native_model/vehicle/compiled_kernels.py): kinematics of the two contact geometries,
# the chain's motion, and the equations (C1-C3) with the load iteration for a given frame wrench

@_jit
def _table_linkage_into(y, yd, iv, origin, coef, S, sdot, g):
    """:func:`_table_linkage` into ``S`` (6 x 3), ``sdot`` (6) and ``g`` (the table row); returns
    (z, phi). The same operations, no temporaries."""
    cz, cphi, cz_y, cphi_y = _coupling(y + 0j, iv, origin, coef)
    z, phi, z_y, phi_y = cz.real, cphi.real, cz_y.real, cphi_y.real
    _, _, dz_y, dphi_y = _coupling(y + 1j * _STEP * yd, iv, origin, coef)
    for k in range(g.size):  # the complex row's real part, to the bit
        g[k] = _column(y, iv, origin, coef, k)
    S[:, :] = 0.0
    S[0, 0] = 1.0
    S[1, 1] = 1.0
    S[3, 2] = 1.0
    S[2, 1] = z_y
    S[4, 1] = phi_y
    sdot[:] = 0.0
    sdot[2] = dz_y.imag / _STEP * yd     # (S' q')_z = d(z_y)/dy y'^2
    sdot[4] = dphi_y.imag / _STEP * yd
    return z, phi


@_jit
def _table_linkage(y, yd, iv, origin, coef):
    """Tabulated linkage at (y, y'): z (m), phi (rad), S (6 x 3), S' q' (6) and the table row g.

    S has the two coupling entries z_y, phi_y of (P1); S' q' = (d z_y / dy, d phi_y / dy) y'^2
    by a complex step in y through the interval's polynomial (exact to rounding)."""
    S = np.empty((6, 3))
    sdot = np.empty(6)
    g = np.empty(coef.shape[2])
    z, phi = _table_linkage_into(y, yd, iv, origin, coef, S, sdot, g)
    return z, phi, S, sdot, g


@_jit
def _table_contact_side(x, y, psi, g, j, pts, t_y, nrm):
    """Contact j's (0 left, 1 right) point, lateral tangent and normal from the table row g into
    row j of ``pts``, ``t_y``, ``nrm``: track-aligned t_x = e_x, the point's x by the yaw (eq. P2)."""
    side = 1.0 if j == 0 else -1.0
    dlt_c = g[2 + j]
    Y_c, Z_c, r_s, dw = g[4 + 2 * j], g[5 + 2 * j], g[8 + j], g[10 + j]
    arm_l = side * (Y_c - y) - r_s * np.tan(dw)
    pts[j, 0], pts[j, 1], pts[j, 2] = x - side * arm_l * psi, Y_c, Z_c
    sd, cd = np.sin(dlt_c), np.cos(dlt_c)
    t_y[j, 0], t_y[j, 1], t_y[j, 2] = 0.0, cd, side * sd
    nrm[j, 0], nrm[j, 1], nrm[j, 2] = 0.0, -side * sd, cd


@_jit
def _table_contacts(x, y, psi, g):
    """Contact points, lateral tangents and normals (2 x 3 each; left, right) from the table row g:
    track-aligned t_x = e_x, the point's x by the yaw (eq. P2)."""
    pts = np.empty((2, 3))
    t_y = np.empty((2, 3))
    nrm = np.empty((2, 3))
    for j in range(2):
        _table_contact_side(x, y, psi, g, j, pts, t_y, nrm)
    return pts, t_y, nrm


@_jit
def _cone_contact(x, y, z, psi, phi, side, r_0, a, gamma):
    """railcore.geometry.cone_knife_edge.cone_rail_contact for the pose (x, y, z, psi, phi) (real
    or complex: numba compiles one twin per type): (gap (m), contact point (3), normal (3))."""
    cps, sps, cph, sph = np.cos(psi), np.sin(psi), np.cos(phi), np.sin(phi)
    # R = R_z(psi) R_x(phi), columns e_phi, e_s, e_3
    R00, R01, R02 = cps, -sps * cph, sps * sph
    R10, R11, R12 = sps, cps * cph, -cps * sph
    R20, R21, R22 = 0.0 * cps, sph, cph
    d0, d1, d2 = -x, side * a - y, -z
    u0 = R00 * d0 + R10 * d1 + R20 * d2          # R^T (rail origin - G)
    u1 = R01 * d0 + R11 * d1 + R21 * d2
    u2 = R02 * d0 + R12 * d1 + R22 * d2
    w0, w1, w2 = R00, R01, R02                   # R^T e_x
    alpha = w0 * w0 + w2 * w2
    beta = u0 * w0 + u2 * w2
    c = u0 * u0 + u2 * u2
    k = side * gamma * w1
    D = c - beta * beta / alpha
    tau = -k * np.sqrt(D / (alpha * (alpha - k * k)))
    t = tau - beta / alpha
    X0, X1, X2 = u0 + t * w0, u1 + t * w1, u2 + t * w2
    rho = np.sqrt(X0 * X0 + X2 * X2)
    root = np.sqrt(1.0 + gamma * gamma)
    gap = (rho + side * gamma * X1 - r_0 - gamma * a) / root
    o0, o1, o2 = X0 / rho / root, side * gamma / root + 0.0 * rho, X2 / rho / root
    # 3-tuples of one scalar type (numba compiles the real and the complex twin)
    n = (-(R00 * o0 + R01 * o1 + R02 * o2), -(R10 * o0 + R11 * o1 + R12 * o2), -(R20 * o0 + R21 * o1 + R22 * o2))
    point = (t, side * a + 0.0 * t, 0.0 * t)
    return gap, point, n


@_jit
def _cone_jacobian(like, x, y, z, psi, phi, pl, nl, pr, nr):
    """Frame-link constraint Jacobian J_c (2 x 6) of the two contacts: row c is
    [(p_c - G) x n_c; n_c] . the frame twist's columns [0; e_j] (slides), [e_z; 0], [e_phi; 0],
    0 (spin), all joints at G. ``like``: an array of the scalar type (real or complex)."""
    J = np.zeros((2, 6), dtype=like.dtype)
    cps, sps = np.cos(psi), np.sin(psi)
    for c in range(2):
        p = pl if c == 0 else pr
        n = nl if c == 0 else nr
        r0, r1, r2 = p[0] - x, p[1] - y, p[2] - z
        m0, m1, m2 = r1 * n[2] - r2 * n[1], r2 * n[0] - r0 * n[2], r0 * n[1] - r1 * n[0]
        J[c, 0], J[c, 1], J[c, 2] = n[0], n[1], n[2]
        J[c, 3] = m2
        J[c, 4] = m0 * cps + m1 * sps
    return J


@_jit
def _cone_pose(q, r_0, a, gamma, tol, max_iter, extra):
    """(z, phi, S (6 x 3)) of the exact cone linkage at q = (x, y, psi), real or complex:
    ExactConeKinematics.dependent (Newton from z = r_0, phi = y / l_eff, two extra steps for a
    complex q: ``extra`` = 2) and .coupling (S's dependent rows from the velocity constraints
    J_c S = 0).
    A pose off the treads gives nan (the caller reports a non-finite right-hand side)."""
    x, y, psi = q[0], q[1], q[2]
    l_eff = (a - r_0 * gamma) / gamma
    z = r_0 + 0.0 * y
    phi = y / l_eff
    ok = False
    for _ in range(max_iter):
        gl, pl, nl = _cone_contact(x, y, z, psi, phi, 1.0, r_0, a, gamma)
        gr, pr, nr = _cone_contact(x, y, z, psi, phi, -1.0, r_0, a, gamma)
        J = _cone_jacobian(q, x, y, z, psi, phi, pl, nl, pr, nr)
        a00, a01, a10, a11 = J[0, 2], J[0, 4], J[1, 2], J[1, 4]
        det = a00 * a11 - a01 * a10
        s0 = (a11 * gl - a01 * gr) / det
        s1 = (a00 * gr - a10 * gl) / det
        z = z - s0
        phi = phi - s1
        if max(abs(gl), abs(gr)) < tol * a:
            extra -= 1
            if extra < 0:
                ok = True
                break
    if not ok:
        z = z * np.nan
    gl, pl, nl = _cone_contact(x, y, z, psi, phi, 1.0, r_0, a, gamma)
    gr, pr, nr = _cone_contact(x, y, z, psi, phi, -1.0, r_0, a, gamma)
    J = _cone_jacobian(q, x, y, z, psi, phi, pl, nl, pr, nr)
    S = np.zeros((6, 3), dtype=q.dtype)
    S[0, 0] = 1.0
    S[1, 1] = 1.0
    S[3, 2] = 1.0
    a00, a01, a10, a11 = J[0, 2], J[0, 4], J[1, 2], J[1, 4]
    det = a00 * a11 - a01 * a10
    for col, jnt in ((0, 0), (1, 1), (2, 3)):
        b0, b1 = J[0, jnt], J[1, jnt]
        S[2, col] = -(a11 * b0 - a01 * b1) / det
        S[4, col] = -(a00 * b1 - a10 * b0) / det
    return z, phi, S, pl, nl, pr, nr


@_jit
def _cone_linkage(q, qd, r_0, a, gamma, tol, max_iter):
    """Exact cone linkage at (q, q'): z, phi, S, S' q' (complex step along q', exact to rounding,
    as native_model.wheelset.equations_of_motion.convective_joint_acceleration), the contact
    points, lateral tangents t_y = n x e_x and normals (2 x 3 each; left, right)."""
    z, phi, S, pl, nl, pr, nr = _cone_pose(q, r_0, a, gamma, tol, max_iter, 0)
    qc = q + 1j * _STEP * qd
    _, _, Sc, _, _, _, _ = _cone_pose(qc, r_0, a, gamma, tol, max_iter, 2)
    sdot = np.zeros(6)
    for i in range(6):
        acc = 0.0
        for col in range(3):
            acc += Sc[i, col].imag / _STEP * qd[col]
        sdot[i] = acc
    pts = np.empty((2, 3))
    t_y = np.empty((2, 3))
    nrm = np.empty((2, 3))
    for j in range(2):
        p = pl if j == 0 else pr
        n = nl if j == 0 else nr
        for i in range(3):
            pts[j, i] = p[i]
            nrm[j, i] = n[i]
        t_y[j, 0], t_y[j, 1], t_y[j, 2] = 0.0, n[2], -n[1]  # n x e_x
    return z, phi, S, sdot, pts, t_y, nrm


@_jit
def _linkage_motion_into(q, qd, S, z, phi, Omega, vec, axes):
    """:func:`_linkage_motion` into ``vec`` (7 x 3: e_phi, e_s, e_3, G, v_G, omega_f, omega_r) and
    ``axes`` (6 x 3), the same products without temporaries; returns (phi', psi')."""
    psi = q[2]
    cps, sps = np.cos(psi), np.sin(psi)
    cph, sph = np.cos(phi), np.sin(phi)
    vec[0, 0], vec[0, 1], vec[0, 2] = cps, sps, 0.0                 # e_phi
    vec[1, 0], vec[1, 1], vec[1, 2] = -sps * cph, cps * cph, sph    # e_s
    vec[2, 0], vec[2, 1], vec[2, 2] = sps * sph, -cps * sph, cph    # e_3
    vec[3, 0], vec[3, 1], vec[3, 2] = q[0], q[1], z                 # G
    th0, th1, th2, th3, th4 = 0.0, 0.0, 0.0, 0.0, 0.0  # joint rates without the spin, S q'
    for j in range(S.shape[1]):
        th0 += S[0, j] * qd[j]
        th1 += S[1, j] * qd[j]
        th2 += S[2, j] * qd[j]
        th3 += S[3, j] * qd[j]
        th4 += S[4, j] * qd[j]
    vec[4, 0], vec[4, 1], vec[4, 2] = th0, th1, th2                 # v_G
    for i in range(3):  # omega_f = th3 e_z + th4 e_phi, omega_r = omega_f + Omega e_s
        vec[5, i] = th3 * (1.0 if i == 2 else 0.0) + th4 * vec[0, i]
        vec[6, i] = vec[5, i] + Omega * vec[1, i]
    for i in range(3):
        axes[0, i] = 1.0 if i == 0 else 0.0
        axes[1, i] = 1.0 if i == 1 else 0.0
        axes[2, i] = 1.0 if i == 2 else 0.0
        axes[3, i] = 1.0 if i == 2 else 0.0
        axes[4, i] = vec[0, i]
        axes[5, i] = vec[1, i]
    return th4, th3


@_jit
def _linkage_motion(q, qd, S, z, phi, Omega):
    """The chain's axes and twists at (q, q'): G, e_phi (roll axis R_z e_x), e_s (axle
    R_z R_x e_y), e_3 (R_f e_z), the six joint axes (6 x 3), v_G, omega_f and omega_r."""
    vec = np.empty((7, 3))
    axes = np.empty((6, 3))
    phid, psid = _linkage_motion_into(q, qd, S, z, phi, Omega, vec, axes)
    return vec[3], vec[0], vec[1], vec[2], axes, vec[4], vec[5], vec[6], phid, psid


@_jit
def _inv3(M, out):
    """The inverse of a 3 x 3 matrix by its cofactors, into ``out`` (the load passes' two small
    symmetric positive definite systems, inverted once per evaluation instead of solved per pass)."""
    c00 = M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]
    c01 = M[1, 2] * M[2, 0] - M[1, 0] * M[2, 2]
    c02 = M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]
    det = M[0, 0] * c00 + M[0, 1] * c01 + M[0, 2] * c02
    out[0, 0], out[1, 0], out[2, 0] = c00 / det, c01 / det, c02 / det
    out[0, 1] = (M[0, 2] * M[2, 1] - M[0, 1] * M[2, 2]) / det
    out[1, 1] = (M[0, 0] * M[2, 2] - M[0, 2] * M[2, 0]) / det
    out[2, 1] = (M[0, 1] * M[2, 0] - M[0, 0] * M[2, 1]) / det
    out[0, 2] = (M[0, 1] * M[1, 2] - M[0, 2] * M[1, 1]) / det
    out[1, 2] = (M[0, 2] * M[1, 0] - M[0, 0] * M[1, 2]) / det
    out[2, 2] = (M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]) / det


@_jit
def _contact_creep_wrench(j, cf, hertz, hz, N_ref, loads, creepage, mu, law, arms, t_x, t_y, nrm):
    """Contact j's creep forces (Fx, Fy, Mz) and their wrench (Fc, Mc) at its normal load
    ``loads[j]``: the creep coefficients ``cf[j]``, or with ``hertz`` Hertz's at this contact's
    curvatures and load (eq. H1 of railcore: ``hz[j]`` at the reference load N_ref); Kalker's
    linear law and the saturation (railcore.contact_law, L2, L3) and the wrench (L4). One pass of
    the normal-load fixed point calls it per contact, in the plain loop and the fast passes alike."""
    f11_j, f12_j, f22_j, f33_j = cf[j, 0], cf[j, 1], cf[j, 2], cf[j, 3]
    if hertz:
        ratio = max(loads[j], 0.0) / N_ref
        r23 = ratio ** (2.0 / 3.0)
        f11_j = hz[j, 0] * r23
        f12_j = hz[j, 1] * ratio
        f22_j = hz[j, 2] * ratio * ratio ** (1.0 / 3.0)
        f33_j = hz[j, 3] * r23
    Fx, Fy, Mz = _creep_forces(f11_j, f12_j, f22_j, f33_j, creepage[j, 0], creepage[j, 1], creepage[j, 2], loads[j],
                               mu, law)
    Fc, Mc = _contact_wrench(arms[j], t_x[j], t_y[j], nrm[j], 0.0, Fx, Fy, Mz)
    return Fx, Fy, Mz, Fc, Mc


@_jit
def _load_passes(M_mat, S, IS, A, AtA, axes, arms, t_x, t_y, nrm, cf, hertz, hz, N_ref, law, mu, creepage, m, a_b,
                 F_f, Mb_f, Mb_r, M_f, loads, n_pass, iterate, qdd, out, scratch):
    """The normal-load fixed point (D2) of :func:`_linkage_solve`, pass for pass the same iteration
    (the same start ``loads``, updated in place; the same creep law and wrench per contact, the
    same bias residual (C1), the same 1e-9 stopping rule and clipping), with the two 3 x 3 systems
    of a pass (C3 and the loads' normal equations) inverted once (:func:`_inv3`) and every pass
    written into buffers: a pass costs its two contacts' law and a few 3 x 6 products. Returns
    (balance residual, passes, converged); q'' at the last pass's start loads into ``qdd`` and the
    contacts' tangential forces into ``out[8:14]`` when it has them. Equal to the plain loop to
    rounding (the inverse instead of the elimination). ``scratch`` (8 x 3): the inverses and
    the pass's vectors."""
    Mi, Ai = scratch[0:3], scratch[3:6]
    _inv3(M_mat, Mi)
    _inv3(AtA, Ai)
    sol, rhs = scratch[6], scratch[7]
    v6 = np.empty((2, 6))
    bias, r = v6[0], v6[1]
    passes = 0
    res = 0.0
    converged = True
    for _ in range(n_pass):
        passes += 1
        F0, F1, F2, M0, M1, M2 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        for j in range(2):
            Fx, Fy, Mz, Fc, Mc = _contact_creep_wrench(j, cf, hertz, hz, N_ref, loads, creepage, mu, law, arms,
                                                       t_x, t_y, nrm)
            F0, F1, F2 = F0 + Fc[0], F1 + Fc[1], F2 + Fc[2]
            M0, M1, M2 = M0 + Mc[0], M1 + Mc[1], M2 + Mc[2]
            if out.shape[0] >= 14:
                for i in range(3):
                    out[8 + 3 * j + i] = Fc[i]
        Fs0 = m * a_b[0] - F_f[0] - F0
        Fs1 = m * a_b[1] - F_f[1] - F1
        Fs2 = m * a_b[2] - F_f[2] - F2
        Ms0 = Mb_f[0] + Mb_r[0] - M_f[0] - M0
        Ms1 = Mb_f[1] + Mb_r[1] - M_f[1] - M1
        Ms2 = Mb_f[2] + Mb_r[2] - M_f[2] - M2
        for jj in range(3):
            bias[jj] = axes[jj, 0] * Fs0 + axes[jj, 1] * Fs1 + axes[jj, 2] * Fs2
        for jj in range(3, 5):
            bias[jj] = axes[jj, 0] * Ms0 + axes[jj, 1] * Ms1 + axes[jj, 2] * Ms2
        bias[5] = axes[5, 0] * (Mb_r[0] - M0) + axes[5, 1] * (Mb_r[1] - M1) + axes[5, 2] * (Mb_r[2] - M2)
        for c in range(3):  # q'' = -(S^T I S)^-1 S^T b (C3)
            acc = 0.0
            for i in range(6):
                acc -= S[i, c] * bias[i]
            rhs[c] = acc
        for c in range(3):
            qdd[c] = Mi[c, 0] * rhs[0] + Mi[c, 1] * rhs[1] + Mi[c, 2] * rhs[2]
        for i in range(6):
            r[i] = IS[i, 0] * qdd[0] + IS[i, 1] * qdd[1] + IS[i, 2] * qdd[2] + bias[i]
        for c in range(3):
            acc = 0.0
            for i in range(6):
                acc += A[i, c] * r[i]
            rhs[c] = acc
        for c in range(3):
            sol[c] = Ai[c, 0] * rhs[0] + Ai[c, 1] * rhs[1] + Ai[c, 2] * rhs[2]
        acc = 0.0
        for i in range(6):
            d = A[i, 0] * sol[0] + A[i, 1] * sol[1] + A[i, 2] * sol[2] - r[i]
            acc += d * d
        res = math.sqrt(acc)
        n0, n1 = max(sol[0], 0.0), max(sol[1], 0.0)  # a lifted wheel carries no load
        converged = max(abs(n0 - loads[0]), abs(n1 - loads[1])) <= 1e-9 * max(abs(sol[0]), abs(sol[1]))
        loads[0], loads[1] = n0, n1
        if converged or not iterate:  # linear creep: the loads do not feed back, one pass is exact
            break
    return res, passes, converged


@_jit
def _linkage_solve(m, Ix, Iy, Iz, Omega, V, S, sdot, axes, e_phi, e_s, e_3, G, v_G, w_f, w_r, phid, psid,
                   pts, t_x, t_y, nrm, cf, hertz, hz, N_ref, law, mu, M_f, F_f, guess, max_iter, solve, w_rail, out):
    """(C1-C3) of the linkage for the frame-link wrench (M_f about G, F_f) and the rails' creep:
    out = [q'' (3), normal loads (2), balance residual, passes, converged (1/0)].

    ``cf`` (2 x 4): frozen (f11, f12, f22, f33) per contact (left, right); with ``hertz`` they
    follow the contact, ``hz`` (2 x 4) the table's coefficients at the reference load N_ref (H1).
    ``solve``: solve the loads (in ``max_iter`` passes with a load-dependent law, one otherwise);
    else (False, 0) they stay at ``guess`` and the balance residual is 0; 2: solve them with the
    same passes in :func:`_load_passes` (equal to rounding, cheaper per pass). ``t_x`` (2 x 3): the contacts'
    rolling directions (e_x on nominal rails). ``w_rail`` (6): the velocity (m/s) and angular
    velocity (rad/s) of the rail material the wheels' creepages are measured against
    (railcore.rail_velocity, T15; the material one, (-V, 0, 0, 0, 0, 0), on nominal track). An
    ``out`` of 14 entries also gets each contact's tangential force of the last pass (out[8:11]
    left, out[11:14] right; N)."""
    # every product below is written into a few buffers, in the order of the vector forms in the
    # comments (np.outer, _matvec, _cross, _tmatmat): one evaluation of a vehicle calls this for
    # every wheelset, and its ~60 small temporaries cost more than the arithmetic
    # creepages (they do not depend on the loads; the coefficients may): railcore.contact_law (L1)
    # relative to the rails (T15): v_G - w(G) - V e_x and omega_r - omega_rail; the material rails'
    # offsets are exact zeros, so that case is the nominal track's arithmetic bit for bit
    ws = np.empty((45, 3))  # one scratch for the whole solve, in row views (no allocation each)
    creepage, arms = ws[0:2], ws[2:4]
    vb = ws[4:10]  # v_c, w_c, slip, a_b, Mb_f, Mb_r
    v_c, w_c, slip, a_b, Mb_f, Mb_r = vb[0], vb[1], vb[2], vb[3], vb[4], vb[5]
    v_c[0], v_c[1], v_c[2] = v_G[0] - (w_rail[0] + V), v_G[1] - w_rail[1], v_G[2] - w_rail[2]
    w_c[0], w_c[1], w_c[2] = w_r[0] - w_rail[3], w_r[1] - w_rail[4], w_r[2] - w_rail[5]
    for j in range(2):
        for i in range(3):
            arms[j, i] = pts[j, i] - G[i]
        c0, c1, c2 = _cross3(w_c[0], w_c[1], w_c[2], arms[j, 0], arms[j, 1], arms[j, 2])
        slip[0], slip[1], slip[2] = v_c[0] + c0, v_c[1] + c1, v_c[2] + c2
        slip[0] += V
        creepage[j, 0], creepage[j, 1], creepage[j, 2] = _creepages(slip, w_c, t_x[j], t_y[j], nrm[j], V)

    # ---- inertia: I S (6 x 3) by (C1) on the q''-parts of (C2), and the velocity part of (C2)
    # If = R_f diag(I_x, 0, I_z) R_f^T = I_x e_phi e_phi^T + I_z e_3 e_3^T, Ir = I_y e_s e_s^T
    If, Ir, Itot = ws[10:13], ws[13:16], ws[16:19]
    for i in range(3):
        for k in range(3):
            If[i, k] = Ix * (e_phi[i] * e_phi[k]) + Iz * (e_3[i] * e_3[k])
            Ir[i, k] = Iy * (e_s[i] * e_s[k])
            Itot[i, k] = If[i, k] + Ir[i, k]
    IS = ws[19:25]
    for col in range(3):
        # a_G = S[0:3, col] and alpha_f = alpha_r = S[3, col] e_z + S[4, col] e_phi per unit q''
        aa0 = S[3, col] * 0.0 + S[4, col] * e_phi[0]
        aa1 = S[3, col] * 0.0 + S[4, col] * e_phi[1]
        aa2 = S[3, col] * 1.0 + S[4, col] * e_phi[2]
        F0, F1, F2 = m * S[0, col], m * S[1, col], m * S[2, col]
        Mt0 = Itot[0, 0] * aa0 + Itot[0, 1] * aa1 + Itot[0, 2] * aa2
        Mt1 = Itot[1, 0] * aa0 + Itot[1, 1] * aa1 + Itot[1, 2] * aa2
        Mt2 = Itot[2, 0] * aa0 + Itot[2, 1] * aa1 + Itot[2, 2] * aa2
        Mr0 = Ir[0, 0] * aa0 + Ir[0, 1] * aa1 + Ir[0, 2] * aa2
        Mr1 = Ir[1, 0] * aa0 + Ir[1, 1] * aa1 + Ir[1, 2] * aa2
        Mr2 = Ir[2, 0] * aa0 + Ir[2, 1] * aa1 + Ir[2, 2] * aa2
        for jj in range(3):
            IS[jj, col] = axes[jj, 0] * F0 + axes[jj, 1] * F1 + axes[jj, 2] * F2
        IS[3, col] = axes[3, 0] * Mt0 + axes[3, 1] * Mt1 + axes[3, 2] * Mt2
        IS[4, col] = axes[4, 0] * Mt0 + axes[4, 1] * Mt1 + axes[4, 2] * Mt2
        IS[5, col] = axes[5, 0] * Mr0 + axes[5, 1] * Mr1 + axes[5, 2] * Mr2
    a_b[0], a_b[1], a_b[2] = sdot[0], sdot[1], sdot[2]                      # a_G at q'' = 0
    # alpha_f = sdot[3] e_z + sdot[4] e_phi + phi' psi' e_z x e_phi at q'' = 0, alpha_r = alpha_f + Omega w_f x e_s
    pp = phid * psid
    z0, z1, z2 = _cross3(0.0, 0.0, 1.0, e_phi[0], e_phi[1], e_phi[2])
    af0 = sdot[3] * 0.0 + sdot[4] * e_phi[0] + pp * z0
    af1 = sdot[3] * 0.0 + sdot[4] * e_phi[1] + pp * z1
    af2 = sdot[3] * 1.0 + sdot[4] * e_phi[2] + pp * z2
    c0, c1, c2 = _cross3(w_f[0], w_f[1], w_f[2], e_s[0], e_s[1], e_s[2])
    ar0, ar1, ar2 = af0 + Omega * c0, af1 + Omega * c1, af2 + Omega * c2
    # Mb_f = If alpha_f + w_f x (If w_f), Mb_r = Ir alpha_r + w_r x (Ir w_r)
    for which in range(2):
        I3 = If if which == 0 else Ir
        a0, a1, a2 = (af0, af1, af2) if which == 0 else (ar0, ar1, ar2)
        w0, w1, w2 = (w_f[0], w_f[1], w_f[2]) if which == 0 else (w_r[0], w_r[1], w_r[2])
        Iw0 = I3[0, 0] * w0 + I3[0, 1] * w1 + I3[0, 2] * w2
        Iw1 = I3[1, 0] * w0 + I3[1, 1] * w1 + I3[1, 2] * w2
        Iw2 = I3[2, 0] * w0 + I3[2, 1] * w1 + I3[2, 2] * w2
        g0, g1, g2 = _cross3(w0, w1, w2, Iw0, Iw1, Iw2)
        Mb = Mb_f if which == 0 else Mb_r
        Mb[0] = (I3[0, 0] * a0 + I3[0, 1] * a1 + I3[0, 2] * a2) + g0
        Mb[1] = (I3[1, 0] * a0 + I3[1, 1] * a1 + I3[1, 2] * a2) + g1
        Mb[2] = (I3[2, 0] * a0 + I3[2, 1] * a1 + I3[2, 2] * a2) + g2
    M_mat = ws[25:28]
    for j in range(3):  # S^T (I S)
        for k in range(3):
            acc = 0.0
            for i in range(6):
                acc += S[i, j] * IS[i, k]
            M_mat[j, k] = acc

    # ---- constraint wrench directions [J_c^T, s0] and their normal-equation matrix
    A = ws[28:34]
    A[:, :] = 0.0
    for j in range(2):
        m0, m1, m2 = _cross3(arms[j, 0], arms[j, 1], arms[j, 2], nrm[j, 0], nrm[j, 1], nrm[j, 2])
        for jj in range(3):
            A[jj, j] = axes[jj, 0] * nrm[j, 0] + axes[jj, 1] * nrm[j, 1] + axes[jj, 2] * nrm[j, 2]
        for jj in range(3, 6):
            A[jj, j] = axes[jj, 0] * m0 + axes[jj, 1] * m1 + axes[jj, 2] * m2
    A[5, 2] = 1.0
    AtA = ws[34:37]
    for j in range(3):
        for k in range(3):
            acc = 0.0
            for i in range(6):
                acc += A[i, j] * A[i, k]
            AtA[j, k] = acc

    loads = guess.copy()
    iterate = law != 0 or hertz
    do_solve = solve != 0
    if solve == 2:  # the same passes on the pass's factorized matrices, without temporaries
        qdd = np.zeros(3)
        res, passes, converged = _load_passes(M_mat, S, IS, A, AtA, axes, arms, t_x, t_y, nrm, cf, hertz, hz,
                                              N_ref, law, mu, creepage, m, a_b, F_f, Mb_f, Mb_r, M_f, loads,
                                              max_iter if iterate else 1, iterate, qdd, out, ws[37:45])
        out[0], out[1], out[2] = qdd[0], qdd[1], qdd[2]
        out[3], out[4], out[5] = loads[0], loads[1], res
        out[6] = passes
        out[7] = 1.0 if converged else 0.0
        return
    qdd = np.zeros(3)
    res = 0.0
    passes = 0
    converged = True
    for _ in range(max_iter if (do_solve and iterate) else 1):
        passes += 1
        M_r = np.zeros(3)
        F_r = np.zeros(3)
        for j in range(2):
            Fx, Fy, Mz, Fc, Mc = _contact_creep_wrench(j, cf, hertz, hz, N_ref, loads, creepage, mu, law, arms,
                                                       t_x, t_y, nrm)
            M_r += Mc
            F_r += Fc
            if out.shape[0] >= 14:
                for i in range(3):
                    out[8 + 3 * j + i] = Fc[i]
        # bias residual at q'' = 0, joint by joint (C1)
        Fsum = m * a_b - F_f - F_r
        Msum = Mb_f + Mb_r - M_f - M_r
        Mrot = Mb_r - M_r
        bias = np.empty(6)
        for jj in range(3):
            bias[jj] = _dot(axes[jj], Fsum)
        bias[3] = _dot(axes[3], Msum)
        bias[4] = _dot(axes[4], Msum)
        bias[5] = _dot(axes[5], Mrot)
        qdd = _solve(M_mat, -_tmatvec(S, bias))
        if not do_solve:
            break
        r = _matvec(IS, qdd) + bias
        sol = _solve(AtA, _tmatvec(A, r))
        res = np.sqrt(np.sum((_matvec(A, sol) - r) ** 2))
        new = sol[:2]
        clipped = np.maximum(new, 0.0)  # a lifted wheel carries no load
        converged = np.max(np.abs(clipped - loads)) <= 1e-9 * np.max(np.abs(new))
        loads[0], loads[1] = clipped[0], clipped[1]
        if converged or not iterate:  # linear creep: the loads do not feed back, one pass is exact
            break
    out[0], out[1], out[2] = qdd[0], qdd[1], qdd[2]
    out[3], out[4], out[5] = loads[0], loads[1], res
    out[6] = passes
    out[7] = 1.0 if converged else 0.0


@_jit
def _dynamics(state, V, region, reg_interval, reg_flange, edges, origin, coef, prm, guess, out):
    """q'' (out[:3]), normal loads (out[3:5]) and balance residual (out[5]) of the suspended
    wheelset at ``state``.

    ``guess`` (2) starts the normal-load iteration (the reference starts from W/2).

    ``region`` fixes the table interval and the flange branches (the region's polynomials are
    used even slightly beyond its ends, which the integrator needs at a breakpoint)."""
    x, y, psi, yd = state[0], state[1], state[2], state[4]
    m, Ix, Iy, Iz, W = prm[0], prm[1], prm[2], prm[3], prm[4]
    k = prm[5:8]
    c = prm[8:11]
    d_p, z_ref = prm[11], prm[12]
    r_c = prm[17]
    law, mu = int(prm[18]), prm[19]
    Omega = V / r_c

    iv = _interval(y, region, reg_interval, edges)
    z, phi, S, sdot, g = _table_linkage(y, yd, iv, origin, coef)
    q, qd = state[0:3], state[3:6]
    G, e_phi, e_s, e_3, axes, v_G, w_f, w_r, phid, psid = _linkage_motion(q, qd, S, z, phi, Omega)

    # ---- the suspended wheelset's own loads on the frame link (moments about G; forces): the
    # axle load, the primary suspension from the moving frame, and the rails' dead-band flange
    M_f = np.zeros(3)
    F_f = np.array([0.0, 0.0, -W])
    for side in (1.0, -1.0):
        arm = side * d_p * e_s
        rest = np.array([0.0, side * d_p, z_ref])
        f = -k * (G + arm - rest) - c * (v_G + _cross(w_f, arm))
        M_f += _cross(arm, f)
        F_f += f
    if prm[20] != 0.0:
        dlt, kf, wf = prm[21], prm[22], prm[23]
        F_f[1] += -kf * (_ramp(y - dlt, wf, reg_flange[region, 0]) - _ramp(-y - dlt, wf, reg_flange[region, 1]))

    pts, t_y, nrm = _table_contacts(x, y, psi, g)
    cf = np.empty((2, 4))
    for j in range(2):
        cf[j, 0], cf[j, 1], cf[j, 2], cf[j, 3] = prm[13], prm[14], prm[15], prm[16]
    hz = np.empty((2, 4))
    for j in range(2):
        for i in range(4):
            hz[j, i] = g[12 + 4 * j + i] if g.size > 12 else 0.0
    hertz = prm[24] != 0.0
    iterate = law != 0 or hertz
    tmp = np.empty(8)
    t_x = np.zeros((2, 3))
    t_x[0, 0], t_x[1, 0] = 1.0, 1.0  # along the nominal rails
    _linkage_solve(m, Ix, Iy, Iz, Omega, V, S, sdot, axes, e_phi, e_s, e_3, G, v_G, w_f, w_r, phid, psid,
                   pts, t_x, t_y, nrm, cf, hertz, hz, prm[25], law, mu, M_f, F_f, guess, 8, iterate,
                   np.array([-V, 0.0, 0.0, 0.0, 0.0, 0.0]), tmp)
    for i in range(6):
        out[i] = tmp[i]


@_jit
def _interval(y, region, reg_interval, edges):
    """The table interval serving y in a region: within the region's intervals, by y."""
    lo_i, hi_i = reg_interval[region, 0], reg_interval[region, 1]
    iv = lo_i + np.searchsorted(edges[lo_i:hi_i], y)
    return hi_i if iv > hi_i else iv


@_jit
def _heights(ys, regions, reg_interval, edges, origin, coef, out):
    for k in range(ys.size):
        g = _table(ys[k] + 0j, _interval(ys[k], regions[k], reg_interval, edges), origin, coef)
        out[k, 0], out[k, 1] = g[_ZQ].real, g[_PHIQ].real


@_jit
def _rhs(state, V, region, reg_interval, reg_flange, edges, origin, coef, prm, guess, out):
    """d/dt (q, q') into ``out`` (6) at speed V on a given region; the converged normal loads
    replace ``guess`` (the next evaluation starts from them)."""
    tmp = np.empty(6)
    _dynamics(state, V, region, reg_interval, reg_flange, edges, origin, coef, prm, guess, tmp)
    guess[0], guess[1] = tmp[3], tmp[4]
    out[0], out[1], out[2] = state[3], state[4], state[5]
    out[3], out[4], out[5] = tmp[0], tmp[1], tmp[2]

# ---------------------------------------------------------------------------------------------
# integrator (compiled_simulation.py)

#: kernel return codes
DONE, STOPPED, STEP_COLLAPSE, NOT_FINITE, LEFT_TABLE, CHUNK_END = 0, 1, -1, -2, -3, 2

_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_BETA = 0.04
_EXPO = 0.2 - 0.75 * _BETA


@_jit
def _stages(t, s, h, V0, rate, region, ri, rf, edges, origin, coef, prm, guess, K, A, C):
    """Stages 2..6 of one step from K[0] = f(t, s) (K[6] is left for f at the end)."""
    n = s.size
    tmp = np.empty(n)
    for st in range(1, 6):
        ys = s.copy()
        for j in range(st):
            a = A[st, j]
            if a != 0.0:
                for i in range(n):
                    ys[i] += h * a * K[j, i]
        _rhs(ys, V0 + rate * (t + C[st] * h), region, ri, rf, edges, origin, coef, prm, guess, tmp)
        K[st] = tmp


@_jit
def _rk_error_norm(E, K, state, s_new, h, atol, rtol):
    """RMS of the Dormand-Prince error estimate h sum_j E_j K_j, scaled per component by
    atol + rtol max(|state|, |s_new|) (SciPy's RK45 norm); shared with the vehicle integrator."""
    n = state.shape[0]
    norm = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(7):
            acc += E[j] * K[j, i]
        sc = atol + rtol * max(abs(state[i]), abs(s_new[i]))
        norm += (h * acc / sc) ** 2
    return math.sqrt(norm / n)


@_jit
def _rk_dense_coefficients(K, P, Q):
    """Q = K^T P: the step's dense-output polynomial coefficients (SciPy's RK45 interpolant)."""
    for i in range(Q.shape[0]):
        for k in range(4):
            acc = 0.0
            for j in range(7):
                acc += K[j, i] * P[j, k]
            Q[i, k] = acc


@_jit
def _dense(s_old, Q, x, h, out):
    """Dense output y(t + x h) = s_old + h Q [x, x^2, x^3, x^4]."""
    p1, p2, p3, p4 = x, x * x, x * x * x, x * x * x * x
    for i in range(s_old.size):
        out[i] = s_old[i] + h * (Q[i, 0] * p1 + Q[i, 1] * p2 + Q[i, 2] * p3 + Q[i, 3] * p4)


#: the dense output of an accepted step is sampled at this many points to find where y first leaves
#: the region (or reaches y_stop), also when both ends of the step are inside (a grazing step)
_SAMPLES = 8


@_jit
def _y_dense_at(s_old, Q, x, h, i):
    """State component i (a lateral coordinate) of the dense output at x."""
    return s_old[i] + h * x * (Q[i, 0] + x * (Q[i, 1] + x * (Q[i, 2] + x * Q[i, 3])))


@_jit
def _first_exit_at(s_old, Q, h, i, lo, hi, y_stop):
    """First x in (0, 1] where the dense output's state component i leaves [lo, hi] or its
    magnitude reaches y_stop (> 0; <= 0: no stop).

    Returns (x, kind): kind 0 none (x = 1), +1 / -1 through hi / lo, 2 |y| = y_stop. Sampled at
    _SAMPLES points, then bisected (60 halvings, to rounding) between the last sample inside and
    the first outside.
    """
    x_in = 0.0
    for k in range(1, _SAMPLES + 1):
        x = k / _SAMPLES
        y = _y_dense_at(s_old, Q, x, h, i)
        kind = 0
        if y_stop > 0.0 and abs(y) >= y_stop:
            kind = 2
        elif y > hi:
            kind = 1
        elif y < lo:
            kind = -1
        if kind != 0:
            a, b = x_in, x
            for _ in range(60):
                m = 0.5 * (a + b)
                ym = _y_dense_at(s_old, Q, m, h, i)
                if kind == 2:
                    out_m = abs(ym) >= y_stop
                elif kind == 1:
                    out_m = ym > hi
                else:
                    out_m = ym < lo
                if out_m:
                    b = m
                else:
                    a = m
            return b, kind
        x_in = x
    return 1.0, 0


@_jit
def _first_exit(s_old, Q, h, lo, hi, y_stop):
    """:func:`_first_exit_at` on the wheelset's y (state 1)."""
    return _first_exit_at(s_old, Q, h, 1, lo, hi, y_stop)


# ---------------------------------------------------------------------------------------------
# the Dormand-Prince 5(4) step shared by both integrators: this file's :func:`_integrate` and the
# vehicle's native_model.vehicle.compiled_kernels._vintegrate (which imports these; its cache is
# stamped with this file)

#: the step-size controller's constants ``ctrl`` of both integrators: [largest growth of the step
#: after a crossing taken from the dense output, the PI exponents alpha and beta, the safety
#: factor, the largest factor of a step rejected right after a rejection (1: no extra cut)];
#: alpha, beta and the safety factor are Hairer & Wanner's DOPRI5
CONTROL = np.array([1.0, _EXPO, _BETA, _SAFETY, 1.0])

#: what an accepted trial step does at its first event (:func:`_event_action`): keep the whole
#: step, switch region at its start and redo it, cut it back to a crossing and redo it, end at a
#: stop event, end at a crossing on its dense output
_ACCEPT, _SWITCH_NOW, _CUT_BACK, _STOP, _DENSE_CROSS = 0, 1, 2, 3, 4
#: the integrators' treatments of a breakpoint crossing (the kernels' code is the index; docs/compiled_dynamics.md)
CROSSINGS = ("redo", "dense")
#: the treatment both integrators take by default: the resume stores' fingerprints hold it, so that
#: verdicts stored under another treatment are not reused
DEFAULT_CROSSING = "dense"


@_jit
def _step_checks(f0, t, t_end, h, steps, max_steps, t_pause, landing):
    """The checks before a trial step from t with f0 = f(t, state).

    Returns (code, h, h_min): CHUNK_END after ``max_steps`` accepted steps or at t >= ``t_pause``
    (a chunk ends between steps, never inside a cut back to a crossing, ``landing``), NOT_FINITE
    (f0 not finite), STEP_COLLAPSE (h below h_min, ten ulps of t, s), or DONE to take the step;
    h cut to end at t_end.
    """
    if (steps >= max_steps or t >= t_pause) and not landing:
        return CHUNK_END, h, 0.0
    for i in range(f0.size):
        if not math.isfinite(f0[i]):
            return NOT_FINITE, h, 0.0
    h_min = 10.0 * (np.nextafter(t, np.inf) - t)
    if h < h_min:
        return STEP_COLLAPSE, h, h_min
    if t + h > t_end:
        h = t_end - t
    return DONE, h, h_min


@_jit
def _rk_solution(state, h, K, B, s_new):
    """The 5th-order solution s_new = state + h sum_j B_j K_j (j < 6; B_7 = 0)."""
    for i in range(state.size):
        acc = 0.0
        for j in range(6):
            acc += B[j] * K[j, i]
        s_new[i] = state[i] + h * acc


@_jit
def _rejected_h(norm, h, rejected, ctrl):
    """The step after a rejected trial (error ``norm`` > 1 or not finite): h times
    max(MIN, safety norm^-alpha) (MIN if not finite), at most ctrl[4] right after a rejection."""
    cut = _MIN_FACTOR if not math.isfinite(norm) else max(_MIN_FACTOR, ctrl[3] * norm ** -ctrl[1])
    if rejected:  # a repeated rejection: the error grows faster than h^5 near the stability limit
        cut = min(cut, ctrl[4])
    return h * cut


@_jit
def _next_h(h, h_pre, norm, err_old, rejected, switched, dense_cross, ctrl):
    """The step after an accepted one of error ``norm``: PI control (Hairer & Wanner's DOPRI5,
    factor safety norm^-alpha err_old^beta within [MIN, MAX]; beta damps the step-size oscillation
    where stability, not accuracy, limits the step, the creep modes ~ -f/(m V)), no growth right
    after a rejection (as SciPy and DOPRI5). After a crossing: the controller's step from before the
    cut back (``h_pre``), or after one on the dense output the PI step grown at most ctrl[0]."""
    if switched and not dense_cross:
        return h_pre
    if norm == 0.0:
        factor = _MAX_FACTOR
    else:
        factor = min(_MAX_FACTOR, max(_MIN_FACTOR, ctrl[3] * norm ** -ctrl[1] * err_old ** ctrl[2]))
    if rejected:
        factor = min(1.0, factor)
    if switched:
        factor = min(factor, ctrl[0])
    return h * factor


@_jit
def _event_action(kind, x, h, h_min, crossing):
    """What an accepted step does at its first event, of ``kind`` (:func:`_first_exit_at`) at x:
    a crossing at the step's start (x h < h_min, to rounding) switches region there and redoes the
    step; otherwise ``crossing`` 0 ("redo") cuts the step back to it, 1 ("dense") ends the step
    there on its dense output. A stop ends the step at x."""
    if kind == 1 or kind == -1:
        if x * h < h_min:
            return _SWITCH_NOW
        if crossing == 0:
            return _CUT_BACK
        return _DENSE_CROSS
    if kind == 2:
        return _STOP
    return _ACCEPT


@_jit
def _cut_back(h, x, h_pre, landing):
    """A cut back to the crossing at x (``_CUT_BACK``): returns (h, h_pre), the step to the crossing
    and the controller's step before the first cut (kept through a second cut while ``landing``)."""
    return x * h, h_pre if landing else h


@_jit
def _accepted_end(act, x, landing):
    """An accepted step's end (an action other than a switch or a cut back): returns (x_end, stop,
    dense_cross, switched), where it ends (x in (0, 1]), whether at a stop or at a crossing on its
    dense output, and whether the region switches there (that, or the end of a cut back)."""
    stop, dense_cross = act == _STOP, act == _DENSE_CROSS
    return (x if stop or dense_cross else 1.0), stop, dense_cross, landing or dense_cross


@_jit
def _end_state(state, s_new, Q, x_end, h, whole, tmp):
    """The state at the end of an accepted step: s_new (the 5th-order solution) for the ``whole``
    step, else the dense output at x_end (a stop event, a crossing taken from the dense output)."""
    if whole:
        state[:] = s_new
    else:
        _dense(state, Q, x_end, h, tmp)
        state[:] = tmp


@_jit
def _dense_rate(Q, x, out):
    """The rate of the dense output (:func:`_dense`) at x:
    d/dt [s_old + h Q [x, x^2, x^3, x^4]] = Q [1, 2 x, 3 x^2, 4 x^3]."""
    for i in range(Q.shape[0]):
        out[i] = Q[i, 0] + x * (2.0 * Q[i, 1] + x * (3.0 * Q[i, 2] + x * 4.0 * Q[i, 3]))


@_jit
def _write_outputs(state, Q, t, h, t_new, t_out, out, n_done, tmp, dout):
    """The dense output of the step (t, state, h, Q) at the output times ``t_out[n_done:]`` up to
    t_new into ``out`` and, if ``dout`` has rows, its rate into ``dout``. Returns n_done."""
    while n_done < t_out.size and t_out[n_done] <= t_new:
        _dense(state, Q, (t_out[n_done] - t) / h, h, tmp)
        out[n_done] = tmp
        if dout.shape[0] > 0:
            _dense_rate(Q, (t_out[n_done] - t) / h, dout[n_done])
        n_done += 1
    return n_done


@_jit
def _integrate(state, t, t_end, h, region, V0, rate, rtol, atol, t_out, out, n_done, y_stop,
               max_steps, brk, y_lo, y_hi, ri, rf, edges, origin, coef, prm, A, B, C, E, P, counters, carry, ctrl,
               crossing):
    """Advance ``state`` (in place) from t towards t_end, at most ``max_steps`` accepted steps.

    Writes the dense output at the times ``t_out[n_done:]`` into ``out`` (n_out x 6). Returns
    (code, t, h, region, n_done). ``counters`` accumulates [evaluations, accepted, rejected,
    breakpoint crossings, cut-backs to a crossing]; ``carry`` = [previous error norm, normal-load
    guess left, right, last trial rejected, f at the state (6), f valid] goes from one call to the
    next (the results do not depend on the chunking). ``ctrl``: the step-size controller
    (:data:`CONTROL`). At a breakpoint ``crossing`` 1 ("dense") accepts the step up to the
    crossing on its dense output, 0 ("redo") cuts the step back to the crossing and redoes it
    (:func:`_event_action`); then the region switches and f is evaluated there.
    """
    n = state.size
    K = np.empty((7, n))
    f0 = np.empty(n)
    s_new = np.empty(n)
    Q = np.empty((n, 4))
    tmp = np.empty(n)
    no_rates = np.empty((0, 0))
    n_brk = brk.size
    guess = carry[1:3].copy()  # normal loads: each evaluation starts from the last one's
    err_old = carry[0]
    rejected = carry[3] != 0.0
    if carry[10] != 0.0:  # f at the state, from the previous chunk (first same as last)
        f0[:] = carry[4:10]
    else:
        _rhs(state, V0 + rate * t, region, ri, rf, edges, origin, coef, prm, guess, f0)
        counters[0] += 1
    steps = 0
    landing = False  # the current h was cut to reach a breakpoint
    target = 0
    h_pre = h        # the step the controller wanted before the cut
    code = DONE
    while t < t_end:
        code, h, h_min = _step_checks(f0, t, t_end, h, steps, max_steps, t_end, landing)
        if code != DONE:
            break
        # one trial step
        K[0] = f0
        _stages(t, state, h, V0, rate, region, ri, rf, edges, origin, coef, prm, guess, K, A, C)
        _rk_solution(state, h, K, B, s_new)
        _rhs(s_new, V0 + rate * (t + h), region, ri, rf, edges, origin, coef, prm, guess, tmp)
        K[6] = tmp
        counters[0] += 6
        norm = _rk_error_norm(E, K, state, s_new, h, atol, rtol)
        if not math.isfinite(norm) or norm > 1.0:
            h = _rejected_h(norm, h, rejected, ctrl)
            counters[2] += 1
            landing = False
            rejected = True
            continue
        _rk_dense_coefficients(K, P, Q)
        if landing:
            lo, hi = -np.inf, np.inf  # cut back to the crossing: switch, whatever the rounding
        else:
            # a step may start a rounding beyond its region (a landing ends at the crossing only
            # to rounding): the region then extends to the start, so that moving back inside is
            # no exit and moving further out is one at once
            y0 = state[1]
            lo = min(brk[region - 1] if region > 0 else -np.inf, y0)
            hi = max(brk[region] if region < n_brk else np.inf, y0)
        x, kind = _first_exit(state, Q, h, lo, hi, y_stop)
        act = _event_action(kind, x, h, h_min, crossing)
        if act == _SWITCH_NOW:  # on the boundary already (to rounding): switch now, redo
            region += kind
            _rhs(state, V0 + rate * t, region, ri, rf, edges, origin, coef, prm, guess, f0)
            counters[0] += 1
            continue
        if act == _CUT_BACK:  # redo the step up to the crossing on this region's polynomials
            h, h_pre = _cut_back(h, x, h_pre, landing)
            landing, target = True, kind
            counters[4] += 1
            continue
        # "dense": the step, taken on the old region's smooth continuation and accepted by its error
        # estimate, is that solution up to the crossing on its dense output (the vehicle's default)
        x_end, stop, dense_cross, switched = _accepted_end(act, x, landing)
        if dense_cross:
            target = kind
        landing = False
        # output on the accepted step (up to the stop event or the crossing if there is one)
        t_new = t + x_end * h
        n_done = _write_outputs(state, Q, t, h, t_new, t_out, out, n_done, tmp, no_rates)
        _end_state(state, s_new, Q, x_end, h, not (stop or dense_cross), tmp)
        t = t_new
        counters[1] += 1
        if stop:
            code = STOPPED
            break
        steps += 1
        if state[1] < y_lo or state[1] > y_hi:
            code = LEFT_TABLE
            break
        if switched:
            region += target
            counters[3] += 1
            _rhs(state, V0 + rate * t, region, ri, rf, edges, origin, coef, prm, guess, f0)  # the new polynomials
            counters[0] += 1
        else:
            f0[:] = K[6]  # first same as last
        h = _next_h(h, h_pre, norm, err_old, rejected, switched, dense_cross, ctrl)
        err_old = max(norm, 1e-4)
        rejected = False
    carry[0] = err_old
    carry[1], carry[2] = guess[0], guess[1]
    carry[3] = 1.0 if rejected else 0.0
    carry[4:10] = f0
    carry[10] = 1.0
    return code, t, h, region, n_done
