"""Trainsets (docs/trainsets.md): the reader and its errors, the coupler's generalized forces
against their closed form (T4), the limiting cases (free couplers: each car's own V_cr, N-fold;
stiff couplers: one V_cr independent of N), native vs Exudyn for N = 2 and 3, and the per-car
classification of the crossing modes."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from railcore.case_file import case_from_mapping, get_parameter, with_parameters
from railcore.errors import CaseError
from railcore.modal_energy import LOCALIZED
from tests.vehicle_cases import CONE_CAR

import native_model.vehicle.linearization as nvl
from native_model.vehicle.model import vehicle_model

#: The cone car without the features the Exudyn builder refuses (I_x_w != I_z_w, h_p off the axle).
CAR = {k: copy.deepcopy(v) for k, v in CONE_CAR.items() if k not in ("case", "speed")}
CAR["wheelset"]["I_z_w"] = CAR["wheelset"]["I_x_w"]
CAR["primary"].pop("h_p")
COUPLER = {"l_r": 12.0, "l_f": 12.0, "h": 1.0, "L": 1.0}
#: Chosen coupler values (no published ones): soft enough that the cars hunt with their own bogies.
SOFT = {"k_y": 1e6, "c_y": 1e4, "k_psi": 1e6, "c_psi": 1e4}


def trainset(n: int, car=None, **coupler):
    data = {"case": {"name": f"cone_trainset_{n}", "model": "trainset", "kinematics": "exact"},
            "trainset": {"n_cars": n}, "car": copy.deepcopy(CAR if car is None else car),
            "speed": {"V_min": 5.0, "V_max": 150.0}, "coupler": {**COUPLER, **coupler}}
    return case_from_mapping(data, f"<cone trainset {n}>")


def single_car():
    return case_from_mapping({"case": {"name": "cone_car", "model": "car", "kinematics": "exact"},
                              **copy.deepcopy(CAR), "speed": {"V_min": 5.0, "V_max": 150.0}})


# --------------------------------------------------------------------------------------------------
# Reader
# --------------------------------------------------------------------------------------------------

def test_reader_per_car_overrides_paths_and_errors():
    car = copy.deepcopy(CAR)
    car["c2"] = {"carbody": {"m_c": 33000.0}, "wheelset": {"w1": {"gamma": 0.12}}}
    case = trainset(3, car, **SOFT)
    v = case.vehicle
    assert [c.carbody.m_c for c in v.cars] == [30000.0, 33000.0, 30000.0]
    assert v.wheelset(5).gamma == 0.12 and v.wheelset(1).gamma == 0.1 and v.wheelset(9).gamma == 0.1
    # carbody CGs l_r + L + l_f = 25 m apart (T1), whatever the cars' dx_c
    xc = [x + c.carbody.dx_c for x, c in zip(v.car_x, v.cars)]
    assert np.diff(xc) == pytest.approx([-25.0, -25.0], abs=1e-12)
    assert get_parameter(case, "car.c2.carbody.m_c") == 33000.0
    assert get_parameter(case, "coupler.k2.k_y") == 1e6
    changed = with_parameters(case, {"coupler.k2.k_y": 2e6, "car.c3.carbody.m_c": 31000.0})
    assert [c.k_y for c in changed.vehicle.couplers] == [1e6, 2e6]
    assert [c.carbody.m_c for c in changed.vehicle.cars] == [30000.0, 33000.0, 31000.0]
    with pytest.raises(CaseError, match=r"coupler\.k2\.k_y: got -1"):
        with_parameters(case, {"coupler.k2.k_y": -1.0})
    with pytest.raises(CaseError, match=r"car\.c2\.carbody\.m_c"):
        with_parameters(case, {"car.c2.carbody.m_c": -5.0})
    with pytest.raises(CaseError, match=r"unknown coupler k3"):
        get_parameter(case, "coupler.k3.k_y")
    data = copy.deepcopy(case.document.tables)
    del data["coupler"]["l_f"]
    with pytest.raises(CaseError, match=r"coupler\.k1\.l_f: missing required key"):
        case_from_mapping(data)


# --------------------------------------------------------------------------------------------------
# The coupler's generalized forces against their closed form
# --------------------------------------------------------------------------------------------------

def test_coupler_stiffness_and_damping_are_the_closed_form_T4():
    """K and C of two coupled cars minus those of the same cars uncoupled are J^T k J and
    J^T c J of eq. (T4), written here by hand in the carbody coordinates (y, phi, psi, z, chi);
    1e-6 of the coupler's own scale: the complex-step matrices are exact to rounding."""
    V = 40.0
    free = nvl.linearize(vehicle_model(trainset(2)), V)
    coupled = nvl.linearize(vehicle_model(trainset(2, **SOFT)), V)
    names = free.coordinates
    dK, dC = coupled.K - free.K, coupled.C - free.C
    c = CAR["carbody"]
    e = COUPLER["h"] - c["h_c"]  # pivot height above the carbody CG
    b = 0.5  # l_y_psi, the default
    i = {n: names.index(n) for n in ("c1.c.y", "c1.c.phi", "c1.c.psi", "c2.c.y", "c2.c.phi", "c2.c.psi",
                                     "c1.c.chi", "c2.c.chi", "c1.c.z", "c2.c.z")}
    n = len(names)
    # lateral: relative y of Q (rear car, l_f ahead) minus P (front car, l_r behind), T2
    J_y = np.zeros(n)
    J_y[[i["c2.c.y"], i["c2.c.psi"], i["c2.c.phi"]]] = [1.0, COUPLER["l_f"], -e]
    J_y[[i["c1.c.y"], i["c1.c.psi"], i["c1.c.phi"]]] = [-1.0, COUPLER["l_r"], e]
    # the yaw pair, T3: each spring's x-elongation at y = +-b
    Ks, Cs = SOFT["k_psi"] / (2 * b * b), SOFT["c_psi"] / (2 * b * b)
    K_exp = SOFT["k_y"] * np.outer(J_y, J_y)
    C_exp = SOFT["c_y"] * np.outer(J_y, J_y)
    for s in (1.0, -1.0):
        J_x = np.zeros(n)
        J_x[[i["c2.c.psi"], i["c2.c.chi"]]] = [-s * b, e]
        J_x[[i["c1.c.psi"], i["c1.c.chi"]]] = [s * b, -e]
        K_exp += Ks * np.outer(J_x, J_x)
        C_exp += Cs * np.outer(J_x, J_x)
    scale = max(SOFT["k_y"] * COUPLER["l_f"] ** 2, SOFT["k_psi"])
    assert np.max(np.abs(dK - K_exp)) < 1e-6 * scale
    assert np.max(np.abs(dC - C_exp)) < 1e-6 * scale * SOFT["c_y"] / SOFT["k_y"]
    # the relative yaw stiffness: -k_psi of the pair (T3) plus the lateral spring's k_y l_r l_f
    assert dK[i["c1.c.psi"], i["c2.c.psi"]] == pytest.approx(
        SOFT["k_y"] * COUPLER["l_r"] * COUPLER["l_f"] - SOFT["k_psi"], rel=1e-9)
    assert np.all(coupled.M == free.M)


def test_compiled_family_equals_the_complex_step_reference_for_a_trainset():
    """The compiled linearization (the default) takes the couplers and inter-car dampers as any
    element: its matrices equal the complex-step reference path's to 1e-8 of their norms (the
    car's tolerance, tests/test_compiled_linearization.py)."""
    from native_model.vehicle.compiled_linearization import compiled_refusal, compiled_speed_family

    model = vehicle_model(trainset(2, **SOFT, c_yd=5e4))
    assert compiled_refusal(model) is None
    fast, ref = compiled_speed_family(model, reference="steady").at(60.0), nvl.speed_family(model).at(60.0)
    for a, b in ((fast.M, ref.M), (fast.C, ref.C), (fast.K, ref.K)):
        assert np.max(np.abs(a - b)) <= 1e-8 * np.max(np.abs(b))
    assert fast.first_order is not None and ref.first_order is not None


# --------------------------------------------------------------------------------------------------
# Limiting cases
# --------------------------------------------------------------------------------------------------

def test_free_couplers_give_each_car_its_own_critical_speed_n_fold():
    from validation.vehicle_analysis import multiplicity, vehicle_critical_speed

    one = vehicle_critical_speed(single_car(), "native", scan="adaptive")
    three = vehicle_critical_speed(trainset(2), "native", scan="adaptive")
    v1, v3 = one.result.critical_speed.speed, three.result.critical_speed.speed
    # the same matrices block by block: the same eigenvalues, the search's tolerance apart at most
    assert v3 == pytest.approx(v1, rel=1e-9)
    assert [c.direction for c in three.result.crossings] == [c.direction for c in one.result.crossings]
    assert multiplicity(three.family, three.result.critical_speed, rtol=1e-9) == 2
    m = three.modes[0]
    assert sum(s for _, s in m.cars) == pytest.approx(1.0, abs=1e-12)


def test_stiff_couplers_one_speed_independent_of_n():
    """Couplers 100x the soft ones: V_cr(3) equals V_cr(2) to 1e-4 (measured -1.6e-5; and
    V_cr(5) / V_cr(2) - 1 = -1.7e-5), while the soft couplers move it by more than the tolerance
    (measured -3.0e-4 from 2 to 3 cars), so the check can fail."""
    from validation.vehicle_analysis import vehicle_critical_speed

    stiff = {k: 100.0 * v for k, v in SOFT.items()}
    v = [vehicle_critical_speed(trainset(n, **stiff), "native", scan="adaptive").result.critical_speed.speed
         for n in (2, 3)]
    assert v[1] == pytest.approx(v[0], rel=1e-4)


# --------------------------------------------------------------------------------------------------
# Native vs Exudyn
# --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("n, dampers", [(2, {"c_yd": 5e4}), (3, {})])
def test_native_vs_exudyn_eigenvalues_and_critical_speed(n, dampers):
    """Every native eigenvalue paired with Exudyn's at 0.9 V_cr within 1 %; Exudyn's least-damped
    mode changes sign between 0.999 and 1.001 times the native V_cr (linear 0.1 %). Contact
    stiffness 4e11 N/m (the cone bogie's: 1/k_n offset 2e-5 measured on the cone trainset, 2 cars:
    108.2617 native, 108.2635 m/s Exudyn). The 2 cars with inter-car yaw dampers (T5, Maxwell
    elements between the carbodies: one first-order state each in both models; measured 3.8e-5,
    V_cr 108.2591 m/s native)."""
    from exudyn_models.vehicle import ExudynVehicleSpeedFamily
    from exudyn_models.wheelset import ContactSettings
    from validation.compare import pair_eigenvalues
    from validation.vehicle_analysis import vehicle_critical_speed

    case = trainset(n, **SOFT, **dampers)
    native = vehicle_critical_speed(case, "native", scan="adaptive")
    Vc = native.result.critical_speed.speed
    ex = ExudynVehicleSpeedFamily(case, ContactSettings(k_n=4e11))
    lam_n = np.linalg.eigvals(native.family.state_matrix(0.9 * Vc))
    lam_e = np.linalg.eigvals(ex.state_matrix(0.9 * Vc))
    pairs, _ = pair_eigenvalues(lam_n, lam_e)
    assert len(pairs) == np.count_nonzero(lam_n.imag >= 0.0)  # every native one, by its upper member
    assert max(p.relative_error for p in pairs) < 0.01

    def growth(V):
        lam = np.linalg.eigvals(ex.state_matrix(V))
        lam = lam[np.abs(lam) > 1e-3]  # the free longitudinal rigid-body modes
        return np.max(lam.real)

    assert growth(0.999 * Vc) < 0.0 < growth(1.001 * Vc)


# --------------------------------------------------------------------------------------------------
# The per-car report
# --------------------------------------------------------------------------------------------------

def _toml(data, prefix=""):
    """A nested mapping as TOML text (tables of scalars; enough for a case)."""
    plain = {k: v for k, v in data.items() if not isinstance(v, dict)}
    out = [f"[{prefix}]"] if prefix and plain else []
    out += [f"{k} = {v!r}" if not isinstance(v, str) else f'{k} = "{v}"' for k, v in plain.items()]
    for k, v in data.items():
        if isinstance(v, dict):
            out.append(_toml(v, f"{prefix}.{k}" if prefix else k))
    return "\n".join(out)


def test_critical_speed_command_reports_cars(tmp_path, capsys):
    """``railhunt critical-speed TRAINSET`` (native): every crossing with each car's share, the
    localization by the stated rule, and the JSON's per-car shares summing to 1."""
    import json

    from validation.cli import main

    case = trainset(2, **SOFT)
    tables = copy.deepcopy(case.document.tables)
    # the command's grid scan, short: 6 speeds over 95-120 m/s bracket the one crossing (108.26 m/s)
    tables["speed"] = {"V_min": 95.0, "V_max": 120.0, "n_scan": 6}
    path = tmp_path / "cone_trainset_2.toml"
    path.write_text(_toml(tables))
    assert main(["critical-speed", str(path)]) == 0
    text = capsys.readouterr().out
    assert "per car" in text and ("localized on c" in text or "spread along the train" in text)
    from validation.vehicle_analysis import vehicle_critical_speed, vehicle_summary

    summary = json.loads(json.dumps(vehicle_summary(case, vehicle_critical_speed(case, scan="adaptive"))))
    assert summary["vehicle"] == "trainset" and summary["crossings"]
    for c in summary["crossings"]:
        cls = c["classification"]
        assert sum(cls["cars"].values()) == pytest.approx(1.0, abs=1e-9)
        assert cls["localized"] == (max(cls["cars"].values()) > LOCALIZED)


def test_coupler_sensitivity_against_central_differences_of_the_search():
    """dV_cr/dk_y of coupler k1 (eigenvalue derivatives, railcore.sensitivity, through the
    trainset's with_parameters paths) against central differences of the critical-speed search
    at k_y (1 +- 5 %), tol 1e-8 m/s: agreement to 2 % (measured 1.7e-4; what remains is the
    difference's O(h^2) truncation and the sensitivity's own central difference of the state
    matrix; the search tolerance adds 1e-8 / (2 h |dV/dk_y|) ~ 4e-4 at most)."""
    from railcore.critical_speed import find_critical_speeds
    from validation.vehicle_analysis import coordinate_pair, vehicle_family, vehicle_sensitivities

    case = trainset(2, **SOFT)
    table, _ = vehicle_sensitivities(case, "native", ["coupler.k1.k_y"])
    d = table.rows[0].dV_dp
    h = 0.05 * SOFT["k_y"]

    def v(k):
        c = with_parameters(case, {"coupler.k1.k_y": k})
        r = find_critical_speeds(vehicle_family(c, "native"), 100.0, 115.0, n_scan=4, tol=1e-8,
                                 coordinate_pair=coordinate_pair(c), scan="adaptive")
        return r.critical_speed.speed

    fd = (v(SOFT["k_y"] + h) - v(SOFT["k_y"] - h)) / (2 * h)
    assert d == pytest.approx(fd, rel=0.02)


def test_car_shares_of_a_hand_made_mode():
    """modal_energy on a two-car system written by hand: M = diag(m), u chosen so that each
    body's energy is m_i |u_i|^2 / 2 |lambda|^2: car shares by hand, the groups of the bodies
    behind the car prefix, localized exactly when the largest car has more than 1/2."""
    from railcore.linear_system import LinearSystem
    from railcore.modal_energy import modal_energy

    names = ("c1.w1.y", "c1.b1.y", "c1.c.y", "c2.w1.y", "c2.b1.y", "c2.c.y")
    m = np.array([1.0, 2.0, 4.0, 1.0, 2.0, 4.0])
    n = len(names)
    system = LinearSystem(np.diag(m), np.zeros((n, n)), np.eye(n), names, 10.0)
    for u, c1 in (([1, 1, 1, 0.5, 0.5, 0.5], 0.8), ([1, 0, 0, 0, 0, 1], 0.2)):
        e = m * np.abs(np.asarray(u, float)) ** 2
        mode = modal_energy(system, 1j, np.asarray(u, complex))
        assert dict(mode.cars)["c1"] == pytest.approx(e[:3].sum() / e.sum(), rel=1e-12) == pytest.approx(c1)
        assert mode.localized == (max(c1, 1 - c1) > LOCALIZED)
        assert mode.largest_car[0] == ("c1" if c1 > 0.5 else "c2")
        assert {b.body: b.group for b in mode.bodies} == {"c1.w1": "wheelsets", "c1.b1": "frames",
                                                          "c1.c": "carbody", "c2.w1": "wheelsets",
                                                          "c2.b1": "frames", "c2.c": "carbody"}


def test_cars_from_a_list_of_files(tmp_path):
    """``[trainset] cars``: one car file per car, relative to the trainset file; a file's error
    names the car's path and the file; a list of the wrong length is refused."""
    from railcore.case_file import read_case_file

    heavy = copy.deepcopy(CAR)
    heavy["carbody"]["m_c"] = 36000.0
    for name, car in (("light.toml", CAR), ("heavy.toml", heavy)):
        (tmp_path / name).write_text(_toml({"case": {"name": name[:-5], "model": "car"}, **copy.deepcopy(car),
                                            "speed": {"V_min": 5.0, "V_max": 150.0}}))
    tables = {"case": {"name": "mixed", "model": "trainset"},
              "trainset": {"n_cars": 3, "cars": ["light.toml", "heavy.toml", "light.toml"]},
              "coupler": {**COUPLER, **SOFT}}
    (tmp_path / "mixed.toml").write_text(_toml(tables))
    case = read_case_file(tmp_path / "mixed.toml")
    assert [c.carbody.m_c for c in case.vehicle.cars] == [30000.0, 36000.0, 30000.0]
    tables["trainset"]["cars"] = ["light.toml", "heavy.toml"]
    (tmp_path / "short.toml").write_text(_toml(tables))
    with pytest.raises(CaseError, match=r"trainset\.cars: .*a list of 3 car case files"):
        read_case_file(tmp_path / "short.toml")
    heavy["carbody"]["m_c"] = -1.0
    (tmp_path / "heavy.toml").write_text(_toml({"case": {"name": "heavy", "model": "car"}, **heavy,
                                                "speed": {"V_min": 5.0, "V_max": 150.0}}))
    with pytest.raises(CaseError, match=r"car\.c2\.carbody\.m_c: .*heavy\.toml"):
        read_case_file(tmp_path / "mixed.toml")
