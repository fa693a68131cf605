"""Creep coefficients that follow the contact (railcore.creep.contact_coefficients) in both models.

References: Hertz + Kalker computed directly at each load (the load scaling H1 must reproduce it
to rounding: at fixed curvatures a/b does not change); the closed-form Hertz circle and Kalker's
tabulated a/b = 1 coefficients (an entry with equal curvature sums); the reference DeNOC path (the compiled kernel must equal
it, as for frozen coefficients); and the other model (both interpolate the same table).
"""

import csv
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from exudyn_models.profile_contact import TableContact, table_for_case
from exudyn_models.wheelset import build_wheelset
from native_model.wheelset.compiled_dynamics import compile_wheelset
from native_model.wheelset.equations_of_motion import dynamics, wheelset_model
from railcore.case_file import load_case
from railcore.contact import ElasticMaterials
from railcore.contact_loads import static_normal_load
from railcore.contact_model import ContactForceModel
from railcore.creep.coefficients import creep_coefficients_for_contact
from railcore.creep.contact_coefficients import contact_creep_table, scaled_to_load
from railcore.errors import ModelError

HERTZ = ContactForceModel("shen_hedrick_elkins", 0.3, None, creep_coefficients="hertz")


@pytest.fixture(scope="module")
def case():
    return load_case("s1002_uic60_wheelset")


def test_load_scaling_is_hertz_exactly():
    m = ElasticMaterials(E_w=210e9, nu_w=0.25, E_r=210e9, nu_r=0.25)
    A, B = 1.08, 3.7
    ref = creep_coefficients_for_contact(60e3, A, B, m)
    for N in (5e3, 40e3, 90e3, 200e3):
        direct = creep_coefficients_for_contact(N, A, B, m)
        scaled = scaled_to_load((ref.f11, ref.f12, ref.f22, ref.f33), N, 60e3)
        for a, b in zip(scaled, (direct.f11, direct.f12, direct.f22, direct.f33)):
            assert a == pytest.approx(b, rel=1e-12)
    assert all(v == 0.0 for v in scaled_to_load((1.0, 1.0, 1.0, 1.0), -5.0, 60e3))  # a lifted wheel


def _kalker_csv_row(g: float, nu: str) -> dict[str, float]:
    """C11, C22, C23 of railcore/data/kalker_C11_C22_C23.csv (Kalker's Table E.3 as CONTACT
    transcribes it), read here with the csv module, not through railcore.creep.kalker."""
    path = Path(__file__).resolve().parents[1] / "railcore" / "data" / "kalker_C11_C22_C23.csv"
    rows = csv.DictReader(line for line in path.read_text().splitlines() if not line.startswith("#"))
    row = next(r for r in rows if r["case"] == "a_le_b" and float(r["g"]) == g)
    return {c: float(row[f"{c}_nu{nu}"]) for c in ("C11", "C22", "C23")}


def test_circular_contact_entry_is_hertz_closed_form_and_kalkers_table():
    """A table entry with equal curvature sums A = B: the Hertz contact is a circle (m = n = 1) of
    radius a = (3 N R (1 - nu^2) / (2 E))^(1/3) with 1/R = A + B (a sphere of radius R on a flat,
    equal steels), and Kalker's coefficients are his tabulated a/b = 1 entries at nu = 0.25: C11 4.12,
    C22 3.67, C23 1.47 from the CSV and C33 1.19 (docs/references.md, Kalker). f33 = G a^2 C11,
    f11 = G a^2 C22, f12 = G a^3 C23, f22 = G a^4 C33 with G = E / (2 (1 + nu)). Tolerance 1e-12: the
    closed forms are exact and the table is read at one of its nodes (no interpolation in a/b or nu),
    so only rounding is left (seen 2e-16)."""
    E, nu, N, R = 210e9, 0.25, 60e3, 0.3
    kappa = 1.0 / R  # A = kappa_roll / 2 = B = (kappa_wheel + kappa_rail) / 2 = 1 / (2 R)
    table = SimpleNamespace(y=np.array([0.0]),
                            **{f"{k}_{s}": np.array([v]) for s in "lr"
                               for k, v in (("kappa_roll", kappa), ("kappa_wheel", 0.25 * kappa),
                                            ("kappa_rail", 0.75 * kappa))})
    material = SimpleNamespace(E_w=E, nu_w=nu, E_r=E, nu_r=nu)
    res = contact_creep_table(table, material, N)
    a = (3.0 * N * R * (1.0 - nu ** 2) / (2.0 * E)) ** (1.0 / 3.0)
    G = E / (2.0 * (1.0 + nu))
    C = _kalker_csv_row(1.0, "0.25")
    assert (C["C11"], C["C22"], C["C23"]) == (4.12, 3.67, 1.47)
    expected = (G * a ** 2 * C["C22"], G * a ** 3 * C["C23"], G * a ** 4 * 1.19, G * a ** 2 * C["C11"])
    for side in (0, 1):
        assert res.f[0, side] == pytest.approx(expected, rel=1e-12)
    assert res.clamped == ()


def test_flange_flank_is_beyond_kalkers_C33_table(case):
    """The flange flank (beyond the 6.25 mm jump, a/b ~ 20) lies beyond Kalker's C33 table
    (min(a/b, b/a) >= 0.1): clamped at the edge and listed, or refused by default."""
    table = table_for_case(case)
    res = contact_creep_table(table, case.creep.material, static_normal_load(case.wheelset), c33_beyond_table="clamp")
    assert res.clamped and all(abs(y) > 6.25e-3 for y, _ in res.clamped)
    with pytest.raises(ValueError, match="C33"):
        contact_creep_table(table, case.creep.material, static_normal_load(case.wheelset))


def test_coefficients_vary_along_the_table(case):
    model = wheelset_model(case, HERTZ)
    f0 = model.creep_table.reference(0.0, 1)
    f5 = model.creep_table.reference(5.0e-3, 1)  # flange root, past the 4.85 mm jump
    assert not np.allclose(f0, f5, rtol=0.1)


@pytest.mark.parametrize("law", ["linear", "shen_hedrick_elkins"])
def test_compiled_kernel_equals_reference_with_hertz_coefficients(case, law):
    model = wheelset_model(case, ContactForceModel(law, 0.3, None, creep_coefficients="hertz"))
    cw = compile_wheelset(model)
    rng = np.random.default_rng(11)
    for y in (0.0, 1e-3, -4.9e-3, 6.3e-3, -8e-3):
        q = np.array([rng.normal(0, 2e-3), y, rng.normal(0, 4e-3)])
        qd = rng.normal(0.0, [0.05, 0.1, 0.2])
        a_ref, n_ref, _ = dynamics(model, q, qd, 40.0)
        a, n, _ = cw.dynamics(q, qd, 40.0)
        assert np.all(np.abs(a - a_ref) <= 1e-10 * np.maximum(np.abs(a_ref), 1e-6))
        assert np.allclose(n, n_ref, rtol=1e-10, atol=1e-6)


def test_both_models_use_the_same_coefficients(case):
    native = wheelset_model(case, HERTZ).creep_table
    exudyn = build_wheelset(case, 30.0, forces=HERTZ).table
    for y in np.linspace(-9.5e-3, 9.5e-3, 39):
        for s in (1, -1):
            a = native.at(y, s, 55e3)
            b = exudyn.creep.at(y, s, 55e3)
            for k in ("f11", "f12", "f22", "f33"):
                assert getattr(a, k) == pytest.approx(getattr(b, k), rel=1e-12)


def test_frozen_is_the_default_and_cones_refuse_hertz():
    assert ContactForceModel().creep_coefficients == "frozen"
    with pytest.raises(ValueError, match="creep_coefficients"):
        ContactForceModel(creep_coefficients="kalker")
    cone = load_case("suspended_wheelset_exact")
    with pytest.raises(ModelError, match="real profiles"):
        wheelset_model(cone, HERTZ)
    with pytest.raises(ModelError, match="real profiles"):
        build_wheelset(cone, 30.0, forces=HERTZ)


def test_linearization_refuses_load_dependent_creep(case):
    from native_model.wheelset.linearization import linearize

    with pytest.raises(ModelError, match="linear creep"):
        linearize(wheelset_model(case, HERTZ), 40.0)


def test_table_contact_without_creep_table_is_refused(case):
    with pytest.raises(ModelError, match="creep table"):
        build_wheelset(case, 30.0, forces=HERTZ, table=TableContact(table_for_case(case)))
