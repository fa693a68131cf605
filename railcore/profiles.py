"""Wheel and rail cross-section profiles and their placement in the track.

Conventions (see ``docs/profile_contact.md``)
---------------------------------------------
A :class:`Profile` is stored in its *own frame*, in metres:

* ``y`` lateral, positive towards the **field side** (away from the track
  centre), strictly ascending;
* ``z`` vertical, positive **up**.

The same profile serves the left and the right side (the right one is the
mirror image in the track). The origin is the profile reference point: for a
wheel the tape-circle point (z = 0 there, the radius is ``r0 - z(y)``, so the
flange, below the tread, has z < 0); for a rail the reference point of the
data (for the benchmark UIC60 file the top of the already-canted head).

A wheel profile is the *lower* boundary of the wheel body, a rail profile the
*upper* boundary of the rail: the vertical gap is ``z_wheel - z_rail``.

SIMPACK files (``.prw``/``.prr``) store z *downwards* and in a unit given by
``units.len.f`` (user units per metre). :func:`read_simpack_profile` applies the
processing flags of the file in the order SIMPACK and CONTACT use (shift,
bounds, mirror.y, mirror.z, unit factor, inversion) and then converts to the
convention above (z -> -z, ascending y).

Curvatures are reported two ways: ``curvature`` is the signed curvature of the
curve z(y), ``z'' / (1 + z'^2)^1.5`` (positive when the curve bends upwards);
``convex_curvature`` is the Hertz convention (positive when the *body* is
convex there): ``+curvature`` for a wheel (body above the curve), ``-curvature``
for a rail (body below).
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
import re
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from railcore.errors import CaseError

# scipy.interpolate and scipy.optimize are imported where they are used: every case load imports
# this module (railcore.case_file), also for conical cases and `railhunt cases`, which build no
# spline

ProfileKind = Literal["wheel", "rail"]

#: Rail inclination 1:40 (rad), the usual UIC/EN value.
INCLINATION_1_40 = math.atan(1.0 / 40.0)


# --------------------------------------------------------------------------------------------------
# Profile
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Profile:
    """A wheel or rail cross-section profile z(y) in its own frame (m).

    Attributes
    ----------
    kind : {"wheel", "rail"}
    y, z : ndarray
        Lateral (positive towards the field side) and vertical (positive up)
        coordinates, m; y strictly ascending, at least 4 points (1 for a knife
        edge).
    name, source : str
        A name and the file (or function) the profile came from.
    inclination : float
        Rail cant already contained in the data, rad (the benchmark UIC60 file
        is "already canted" at 1:40). Placement rotates the rail by the track
        inclination minus this. Wheels: 0.
    flange_back : float or None
        Wheels: y of the back face of the flange in the profile frame, m
        (S1002: -0.070, the tape circle being 70 mm from the flange back).
    point : bool
        True for a knife-edge rail: the profile is the single point (y[0], z[0]).
    spline : {"cubic", "pchip", "smoothing"}
        Interpolation of z(y): not-a-knot cubic spline (C2, interpolating; the
        default), PCHIP (shape preserving, C1) or scipy's smoothing spline
        with parameter ``lam`` (C2, approximating).
    lam : float or None
        Smoothing parameter for ``spline="smoothing"`` (None: GCV choice).
    """

    kind: ProfileKind
    y: np.ndarray
    z: np.ndarray
    name: str = ""
    source: str = ""
    inclination: float = 0.0
    flange_back: float | None = None
    point: bool = False
    spline: str = "cubic"
    lam: float | None = None
    _interp: object = field(default=None, init=False, repr=False)

    def __post_init__(self):
        where = self.source or self.name or "<profile>"
        if self.kind not in ("wheel", "rail"):
            raise CaseError(where, "kind", f"kind must be 'wheel' or 'rail', got {self.kind!r}")
        y = np.array(self.y, dtype=float).ravel()
        z = np.array(self.z, dtype=float).ravel()
        if y.shape != z.shape:
            raise CaseError(where, "", f"y and z have different lengths ({y.size}, {z.size})")
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
            raise CaseError(where, "", "profile coordinates must be finite")
        if self.point:
            if self.kind != "rail" or y.size != 1:
                raise CaseError(where, "point", "a point (knife-edge) profile is a rail with exactly one point")
        else:
            if y.size < 4:
                raise CaseError(where, "", f"a profile needs at least 4 points, got {y.size}")
            if np.any(np.diff(y) <= 0):
                i = int(np.argmax(np.diff(y) <= 0))
                raise CaseError(where, "", f"y must be strictly ascending (point {i + 1} to {i + 2}: "
                                           f"{y[i]:.9g} -> {y[i + 1]:.9g} m)")
        y.setflags(write=False)
        z.setflags(write=False)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "z", z)
        if not self.point:
            object.__setattr__(self, "_interp", _make_spline(y, z, self.spline, self.lam, where))

    # ---------------------------------------------------------------- evaluation
    @property
    def y_min(self) -> float:
        return float(self.y[0])

    @property
    def y_max(self) -> float:
        return float(self.y[-1])

    def z_at(self, y, der: int = 0):
        """z(y) or its derivative ``der`` (0, 1, 2) from the spline, m."""
        if self.point:
            raise ValueError("a knife-edge profile has no z(y)")
        out = self._interp(np.asarray(y, dtype=float), der)
        return out

    def slope(self, y):
        """dz/dy, -."""
        return self.z_at(y, 1)

    def curvature(self, y):
        """Signed curvature of z(y), z''/(1+z'^2)^1.5, 1/m (positive: bends upwards)."""
        d1 = self.z_at(y, 1)
        d2 = self.z_at(y, 2)
        return d2 / (1.0 + d1 * d1) ** 1.5

    def convex_curvature(self, y):
        """Transverse curvature in the Hertz convention (positive where the body is convex), 1/m."""
        k = self.curvature(y)
        return k if self.kind == "wheel" else -k

    @property
    def digest(self) -> str:
        """SHA-256 of the data and the interpolation settings (the cache key of contact tables)."""
        h = hashlib.sha256()
        h.update(self.kind.encode())
        h.update(np.ascontiguousarray(self.y).tobytes())
        h.update(np.ascontiguousarray(self.z).tobytes())
        h.update(repr((self.inclination, self.flange_back, self.point, self.spline, self.lam)).encode())
        return h.hexdigest()

    @property
    def flange_tip(self) -> float:
        """Wheels: y of the lowest point of the profile (the flange tip), m."""
        return float(self.y[int(np.argmin(self.z))])


def _make_spline(y, z, method, lam, where):
    from scipy.interpolate import CubicSpline, PchipInterpolator, make_smoothing_spline

    if method == "cubic":
        return CubicSpline(y, z, bc_type="not-a-knot", extrapolate=True)
    if method == "pchip":
        p = PchipInterpolator(y, z, extrapolate=True)
        return lambda x, der=0: p(x, der) if der else p(x)
    if method == "smoothing":
        s = make_smoothing_spline(y, z, lam=lam)
        return lambda x, der=0: s(x, nu=der)
    raise CaseError(where, "spline", f"spline must be 'cubic', 'pchip' or 'smoothing', got {method!r}")


# --------------------------------------------------------------------------------------------------
# SIMPACK reader
# --------------------------------------------------------------------------------------------------

_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?$")


def _strip_comment(line: str) -> str:
    """Remove a '!' comment that is not inside a quoted string."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "!":
            return line[:i]
    return line


def _float(text: str, source: str, lineno: int, what: str) -> float:
    t = text.strip()
    if not _NUMBER.match(t):
        raise CaseError(source, f"line {lineno}", f"{what}: {t!r} is not a number")
    return float(t.replace("d", "e").replace("D", "e"))


def read_simpack_profile(path, *, inclination: float = 0.0, flange_back: float | None = None,
                         name: str | None = None, spline: str = "cubic", lam: float | None = None) -> Profile:
    """Read a SIMPACK wheel (``.prw``) or rail (``.prr``) profile (:func:`_read_simpack_profile`).

    A file read before, unchanged since (same size and modification time) and with the same
    options, returns the Profile read then: a profile is immutable (read-only arrays), and a
    parameter study re-reads every wheelset's profiles for each sample.
    """
    try:
        st = os.stat(path)
    except OSError:  # the reader names the file and the error
        return _read_simpack_profile(path, inclination=inclination, flange_back=flange_back, name=name,
                                     spline=spline, lam=lam)
    return _cached_simpack_profile(os.fspath(path), st.st_size, st.st_mtime_ns, inclination, flange_back,
                                   name, spline, lam)


@functools.lru_cache(maxsize=64)
def _cached_simpack_profile(path, size, mtime_ns, inclination, flange_back, name, spline, lam) -> Profile:
    return _read_simpack_profile(path, inclination=inclination, flange_back=flange_back, name=name, spline=spline,
                                 lam=lam)


def _read_simpack_profile(path, *, inclination: float = 0.0, flange_back: float | None = None,
                          name: str | None = None, spline: str = "cubic", lam: float | None = None) -> Profile:
    """Read a SIMPACK wheel (``.prw``) or rail (``.prr``) profile.

    The file's ``header`` ``type`` (0 rail, 1 wheel) must agree with the
    extension. Of the ``spline`` section keywords, ``shift.y``, ``shift.z``
    (user units), ``bound.y.min/max`` (points outside are removed when
    min < max), ``bound.z.min/max`` (clipped), ``mirror.y``, ``mirror.z``,
    ``units.len.f`` (user units per metre) and ``inversion`` (reverse the data
    order) are applied in that order, as SIMPACK and CONTACT do; a non-zero
    ``rotate`` is refused; ``point.dist.min`` removes points closer than it to
    the previous one. Lines are split at '!' comments; the ``point`` block holds
    "y z [weight]" per line (weights are ignored).

    After processing, the wheel data must run from the field side to the flange
    (SIMPACK's order for a wheel, descending y) or the reverse; any order is
    accepted if strictly monotonic, and the result is stored ascending with z up.

    Parameters
    ----------
    path : str or path-like
    inclination : float
        Rail cant already in the data, rad (see :class:`Profile`).
    flange_back : float or None
        Wheels: flange-back position in the profile frame, m.
    name : str, optional
        Defaults to the file name without extension.
    spline, lam
        Interpolation, see :class:`Profile`.

    Raises
    ------
    CaseError
        With the file name and the offending line number for: malformed
        keyword or point lines, wrong nesting or a missing/unterminated point
        block, type/extension mismatch, non-monotonic y, fewer than 4 points.
    """
    path = os.fspath(path)
    source = os.path.basename(path)
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".prw", ".prr"):
        raise CaseError(source, "", f"extension {ext!r} is neither .prw (wheel) nor .prr (rail)")
    kind: ProfileKind = "wheel" if ext == ".prw" else "rail"
    with open(path, encoding="utf-8", errors="replace") as f:
        lines = f.read().splitlines()

    settings = {"shift.y": 0.0, "shift.z": 0.0, "rotate": 0.0, "bound.y.min": 1.0, "bound.y.max": 0.0,
                "bound.z.min": 1.0, "bound.z.max": 0.0, "mirror.y": 0.0, "mirror.z": 0.0,
                "inversion": 0.0, "units.len.f": 1.0, "units.ang.f": 1.0, "point.dist.min": 0.0}
    numeric_keys = set(settings) | {"approx.smooth", "file.mtime", "type", "version"}
    file_type = None
    section: list[str] = []          # stack of open sections
    points: list[tuple[float, float, int]] = []
    point_begin_line = None
    seen_point_block = False

    for lineno, raw in enumerate(lines, start=1):
        text = _strip_comment(raw).strip()
        if not text:
            continue
        low = text.lower()
        if low.endswith(".begin") and "=" not in low:
            sec = low[:-6]
            if sec not in ("header", "spline", "point"):
                raise CaseError(source, f"line {lineno}", f"unknown section {text!r}")
            if (sec == "point") != (section == ["spline"]) or (sec != "point" and section):
                raise CaseError(source, f"line {lineno}", f"section {sec!r} opened inside "
                                f"{'.'.join(section) or 'nothing'}; expected header or spline at top level "
                                "and point inside spline")
            section.append(sec)
            if sec == "point":
                point_begin_line = lineno
                seen_point_block = True
            continue
        if low.endswith(".end") and "=" not in low:
            sec = low[:-4]
            if not section or section[-1] != sec:
                raise CaseError(source, f"line {lineno}", f"{text!r} does not close the open section "
                                f"({section[-1] if section else 'none'})")
            section.pop()
            continue
        if section and section[-1] == "point":
            items = text.replace(",", " ").split()
            if not 2 <= len(items) <= 3:
                raise CaseError(source, f"line {lineno}", f"a point line needs 'y z [weight]', got {text!r}")
            yv = _float(items[0], source, lineno, "point y")
            zv = _float(items[1], source, lineno, "point z")
            if len(items) == 3:
                _float(items[2], source, lineno, "point weight")
            points.append((yv, zv, lineno))
            continue
        if "=" in text:
            key, _, value = text.partition("=")
            key = key.strip().lower()
            value = value.strip()
            if not section:
                raise CaseError(source, f"line {lineno}", f"keyword {key!r} outside any section")
            if key in numeric_keys:
                v = _float(value, source, lineno, key)
                if section[-1] == "header" and key == "type":
                    file_type = int(round(v))
                elif section[-1] == "spline" and key in settings:
                    settings[key] = v
            # string keywords (file, comment, units.len, units.ang) are not needed
            continue
        raise CaseError(source, f"line {lineno}", f"cannot read {text!r} (not a section, keyword or point)")

    if section:
        opened = point_begin_line if section[-1] == "point" else None
        raise CaseError(source, f"line {opened}" if opened else "",
                        f"section {section[-1]!r} is not closed before the end of the file")
    if not seen_point_block:
        raise CaseError(source, "", "no point block (point.begin ... point.end inside spline.begin ... spline.end)")
    if file_type is not None and file_type != (1 if kind == "wheel" else 0):
        raise CaseError(source, "header.type", f"type = {file_type} but the extension {ext} says "
                        f"{kind} (0 = rail, 1 = wheel)")
    if settings["rotate"] != 0.0:
        raise CaseError(source, "spline.rotate", "profile rotation is not supported; rotate the data "
                        "or give the cant as `inclination`")
    fac = settings["units.len.f"]
    if not fac > 0:
        raise CaseError(source, "spline.units.len.f", f"unit factor must be positive, got {fac}")
    if len(points) < 4:
        raise CaseError(source, f"line {point_begin_line}", f"the point block has {len(points)} points; "
                        "at least 4 are needed")

    data = np.array([(p[0], p[1]) for p in points], dtype=float)
    line_of = np.array([p[2] for p in points])
    # 1: point.dist.min
    dmin = settings["point.dist.min"]
    if dmin > 0:
        keep = [0]
        for i in range(1, len(data)):
            if np.hypot(*(data[i] - data[keep[-1]])) >= dmin:
                keep.append(i)
        data, line_of = data[keep], line_of[keep]
    # 2: shifts (user units)
    data = data + np.array([settings["shift.y"], settings["shift.z"]])
    # 4: bounds
    if settings["bound.y.min"] < settings["bound.y.max"]:
        inside = (data[:, 0] >= settings["bound.y.min"]) & (data[:, 0] <= settings["bound.y.max"])
        data, line_of = data[inside], line_of[inside]
    if settings["bound.z.min"] < settings["bound.z.max"]:
        data[:, 1] = np.clip(data[:, 1], settings["bound.z.min"], settings["bound.z.max"])
    # 5: mirroring
    if int(round(settings["mirror.y"])) == 1:
        data[:, 0] = -data[:, 0]
    if int(round(settings["mirror.z"])) == 1:
        data[:, 1] = -data[:, 1]
    # 7: units -> metres
    data = data / fac
    # 6: inversion of the data order
    if int(round(settings["inversion"])) == 1:
        data, line_of = data[::-1], line_of[::-1]
    if len(data) < 4:
        raise CaseError(source, f"line {point_begin_line}", f"only {len(data)} points remain after the "
                        "bounds; at least 4 are needed")
    dy = np.diff(data[:, 0])
    direction = np.sign(dy[np.nonzero(dy)[0][0]]) if np.any(dy) else 0.0
    bad = np.nonzero(dy * direction <= 0)[0] if direction else np.array([0])
    if bad.size:
        i = int(bad[0])
        raise CaseError(source, f"line {line_of[i + 1]}",
                        f"y is not strictly monotonic: {data[i, 0] * fac:.9g} then {data[i + 1, 0] * fac:.9g} "
                        f"(file units, after mirror/inversion; previous point on line {line_of[i]})")
    if direction < 0:
        data = data[::-1]
    y = data[:, 0]
    z = -data[:, 1]                   # SIMPACK z is downwards
    prof = Profile(kind=kind, y=y, z=z, name=name or os.path.splitext(source)[0], source=source,
                   inclination=inclination if kind == "rail" else 0.0,
                   flange_back=flange_back if kind == "wheel" else None, spline=spline, lam=lam)
    if kind == "wheel" and prof.flange_tip > 0.5 * (prof.y_min + prof.y_max):
        raise CaseError(source, "spline.mirror.y", "the flange (lowest point) lies on the field side: "
                        "the profile is mirrored (check mirror.y)")
    return prof


#: Directory of the packaged profiles.
PROFILE_DIR = os.path.join(os.path.dirname(__file__), "data", "profiles")


def manchester_benchmark_profiles(spline: str = "cubic") -> tuple[Profile, Profile]:
    """The Manchester contact benchmark profiles shipped with railhunt (from CONTACT, Apache-2.0).

    Returns (wheel, rail): new S1002 (flange back at y = -70 mm, the tape circle
    being 70 mm from the back of the flange) and new UIC60, whose file is
    already canted at 1:40 (its comment says so; ``inclination`` is set to
    atan(1/40) so that placing it on 1:40 track does not cant it twice).
    """
    wheel = read_simpack_profile(os.path.join(PROFILE_DIR, "MBench_S1002_v3.prw"), flange_back=-0.070,
                                 name="S1002", spline=spline)
    rail = read_simpack_profile(os.path.join(PROFILE_DIR, "MBench_UIC60_v3.prr"), inclination=INCLINATION_1_40,
                                name="UIC60 1:40", spline=spline)
    return wheel, rail


# --------------------------------------------------------------------------------------------------
# Analytic profiles
# --------------------------------------------------------------------------------------------------


def _arc(kappa: float, angle: float, y_min: float, y_max: float, n: int, max_angle: float):
    """Points of z(y) with constant signed curvature ``kappa`` through (0, 0) with slope tan(angle)."""
    if kappa == 0.0:
        y = np.linspace(y_min, y_max, n)
        return y, math.tan(angle) * y
    s0 = math.sin(angle)
    # keep the tangent angle within +-max_angle
    lim = math.sin(max_angle)
    ya, yb = sorted(((-lim - s0) / kappa, (lim - s0) / kappa))
    y = np.linspace(max(y_min, ya), min(y_max, yb), n)
    theta = np.arcsin(np.clip(s0 + kappa * y, -1.0, 1.0))
    z = -(np.cos(theta) - math.cos(angle)) / kappa
    return y, z


def conical_wheel(gamma: float, *, half_width: float = 0.06, n: int = 241, name: str = "") -> Profile:
    """A conical tread of conicity ``gamma``: radius r0 - gamma*y, i.e. z = gamma*y.

    (The nominal radius r0 is a placement parameter, :class:`TrackLayout`.)
    No flange; the flange-back position is left undefined, so place it with
    ``TrackLayout(wheel_origin=...)``.
    """
    y = np.linspace(-half_width, half_width, n)
    return Profile("wheel", y, gamma * y, name=name or f"cone gamma={gamma:g}", source="conical_wheel")


def circular_arc_wheel(radius: float, *, angle: float = 0.0, half_width: float = 0.05, n: int = 2001,
                       max_angle: float = math.radians(60.0), name: str = "") -> Profile:
    """A tread whose cross-section is a circular arc through the tape-circle point.

    Parameters
    ----------
    radius : float
        Signed transverse radius, m, Hertz convention: > 0 convex (centre above
        the tread, inside the wheel), < 0 concave (hollow tread, centre below).
        ``math.inf`` gives a cone of angle ``angle``.
    angle : float
        Tread slope angle at the tape circle, rad (tan(angle) is the local
        conicity; positive: radius decreasing towards the field side).
    half_width, n, max_angle
        Lateral extent (clipped where the tangent angle would exceed
        ``max_angle``) and number of points.

    The centre of the arc is at (y, z) = (-R sin(angle), R cos(angle)) in the
    profile frame, R the signed radius.
    """
    kappa = 0.0 if math.isinf(radius) else 1.0 / radius
    y, z = _arc(kappa, angle, -half_width, half_width, n, max_angle)
    return Profile("wheel", y, z, name=name or f"arc wheel R={radius:g}", source="circular_arc_wheel")


def circular_arc_rail(radius: float, *, angle: float = 0.0, half_width: float = 0.035, n: int = 2001,
                      max_angle: float = math.radians(60.0), name: str = "") -> Profile:
    """A rail head whose cross-section is a circular arc (crown) through its origin.

    ``radius`` > 0 convex (the usual crown, centre below at
    (R sin(angle), -R cos(angle))); ``angle`` is the slope angle at the origin
    (positive: rising towards the field side).
    """
    kappa = 0.0 if math.isinf(radius) else -1.0 / radius
    y, z = _arc(kappa, angle, -half_width, half_width, n, max_angle)
    return Profile("rail", y, z, name=name or f"arc rail R={radius:g}", source="circular_arc_rail")


def knife_edge_rail(*, name: str = "knife edge") -> Profile:
    """A knife-edge rail: the single point (0, 0), the crown radius -> 0 limit.

    The contact search treats it exactly (the wheel passes through the point);
    it has no transverse curvature (reported as inf) and no gauge face, so place
    it with ``TrackLayout(rail_origin=a)``.
    """
    return Profile("rail", np.array([0.0]), np.array([0.0]), name=name, source="knife_edge_rail", point=True)


# --------------------------------------------------------------------------------------------------
# Placement in the track cross-section
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrackLayout:
    """Where the profiles sit in the track cross-section and on the wheelset.

    Track frame: x forward, y left, z up (as in :mod:`railcore.parameters`);
    for each side s (+1 left, -1 right) the *outward* lateral coordinate is
    q = s*y. Z = 0 is the top of the rails (the highest point of the placed rail
    profile) unless ``rail_height`` is given.

    Attributes
    ----------
    gauge : float
        Track gauge, m, measured between the gauge faces at ``gauge_depth``
        below the top of the rail (EN 13848-1 / UIC: 14 mm): the gauge point of
        each rail is the first point of the gauge side of the placed (inclined)
        profile that lies ``gauge_depth`` below its highest point, heights
        measured normal to the track plane.
    gauge_depth : float
        m (0.014).
    rail_inclination : float
        Cant of the rails towards the track centre, rad (1:40 ->
        atan(1/40)). The rail profile is rotated by
        ``rail_inclination - rail.inclination``.
    flange_back_distance : float
        Distance between the backs of the two wheel flanges, m (1.360).
    r0 : float
        Nominal rolling radius: the tape-circle point (profile origin) is at
        r0 from the axle, m.
    flange_back_position : float or None
        Position of the flange back in the wheel profile frame, m; None takes
        ``wheel.flange_back``.
    rail_origin, rail_height : float or None
        Override the gauge rule: the rail profile origin is placed at q =
        rail_origin, Z = rail_height (needed for rails without a gauge face,
        e.g. knife edges and bare arcs; rail_height None then means 0).
    wheel_origin : float or None
        Override the flange-back rule: the tape-circle point is at this lateral
        distance from the wheelset centre, m.
    """

    gauge: float = 1.435
    gauge_depth: float = 0.014
    rail_inclination: float = INCLINATION_1_40
    flange_back_distance: float = 1.360
    r0: float = 0.46
    flange_back_position: float | None = None
    rail_origin: float | None = None
    rail_height: float | None = None
    wheel_origin: float | None = None


@dataclass(frozen=True, eq=False)
class PlacedWheel:
    """A wheel profile on the wheelset (the same for both sides, mirrored).

    In the wheelset frame (eta along the axle, positive outwards on each side;
    zeta perpendicular, up), the profile point u lies at
    ``eta = offset + u``, ``zeta = z_w(u) - r0``; its rolling radius is
    ``r0 - z_w(u)``. ``u_min``...``u_max`` is the part searched for contact:
    from the flange tip to the field-side end (the back of the flange cannot
    touch its own rail). A profile counts as flanged when, inwards of its lowest
    point, it gets steeper than 70 deg (the back of a flange is near vertical);
    otherwise (analytic treads) the whole profile is searched.
    """

    profile: Profile
    offset: float
    r0: float
    u_min: float
    u_max: float


@dataclass(frozen=True, eq=False)
class PlacedRail:
    """A rail profile in the track (the same for both sides, mirrored).

    The rail surface is the graph Z = Zr(q) over the outward coordinate q,
    ``spline`` (built from the rotated data points; exact when no rotation is
    needed). A profile point (v, w) of the rail frame lies at
    q = origin_q + v cos(t) - w sin(t), Z = origin_z + v sin(t) + w cos(t),
    t = ``rotation``. For a knife edge ``point`` = (q, Z) and ``spline`` is None.
    ``gauge_point`` (q, Z) is where the gauge was measured (None if overridden).
    """

    profile: Profile
    origin_q: float
    origin_z: float
    rotation: float
    q: np.ndarray | None
    Z: np.ndarray | None
    spline: object | None
    point: tuple[float, float] | None
    gauge_point: tuple[float, float] | None

    @property
    def q_min(self) -> float:
        return float(self.q[0]) if self.q is not None else self.point[0]

    @property
    def q_max(self) -> float:
        return float(self.q[-1]) if self.q is not None else self.point[0]

    def to_profile_frame(self, q, Z):
        """Track (q, Z) -> rail profile frame (v, w)."""
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        dq, dz = np.asarray(q) - self.origin_q, np.asarray(Z) - self.origin_z
        return c * dq + s * dz, -s * dq + c * dz


def place_wheel(wheel: Profile, layout: TrackLayout) -> PlacedWheel:
    """Put a wheel profile on the wheelset: flange backs ``flange_back_distance`` apart, tape circle at r0."""
    if wheel.kind != "wheel":
        raise ValueError(f"place_wheel needs a wheel profile, got a {wheel.kind}")
    if layout.wheel_origin is not None:
        offset = layout.wheel_origin
    else:
        fb = layout.flange_back_position if layout.flange_back_position is not None else wheel.flange_back
        if fb is None:
            raise CaseError(wheel.source or wheel.name, "flange_back", "the flange-back position of the wheel "
                            "profile is unknown: give flange_back (profile) or flange_back_position / "
                            "wheel_origin (layout)")
        offset = 0.5 * layout.flange_back_distance - fb
    i_tip = int(np.argmin(wheel.z))
    inner = wheel.y[: i_tip + 1]
    flanged = inner.size > 1 and float(np.max(np.abs(wheel.slope(inner)))) > math.tan(math.radians(70.0))
    u_min = wheel.flange_tip if flanged else wheel.y_min
    return PlacedWheel(profile=wheel, offset=float(offset), r0=float(layout.r0), u_min=u_min, u_max=wheel.y_max)


def place_rail(rail: Profile, layout: TrackLayout, *, resolution: float = 2.0e-5) -> PlacedRail:
    """Put a rail profile in the track: inclined, at the gauge, top of rail at Z = 0.

    The data are rotated by ``layout.rail_inclination - rail.inclination``
    (towards the track centre for positive values). If that is not zero the
    rotated points are re-interpolated as Z(q) with the profile's spline
    method, keeping the contiguous part around the rail top over which q still
    increases (the near-vertical side faces may overhang after rotation). The
    gauge point is then found on the spline (sampled every ``resolution``, then
    refined by root finding) ``gauge_depth`` below the top.
    """
    if rail.kind != "rail":
        raise ValueError(f"place_rail needs a rail profile, got a {rail.kind}")
    from scipy.optimize import brentq, minimize_scalar

    t = layout.rail_inclination - rail.inclination
    c, s = math.cos(t), math.sin(t)
    where = rail.source or rail.name
    if rail.point:
        if layout.rail_origin is None:
            raise CaseError(where, "rail_origin", "a knife-edge rail has no gauge face: give TrackLayout(rail_origin=...)")
        zq = 0.0 if layout.rail_height is None else layout.rail_height
        return PlacedRail(rail, layout.rail_origin, zq, t, None, None, None,
                          (float(layout.rail_origin), float(zq)), None)
    v, w = rail.y, rail.z
    if t == 0.0:
        q_rel, Z_rel, spl = v.copy(), w.copy(), rail._interp
    else:
        q_rel = v * c - w * s
        Z_rel = v * s + w * c
        i_top = int(np.argmax(Z_rel))
        inc = np.diff(q_rel) > 0
        lo = i_top
        while lo > 0 and inc[lo - 1]:
            lo -= 1
        hi = i_top
        while hi < len(q_rel) - 1 and inc[hi]:
            hi += 1
        q_rel, Z_rel = q_rel[lo:hi + 1], Z_rel[lo:hi + 1]
        if q_rel.size < 4:
            raise CaseError(where, "", "fewer than 4 points remain after inclining the rail")
        spl = _make_spline(q_rel, Z_rel, rail.spline, rail.lam, where)
    # top of rail and gauge point on the spline
    qq = np.arange(q_rel[0], q_rel[-1], resolution)
    zz = spl(qq)
    i_top = int(np.argmax(zz))
    lo_b, hi_b = qq[max(i_top - 1, 0)], qq[min(i_top + 1, len(qq) - 1)]
    res = minimize_scalar(lambda x: -float(spl(x)), bounds=(lo_b, hi_b), method="bounded",
                          options={"xatol": 1e-12})
    z_top = max(-float(res.fun), float(zz[i_top]))
    gauge = None
    if layout.rail_origin is not None:
        origin_q = layout.rail_origin
        origin_z = 0.0 if layout.rail_height is None else layout.rail_height
    else:
        level = z_top - layout.gauge_depth
        below = np.nonzero(zz[: i_top + 1] < level)[0]
        if below.size == 0:
            raise CaseError(where, "gauge", f"the rail profile does not reach {layout.gauge_depth * 1e3:g} mm "
                            "below its top on the gauge side: no gauge point; give TrackLayout(rail_origin=...)")
        j = int(below[-1])
        qg = brentq(lambda x: float(spl(x)) - level, qq[j], qq[j + 1], xtol=1e-14)
        origin_q = 0.5 * layout.gauge - qg
        origin_z = -z_top if layout.rail_height is None else layout.rail_height
        gauge = (0.5 * layout.gauge, origin_z + level)
    q = q_rel + origin_q
    Z = Z_rel + origin_z
    oq, oz = float(origin_q), float(origin_z)

    def spline(x, der=0, _s=spl, _oq=oq, _oz=oz):
        out = _s(np.asarray(x, dtype=float) - _oq, der)
        return out + _oz if der == 0 else out

    q.setflags(write=False)
    Z.setflags(write=False)
    return PlacedRail(rail, oq, oz, t, q, Z, spline, None, gauge)
