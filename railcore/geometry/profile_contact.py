"""2-D contact-point search for a rigid wheelset on two rails with real profiles.

The wheelset has no yaw, so the problem is planar: each wheel is a surface of
revolution whose lowest points lie in the track cross-section x = 0, where the
wheel surface is its profile rotated by the roll angle. Given the lateral
displacement y of the wheelset centre, the roll angle phi and the centre
height z are found so that *both* wheels touch their rails (rigid contact, no
penetration).

Frames and signs (see ``docs/profile_contact.md``): track frame x forward,
y left, z up, Z = 0 at the top of the rails; side s = +1 left, -1 right;
q = s*Y is the outward lateral coordinate of a side. Roll phi > 0 lifts the
left wheel. Contact angles delta are the angles of the contact tangent to the
track plane, positive when the contact normal (rail -> wheel) leans towards the
track centre (tread of a conical wheel and flange: delta > 0 on both sides).

Search. For a side s, a pose (y, phi, z) and the wheel profile parameter u,
the wheel point is at

    q_w(u) = s y + (d + u) cos(s phi) - (z_w(u) - r0) sin(s phi)
    Z_w(u) = z   + (d + u) sin(s phi) + (z_w(u) - r0) cos(s phi)

and the vertical gap G(u) = Z_w(u) - Z_r(q_w(u)). Its minimum over u is the
contact (where the gap is zero the tangents are parallel, so the vertical and
the normal gap vanish together). Since z adds to both gaps alike, the roll
angle is the root of m_L(phi) - m_R(phi) (m_s the minimum gap at z = 0, a
monotonic function: rolling lifts one wheel and lowers the other), found by
Brent's method; then z = -m_L. Each minimum is found on a grid of u (spacing
``du``) and refined by solving G'(u) = 0 (Brent). A knife-edge rail is treated
exactly: the wheel point above the knife edge is found by root finding on
q_w(u) = q_rail.

Jumps and two-point contact. All local minima of G are kept; two minima whose
separating hump is lower than ``hump_tol`` count as one. A second minimum whose
gap (normal estimate: vertical gap times cos of its contact angle) is below
``two_point_tol`` flags *two-point contact*. In a table, a change of the
contact position larger than ``jump_tol`` (or faster than ``jump_rate`` times
the change of y) between neighbouring entries is bisected down to
``y_resolution``: if the contact still moves by more than 10 um across that
interval it is a *jump* (a discontinuity of the contact point in y, at which
both points touch simultaneously) and is reported with the y where it happens.
Tables are never smoothed across jumps.
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from railcore.profiles import PlacedRail, PlacedWheel, Profile, TrackLayout, place_rail, place_wheel

SIDES = (+1, -1)   # left, right


# --------------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GapMinimum:
    """A local minimum of the vertical gap of one side (at the solved pose).

    u : wheel profile coordinate, m; q : outward track coordinate, m;
    gap : vertical gap, m (0 for the contact); gap_normal : gap * cos(delta);
    delta : track-frame contact angle there, rad; edge : at the end of the searched range.
    """

    u: float
    q: float
    gap: float
    gap_normal: float
    delta: float
    edge: bool = False


@dataclass(frozen=True)
class SideContact:
    """Contact of one wheel with its rail.

    Attributes
    ----------
    side : +1 (left) or -1 (right)
    wheel_point, rail_point : ndarray (2,)
        (Y, Z) of the contact on the wheel and on the rail, track frame, m
        (they coincide to the solver tolerance).
    u_wheel : float
        Contact position in the wheel profile frame (lateral, positive towards
        the field side), m.
    v_rail : float
        Contact position in the rail profile frame, m (nan for a knife edge).
    r : float
        Rolling radius (distance of the contact from the axle, perpendicular to it), m.
    delta : float
        Contact angle to the track plane, rad (positive: normal leans to the track centre).
    delta_wheel : float
        Contact angle relative to the axle (wheel frame) = delta - s*phi, rad.
    normal : ndarray (2,)
        Unit contact normal (Y, Z) from rail into wheel, track frame.
    kappa_wheel : float
        Transverse curvature of the wheel profile at the contact, Hertz sign
        (convex positive), 1/m.
    kappa_rail : float
        Transverse curvature of the rail profile at the contact, Hertz sign, 1/m
        (inf for a knife edge).
    kappa_wheel_rolling : float
        Curvature of the wheel in the rolling direction, cos(delta_wheel)/r, 1/m
        (Meusnier; the rail's is 0 on straight track).
    minima : tuple of GapMinimum
        All distinct local minima of the gap, the contact first.
    two_point : bool
        A second minimum is within ``two_point_tol`` (normal gap).
    gap2 : float
        Normal gap of the nearest secondary minimum, m (inf if none).
    edge : bool
        The contact is at the end of the searched part of a profile (suspect).
    """

    side: int
    wheel_point: np.ndarray
    rail_point: np.ndarray
    u_wheel: float
    v_rail: float
    r: float
    delta: float
    delta_wheel: float
    normal: np.ndarray
    kappa_wheel: float
    kappa_rail: float
    kappa_wheel_rolling: float
    minima: tuple
    two_point: bool
    gap2: float
    edge: bool


@dataclass(frozen=True)
class WheelsetContact:
    """Solved pose of the wheelset at lateral displacement y and its two contacts.

    y : lateral displacement of the wheelset centre (track y, left positive), m
    phi : roll angle (positive lifts the left wheel), rad
    z : height of the wheelset centre above the top of rail (Z = 0), m
    left, right : SideContact
    """

    y: float
    phi: float
    z: float
    left: SideContact
    right: SideContact

    @property
    def delta_r(self) -> float:
        """Rolling-radius difference r_l - r_r, m."""
        return self.left.r - self.right.r


@dataclass(frozen=True)
class Jump:
    """A discontinuity of the contact point of one side as y changes.

    Between ``y_before`` and ``y_after`` (at most ``y_resolution`` apart) the
    contact moves from ``before`` to ``after``; at ``y`` (their mean) the wheel
    touches at both points (two-point contact). ``hump`` is the height of the
    gap between the two points there (how far apart they are as contacts), m.
    """

    side: int
    y: float
    y_before: float
    y_after: float
    before: SideContact
    after: SideContact
    hump: float

    @property
    def side_name(self) -> str:
        return "left" if self.side > 0 else "right"

    def describe(self) -> str:
        b, a = self.before, self.after
        return (f"{self.side_name} wheel, y = {self.y * 1e3:+.4f} mm: contact jumps from u = {b.u_wheel * 1e3:+.2f} mm "
                f"(delta {math.degrees(b.delta):.2f} deg, r {b.r * 1e3:.3f} mm) to u = {a.u_wheel * 1e3:+.2f} mm "
                f"(delta {math.degrees(a.delta):.2f} deg, r {a.r * 1e3:.3f} mm)")


# --------------------------------------------------------------------------------------------------
# The solver
# --------------------------------------------------------------------------------------------------


class ProfileContact:
    """Contact geometry of one wheel/rail profile pair in one track layout.

    Parameters
    ----------
    wheel, rail : Profile
    layout : TrackLayout
    du : float
        Grid spacing of the wheel-profile search, m (1e-4).
    two_point_tol : float
        Normal gap below which a second local minimum counts as a second
        contact, m (1e-4 = 0.1 mm, of the order of the elastic approach of a
        loaded wheel-rail contact: such a point carries load in an elastic model).
    hump_tol : float
        Local minima separated by a hump lower than this are one contact region, m (1e-7).
    """

    def __init__(self, wheel: Profile, rail: Profile, layout: TrackLayout, *, du: float = 1.0e-4,
                 two_point_tol: float = 1.0e-4, hump_tol: float = 1.0e-7):
        self.wheel_profile = wheel
        self.rail_profile = rail
        self.layout = layout
        self.wheel: PlacedWheel = place_wheel(wheel, layout)
        self.rail: PlacedRail = place_rail(rail, layout)
        self.du = du
        self.two_point_tol = two_point_tol
        self.hump_tol = hump_tol
        n = max(int(math.ceil((self.wheel.u_max - self.wheel.u_min) / du)), 8)
        self.u = np.linspace(self.wheel.u_min, self.wheel.u_max, n + 1)
        p = wheel
        self._zw = p.z_at(self.u)
        self._zw1 = p.z_at(self.u, 1)

    # ---------------------------------------------------------------- wheel in the track
    def _wheel_track(self, s, y, phi, u, zw, zw1=None):
        ps = s * phi
        c, sn = math.cos(ps), math.sin(ps)
        D = self.wheel.offset + u
        zeta = zw - self.wheel.r0
        q = s * y + D * c - zeta * sn
        Z = D * sn + zeta * c
        if zw1 is None:
            return q, Z
        return q, Z, c - zw1 * sn, sn + zw1 * c      # dq/du, dZ/du

    def _gap_scalar(self, s, y, phi, u):
        zw = float(self.wheel_profile.z_at(u))
        zw1 = float(self.wheel_profile.z_at(u, 1))
        q, Z, dq, dZ = self._wheel_track(s, y, phi, u, zw, zw1)
        zr = float(self.rail.spline(q))
        zr1 = float(self.rail.spline(q, 1))
        return Z - zr, dZ - zr1 * dq, q

    def _side_minima(self, s, y, phi, all_minima: bool):
        """Local minima of the vertical gap of side s at z = 0: list of (u, q, G, edge), lowest first."""
        rail = self.rail
        if rail.point is not None:
            qp, Zp = rail.point
            q, _ = self._wheel_track(s, y, phi, self.u, self._zw)
            if not (q[0] <= qp <= q[-1]):
                raise ValueError(f"y = {y}: the knife edge is outside the wheel profile")
            j = int(np.searchsorted(q, qp))
            j = min(max(j, 1), len(q) - 1)

            def f(u):
                return self._wheel_track(s, y, phi, u, float(self.wheel_profile.z_at(u)))[0] - qp
            uc = brentq(f, self.u[j - 1], self.u[j], xtol=1e-16, rtol=4 * np.finfo(float).eps, maxiter=200)
            _, Zw = self._wheel_track(s, y, phi, uc, float(self.wheel_profile.z_at(uc)))
            return [(uc, qp, Zw - Zp, False)]
        q, Z = self._wheel_track(s, y, phi, self.u, self._zw)
        valid = (q >= rail.q_min) & (q <= rail.q_max)
        G = np.full_like(q, np.inf)
        G[valid] = Z[valid] - rail.spline(q[valid])
        idx = np.nonzero(valid)[0]
        if idx.size < 3:
            raise ValueError(f"y = {y}, phi = {phi}: the wheel is off the rail")
        i0, i1 = idx[0], idx[-1]
        if not all_minima:
            cands = [int(np.argmin(G))]
        else:
            Gi = G[i0:i1 + 1]
            left = np.r_[True, Gi[1:] < Gi[:-1]]
            right = np.r_[Gi[:-1] <= Gi[1:], True]
            cands = list(np.nonzero(left & right)[0] + i0)
            cands = self._merge(G, cands)
        out = []
        for i in cands:
            out.append(self._refine(s, y, phi, G, i, i0, i1))
        out.sort(key=lambda m: m[2])
        return out

    def _merge(self, G, cands):
        """Merge neighbouring minima separated by a hump lower than hump_tol (keep the lower)."""
        cands = sorted(cands)
        changed = True
        while changed and len(cands) > 1:
            changed = False
            for k in range(len(cands) - 1):
                a, b = cands[k], cands[k + 1]
                hump = G[a:b + 1].max() - max(G[a], G[b])
                if hump < self.hump_tol:
                    drop = a if G[a] > G[b] else b
                    cands.remove(drop)
                    changed = True
                    break
        return cands

    def _refine(self, s, y, phi, G, i, i0, i1):
        u = self.u
        if i == i0 or i == i1:
            return (float(u[i]), float(self._wheel_track(s, y, phi, u[i], self._zw[i])[0]), float(G[i]), True)
        a, b = u[i - 1], u[i + 1]
        ga = self._gap_scalar(s, y, phi, a)[1]
        gb = self._gap_scalar(s, y, phi, b)[1]
        if ga < 0 < gb:
            uc = brentq(lambda x: self._gap_scalar(s, y, phi, x)[1], a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps)
        else:
            res = minimize_scalar(lambda x: self._gap_scalar(s, y, phi, x)[0], bounds=(a, b), method="bounded",
                                  options={"xatol": 1e-13})
            uc = float(res.x)
        g, _, q = self._gap_scalar(s, y, phi, uc)
        return (float(uc), float(q), float(g), False)

    def _min_gap(self, s, y, phi):
        return self._side_minima(s, y, phi, all_minima=False)[0][2]

    def solve_roll(self, y, phi_guess=0.0, step=2.0e-3):
        """Roll angle at which both wheels touch: root of m_L(phi) - m_R(phi)."""
        def F(phi):
            return self._min_gap(+1, y, phi) - self._min_gap(-1, y, phi)
        a, b = phi_guess - step, phi_guess + step
        fa, fb = F(a), F(b)
        k = 0
        while fa * fb > 0:
            k += 1
            if k > 40:
                raise RuntimeError(f"no roll angle brackets the contact at y = {y}")
            if abs(fa) < abs(fb):
                a -= (b - a)
                fa = F(a)
            else:
                b += (b - a)
                fb = F(b)
        return brentq(F, a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)

    # ---------------------------------------------------------------- full solution
    def solve(self, y: float, phi_guess: float = 0.0) -> WheelsetContact:
        """Pose and both contacts at lateral displacement y (m)."""
        y = float(y)
        phi = self.solve_roll(y, phi_guess)
        sides = {}
        mins = {s: self._side_minima(s, y, phi, all_minima=True) for s in SIDES}
        z = -mins[+1][0][2]
        for s in SIDES:
            sides[s] = self._side_contact(s, y, phi, z, mins[s])
        return WheelsetContact(y=y, phi=float(phi), z=float(z), left=sides[+1], right=sides[-1])

    def _delta_at(self, s, y, phi, u, q):
        if self.rail.point is not None:
            zw1 = float(self.wheel_profile.z_at(u, 1))
            _, _, dq, dZ = self._wheel_track(s, y, phi, u, float(self.wheel_profile.z_at(u)), zw1)
            return math.atan2(dZ, dq)
        return math.atan(float(self.rail.spline(q, 1)))

    def _side_contact(self, s, y, phi, z, minima) -> SideContact:
        wp = self.wheel_profile
        u, q, g0, edge = minima[0]
        delta = self._delta_at(s, y, phi, u, q)
        gm = []
        for (uu, qq, gg, ee) in minima:
            d = self._delta_at(s, y, phi, uu, qq)
            gap = gg - g0
            gm.append(GapMinimum(u=uu, q=qq, gap=gap, gap_normal=gap * math.cos(d), delta=d, edge=ee))
        gap2 = min((m.gap_normal for m in gm[1:]), default=math.inf)
        zw = float(wp.z_at(u))
        qw, Zw = self._wheel_track(s, y, phi, u, zw)
        if self.rail.point is not None:
            Zr = self.rail.point[1]
            kr = math.inf
            v = math.nan
        else:
            Zr = float(self.rail.spline(q))
            zr1 = float(self.rail.spline(q, 1))
            kr = -float(self.rail.spline(q, 2)) / (1.0 + zr1 * zr1) ** 1.5
            v = float(self.rail.to_profile_frame(q, Zr)[0])
        r = self.wheel.r0 - zw
        delta_w = math.atan(float(wp.z_at(u, 1)))
        normal_q = np.array([-math.sin(delta), math.cos(delta)])      # (q, Z): leans to -q (track centre)
        return SideContact(
            side=s,
            wheel_point=np.array([s * qw, Zw + z]),
            rail_point=np.array([s * q, Zr]),
            u_wheel=float(u), v_rail=v, r=float(r), delta=float(delta), delta_wheel=float(delta_w),
            normal=np.array([s * normal_q[0], normal_q[1]]),
            kappa_wheel=float(wp.convex_curvature(u)), kappa_rail=float(kr),
            kappa_wheel_rolling=float(math.cos(delta_w) / r),
            minima=tuple(gm), two_point=bool(gap2 <= self.two_point_tol), gap2=float(gap2), edge=bool(edge))


def wheelset_contact(wheel: Profile, rail: Profile, layout: TrackLayout, y: float, **options) -> WheelsetContact:
    """Contact of a rigid wheelset at lateral displacement y (m): see :class:`ProfileContact`."""
    return ProfileContact(wheel, rail, layout, **options).solve(y)


# --------------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------------

_ARRAY_FIELDS = ("y", "phi", "z", "r_l", "r_r", "delta_l", "delta_r", "delta_wheel_l", "delta_wheel_r",
                 "u_l", "u_r", "v_l", "v_r", "Y_l", "Z_l", "Y_r", "Z_r",
                 "kappa_wheel_l", "kappa_wheel_r", "kappa_rail_l", "kappa_rail_r",
                 "kappa_roll_l", "kappa_roll_r", "gap2_l", "gap2_r", "two_point_l", "two_point_r")


@dataclass(frozen=True, eq=False)
class ContactTable:
    """Contact geometry against the lateral displacement y (read-only arrays, SI units).

    Per side (``_l`` left, ``_r`` right): rolling radius r, contact angle delta
    (track frame) and delta_wheel (wheel frame), contact position on the wheel u
    and on the rail v (profile frames), contact point (Y, Z) in the track frame,
    curvatures (kappa_wheel, kappa_rail transverse, Hertz sign; kappa_roll =
    cos(delta_wheel)/r), normal gap of the nearest secondary minimum gap2 and
    the two-point flag. ``jumps`` lists every discontinuity of the contact point
    with the y where it happens; the arrays are not smoothed across them.
    ``contacts`` keeps the full :class:`WheelsetContact` per entry.
    """

    y: np.ndarray
    phi: np.ndarray
    z: np.ndarray
    r_l: np.ndarray
    r_r: np.ndarray
    delta_l: np.ndarray
    delta_r: np.ndarray
    delta_wheel_l: np.ndarray
    delta_wheel_r: np.ndarray
    u_l: np.ndarray
    u_r: np.ndarray
    v_l: np.ndarray
    v_r: np.ndarray
    Y_l: np.ndarray
    Z_l: np.ndarray
    Y_r: np.ndarray
    Z_r: np.ndarray
    kappa_wheel_l: np.ndarray
    kappa_wheel_r: np.ndarray
    kappa_rail_l: np.ndarray
    kappa_rail_r: np.ndarray
    kappa_roll_l: np.ndarray
    kappa_roll_r: np.ndarray
    gap2_l: np.ndarray
    gap2_r: np.ndarray
    two_point_l: np.ndarray
    two_point_r: np.ndarray
    jumps: tuple
    contacts: tuple
    wheel: str = ""
    rail: str = ""
    layout: TrackLayout | None = None

    @property
    def delta_r_diff(self) -> np.ndarray:
        """Rolling-radius difference Delta r(y) = r_l - r_r, m."""
        return self.r_l - self.r_r

    def jumps_of(self, side: int) -> list:
        return [j for j in self.jumps if j.side == side]

    def first(self, mask) -> float | None:
        """The first y (in table order) at which ``mask`` holds, or None."""
        idx = np.nonzero(np.asarray(mask))[0]
        return float(self.y[idx[0]]) if idx.size else None


def _table_from(contacts, jumps, wheel, rail, layout) -> ContactTable:
    cols = {k: [] for k in _ARRAY_FIELDS}
    for c in contacts:
        cols["y"].append(c.y)
        cols["phi"].append(c.phi)
        cols["z"].append(c.z)
        for suf, sc in (("l", c.left), ("r", c.right)):
            cols[f"r_{suf}"].append(sc.r)
            cols[f"delta_{suf}"].append(sc.delta)
            cols[f"delta_wheel_{suf}"].append(sc.delta_wheel)
            cols[f"u_{suf}"].append(sc.u_wheel)
            cols[f"v_{suf}"].append(sc.v_rail)
            cols[f"Y_{suf}"].append(sc.wheel_point[0])
            cols[f"Z_{suf}"].append(sc.wheel_point[1])
            cols[f"kappa_wheel_{suf}"].append(sc.kappa_wheel)
            cols[f"kappa_rail_{suf}"].append(sc.kappa_rail)
            cols[f"kappa_roll_{suf}"].append(sc.kappa_wheel_rolling)
            cols[f"gap2_{suf}"].append(sc.gap2)
            cols[f"two_point_{suf}"].append(sc.two_point)
    arrays = {}
    for k, v in cols.items():
        a = np.array(v, dtype=bool if k.startswith("two_point") else float)
        a.setflags(write=False)
        arrays[k] = a
    return ContactTable(**arrays, jumps=tuple(jumps), contacts=tuple(contacts), wheel=wheel.name,
                        rail=rail.name, layout=layout)


def _side(c: WheelsetContact, s: int) -> SideContact:
    return c.left if s > 0 else c.right


def _find_jumps(solver: ProfileContact, contacts, jump_tol, jump_rate, y_resolution):
    jumps = []
    for k in range(len(contacts) - 1):
        c0, c1 = contacts[k], contacts[k + 1]
        dy = abs(c1.y - c0.y)
        for s in SIDES:
            a, b = _side(c0, s), _side(c1, s)
            move = max(abs(b.u_wheel - a.u_wheel), abs(np.nan_to_num(b.v_rail - a.v_rail)))
            if move <= jump_tol and move <= jump_rate * dy:
                continue
            lo, hi = c0, c1
            while abs(hi.y - lo.y) > y_resolution:
                mid = solver.solve(0.5 * (lo.y + hi.y), phi_guess=0.5 * (lo.phi + hi.phi))
                m_lo = abs(_side(mid, s).u_wheel - _side(lo, s).u_wheel)
                m_hi = abs(_side(hi, s).u_wheel - _side(mid, s).u_wheel)
                if m_lo >= m_hi:
                    hi = mid
                else:
                    lo = mid
            sa, sb = _side(lo, s), _side(hi, s)
            if abs(sb.u_wheel - sa.u_wheel) > 1.0e-5:
                ym = 0.5 * (lo.y + hi.y)
                hump = _hump_between(solver, s, ym, 0.5 * (lo.phi + hi.phi), sa.u_wheel, sb.u_wheel)
                jumps.append(Jump(side=s, y=ym, y_before=lo.y, y_after=hi.y, before=sa, after=sb, hump=hump))
    return jumps


def _hump_between(solver, s, y, phi, ua, ub):
    """Height of the gap between two wheel points (the larger of the two endpoints subtracted), m."""
    lo, hi = sorted((ua, ub))
    u = np.linspace(lo, hi, 401)
    zw = solver.wheel_profile.z_at(u)
    q, Z = solver._wheel_track(s, y, phi, u, zw)
    if solver.rail.point is not None:
        return 0.0
    G = Z - solver.rail.spline(q)
    return float(G.max() - max(G[0], G[-1]))


#: In-process LRU of tables, by the full cache key (see :func:`_table_key`); an explicit cache,
#: cleared by :func:`clear_contact_cache`.
_CACHE: "OrderedDict[tuple, ContactTable]" = OrderedDict()
_CACHE_SIZE = 32

#: Namespaces of the two kinds of table in :mod:`railcore.disk_cache`.
DISK_NAMESPACE = "contact_table"
REFINED_DISK_NAMESPACE = "refined_contact_table"

#: Modules whose source computes a table: the search (this module) and the profile splines and
#: placement (:mod:`railcore.profiles`). Their source digest is part of every table's cache key.
TABLE_SOURCE_MODULES = ("railcore.geometry.profile_contact", "railcore.profiles")


def clear_contact_cache() -> None:
    """Forget all contact tables cached in this process (the disk cache is left alone:
    :func:`railcore.disk_cache.clear`)."""
    _CACHE.clear()


def _table_key(namespace: str, wheel: Profile, rail: Profile, layout: TrackLayout, y_values: np.ndarray,
               options: dict) -> dict:
    """The cache key of a table: everything its entries depend on, as strings.

    The profiles by :attr:`Profile.digest` (data and interpolation settings) and name (the table
    keeps the names), the layout and options by their ``repr`` (exact for floats), the y values by
    the SHA-256 of their float64 bytes, and the code by the source digest of
    :data:`TABLE_SOURCE_MODULES`.
    """
    from railcore import disk_cache

    y = np.ascontiguousarray(y_values, dtype=float)
    return disk_cache.entry_key(
        namespace, code=disk_cache.source_digest(*TABLE_SOURCE_MODULES),
        wheel=wheel.digest, wheel_name=wheel.name, rail=rail.digest, rail_name=rail.name,
        layout=repr(layout), y=hashlib.sha256(y.tobytes()).hexdigest(), n_y=str(y.size),
        options=repr(sorted(options.items())))


def _freeze(table: ContactTable) -> ContactTable:
    """Make the table's arrays read-only (unpickled arrays are writeable again)."""
    for k in _ARRAY_FIELDS:
        getattr(table, k).setflags(write=False)
    return table


def _memo(key: dict, compute, namespace: str, disk: bool) -> ContactTable:
    """The table under ``key`` from this process's LRU, else the disk cache (if ``disk``), else
    ``compute()`` (then kept in both)."""
    from railcore import disk_cache

    mkey = tuple(sorted(key.items()))
    if mkey in _CACHE:
        _CACHE.move_to_end(mkey)
        return _CACHE[mkey]
    hit, table = disk_cache.load(namespace, key) if disk else (False, None)
    if hit and isinstance(table, ContactTable):
        table = _freeze(table)
    else:
        table = compute()
        if disk:
            disk_cache.store(namespace, key, table)
    _CACHE[mkey] = table
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return table


def _compute_table(wheel, rail, layout, y_values, du, two_point_tol, hump_tol, jump_tol, jump_rate,
                   y_resolution) -> ContactTable:
    solver = ProfileContact(wheel, rail, layout, du=du, two_point_tol=two_point_tol, hump_tol=hump_tol)
    contacts = []
    phi = 0.0
    for y in y_values:
        c = solver.solve(y, phi_guess=phi)
        phi = c.phi
        contacts.append(c)
    jumps = _find_jumps(solver, contacts, jump_tol, jump_rate, y_resolution)
    return _table_from(contacts, jumps, wheel, rail, layout)


def _table(wheel, rail, layout, y_values, options, cache: bool, disk: bool) -> ContactTable:
    if not cache:
        return _compute_table(wheel, rail, layout, y_values, **options)
    key = _table_key(DISK_NAMESPACE, wheel, rail, layout, y_values, options)
    return _memo(key, lambda: _compute_table(wheel, rail, layout, y_values, **options), DISK_NAMESPACE, disk)


def contact_table(wheel: Profile, rail: Profile, layout: TrackLayout, y_values, *, du: float = 1.0e-4,
                  two_point_tol: float = 1.0e-4, hump_tol: float = 1.0e-7, jump_tol: float = 1.0e-3,
                  jump_rate: float = 50.0, y_resolution: float = 1.0e-9, cache: bool = True) -> ContactTable:
    """Contact geometry table of a wheel/rail profile pair at the lateral displacements ``y_values`` (m).

    The entries are solved in the given order, each starting from the previous
    roll angle. Jumps are located by bisection (see the module docstring) and
    listed in ``ContactTable.jumps``. Tables are cached per profile pair
    (SHA-256 of the profile data and interpolation settings, and the names), layout, y values,
    options and the source of the code computing them (:func:`_table_key`): in this process
    (32 most recent) and on disk (:mod:`railcore.disk_cache`, ``$RAILHUNT_CACHE_DIR``;
    ``RAILHUNT_CACHE_DIR=off`` disables it). ``cache=False`` bypasses both.
    """
    y_values = np.asarray(y_values, dtype=float).ravel()
    options = dict(du=du, two_point_tol=two_point_tol, hump_tol=hump_tol, jump_tol=jump_tol,
                   jump_rate=jump_rate, y_resolution=y_resolution)
    return _table(wheel, rail, layout, y_values, options, cache, disk=True)


def refined_contact_table(wheel, rail, layout, y_values, *, cache: bool = True, **options):
    """A contact table whose grid also holds both sides of every contact jump.

    Interpolating models (the native instantaneous linkage, the Exudyn tabulated contact) split
    their splines at the jumps; with
    the points just before and just after each jump in the table (1e-9 m apart,
    as located by the search) they end exactly there instead of extrapolating
    over a grid step, where the flange makes z and phi change fast.

    The refined table is cached as one unit, keyed by the *given* grid (``y_values``) and
    ``options`` like :func:`contact_table`, so that a warm cache reads one entry instead of
    redoing the refinement; the intermediate tables are kept in this process only.
    ``cache=False`` bypasses both caches.
    """
    ys = np.asarray(y_values, float).ravel()
    options = dict(dict(du=1.0e-4, two_point_tol=1.0e-4, hump_tol=1.0e-7, jump_tol=1.0e-3, jump_rate=50.0,
                        y_resolution=1.0e-9), **options)

    def compute():
        return _refine(wheel, rail, layout, ys, options, cache)

    if not cache:
        return compute()
    key = _table_key(REFINED_DISK_NAMESPACE, wheel, rail, layout, ys, options)
    return _memo(key, compute, REFINED_DISK_NAMESPACE, disk=True)


def _refine(wheel, rail, layout, ys, options, cache):
    # the given grid goes through the disk cache (case loading reads the same table); the refined
    # grids only through this process's cache: the unit is stored by refined_contact_table
    table = _table(wheel, rail, layout, ys, options, cache, disk=True)
    # refining can reveal a second jump next to one the coarse grid saw as one: repeat until the
    # grid holds both sides of every jump
    for _ in range(5):
        extra = np.array([v for j in table.jumps for v in (j.y_before, j.y_after)])
        if extra.size == 0 or np.all(np.isin(extra, ys)):
            return table
        ys = np.unique(np.concatenate([ys, extra]))
        table = _table(wheel, rail, layout, ys, options, cache, disk=False)
    raise ValueError("contact table: the jumps keep multiplying as the grid is refined")
