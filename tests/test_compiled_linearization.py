"""The compiled linearization of the native vehicle (native_model.vehicle.compiled_linearization)
against its exact twin, the complex-step speed family of native_model.vehicle.linearization.

Tolerance 1e-9 of each matrix's norm (per Laurent term: of the norm of that matrix's three terms at
the middle sample speed): the velocity and dashpot columns are exact two-point differences
(a polynomial of degree 2 in q', linear in s; measured <= 2e-16), the position columns a
sixth-order central difference with h = 3e-5 whose truncation and rounding were measured at
1.2e-12 (cone bogie) to 1.8e-11 (Manchester car) of ||K||: the bound leaves a factor 50.
"""

import copy
import dataclasses

import numpy as np
import pytest

from native_model.vehicle.compiled_linearization import compiled_refusal, compiled_speed_family
from native_model.vehicle.linearization import speed_family
from native_model.vehicle.model import vehicle_model
from railcore.case_file import case_from_mapping, load_case
from railcore.critical_speed import find_critical_speeds
from railcore.errors import ModelError
from validation.vehicle_analysis import COORDINATE_PAIR, vehicle_family
from vehicle_cases import CONE_BOGIE, CONE_CAR

RTOL = 1e-9
_MODELS: dict = {}


def _model(name):
    if name not in _MODELS:
        case = case_from_mapping(copy.deepcopy(CONE_BOGIE), "cone_bogie") if name == "cone_bogie" else load_case(name)
        _MODELS[name] = vehicle_model(case)
    return _MODELS[name]


def _assert_same_family(fast, ref, V_mid, rtol=RTOL):
    assert fast.coordinates == ref.coordinates
    assert np.linalg.norm(fast.M - ref.M) <= rtol * np.linalg.norm(ref.M)
    for X in ("C", "K"):
        terms = [(f"{X}0", 1.0), (f"{X}_inv", 1.0 / V_mid), (f"{X}_lin", V_mid)]
        scale = sum(np.linalg.norm(getattr(ref, t)) * w for t, w in terms)
        for t, w in terms:
            err = np.linalg.norm(getattr(fast, t) - getattr(ref, t)) * w
            assert err <= rtol * scale, (t, err / scale)
    if ref.first_order is None:
        assert fast.first_order is None
        return
    a, b = fast.first_order, ref.first_order
    assert a.names == b.names
    rate_scale = max(np.linalg.norm(b.G), np.linalg.norm(b.H))  # one row of s', per unit q and q'
    for X, scale in (("F", np.linalg.norm(b.F)), ("G", rate_scale), ("H", rate_scale), ("E", np.linalg.norm(b.E))):
        assert np.linalg.norm(getattr(a, X) - getattr(b, X)) <= rtol * scale, X


@pytest.mark.parametrize("name", ["cone_bogie", "manchester_car", "high_speed_car"])
def test_compiled_family_equals_the_complex_step_family(name):
    model = _model(name)
    ref = speed_family(model, steady="centred")
    fast, info = compiled_speed_family(model, info=True)
    V_mid = 0.5 * (model.speed.V_min + model.speed.V_max)
    _assert_same_family(fast, ref, V_mid)
    assert info.equilibrium_residual <= 1e-9 * np.max(model.assembly.vehicle.axle_loads)
    assert info.steady is None
    # and the state matrices, with the first-order states, at a speed that was not sampled
    A, B = fast.state_matrix(0.77 * V_mid), ref.state_matrix(0.77 * V_mid)
    assert np.linalg.norm(A - B) <= RTOL * np.linalg.norm(B)
    assert not info.positions_per_speed  # the probe (V11a) accepted the speed-independent K
    if name == "manchester_car":  # here, not in a test of its own: one worker builds the S1002 tables
        # the difference plan (V9-V11): 91 calls at the first speed and its f(x0), 6 at each other,
        # 8 for the probe, 1 for the equilibrium (225 before the per-column stencils, the
        # one-sided affine columns and the speed-independent K)
        assert info.evaluations == 113
        _assert_mass_matrix_bit_for_bit(model)  # four wheelsets and two frames sharing their blocks
        s = model.speed
        speeds = [find_critical_speeds(f, s.V_min, s.V_max, coordinate_pair=COORDINATE_PAIR).critical_speed.speed
                  for f in (fast, ref)]
        # matrices equal to ~1e-11 move the crossing by ~1e-9 m/s; Brent refines to 1e-6 m/s
        assert speeds[0] == pytest.approx(speeds[1], abs=2e-6)
        # the adaptive scan on the decoupled groups (eq. S5: lateral 34 states, vertical and
        # longitudinal 24) against its dense twin: the same crossing (measured 4e-13 m/s)
        assert [g.size for g in fast.decoupled_blocks(s.V_min, s.V_max)] == [24, 34]
        split, dense = (find_critical_speeds(fast, s.V_min, s.V_max, coordinate_pair=COORDINATE_PAIR, scan="adaptive",
                                             decouple=d) for d in (True, False))
        assert split.critical_speed.speed == pytest.approx(dense.critical_speed.speed, abs=1e-9)
        assert split.critical_speed.speed == pytest.approx(speeds[1], abs=2e-6)
        assert np.allclose(split.critical_speed.mode, dense.critical_speed.mode, rtol=0.0, atol=1e-8)


def test_uneven_bogie_about_its_steady_state():
    # a lateral preload: the centred pose is no equilibrium; "steady" linearizes about the Newton
    # steady state, as the reference path's default does
    model = _model("cone_bogie")
    e = model.elements[-1]
    wrong = dataclasses.replace(e, preload=e.preload + np.array([0.0, 500.0, 0.0]))
    model = dataclasses.replace(model, elements=model.elements[:-1] + (wrong,))
    with pytest.raises(ModelError, match=r"not an equilibrium .* in b1\.y; .*reference='steady'"):
        compiled_speed_family(model)
    fast, info = compiled_speed_family(model, reference="steady", info=True)
    assert info.steady is not None and not info.steady.centred
    ref = speed_family(model, steady=info.steady)
    _assert_same_family(fast, ref, 0.5 * (model.speed.V_min + model.speed.V_max))


def test_refusals_and_the_family_choice():
    textbook = vehicle_model(case_from_mapping({**copy.deepcopy(CONE_BOGIE),
                                                "case": {"name": "tb", "model": "bogie", "kinematics": "textbook"}},
                                               "tb"))
    assert "textbook" in compiled_refusal(textbook)
    with pytest.raises(ModelError, match="textbook"):
        compiled_speed_family(textbook)
    case = textbook_case = case_from_mapping({**copy.deepcopy(CONE_BOGIE),
                                              "case": {"name": "tb", "model": "bogie", "kinematics": "textbook"}}, "tb")
    # "auto" falls back to the complex step where the compiled vehicle refuses; "compiled" does not
    fam = vehicle_family(textbook_case, linearization="auto")
    assert fam.coordinates == textbook.coordinates
    with pytest.raises(ModelError, match="textbook"):
        vehicle_family(case, linearization="compiled")
    with pytest.raises(ValueError, match="linearization: got 'fast'"):
        vehicle_family(case, linearization="fast")
    with pytest.raises(ValueError, match="applies to model='native'"):
        vehicle_family(case, model="exudyn", linearization="compiled")
    with pytest.raises(ValueError, match="reference: got 'middle'"):
        compiled_speed_family(_model("cone_bogie"), reference="middle")


def test_cone_car_compiled_family_through_vehicle_family():
    # vehicle_family's default builds the compiled family for a compiled-path model: the cone car
    # (uneven along x, f12 and f22 non-zero) equal to its complex-step family
    case = case_from_mapping(copy.deepcopy(CONE_CAR), "cone_car")
    fast = vehicle_family(case)
    ref = vehicle_family(case, linearization="complex_step")
    _assert_same_family(fast, ref, 0.5 * (case.speed.V_min + case.speed.V_max))


def test_one_compiled_linearization_equals_linearize():
    from native_model.vehicle.compiled_linearization import compiled_linearize
    from native_model.vehicle.linearization import linearize

    model = _model("cone_bogie")
    fast, ref = compiled_linearize(model, 61.0), linearize(model, 61.0, steady="centred")
    for X in ("M", "C", "K"):
        assert np.linalg.norm(getattr(fast, X) - getattr(ref, X)) <= RTOL * np.linalg.norm(getattr(ref, X)), X


def test_vehicle_critical_speed_fast_and_twin_agree():
    # the cone car through the analysis: the compiled family with the adaptive scan against the
    # complex-step family with the grid, every crossing, direction and class
    from validation.vehicle_analysis import vehicle_critical_speed

    case = case_from_mapping(copy.deepcopy(CONE_CAR), "cone_car")
    fast = vehicle_critical_speed(case, scan="adaptive")
    twin = vehicle_critical_speed(case, linearization="complex_step")
    assert [c.speed for c in fast.result.crossings] == pytest.approx([c.speed for c in twin.result.crossings],
                                                                     abs=2e-6)
    assert [c.direction for c in fast.result.crossings] == [c.direction for c in twin.result.crossings]
    assert [m.label for m in fast.modes] == [m.label for m in twin.modes]
    assert fast.result.n_evaluations < twin.result.n_evaluations


def _direct_mass_matrix(model, q0):
    """blockdiag(S^T I S) body by body from the full body state, none shared (the formula before
    mass_matrix shared equal bodies and dropped the rates)."""
    from native_model.denoc import generalized_inertia
    from native_model.vehicle.equations_of_motion import body_state

    M = np.zeros((model.n_dof, model.n_dof))
    for part, s in zip(model.parts, model.slices().values()):
        st = body_state(part, q0[s], np.zeros(s.stop - s.start), 1.0)
        M[s, s] = st.S.T @ generalized_inertia(part.chain, st.data) @ st.S
    return M


def _assert_mass_matrix_bit_for_bit(model):
    from native_model.vehicle.part_jacobians import mass_matrix

    q = np.random.default_rng(3).normal(size=model.n_dof) * 1e-3
    for q0 in (np.zeros(model.n_dof), q):
        assert np.array_equal(mass_matrix(model, q0), _direct_mass_matrix(model, q0))


def test_mass_matrix_shared_bodies_bit_for_bit():
    # the cone bogie's two wheelsets share one block (the car's four and two frames: in the car test)
    _assert_mass_matrix_bit_for_bit(_model("cone_bogie"))


def test_probe_refuses_a_speed_dependent_stiffness_and_the_fallback_is_exact(monkeypatch):
    from native_model.vehicle import compiled_linearization as cl

    model = _model("cone_bogie")
    ref = speed_family(model, steady="centred")
    fast, info = compiled_speed_family(model, info=True)
    V = 0.5 * (model.speed.V_min + model.speed.V_max)
    # the probe (V11a) sees a stiffness that grows with V by 1e-7 of K0 at the check speed
    n = model.n_dof
    jac = cl._Jacobians(model, np.zeros(2 * n))
    jac.at(V)
    wrong = dataclasses.replace(fast, K_lin=fast.K_lin + 1e-7 * fast.K0 / V)
    assert jac.probe_misfit(fast, 1.3 * V) <= 1e-10
    assert jac.probe_misfit(wrong, 1.3 * V) > 1e-8
    # refused: every wheelset column at every speed, from_samples' whole check, the same family
    monkeypatch.setattr(cl._Jacobians, "probe_misfit", lambda self, family, V: 1.0)
    slow, slow_info = compiled_speed_family(model, info=True)
    assert slow_info.positions_per_speed and slow_info.evaluations > info.evaluations
    _assert_same_family(slow, ref, V)
