"""Chain description: input validation and workspace handling."""

from __future__ import annotations

import numpy as np
import pytest

from native_model.denoc import Chain, ChainData, Link, forward_kinematics, generalized_inertia


def link(**kw):
    args = dict(name="a", joint="revolute", axis=[0, 0, 1], origin=[0, 0, 0], mass=1.0,
                com=[0.1, 0, 0], inertia=np.eye(3))
    args.update(kw)
    return Link(**args)


@pytest.mark.parametrize("kw, message", [
    (dict(joint="spherical"), "unknown joint type"),
    (dict(axis=[0, 0, 2]), "unit vector"),
    (dict(axis=[0, 1]), "shape"),
    (dict(mass=-1.0), "mass"),
    (dict(inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "not symmetric"),
    (dict(inertia=np.diag([1.0, -0.1, 1.0])), "positive semi-definite"),
    (dict(com=[np.nan, 0, 0]), "non-finite"),
])
def test_invalid_links_are_rejected(kw, message):
    with pytest.raises(ValueError, match=message):
        link(**kw)


def test_virtual_link_is_allowed_and_arrays_are_read_only():
    v = link(mass=0.0, inertia=np.zeros((3, 3)), com=[0, 0, 0])
    assert v.mass == 0.0
    with pytest.raises(ValueError):
        v.axis[0] = 1.0  # read-only
    with pytest.raises(AttributeError):
        v.mass = 2.0  # frozen


def test_chain_validation():
    with pytest.raises(ValueError, match="at least one"):
        Chain(())
    with pytest.raises(ValueError, match="unique"):
        Chain((link(name="a"), link(name="a")))
    with pytest.raises(ValueError, match="expected Link"):
        Chain(("not a link",))
    chain = Chain([link(name="a"), link(name="b", joint="prismatic", axis=[1, 0, 0])])
    assert chain.n == 2 and isinstance(chain.links, tuple)
    assert chain.link_index("b") == 1
    assert list(chain.revolute) == [True, False]


def test_workspace_follows_input_dtype_and_checks_state():
    chain = Chain((link(name="a"), link(name="b", origin=[1, 0, 0])))
    data = chain.create_data()
    assert isinstance(data, ChainData)
    with pytest.raises(ValueError, match="forward_kinematics"):
        generalized_inertia(chain, data)
    with pytest.raises(ValueError, match="shape"):
        forward_kinematics(chain, data, np.zeros(3))
    forward_kinematics(chain, data, np.array([0.1, 0.2j]))
    assert data.R.dtype == np.complex128
    forward_kinematics(chain, data, np.array([0.1, 0.2]))
    assert data.R.dtype == np.float64


def test_kinematics_convention():
    """Frame i = parent translated by origin, rotated about the parent-frame axis."""
    chain = Chain((
        link(name="a", axis=[0, 0, 1], origin=[0, 0, 1], com=[1, 0, 0]),
        link(name="b", joint="prismatic", axis=[1, 0, 0], origin=[2, 0, 0], com=[0, 0, 0]),
    ))
    data = chain.create_data()
    forward_kinematics(chain, data, np.array([np.pi / 2, 0.5]), np.array([1.0, 0.0]))
    assert np.allclose(data.c[0], [0, 1, 1])          # com (1,0,0) rotated by 90 deg about z
    assert np.allclose(data.e[1], [0, 1, 0])          # prismatic axis is in link-1 frame
    assert np.allclose(data.o[1], [0, 2.5, 1])        # origin + theta*axis, rotated
    assert np.allclose(data.t[0], [0, 0, 1, -1, 0, 0])  # omega = z, v = z x (0,1,0)
    assert np.allclose(data.t[1], [0, 0, 1, -2.5, 0, 0])


def _link_cases():
    """(mass, axis, inertia, com) of good and bad links for the two check routes."""
    rng = np.random.default_rng(7)
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    full = R @ np.diag([2.0, 3.0, 5.0]) @ R.T
    full = 0.5 * (full + full.T)
    tilted = np.array([0.0, 0.6, 0.8])
    inertias = [np.eye(3), np.zeros((3, 3)), np.diag([1200.0, 80.0, 1200.0]), np.diag([1.0, -1e-12, 2.0]),
                np.diag([1.0, -0.1, 2.0]), np.diag([2e3, -1e-5, 1.0]), np.diag([-0.0, 0.0, 1.0]),
                np.array([[1.0, -0.0, 0.0], [0.0, 1.0, -0.0], [0.0, 0.0, 1.0]]), full,
                full + np.diag([0.0, 0.0, -5.0]), full + 1e-12 * np.triu(np.ones((3, 3)), 1),
                np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
                np.array([[1.0, 0.0, 2.0], [0.0, 1.0, 0.0], [2.0, 0.0, 1.0]]),  # symmetric, indefinite
                np.diag([1.0, np.nan, 1.0]), np.diag([np.inf, 1.0, 1.0])]
    axes = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -0.0, 1.0], tilted, tilted * (1 + 1e-12), [0.0, 0.0, 2.0],
            [0.0, 1.0, 1.0], [0.0, 0.0, np.nan], [1.0, 1.0, 0.0]]
    masses = [1.0, 0.0, -1.0, float("nan"), "heavy"]
    coms = [[0.1, 0.0, 0.0], [np.inf, 0.0, 0.0]]
    for J in inertias:
        for axis in axes:
            yield 1.0, axis, J, coms[0]
    for m in masses:
        for com in coms:
            yield m, axes[0], inertias[2], com


def _verdict(check, mass, axis, inertia, com):
    arrays = {"axis": np.array(axis, dtype=float), "origin": np.zeros(3), "com": np.array(com, dtype=float),
              "inertia": np.array(inertia, dtype=float)}
    try:
        m, out = check("link 'x'", mass, arrays)
    except ValueError as exc:
        return str(exc)
    return m, {k: (v.dtype, v.shape, v.tobytes()) for k, v in out.items()}


def test_link_checks_read_off_the_entries_as_the_general_checks():
    """The checks on Python floats (unit basis axes, diagonal inertias) give every verdict, error
    message and stored value of the general NumPy checks, bit for bit, on good and bad links."""
    from native_model.denoc import chain as ch

    n_errors = 0
    for case in _link_cases():
        fast, general = _verdict(ch._checked_values, *case), _verdict(ch._checked_values_general, *case)
        assert fast == general, case
        n_errors += isinstance(fast, str)
    assert 20 < n_errors < 120  # both kinds of case are exercised


@pytest.mark.parametrize("mass, axis, inertia, com", list(_link_cases()))
def test_link_built_twice_as_checked_once(mass, axis, inertia, com):
    """A link's second build (its values looked up among those checked) stores what the first did,
    and a bad link is refused with the same message both times."""
    out = []
    for _ in range(2):
        try:
            v = link(mass=mass, axis=np.array(axis, dtype=float), inertia=np.array(inertia, dtype=float), com=com)
        except ValueError as exc:
            out.append(str(exc))
            continue
        stored = [getattr(v, k) for k in ("axis", "origin", "com", "inertia")]
        out.append((v.mass, [(a.tobytes(), a.flags.writeable) for a in stored]))
    assert out[0] == out[1]
    if not isinstance(out[0], str):
        assert not any(w for _, w in out[0][1])
