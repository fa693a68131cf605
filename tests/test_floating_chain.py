"""The floating chain of a bogie frame or the carbody (``native_model/vehicle/floating_chain.py``)
against an independent rigid-body closed form and against Exudyn's ObjectKinematicTree.

The floating chain is six DeNOC joints (prismatic x, y, z, revolute z (psi), y' (chi),
x'' (phi)) with the mass on the last link; coordinates a body does not carry are locked at
zero and the equations projected with the free columns S of the identity. Checked here:

1. I = N^T M N and h of the chain (and S^T I S, S^T h for locked coordinates: the textbook
   twin's (y, phi, psi), the exact model's (x, y, z, phi, chi, psi) in body order, ...)
   against the rigid body written by hand in joint order (x, y, z, psi, chi, phi):

       M(q) = blockdiag(m 1_3, E^T J E),   E = d(omega_body)/d(psi_dot, chi_dot, phi_dot)
            = [[-s_chi,         0,      1],
               [ s_phi c_chi,   c_phi,  0],
               [ c_phi c_chi,  -s_phi,  0]]      (Z-Y-X angles, R = R_z R_y R_x),

   and h_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) qd_j qd_k (Christoffel symbols), dM/dq by
   complex step (step 1e-30: no truncation error, no cancellation, so exact to round-off).
   For locked coordinates the Lagrangian is reduced first (M_r(q_r) = S^T M(S q_r) S,
   differentiated w.r.t. the free coordinates only), so S^T h of the full chain is compared
   with a genuinely smaller system, not with S^T of the same thing.
2. The same chains built as an Exudyn ObjectKinematicTree (``validation/kinematic_tree.py``,
   as for the wheelset chain in ``validation/report.py::kinematic_tree_check``): mass matrix,
   -h at zero gravity, tau_g at zero rates and the full right-hand side tau_g - h.
3. A wrench (force f at a body point, free moment n) through ``generalized_forces`` equals the
   virtual work J^T [f; n], J from complex-step derivatives of the point's position and of the
   body's rotation matrix (omega_j = vee(dR/dq_j R^T)); gravity likewise (J_c^T m g).

Scaling of the comparisons
--------------------------
Mass 10 kg against inertias up to 2e6 kg m^2 put entries of very different size in one
matrix, so "relative to the largest entry" would not test the small rows at all. Matrices are
compared entry by entry relative to sqrt(M_ii M_jj) (which bounds |M_ij| for a positive
definite M), vectors row by row after dividing by sqrt(M_ii) (the generalized forces in the
metric of the kinetic energy), relative to the largest scaled reference entry. A floor of
1e-2 of the natural scale (sqrt(diag M)|qd| max|qd| for h) replaces the reference only
when it is nearly zero (rates drawn ~0, or convective terms that cancel), where the relative
error of round-off of the non-cancelling parts has no meaning.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings, strategies as st

from native_model.denoc import (
    convective_inertia,
    forward_kinematics,
    generalized_forces,
    generalized_inertia,
    gravity_wrenches,
    wrench_of_force_at_point,
)
from native_model.vehicle.floating_chain import (
    BODY_LINK,
    JOINTS,
    floating_chain,
    floating_state,
    free_joints,
    selection,
)
from railcore.vehicle_assembly import BODY_COORDINATES, CARBODY, FRAME, TEXTBOOK_COORDINATES
from validation.kinematic_tree import TreeEvaluator

# Part 1: DeNOC vs the closed form. Both are double-precision evaluations of a handful of
# products of sines and cosines; DeNOC works in world axes (R J R^T), so an entry like
# -s_chi I_x next to I_y, I_z ~ 2e6 carries round-off eps * 2e6, and h of (I_y - I_z) terms with
# I_y ~ I_z cancels to a small result: measured worst 2e-13 (I), 2e-12 (h, such a cancelling
# body). 1e-9 leaves a 500x margin; a 1e-9 relative change of h already fails it (checked), a
# wrong sign, axis or angle order gives O(1e-2..1).
RTOL_CLOSED = 1e-9
# Part 2: DeNOC vs Exudyn's C++ recursions (CRBA / RNEA about the joint frames vs DeNOC about
# the mass centre): the same quantities by different sums, round-off only; the same
# cancellations as in part 1 give a measured worst 3e-13 (-h), 2e-13 (M). 1e-10 as in
# tests/test_kinematic_tree.py (300x margin); a 1e-9 change of the tree's mass or I_x fails it.
RTOL_TREE = 1e-10
# Part 3: virtual work. tau = N^T w is a short backward recursion; J^T [f; n] a 3x3 product per
# column, J by complex step (exact to round-off). 1e-10 relative to |f|(1 + |r|) + |n|, the
# natural size of the generalized forces (lever arm r about the CG, up to ~3 m); measured 2e-16.
RTOL_FORCE = 1e-10
# Where the reference is below this fraction of its natural scale, the scale is used instead.
FLOOR_FRACTION = 1e-2

LOCKED_SETS = {
    "all six, joint order": JOINTS,
    "exact model, body order": BODY_COORDINATES[FRAME],
    "textbook twin (y, phi, psi)": TEXTBOOK_COORDINATES[CARBODY],
    "carbody without x": ("y", "z", "phi", "chi", "psi"),
    "yaw only": ("psi",),
    "pitch and bounce": ("z", "chi"),
}


# ------------------------------------------------------------------ closed form (no DeNOC code)

def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.result_type(a, float))


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.result_type(a, float))


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.result_type(a, float))


def rotation(theta):
    """R = R_z(psi) R_y(chi) R_x(phi) of the joint vector (x, y, z, psi, chi, phi)."""
    return rot_z(theta[3]) @ rot_y(theta[4]) @ rot_x(theta[5])


def body_rate_matrix(theta):
    """E with omega_body = E (psi_dot, chi_dot, phi_dot) for Z-Y-X angles."""
    chi, phi = theta[4], theta[5]
    sc, cc, sp_, cp = np.sin(chi), np.cos(chi), np.sin(phi), np.cos(phi)
    z = 0.0 * chi
    return np.array([[-sc, z, z + 1.0],
                     [sp_ * cc, cp, z],
                     [cp * cc, -sp_, z]])


def closed_form_mass_matrix(theta, mass, inertia):
    """M(theta) = blockdiag(m 1_3, E^T J E), joint order (x, y, z, psi, chi, phi)."""
    E = body_rate_matrix(theta)
    M = np.zeros((6, 6), dtype=E.dtype)
    M[:3, :3] = mass * np.eye(3)
    M[3:, 3:] = E.T @ np.diag(inertia) @ E
    return M


def christoffel_h(mass_matrix, q, q_dot, step=1e-30):
    """h = C(q, qd) qd of L = 1/2 qd^T M(q) qd, dM/dq_k by complex step."""
    n = len(q)
    dM = np.empty((n, n, n))  # dM[k] = dM/dq_k
    for k in range(n):
        qc = np.array(q, dtype=complex)
        qc[k] += 1j * step
        dM[k] = mass_matrix(qc).imag / step
    # h_i = (dM_ij/dq_k) qd_j qd_k - 1/2 (dM_jk/dq_i) qd_j qd_k
    return np.einsum("kij,j,k->i", dM, q_dot, q_dot) - 0.5 * np.einsum("ijk,j,k->i", dM, q_dot, q_dot)


def reduced_closed_form(free, q, q_dot, mass, inertia):
    """(M_r, h_r) of the rigid body with the coordinates not in ``free`` locked at zero:
    M_r(q_r) = S^T M(S q_r) S, h_r from the Christoffel symbols of M_r w.r.t. q_r."""
    S = np.zeros((6, len(free)))
    S[list(free), range(len(free))] = 1.0  # built here, not by floating_chain.selection

    def M_r(qr):
        return S.T @ closed_form_mass_matrix(S @ qr, mass, inertia) @ S

    return M_r(np.asarray(q, float)), christoffel_h(M_r, q, q_dot)


def body_point(theta, position, r_body):
    """World position of a point fixed in the body (r_body from the CG in body axes)."""
    return np.asarray(position) + theta[:3] + rotation(theta) @ r_body


def wrench_jacobian(theta, position, r_body, step=1e-30):
    """J (6 x 6): rows 0..2 d(point)/d(theta), rows 3..5 the angular-velocity columns
    vee(dR/dtheta_j R^T), all by complex step of the closed-form kinematics."""
    R = rotation(theta)
    J = np.zeros((6, 6))
    for j in range(6):
        tc = np.array(theta, dtype=complex)
        tc[j] += 1j * step
        J[:3, j] = body_point(tc, position, r_body).imag / step
        W = (rotation(tc).imag / step) @ R.T  # skew(omega_j)
        J[3:, j] = (W[2, 1], W[0, 2], W[1, 0])
    return J


# ------------------------------------------------------------------ DeNOC side

def denoc_terms(chain, free, q, q_dot, g=None):
    """S^T I S, S^T h (and S^T tau_g) of the floating chain at the body coordinates (q, q_dot)."""
    st_ = floating_state(chain, free, q, q_dot)
    I = generalized_inertia(chain, st_.data)
    h = convective_inertia(chain, st_.data)
    out = [st_.S.T @ I @ st_.S, st_.S.T @ h]
    if g is not None:
        out.append(st_.S.T @ generalized_forces(chain, st_.data, gravity_wrenches(chain, st_.data, g)))
    return out


# ------------------------------------------------------------------ comparisons

def matrix_error(A, B):
    """max |A_ij - B_ij| / sqrt(B_ii B_jj) (B positive definite)."""
    d = np.sqrt(np.diag(B))
    return float(np.max(np.abs(A - B) / np.outer(d, d)))


def vector_error(a, b, M_ref, natural):
    """max |a_i - b_i| / sqrt(M_ii), relative to the largest scaled reference entry
    (or to FLOOR_FRACTION of the natural scale, in the same units, where that is nearly zero)."""
    d = np.sqrt(np.diag(M_ref))
    ref = float(np.max(np.abs(b) / d))
    return float(np.max(np.abs(a - b) / d)) / max(ref, FLOOR_FRACTION * natural, 1e-300)


def convective_scale(M_ref, q_dot):
    """Natural size of sqrt(M_ii)^-1 h_i: |sqrt(diag M) qd| max|qd| (SI numbers; the translational
    rates enter too: Exudyn's spatial recursion at the joint frames has round-off ~eps m v^2 in
    the rotational rows where h = 0 exactly)."""
    return float(np.linalg.norm(np.sqrt(np.diag(M_ref)) * q_dot) * np.max(np.abs(q_dot), initial=0.0))


# ------------------------------------------------------------------ strategies

def _f(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False, allow_subnormal=False)


@st.composite
def principal_inertias(draw):
    """(I_x, I_y, I_z) in 10..2e6 kg m^2 with each at most the sum of the other two."""
    a = draw(_f(10.0, 2e6))
    b = draw(_f(10.0, 2e6))
    lo, hi = max(10.0, abs(a - b)), min(2e6, a + b)
    c = lo + draw(_f(0.0, 1.0)) * (hi - lo)
    I = [a, b, c]
    perm = draw(st.permutations(range(3)))
    return tuple(I[k] for k in perm)


@st.composite
def bodies(draw):
    mass = draw(_f(10.0, 5e4))
    inertia = draw(principal_inertias())
    position = np.array(draw(st.lists(_f(-5.0, 5.0), min_size=3, max_size=3)))
    return mass, inertia, position


@st.composite
def joint_states(draw):
    """(theta, theta_dot) in joint order: 0.1 m, 0.3 rad; 1 m/s, 1 rad/s."""
    theta = np.array(draw(st.lists(_f(-0.1, 0.1), min_size=3, max_size=3))
                     + draw(st.lists(_f(-0.3, 0.3), min_size=3, max_size=3)))
    theta_dot = np.array(draw(st.lists(_f(-1.0, 1.0), min_size=6, max_size=6)))
    return theta, theta_dot


@st.composite
def gravities(draw):
    """Gravity of 9.81 m/s^2 in a random direction (the vehicle frame may be inclined)."""
    v = np.array(draw(st.lists(_f(-1.0, 1.0), min_size=3, max_size=3)))
    n = np.linalg.norm(v)
    return np.array([0.0, 0.0, -9.81]) if n < 1e-3 else 9.81 * v / n


WORST = {}


def _record(key, value):
    WORST[key] = max(WORST.get(key, 0.0), value)
    return value


# ------------------------------------------------------------------ 0. the closed form itself

def test_closed_form_body_rates_and_rotation():
    """E really is d(omega_body)/d(rates) of R = R_z R_y R_x (omega_body = vee(R^T R_dot), R_dot
    by complex step), and the chain's last link has that rotation and the CG r_0 + (x, y, z):
    the closed form describes the floating chain of the docstring, not some other body."""
    rng = np.random.default_rng(7)
    chain = floating_chain("b", 1.0, (1.0, 1.0, 1.0), (1.0, -2.0, 3.0))
    for _ in range(20):
        theta = np.r_[rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.3, 0.3, 3)]
        theta_dot = rng.uniform(-1, 1, 6)
        R = rotation(theta)
        Rdot = rotation(theta + 1e-30j * theta_dot).imag / 1e-30
        W = R.T @ Rdot
        assert np.allclose(W, -W.T, atol=1e-14)
        omega_b = np.array([W[2, 1], W[0, 2], W[1, 0]])
        assert np.allclose(body_rate_matrix(theta) @ theta_dot[3:], omega_b, rtol=0, atol=1e-14)
        data = chain.create_data()
        forward_kinematics(chain, data, theta, theta_dot)
        assert np.allclose(data.R[BODY_LINK], R, rtol=0, atol=1e-15)
        assert np.allclose(data.c[BODY_LINK], np.array([1.0, -2.0, 3.0]) + theta[:3], rtol=0, atol=1e-14)
        assert np.allclose(data.omega[BODY_LINK], R @ omega_b, rtol=0, atol=1e-14)


# ------------------------------------------------------------------ 1. DeNOC vs closed form

@settings(max_examples=200, deadline=None)
@given(bodies(), joint_states())
def test_inertia_and_convective_terms_match_closed_form(body, state):
    mass, inertia, position = body
    theta, theta_dot = state
    chain = floating_chain("b", mass, inertia, position)
    I, h = denoc_terms(chain, tuple(range(6)), theta, theta_dot)
    M = closed_form_mass_matrix(theta, mass, inertia)
    h_ref = christoffel_h(lambda q: closed_form_mass_matrix(q, mass, inertia), theta, theta_dot)
    e_I = _record("closed I", matrix_error(I, M))
    e_h = _record("closed h", vector_error(h, h_ref, M, convective_scale(M, theta_dot)))
    assert e_I <= RTOL_CLOSED, (e_I, I, M)
    assert e_h <= RTOL_CLOSED, (e_h, h, h_ref)


@settings(max_examples=100, deadline=None)
@given(bodies(), joint_states(), st.sampled_from(sorted(LOCKED_SETS)))
def test_locked_coordinates_match_reduced_closed_form(body, state, which):
    """Only the free columns: S^T I S and S^T h of the chain at theta = S q against the reduced
    rigid body, in the order of the coordinate names (body order differs from joint order)."""
    mass, inertia, position = body
    theta, theta_dot = state
    free = free_joints(LOCKED_SETS[which])
    q, q_dot = theta[list(free)], theta_dot[list(free)]
    chain = floating_chain("c", mass, inertia, position)
    I, h = denoc_terms(chain, free, q, q_dot)
    M_r, h_r = reduced_closed_form(free, q, q_dot, mass, inertia)
    e_I = _record("closed I locked", matrix_error(I, M_r))
    e_h = _record("closed h locked", vector_error(h, h_r, M_r, convective_scale(M_r, q_dot)))
    assert e_I <= RTOL_CLOSED, (which, e_I)
    assert e_h <= RTOL_CLOSED, (which, e_h, h, h_r)


def test_textbook_twin_is_not_trivial():
    """The textbook twin's (y, phi, psi) at nonzero roll has a roll-dependent yaw inertia
    I_y s_phi^2 + I_z c_phi^2 and convective terms of (I_y - I_z) s_phi c_phi (a test of a
    constant diagonal matrix would pass for nearly anything)."""
    mass, inertia = 3.0e4, (5.0e4, 1.5e6, 1.4e6)
    free = free_joints(TEXTBOOK_COORDINATES[CARBODY])
    assert free == (1, 5, 3)
    q, q_dot = np.array([0.05, 0.2, -0.1]), np.array([0.3, 0.8, -0.6])
    I, h = denoc_terms(floating_chain("c", mass, inertia, (0.0, 0.0, 2.0)), free, q, q_dot)
    M_r, h_r = reduced_closed_form(free, q, q_dot, mass, inertia)
    s, c = np.sin(0.2), np.cos(0.2)
    assert abs(M_r[2, 2] - (inertia[1] * s * s + inertia[2] * c * c)) < 1e-9 * inertia[1]
    assert M_r[1, 2] == 0.0  # chi locked at 0: no roll-yaw product (-s_chi I_x)
    assert abs(h_r[1]) > 1e3 and abs(h_r[2]) > 1e3
    assert matrix_error(I, M_r) <= RTOL_CLOSED
    assert vector_error(h, h_r, M_r, convective_scale(M_r, q_dot)) <= RTOL_CLOSED


# ------------------------------------------------------------------ 2. DeNOC vs Exudyn

@settings(max_examples=100, deadline=None)
@given(bodies(), joint_states(), gravities(), st.sampled_from(sorted(LOCKED_SETS)))
def test_floating_chain_matches_kinematic_tree(body, state, g, which):
    """Exudyn's M_CRB, f_CRB(g = 0) = -h, f_CRB(thd = 0) = tau_g and f_CRB = tau_g - h against
    the DeNOC chain (all six joints), and the free columns of both for a locked set."""
    mass, inertia, position = body
    theta, theta_dot = state
    chain = floating_chain("b", mass, inertia, position)
    six = tuple(range(6))
    I, h, tau_g = denoc_terms(chain, six, theta, theta_dot, g)
    ev_g, ev_0 = TreeEvaluator(chain, g), TreeEvaluator(chain, (0.0, 0.0, 0.0))
    M_t, f_t = ev_g.evaluate(theta, theta_dot)
    _, f_h = ev_0.evaluate(theta, theta_dot)
    _, f_g = ev_g.evaluate(theta, np.zeros(6))

    s_h = convective_scale(I, theta_dot)
    s_g = float(np.sqrt(mass) * np.linalg.norm(g))  # |m g| / sqrt(m)
    errors = {
        "tree M": matrix_error(M_t, I),
        "tree -h": vector_error(f_h, -h, I, s_h),
        "tree tau_g": vector_error(f_g, tau_g, I, s_g),
        "tree rhs": vector_error(f_t, tau_g - h, I, s_h + s_g),
    }
    # the locked set: the free rows and columns, at theta = S q
    free = free_joints(LOCKED_SETS[which])
    S = selection(free)
    q, q_dot = theta[list(free)], theta_dot[list(free)]
    theta_l, theta_dot_l = S @ q, S @ q_dot
    I_l, h_l, tau_l = denoc_terms(chain, free, q, q_dot, g)
    M_l, f_l = ev_g.evaluate(theta_l, theta_dot_l)
    errors["tree M locked"] = matrix_error(S.T @ M_l @ S, I_l)
    errors["tree rhs locked"] = vector_error(S.T @ f_l, tau_l - h_l, I_l,
                                             convective_scale(I_l, q_dot) + s_g)
    for key, e in errors.items():
        _record(key, e)
        assert e <= RTOL_TREE, (key, e, which)
    # and Exudyn against the closed form (transitivity is not assumed)
    M = closed_form_mass_matrix(theta, mass, inertia)
    e = _record("tree M vs closed", matrix_error(M_t, M))
    assert e <= RTOL_TREE, e


# ------------------------------------------------------------------ 3. generalized forces

@settings(max_examples=120, deadline=None)
@given(bodies(), joint_states(), st.lists(_f(-3.0, 3.0), min_size=3, max_size=3),
       st.lists(_f(-1e5, 1e5), min_size=3, max_size=3), st.lists(_f(-1e5, 1e5), min_size=3, max_size=3),
       gravities(), st.sampled_from(sorted(LOCKED_SETS)))
def test_wrench_generalized_forces_are_virtual_work(body, state, r_body, force, moment, g, which):
    """tau = N^T w of a force at a body point plus a free moment equals J^T [f; n]; the weight
    m g at the CG equals J_c^T m g; the free columns are S^T of the same."""
    mass, inertia, position = body
    theta, _ = state
    r_body, force, moment = np.array(r_body), np.array(force), np.array(moment)
    chain = floating_chain("b", mass, inertia, position)
    data = chain.create_data()
    forward_kinematics(chain, data, theta)
    p = data.c[BODY_LINK] + data.R[BODY_LINK] @ r_body
    assert np.allclose(p, body_point(theta, position, r_body), rtol=0, atol=1e-13)
    w = np.zeros((6, 6))
    w[BODY_LINK] = wrench_of_force_at_point(data.c[BODY_LINK], p, force, moment)
    tau = generalized_forces(chain, data, w)

    J = wrench_jacobian(theta, position, r_body)
    tau_ref = J.T @ np.r_[force, moment]
    scale = np.linalg.norm(force) * (1.0 + np.linalg.norm(r_body)) + np.linalg.norm(moment)
    e = _record("wrench", float(np.max(np.abs(tau - tau_ref))) / max(scale, 1e-300))
    assert e <= RTOL_FORCE, (e, tau, tau_ref)

    J_c = wrench_jacobian(theta, position, np.zeros(3))
    tau_g = generalized_forces(chain, data, gravity_wrenches(chain, data, g))
    e = _record("gravity", float(np.max(np.abs(tau_g - J_c[:3].T @ (mass * g)))) / (mass * 9.81))
    assert e <= RTOL_FORCE, (e, tau_g)

    free = free_joints(LOCKED_SETS[which])
    q = theta[list(free)]
    st_ = floating_state(chain, free, q, np.zeros(len(free)))
    pl = st_.data.c[BODY_LINK] + st_.data.R[BODY_LINK] @ r_body
    wl = np.zeros((6, 6))
    wl[BODY_LINK] = wrench_of_force_at_point(st_.data.c[BODY_LINK], pl, force, moment)
    tau_l = st_.S.T @ generalized_forces(chain, st_.data, wl)
    J_l = wrench_jacobian(st_.S @ q, position, r_body)[:, list(free)]
    e = _record("wrench locked", float(np.max(np.abs(tau_l - J_l.T @ np.r_[force, moment]))) / max(scale, 1e-300))
    assert e <= RTOL_FORCE, (which, e)
