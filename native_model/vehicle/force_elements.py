"""The force elements and gravity as link wrenches on the chains of the forest
(``docs/vehicle_model.md``, eqs. V4-V5).

A :class:`railcore.vehicle_assembly.SpringDamper` acts at one body-fixed point of each of its
two bodies. With the carrying link's CG c, orientation R and twist [omega; c_dot], the point's
arm r = R a (a the body-fixed arm), its displacement from the reference position and its
velocity are

    u = (c - c_ref) + r - a,     u_dot = c_dot + omega x r,                          (V4)

the force on the lower body is law (A1), f_l = f_0 - k o (u_l - u_u) - c o (u_dot_l - u_dot_u),
and the wrenches about the two CGs are

    w_l = [r_l x f_l; f_l],     w_u = [r_u x (-f_l); -f_l].                          (V5)

On a wheelset the carrying link is the non-spinning frame, so the axlebox arm turns with yaw and
roll and not with the spin. Gravity is [0; -m g e_z] at every body's CG (V6).
"""

from __future__ import annotations

import numpy as np

from railcore.geometry.cone_knife_edge import cross3
from railcore.vehicle_assembly import SpringDamper, spring_damper_force


def attachment_motion(part, data, arm_body):
    """Arm r (m), displacement u (m) and velocity u_dot (m/s) of a body point (V4), vehicle axes.

    Parameters
    ----------
    part : native_model.vehicle.model.BodyPart
    data : ChainData
        The part's chain after forward kinematics with rates.
    arm_body : array_like (3,)
        The point from the CG in body axes, m.
    """
    k = part.link
    arm = data.R[k] @ arm_body
    u = data.c[k] - part.c_ref + arm - arm_body
    return arm, u, data.t[k, 3:] + cross3(data.t[k, :3], arm)


def element_wrenches(element: SpringDamper, lower, upper):
    """Wrenches (V5) of ``element`` on its lower and upper carrying links, 6-vectors [moment about
    the CG (N m); force (N)].

    Parameters
    ----------
    lower, upper : (BodyPart, ChainData) or None
        The two bodies; ``upper`` None for the moving frame (a fixed point, no wrench returned).

    Returns
    -------
    w_lower : ndarray (6,)
    w_upper : ndarray (6,) or None
    """
    arm_l, u_l, v_l = attachment_motion(*lower, element.arm_lower)
    if upper is None:
        u_u = v_u = np.zeros(3)
    else:
        arm_u, u_u, v_u = attachment_motion(*upper, element.arm_upper)
    f = spring_damper_force(element, u_l, u_u, v_l, v_u)
    w_l = np.concatenate([cross3(arm_l, f), f])
    if upper is None:
        return w_l, None
    return w_l, np.concatenate([cross3(arm_u, -f), -f])


def gravity_wrench(part, g: float, dtype=float) -> np.ndarray:
    """Link wrenches (n_links x 6) of the body's weight m g at its CG (V6), N."""
    w = np.zeros((part.chain.n, 6), dtype=dtype)
    w[part.link, 5] = -part.body.mass * g
    return w


__all__ = ["attachment_motion", "element_wrenches", "gravity_wrench"]
