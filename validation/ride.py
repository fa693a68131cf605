"""Ride comfort (EN 12299) and running stability (EN 14363) of one run, formulation-neutral
(``docs/ride_quality.md``, "The assessment of a run").

:func:`assess_run` takes a time response of either model (anything with ``t`` and
``series(name)``: the native :class:`native_model.vehicle.response.VehicleResponse` or the Exudyn
:class:`exudyn_models.vehicle.VehicleResponse`) by the shared series names and computes, at one
constant speed V:

- per carbody floor point (``floor.{b1,mid,b2}.a{x,y,z}``, railcore.floor_points: above each
  bogie centre and at mid-car, on the centreline, y = 0): EN 12299's N_MV (R3) with its comfort
  scale, the maximum continuous comfort per axis, the plain and weighted r.m.s. per axis, and
  Sperling's Wz per direction (R4; the mean and the largest of the 5 s blocks);
- per wheelset (``w{j}.sum_Y``): EN 14363's normal method, the guiding-force sum band-passed to
  f0 +- 2 Hz, its sliding r.m.s. over 100 m every 10 m (R5) against (R6) from the static wheel
  force Q0 = W_j / 2;
- per bogie frame point above a wheelset (``b{k}.w{j}.ay``): the simplified method, the frame's
  lateral acceleration band-passed the same way, sliding r.m.s. against (R7) from the bogie mass
  (frame and its wheelsets);
- a verdict per criterion.

The hunting frequency f0 of the band-pass is, unless given, the peak of the Welch spectrum of the
signal between :data:`F0_RANGE` (per wheelset, and per frame point): the frequency at which the
run's lateral forces are largest, which is the hunting frequency once the vehicle hunts and the
dominant track-excited lateral frequency before (the band is then where the energy is, which is
the conservative reading). The CLI also reports the linear critical mode's frequency.

EN 12299's comfort scale and the EN 14363 windows, filter and limits are **unverified**
(docs/ride_quality.md); so are the N_MV and Wz limits used for a pass/fail verdict, which are the
project's choices (:data:`NMV_LIMIT`, :data:`WZ_LIMIT`). Every result carries the list
:data:`UNVERIFIED`, and every table prints it as a footnote.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from railcore.ride.comfort import BLOCK, continuous_comfort, mean_comfort, sperling_index
from railcore.ride.stability import (HALF_BAND, STEP, WINDOW, band_pass, bogie_acceleration_limit,
                                     guiding_force_limit, sliding_rms)
from railcore.ride.weighting import MIN_SAMPLING_RATE, weight

#: Search range of the spectral peak that sets f0, Hz: above 2.5 Hz the band f0 +- 2 Hz stays
#: above 0.5 Hz (a band-pass needs f0 > 2 Hz), and 15 Hz is above every bogie-hunting frequency of
#: the built-in vehicles (5-12 Hz at their critical speeds).
F0_RANGE = (2.5, 15.0)
#: Welch segment for the spectra, s: 0.1 Hz resolution.
WELCH_SEGMENT = 10.0
#: N_MV limit of the comfort verdict: the comfort scale's upper bound of "comfortable" (a project
#: choice; EN 12299 gives a scale, not a limit).
NMV_LIMIT = 2.0
#: Sperling Wz limit of the comfort verdict (a project choice, the classical "good" of a
#: passenger coach; unverified).
WZ_LIMIT = 2.5
#: Passenger vehicle: alpha of (R6).
ALPHA = 1.0

#: What the results rest on that could not be checked against the standards' texts.
UNVERIFIED = (
    "EN 12299 comfort scale (1/2/4/5) and the vertical weighting EN 12299 prints (Wb of ISO 2631-4 used)",
    "EN 14363 windows (100 m every 10 m), band-pass f0 +- 2 Hz (4th-order Butterworth, a choice) and "
    "limits (R6) (Sum Y)rms,lim = (alpha/2)(10 kN + 2 Q0/3), (R7) y''rms,lim = (12 - m_b/5 t)/2 m/s^2",
    f"the verdict limits N_MV < {NMV_LIMIT:g} and Wz < {WZ_LIMIT:g} (project choices)",
)


# --------------------------------------------------------------------------------------------------
# settings and results
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RideSettings:
    """Constants of an assessment.

    Attributes
    ----------
    vertical_weighting : {"Wb", "Wb_env12299"}
        EN 12299's vertical weighting (railcore.ride.weighting).
    t_skip : float
        Seconds left out at the start (the track's fade-in and the start transient), s.
    f0 : float or None
        Hunting frequency of the band-pass, Hz; None: the Welch peak of each signal in
        :data:`F0_RANGE`.
    alpha : float
        (R6)'s alpha: 1 passenger, 0.85 freight.
    nmv_limit, wz_limit : float
        Limits of the comfort verdicts.
    block : float
        EN 12299's block, s (5 s; another value is not EN 12299's N_MV: :attr:`standard` False).
    window, step : float
        EN 14363's sliding window and step, m (100 m, 10 m; likewise).
    """

    vertical_weighting: str = "Wb"
    t_skip: float = 0.0
    f0: float | None = None
    alpha: float = ALPHA
    nmv_limit: float = NMV_LIMIT
    wz_limit: float = WZ_LIMIT
    block: float = BLOCK
    window: float = WINDOW
    step: float = STEP

    @property
    def standard(self) -> bool:
        """The standards' windows (5 s blocks, 100 m every 10 m): False for a shortened check."""
        return (self.block, self.window, self.step) == (BLOCK, WINDOW, STEP)

    def __post_init__(self):
        if self.vertical_weighting not in ("Wb", "Wb_env12299"):
            raise ValueError(f"vertical weighting: got {self.vertical_weighting!r}, expected 'Wb' or 'Wb_env12299'")
        if not (math.isfinite(self.t_skip) and self.t_skip >= 0.0):
            raise ValueError(f"t_skip: got {self.t_skip!r} s, expected >= 0")
        if self.f0 is not None and not (HALF_BAND < self.f0 < 100.0):
            raise ValueError(f"f0: got {self.f0!r} Hz, expected {HALF_BAND:g} < f0 < 100 Hz (the band f0 +- "
                             f"{HALF_BAND:g} Hz must stay above 0)")
        for name in ("nmv_limit", "wz_limit", "block", "window", "step"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name}: got {v!r}, expected > 0")


@dataclass(frozen=True)
class PointComfort:
    """EN 12299 and Sperling at one floor point.

    Attributes
    ----------
    point : str
        ``"b1"``, ``"mid"``, ``"b2"``.
    position : tuple of float
        (x, y, z) in the vehicle frame, m (y the lateral offset, z the floor height above rail).
    N_MV : float
        Mean comfort, eq. (R3).
    scale : str
        The comfort scale's word for N_MV.
    a95 : tuple of float
        (a_XP95^Wd, a_YP95^Wd, a_ZP95^W), m/s^2.
    cc_max : tuple of float
        Largest continuous comfort C_C per axis (x, y, z), m/s^2.
    rms : tuple of float
        Plain r.m.s. per axis, m/s^2.
    rms_weighted : tuple of float
        Weighted r.m.s. per axis, m/s^2.
    wz_lateral, wz_vertical : tuple of float
        Sperling Wz (mean, largest) over the 5 s blocks.
    blocks : int
        Number of 5 s blocks.
    """

    point: str
    position: tuple[float, float, float]
    N_MV: float
    scale: str
    a95: tuple[float, float, float]
    cc_max: tuple[float, float, float]
    rms: tuple[float, float, float]
    rms_weighted: tuple[float, float, float]
    wz_lateral: tuple[float, float]
    wz_vertical: tuple[float, float]
    blocks: int


@dataclass(frozen=True)
class SlidingCriterion:
    """One EN 14363 sliding-r.m.s. criterion on one signal.

    Attributes
    ----------
    method : {"normal", "simplified"}
    signal : str
        The series assessed (``"w1.sum_Y"``, ``"b1.w1.ay"``).
    f0 : float
        Band-pass centre, Hz.
    f0_source : str
        ``"given"`` or ``"spectrum peak"``.
    limit : float
        N (normal) or m/s^2 (simplified).
    limit_basis : str
        What the limit comes from (Q0 or the bogie mass).
    rms_max : float
        Largest sliding r.m.s., same unit.
    s_at_max : float
        Distance run (V t from the run's start) at that window's end, m.
    unit : str
    """

    method: str
    signal: str
    f0: float
    f0_source: str
    limit: float
    limit_basis: str
    rms_max: float
    s_at_max: float
    unit: str

    @property
    def ratio(self) -> float:
        """rms_max / limit."""
        return self.rms_max / self.limit

    @property
    def passed(self) -> bool:
        return self.rms_max <= self.limit


@dataclass(frozen=True)
class RunCurves:
    """What the plots draw of one run (kept beside the assessment, written to the report).

    Attributes
    ----------
    psd_f : ndarray
        Welch frequencies, Hz (to 40 Hz).
    psd : dict of str to ndarray
        One-sided PSD of each floor acceleration (``"mid.ay"``), (m/s^2)^2/Hz.
    sliding : dict of str to (ndarray, ndarray)
        Per criterion signal: the window ends (distance run V t, m) and the sliding r.m.s.
    """

    psd_f: np.ndarray
    psd: dict
    sliding: dict

    def to_json(self) -> dict:
        return {"psd_f_hz": self.psd_f.tolist(), "psd": {k: v.tolist() for k, v in self.psd.items()},
                "sliding": {k: {"s_m": s.tolist(), "rms": r.tolist()} for k, (s, r) in self.sliding.items()}}

    @classmethod
    def from_json(cls, d: dict) -> "RunCurves":
        return cls(np.asarray(d["psd_f_hz"]), {k: np.asarray(v) for k, v in d["psd"].items()},
                   {k: (np.asarray(v["s_m"]), np.asarray(v["rms"])) for k, v in d["sliding"].items()})


@dataclass(frozen=True)
class RunAssessment:
    """Ride comfort and running stability of one run at speed V.

    Attributes
    ----------
    speed : float
        m/s.
    duration : float
        Seconds assessed (after ``t_skip``).
    comfort : tuple of PointComfort
        Per floor point (empty for a vehicle without carbody).
    normal : tuple of SlidingCriterion
        EN 14363 normal method, per wheelset.
    simplified : tuple of SlidingCriterion
        EN 14363 simplified method, per frame point.
    settings : RideSettings
    missing : tuple of str
        Series the response did not have (their criteria are not assessed).
    """

    speed: float
    duration: float
    comfort: tuple[PointComfort, ...]
    normal: tuple[SlidingCriterion, ...]
    simplified: tuple[SlidingCriterion, ...]
    settings: RideSettings
    missing: tuple[str, ...] = ()
    curves: RunCurves | None = field(default=None, repr=False, compare=False)

    @property
    def N_MV(self) -> float | None:
        """The largest N_MV of the floor points (None without carbody)."""
        return max((p.N_MV for p in self.comfort), default=None)

    @property
    def worst_ratio(self) -> float | None:
        """The largest EN 14363 ratio (sliding r.m.s. over its limit) of the normal and the
        simplified method (None when neither is assessed)."""
        return max((c.ratio for c in (*self.normal, *self.simplified)), default=None)

    @property
    def wz_max(self) -> float | None:
        """The largest block Wz of any point and direction."""
        return max((max(p.wz_lateral[1], p.wz_vertical[1]) for p in self.comfort), default=None)

    def verdicts(self) -> dict[str, str]:
        """Per criterion: "pass", "fail" or "not assessed"."""
        def word(ok):
            return "not assessed" if ok is None else ("pass" if ok else "fail")

        nmv, wz = self.N_MV, self.wz_max
        return {"comfort_N_MV": word(None if nmv is None else nmv < self.settings.nmv_limit),
                "comfort_Wz": word(None if wz is None else wz < self.settings.wz_limit),
                "stability_normal": word(all(c.passed for c in self.normal) if self.normal else None),
                "stability_simplified": word(all(c.passed for c in self.simplified) if self.simplified else None)}

    def to_json(self) -> dict:
        """A JSON-ready dict (SI units; the unverified constants listed)."""
        comfort = []
        for p in self.comfort:
            d = asdict(p)
            comfort.append(d)
        crit = [dict(asdict(c), ratio=c.ratio, passed=c.passed) for c in (*self.normal, *self.simplified)]
        return {"speed_m_s": self.speed, "duration_s": self.duration, "settings": asdict(self.settings),
                "N_MV_max": self.N_MV, "Wz_max": self.wz_max, "comfort": comfort,
                "stability": crit, "verdicts": self.verdicts(), "missing_series": list(self.missing),
                "floor_lateral_offset_m": sorted({p.position[1] for p in self.comfort}),
                "standard_windows": self.settings.standard, "unverified": list(UNVERIFIED)}

    @classmethod
    def from_json(cls, d: dict, curves: RunCurves | None = None) -> "RunAssessment":
        settings = RideSettings(**d["settings"])
        comfort = tuple(PointComfort(**{k: tuple(v) if isinstance(v, list) else v for k, v in p.items()})
                        for p in d["comfort"])
        crits = [SlidingCriterion(**{k: v for k, v in c.items() if k not in ("ratio", "passed")})
                 for c in d["stability"]]
        return cls(d["speed_m_s"], d["duration_s"], comfort, tuple(c for c in crits if c.method == "normal"),
                   tuple(c for c in crits if c.method == "simplified"), settings, tuple(d["missing_series"]),
                   curves)


# --------------------------------------------------------------------------------------------------
# the pieces
# --------------------------------------------------------------------------------------------------

def sampling_rate(t) -> float:
    """The sampling rate of an even time grid ``t`` (s), Hz.

    Raises
    ------
    ValueError
        An uneven grid (steps differing by more than 1e-6 of the step), or fewer than 2 samples.
    """
    t = np.asarray(t, float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError("the response needs at least two output times")
    dt = np.diff(t)
    if not (np.all(dt > 0.0) and np.ptp(dt) <= 1e-6 * dt.mean()):
        raise ValueError(f"the response's output times must be evenly spaced (a fixed output period); its steps "
                         f"range from {dt.min():.6g} to {dt.max():.6g} s")
    return 1.0 / float(dt.mean())


def even_grid(t) -> np.ndarray:
    """``t`` itself when it is an even grid (steps equal to 1e-6), else the even grid of its median
    step over the same span: a fixed-step integrator's output may land one step early or late
    (Exudyn writes its sensors at the first step at or after each output time), and the series are
    then interpolated onto the even grid (linear; at 500 Hz and a 0.25 ms shift the interpolation
    error is far below the weightings' band). Steps that differ by more than half the median step
    are not such a jitter: :func:`sampling_rate` refuses them."""
    t = np.asarray(t, float)
    if t.ndim != 1 or t.size < 3:
        return t
    dt = np.diff(t)
    if np.all(dt > 0.0) and np.ptp(dt) <= 1e-6 * dt.mean():
        return t
    h = float(np.median(dt))
    if not (h > 0.0 and np.all(np.abs(dt - h) <= 0.5 * h)):
        return t
    n = int(np.floor((t[-1] - t[0]) / h + 1e-9)) + 1
    return t[0] + h * np.arange(n)


def welch_psd(x, fs: float, segment: float = WELCH_SEGMENT) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Welch PSD of ``x`` (Hann, 50 % overlap, ``segment`` s or the whole record if
    shorter, mean removed); returns (f in Hz, PSD in unit^2/Hz)."""
    from scipy import signal

    x = np.asarray(x, float)
    n = min(x.size, int(round(segment * fs)))
    return signal.welch(x, fs=fs, nperseg=n, detrend="constant")


def spectral_peak(x, fs: float, band=F0_RANGE) -> float:
    """Frequency of the largest Welch PSD value of ``x`` inside ``band`` (Hz), refined by a parabola
    through the peak bin and its neighbours (the bin is 0.1 Hz wide)."""
    f, p = welch_psd(x, fs)
    inside = np.nonzero((f >= band[0]) & (f <= band[1]))[0]
    if inside.size < 3:
        raise ValueError(f"spectral peak: the record ({np.size(x) / fs:g} s) is too short to resolve "
                         f"{band[0]:g} .. {band[1]:g} Hz")
    k = int(inside[np.argmax(p[inside])])
    if 0 < k < f.size - 1 and inside[0] < k < inside[-1]:
        a, b, c = np.log(p[k - 1: k + 2] + 1e-300)
        den = a - 2 * b + c
        if den < 0.0:
            return float(f[k] + 0.5 * (a - c) / den * (f[1] - f[0]))
    return float(f[k])


def point_comfort(name: str, position, ax, ay, az, fs: float, vertical: str = "Wb",
                  block: float = BLOCK) -> PointComfort:
    """EN 12299 and Sperling at one floor point from its accelerations (m/s^2, vehicle axes, no
    gravity) sampled at ``fs`` Hz (>= :data:`railcore.ride.weighting.MIN_SAMPLING_RATE`), on
    ``block`` s blocks (EN 12299's 5 s)."""
    c = mean_comfort(ax, ay, az, fs, vertical=vertical, block=block)
    weighted = (weight(ax, fs, "Wd"), weight(ay, fs, "Wd"), weight(az, fs, vertical))
    cc = tuple(float(np.max(continuous_comfort(w, fs, step=min(1.0, block), block=block)[1])) for w in weighted)
    rms = tuple(float(np.sqrt(np.mean(np.asarray(a, float) ** 2))) for a in (ax, ay, az))
    wy, wz = sperling_index(ay, fs, "lateral", block), sperling_index(az, fs, "vertical", block)
    return PointComfort(name, tuple(float(v) for v in position), c.N_MV, c.scale, c.a95, cc, rms, c.rms,
                        (float(np.mean(wy)), float(np.max(wy))), (float(np.mean(wz)), float(np.max(wz))), c.blocks)


def sliding_criterion(method: str, signal_name: str, x, s, fs: float, limit: float, limit_basis: str, unit: str,
                      f0: float | None = None, window: float = WINDOW,
                      step: float = STEP) -> tuple[SlidingCriterion, tuple[np.ndarray, np.ndarray]]:
    """A criterion of EN 14363 (R5): ``x`` band-passed to f0 +- 2 Hz (f0 the spectral peak unless
    given), its r.m.s. over 100 m every 10 m of the distance ``s`` (m), against ``limit``.
    Returns the criterion and the curve (window ends, r.m.s.)."""
    source = "given" if f0 is not None else "spectrum peak"
    f0 = spectral_peak(x, fs) if f0 is None else float(f0)
    ends, rms = sliding_rms(band_pass(x, fs, f0), s, window, step)
    k = int(np.argmax(rms))
    return (SlidingCriterion(method, signal_name, f0, source, float(limit), limit_basis, float(rms[k]),
                             float(ends[k]), unit), (ends, rms))


def bogie_mass(vehicle, k: int) -> float:
    """Mass of bogie ``b{k}`` for (R7), kg: its frame and its wheelsets (EN 14363's m+ is the
    bogie's mass; whether the wheelsets count is not verified)."""
    b = vehicle.bogie(k)
    return b.m_b + sum(vehicle.wheelset(j).m_w for j in b.wheelsets)


# --------------------------------------------------------------------------------------------------
# the assessment of a run
# --------------------------------------------------------------------------------------------------

def _has(response, name: str) -> bool:
    try:
        response.series(name)
        return True
    except KeyError:
        return False


def assess_run(response, V: float, vehicle, settings: RideSettings = RideSettings()) -> RunAssessment:
    """Ride comfort and running stability of a constant-speed run (module docstring).

    Parameters
    ----------
    response
        A run's response: ``t`` (s, even grid at >= 400 Hz), ``series(name)`` and ``floor`` (the
        floor points, railcore.floor_points; empty without carbody).
    V : float
        The run's speed, m/s (distance s = V t).
    vehicle : railcore.vehicle.Vehicle
        For the static wheel forces and bogie masses of the limits, and which bogie carries which
        wheelset.
    settings : RideSettings

    Raises
    ------
    ValueError
        A record too short for one 5 s block or one 100 m window after ``t_skip``, or sampled
        below 400 Hz.
    """
    if not (math.isfinite(V) and V > 0.0):
        raise ValueError(f"speed: got {V!r} m/s, expected > 0")
    t_given = np.asarray(response.t, float)
    # a sample repeated at the same time (a solver's last output written twice) is dropped
    first = np.concatenate([[True], np.diff(t_given) > 0.0]) if t_given.size > 1 else np.ones(t_given.size, bool)
    if t_given.size > 3:  # and a last sample at an end time that is not on the output grid
        dt = np.diff(t_given[first])
        if dt[-1] < 0.5 * np.median(dt):
            first[np.nonzero(first)[0][-1]] = False
    t_in = t_given if first.all() else t_given[first]
    t = even_grid(t_in)
    fs = sampling_rate(t)

    def series(name):
        x = np.asarray(response.series(name), float)
        x = x if first.all() else x[first]
        return x if t is t_in else np.interp(t, t_in, x)
    if fs < MIN_SAMPLING_RATE * (1 - 1e-9):
        raise ValueError(f"the response is sampled at {fs:g} Hz; the weightings need >= {MIN_SAMPLING_RATE:g} Hz "
                         "(an output period of at most 2.5 ms)")
    keep = t >= t[0] + settings.t_skip - 1e-9 / fs
    duration = float(t[keep][-1] - t[keep][0]) if keep.sum() > 1 else 0.0
    if duration < settings.block or V * duration < settings.window:
        raise ValueError(f"a run of {duration:g} s ({V * duration:g} m) after t_skip = {settings.t_skip:g} s: "
                         f"expected at least one {settings.block:g} s block and one {settings.window:g} m window")
    s = V * t[keep]
    missing = []
    comfort = []
    psd, sliding = {}, {}
    f_psd = None
    for p in getattr(response, "floor", ()):
        names = [f"floor.{p.name}.a{a}" for a in "xyz"]
        acc = [series(n)[keep] for n in names]
        comfort.append(point_comfort(p.name, p.point, *acc, fs, settings.vertical_weighting, settings.block))
        for a, x in zip("xyz", acc):
            f_psd, psd[f"{p.name}.a{a}"] = welch_psd(x, fs)
    normal, simplified = [], []
    for j, w in enumerate(vehicle.wheelsets, start=1):
        name = f"w{j}.sum_Y"
        if not _has(response, name):
            missing.append(name)
            continue
        Q0 = 0.5 * w.W
        c, curve = sliding_criterion("normal", name, series(name)[keep], s, fs,
                                     guiding_force_limit(Q0, settings.alpha),
                                     f"Q0 = {Q0 / 1e3:.2f} kN, alpha = {settings.alpha:g}", "N", settings.f0,
                                     settings.window, settings.step)
        normal.append(c)
        sliding[name] = curve
    for j, k in enumerate(vehicle.wheelset_bogie, start=1):
        if k is None or not vehicle.bogies:
            continue
        name = f"b{k}.w{j}.ay"
        if not _has(response, name):
            missing.append(name)
            continue
        m_b = bogie_mass(vehicle, k)
        c, curve = sliding_criterion("simplified", name, series(name)[keep], s, fs,
                                     bogie_acceleration_limit(m_b), f"m_b = {m_b / 1e3:.3f} t (frame and wheelsets)",
                                     "m/s^2", settings.f0, settings.window, settings.step)
        simplified.append(c)
        sliding[name] = curve
    if f_psd is not None:
        upto = f_psd <= 40.0
        f_psd, psd = f_psd[upto], {k: v[upto] for k, v in psd.items()}
    curves = RunCurves(np.zeros(0) if f_psd is None else f_psd, psd, sliding)
    return RunAssessment(float(V), duration, tuple(comfort), tuple(normal), tuple(simplified), settings,
                         tuple(missing), curves)


# --------------------------------------------------------------------------------------------------
# a sweep over speeds
# --------------------------------------------------------------------------------------------------

def failing_speed(results, criterion: str):
    """(first failing speed, the speed where value / limit crosses 1 by linear interpolation
    between the last passing and the first failing speed of the sweep), m/s, or (None, None).

    ``results`` have ``speed``, ``assessment`` (None for a failed run) and ``failure`` (with its
    ``kind``). A run that climbed its flange fails the EN 14363 criteria (a derailment is the
    end of running stability; no crossing is interpolated towards it); it says nothing of the
    comfort criteria, nor does a numerical failure of any."""
    pts = []
    for r in sorted(results, key=lambda r: r.speed):
        if r.assessment is not None:
            ratio = criterion_ratio(r.assessment, criterion)
        elif criterion.startswith("stability") and getattr(r.failure, "kind", "") == "flange_climb":
            ratio = math.inf
        else:
            ratio = None
        if ratio is not None:
            pts.append((r.speed, ratio))
    for (v0, q0), (v1, q1) in zip([(None, None)] + pts[:-1], pts):
        if q1 > 1.0:
            if v0 is None or q0 > 1.0 or math.isinf(q1):
                return v1, None
            return v1, v0 + (1.0 - q0) * (v1 - v0) / (q1 - q0)
    return None, None


#: The criteria of the summary: key, label.
CRITERIA = (("comfort_N_MV", "EN 12299 N_MV"), ("comfort_Wz", "Sperling Wz"),
            ("stability_normal", "EN 14363 normal (Sum Y)"), ("stability_simplified", "EN 14363 simplified (frame y'')"))


def criterion_ratio(a, criterion: str) -> float | None:
    """The criterion's value over its limit (> 1 fails), or None when not assessed."""
    s = a.settings
    if criterion == "comfort_N_MV":
        return None if a.N_MV is None else a.N_MV / s.nmv_limit
    if criterion == "comfort_Wz":
        return None if a.wz_max is None else a.wz_max / s.wz_limit
    crits = a.normal if criterion == "stability_normal" else a.simplified
    return max((c.ratio for c in crits), default=None)


__all__ = ["ALPHA", "CRITERIA", "F0_RANGE", "even_grid", "NMV_LIMIT", "PointComfort", "RideSettings", "RunAssessment", "RunCurves",
           "SlidingCriterion", "UNVERIFIED", "WZ_LIMIT", "assess_run", "bogie_mass", "criterion_ratio", "failing_speed",
           "point_comfort", "sampling_rate", "sliding_criterion", "spectral_peak", "welch_psd"]
