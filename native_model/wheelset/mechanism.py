"""The suspended wheelset as a linkage mechanism: its serial chain and kinematics.

The chain (``docs/linkage.md``, section 2) runs from the track frame, which moves
with the vehicle at the constant speed V (an inertial frame), to the wheelset:

=====  ===========  =========  ======================================  ==============
link   joint        variable   role                                    mass, inertia
=====  ===========  =========  ======================================  ==============
1      prismatic x  x          longitudinal carriage (virtual)         0
2      prismatic y  y          lateral carriage (virtual)              0
3      prismatic z  z          vertical carriage (virtual)             0
4      revolute z   psi        yaw link (virtual)                      0
5      revolute x   phi        wheelset frame (axleboxes, not spinning) m_w, diag(I_x, 0, I_z)
6      revolute y   theta      wheels and axle spinning about the axle 0, diag(0, I_y, 0)
=====  ===========  =========  ======================================  ==============

All joints sit at the wheelset centre G. Splitting the wheelset into a
non-spinning frame and a spinning rotor (a gyrostat) is exact for an
axisymmetric wheelset (I_x = I_z) and keeps the equations independent of the
spin angle for any I_x, I_z.

The mechanism has three degrees of freedom, q = (x, y, psi); the spin runs at
the prescribed rate Omega = V / r_0. The contact with the two rails removes z
and phi: the *kinematics* (textbook or exact, below) says how. In the exact
kinematics the velocity constraints are the DeNOC body Jacobian projected on the
two contact normals, so the mechanism's instantaneous roll centre is the
intersection of the contact normals (``roll_centre.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from native_model.denoc import Chain, Link
from railcore.geometry.cone_knife_edge import cone_rail_contact, cross3
from railcore.parameters import Wheelset

JOINTS = ("x", "y", "z", "psi", "phi", "theta")
X, Y, Z, PSI, PHI, THETA = range(6)
#: Independent coordinates of the mechanism, in this order.
COORDINATES = ("x", "y", "psi")
INDEPENDENT = (X, Y, PSI)
DEPENDENT = (Z, PHI)
#: Link indices (0-based) of the wheelset frame and of the spinning rotor.
FRAME_LINK, ROTOR_LINK = 4, 5

_EX, _EY, _EZ = np.eye(3)


def wheelset_chain(wheelset: Wheelset) -> Chain:
    """The serial chain of the wheelset mechanism (table in the module docstring)."""
    frame_inertia = np.diag([wheelset.I_x_w, 0.0, wheelset.I_z_w])
    rotor_inertia = np.diag([0.0, wheelset.I_y_w, 0.0])
    return Chain((
        Link("carriage_x", "prismatic", _EX),
        Link("carriage_y", "prismatic", _EY),
        Link("carriage_z", "prismatic", _EZ),
        Link("yaw", "revolute", _EZ),
        Link("wheelset_frame", "revolute", _EX, mass=wheelset.m_w, inertia=frame_inertia),
        Link("rotor", "revolute", _EY, inertia=rotor_inertia),
    ))


def rot_z(angle):
    """Rotation about z (complex-step safe)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0 * c], [s, c, 0.0 * c], [0.0 * c, 0.0 * c, 1.0 + 0.0 * c]])


def rot_x(angle):
    """Rotation about x (complex-step safe)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0 + 0.0 * c, 0.0 * c, 0.0 * c], [0.0 * c, c, -s], [0.0 * c, s, c]])


@dataclass(frozen=True)
class ContactKinematics:
    """Where and how one wheel touches its rail, in the track frame.

    Attributes
    ----------
    point : ndarray (3,)
        Contact point, m.
    t_x, t_y, normal : ndarray (3,)
        Contact frame: rolling direction, lateral tangent, normal (rail -> wheel).
        The creep forces act along t_x and t_y, the spin moment about ``normal``.
    spin_normal : ndarray (3,)
        Direction whose component of the wheel's angular velocity is the spin
        creepage times V. Equals ``normal`` in exact kinematics.
    """

    point: np.ndarray
    t_x: np.ndarray
    t_y: np.ndarray
    normal: np.ndarray
    spin_normal: np.ndarray


class TextbookKinematics:
    """The thesis's first set of assumptions: constant roll centre, constant links.

    The wheelset hangs from a roll centre fixed at l_2z = a / gamma above its
    centre on a pendulum of constant length whose lower end carries the wheelset
    without rolling it (a parallelogram linkage: the O(gamma) roll angle and its
    inertia are neglected). The contact parameters are constant: contacts at the
    nominal lateral positions +-a, rolling radii r_0 +- gamma y, normal loads W/2,
    creep forces in the (yawed) horizontal plane, spin creepage psi'/V -+ gamma/r_0.

    With I_y = 0 and f12 = f22 = 0 this reproduces the textbook equations
    (``docs/linkage.md``, eq. T1-T2) exactly; the gravitational stiffness
    W gamma / a comes from the pendulum.
    """

    name = "textbook"

    def __init__(self, wheelset: Wheelset):
        self.r_0 = wheelset.r_0
        self.a = wheelset.a
        self.gamma = wheelset.gamma
        self.pendulum = wheelset.a / wheelset.gamma  # l_2z, m

    def dependent(self, q):
        """Dependent joint values (z, phi) for independent q = (x, y, psi)."""
        y = q[1]
        l = self.pendulum
        return self.r_0 + l - np.sqrt(l * l - y * y), 0.0 * y

    def coupling(self, q, theta, N_frame):
        """Joint rates per independent rate, d(theta)/dq (6 x 3)."""
        y = q[1]
        l = self.pendulum
        S = np.zeros((6, 3), dtype=np.result_type(q, float))
        S[X, 0] = S[Y, 1] = S[PSI, 2] = 1.0
        S[Z, 1] = y / np.sqrt(l * l - y * y)
        return S

    def contacts(self, q, theta):
        """Contact kinematics of (left, right) wheel."""
        G = np.asarray(theta[:3])
        R = rot_z(theta[PSI])
        out = []
        for side in (1.0, -1.0):
            radius = self.r_0 + side * self.gamma * q[1]
            point = G + R @ np.array([0.0, side * self.a, -radius])
            t_x, t_y, n = R[:, 0], R[:, 1], R[:, 2]
            spin_normal = n - side * self.gamma * t_y
            out.append(ContactKinematics(point, t_x, t_y, n, spin_normal))
        return tuple(out)


class ExactConeKinematics:
    """Exact geometry of conical treads on knife-edge rails, in 3-D.

    For given (x, y, psi), z and phi are the values at which both treads touch
    their rails (``railcore.geometry.cone_knife_edge``); the velocity constraints
    n . v_contact = 0 give the coupling, and the contact frames follow the
    exact normals.
    """

    name = "exact"

    def __init__(self, wheelset: Wheelset, tol: float = 1e-14, max_iter: int = 30):
        self.r_0 = wheelset.r_0
        self.a = wheelset.a
        self.gamma = wheelset.gamma
        self.tol = tol
        self.max_iter = max_iter

    def _pair(self, G, R):
        return tuple(cone_rail_contact(G, R, side, self.r_0, self.a, self.gamma) for side in (1, -1))

    def dependent(self, q):
        """(z, phi) at which both wheels touch, by Newton's method.

        Complex q is supported (complex-step differentiation): the iteration then
        also converges on the imaginary part, which is why two extra steps are
        taken after the real residual is below tolerance.
        """
        x, y, psi = q
        l_eff = (self.a - self.r_0 * self.gamma) / self.gamma
        z = self.r_0 + 0.0 * y
        phi = y / l_eff
        # a complex (complex-step) solve needs two more steps for the imaginary part
        extra = 2 if np.iscomplexobj(q) else 0
        for _ in range(self.max_iter):
            G = np.array([x, y, z])
            Rpsi = rot_z(psi)
            e_phi = Rpsi[:, 0]
            contacts = self._pair(G, Rpsi @ rot_x(phi))
            gaps = np.array([c.gap for c in contacts])
            J = np.array([[c.normal[2], np.dot(cross3(c.point - G, c.normal), e_phi)] for c in contacts])
            step = np.linalg.solve(J, gaps)
            z = z - step[0]
            phi = phi - step[1]
            if np.max(np.abs(gaps)) < self.tol * self.a:
                extra -= 1
                if extra < 0:
                    return z, phi
        raise RuntimeError(f"contact manifold not found for y = {float(np.real(y)):.4g} m, "
                           f"psi = {float(np.real(psi)):.4g} rad: the wheelset has left the treads")

    def contacts(self, q, theta):
        G = np.asarray(theta[:3])
        R = rot_z(theta[PSI]) @ rot_x(theta[PHI])
        out = []
        for c in self._pair(G, R):
            t_x = np.array([1.0, 0.0, 0.0]) + 0.0 * c.normal  # the rail line lies in the tangent plane
            t_y = cross3(c.normal, t_x)
            out.append(ContactKinematics(c.point, t_x, t_y, c.normal, c.normal))
        return tuple(out)

    def coupling(self, q, theta, N_frame):
        """d(theta)/dq from the velocity constraints n_c . v(C_c) = 0.

        Parameters
        ----------
        N_frame : ndarray (6, 6)
            Rows of the DeNOC matrix N that give the twist [omega; v_G] of the
            wheelset frame from the six joint rates.
        """
        Jc = constraint_jacobian(self.contacts(q, theta), theta[:3], N_frame)
        dep = list(DEPENDENT)
        ind = list(INDEPENDENT)
        S = np.zeros((6, 3), dtype=np.result_type(Jc, float))
        S[ind, [0, 1, 2]] = 1.0
        S[dep, :] = -np.linalg.solve(Jc[:, dep], Jc[:, ind])
        return S


def constraint_jacobian(contacts, centre, N_link):
    """The contact constraint Jacobian J_c (2 x 6) in joint rates: row c is n_c . v(contact c).

    The normal wrench [(C_c - G) x n_c; n_c] of each contact times the DeNOC rows ``N_link``
    that give the twist [omega; v_G] of the link carrying the wheels. The same matrix gives
    the velocity constraints (the coupling S) and maps the normal loads into joint space
    (the reactions).
    """
    G = np.asarray(centre)
    return np.array([np.concatenate([cross3(c.point - G, c.normal), c.normal]) @ N_link for c in contacts])
