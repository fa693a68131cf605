"""railcore.modal_energy: kinetic-energy shares per body, motion and group, and the hunting label.

Tolerances: the shares are ratios of quadratic forms of one eigenvector, computed in a handful of
floating-point operations, so sums and analytic values hold to a few ulps; 1e-12 leaves three
orders of margin for the eigenvector's own rounding (LAPACK's backward error, eps times the
condition of these well-separated eigenvalues) without accepting any modelling error.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from railcore.case_file import load_case
from railcore.critical_speed import find_critical_speeds
from railcore.linear_system import LaurentSpeedFamily, LinearSystem
from railcore.modal_energy import (
    GROUPS,
    body_group,
    classify_critical_modes,
    classify_modes,
    hunting_label,
    modal_energy,
    split_coordinate,
)
from native_model.wheelset.linearization import speed_family

TOL = 1e-12


def _two_body(m_c: float, m_w: float, k: float = 4.0e5, alpha: float = 1e-3) -> LinearSystem:
    """Carbody and wheelset, laterally, joined by one spring (damping alpha K: classical modes)."""
    M = np.diag([m_c, m_w])
    K = k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    return LinearSystem(M, alpha * K, K, ("c.y", "w1.y"), speed=50.0)


def _elastic_mode(system: LinearSystem) -> tuple[complex, np.ndarray]:
    lam, vec = system.eigen()
    k = int(np.argmax(lam.imag))
    return complex(lam[k]), vec[:, k]


# ------------------------------------------------------------------------------------- analytic
@pytest.mark.parametrize("m_c, m_w, label", [(3000.0, 1000.0, "bogie hunting"), (1000.0, 3000.0, "carbody hunting")])
def test_two_body_mode_shares_are_the_mass_ratio(m_c, m_w, label):
    # The elastic mode of two free masses on one spring has u_c / u_w = -m_w / m_c (momentum
    # conservation), so T_c / T = m_c u_c^2 / (m_c u_c^2 + m_w u_w^2) = m_w / (m_c + m_w).
    system = _two_body(m_c, m_w)
    lam, v = _elastic_mode(system)
    omega2 = 4.0e5 * (1.0 / m_c + 1.0 / m_w)
    assert abs(lam) ** 2 == pytest.approx(omega2, rel=TOL)  # |lambda|^2 = k / m_red for C = alpha K
    e = modal_energy(system, lam, v)
    assert e.body("c").share == pytest.approx(m_w / (m_c + m_w), abs=TOL)
    assert e.body("w1").share == pytest.approx(m_c / (m_c + m_w), abs=TOL)
    assert e.group_share("carbody") == pytest.approx(m_w / (m_c + m_w), abs=TOL)
    assert e.group_share("frames") == 0.0
    assert e.label == label
    assert e.dominance == pytest.approx(max(m_c, m_w) / (m_c + m_w) - 0.5, abs=TOL)
    # T = 1/2 |lambda|^2 u^H M u for the eigenvector as LAPACK scales it
    u = v[:2]
    assert e.kinetic_energy == pytest.approx(0.5 * abs(lam) ** 2 * float(np.real(u.conj() @ system.M @ u)), rel=TOL)
    assert e.coupling_share == 0.0


def test_rigid_body_mode_has_no_shares():
    system = _two_body(3000.0, 1000.0)
    lam, vec = system.eigen()
    k = int(np.argmin(np.abs(lam)))  # the free translation: lambda = 0
    with pytest.raises(ValueError, match="no kinetic energy"):
        modal_energy(system, 0.0, vec[:, k])


def test_mass_coupling_is_split_symmetrically_within_a_body():
    # Carbody lateral y at a point h below its CG and roll phi: M_c = [[m, m h], [m h, I + m h^2]].
    # For u = (1, theta) (real) the symmetric split gives e_y = m + m h theta and
    # e_phi = m h theta + (I + m h^2) theta^2 (times |lambda|^2 / 2); a wheelset w1.y with
    # amplitude 0.5 and mass m_w adds m_w / 4. A coupling c between c.y and w1.y in M is not
    # assigned to a body: T - sum T_k = 2 c * 1 * 0.5.
    m, h, I, m_w, c, theta = 30.0e3, -0.8, 60.0e3, 1.5e3, 200.0, -0.3
    M = np.array([[m, m * h, c], [m * h, I + m * h * h, 0.0], [c, 0.0, m_w]])
    system = LinearSystem(M, np.zeros((3, 3)), np.eye(3), ("c.y", "c.phi", "w1.y"), speed=30.0)
    u = np.array([1.0, theta, 0.5]) * (0.3 - 2.0j)  # any complex scaling
    e = modal_energy(system, 2.0j * math.pi, u)
    e_y, e_phi, e_w = m + m * h * theta, m * h * theta + (I + m * h * h) * theta**2, m_w * 0.25
    total = e_y + e_phi + e_w
    carbody = e.body("c")
    assert carbody.motion_share("lateral") == pytest.approx(e_y / total, abs=TOL)
    assert carbody.motion_share("roll") == pytest.approx(e_phi / total, abs=TOL)
    assert carbody.share == pytest.approx((e_y + e_phi) / total, abs=TOL)
    assert e.body("w1").share == pytest.approx(e_w / total, abs=TOL)
    assert e.coupling_share == pytest.approx(2.0 * c * 0.5 / total, abs=TOL)
    assert dict(e.motions) == pytest.approx({"lateral": (e_y + e_w) / total, "roll": e_phi / total}, abs=TOL)


# -------------------------------------------------------------------------------- general checks
def _vehicle_like_system(seed: int = 3) -> LinearSystem:
    """Two wheelsets, a frame and a carbody with random positive mass blocks (coupled within a
    body), random stiffness and damping: every mode has a generic shape."""
    rng = np.random.default_rng(seed)
    names = [("w1", ("x", "y", "psi")), ("w2", ("x", "y", "psi")), ("b1", ("y", "phi", "psi")),
             ("c", ("x", "y", "z", "phi", "chi", "psi"))]
    coords = tuple(f"{b}.{q}" for b, qs in names for q in qs)
    n = len(coords)
    M = np.zeros((n, n))
    start = 0
    for _, qs in names:
        B = rng.normal(size=(len(qs), len(qs)))
        M[start:start + len(qs), start:start + len(qs)] = B @ B.T + len(qs) * np.eye(len(qs))
        start += len(qs)
    S = rng.normal(size=(n, n))
    K = S @ S.T + n * np.eye(n) + 0.3 * rng.normal(size=(n, n))  # non-symmetric: creep-like
    D = rng.normal(size=(n, n))
    return LinearSystem(M, 0.05 * (D @ D.T), K, coords, speed=40.0)


def test_shares_sum_to_one_for_every_mode():
    system = _vehicle_like_system()
    lam, vec = system.eigen()
    for k in range(lam.size):
        e = modal_energy(system, lam[k], vec[:, k])
        assert sum(b.share for b in e.bodies) == pytest.approx(1.0, abs=TOL)
        assert sum(s for _, s in e.groups) == pytest.approx(1.0, abs=TOL)
        assert sum(s for _, s in e.motions) == pytest.approx(1.0, abs=TOL)
        for b in e.bodies:
            assert 0.0 <= b.share <= 1.0
            assert sum(s for _, s in b.motions) == pytest.approx(b.share, abs=TOL)
        assert e.coupling_share == pytest.approx(0.0, abs=TOL)  # block-diagonal M
        assert [g for g, _ in e.groups] == list(GROUPS)
        assert e.label in ("carbody hunting", "bogie hunting")
        assert (e.label == "carbody hunting") == (e.group_share("carbody") > 0.5)


def test_shares_do_not_depend_on_the_eigenvector_scaling():
    system = _vehicle_like_system(seed=11)
    lam, vec = system.eigen()
    k = int(np.argmax(lam.real))
    ref = modal_energy(system, lam[k], vec[:, k])
    for scale in (1e-6, -3.0, 2.7 - 1.3j, 1e4j):
        e = modal_energy(system, lam[k], scale * vec[:, k])
        for a, b in zip(e.bodies, ref.bodies):
            assert a.share == pytest.approx(b.share, abs=TOL)
            assert dict(a.motions) == pytest.approx(dict(b.motions), abs=TOL)
    # the displacement part alone, and the eigenvector recomputed from the eigenvalue, agree too
    for e in (modal_energy(system, lam[k], vec[: system.n_dof, k]), modal_energy(system, lam[k])):
        assert [b.share for b in e.bodies] == pytest.approx([b.share for b in ref.bodies], abs=TOL)
    # the conjugate member of the pair has the conjugate eigenvector and the same shares
    e = modal_energy(system, np.conj(lam[k]), np.conj(vec[:, k]))
    assert [b.share for b in e.bodies] == pytest.approx([b.share for b in ref.bodies], abs=TOL)


def test_wrong_inputs_are_rejected():
    system = _vehicle_like_system()
    with pytest.raises(ValueError, match="entries"):
        modal_energy(system, 1.0j, np.ones(5))
    with pytest.raises(ValueError, match="not an eigenvalue"):
        modal_energy(system, 1234.5 + 0.0j)


# ------------------------------------------------------------------------------------ names, label
def test_coordinate_names_and_groups():
    assert split_coordinate("w3.psi") == ("w3", "psi")
    assert split_coordinate("psi") == ("", "psi")
    assert [body_group(b) for b in ("c", "b1", "b2", "w1", "w4", "", "x7", "cb")] == [
        "carbody", "frames", "frames", "wheelsets", "wheelsets", "wheelsets", "other", "other"]


def test_label_thresholds():
    assert hunting_label({"wheelsets": 1.0}) == ("wheelset hunting", 0.5)
    label, d = hunting_label({"carbody": 0.5 + 1e-9, "frames": 0.3, "wheelsets": 0.2 - 1e-9})
    assert label == "carbody hunting" and d == pytest.approx(1e-9, abs=1e-15)
    assert hunting_label({"carbody": 0.2, "frames": 0.5, "wheelsets": 0.3})[0] == "bogie hunting"
    # a frame that does not move still makes it a bogie, not a lone wheelset
    assert hunting_label({"frames": 0.0, "wheelsets": 1.0})[0] == "bogie hunting"
    # exactly half and half: neither group has more than half
    assert hunting_label({"carbody": 0.5, "wheelsets": 0.5})[0] == "unclassified"
    assert hunting_label({"carbody": 0.1, "other": 0.8, "wheelsets": 0.1})[0] == "unclassified"


# ----------------------------------------------------------------------------- suspended wheelset
@pytest.fixture(scope="module")
def exact_search():
    case = load_case("suspended_wheelset_exact")
    family = speed_family(case)
    s = case.speed
    return family, find_critical_speeds(family, s.V_min, s.V_max, n_scan=s.n_scan)


def test_suspended_wheelset_critical_mode_is_wheelset_hunting(exact_search):
    family, result = exact_search
    (e,) = classify_critical_modes(result, family)
    crit = result.critical_speed
    assert e.label == "wheelset hunting"
    assert e.bodies[0].body == "" and e.bodies[0].share == pytest.approx(1.0, abs=TOL)
    assert e.frequency_hz == pytest.approx(crit.frequency_hz, rel=TOL)
    # One body with diagonal M (x does not move in this mode): the yaw/lateral energy ratio is
    # I_psi r^2 / m_y with r = |psi / y| the crossing's amplitude ratio (rad/m).
    M = family.M
    i_y, i_psi = family.coordinates.index("y"), family.coordinates.index("psi")
    ratio = M[i_psi, i_psi] * crit.amplitude_ratio**2 / M[i_y, i_y]
    assert e.bodies[0].motion_share("yaw") / e.bodies[0].motion_share("lateral") == pytest.approx(ratio, rel=1e-10)
    assert e.bodies[0].motion_share("longitudinal") == pytest.approx(0.0, abs=TOL)
    # the same from the (system, eigenvalue) form, eigenvector recomputed
    (e2,) = classify_modes([(family.at(crit.speed), crit.eigenvalue)])
    assert dict(e2.motions) == pytest.approx(dict(e.motions), abs=1e-10)
    # every crossing, and JSON
    assert len(classify_critical_modes(result, family, all_crossings=True)) == len(result.crossings)
    assert json.loads(json.dumps(e.to_dict()))["bodies"][0]["motions"]["lateral"] == pytest.approx(
        e.bodies[0].motion_share("lateral"))


def test_classify_critical_modes_checks_the_coordinates(exact_search):
    family, result = exact_search
    other = LaurentSpeedFamily(M=np.eye(3), C0=np.eye(3), C_inv=np.zeros((3, 3)), C_lin=np.zeros((3, 3)),
                               K0=np.eye(3), K_inv=np.zeros((3, 3)), K_lin=np.zeros((3, 3)),
                               coordinates=("w1.x", "w1.y", "w1.psi"))
    with pytest.raises(ValueError, match="differ"):
        classify_critical_modes(result, other)


def _modal_energy_per_call(system, eigenvalue, eigenvector):
    """modal_energy as written before the per-coordinates layout was kept (every name split, every
    block's grid and the inter-body mask formed per call): the reference it must equal bit for bit."""
    from railcore.modal_energy import (MOTIONS, BodyEnergy, ModalEnergy, _MOTION_ORDER, _bodies, _displacement,
                                       car_of)

    eigenvalue = complex(eigenvalue)
    u = _displacement(system, eigenvalue, eigenvector)
    M = system.M
    bodies = _bodies(system.coordinates)
    scale = 0.5 * abs(eigenvalue) ** 2
    energies = {}
    for body, idx in bodies.items():
        uk = u[idx]
        energies[body] = scale * np.real(np.conj(uk) * (M[np.ix_(idx, idx)] @ uk))
    partitioned = float(sum(e.sum() for e in energies.values()))
    off = np.array(M)
    for idx in bodies.values():
        off[np.ix_(idx, idx)] = 0.0
    coupling = scale * float(np.real(np.conj(u) @ off @ u))
    body_rows, group_sums, motion_sums = [], {}, dict.fromkeys(_MOTION_ORDER, 0.0)
    for body, idx in bodies.items():
        per_motion = {}
        for i, e in zip(idx, energies[body]):
            motion = MOTIONS.get(split_coordinate(system.coordinates[i])[1], "other")
            per_motion[motion] = per_motion.get(motion, 0.0) + float(e) / partitioned
        motions = tuple((m, per_motion[m]) for m in _MOTION_ORDER if m in per_motion)
        share = float(energies[body].sum()) / partitioned
        group = body_group(body)
        body_rows.append(BodyEnergy(body=body, group=group, share=share, motions=motions))
        group_sums[group] = group_sums.get(group, 0.0) + share
        for m, s in motions:
            motion_sums[m] += s
    label, dominance = hunting_label(group_sums)
    car_sums = {}
    for b in body_rows:
        if car_of(b.body):
            car_sums[car_of(b.body)] = car_sums.get(car_of(b.body), 0.0) + b.share
    present = {MOTIONS.get(split_coordinate(c)[1], "other") for c in system.coordinates}
    return ModalEnergy(eigenvalue=eigenvalue, frequency_hz=abs(eigenvalue.imag) / (2.0 * math.pi),
                       damping_ratio=-eigenvalue.real / abs(eigenvalue), speed=system.speed,
                       kinetic_energy=partitioned, bodies=tuple(body_rows),
                       groups=tuple((g, group_sums.get(g, 0.0)) for g in GROUPS),
                       motions=tuple((m, motion_sums[m]) for m in _MOTION_ORDER if m in present),
                       coupling_share=coupling / partitioned, label=label, dominance=dominance,
                       cars=tuple(car_sums.items()))


def test_kept_layout_gives_the_per_call_classification_bit_for_bit():
    """Every mode of a block-diagonal car-like system, of one with inter-body mass coupling and of a
    two-car trainset's names (cars, plain and unknown coordinates): modal_energy with its kept
    per-coordinates layout equals the per-call computation field by field, floats exactly."""
    rng = np.random.default_rng(5)
    systems = [_vehicle_like_system(seed=3)]
    coupled = _vehicle_like_system(seed=4)
    n = coupled.n_dof
    M = coupled.M + 0.05 * np.diag(np.full(n - 1, coupled.M.diagonal().min()), 1)
    systems.append(LinearSystem(M + M.T - np.diag(M.diagonal()), coupled.C, coupled.K, coupled.coordinates, 30.0))
    names = ("c1.c.y", "c1.c.psi", "c1.w1.y", "c1.w1.psi", "c2.b1.phi", "c2.w1.y", "y", "c2.w1.theta")
    A = rng.normal(size=(8, 8))
    systems.append(LinearSystem(A @ A.T + 8 * np.eye(8), np.eye(8), A @ A.T + np.eye(8), names, 20.0))
    checked = 0
    for system in systems:
        lam, vec = system.eigen()
        for k in range(lam.size):
            if abs(lam[k]) < 1e-9:
                continue
            got, want = modal_energy(system, lam[k], vec[:, k]), _modal_energy_per_call(system, lam[k], vec[:, k])
            assert got == want
            checked += 1
    assert checked > 40
