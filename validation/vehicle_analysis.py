"""Linear hunting analysis of bogies and cars: the critical speed of every crossing, its mode's
class (bogie or carbody hunting), mode-shape plots and parameter sensitivities.

The commands (``railhunt critical-speed CASE`` for a bogie or car case) and the Python API call
these functions; the models are :mod:`native_model.vehicle` (DeNOC forest) and
:mod:`exudyn_models.vehicle` (Exudyn rigid bodies, elastic contact), the classification
:mod:`railcore.modal_energy`, the sensitivities :mod:`railcore.sensitivity`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from railcore.critical_speed import CriticalSpeedResult
from railcore.parameters import KMH_PER_M_S

#: The mode-ratio pair of a vehicle's crossings: the leading wheelset's yaw per lateral.
COORDINATE_PAIR = ("w1.y", "w1.psi")

#: The component kinds whose parameters :func:`sensitivity_paths` differentiates, one path per
#: component (both sides of a suspension together, as a worn or replaced part would change).
_COMPONENT_KINDS = ("wheelset", "bogie", "carbody", "primary", "secondary", "yaw_damper")


def coordinate_pair(case) -> tuple[str, str]:
    """The mode-ratio pair of ``case``: :data:`COORDINATE_PAIR`, on the leading car of a trainset
    (``"c1.w1.y"``, ``"c1.w1.psi"``)."""
    if getattr(case, "model", None) == "trainset":
        return tuple(f"c1.{c}" for c in COORDINATE_PAIR)
    return COORDINATE_PAIR


@dataclass(frozen=True)
class VehicleCriticalSpeed:
    """A vehicle's linear critical-speed search and the classification of its crossings.

    Attributes
    ----------
    model : {"native", "exudyn"}
    result : railcore.critical_speed.CriticalSpeedResult
        Every crossing in the case's speed range (m/s).
    family : SpeedFamily
        The linear system against speed that was searched.
    modes : tuple of railcore.modal_energy.ModalEnergy
        One per crossing, in speed order: kinetic-energy shares per body, group and motion, and
        the hunting label.
    equilibrium_residual : float or None
        The largest residual of the steady state the family is linearized about (N or N m).
    steady : SteadyRun or None
        That steady state (at the middle of the case's speed range): centred or not, and the
        offsets of every wheelset.
    """

    model: str
    result: CriticalSpeedResult
    family: object
    modes: tuple
    equilibrium_residual: float | None = None
    steady: "SteadyRun | None" = None


@dataclass(frozen=True)
class SteadyRun:
    """The steady run a vehicle's linear analysis is about (``docs/vehicle_model.md``, "Uneven
    vehicles: the steady state").

    Attributes
    ----------
    centred : bool
        The centred pose (native: every coordinate; Exudyn: every y, roll, yaw, its elastic contact
        moving x and z) within 1e-9 m or rad.
    speed : float
        Where it was solved, m/s (with linear creep it is the same at every speed, eq. U4).
    iterations : int
        Newton steps (0: the centred start was already the steady state).
    residual : float
        N or N m.
    wheelsets : dict
        Per wheelset: ``{"y": m, "psi": rad, "phi": rad}``.
    """

    centred: bool
    speed: float
    iterations: int
    residual: float
    wheelsets: dict


def _compiled_steady_run(model, info) -> SteadyRun:
    """The steady run a compiled family was linearized about (its ``info``): the Newton steady state
    it found, or the centred pose it checked, at the middle of the speed range."""
    V = 0.5 * (model.speed.V_min + model.speed.V_max)
    ss = info.steady
    if ss is not None:
        return SteadyRun(ss.centred, V, ss.iterations, ss.residual, ss.wheelset_offsets())
    from native_model.vehicle.steady_state import centred_offsets

    return SteadyRun(True, V, 0, info.equilibrium_residual, centred_offsets(model))


def steady_run(case, model: str, family) -> SteadyRun:
    """The steady state of ``case`` that ``family`` (of ``model``) is linearized about, at the
    middle of the case's speed range: Newton on the whole vehicle (native
    :func:`native_model.vehicle.steady_state.steady_state`, Exudyn the family's own)."""
    V = 0.5 * (case.speed.V_min + case.speed.V_max)
    if model == "native":
        from native_model.vehicle.model import vehicle_model
        from native_model.vehicle.steady_state import steady_state

        ss = steady_state(vehicle_model(case), V)
        return SteadyRun(ss.centred, V, ss.iterations, ss.residual, ss.wheelset_offsets())
    ss = family.steady_state(V)
    return SteadyRun(ss.centred, V, ss.iterations, ss.residual, ss.wheelset_offsets())


#: The native linearizations :func:`vehicle_family` builds: "compiled" (central differences of the
#: compiled forward dynamics, :mod:`native_model.vehicle.compiled_linearization`), "complex_step"
#: (the reference path, :func:`native_model.vehicle.linearization.speed_family`), "auto" (compiled
#: where the compiled vehicle takes the model, else the complex step).
LINEARIZATIONS = ("auto", "compiled", "complex_step")


def vehicle_family(case, model: str = "native", contact=None, linearization: str = "auto"):
    """The speed family of a bogie or car ``case`` in ``model`` ("native" or "exudyn").

    ``contact`` (Exudyn only): :class:`exudyn_models.wheelset.ContactSettings`; default the
    validation's stiffness :data:`validation.exudyn_comparison.CONTACT_STIFFNESS`.
    ``linearization`` (native only): one of :data:`LINEARIZATIONS`; the two native families agree
    to 1e-9 of each matrix's norm (``tests/test_compiled_linearization.py``).
    """
    return _family_and_steady_run(case, model, contact, linearization)[0]


def _family_and_steady_run(case, model, contact, linearization):
    """(:func:`vehicle_family`'s family, the steady run it was linearized about where building it
    found that already, else None): the compiled native family's, so that no second Newton runs
    for the output."""
    if linearization not in LINEARIZATIONS:
        raise ValueError(f"linearization: got {linearization!r}, expected one of {', '.join(LINEARIZATIONS)}")
    if model == "native":
        if contact is not None:
            raise ValueError("contact: the native model has rigid contact; contact applies to model='exudyn'")
        from native_model.vehicle.linearization import speed_family

        if linearization == "complex_step":
            return speed_family(case), None
        from native_model.vehicle.compiled_linearization import compiled_refusal, compiled_speed_family
        from native_model.vehicle.model import vehicle_model

        built = vehicle_model(case)
        if linearization == "auto" and compiled_refusal(built) is not None:
            return speed_family(built), None
        family, info = compiled_speed_family(built, reference="steady", info=True)
        return family, _compiled_steady_run(built, info)
    if linearization != "auto":
        raise ValueError(f"linearization={linearization!r} applies to model='native'")
    if model == "exudyn":
        from exudyn_models.vehicle import ExudynVehicleSpeedFamily
        from exudyn_models.wheelset import ContactSettings
        from validation.exudyn_comparison import CONTACT_STIFFNESS

        contact = ContactSettings(k_n=CONTACT_STIFFNESS) if contact is None else contact
        return ExudynVehicleSpeedFamily(case, contact), None
    raise ValueError(f"model: got {model!r}, expected 'native' or 'exudyn'")


def vehicle_critical_speed(case, model: str = "native", zeta_min: float = 0.0, *, contact=None,
                           family=None, linearization: str = "auto", scan: str = "grid") -> VehicleCriticalSpeed:
    """Linear critical speed of a bogie or car case, every crossing classified.

    Parameters
    ----------
    case : railcore.vehicle.VehicleCase
    model : {"native", "exudyn"}
    zeta_min : float
        Damping-ratio limit in [0, 1).
    contact : exudyn_models.wheelset.ContactSettings, optional
        Exudyn only.
    family : SpeedFamily, optional
        An already built family of ``case`` in ``model``.
    linearization : str
        Native only, the family to build: :data:`LINEARIZATIONS` (:func:`vehicle_family`).
    scan : {"grid", "adaptive"}
        :func:`railcore.critical_speed.find_critical_speeds`'s scan: the grid of the case's
        ``n_scan`` speeds (for the Re(lambda)-vs-V plots), or the adaptive one (12 instead of 44
        eigenproblems for a car, the same crossings).

    Returns
    -------
    VehicleCriticalSpeed
    """
    from railcore.critical_speed import find_critical_speeds
    from railcore.modal_energy import classify_critical_modes

    steady = None
    if family is None:
        family, steady = _family_and_steady_run(case, model, contact, linearization)
    steady = steady_run(case, model, family) if steady is None else steady
    s = case.speed
    result = find_critical_speeds(family, s.V_min, s.V_max, n_scan=s.n_scan, zeta_min=zeta_min,
                                  coordinate_pair=coordinate_pair(case), scan=scan)
    modes = classify_critical_modes(result, family, all_crossings=True)
    return VehicleCriticalSpeed(model, result, family, modes, steady.residual, steady)


def _top_motions(mode, n: int = 3) -> list[tuple[str, float]]:
    """The ``n`` largest (body.motion, share) pairs of a mode's kinetic energy."""
    pairs = [(f"{b.body}.{m}", s) for b in mode.bodies for m, s in b.motions]
    return sorted(pairs, key=lambda p: -p[1])[:n]


def vehicle_summary(case, analysis: VehicleCriticalSpeed) -> dict:
    """The JSON object of ``railhunt critical-speed --json`` for a bogie or car."""
    r = analysis.result
    crossings = []
    for c, mode in zip(r.crossings, analysis.modes):
        crossings.append({
            "speed_m_s": c.speed, "speed_kmh": c.speed_kmh, "frequency_hz": c.frequency_hz,
            "wavelength_m": c.wavelength_m, "direction": c.direction,
            "eigenvalue": [c.eigenvalue.real, c.eigenvalue.imag],
            "amplitude_ratio_w1_psi_y_rad_per_m": c.amplitude_ratio, "phase_w1_psi_y_deg": c.phase_deg,
            "classification": mode.to_dict()})
    return {
        "case": case.name, "model": analysis.model, "vehicle": case.model, "kinematics": case.kinematics,
        "coordinates": list(r.coordinates), "status": r.status, "zeta_min": r.zeta_min,
        "V_min_m_s": case.speed.V_min, "V_max_m_s": case.speed.V_max,
        "critical_speed_m_s": None if r.critical_speed is None else r.critical_speed.speed,
        "critical_speeds_m_s": [c.speed for c in r.crossings],
        "critical_speeds_kmh": [c.speed_kmh for c in r.crossings],
        "labels": [m.label for m in analysis.modes],
        "crossings": crossings,
        "linearized_about": _linearized_about(analysis),
        "steady_state": None if analysis.steady is None else {
            "centred": analysis.steady.centred, "speed_m_s": analysis.steady.speed,
            "newton_iterations": analysis.steady.iterations, "residual": analysis.steady.residual,
            "wheelsets": {w: {"y_m": o["y"], "psi_rad": o["psi"], "phi_rad": o["phi"]}
                          for w, o in analysis.steady.wheelsets.items()}},
        "excluded_modes": [{"eigenvalue_at_V_min": [e.eigenvalue.real, e.eigenvalue.imag], "reason": e.reason}
                           for e in r.excluded_modes],
        "n_evaluations": r.n_evaluations,
    }


def _linearized_about(analysis: VehicleCriticalSpeed) -> str:
    st = analysis.steady
    if st is None:
        return "the centred reference pose" if analysis.model == "native" else "the Newton steady state"
    where = "the centred steady state" if st.centred else "the non-centred steady state (the vehicle is uneven)"
    return f"{where}, found by Newton on the whole vehicle (residual {st.residual:.3g} N or N m)"


def _steady_lines(analysis: VehicleCriticalSpeed) -> list[str]:
    """The steady-state lines of the text table: centred, or the offsets of every wheelset."""
    st = analysis.steady
    if st is None:
        return [f"linearized about {_linearized_about(analysis)}"]
    exudyn = " at each speed" if analysis.model == "exudyn" else ""
    if st.centred:
        # Exudyn's elastic contact always moves x and z (the wheels sink, their creep pulls back)
        what = "centred laterally" if analysis.model == "exudyn" else "centred"
        return [f"steady state {what} (Newton on the whole vehicle: {st.iterations} iterations, residual "
                f"{st.residual:.3g} N at {st.speed:g} m/s); linearized about it{exudyn}"]
    lines = [f"steady state NOT centred: the vehicle is uneven; linearized about its Newton steady state{exudyn} "
             f"({st.iterations} iterations, residual {st.residual:.3g} N at {st.speed:g} m/s), offsets:"]
    for w, o in st.wheelsets.items():
        lines.append(f"  {w}: y {o['y'] * 1e3:+.4f} mm, yaw {o['psi'] * 1e3:+.4f} mrad, roll {o['phi'] * 1e3:+.4f} mrad")
    return lines


def multiplicity(family, crossing, rtol: float = 1e-3) -> int:
    """How many eigenvalues (of the conjugate pair's upper half) lie within ``rtol`` |lambda| of a
    crossing's at its speed: N for N equal cars coupled by nothing (docs/trainsets.md)."""
    import numpy as np

    lam = np.linalg.eigvals(family.state_matrix(crossing.speed))
    z = crossing.eigenvalue
    return int(np.count_nonzero(np.abs(lam - z) <= rtol * abs(z)))


def _car_lines(analysis: VehicleCriticalSpeed) -> list[str]:
    """A trainset's crossings per car: each car's share of the mode's kinetic energy, the largest
    car, localized (largest share > 1/2, railcore.modal_energy.LOCALIZED) or spread, and the
    eigenvalue's multiplicity (equal cars coupled weakly: nearly N-fold)."""
    lines = ["  per car (share of the crossing mode's kinetic energy; localized: the largest car > 0.5):"]
    for i, (c, m) in enumerate(zip(analysis.result.crossings, analysis.modes), 1):
        car, share = m.largest_car
        shares = " ".join(f"{k} {v:.3f}" for k, v in m.cars)
        where = f"localized on {car}" if m.localized else "spread along the train"
        lines.append(f"  {i:3d}  {c.speed:11.5f} m/s  {shares}  -> {where}; "
                     f"{multiplicity(analysis.family, c)} eigenvalue(s) within 1e-3 |lambda|")
    return lines


def format_vehicle_table(case, analysis: VehicleCriticalSpeed) -> str:
    """The text table of ``railhunt critical-speed`` for a bogie or car."""
    r = analysis.result
    s = case.speed
    lines = [f"case        {case.name}  ({case.model}, model {analysis.model}, kinematics {case.kinematics}, "
             f"{len(r.coordinates)} coordinates)",
             f"speed range {s.V_min:g} .. {s.V_max:g} m/s ({s.V_min * KMH_PER_M_S:g} .. "
             f"{s.V_max * KMH_PER_M_S:g} km/h), zeta_min {r.zeta_min:g}"]
    lines.extend(_steady_lines(analysis))
    lines.append(f"status      {r.status}")
    if r.crossings:
        lines.append(f"  {'V (m/s)':>11s} {'V (km/h)':>9s} {'f (Hz)':>7s} {'L (m)':>7s}  {'direction':13s} "
                     f"{'mode':17s} {'carbody':>7s} {'frames':>7s} {'wsets':>7s}  largest motions (energy share)")
        for c, m in zip(r.crossings, analysis.modes):
            word = "destabilizing" if c.direction > 0 else "restabilizing"
            top = ", ".join(f"{n} {v:.2f}" for n, v in _top_motions(m))
            lines.append(f"  {c.speed:11.5f} {c.speed_kmh:9.2f} {c.frequency_hz:7.3f} {c.wavelength_m:7.2f}  "
                         f"{word:13s} {m.label:17s} {m.group_share('carbody'):7.3f} {m.group_share('frames'):7.3f} "
                         f"{m.group_share('wheelsets'):7.3f}  {top}")
    if r.crossings and analysis.modes and analysis.modes[0].cars:
        lines.extend(_car_lines(analysis))
    for e in r.excluded_modes:
        lines.append(f"excluded    lambda = {e.eigenvalue.real:.4g}{e.eigenvalue.imag:+.4g}j 1/s: {e.reason}")
    lines.append(f"eigenvalue evaluations: {r.n_evaluations}")
    return "\n".join(lines)


def plot_vehicle_analysis(case, analysis: VehicleCriticalSpeed, out: Path, all_modes: bool = False) -> list[Path]:
    """Re(lambda) against speed, the root locus and the mode shape of every crossing; the paths."""
    from railcore.vehicle_assembly import assemble
    from validation.mode_shape import plot_mode_shape
    from validation.plots import plot_real_parts, plot_root_locus

    stem = f"{case.name}_{analysis.model}"
    paths = [out / f"{stem}_real_parts.png", out / f"{stem}_root_locus.png"]
    plot_real_parts(analysis.result, paths[0], f"{case.name} ({analysis.model}): Re(lambda) vs V", all_modes=all_modes)
    plot_root_locus(analysis.result, paths[1], f"{case.name} ({analysis.model}): root locus", all_modes=all_modes)
    assembly = assemble(case.vehicle, "exact")
    for i, (c, m) in enumerate(zip(analysis.result.crossings, analysis.modes), 1):
        p = out / f"{stem}_mode_{i}.png"
        if case.model == "trainset":  # the mode along the train, per car (docs/trainsets.md)
            from validation.trainset_plots import plot_trainset_mode

            paths.append(plot_trainset_mode(assembly, analysis.result.coordinates, c.mode, m, p,
                                            f"{case.name} ({analysis.model}): crossing {i} at {c.speed_kmh:.1f} km/h"))
            continue
        plot_mode_shape(assembly, analysis.result.coordinates, c.mode, p,
                        f"{case.name} ({analysis.model}): crossing {i} at {c.speed_kmh:.1f} km/h, {m.label}",
                        eigenvalue=c.eigenvalue)
        paths.append(p)
    return paths


# --------------------------------------------------------------------------------------------------
# Sensitivities
# --------------------------------------------------------------------------------------------------

def sensitivity_paths(case) -> tuple[list[str], list[tuple[str, str]]]:
    """The component parameters of ``case`` to differentiate, and those left out with the reason.

    One path per component and key (``wheelset.w3.m_w``, ``primary.w2.k_x_p`` for both axleboxes
    of w2, ``secondary.b1.c_y_s``, ``carbody.I_z_c``, ...). Left out: keys not written in the case
    (derived values), zero values (a relative step is undefined: they would need a one-sided step
    from the edge of their range), and non-numeric keys (profile names).
    """
    from railcore.case_file import get_parameter, parameter_paths

    if getattr(case, "model", None) == "trainset":
        # every coupler's values, and each car parameter for all cars together (car.<path>: a
        # worn or replaced part on every car; car.c<i>.<path> by --param for one car)
        keep, skipped = [], []
        for c in case.vehicle.couplers:
            for key in ("k_y", "c_y", "k_psi", "c_psi", "c_yd"):
                (keep if getattr(c, key) != 0.0 else skipped).append(
                    f"{c.path}.{key}" if getattr(c, key) != 0.0 else (f"{c.path}.{key}", "zero: no relative step"))
        car_keep, car_skipped = sensitivity_paths(case.cars[0])
        return keep + [f"car.{p}" for p in car_keep], skipped + [(f"car.{p}", r) for p, r in car_skipped]
    keep, skipped = [], []
    for path in parameter_paths(case):
        parts = path.split(".")
        if parts[0] not in _COMPONENT_KINDS:
            continue
        per_component = (parts[0] == "carbody" and len(parts) == 2) or (
            parts[0] != "carbody" and len(parts) == 3 and parts[1][0] in "wb" and parts[1][1:].isdigit())
        if not per_component:
            continue
        value = get_parameter(case, path)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        if value == 0.0:
            skipped.append((path, "zero: no relative step"))
            continue
        keep.append(path)
    return keep, skipped


def vehicle_sensitivities(case, model: str = "native", paths: Sequence[str] | None = None, *,
                          analysis: VehicleCriticalSpeed | None = None,
                          progress: Callable[[str], None] | None = None):
    """d(V_cr)/dp of the first destabilising crossing for component parameters of ``case``.

    Eigenvalue derivatives (:func:`railcore.sensitivity.critical_speed_sensitivities`), the state
    matrix differentiated by central differences of the family of the changed case.

    Returns
    -------
    (railcore.sensitivity.SensitivityTable, list of (path, reason) left out)
    """
    from railcore.sensitivity import case_family_of, case_parameters, critical_speed_sensitivities

    analysis = vehicle_critical_speed(case, model) if analysis is None else analysis
    crit = analysis.result.critical_speed
    if crit is None:
        raise ValueError(f"{case.origin}: no critical speed in [{case.speed.V_min:g}, {case.speed.V_max:g}] m/s: "
                         "nothing to differentiate")
    skipped: list[tuple[str, str]] = []
    if paths is None:
        paths, skipped = sensitivity_paths(case)
    n = len(paths)
    count = [0]

    def model_family(c):
        count[0] += 1
        if progress is not None:
            progress(f"  sensitivities: family {count[0]} of {2 * n} ({model})")
        return vehicle_family(c, model)

    table = critical_speed_sensitivities(case_family_of(case, model_family), case_parameters(case, paths),
                                         crit.speed, frequency_hz=crit.frequency_hz,
                                         zeta_min=analysis.result.zeta_min)
    return table, skipped


__all__ = ["COORDINATE_PAIR", "LINEARIZATIONS", "SteadyRun", "VehicleCriticalSpeed", "coordinate_pair", "format_vehicle_table",
           "multiplicity", "plot_vehicle_analysis",
           "sensitivity_paths", "steady_run", "vehicle_critical_speed", "vehicle_family", "vehicle_sensitivities",
           "vehicle_summary"]
