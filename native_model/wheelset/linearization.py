"""Linearization of the native wheelset about the centred run.

The centred run q = 0, q_dot = 0 (spin Omega = V / r_0) is an equilibrium of
(E1) for both kinematics. About it

    M q_ddot + C(V) q_dot + K(V) q = 0,
    M = S^T I S,  C = d(E1)/d(q_dot),  K = d(E1)/dq,

and the derivatives are taken by complex step, f'(x) = Im f(x + i h) / h with
h = 1e-30: every function on the way (contact geometry, linkage solve, DeNOC
matrices, creep law) is analytic and written without abs/conj, so the result is
the exact derivative to rounding (there is no difference quotient, hence no
truncation or cancellation error). ``docs/linearization.md`` derives the same
matrices symbolically, and the tests compare the two to 1e-9.

C and K depend on V only through the creepages (1/V), the spin (V) and the
rail velocity; :func:`speed_family` recovers that Laurent form
C(V) = C0 + C_inv/V + C_lin V (and likewise K) exactly from three
linearizations, so that a speed sweep costs one small matrix assembly and one
eigenvalue call per speed.
"""

from __future__ import annotations

import numpy as np

from native_model.denoc import generalized_inertia
from native_model.wheelset.equations_of_motion import (
    WheelsetModel,
    mechanism_state,
    residual,
    wheelset_model,
)
from railcore.contact_model import ContactForceModel
from railcore.linear_system import LaurentSpeedFamily, LinearSystem
from railcore.parameters import SuspendedWheelsetCase

_H = 1e-30


def _complex_jacobian(f, x0, scale):
    n = x0.size
    cols = []
    for k in range(n):
        x = x0.astype(complex)
        x[k] += 1j * _H * scale[k]
        cols.append(np.imag(f(x)) / (_H * scale[k]))
    return np.column_stack(cols)


def linearize(model: WheelsetModel, V: float) -> LinearSystem:
    """M, C(V), K(V) of the wheelset about the centred run at speed V (m/s)."""
    if model.forces.needs_normal_loads:
        from railcore.errors import ModelError

        raise ModelError("the linearization is about the centred run with linear creep and the case's creep "
                         f"coefficients; this model has {model.forces!r} (build it with forces=None)")
    zero = np.zeros(3)
    st = mechanism_state(model, zero, zero, V)
    I = generalized_inertia(model.chain, st.data)
    M = st.S.T @ I @ st.S
    scale = np.array([1.0, 1.0, 1.0])
    K = _complex_jacobian(lambda q: residual(model, q, zero, zero, V), zero, scale)
    C = _complex_jacobian(lambda qd: residual(model, zero, qd, zero, V), zero, scale)
    return LinearSystem(M=M, C=C, K=K, coordinates=model.coordinates, speed=float(V))


def speed_family(case_or_model: SuspendedWheelsetCase | WheelsetModel) -> LaurentSpeedFamily:
    """The linearized wheelset as a function of speed, C0 + C_inv/V + C_lin V form."""
    # A case's [contact_forces] (saturation, flange) are for the time simulations: the linear
    # critical speed is defined with the linear law about the centred run (docs/vehicle_model.md, "Steady state and
    # linearization": a saturated tangent at the centred spin-creep prestress is below 1).
    model = (case_or_model if isinstance(case_or_model, WheelsetModel)
             else wheelset_model(case_or_model, ContactForceModel()))
    s = model.case.speed
    V_ref = 0.5 * (s.V_min + s.V_max)
    speeds = (0.5 * V_ref, V_ref, 2.0 * V_ref)
    return LaurentSpeedFamily.from_samples(lambda V: linearize(model, V), speeds=speeds)
