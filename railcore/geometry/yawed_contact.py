"""Contact of a yawed wheelset on real profiles: the contact trace line (the 3-D twin of the 2-D tables).

The contact tables (:mod:`railcore.geometry.profile_contact`) solve the wheelset without yaw; both
models add yaw to first order only (the contact point moves along the rail by eq. P2 of
``docs/instantaneous_linkage.md``; z and phi do not change). This module solves the same
rigid-contact problem with the yaw angle psi included, so that the approximation can be measured.

Method (the contact trace line; e.g. Shabana, Zaazaa & Sugiyama, *Railroad Vehicle Dynamics*,
2008, sec. 4.4). The rail is prismatic along x, so its normals have no x-component; at a contact
the wheel's normal is parallel to the rail's, hence also normal to e_x. On the wheel, a surface of
revolution about the axle e_s with radius rho(a) at the axial coordinate a, the points with
n . e_x = 0 form one curve per side, the *trace line*: for the circle at a, the angle theta from
the wheel-frame forward axis e1 = R e_x towards e2 = R e_z (R = R_z(psi) R_x(phi)) satisfies

    cos(theta) (e1 . e_x) + sin(theta) (e2 . e_x) = (d rho / d a) (e_s . e_x),          (Y1)

i.e. with theta = -pi/2 + eps (eps = 0: the lowest point of the circle, the unyawed case)

    cos(psi) sin(eps) - sin(psi) sin(phi) cos(eps) = s z_w'(u) sin(psi) cos(phi),       (Y2)

(z_w the wheel profile, rho = r0 - z_w, a = s (offset + u)). The point of the trace line at u,

    P(u) = G + s (offset + u) e_s + rho(u) (sin(eps) e1 - cos(eps) e2),                   (Y3)

replaces the wheel point of the 2-D search; the rest is the 2-D algorithm unchanged (minimum of
the vertical gap to the rail over u per side, roll from equal gaps, z from the gap). The
longitudinal coordinate P_x of the contact is the contact's shift along the rail. With psi = 0,
(Y2) gives eps = 0 and (Y3) is the 2-D wheel point exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railcore.geometry.profile_contact import SIDES, ProfileContact, WheelsetContact
from railcore.profiles import Profile, TrackLayout


@dataclass(frozen=True)
class YawedWheelsetContact:
    """Pose and contacts of a yawed wheelset.

    Attributes
    ----------
    psi : float
        Yaw angle, rad.
    contact : WheelsetContact
        y, phi, z and both contacts (the (Y, Z) of the contact points in the track cross-section).
    x_left, x_right : float
        Longitudinal position of each contact point relative to the wheelset centre, m.
    """

    psi: float
    contact: WheelsetContact
    x_left: float
    x_right: float

    def x(self, side: int) -> float:
        return self.x_left if side > 0 else self.x_right


class YawedProfileContact(ProfileContact):
    """:class:`ProfileContact` of a wheelset yawed by ``psi`` (rad), by the contact trace line."""

    def __init__(self, wheel: Profile, rail: Profile, layout: TrackLayout, psi: float, **options):
        if not (math.isfinite(psi) and abs(psi) < 0.2):
            raise ValueError(f"psi: got {psi!r}, expected a finite yaw angle with |psi| < 0.2 rad")
        super().__init__(wheel, rail, layout, **options)
        self.psi = float(psi)

    def _trace(self, s, y, phi, u, zw, zw1, zw2=None):
        """(P - G) of the trace line at u (eq. Y3), and d(P - G)/du if zw2 is given."""
        cps, sps = math.cos(self.psi), math.sin(self.psi)
        cph, sph = math.cos(phi), math.sin(phi)
        e1 = (cps, sps, 0.0)
        e2 = (sps * sph, -cps * sph, cph)
        es = (-sps * cph, cps * cph, sph)
        A, B = cps, sps * sph
        Rm = math.hypot(A, B)
        ratio = s * zw1 * sps * cph / Rm                             # (Y2): Rm sin(eps - beta) = C
        eps = math.atan2(B, A) + np.arcsin(ratio)
        D = self.wheel.offset + u
        rho = self.wheel.r0 - zw
        se, ce = np.sin(eps), np.cos(eps)
        P = [s * D * es[k] + rho * (se * e1[k] - ce * e2[k]) for k in range(3)]
        if zw2 is None:
            return P
        eps_u = s * zw2 * sps * cph / Rm / np.sqrt(1.0 - ratio * ratio)
        dP = [s * es[k] - zw1 * (se * e1[k] - ce * e2[k]) + rho * (ce * e1[k] + se * e2[k]) * eps_u
              for k in range(3)]
        return P, dP

    def _wheel_track(self, s, y, phi, u, zw, zw1=None):
        derivative = zw1 is not None
        if zw1 is None:
            zw1 = self._zw1 if u is self.u else self.wheel_profile.z_at(u, 1)
        zw1 = np.asarray(zw1, float) if np.ndim(u) else float(zw1)
        if not derivative:
            P = self._trace(s, y, phi, u, zw, zw1)
            return s * (y + P[1]), P[2]
        P, dP = self._trace(s, y, phi, u, zw, zw1, float(self.wheel_profile.z_at(u, 2)))
        return s * (y + P[1]), P[2], s * dP[1], dP[2]

    def solve_yawed(self, y: float, phi_guess: float = 0.0) -> YawedWheelsetContact:
        """Pose and contacts at lateral displacement y (m) and the solver's yaw."""
        c = self.solve(y, phi_guess)
        xs = {}
        for s in SIDES:
            side = c.left if s > 0 else c.right
            u = side.u_wheel
            zw, zw1 = float(self.wheel_profile.z_at(u)), float(self.wheel_profile.z_at(u, 1))
            xs[s] = float(self._trace(s, c.y, c.phi, u, zw, zw1)[0])
        return YawedWheelsetContact(psi=self.psi, contact=c, x_left=xs[+1], x_right=xs[-1])


@dataclass(frozen=True)
class PoseSide:
    """Closest approach of one wheel to its rail at a given rigid pose (for elastic contact).

    gap_vertical : vertical distance wheel - rail at the trace-line point of least distance, with
    the wheelset centre at height 0 (add the centre height z), m; u : wheel profile coordinate;
    Y, Z_rail : track coordinates of the rail point below it, m; x : its longitudinal position
    relative to the centre, m; delta : contact angle (rail slope there), rad; r : rolling radius,
    m; delta_wheel : profile angle relative to the axle, rad.
    """

    gap_vertical: float
    u: float
    Y: float
    Z_rail: float
    x: float
    delta: float
    r: float
    delta_wheel: float


class PoseContact:
    """Per-side closest approach of the wheels to the rails at any rigid pose (y, phi, psi).

    What an elastic contact model needs at every evaluation: no roll or height is solved, the pose
    is the body's own. The trace line (Y3) at the pose's yaw; the least vertical gap over the
    wheel profile (grid of spacing ``du``, then refined), which jumps between local minima where
    the profiles make the contact jump.
    """

    def __init__(self, wheel: Profile, rail: Profile, layout: TrackLayout, du: float = 2.0e-4):
        self._solver = YawedProfileContact(wheel, rail, layout, 0.0, du=du)
        self.wheel_profile, self.rail = wheel, self._solver.rail

    def side(self, s: int, y: float, phi: float, psi: float) -> PoseSide:
        sol = self._solver
        sol.psi = float(psi)  # the solver's yaw is its workspace, set for this query
        u, q, gap = self._least_gap(s, y, phi)
        zw, zw1 = float(sol.wheel_profile.z_at(u)), float(sol.wheel_profile.z_at(u, 1))
        x = float(sol._trace(s, y, phi, u, zw, zw1)[0])
        Zr = float(sol.rail.spline(q))
        return PoseSide(gap_vertical=float(gap), u=float(u), Y=s * float(q), Z_rail=Zr, x=x,
                        delta=float(sol._delta_at(s, y, phi, u, q)), r=float(sol.wheel.r0 - zw),
                        delta_wheel=math.atan(zw1))

    def _least_gap(self, s, y, phi):
        """Grid minimum of the vertical gap, refined by regula falsi (Illinois) on dG/du = 0.

        At a minimum the gap is stationary, so an error du in u costs G'' du^2 / 2 in the gap:
        du = 1e-9 m gives < 1e-16 m, far below what an elastic contact force notices
        (k_n 4e10 N/m: 4e-6 N)."""
        sol = self._solver
        uu = sol.u
        qg, Zg = sol._wheel_track(s, y, phi, uu, sol._zw)
        valid = (qg >= sol.rail.q_min) & (qg <= sol.rail.q_max)
        if np.count_nonzero(valid) < 3:
            raise ValueError(f"y = {y}, phi = {phi}, psi = {sol.psi}: the wheel is off the rail")
        G = np.where(valid, Zg - sol.rail.spline(np.where(valid, qg, sol.rail.q_min)), np.inf)
        i = int(np.argmin(G))
        if i == 0 or i == uu.size - 1 or not (valid[i - 1] and valid[i + 1]):
            return float(uu[i]), float(qg[i]), float(G[i])
        a, b = float(uu[i - 1]), float(uu[i + 1])
        fa, fb = sol._gap_scalar(s, y, phi, a)[1], sol._gap_scalar(s, y, phi, b)[1]
        if not fa < 0.0 < fb:
            return float(uu[i]), float(qg[i]), float(G[i])
        side = 0
        for _ in range(40):
            c = b - fb * (b - a) / (fb - fa)
            g, fc, q = sol._gap_scalar(s, y, phi, c)
            if abs(fc) == 0.0 or b - a < 1e-9:
                break
            if fc < 0.0:
                a, fa = c, fc
                if side == -1:
                    fb *= 0.5
                side = -1
            else:
                b, fb = c, fc
                if side == 1:
                    fa *= 0.5
                side = 1
        return float(c), float(q), float(g)

    def centred(self) -> WheelsetContact:
        """The rigid centred pose (y = 0, no yaw)."""
        self._solver.psi = 0.0
        return self._solver.solve(0.0)


def yawed_contact(wheel: Profile, rail: Profile, layout: TrackLayout, y: float, psi: float,
                  **options) -> YawedWheelsetContact:
    """Rigid contact of a wheelset at lateral displacement y (m) and yaw psi (rad)."""
    return YawedProfileContact(wheel, rail, layout, psi, **options).solve_yawed(y)


def first_order_shift(contact: WheelsetContact, side: int, psi: float) -> float:
    """The models' contact shift along the rail (eq. P2), m: -s (s (Y_s - y) - r_s tan(delta_w,s)) psi."""
    c = contact.left if side > 0 else contact.right
    arm = side * (c.rail_point[0] - contact.y) - c.r * math.tan(c.delta_wheel)
    return -side * arm * psi


__all__ = ["PoseContact", "PoseSide", "YawedProfileContact", "YawedWheelsetContact", "first_order_shift",
           "yawed_contact"]
