"""Position and velocity kinematics of a serial chain (fills :class:`ChainData`).

Positions follow the chain convention of :mod:`native_model.denoc.chain`.
Velocities are the twists ``t_i = [omega_i; cdot_i]`` of the mass centres,
obtained by the DeNOC twist propagation (Saha 1999, ASME J. Appl. Mech. 66,
eq. "t_i = B_{i,i-1} t_{i-1} + p_i thetadot_i"; Chaudhary & Saha 2009,
sec. 2.2):

    omega_i = omega_{i-1} + e_i thetadot_i                    (revolute)
    cdot_i  = cdot_{i-1} + omega_{i-1} x (c_i - c_{i-1})
              + (e_i x (c_i - o_i)) thetadot_i                (revolute)
              + e_i thetadot_i                                 (prismatic)

with ``t_0 = 0`` (fixed base).  Complex-step safe: only products, sums and
``np.cos``/``np.sin`` of the joint coordinates are used.
"""

from __future__ import annotations

import numpy as np

from ._spatial import cross, rodrigues


def world_inertias(chain, data):
    """The links' inertias about their mass centres in the world frame, I_k^w = R_k I_k R_k^T, into
    ``data.inertia_world`` from the poses ``data.R`` (kg m^2): the part of the forward kinematics
    that depends on the links' inertias, for a caller that keeps the poses and changes only those.

    Returns
    -------
    ChainData
        ``data``.
    """
    for k, link in enumerate(chain.links):
        data.inertia_world[k] = data.R[k] @ link.inertia @ data.R[k].T
    return data


def forward_kinematics(chain, data, theta, theta_dot=None):
    """Compute link poses and (optionally) twists.

    Parameters
    ----------
    chain : Chain
    data : ChainData
        Workspace of ``chain``; overwritten.
    theta : array_like, shape (n,)
        Joint coordinates [rad for revolute, m for prismatic]; may be complex.
    theta_dot : array_like, shape (n,), optional
        Joint rates [rad/s or m/s]; may be complex.  If omitted the twists are
        not updated and ``data.theta_dot`` is set to None.

    Returns
    -------
    ChainData
        ``data`` (for chaining calls).
    """
    n = chain.n
    theta = np.asarray(theta)
    if theta.shape != (n,):
        raise ValueError(f"theta must have shape ({n},), got {theta.shape}")
    if theta_dot is not None:
        theta_dot = np.asarray(theta_dot)
        if theta_dot.shape != (n,):
            raise ValueError(f"theta_dot must have shape ({n},), got {theta_dot.shape}")
        dtype = np.result_type(theta, theta_dot, float)
    else:
        dtype = np.result_type(theta, float)
    data.ensure_dtype(dtype)

    R_prev = np.eye(3, dtype=dtype)
    o_prev = np.zeros(3, dtype=dtype)
    for k, link in enumerate(chain.links):
        data.e[k] = R_prev @ link.axis
        if link.is_revolute:
            data.o[k] = o_prev + R_prev @ link.origin
            data.R[k] = R_prev @ rodrigues(link.axis, theta[k])
        else:
            data.o[k] = o_prev + R_prev @ (link.origin + theta[k] * link.axis)
            data.R[k] = R_prev
        data.c[k] = data.o[k] + data.R[k] @ link.com
        R_prev = data.R[k]
        o_prev = data.o[k]
    world_inertias(chain, data)
    data.theta = theta.astype(dtype, copy=True)

    if theta_dot is None:
        data.theta_dot = None
        return data

    omega_prev = np.zeros(3, dtype=dtype)
    cdot_prev = np.zeros(3, dtype=dtype)
    c_prev = np.zeros(3, dtype=dtype)  # c_0 = base origin; irrelevant as omega_0 = 0
    for k, link in enumerate(chain.links):
        cdot = cdot_prev + cross(omega_prev, data.c[k] - c_prev)
        if link.is_revolute:
            omega = omega_prev + data.e[k] * theta_dot[k]
            cdot = cdot + cross(data.e[k], data.c[k] - data.o[k]) * theta_dot[k]
        else:
            omega = omega_prev
            cdot = cdot + data.e[k] * theta_dot[k]
        data.t[k, :3] = omega
        data.t[k, 3:] = cdot
        omega_prev, cdot_prev, c_prev = omega, cdot, data.c[k]
    data.theta_dot = theta_dot.astype(dtype, copy=True)
    return data
