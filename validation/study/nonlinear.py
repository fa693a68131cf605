"""The nonlinear critical speed of a study's sample (``compute = "nonlinear"``, ``railhunt study --nonlinear``).

Per sample, after its linear critical speed V_cr: the nonlinear critical speed by bisection on
constant-speed runs of the native model (the compiled engine on profile cases and vehicles),
:func:`validation.api.nonlinear_critical_speed`, the same search as ``railhunt nonlinear-speed``.
The bracket is placed from **that sample's** V_cr, ``[lo, hi] V_cr`` (default the command's: 0.5 ..
1.1 V_cr for cones, 0.3 .. 0.9 V_cr for real profiles, :func:`validation.nonlinear_cli.defaults_for`),
so no second linear analysis is run. docs/studies.md, "Nonlinear critical speed per sample".

Statuses (column ``nl_status``): the bisection's own ("converged", "max_speeds",
"hunting_at_V_min", "stable_at_V_max", "failed": a run failed, the reason in ``nl_error``), and
"skipped" (the sample has no linear V_cr to place the bracket: its linear status says why) and
"error" (the search raised: type and message in ``nl_error``). A nonlinear failure does not
change the sample's linear columns.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

#: Keys of a study file's ``[nonlinear]`` table: (default, lower, upper, integer, unit, meaning).
#: None as default: the command's default (railhunt nonlinear-speed).
NONLINEAR_KEYS = {
    "y0": (None, 0.0, 0.05, False, "m", "initial lateral disturbance of w1 (default 8 mm cones, 5 mm profiles)"),
    "bracket": (None, 0.0, 3.0, False, "-", "[lo, hi]: the bisection bracket as fractions of the sample's V_cr"),
    "t_end": (10.0, 0.0, 600.0, False, "s", "length of each constant-speed run"),
    "window": (2.0, 0.0, 600.0, False, "s", "classification window at the end of a run (< t_end / 2)"),
    "tol_rel": (5e-3, 0.0, 0.5, False, "-", "relative bracket width to stop at"),
    "max_speeds": (12, 2, 100, True, "-", "budget of runs per sample"),
    "rtol": (1e-8, 0.0, 1e-2, False, "-", "relative tolerance of the integrator"),
}
#: ``nl_status`` values that are no result because the computation failed (the exit code says so).
NL_FAILURES = ("failed", "error")
#: Result columns of the nonlinear search, as an empty row (a linear-only study's rows).
EMPTY = {"V_nl_m_s": math.nan, "nl_status": None, "nl_bracket_m_s": None, "nl_runs": None, "nl_error": None,
         "nl_elapsed_s": math.nan}


@dataclass(frozen=True)
class NonlinearSettings:
    """The search settings of a study (SI; ``None``: the command's default for the case's tread).

    Attributes
    ----------
    y0 : float or None
        m.
    bracket : (float, float) or None
        Fractions of the sample's linear critical speed (-).
    t_end, window : float
        s.
    tol_rel : float
    max_speeds : int
    rtol : float
    """

    y0: float | None = None
    bracket: tuple[float, float] | None = None
    t_end: float = 10.0
    window: float = 2.0
    tol_rel: float = 5e-3
    max_speeds: int = 12
    rtol: float = 1e-8

    def items(self) -> tuple:
        """Hashable (name, value) pairs: what a task carries (:class:`validation.study.evaluate.BaseRecipe`)."""
        return tuple((k, getattr(self, k)) for k in NONLINEAR_KEYS)


def check_settings(raw, source: str, error) -> NonlinearSettings:
    """The ``[nonlinear]`` table of a study file, checked.

    ``error(source, key, detail)`` makes the exception raised (the reader passes
    :class:`validation.study.spec.StudyError`: this module does not import the reader).

    Raises
    ------
    validation.study.spec.StudyError
        Naming the file, the key and the allowed range.
    """
    from collections.abc import Mapping

    StudyError = error  # noqa: N806 - the reader's exception class

    if not isinstance(raw, Mapping):
        raise StudyError(source, "nonlinear", f"expected a table [nonlinear] of {', '.join(NONLINEAR_KEYS)}")
    unknown = sorted(set(raw) - set(NONLINEAR_KEYS))
    if unknown:
        raise StudyError(source, f"nonlinear.{unknown[0]}", "unknown key; allowed keys in [nonlinear]: "
                         + ", ".join(NONLINEAR_KEYS))
    out = {}
    for key, value in raw.items():
        _default, low, high, integer, unit, meaning = NONLINEAR_KEYS[key]
        where = f"nonlinear.{key}"
        values = value if key == "bracket" else [value]
        if key == "bracket" and (not isinstance(value, list) or len(value) != 2):
            raise StudyError(source, where, f"got {value!r}, expected [lo, hi] ({meaning})")
        for v in values:
            ok_type = isinstance(v, int) if integer else isinstance(v, (int, float))
            inside = ok_type and math.isfinite(v) and (low <= v <= high if integer else low < v <= high)
            if isinstance(v, bool) or not inside:
                kind = "an integer" if integer else "a number"
                rng = f"{low:g} <= value <= {high:g}" if integer else f"{low:g} < value <= {high:g}"
                raise StudyError(source, where, f"got {v!r}, expected {kind} with {rng} ({unit}; {meaning})")
        if key == "bracket":
            if not value[0] < value[1]:
                raise StudyError(source, where, f"got {value!r}, expected lo < hi")
            out[key] = (float(value[0]), float(value[1]))
        else:
            out[key] = int(value) if integer else float(value)
    settings = NonlinearSettings(**out)
    if not settings.window < 0.5 * settings.t_end:
        raise StudyError(source, "nonlinear.window", f"got {settings.window:g} s, expected below t_end / 2 = "
                         f"{0.5 * settings.t_end:g} s (a run is classified by its last two windows)")
    return settings


def settings_of(items: tuple | None) -> NonlinearSettings | None:
    """The settings back from :meth:`NonlinearSettings.items` (None: a linear-only study)."""
    return None if items is None else NonlinearSettings(**dict(items))


def nonlinear_row(case, linear: dict, settings: NonlinearSettings) -> dict:
    """The nonlinear columns of one sample (its case and its linear row).

    Returns
    -------
    dict
        ``V_nl_m_s`` (m/s, NaN without a result), ``nl_status``, ``nl_bracket_m_s`` (the final
        bracket, m/s), ``nl_runs`` (constant-speed runs), ``nl_error``, ``nl_elapsed_s`` (s).
    """
    v_cr = linear.get("V_cr_m_s")
    if linear.get("status") != "crossings" or v_cr is None or not math.isfinite(v_cr):
        reason = (f"no linear critical speed to place the bracket (linear status {linear.get('status')})")
        return {**EMPTY, "nl_status": "skipped", "nl_error": reason, "nl_elapsed_s": 0.0}
    from validation.api import nonlinear_critical_speed
    from validation.nonlinear_cli import defaults_for

    lo, hi = settings.bracket or defaults_for(case).bisection
    t0 = time.perf_counter()
    try:
        r = nonlinear_critical_speed(case, "bisection", "native", y0=settings.y0, V_min=lo * v_cr,
                                     V_max=hi * v_cr, t_end=settings.t_end, window=settings.window,
                                     tol_rel=settings.tol_rel, max_speeds=settings.max_speeds, rtol=settings.rtol)
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as exc:  # the search's failure is the sample's nl_status, not the batch's end
        return {**EMPTY, "nl_status": "error", "nl_error": f"{type(exc).__name__}: {exc}",
                "nl_elapsed_s": time.perf_counter() - t0}
    error = None
    if r.status == "failed":
        from railcore.nonlinear_speed import describe_failure

        error = "; ".join(describe_failure(v) for v in r.verdicts if v.failed) or "a run failed"
    return {"V_nl_m_s": math.nan if r.speed is None else float(r.speed), "nl_status": r.status,
            "nl_bracket_m_s": [float(b) for b in r.bracket], "nl_runs": len(r.verdicts), "nl_error": error,
            "nl_elapsed_s": time.perf_counter() - t0}


__all__ = ["EMPTY", "NONLINEAR_KEYS", "NL_FAILURES", "NonlinearSettings", "check_settings", "nonlinear_row",
           "settings_of"]
