"""Nonlinear critical speed by time simulation: bisection, ramp-down, bifurcation diagram.

Formulation-neutral: every algorithm here talks to a model only through a
:class:`Simulator` (a constant-speed run and, optionally, a linear speed ramp),
returning a :class:`History` with the time ``t`` (s), the lateral displacement
``y`` (m, or any scalar hunting coordinate) and the speed ``V(t)`` (m/s).
:func:`native_model.wheelset.nonlinear_simulator.native_simulator` adapts the native DeNOC wheelset; any other model
(Exudyn, a normal form in a test) is wrapped with :class:`CallableSimulator`.

Methods (True 2013, Vehicle System Dynamics 51(3); Polach & Kaiser 2012, ASME
J. Comput. Nonlinear Dynam., DOI 10.1115/1.4006825)
-----------------------------------------------------------------------------
* Brute-force bisection (:func:`nonlinear_critical_speed_bisection`): runs at
  fixed speeds from the same finite disturbance ``y0`` and bisects between a
  stable ``V_min`` and a hunting ``V_max`` through ``V_mid``. The answer depends on
  ``y0``: from a small disturbance it finds the linear (Hopf) speed, from a
  large one the lowest speed where a large cycle persists (the fold of a
  subcritical Hopf branch), so ``y0`` is part of the result.
* Ramp-down (:func:`nonlinear_critical_speed_ramp`): settles on a large cycle at
  ``V_start`` and decelerates linearly until the cycle collapses; the ramp rate
  is halved until the collapse speed changes by less than ``rate_tol_rel``
  (0.2 %). Collapse lags the fold (slow passage through a saddle-node: the lag
  scales as rate^(2/3)), so the reported speed is a lower estimate; the
  Richardson extrapolation with that exponent is reported alongside.
* :func:`bifurcation_diagram`: limit-cycle amplitude against speed from small
  and large disturbances, so that both attractors of a subcritical Hopf show
  between the fold and the linear critical speed.

Classification (:func:`classify`)
---------------------------------
Two consecutive windows of length ``window`` at the end of the run, each trimmed
to whole periods between its first and last upward zero crossings (when it has at
least two; this removes the ripple of the RMS of a partial period). With
``rms_1`` (earlier) and ``rms_2`` (last), ``ratio = rms_2 / rms_1``, ``A`` the
largest ``|y|`` in the last window and ``A_0`` the reference (initial) amplitude:

* ``"growing"``    : the run stopped at the simulator's amplitude limit, or
  ``ratio > 1 + ratio_tol`` (and ``A >= floor_rel A_0``);
* ``"decaying"``   : ``A < floor_rel A_0`` or ``ratio < 1 - ratio_tol``;
* ``"persisting"`` : otherwise (a limit cycle);
* ``"failed"``     : the simulator raised, or ``y`` holds a NaN/inf; reported
  with the speed and the time of failure, never as stable or unstable, and with its
  ``failure_kind``: ``"flange_climb"`` (a physical outcome: the wheel climbed its flange)
  or ``"numerical"`` (step-size collapse, non-finite state, any other integrator failure).

Defaults ``ratio_tol = 0.02`` and ``floor_rel = 0.05``. "Hunting" means
persisting or growing. Near a threshold the verdict depends on ``t_end`` (a
slowly decaying run looks persisting): the bisection finds the speed at which
the chosen ``t_end``/criterion switch verdict, which tends to the true one as
``t_end`` grows.

Resume
------
:class:`ResultStore` keeps the metrics of every finished run in a JSON file,
rewritten atomically (temporary file + ``os.replace``) after each one; runs are
keyed by kind ("constant" or "ramp"), speed(s), ``y0``, ``t_end``, window and the
simulator's model fingerprint, so an interrupted search resumes from its finished
speeds. A flange climb is stored (a physical outcome of the model, which a rerun would
repeat); numerical failures are not (a resumed run retries them). The verdict is
recomputed from the stored metrics with the current criterion.

Flange climb
------------
A simulator says that a failure is a flange climb with ``SimulationFailure(kind="flange_climb")``:

* real profiles: the contact table's lateral range ends on the flange (S1002/UIC60: the table
  ends at +-10 mm, the flange contact starts at the 6.25 mm jump, 45.9 deg at the edge), so a
  wheelset that leaves the table while the leading wheel's contact there is on the flange
  (contact angle above :data:`FLANGE_CONTACT_ANGLE`, :func:`table_flange_edges`) has climbed
  it; leaving a table whose edge is on the tread is numerical (the table is too narrow);
* cones with the dead-band flange spring: the wheel has climbed once it has moved past the
  flange clearance by the flange's lateral extent, the height over the tangent of the flange
  angle (:func:`flange_climb_limit`: S1002's nominal 28 mm at 70 deg, 10.2 mm, so 19.3 mm
  with the Cooperrider 9.1 mm clearance); the spring itself never lets go, so this is where
  the run is stopped and called a flange climb.

Progress
--------
``simulate(..., progress=callback)`` reports :class:`RunProgress` (speed, disturbance,
simulated and wall time) during a run; the searches pass their ``run_progress`` argument on.
Throttling and printing are the caller's (:class:`validation.cli_common.ProgressPrinter`).

Units: SI (m, s, m/s, Hz).
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol, Sequence, runtime_checkable

import numpy as np

__all__ = [
    "BifurcationDiagram",
    "BifurcationPoint",
    "CallableSimulator",
    "Criterion",
    "History",
    "NonlinearCriticalSpeed",
    "RampResult",
    "RampRun",
    "ResultStore",
    "RunProgress",
    "SimulationFailure",
    "Simulator",
    "Verdict",
    "bifurcation_diagram",
    "classify",
    "collapse_speed",
    "flange_climb_limit",
    "fraction_progress",
    "hopf_character",
    "hunting_frequency",
    "nonlinear_critical_speed_bisection",
    "nonlinear_critical_speed_ramp",
    "run_speed",
    "table_flange_edges",
]

VERDICTS = ("decaying", "persisting", "growing", "failed")
HUNTING = ("persisting", "growing")
#: ``Verdict.failure_kind`` of a failed run ("" for the others).
FAILURE_KINDS = ("flange_climb", "numerical")

#: Nominal flange height of S1002 (EN 13715), m, and its flange angle, rad: the flange a cone
#: model's dead-band spring stands for (:func:`flange_climb_limit`).
FLANGE_HEIGHT = 0.028
FLANGE_ANGLE = math.radians(70.0)
#: A contact with a contact angle above this is on the flange, rad. S1002/UIC60: tread and
#: flange root up to 24.3 deg, flange flank 45.9 .. 67.5 deg.
FLANGE_CONTACT_ANGLE = math.radians(30.0)

#: Exponent of the ramp lag of a saddle-node passage, lag ~ rate^(2/3).
RAMP_LAG_EXPONENT = 2.0 / 3.0


# --------------------------------------------------------------------------- model interface
@dataclass(frozen=True, eq=False)
class History:
    """Time history returned by a :class:`Simulator`.

    Attributes
    ----------
    t : ndarray (n,)
        Output times, s, increasing (each run starts at its own t = 0).
    y : ndarray (n,)
        Lateral displacement (the hunting coordinate), m.
    speed : ndarray (n,)
        Forward speed V(t), m/s (constant for a constant-speed run).
    final_state : object
        The model's state at ``t[-1]``, opaque here; passing the History as ``y0``
        continues from it.
    stopped : bool
        True when the run ended early at the simulator's amplitude limit (growth).
    stats : dict
        Solver statistics (free form, e.g. wall time, nfev).
    """

    t: np.ndarray
    y: np.ndarray
    speed: np.ndarray
    final_state: Any = None
    stopped: bool = False
    stats: dict = field(default_factory=dict)


class SimulationFailure(RuntimeError):
    """A simulator failed; ``speed`` (m/s) and ``time`` (s, None if unknown) say where, ``kind``
    what it was: ``"flange_climb"`` (physical) or ``"numerical"`` (see the module docstring)."""

    def __init__(self, message: str, speed: float | None = None, time: float | None = None, *,
                 kind: str = "numerical"):
        if kind not in FAILURE_KINDS:
            raise ValueError(f"kind: got {kind!r}, expected one of {FAILURE_KINDS}")
        super().__init__(message)
        self.speed = speed
        self.time = time
        self.kind = kind


@dataclass(frozen=True)
class RunProgress:
    """How far a run has got, as a simulator reports it to a ``progress`` callback.

    Attributes
    ----------
    speed : float
        Current speed, m/s (V(t) on a ramp).
    y0 : float or None
        The disturbance the run started from, m (None when it continues a previous run).
    t, t_end : float
        Simulated time reached and the run's length, s.
    elapsed : float
        Wall time since the run started, s.
    """

    speed: float
    y0: float | None
    t: float
    t_end: float
    elapsed: float


def fraction_progress(progress: Callable[[RunProgress], None] | None, t_end: float,
                      speed_at: Callable[[float], float], y0=None,
                      clock: Callable[[], float] = time.perf_counter) -> Callable[[float], None] | None:
    """A ``progress(fraction of t_end)`` callback for a model's integrator that reports
    :class:`RunProgress` to ``progress`` (None: None); the wall clock starts now.

    ``speed_at(t)`` is the speed at simulated time t (m/s); ``y0`` a float disturbance (m) or
    anything else (a continued history: reported as None).
    """
    if progress is None:
        return None
    start = clock()
    y0 = float(y0) if isinstance(y0, (int, float, np.floating)) else None

    def report(fraction: float) -> None:
        t = float(fraction) * t_end
        progress(RunProgress(float(speed_at(t)), y0, t, float(t_end), clock() - start))

    return report


def flange_climb_limit(flange) -> float:
    """Lateral displacement at which a wheel on the dead-band flange spring ``flange``
    (:class:`railcore.flange.FlangeContact`) has climbed its flange, m.

    The clearance plus the flange's lateral extent ``FLANGE_HEIGHT / tan(FLANGE_ANGLE)``
    (10.2 mm): the spring has no flange tip, so its own force never lets the wheel go over.
    """
    return float(flange.clearance) + FLANGE_HEIGHT / math.tan(FLANGE_ANGLE)


def table_flange_edges(table) -> tuple[bool, bool]:
    """Whether the leading wheel's contact is on its flange at each end of a contact table.

    At the low end (y_min < 0, the wheelset displaced to the right) the right wheel leads, at
    the high end the left one; "on the flange" is a contact angle above
    :data:`FLANGE_CONTACT_ANGLE`. Leaving the table at such an end is a flange climb.
    """
    return (bool(abs(float(table.delta_r[0])) > FLANGE_CONTACT_ANGLE),
            bool(abs(float(table.delta_l[-1])) > FLANGE_CONTACT_ANGLE))


@runtime_checkable
class Simulator(Protocol):
    """What the algorithms need from a model.

    ``simulate(V, y0, t_end, ramp=None)`` integrates for ``t_end`` seconds and returns a
    :class:`History`. ``y0`` is either a float (a lateral disturbance, m, from which the
    model builds its own initial state, e.g. y = y0 and everything else at rest) or a
    :class:`History` (continue from its ``final_state``). Without ``ramp`` the speed is
    ``V``; with ``ramp = (V_start, V_end)`` it varies linearly from ``V_start`` at t = 0
    to ``V_end`` at ``t_end`` (``V`` is then ``V_start``). A model without ramps raises
    ``NotImplementedError`` for it. Failures raise :class:`SimulationFailure` (or a
    ``RuntimeError``/``ArithmeticError``/``LinAlgError``, whose message may say ``t = ... s``).

    ``progress``, when given, receives :class:`RunProgress` during the run (a simulator that
    cannot report simply never calls it).

    ``fingerprint`` identifies the model and its integrator settings in a
    :class:`ResultStore`: two simulators with equal fingerprints must give the same runs.
    """

    fingerprint: str

    def simulate(self, V: float, y0, t_end: float, *, ramp: tuple[float, float] | None = None,
                 progress: Callable[[RunProgress], None] | None = None) -> History:
        ...


@dataclass(frozen=True)
class CallableSimulator:
    """A :class:`Simulator` from plain callables.

    Parameters
    ----------
    constant : callable
        ``constant(V, y0, t_end) -> History`` at constant speed ``V`` (m/s).
    ramp : callable, optional
        ``ramp(V_start, rate, y0, t_end) -> History`` with V(t) = V_start + rate t
        (rate in m/s^2, negative when decelerating). None: ramps unsupported.
    fingerprint : str
        Model fingerprint for the :class:`ResultStore`.

    Plain callables report no progress: ``progress`` is accepted and not called.
    """

    constant: Callable[..., History]
    ramp: Callable[..., History] | None = None
    fingerprint: str = ""

    def simulate(self, V, y0, t_end, *, ramp=None, progress=None):
        if ramp is None:
            return self.constant(float(V), y0, float(t_end))
        if self.ramp is None:
            raise NotImplementedError("this simulator has no speed ramp")
        V_start, V_end = map(float, ramp)
        return self.ramp(V_start, (V_end - V_start) / float(t_end), y0, float(t_end))


# --------------------------------------------------------------------------- classification
@dataclass(frozen=True)
class Criterion:
    """Thresholds of :func:`classify` (see the module docstring).

    Attributes
    ----------
    ratio_tol : float
        Decaying if rms_2/rms_1 < 1 - ratio_tol, growing if > 1 + ratio_tol (default 0.02).
    floor_rel : float
        Decaying if the last window's max |y| < floor_rel * reference amplitude (default 0.05).
    """

    ratio_tol: float = 0.02
    floor_rel: float = 0.05

    def __post_init__(self):
        if not (0.0 < self.ratio_tol < 1.0):
            raise ValueError(f"ratio_tol: got {self.ratio_tol!r}, expected 0 < value < 1")
        if not (0.0 <= self.floor_rel < 1.0):
            raise ValueError(f"floor_rel: got {self.floor_rel!r}, expected 0 <= value < 1")


@dataclass(frozen=True)
class Verdict:
    """Outcome of one constant-speed run.

    Attributes
    ----------
    speed : float
        m/s.
    verdict : str
        "decaying", "persisting", "growing" or "failed".
    rms : float
        RMS of y over the last window, m (NaN if failed).
    amplitude : float
        max |y| over the last window, m (the limit-cycle amplitude when persisting).
    frequency : float or None
        Hunting frequency from the upward zero crossings of the last two windows, Hz.
    wavelength : float or None
        speed / frequency, m.
    ratio : float
        rms_2 / rms_1 of the last two windows.
    reference : float
        Reference (initial) amplitude A_0, m.
    y0 : float or None
        The disturbance the run started from, m.
    t_end : float
        Requested duration, s; ``t_final`` the time reached.
    t_final : float
        s.
    stopped : bool
        The run ended at the simulator's amplitude limit.
    failure_time : float or None
        Time of failure, s (None when not failed, or when the simulator did not say).
    message : str
        Failure message ("" otherwise).
    cached : bool
        Taken from a :class:`ResultStore` (no new simulation).
    failure_kind : str
        "" (not failed), "flange_climb" (the wheel climbed its flange: a physical outcome) or
        "numerical" (the integration failed).
    """

    speed: float
    verdict: str
    rms: float
    amplitude: float
    frequency: float | None
    wavelength: float | None
    ratio: float
    reference: float
    y0: float | None = None
    t_end: float = float("nan")
    t_final: float = float("nan")
    stopped: bool = False
    failure_time: float | None = None
    message: str = ""
    cached: bool = False
    failure_kind: str = ""

    @property
    def hunting(self) -> bool:
        return self.verdict in HUNTING

    @property
    def failed(self) -> bool:
        return self.verdict == "failed"

    def to_dict(self) -> dict:
        return {k: _plain(v) for k, v in asdict(self).items()}


def _plain(v):
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, (tuple, list)):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def upward_crossings(t, y) -> np.ndarray:
    """Times of the upward zero crossings of y(t), linearly interpolated, s."""
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    k = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    return t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])


def hunting_frequency(t, y) -> float | None:
    """Mean frequency from the upward zero crossings, Hz (None with fewer than two)."""
    tc = upward_crossings(t, y)
    if tc.size < 2:
        return None
    return float((tc.size - 1) / (tc[-1] - tc[0]))


def _whole_periods(t, y):
    """The samples between the first and last upward zero crossing (if two or more)."""
    k = np.nonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))[0]
    if k.size >= 2:
        return t[k[0] + 1:k[-1] + 1], y[k[0] + 1:k[-1] + 1]
    return t, y


def _rms(t, y) -> float:
    t, y = _whole_periods(t, y)
    if y.size < 2 or t[-1] <= t[0]:
        return float(np.sqrt(np.mean(y ** 2))) if y.size else float("nan")
    return float(np.sqrt(np.trapezoid(y ** 2, t) / (t[-1] - t[0])))


@dataclass(frozen=True)
class WindowMetrics:
    """What :func:`classify` measures on a history (and the store keeps)."""

    rms_1: float
    rms_2: float
    amplitude: float
    reference: float
    frequency: float | None
    t_final: float
    stopped: bool
    speed: float


def window_metrics(history: History, window: float, reference: float | None = None) -> WindowMetrics:
    """RMS of the last two windows, amplitude of the last, frequency, reference amplitude.

    ``reference`` defaults to max |y| over the first window of the run.
    Raises ValueError if the run (not stopped early) is shorter than two windows.
    """
    t = np.asarray(history.t, float)
    y = np.asarray(history.y, float)
    if window <= 0.0:
        raise ValueError(f"window: got {window!r} s, expected > 0")
    t_final = float(t[-1])
    if reference is None:
        reference = float(np.max(np.abs(y[t <= t[0] + window])))
    if t_final - t[0] < 2.0 * window - 1e-12 and not history.stopped:
        raise ValueError(f"the run lasted {t_final - t[0]:g} s, shorter than two windows of {window:g} s")
    last = t >= t_final - window
    prev = (t >= t_final - 2.0 * window) & (t <= t_final - window)
    speed = np.asarray(history.speed, float)
    return WindowMetrics(
        rms_1=_rms(t[prev], y[prev]) if prev.sum() >= 2 else float("nan"),
        rms_2=_rms(t[last], y[last]),
        amplitude=float(np.max(np.abs(y[last]))),
        reference=float(reference),
        frequency=hunting_frequency(t[prev | last], y[prev | last]),
        t_final=t_final,
        stopped=bool(history.stopped),
        speed=float(speed[-1]) if speed.ndim else float(speed),
    )


def verdict_of(m: WindowMetrics, criterion: Criterion = Criterion()) -> str:
    """The verdict from the metrics (rules in the module docstring)."""
    if m.stopped:
        return "growing"
    if m.amplitude < criterion.floor_rel * m.reference:
        return "decaying"
    ratio = m.rms_2 / m.rms_1 if m.rms_1 > 0.0 else float("inf")
    if ratio > 1.0 + criterion.ratio_tol:
        return "growing"
    if ratio < 1.0 - criterion.ratio_tol:
        return "decaying"
    return "persisting"


def _verdict_from_metrics(m: WindowMetrics, criterion, V, y0, t_end, cached=False) -> Verdict:
    f = m.frequency
    return Verdict(speed=float(V), verdict=verdict_of(m, criterion), rms=m.rms_2, amplitude=m.amplitude,
                   frequency=f, wavelength=None if not f else float(V) / f,
                   ratio=m.rms_2 / m.rms_1 if m.rms_1 > 0 else float("inf"), reference=m.reference,
                   y0=None if y0 is None else float(y0), t_end=float(t_end), t_final=m.t_final,
                   stopped=m.stopped, cached=cached)


def _failed(V, y0, t_end, time_, message, kind="numerical", cached=False) -> Verdict:
    nan = float("nan")
    return Verdict(speed=float(V), verdict="failed", rms=nan, amplitude=nan, frequency=None, wavelength=None,
                   ratio=nan, reference=nan, y0=None if y0 is None else float(y0), t_end=float(t_end),
                   t_final=nan if time_ is None else float(time_), failure_time=time_, message=message,
                   cached=cached, failure_kind=kind)


def _nonfinite_time(history: History) -> float | None:
    bad = ~np.isfinite(np.asarray(history.y, float))
    return float(np.asarray(history.t)[np.argmax(bad)]) if bad.any() else None


def classify(history: History, window: float, criterion: Criterion = Criterion(), *,
             reference: float | None = None, y0: float | None = None) -> Verdict:
    """Classify a constant-speed history as decaying, persisting, growing or failed.

    Parameters
    ----------
    history : History
    window : float
        Window length, s (several hunting periods).
    criterion : Criterion
    reference : float, optional
        Reference amplitude A_0, m (default ``|y0|`` if given, else max |y| over the first window).
    y0 : float, optional
        The disturbance the run started from, m (recorded in the verdict).

    Returns
    -------
    Verdict
        "failed" (with the time of the first NaN/inf) if y is not finite.
    """
    V = float(np.asarray(history.speed, float).reshape(-1)[-1])
    t_end = float(history.t[-1])
    bad = _nonfinite_time(history)
    if bad is not None:
        return _failed(V, y0, t_end, bad, f"non-finite y at t = {bad:g} s")
    if reference is None and y0 is not None:
        reference = abs(float(y0))
    m = window_metrics(history, window, reference)
    return _verdict_from_metrics(m, criterion, V, y0, t_end)


# --------------------------------------------------------------------------- store
class ResultStore:
    """JSON file of finished runs, rewritten atomically after each one.

    Format: ``{"format": "railhunt-nonlinear-store", "version": 1, "entries": {key: record}}``
    with ``key = "<kind>|V=<V>|y0=<y0>|t_end=<t_end>|window=<window>|<extra>|model=<fingerprint>"``
    (floats written with ``repr``, exact) and ``record`` the run's metrics. A missing file is
    an empty store; an unreadable or foreign one raises ValueError (never silently replaced).
    """

    FORMAT = "railhunt-nonlinear-store"
    VERSION = 1

    def __init__(self, path):
        self.path = Path(path)
        self.entries: dict[str, dict] = {}
        if self.path.exists():
            try:
                data = json.loads(self.path.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise ValueError(f"{self.path}: not a readable result store ({exc})") from None
            if not isinstance(data, dict) or data.get("format") != self.FORMAT or data.get("version") != self.VERSION:
                raise ValueError(f"{self.path}: not a {self.FORMAT} version {self.VERSION} file")
            self.entries = dict(data.get("entries", {}))

    @staticmethod
    def key(kind: str, V, y0, t_end, window, fingerprint: str, extra: str = "") -> str:
        V = "/".join(repr(float(v)) for v in V) if isinstance(V, (tuple, list)) else repr(float(V))
        return (f"{kind}|V={V}|y0={repr(float(y0))}|t_end={repr(float(t_end))}|window={repr(float(window))}"
                f"|{extra}|model={fingerprint}")

    def get(self, key: str) -> dict | None:
        return self.entries.get(key)

    def put(self, key: str, record: dict) -> None:
        self.entries[key] = _plain(record)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps({"format": self.FORMAT, "version": self.VERSION, "entries": self.entries}, indent=1)
        fd, tmp = tempfile.mkstemp(prefix=self.path.name + ".", suffix=".tmp", dir=self.path.parent)
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, self.path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    def __len__(self) -> int:
        return len(self.entries)


def _metrics_record(m: WindowMetrics) -> dict:
    return asdict(m)


def _metrics_from_record(r: dict) -> WindowMetrics:
    nan = float("nan")
    return WindowMetrics(rms_1=nan if r["rms_1"] is None else r["rms_1"], rms_2=nan if r["rms_2"] is None else r["rms_2"],
                         amplitude=r["amplitude"], reference=r["reference"], frequency=r["frequency"],
                         t_final=r["t_final"], stopped=r["stopped"], speed=r["speed"])


# --------------------------------------------------------------------------- one speed
_TIME_IN_MESSAGE = re.compile(r"\bt = ([-+0-9.eE]+) s")
#: Exceptions of a simulator reported as "failed" (others, e.g. TypeError, are bugs and propagate).
FAILURES = (SimulationFailure, RuntimeError, ArithmeticError, np.linalg.LinAlgError)


def _failure_time(exc) -> float | None:
    t = getattr(exc, "time", None)
    if t is not None:
        return float(t)
    m = _TIME_IN_MESSAGE.search(str(exc))
    return float(m.group(1)) if m else None


def _failure_kind(exc) -> str:
    """"flange_climb" when the simulator said so, else "numerical"."""
    kind = getattr(exc, "kind", "")
    return kind if kind in FAILURE_KINDS else "numerical"


def _failure_record(v: Verdict) -> dict:
    return {"failed": {"failure_kind": v.failure_kind, "failure_time": v.failure_time, "message": v.message}}


def _simulate(sim, V, y0, t_end, ramp=None, progress=None):
    # simulators written before progress reporting take no ``progress`` keyword
    if progress is None:
        return sim.simulate(V, y0, t_end) if ramp is None else sim.simulate(V, y0, t_end, ramp=ramp)
    return sim.simulate(V, y0, t_end, ramp=ramp, progress=progress)


def run_speed(sim: Simulator, V: float, y0: float, t_end: float, window: float,
              criterion: Criterion = Criterion(), store: ResultStore | None = None,
              run_progress: Callable[[RunProgress], None] | None = None) -> Verdict:
    """One constant-speed run from the disturbance ``y0`` (m), classified; resumable.

    The reference amplitude is ``|y0|``. A failure (an exception in :data:`FAILURES`,
    or a NaN/inf in y) gives a "failed" verdict with the speed, the time and its
    ``failure_kind``; a flange climb is stored, a numerical failure is not (a resumed
    search retries it). ``run_progress`` is passed to the simulator as ``progress``.
    """
    key = ResultStore.key("constant", V, y0, t_end, window, sim.fingerprint)
    if store is not None and (rec := store.get(key)) is not None:
        if "failed" in rec:
            f = rec["failed"]
            return _failed(V, y0, t_end, f.get("failure_time"), f.get("message", ""),
                           f.get("failure_kind") or "numerical", cached=True)
        return _verdict_from_metrics(_metrics_from_record(rec), criterion, V, y0, t_end, cached=True)
    try:
        h = _simulate(sim, V, y0, t_end, progress=run_progress)
    except FAILURES as exc:
        v = _failed(V, y0, t_end, _failure_time(exc), f"{type(exc).__name__}: {exc}", _failure_kind(exc))
        if store is not None and v.failure_kind == "flange_climb":
            store.put(key, _failure_record(v))
        return v
    bad = _nonfinite_time(h)
    if bad is not None:
        return _failed(V, y0, t_end, bad, f"non-finite y at t = {bad:g} s")
    m = window_metrics(h, window, abs(float(y0)))
    if store is not None:
        store.put(key, _metrics_record(m))
    return _verdict_from_metrics(m, criterion, V, y0, t_end)


def failure_reason(message: str) -> str:
    """The reason of a failure message, without the exception name and the "... failed at V =
    ..., t = ... s:" preamble that the verdict's own fields already give."""
    text = re.sub(r"^\w+: ", "", message)
    m = re.search(r"\bt = [-+0-9.eE]+ s(?: \(of [^)]*\))?: ", text)
    return text[m.end():] if m else text


def describe_failure(v: Verdict) -> str:
    """One line for a failed run: "flange climb at V = ... m/s from y0 = ... mm (t = ... s: reason)"."""
    what = "flange climb" if v.failure_kind == "flange_climb" else "numerical failure"
    y0 = "" if v.y0 is None else f" from y0 = {v.y0 * 1e3:g} mm"
    when = "time unknown" if v.failure_time is None else f"t = {v.failure_time:.4g} s"
    return f"{what} at V = {v.speed:.4f} m/s{y0} ({when}: {failure_reason(v.message)})"


def _describe(v: Verdict) -> str:
    if v.verdict == "failed":
        return f"FAILED: {describe_failure(v)}{' [stored]' if v.cached else ''}"
    f = "-" if v.frequency is None else f"{v.frequency:.3f} Hz"
    return (f"V = {v.speed:.4f} m/s, y0 = {v.y0:g} m: {v.verdict} (amplitude {v.amplitude:.4g} m, "
            f"rms ratio {v.ratio:.4f}, f {f}){' [stored]' if v.cached else ''}")


# --------------------------------------------------------------------------- bisection
@dataclass(frozen=True)
class NonlinearCriticalSpeed:
    """Result of :func:`nonlinear_critical_speed_bisection`.

    Attributes
    ----------
    speed : float or None
        Midpoint of the final bracket, m/s (None unless status is "converged" or "max_speeds").
    bracket : (float, float)
        Highest stable and lowest hunting speed run, m/s.
    status : str
        "converged" (bracket width <= tol_rel * speed), "max_speeds" (budget used first),
        "hunting_at_V_min", "stable_at_V_max" or "failed" (a run failed; see ``verdicts``).
    verdicts : tuple of Verdict
        Every run, in the order run.
    y0 : float
        Disturbance amplitude, m (the result depends on it).
    t_end, window : float
        Run length and classification window, s.
    criterion : Criterion
    tol_rel : float
    method : str
        "bisection".
    n_simulations : int
        New simulations run (the rest came from the store).
    """

    speed: float | None
    bracket: tuple[float, float]
    status: str
    verdicts: tuple[Verdict, ...]
    y0: float
    t_end: float
    window: float
    criterion: Criterion
    tol_rel: float
    method: str = "bisection"
    n_simulations: int = 0

    @property
    def converged(self) -> bool:
        """The bracket closed to ``tol_rel`` (status "converged")."""
        return self.status == "converged"

    @property
    def failure_kind(self) -> str:
        """The ``failure_kind`` of the run that stopped the search ("" unless status is "failed")."""
        # the search stops at the run that failed numerically: the last one
        return self.verdicts[-1].failure_kind if self.status == "failed" and self.verdicts else ""

    def to_dict(self) -> dict:
        return {"method": self.method, "status": self.status, "converged": self.converged,
                "failure_kind": self.failure_kind, "speed_m_s": _plain(self.speed),
                "bracket_m_s": _plain(list(self.bracket)), "y0_m": self.y0, "t_end_s": self.t_end,
                "window_s": self.window, "criterion": asdict(self.criterion), "tol_rel": self.tol_rel,
                "n_simulations": self.n_simulations, "verdicts": [v.to_dict() for v in self.verdicts]}


def nonlinear_critical_speed_bisection(sim: Simulator, V_min: float, V_max: float, y0: float, t_end: float,
                                       *, window: float | None = None, tol_rel: float = 5e-3,
                                       max_speeds: int = 12, criterion: Criterion = Criterion(),
                                       store: ResultStore | None = None,
                                       progress: Callable[[str], None] | None = None,
                                       run_progress: Callable[[RunProgress], None] | None = None
                                       ) -> NonlinearCriticalSpeed:
    """Lowest speed at which a run from the disturbance ``y0`` keeps hunting, by bisection.

    Runs ``V_min`` (must be stable) and ``V_max`` (must hunt), then ``V_mid`` of the
    bracket until its width is at most ``tol_rel * V_mid`` or ``max_speeds`` runs are
    used (10 bisections after the two ends: (V_max - V_min) / 1024). A run that climbs the
    flange counts as not decaying (it is listed among the verdicts with its
    ``failure_kind``); a numerical failure stops the search with status "failed".

    Parameters
    ----------
    sim : Simulator
    V_min, V_max : float
        m/s, 0 < V_min < V_max.
    y0 : float
        Initial lateral disturbance, m.
    t_end : float
        Run length, s.
    window : float, optional
        Classification window, s (default t_end / 5).
    tol_rel : float
        Relative bracket width to stop at (default 0.5 %).
    max_speeds : int
        Largest number of runs (default 12, >= 2).
    criterion : Criterion
    store : ResultStore, optional
        Resume from / record finished runs.
    progress : callable, optional
        Receives one line per finished speed.
    run_progress : callable, optional
        Receives :class:`RunProgress` during each run (passed to the simulator).
    """
    if not (0.0 < V_min < V_max) or not math.isfinite(V_max):
        raise ValueError(f"speed range: got V_min = {V_min!r}, V_max = {V_max!r}, expected 0 < V_min < V_max")
    if max_speeds < 2:
        raise ValueError(f"max_speeds: got {max_speeds!r}, expected >= 2")
    if not tol_rel > 0.0:
        raise ValueError(f"tol_rel: got {tol_rel!r}, expected > 0")
    window = t_end / 5.0 if window is None else float(window)
    verdicts: list[Verdict] = []
    new = 0

    def run(V):
        nonlocal new
        v = run_speed(sim, V, y0, t_end, window, criterion, store, run_progress)
        new += not v.cached
        verdicts.append(v)
        if progress is not None:
            progress(f"bisection [{len(verdicts)}/{max_speeds}] {_describe(v)}")
        return v

    def result(status, lo, hi):
        speed = 0.5 * (lo + hi) if status in ("converged", "max_speeds") else None
        return NonlinearCriticalSpeed(speed=speed, bracket=(lo, hi), status=status, verdicts=tuple(verdicts),
                                      y0=float(y0), t_end=float(t_end), window=window, criterion=criterion,
                                      tol_rel=float(tol_rel), n_simulations=new)

    # A flange climb is a physical outcome on the unstable side: the disturbance grew until the
    # wheel left the tread, so the run did not decay and the speed is above V_nl. Only a
    # numerical failure leaves the speed unclassified and stops the search.
    def numerical(v):
        return v.failed and v.failure_kind != "flange_climb"

    def unstable(v):
        return v.hunting or v.failure_kind == "flange_climb"

    lo, hi = float(V_min), float(V_max)
    v = run(lo)
    if numerical(v):
        return result("failed", lo, hi)
    if unstable(v):
        return result("hunting_at_V_min", lo, hi)
    v = run(hi)
    if numerical(v):
        return result("failed", lo, hi)
    if not unstable(v):
        return result("stable_at_V_max", lo, hi)
    while hi - lo > tol_rel * 0.5 * (lo + hi):
        if len(verdicts) >= max_speeds:
            return result("max_speeds", lo, hi)
        mid = 0.5 * (lo + hi)
        v = run(mid)
        if numerical(v):
            return result("failed", lo, hi)
        if unstable(v):
            hi = mid
        else:
            lo = mid
    return result("converged", lo, hi)


# --------------------------------------------------------------------------- ramp
def envelope_peaks(t, y) -> tuple[np.ndarray, np.ndarray]:
    """Times and values of the local maxima of |y| (one per half cycle of an oscillation)."""
    a = np.abs(np.asarray(y, float))
    t = np.asarray(t, float)
    k = np.nonzero((a[1:-1] >= a[:-2]) & (a[1:-1] > a[2:]))[0] + 1
    return t[k], a[k]


def collapse_speed(history: History, window: float, fraction: float = 0.5) -> tuple[str, float | None, float | None, float]:
    """Speed at which the cycle of a ramp history collapses.

    The reference amplitude ``A_ref`` is the largest envelope peak (local maximum of |y|)
    in the first ``window`` of the ramp. The collapse time is the first time after that
    window at which the envelope falls below ``fraction * A_ref``, interpolated linearly
    between the last peak above and the first peak below; the collapse speed is V there.

    Returns
    -------
    (status, speed, time, A_ref)
        status "collapsed", "no_collapse" (still above at the end) or "no_cycle" (no
        oscillation, or already below in the first window).
    """
    t = np.asarray(history.t, float)
    V = np.asarray(history.speed, float) * np.ones_like(t)
    tp, ap = envelope_peaks(t, history.y)
    first = tp <= t[0] + window
    if not first.any() or ap[first].max() <= 0.0:
        return "no_cycle", None, None, 0.0
    A_ref = float(ap[first].max())
    later = np.nonzero(~first)[0]
    below = later[ap[later] < fraction * A_ref]
    if below.size == 0:
        return "no_collapse", None, None, A_ref
    k = below[0]
    if k == 0 or (first[k - 1] and ap[k - 1] < fraction * A_ref):
        return "no_cycle", None, None, A_ref
    a0, a1 = ap[k - 1], ap[k]
    s = (a0 - fraction * A_ref) / (a0 - a1)
    tc = float(tp[k - 1] + s * (tp[k] - tp[k - 1]))
    return "collapsed", float(np.interp(tc, t, V)), tc, A_ref


@dataclass(frozen=True)
class RampRun:
    """One ramp: rate (m/s^2, > 0 for a deceleration), speeds, collapse status and speed."""

    rate: float
    V_start: float
    V_end: float
    status: str
    collapse_speed: float | None
    collapse_time: float | None
    reference_amplitude: float
    cached: bool = False
    message: str = ""
    #: "" or, for a failed ramp, "flange_climb" / "numerical" (as ``Verdict.failure_kind``)
    failure_kind: str = ""


@dataclass(frozen=True)
class RampResult:
    """Result of :func:`nonlinear_critical_speed_ramp`.

    Attributes
    ----------
    speed : float or None
        Collapse speed of the slowest ramp, m/s (a lower estimate: collapse lags the fold).
    extrapolated : float or None
        Richardson extrapolation of the last two collapse speeds to rate 0 with
        lag ~ rate^(2/3): V_2 + (V_2 - V_1) / (2^(2/3) - 1).
    status : str
        "converged" (last change < rate_tol_rel), "max_halvings", "failed", "no_cycle" (no
        cycle at V_start) or "no_collapse" (the ramp reached V_end still hunting).
    runs : tuple of RampRun
    settle : Verdict or None
        Classification of the settling run at V_start.
    y0, V_start, t_settle, window, fraction, rate_tol_rel : float
    method : str
        "ramp".
    n_simulations : int
    """

    speed: float | None
    extrapolated: float | None
    status: str
    runs: tuple[RampRun, ...]
    settle: Verdict | None
    y0: float
    V_start: float
    t_settle: float
    window: float
    fraction: float
    rate_tol_rel: float
    method: str = "ramp"
    n_simulations: int = 0

    @property
    def converged(self) -> bool:
        """Two successive collapse speeds agreed to ``rate_tol_rel`` (status "converged")."""
        return self.status == "converged"

    @property
    def failure_kind(self) -> str:
        """The ``failure_kind`` of the failed settling run or ramp ("" unless status is "failed")."""
        if self.status != "failed":
            return ""
        if self.settle is not None and self.settle.failed:
            return self.settle.failure_kind
        return next((r.failure_kind for r in self.runs if r.status == "failed"), "") or "numerical"

    def to_dict(self) -> dict:
        return {"method": self.method, "status": self.status, "converged": self.converged,
                "failure_kind": self.failure_kind, "speed_m_s": _plain(self.speed),
                "extrapolated_m_s": _plain(self.extrapolated), "y0_m": self.y0, "V_start_m_s": self.V_start,
                "t_settle_s": self.t_settle, "window_s": self.window, "collapse_fraction": self.fraction,
                "rate_tol_rel": self.rate_tol_rel, "n_simulations": self.n_simulations,
                "settle": None if self.settle is None else self.settle.to_dict(),
                "runs": [_plain(asdict(r)) for r in self.runs]}


def nonlinear_critical_speed_ramp(sim: Simulator, V_start: float, y0: float, rate0: float, *,
                                  V_end: float, t_settle: float, window: float, fraction: float = 0.5,
                                  rate_tol_rel: float = 2e-3, max_halvings: int = 8,
                                  criterion: Criterion = Criterion(), store: ResultStore | None = None,
                                  progress: Callable[[str], None] | None = None,
                                  run_progress: Callable[[RunProgress], None] | None = None) -> RampResult:
    """Collapse speed of a large hunting cycle under a slow deceleration.

    Settles for ``t_settle`` at ``V_start`` from ``y0`` (must hunt), then ramps the speed
    down linearly at ``rate0`` (m/s^2, > 0) from that state to ``V_end`` and detects the
    collapse with :func:`collapse_speed` (envelope below ``fraction`` of its value at the
    ramp start). The rate is halved until two successive collapse speeds differ by less
    than ``rate_tol_rel`` (0.2 %) of the latter. After the first collapse each ramp ends
    at the previous collapse speed minus 10 % of the distance from ``V_start`` (a slower
    ramp collapses closer to the fold, i.e. earlier), or at ``V_end``.

    ``fraction`` must lie below the ratio of the cycle amplitude at the fold to that at
    ``V_start`` (else the branch's own shrinking reads as a collapse). ``run_progress``
    receives :class:`RunProgress` during the settling run and each ramp.
    """
    if not rate0 > 0.0:
        raise ValueError(f"rate0: got {rate0!r}, expected > 0 (a deceleration, m/s^2)")
    if max_halvings < 1:
        raise ValueError(f"max_halvings: got {max_halvings!r}, expected >= 1")
    if not (0.0 < V_end < V_start):
        raise ValueError(f"expected 0 < V_end < V_start, got {V_end!r}, {V_start!r}")
    new = 0
    settle_hist: list[History] = []
    settle_verdict = None

    def settled():
        nonlocal new, settle_verdict
        if not settle_hist:
            h = _simulate(sim, V_start, y0, t_settle, progress=run_progress)
            new += 1
            settle_hist.append(h)
            settle_verdict = classify(h, window, criterion, y0=y0)
            if progress is not None:
                progress(f"ramp settle {_describe(settle_verdict)}")
        return settle_hist[0]

    def result(status, runs, speed=None, extrapolated=None):
        return RampResult(speed=speed, extrapolated=extrapolated, status=status, runs=tuple(runs),
                          settle=settle_verdict, y0=float(y0), V_start=float(V_start), t_settle=float(t_settle),
                          window=float(window), fraction=float(fraction), rate_tol_rel=float(rate_tol_rel),
                          n_simulations=new)

    runs: list[RampRun] = []
    rate, stop = float(rate0), float(V_end)
    for _ in range(max_halvings + 1):
        t_ramp = (V_start - stop) / rate
        key = ResultStore.key("ramp", (V_start, stop), y0, t_ramp, window, sim.fingerprint,
                              extra=f"t_settle={t_settle!r}|fraction={fraction!r}")
        rec = None if store is None else store.get(key)
        if rec is not None:
            run = RampRun(**{**rec, "cached": True})
        else:
            try:
                s = settled()
                if settle_verdict.verdict == "failed":
                    return result("failed", runs)
                if settle_verdict.verdict not in HUNTING:
                    return result("no_cycle", runs)
                h = _simulate(sim, V_start, s, t_ramp, ramp=(V_start, stop), progress=run_progress)
                new += 1
            except FAILURES as exc:
                runs.append(RampRun(rate, V_start, stop, "failed", None, _failure_time(exc), float("nan"),
                                    message=f"{type(exc).__name__}: {exc}",
                                    failure_kind=_failure_kind(exc)))
                if progress is not None:
                    kind = "flange climb" if runs[-1].failure_kind == "flange_climb" else "numerical failure"
                    progress(f"ramp rate {rate:g} m/s^2: FAILED, {kind} ({failure_reason(runs[-1].message)})")
                return result("failed", runs)
            bad = _nonfinite_time(h)
            if bad is not None:
                runs.append(RampRun(rate, V_start, stop, "failed", float(np.interp(bad, h.t, h.speed)), bad,
                                    float("nan"), message=f"non-finite y at t = {bad:g} s", failure_kind="numerical"))
                return result("failed", runs)
            status, Vc, tc, A_ref = collapse_speed(h, window, fraction)
            run = RampRun(rate, float(V_start), stop, status, Vc, tc, A_ref)
            if store is not None:
                store.put(key, asdict(run))
        runs.append(run)
        if progress is not None:
            vc = "-" if run.collapse_speed is None else f"{run.collapse_speed:.4f} m/s"
            progress(f"ramp rate {rate:g} m/s^2 ({V_start:g} -> {stop:g} m/s): {run.status}, collapse at {vc}"
                     f"{' [stored]' if run.cached else ''}")
        if run.status != "collapsed":
            return result(run.status, runs)
        done = [r.collapse_speed for r in runs]
        if len(done) >= 2:
            v1, v2 = done[-2], done[-1]
            extrap = v2 + (v2 - v1) / (2.0 ** RAMP_LAG_EXPONENT - 1.0)
            if abs(v2 - v1) < rate_tol_rel * abs(v2):
                return result("converged", runs, v2, extrap)
        rate *= 0.5
        stop = max(float(V_end), run.collapse_speed - 0.1 * (V_start - run.collapse_speed))
    v1, v2 = runs[-2].collapse_speed, runs[-1].collapse_speed
    return result("max_halvings", runs, v2, v2 + (v2 - v1) / (2.0 ** RAMP_LAG_EXPONENT - 1.0))


# --------------------------------------------------------------------------- bifurcation diagram
@dataclass(frozen=True)
class BifurcationPoint:
    """One run of the diagram: its verdict (amplitude = max |y| over the last window)."""

    speed: float
    y0: float
    verdict: Verdict

    @property
    def amplitude(self) -> float:
        return self.verdict.amplitude


@dataclass(frozen=True)
class BifurcationDiagram:
    """Limit-cycle amplitude against speed from several initial disturbances."""

    points: tuple[BifurcationPoint, ...]
    speeds: tuple[float, ...]
    y0s: tuple[float, ...]
    t_end: float
    window: float
    criterion: Criterion
    n_simulations: int = 0

    def branch(self, y0: float) -> tuple[BifurcationPoint, ...]:
        """The points started from ``y0``, in speed order."""
        return tuple(sorted((p for p in self.points if p.y0 == y0), key=lambda p: p.speed))

    @property
    def failures(self) -> tuple[BifurcationPoint, ...]:
        """The failed runs (each with its ``verdict.failure_kind``)."""
        return tuple(p for p in self.points if p.verdict.failed)

    def to_dict(self) -> dict:
        return {"t_end_s": self.t_end, "window_s": self.window, "criterion": asdict(self.criterion),
                "speeds_m_s": list(self.speeds), "y0s_m": list(self.y0s), "n_simulations": self.n_simulations,
                "points": [{"speed_m_s": p.speed, "y0_m": p.y0, **p.verdict.to_dict()} for p in self.points]}


def bifurcation_diagram(sim: Simulator, speeds: Sequence[float], y0s: Sequence[float], t_end: float, *,
                        window: float | None = None, criterion: Criterion = Criterion(),
                        store: ResultStore | None = None,
                        progress: Callable[[str], None] | None = None,
                        run_progress: Callable[[RunProgress], None] | None = None) -> BifurcationDiagram:
    """Runs at every speed from every disturbance in ``y0s`` (e.g. a small and a large one).

    From a small disturbance the runs follow the stable centred run and, beyond the
    linear critical speed, the cycle it grows into; from a large one the large cycle
    down to the fold. Hunting frequency and wavelength come from the zero crossings
    of the last two windows. Failed runs are kept as "failed" points (:attr:`BifurcationDiagram.failures`).
    ``run_progress`` receives :class:`RunProgress` during each run.
    """
    window = t_end / 5.0 if window is None else float(window)
    points, new = [], 0
    total = len(speeds) * len(y0s)
    for y0 in y0s:
        for V in speeds:
            v = run_speed(sim, V, y0, t_end, window, criterion, store, run_progress)
            new += not v.cached
            points.append(BifurcationPoint(float(V), float(y0), v))
            if progress is not None:
                progress(f"bifurcation [{len(points)}/{total}] {_describe(v)}")
    return BifurcationDiagram(points=tuple(points), speeds=tuple(float(v) for v in speeds),
                              y0s=tuple(float(y) for y in y0s), t_end=float(t_end), window=window,
                              criterion=criterion, n_simulations=new)


def hopf_character(diagram: BifurcationDiagram, V_lin: float | None) -> str:
    """"subcritical", "supercritical" or "undetermined" from a diagram and the linear critical speed.

    Subcritical: some run below ``V_lin`` (where the centred run is linearly stable) settles on a
    cycle, so a stable cycle coexists with the stable centred run: the branch born at V_lin
    bends back to a fold below it (hysteresis). Supercritical: cycles are found only at or above
    V_lin (judged on the diagram's speeds and disturbances only; a fold between two sampled speeds,
    or reachable only from a larger disturbance, would be missed). Undetermined: no linear critical
    speed, or no cycle at all.
    """
    hunting = [p for p in diagram.points if p.verdict.hunting]
    if V_lin is None or not hunting:
        return "undetermined"
    return "subcritical" if any(p.speed < V_lin for p in hunting) else "supercritical"
