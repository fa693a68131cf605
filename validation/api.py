"""The railhunt Python API: one call per task, over every package (re-exported by :mod:`railhunt`).

    import railhunt as rh

    case = rh.load_case("suspended_wheelset_textbook")
    steeper = rh.with_parameters(case, {"wheelset.gamma": 0.1})
    rh.critical_speed(steeper).critical_speed.speed             # m/s, native DeNOC model
    rh.critical_speed("suspended_wheelset_exact", model="exudyn")
    rh.nonlinear_critical_speed("s1002_uic60_wheelset").speed   # m/s, by bisection
    rh.validation_report(["suspended_wheelset_textbook"], "report/").passed

Everything here is a thin layer over the functions that do the work, with the defaults
of the command line (``docs/python_api.md``):

- cases: :func:`railcore.case_file.load_case`, :func:`railcore.case_file.with_parameters`,
  :func:`railcore.case_file.get_parameter`,
  :func:`railcore.case_file.parameter_paths`;
- linear critical speed: :func:`railcore.critical_speed.find_critical_speeds` on the speed
  family of :func:`native_model.wheelset.linearization.speed_family` or
  :class:`exudyn_models.ExudynSpeedFamily`;
- nonlinear critical speed: :func:`railcore.nonlinear_speed.nonlinear_critical_speed_bisection`
  and :func:`~railcore.nonlinear_speed.nonlinear_critical_speed_ramp` on the simulator and with
  the defaults of ``railhunt nonlinear-speed`` (:mod:`validation.nonlinear_cli`);
- report: :func:`validation.report.validate` (``railhunt validate``);
- provenance: :func:`validation.provenance.provenance`.

The models, and the result types, provenance and version (module ``__getattr__``), are
imported only when first used, so that ``railhunt`` (whose CLI imports this module) starts
quickly. Units are SI throughout: speeds in m/s, lengths in m, times in s.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from railcore.case_file import get_parameter, load_case, parameter_paths, require_model_implementation, with_parameters
from railcore.errors import CaseError, ModelError
from railcore.parameters import SuspendedWheelsetCase
from railcore.vehicle import VehicleCase

#: Models a critical speed can be computed on.
MODELS = ("native", "exudyn")
#: Methods of the nonlinear critical speed.
NONLINEAR_METHODS = ("bisection", "ramp")

#: Names served on first use by :func:`__getattr__`, and their modules.
_LAZY = {
    "CriticalSpeed": "railcore.critical_speed",
    "CriticalSpeedResult": "railcore.critical_speed",
    "NonlinearCriticalSpeed": "railcore.nonlinear_speed",
    "RampResult": "railcore.nonlinear_speed",
    "Provenance": "validation.provenance",
    "vehicle_critical_speed": "validation.vehicle_analysis",
    "vehicle_sensitivities": "validation.vehicle_analysis",
    "provenance": "validation.provenance",
    "__version__": "railcore.version",
}


def __getattr__(name: str):
    """The names of :data:`_LAZY`, imported from their modules on first use (PEP 562)."""
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(_LAZY[name]), name)

def _as_case(case, command: str | None = None) -> SuspendedWheelsetCase | VehicleCase:
    """A case object as given, or the case of a built-in name or a case-file path; ``command``:
    see :func:`railcore.case_file.require_model_implementation`."""
    case = case if isinstance(case, (SuspendedWheelsetCase, VehicleCase)) else load_case(case)
    return require_model_implementation(case, command)


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ValueError(f"{name}: got {value!r}, expected one of {', '.join(repr(a) for a in allowed)}")
    return value


# ------------------------------------------------------------------------------------------- linear
def native_critical_speed(case: SuspendedWheelsetCase, zeta_min: float = 0.0) -> CriticalSpeedResult:
    """Critical-speed search on the native DeNOC model of ``case`` (``railhunt critical-speed``).

    Parameters
    ----------
    case : SuspendedWheelsetCase
        The case, in its own kinematics (``case.kinematics``) and speed range
        (``case.speed``: V_min, V_max in m/s, n_scan scan points).
    zeta_min : float
        Damping-ratio limit in [0, 1) (0: the largest real part crosses zero).

    Returns
    -------
    CriticalSpeedResult
        ``.critical_speed`` is the first destabilising crossing (a :class:`CriticalSpeed`:
        ``speed`` m/s, ``frequency_hz``, ``wavelength_m``) or None.
    """
    from native_model.wheelset.linearization import speed_family
    from railcore.critical_speed import find_critical_speeds

    family = speed_family(case)
    return find_critical_speeds(family, case.speed.V_min, case.speed.V_max,
                                n_scan=case.speed.n_scan, zeta_min=zeta_min)


def critical_speed(case, model: str = "native", zeta_min: float = 0.0, *, contact=None) -> CriticalSpeedResult:
    """Linear critical speed of ``case`` on the native or the Exudyn model.

    The eigenvalues of the model linearized about the centred run are scanned over the
    case's speed range and every crossing of the damping limit is refined
    (:func:`railcore.critical_speed.find_critical_speeds`, to 1e-6 m/s).

    Parameters
    ----------
    case : SuspendedWheelsetCase, VehicleCase, str or path
        A case, or a built-in case name or case-file path (:func:`load_case`). A bogie or car
        runs :func:`validation.vehicle_analysis.vehicle_critical_speed` (call that for the
        classification of each crossing's mode, bogie or carbody hunting).
    model : {"native", "exudyn"}
        ``"native"``: the DeNOC linkage model in the case's kinematics
        (:func:`native_critical_speed`; a vehicle: the DeNOC forest of :mod:`native_model.vehicle`). ``"exudyn"``: the Exudyn rigid body with elastic
        contact (:class:`exudyn_models.ExudynSpeedFamily`; needs I_x_w = I_z_w and
        I_y_w > 0, so not the textbook case; the case's kinematics do not apply).
    zeta_min : float
        Damping-ratio limit in [0, 1) (0: the largest real part crosses zero).
    contact : exudyn_models.ContactSettings, optional
        Exudyn only: the elastic contact; default k_n = 4e10 N/m, as in the validation
        (:data:`validation.exudyn_comparison.CONTACT_STIFFNESS`; the critical speed is then
        about 2e-5 above the rigid-contact limit).

    Returns
    -------
    CriticalSpeedResult
        ``.critical_speed.speed`` in m/s (None when stable over the range), ``.status``,
        ``.crossings``, the scan (``scan_speeds`` m/s, ``scan_eigenvalues`` 1/s).

    Raises
    ------
    CaseError
        A bad case name or file.
    ModelError
        The model cannot represent the case (say, Exudyn and I_y_w = 0).
    """
    case = _as_case(case)
    if isinstance(case, VehicleCase):
        from validation.vehicle_analysis import vehicle_critical_speed

        return vehicle_critical_speed(case, _choice("model", model, MODELS), zeta_min, contact=contact).result
    if _choice("model", model, MODELS) == "native":
        if contact is not None:
            raise ValueError("contact: the native model has rigid contact; contact applies to model='exudyn'")
        return native_critical_speed(case, zeta_min)
    from exudyn_models import ContactSettings, ExudynSpeedFamily
    from railcore.critical_speed import find_critical_speeds
    from validation.exudyn_comparison import CONTACT_STIFFNESS

    family = ExudynSpeedFamily(case, ContactSettings(k_n=CONTACT_STIFFNESS) if contact is None else contact)
    return find_critical_speeds(family, case.speed.V_min, case.speed.V_max,
                                n_scan=case.speed.n_scan, zeta_min=zeta_min)


# ---------------------------------------------------------------------------------------- nonlinear
def _cli_default(name: str):
    """The default of ``railhunt nonlinear-speed --NAME`` (the CLI's parser is the one source)."""
    import argparse

    from validation.nonlinear_cli import add_nonlinear_speed_arguments

    parser = argparse.ArgumentParser(add_help=False)
    add_nonlinear_speed_arguments(parser)
    return parser.get_default(name)


def nonlinear_critical_speed(case, method: str = "bisection", model: str = "native", *,
                             y0: float | None = None, V_min: float | None = None, V_max: float | None = None,
                             V_start: float | None = None, V_end: float | None = None,
                             t_end: float | None = None, window: float | None = None,
                             tol_rel: float | None = None, max_speeds: int | None = None,
                             rate0: float | None = None, t_settle: float | None = None,
                             collapse_fraction: float | None = None, rtol: float | None = None,
                             creep_coefficients: str | None = None, store: str | Path | None = None,
                             progress: Callable[[str], None] | None = None) -> NonlinearCriticalSpeed | RampResult:
    """Nonlinear critical speed of ``case`` by time simulation (``railhunt nonlinear-speed``).

    Every argument left at None takes the default of ``railhunt nonlinear-speed``
    (:mod:`validation.nonlinear_cli`): the contact forces of
    :func:`~validation.nonlinear_cli.contact_forces_of` (saturating creep, mu 0.3, a flange for
    cones), the simulator of :func:`~validation.nonlinear_cli.make_simulator`, and speeds as
    fractions of the native linear critical speed V_lin
    (:func:`~validation.nonlinear_cli.linear_critical_speed`, computed only when a default
    speed needs it) from :func:`~validation.nonlinear_cli.defaults_for` (cones / real profiles).

    Parameters
    ----------
    case : SuspendedWheelsetCase, str or path
        A case, or a built-in case name or case-file path.
    method : {"bisection", "ramp"}
        Bisection on runs at constant speed from the disturbance ``y0``, or the collapse of a
        large cycle under a slow deceleration (native model only).
    model : {"native", "exudyn"}
        The native DeNOC model (the compiled engine on profile cases, ~1 s per 10 s run) or
        the Exudyn model (constant-speed runs only, ~2 min per 10 s run).
    y0 : float, optional
        Initial lateral disturbance, m (default 8e-3 cones, 5e-3 profiles).
    V_min, V_max : float, optional
        Bisection bracket, m/s (default [0.5, 1.1] V_lin cones, [0.3, 0.9] V_lin profiles).
    V_start, V_end : float, optional
        Ramp start and lowest speed, m/s (default 1.1 and 0.5 V_lin cones, 0.6 and 0.3 profiles).
    t_end, window : float, optional
        Run length and classification window, s (default 10 and 2).
    tol_rel : float, optional
        Bisection: relative bracket width to stop at (default 5e-3).
    max_speeds : int, optional
        Bisection: budget of runs (default 12).
    rate0 : float, optional
        Ramp: first deceleration, m/s^2 (default 2; halved until the collapse speed settles).
    t_settle : float, optional
        Ramp: settling run at V_start, s (default 5 cones, 10 profiles).
    collapse_fraction : float, optional
        Ramp: collapse when the envelope falls below this fraction of its start value
        (default 0.5 cones, 0.1 profiles).
    rtol : float, optional
        Native integrator relative tolerance (default 1e-8).
    creep_coefficients : {"frozen", "hertz"}, optional
        The case's creep coefficients (default) or Hertz and Kalker at each contact.
    store : path, optional
        Resume store (JSON): finished runs are kept there and re-used. Default: none, nothing
        is written.
    progress : callable, optional
        Receives one line of text per finished run (e.g. ``print``).

    Returns
    -------
    NonlinearCriticalSpeed or RampResult
        ``.speed`` (m/s, None when none was found: see ``.status``); bisection: ``.bracket``
        (m/s) and ``.verdicts``; ramp: ``.extrapolated`` (m/s) and ``.runs``.

    Raises
    ------
    CaseError, ModelError, ValueError
        A bad case, a model that cannot run it, or a bad setting.
    """
    from railcore.nonlinear_speed import ResultStore
    from validation.nonlinear_cli import check_search_settings, linear_critical_speed, make_simulator, run_search

    case = _as_case(case)
    _choice("method", method, NONLINEAR_METHODS)
    _choice("model", model, MODELS)
    settings = dict(y0=y0, t_end=_cli_default("t_end") if t_end is None else t_end,
                    window=_cli_default("window") if window is None else window,
                    tol_rel=_cli_default("tol_rel") if tol_rel is None else tol_rel,
                    max_speeds=_cli_default("max_speeds") if max_speeds is None else max_speeds,
                    rate0=_cli_default("rate0") if rate0 is None else rate0, t_settle=t_settle,
                    collapse_fraction=collapse_fraction, V_min=V_min, V_max=V_max, V_start=V_start, V_end=V_end)
    rtol = _cli_default("rtol") if rtol is None else rtol
    check_search_settings(method=method, model=model, rtol=rtol, **settings)
    creep_coefficients = _cli_default("creep_coefficients") if creep_coefficients is None else creep_coefficients
    if model == "exudyn":
        from exudyn_models import check_case

        check_case(case, allow_profiles=True)  # a ModelError naming the case, before the simulator
    sim = make_simulator(case, model, rtol, creep_coefficients)
    V_lin: list[float | None] = []

    def linear_speed() -> float | None:  # computed once, and only if a default speed needs it
        if not V_lin:
            V_lin.append(linear_critical_speed(case))
        return V_lin[0]

    return run_search(case, sim, method, linear_speed=linear_speed, store=None if store is None else ResultStore(store),
                      progress=progress, **settings)


# ------------------------------------------------------------------------------------------- report
@dataclass(frozen=True)
class ValidationReport:
    """Outcome of :func:`validation_report`.

    Attributes
    ----------
    passed : bool
        True when every check passes (``railhunt validate`` exits with 0).
    report : Path
        The written ``REPORT.md``.
    metrics : Path
        The written ``metrics.json`` (every figure, the checks and the provenance).
    """

    passed: bool
    report: Path
    metrics: Path


def validation_report(cases: Sequence | None, report_dir: str | Path, full: bool = False, *,
                      progress: Callable[[str], None] | None = None) -> ValidationReport:
    """Run the validation checks and write the report (``railhunt validate``).

    Parameters
    ----------
    cases : sequence of SuspendedWheelsetCase, str or path, or None
        Cases, built-in case names or case-file paths; None: every built-in case (~40 s).
    report_dir : path
        Folder for REPORT.md, metrics.json and the plots (created if missing).
    full : bool
        Also the time responses and nonlinear checks of profile cases, native against
        Exudyn (15-25 minutes).
    progress : callable, optional
        Receives one line per step (default: printed to stderr).

    Returns
    -------
    ValidationReport
    """
    from validation.report import validate

    if isinstance(cases, (str, Path, SuspendedWheelsetCase, VehicleCase)):
        cases = [cases]
    out = Path(report_dir)
    code = validate(None if cases is None else list(cases), out, progress=progress, full=full)
    return ValidationReport(passed=code == 0, report=out / "REPORT.md", metrics=out / "metrics.json")


__all__ = [
    "MODELS",
    "NONLINEAR_METHODS",
    "CaseError",
    "CriticalSpeed",
    "CriticalSpeedResult",
    "ModelError",
    "NonlinearCriticalSpeed",
    "Provenance",
    "RampResult",
    "SuspendedWheelsetCase",
    "ValidationReport",
    "VehicleCase",
    "__version__",
    "critical_speed",
    "get_parameter",
    "load_case",
    "native_critical_speed",
    "nonlinear_critical_speed",
    "parameter_paths",
    "provenance",
    "validation_report",
    "vehicle_critical_speed",
    "vehicle_sensitivities",
    "with_parameters",
]
