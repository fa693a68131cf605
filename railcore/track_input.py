"""The track input of a time simulation: the rail pose under each wheelset, for every model
(``docs/track_irregularities.md``, "The track input", eqs. T5-T9).

A :class:`TrackInput` is built once from a :class:`railcore.track_irregularity.TrackIrregularity`
by :func:`track_input`: per channel (alignment y_t, level z_t, cross level phi_t, gauge g, in
:data:`railcore.track_irregularity.CHANNELS` order) the coefficients of a cubic spline through the
samples on their even grid (periodic for a realization, not-a-knot for a measured file), eq. (T5),
times a fade-in ramp w over the first ``fade_in`` metres after ``s0``, eq. (T6), so that a run
starts on perfect track.

:func:`rail_pose` is the ONE evaluator of the rails at a distance s (values, d/ds and d2/ds2 of
the four channels). It is plain numeric code on arrays (no Python objects, no exceptions) so that
numba compiles the same function for the compiled native path
(``numba.njit(rail_pose)``), while the Python paths and the Exudyn user functions call it as it
is; :meth:`TrackInput.pose` wraps it for Python callers.

Where a wheelset is along the track, eq. (T7): wheelset j of a vehicle at time t is at

    s_j(t) = s0 + x(t) + (a_j - a_lead)

with x(t) the distance run by the vehicle reference (V t at constant speed, 0 at t = 0), a_j the
wheelset's longitudinal position in vehicle axes (+ ahead, from the assembly) and a_lead the
largest of them: the leading wheelset starts at s0, where the ramp starts, every other one behind
it on perfect track, and a trailing wheelset meets the same irregularity (a_i - a_j) / V later.
:func:`wheelset_arms` gives a_j - a_lead from the assembly; both models use it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railcore.errors import CaseError
from railcore.track_irregularity import CHANNELS, TrackIrregularity

#: Rows of :func:`rail_pose`'s output (the channels) and its columns.
ALIGNMENT, LEVEL, CROSS_LEVEL, GAUGE = range(4)
VALUE, SLOPE, CURVATURE = range(3)

# layout of TrackInput.grid (a float array, so that the compiled path takes it as it is)
_S_FIRST, _DS, _N_INT, _PERIOD, _S0, _FADE, _S_LAST = range(7)


def rail_pose(coef, grid, s, out):
    """The rail pose at distance ``s``, eqs. (T5)-(T6): fills ``out``.

    Parameters
    ----------
    coef : ndarray (4, n_int, 4)
        Per channel and grid interval, the cubic's power-form coefficients (c3, c2, c1, c0) in
        (s - s_i) (:attr:`TrackInput.coef`).
    grid : ndarray (7,)
        First grid point, step (m), number of intervals, period (m; 0 for a measured file), s0,
        fade-in length (m), last grid point (:attr:`TrackInput.grid`).
    s : float
        Distance along the track, m.
    out : ndarray (4, 3)
        Written: per channel (alignment, level, cross level, gauge) its value (m or rad), d/ds
        (1 or rad/m) and d2/ds2 (1/m or rad/m^2). Zero before s0 (perfect track); NaN beyond the
        end of a measured file (:meth:`TrackInput.check_covers` refuses such runs beforehand).
    """
    for c in range(4):
        for k in range(3):
            out[c, k] = 0.0
    fade = grid[_FADE]
    u = s - grid[_S0]
    if fade > 0.0:
        if u <= 0.0:
            return
        if u >= fade:
            w, dw, ddw = 1.0, 0.0, 0.0
        else:
            # quintic smoothstep (T6): w, w', w'' continuous, so the rails' curvature too
            t = u / fade
            w = t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
            dw = 30.0 * t * t * (1.0 - t) * (1.0 - t) / fade
            ddw = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t) / (fade * fade)
    else:
        w, dw, ddw = 1.0, 0.0, 0.0
    period = grid[_PERIOD]
    r = s - grid[_S_FIRST]
    if period > 0.0:
        r = r - period * math.floor(r / period)
    elif r < 0.0 or s > grid[_S_LAST] * (1.0 + 1e-15) + 1e-12:
        for c in range(4):
            for k in range(3):
                out[c, k] = math.nan
        return
    ds = grid[_DS]
    n_int = int(grid[_N_INT])
    i = int(math.floor(r / ds))
    if i >= n_int:
        i = n_int - 1
    if i < 0:
        i = 0
    h = r - i * ds
    for c in range(4):
        c3, c2, c1, c0 = coef[c, i, 0], coef[c, i, 1], coef[c, i, 2], coef[c, i, 3]
        f = ((c3 * h + c2) * h + c1) * h + c0
        df = (3.0 * c3 * h + 2.0 * c2) * h + c1
        ddf = 6.0 * c3 * h + 2.0 * c2
        # (w f)' = w' f + w f', (w f)'' = w'' f + 2 w' f' + w f''
        out[c, 0] = w * f
        out[c, 1] = dw * f + w * df
        out[c, 2] = ddw * f + 2.0 * dw * df + w * ddf


@dataclass(frozen=True, eq=False)
class TrackInput:
    """The rails' irregularities as splines along the track (:func:`track_input`).

    Attributes
    ----------
    coef : ndarray (4, n_int, 4)
        Cubic spline coefficients per channel (:data:`~railcore.track_irregularity.CHANNELS`
        order; zeros for a channel not given) and interval, (T5).
    grid : ndarray (7,)
        The evaluator's scalars (:func:`rail_pose`).
    source : str
        The irregularity's source (spectrum, band and seed, or file).
    channels : tuple of str
        The channels given (the others are zero).
    """

    coef: np.ndarray
    grid: np.ndarray
    source: str
    channels: tuple

    @property
    def s0(self) -> float:
        """Where the leading wheelset starts and the fade-in begins, m."""
        return float(self.grid[_S0])

    @property
    def fade_in(self) -> float:
        """Length of the fade-in ramp, m."""
        return float(self.grid[_FADE])

    @property
    def periodic(self) -> bool:
        return bool(self.grid[_PERIOD] > 0.0)

    @property
    def length(self) -> float:
        """The period of a realization, or the measured file's last distance, m."""
        return float(self.grid[_PERIOD]) if self.periodic else float(self.grid[_S_LAST])

    def pose(self, s) -> np.ndarray:
        """:func:`rail_pose` at ``s`` (m): (4, 3), or (n, 4, 3) for an array of distances."""
        s_arr = np.asarray(s, dtype=float)
        flat = np.atleast_1d(s_arr).ravel()
        out = np.empty((flat.size, 4, 3))
        for k, sk in enumerate(flat):
            rail_pose(self.coef, self.grid, float(sk), out[k])
        return out[0] if s_arr.ndim == 0 else out.reshape(s_arr.shape + (4, 3))

    def check_covers(self, s_max: float, what: str = "the run") -> None:
        """Refuse a run whose leading wheelset would pass the end of a measured file.

        Raises
        ------
        railcore.errors.CaseError
            Naming the file, its length and how far ``what`` would go (m).
        """
        if not self.periodic and not s_max <= float(self.grid[_S_LAST]):
            raise CaseError(self.source, "length", f"{what} reaches s = {s_max:.1f} m along the track, beyond "
                                                   f"the measured irregularities' {self.length:.1f} m (from "
                                                   f"s0 = {self.s0:g} m); shorten the run or start it earlier")


def _spline_coefficients(s: np.ndarray, v: np.ndarray, periodic: bool, period: float) -> np.ndarray:
    from scipy.interpolate import CubicSpline

    if periodic:
        cs = CubicSpline(np.append(s, s[0] + period), np.append(v, v[0]), bc_type="periodic")
    else:
        cs = CubicSpline(s, v, bc_type="not-a-knot")
    return np.ascontiguousarray(cs.c.T)  # (n_int, 4): c3, c2, c1, c0


def track_input(irregularity: TrackIrregularity, *, fade_in: float = 20.0, s0: float = 0.0) -> TrackInput:
    """The track input of a run on ``irregularity``, eqs. (T5)-(T6).

    Parameters
    ----------
    irregularity : TrackIrregularity
        A realization (periodic: the run may go on for any distance) or a measured file.
    fade_in : float
        Length of the ramp from perfect to irregular track after ``s0``, m (0: no ramp; the
        irregularity everywhere, a realization wrapped periodically, also behind s0).
    s0 : float
        Track distance of the leading wheelset at t = 0, m (T7).

    Raises
    ------
    railcore.errors.CaseError
        ``fade_in`` or ``s0`` not finite or negative, too few samples; a measured file whose
        start s0 lies outside it.
    """
    src = irregularity.source
    if not (isinstance(fade_in, (int, float)) and math.isfinite(fade_in) and fade_in >= 0.0):
        raise CaseError(src, "fade_in", f"expected a finite length >= 0 m, got {fade_in!r}")
    if not (isinstance(s0, (int, float)) and math.isfinite(s0)):
        raise CaseError(src, "s0", f"expected a finite distance along the track (m), got {s0!r}")
    s = np.asarray(irregularity.s, dtype=float)
    if s.size < 4:
        raise CaseError(src, "distance", f"expected at least 4 samples for the cubic splines, got {s.size}")
    periodic = bool(irregularity.periodic)
    period = irregularity.length if periodic else 0.0
    if not periodic and not s[0] <= s0 < s[-1]:
        raise CaseError(src, "s0", f"the run starts at s0 = {s0:g} m, outside the measured {s[0]:g} .. {s[-1]:g} m")
    n_int = s.size if periodic else s.size - 1
    coef = np.zeros((4, n_int, 4))
    for c, name in enumerate(CHANNELS):
        if name in irregularity.values:
            coef[c] = _spline_coefficients(s, np.asarray(irregularity.values[name], dtype=float), periodic, period)
    grid = np.array([s[0], irregularity.ds, n_int, period, s0, fade_in, s[-1]], dtype=float)
    return TrackInput(coef=coef, grid=grid, source=src, channels=tuple(c for c in CHANNELS if c in irregularity.values))


def wheelset_arms(assembly) -> np.ndarray:
    """a_j - a_lead of (T7) per wheelset (front first), m: each wheelset's distance behind the
    leading one (<= 0), from the wheelset bodies' reference x of ``assembly``
    (:class:`railcore.vehicle_assembly.VehicleAssembly`)."""
    xs = np.array([float(b.position[0]) for b in assembly.bodies if b.kind == "wheelset"])
    return xs - xs.max()


def wheelset_distance(track: TrackInput, x: float, arm: float) -> float:
    """s_j of (T7), m: ``x`` the distance run by the vehicle reference (m), ``arm`` a_j - a_lead
    (:func:`wheelset_arms`)."""
    return track.s0 + x + arm


__all__ = ["ALIGNMENT", "CROSS_LEVEL", "CURVATURE", "GAUGE", "LEVEL", "SLOPE", "TrackInput", "VALUE", "rail_pose",
           "track_input", "wheelset_arms", "wheelset_distance"]
