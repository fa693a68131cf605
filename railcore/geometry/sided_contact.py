"""2-D contact of a wheelset whose two wheels (and rails) have different profiles.

:class:`railcore.geometry.profile_contact.ProfileContact` places *one* wheel profile on both
sides of the axle (mirrored) against *one* rail profile; its search is otherwise side by side:
the gap minima, the contact point, angle, radius and curvatures of side s depend only on that
side's wheel and rail, and the two sides meet only in the rigid pose (y, phi, z) of the axle,

    phi:  m_L(y, phi) = m_R(y, phi),      z = -m_L(y, phi)                           (S1)

(m_s the minimum vertical gap of side s at z = 0, ``docs/profile_contact.md``). Nothing in it
assumes a laterally symmetric pair (no y -> -y mirroring of the table, no phi(0) = 0), so the
asymmetric pair is that same search with side s evaluated on side s's own solver:
:class:`SidedProfileContact` subclasses it and sends every per-side step (``_side_minima``,
``_side_contact``, ``_wheel_track``) to the solver of that side's pair, keeping the roll
bracket and Brent root of (S1), the jump bisection and the table layout of the symmetric code.
With two equal pairs it is the symmetric search step for step (the tests hold the tables equal
bit for bit).

What changes with asymmetry is the result, not the method: at y = 0 the roll is not zero and the
radii differ (a wheelset with a larger left wheel rolls to the right at y = 0), and the table is
not odd/even in y. For two cones of conicities gamma_L, gamma_R (radius r0 + e_s - gamma_s u on
the wheel's own profile coordinate u) on knife edges at q = a_r the search is solved in closed
form up to the scalar roll equation (``docs/profile_contact.md``, eq. S2): the test holds the
table to it.

The table is a :class:`~railcore.geometry.profile_contact.ContactTable` (left columns from the
left pair, right from the right), cached like the symmetric ones under its own namespace.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace

import numpy as np

from railcore.geometry.profile_contact import (
    TABLE_SOURCE_MODULES,
    ContactTable,
    ProfileContact,
    _find_jumps,
    _hump_between,
    _memo,
    _table_from,
)
from railcore.profiles import Profile, TrackLayout

#: Cache namespace of the refined asymmetric tables (:mod:`railcore.disk_cache`).
SIDED_DISK_NAMESPACE = "sided_contact_table"
#: Modules whose source computes a sided table (part of its cache key).
SIDED_SOURCE_MODULES = TABLE_SOURCE_MODULES + ("railcore.geometry.sided_contact",)

_DEFAULTS = dict(du=1.0e-4, two_point_tol=1.0e-4, hump_tol=1.0e-7, jump_tol=1.0e-3, jump_rate=50.0,
                 y_resolution=1.0e-9)
_SOLVER_OPTIONS = ("du", "two_point_tol", "hump_tol")


class SidedProfileContact(ProfileContact):
    """Contact geometry of a wheelset with wheel ``left_wheel`` on rail ``left_rail`` at +y and
    ``right_wheel`` on ``right_rail`` at -y (each profile in its own frame, field side positive,
    as :class:`~railcore.profiles.Profile`; the right one is mirrored into the track).

    Parameters
    ----------
    left_wheel, left_rail, right_wheel, right_rail : Profile
    layout : TrackLayout
        Gauge, inclination, flange-back distance and r0 of both sides (the placement of each
        profile follows its own flange back, as in the symmetric search).
    right_layout : TrackLayout, optional
        A different placement of the right side (default ``layout``).
    du, two_point_tol, hump_tol : float
        As :class:`~railcore.geometry.profile_contact.ProfileContact`, m.
    """

    def __init__(self, left_wheel: Profile, left_rail: Profile, right_wheel: Profile, right_rail: Profile,
                 layout: TrackLayout, right_layout: TrackLayout | None = None, **options):
        # the base object is the left side's solver (its attributes serve the left side); the
        # right side has its own
        super().__init__(left_wheel, left_rail, layout, **options)
        self._solvers = {+1: ProfileContact(left_wheel, left_rail, layout, **options),
                         -1: ProfileContact(right_wheel, right_rail, right_layout or layout, **options)}

    @property
    def same_sides(self) -> bool:
        """Both sides have the same wheel, rail and placement (the symmetric pair)."""
        l, r = self._solvers[+1], self._solvers[-1]
        return (l.wheel_profile.digest == r.wheel_profile.digest and l.rail_profile.digest == r.rail_profile.digest
                and l.layout == r.layout)

    def side_solver(self, s: int) -> ProfileContact:
        """The one-pair solver of side ``s`` (+1 left, -1 right)."""
        return self._solvers[s]

    def _wheel_track(self, s, y, phi, u, zw, zw1=None):
        return self._solvers[s]._wheel_track(s, y, phi, u, zw, zw1)

    def _side_minima(self, s, y, phi, all_minima: bool):
        return self._solvers[s]._side_minima(s, y, phi, all_minima)

    def _side_contact(self, s, y, phi, z, minima):
        return self._solvers[s]._side_contact(s, y, phi, z, minima)


def _options(options: dict) -> dict:
    unknown = set(options) - set(_DEFAULTS)
    if unknown:
        raise TypeError(f"unknown contact-table options {sorted(unknown)}; allowed: {sorted(_DEFAULTS)}")
    return dict(_DEFAULTS, **options)


def _compute(solver: SidedProfileContact, y_values, options) -> ContactTable:
    contacts, phi = [], 0.0
    for y in y_values:
        c = solver.solve(y, phi_guess=phi)
        phi = c.phi
        contacts.append(c)
    jumps = _find_jumps(solver, contacts, options["jump_tol"], options["jump_rate"], options["y_resolution"])
    # the bisection's solves are the sided ones; only the hump height between the two points of a
    # right-side jump is measured on the base (left) profiles there, so it is taken again on the
    # right side's own solver, at the roll of the jump's middle (unless the two pairs are one)
    jumps = [j if j.side > 0 or solver.same_sides else replace(j, hump=_hump_between(
        solver.side_solver(-1), -1, j.y, solver.solve(j.y, phi_guess=_nearest(contacts, j.y).phi).phi,
        j.before.u_wheel, j.after.u_wheel)) for j in jumps]
    l, r = solver.side_solver(+1), solver.side_solver(-1)
    return _table_from(contacts, jumps, _Named(f"{l.wheel_profile.name} | {r.wheel_profile.name}"),
                       _Named(f"{l.rail_profile.name} | {r.rail_profile.name}"), solver.layout)


def _nearest(contacts, y):
    return min(contacts, key=lambda c: abs(c.y - y))


class _Named:
    def __init__(self, name: str):
        self.name = name


def sided_contact_table(left_wheel: Profile, left_rail: Profile, right_wheel: Profile, right_rail: Profile,
                        layout: TrackLayout, y_values, *, refine: bool = True, cache: bool = True,
                        **options) -> ContactTable:
    """Contact table of the asymmetric pair at the lateral displacements ``y_values`` (m).

    As :func:`railcore.geometry.profile_contact.refined_contact_table` (``refine``: both sides of
    every jump added to the grid) or :func:`~railcore.geometry.profile_contact.contact_table`
    (``refine=False``), for a wheelset with different profiles per side. Cached in this process
    and on disk (namespace :data:`SIDED_DISK_NAMESPACE`, keyed by the four profiles' digests and
    names, the layout, the grid, the options and the source of :data:`SIDED_SOURCE_MODULES`);
    ``cache=False`` bypasses both.

    Raises
    ------
    ValueError, RuntimeError
        From the contact search when a wheel does not touch its rail somewhere in the table.
    """
    from railcore import disk_cache

    ys = np.asarray(y_values, dtype=float).ravel()
    options = _options(options)
    solver = SidedProfileContact(left_wheel, left_rail, right_wheel, right_rail, layout,
                                 **{k: options[k] for k in _SOLVER_OPTIONS})

    def compute():
        grid = ys
        table = _compute(solver, grid, options)
        for _ in range(5 if refine else 0):
            extra = np.array([v for j in table.jumps for v in (j.y_before, j.y_after)])
            if extra.size == 0 or np.all(np.isin(extra, grid)):
                return table
            grid = np.unique(np.concatenate([grid, extra]))
            table = _compute(solver, grid, options)
        if refine:
            raise ValueError("sided contact table: the jumps keep multiplying as the grid is refined")
        return table

    if not cache:
        return compute()
    key = disk_cache.entry_key(
        SIDED_DISK_NAMESPACE, code=disk_cache.source_digest(*SIDED_SOURCE_MODULES),
        left_wheel=left_wheel.digest, left_rail=left_rail.digest, right_wheel=right_wheel.digest,
        right_rail=right_rail.digest,
        names=repr((left_wheel.name, left_rail.name, right_wheel.name, right_rail.name)), layout=repr(layout),
        y=hashlib.sha256(np.ascontiguousarray(ys).tobytes()).hexdigest(), n_y=str(ys.size),
        options=repr(sorted(options.items())), refine=str(bool(refine)))
    return _memo(key, compute, SIDED_DISK_NAMESPACE, disk=True)


__all__ = ["SIDED_DISK_NAMESPACE", "SidedProfileContact", "sided_contact_table"]
