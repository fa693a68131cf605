"""What a worker does with a batch of samples: the base case once, then per sample its case by
``with_parameters`` and the linear critical speed with every crossing classified.

Runs in Dask workers (and in the plain loop of the benchmark): nothing here talks to Dask. A
sample that fails is a row with status ``"failed"`` and its reason, never an exception out of
the batch, so that one bad sample does not cost its batch.
"""

from __future__ import annotations

import math
import os
import socket
import time
from dataclasses import dataclass

from validation.study.nonlinear import EMPTY as NL_EMPTY

#: Per process: the base cases already built, by study digest (a worker builds each once).
_BASE_CASES: dict[str, object] = {}

#: Statuses of a row: the critical-speed search's, and "failed" (with ``error``).
STATUSES = ("stable", "crossings", "unstable_at_V_min", "failed")


@dataclass(frozen=True)
class BaseRecipe:
    """How a worker rebuilds the study's base case (small, sent with every task).

    Attributes
    ----------
    case : str
        Built-in case name or absolute case-file path.
    speed : tuple of (str, float)
        The study's ``[speed]`` keys.
    digest : str
        The study digest: the cache key (a changed study or case file is a new digest).
    model : str
    zeta_min : float
    nonlinear : tuple or None
        The nonlinear search's settings (:meth:`validation.study.nonlinear.NonlinearSettings.items`),
        None for the linear critical speed only.
    """

    case: str
    speed: tuple
    digest: str
    model: str = "native"
    zeta_min: float = 0.0
    nonlinear: tuple | None = None


def recipe_of(study) -> BaseRecipe:
    """The recipe of a :class:`validation.study.spec.Study`."""
    settings = study.nonlinear if study.compute == "nonlinear" else None
    return BaseRecipe(study.case, tuple(sorted(study.speed.items())), study.digest, study.model, study.zeta_min,
                      None if settings is None else settings.items())


def base_case_of(recipe: BaseRecipe):
    """The base case of ``recipe``, built once per process."""
    case = _BASE_CASES.get(recipe.digest)
    if case is None:
        from railcore.case_file import load_case, with_parameters

        case = load_case(recipe.case)
        if recipe.speed:
            case = with_parameters(case, {f"speed.{k}": v for k, v in recipe.speed})
        _BASE_CASES[recipe.digest] = case
    return case


def sample_scan(model: str) -> str:
    """The critical-speed scan of a vehicle sample in ``model``. A sample needs its crossings, not
    the Re(lambda)-vs-V curves of a plot: the native model's adaptive search finds the same
    crossings from 10 eigenproblems instead of the grid's 44 (docs/vehicle_model.md, "Fast
    linearization and search"); the Exudyn family keeps the grid."""
    return "adaptive" if model == "native" else "grid"


def critical_speed_row(case, model: str = "native", zeta_min: float = 0.0) -> dict:
    """The result columns of one case: status, the critical crossing and every crossing.

    The critical crossing is the first destabilising one (V_cr, m/s; its frequency, Hz, and
    wavelength, m); bogies and cars classify every crossing's mode by its kinetic energy
    (:func:`validation.vehicle_analysis.vehicle_critical_speed`); a suspended wheelset's are
    not classified (None).
    """
    from railcore.vehicle import VehicleCase

    if isinstance(case, VehicleCase):
        from validation.vehicle_analysis import vehicle_critical_speed

        analysis = vehicle_critical_speed(case, model, zeta_min, scan=sample_scan(model))
        result, labels = analysis.result, [m.label for m in analysis.modes]
    else:
        from validation.api import critical_speed

        result = critical_speed(case, model=model, zeta_min=zeta_min)
        labels = [None] * len(result.crossings)
    crit = result.critical_speed
    index = next((i for i, c in enumerate(result.crossings) if c is crit), None)
    return {
        "status": result.status,
        "V_cr_m_s": math.nan if crit is None else float(crit.speed),
        "frequency_hz": math.nan if crit is None else float(crit.frequency_hz),
        "wavelength_m": math.nan if crit is None else float(crit.wavelength_m),
        "mode_class": None if index is None else labels[index],
        "n_crossings": len(result.crossings),
        "crossing_speeds_m_s": [float(c.speed) for c in result.crossings],
        "crossing_frequencies_hz": [float(c.frequency_hz) for c in result.crossings],
        "crossing_wavelengths_m": [float(c.wavelength_m) for c in result.crossings],
        "crossing_directions": [int(c.direction) for c in result.crossings],
        "crossing_classes": list(labels),
        "error": None,
        **NL_EMPTY,
    }


def failed_row(reason: str) -> dict:
    """The result columns of a sample that could not be computed."""
    return {"status": "failed", "V_cr_m_s": math.nan, "frequency_hz": math.nan, "wavelength_m": math.nan,
            "mode_class": None, "n_crossings": 0, "crossing_speeds_m_s": [], "crossing_frequencies_hz": [],
            "crossing_wavelengths_m": [], "crossing_directions": [], "crossing_classes": [], "error": reason,
            **NL_EMPTY}


def evaluate_sample(base, model: str, zeta_min: float, changes: dict, nonlinear: tuple | None = None) -> dict:
    """One sample's result columns (its case: ``base`` with ``changes`` by case-file path); with
    ``nonlinear`` settings also its nonlinear critical speed (:mod:`validation.study.nonlinear`)."""
    from railcore.case_file import with_parameters

    try:
        case = with_parameters(base, changes)
        row = critical_speed_row(case, model, zeta_min)
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as exc:  # a sample's failure is its row, named by type and message
        return failed_row(f"{type(exc).__name__}: {exc}")
    if nonlinear is not None:
        from validation.study.nonlinear import nonlinear_row, settings_of

        row.update(nonlinear_row(case, row, settings_of(nonlinear)))
    return row


def run_batch(recipe: BaseRecipe, paths: list[str], samples: list[int], values) -> list[dict]:
    """Evaluate a batch: one row per sample (its id, parameter values, result columns, the time it
    took, s, and where it ran). ``values``: one row of parameter values per sample (a 2-D array or
    lists of floats), taken as Python floats."""
    worker = f"{socket.gethostname()}:{os.getpid()}"
    values = [[float(x) for x in row] for row in values]
    try:
        base = base_case_of(recipe)
    except Exception as exc:  # the base case itself cannot be built here: every sample says why
        reason = f"base case {recipe.case}: {type(exc).__name__}: {exc}"
        return [{"sample": s, **dict(zip(paths, v)), **failed_row(reason), "elapsed_s": 0.0, "worker": worker}
                for s, v in zip(samples, values)]
    rows = []
    for s, v in zip(samples, values):
        t0 = time.perf_counter()
        result = evaluate_sample(base, recipe.model, recipe.zeta_min, dict(zip(paths, v)), recipe.nonlinear)
        rows.append({"sample": s, **dict(zip(paths, v)), **result, "elapsed_s": time.perf_counter() - t0,
                     "worker": worker})
    return rows


__all__ = ["BaseRecipe", "STATUSES", "base_case_of", "critical_speed_row", "evaluate_sample", "failed_row",
           "recipe_of", "run_batch"]
