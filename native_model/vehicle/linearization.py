"""Linearization of the vehicle about its steady run, part by part (``docs/vehicle_model.md``,
sections "Linearization" and "Uneven vehicles: the steady state").

About q = q_ss, q_dot = 0 (the Newton steady state of :mod:`.steady_state`, the wheelsets spinning
at V / r_c; q_ss = 0 for a laterally symmetric vehicle, every body centred),

    M q_ddot + C(V) q_dot + K(V) q = 0,   M = blockdiag(S_b^T I_b S_b),
    C = d(V2)/d(q_dot),   K = d(V2)/dq,                                              (V7)

by complex step (exact to rounding, as :mod:`native_model.wheelset.linearization`). (V2) is a
sum of parts that each depend on few coordinates: the inertia and gravity of body b on q_b, the
contact of wheelset j on q_j, force element e on the coordinates of its two bodies. Each part is
differentiated over its own coordinates only and scattered into (V7): a car (29 coordinates)
costs 2 x (3 per wheelset + 6 or 5 per body + up to 12 per element) part evaluations per speed
instead of 2 x 29 evaluations of the whole vehicle. :func:`full_jacobians` is the
unstructured reference the tests hold it to.

A Maxwell yaw damper (:mod:`.maxwell`) adds its internal state s (the dashpot elongation) and

    M q_ddot + C q_dot + K q + F s = 0,    s_dot = G q + H q_dot + E s,              (Y4)

F = d(V2)/ds, G = d(s_dot)/dq, H = d(s_dot)/d(q_dot), E = d(s_dot)/ds, each damper's over its
two bodies' coordinates and its own state (:func:`damper_jacobians`; its K and C add to (V7)),
carried as the linear system's :class:`railcore.linear_system.FirstOrderStates`.

The centred pose is the equilibrium of a laterally symmetric vehicle (the preloads balance the
weights, the centred contact has no creepage): Newton recognizes it before its first step and every
part is then differentiated at 0, as before (bit for bit). An uneven vehicle's q_ss is not 0: each
part is differentiated at its bodies' pose in q_ss, M taken there, the dampers at rest there (U5).
With linear creep q_ss does not depend on V (U4), so the speed family about it keeps the form
C0 + C_inv/V + C_lin V. :func:`check_reference_equilibrium` is the check of ``steady="centred"``.
"""

from __future__ import annotations

import numpy as np

from native_model.vehicle.equations_of_motion import residual
from native_model.vehicle.model import VehicleModel, vehicle_model
from native_model.vehicle.part_jacobians import (  # the parts' Jacobians, re-exported: linearization's vocabulary
    body_jacobians,
    damper_jacobians,
    element_jacobians,
    floating_jacobians,
    full_jacobians,
    mass_matrix,
    part_jacobians,
)
from native_model.vehicle.steady_state import EQUILIBRIUM_RTOL, equilibrium_tolerance, speed_independent, steady_state
from railcore.errors import ModelError
from railcore.linear_system import LaurentSpeedFamily, LinearSystem



def _require_linear(model: VehicleModel) -> None:
    if model.forces.needs_normal_loads:
        raise ModelError(f"{model.name}: the linearization is about the centred pose with linear creep and the "
                         f"vehicle's creep coefficients; this model has {model.forces!r} (build it with forces=None)")


def check_reference_equilibrium(model: VehicleModel, V: float) -> float:
    """The largest |residual| of (V2) at the centred reference pose, N or N m.

    Raises
    ------
    railcore.errors.ModelError
        If it exceeds :data:`EQUILIBRIUM_RTOL` times the largest axle load, naming the
        coordinate: the vehicle's steady state is then not centred.
    """
    n = model.n_dof
    r = residual(model, np.zeros(n), np.zeros(n), np.zeros(n), V)
    k = int(np.argmax(np.abs(r)))
    if abs(r[k]) > equilibrium_tolerance(model):
        raise ModelError(f"{model.name}: the centred reference pose is not an equilibrium at V = {V:g} m/s: the "
                         f"largest residual is {r[k]:.6g} (N or N m) in {model.coordinates[k]}. Linearize about "
                         "this uneven vehicle's steady state instead (linearize(model, V): a Newton search, "
                         "native_model.vehicle.steady_state)")
    return float(abs(r[k]))


def linearize(model: VehicleModel, V: float, check: bool = True, elements=None, dampers=None,
              floating=None, steady=None) -> LinearSystem:
    """M, C(V), K(V) of (V7) at speed V (m/s) about the vehicle's steady run, with the yaw dampers'
    first-order states (Y4) if the vehicle has any.

    ``steady``: the :class:`native_model.vehicle.steady_state.SteadyState` to linearize about;
    default: found by Newton from the centred pose (:func:`~native_model.vehicle.steady_state.steady_state`;
    a symmetric vehicle's is the centred pose, recognized before the first step, and the matrices
    are those about 0 bit for bit). ``steady="centred"``: about the centred pose, which must then
    be an equilibrium (``check``: :func:`check_reference_equilibrium`). ``elements``, ``dampers``,
    ``floating``: precomputed :func:`element_jacobians`, :func:`damper_jacobians`,
    :func:`floating_jacobians` at the same pose.
    """
    _require_linear(model)
    if isinstance(steady, str):
        if steady != "centred":
            raise ValueError(f"steady: got {steady!r}; expected a SteadyState, None or 'centred'")
        if check:
            check_reference_equilibrium(model, V)
        q0 = None
    else:
        if steady is None:
            steady = steady_state(model, V)
        q0 = steady.q if np.any(steady.q) else None
    C, K = part_jacobians(model, V, elements, floating, q0)
    C_d, K_d, first_order = damper_jacobians(model, q0) if dampers is None else dampers
    return LinearSystem(M=mass_matrix(model, q0), C=C + C_d, K=K + K_d, coordinates=model.coordinates,
                        speed=float(V), first_order=first_order)


def speed_family(case_or_model, speeds=None, steady=None) -> LaurentSpeedFamily:
    """The linearized vehicle as a function of speed, C0 + C_inv/V + C_lin V form, about its steady
    run, with the yaw dampers' speed-independent first-order states (Y4).

    Parameters
    ----------
    case_or_model : VehicleModel, or anything :func:`vehicle_model` takes
    speeds : three speeds (m/s), optional
        Where to sample; default 0.5, 1 and 2 times the middle of the case's speed range (as
        :func:`native_model.wheelset.linearization.speed_family`).
    steady : SteadyState or "centred", optional
        The pose of the family; default: the Newton steady state at the middle sample speed
        (:func:`native_model.vehicle.steady_state.steady_state`), checked to be the steady state at
        the other two as well (eq. U4: with linear creep it does not depend on V, so the family
        about it keeps its Laurent form, which ``from_samples`` checks at a fourth speed).
    """
    model = case_or_model if isinstance(case_or_model, VehicleModel) else vehicle_model(case_or_model)
    _require_linear(model)
    if speeds is None:
        if model.speed is None:
            raise ValueError(f"{model.name}: a bare vehicle has no speed range; pass speeds")
        V_ref = 0.5 * (model.speed.V_min + model.speed.V_max)
        speeds = (0.5 * V_ref, V_ref, 2.0 * V_ref)
    if isinstance(steady, str):
        if steady != "centred":
            raise ValueError(f"steady: got {steady!r}; expected a SteadyState, None or 'centred'")
        check_reference_equilibrium(model, speeds[1])
        q0 = None
    else:
        steady = steady_state(model, speeds[1]) if steady is None else steady
        speed_independent(model, steady, (speeds[0], speeds[2]))
        q0 = steady.q if np.any(steady.q) else None
    elements, dampers, floating = element_jacobians(model, q0), damper_jacobians(model, q0), floating_jacobians(model, q0)
    M = mass_matrix(model, q0)

    def at(V):
        C, K = part_jacobians(model, V, elements, floating, q0)
        return LinearSystem(M=M, C=C + dampers[0], K=K + dampers[1], coordinates=model.coordinates, speed=float(V),
                            first_order=dampers[2])

    return LaurentSpeedFamily.from_samples(at, speeds=tuple(speeds))


__all__ = ["EQUILIBRIUM_RTOL", "body_jacobians", "check_reference_equilibrium", "damper_jacobians", "element_jacobians",
           "floating_jacobians", "full_jacobians", "linearize", "mass_matrix", "part_jacobians", "speed_family"]
