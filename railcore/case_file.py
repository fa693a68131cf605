"""Reading and validating case files (TOML).

A case is either a built-in name (``railhunt cases`` lists them) or a path to a
TOML file. Every key is checked: a missing required key, an unknown key (a typo
must never fall back to a default), a wrong type, a non-finite number or a value
outside its range raises :class:`railcore.errors.CaseError` with one message
naming the file, the key, the value and the allowed range.

The schema is documented in ``docs/case_files.md``; :data:`SCHEMA` below is the
single source of truth for it.

A case read here keeps its tables as written (:class:`railcore.case_document.CaseDocument`,
``case.document``), so that a parameter can be read and changed by its case-file path, the TOML
table path and key (``"wheelset.gamma"``, ``"primary.k_x_p"``): :func:`get_parameter`
and :func:`with_parameters`, which re-runs this reader on the changed tables and so validates
exactly as a case file is validated. :func:`parameter_paths` lists the valid paths.

Bogie and car cases (``model = "bogie"``, ``"car"``) are described by components: a table of
defaults per component kind (:data:`VEHICLE_KEYS`), overridden per component and side
(``[wheelset.w3]``, ``[primary.w2.left]``), resolved into a :class:`railcore.vehicle.Vehicle` with
the static axle loads from the masses (:func:`railcore.vehicle.static_axle_loads`). Their
parameter paths are those of :func:`vehicle_schema` (``"wheelset.w3.gamma"``). The linear analysis
runs them in both models; a command that does not yet says so through
:func:`require_model_implementation`.
"""

from __future__ import annotations

import copy
import difflib
import functools
import math
import sys
import weakref
from collections.abc import Mapping
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

from railcore.case_document import CaseDocument
from railcore.creep.contact_coefficients import CREEP_COEFFICIENT_MODES
from railcore.creep.saturation import SATURATION_LAWS
from railcore.flange import COOPERRIDER_FLANGE_CLEARANCE, COOPERRIDER_FLANGE_STIFFNESS
from railcore.errors import CaseError, ModelError
from railcore.identity_cache import IdentityCache
from railcore.parameters import (
    GRAVITY,
    ConicalProfile,
    Creep,
    Material,
    PrimarySuspension,
    SpeedRange,
    SuspendedWheelsetCase,
    WheelRailProfiles,
    Wheelset,
)
from railcore.profiles import INCLINATION_1_40
from railcore.trainset import (CAR_NAME as _CAR, COUPLER_KEYS, COUPLER_NAME as _COUPLER, TRAINSET_KEYS, TRAINSET_TABLES,
                               Coupler, TrainsetCase, trainset_vehicle)

if TYPE_CHECKING:  # pragma: no cover - for annotations only
    from railcore.vehicle import VehicleCase

_REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One key of the schema: its type, default and allowed range."""

    kind: str  # "float", "int", "str"
    default: Any = _REQUIRED
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    unit: str = ""
    doc: str = ""

    def allowed(self) -> str:
        """Human-readable allowed range."""
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind == "str":
            return "a string"
        lo = "" if self.low is None else f"{self.low:g} {'<' if self.low_open else '<='} "
        hi = "" if self.high is None else f" {'<' if self.high_open else '<='} {self.high:g}"
        noun = "an integer" if self.kind == "int" else "a finite number"
        rng = f"{lo}value{hi}" if (lo or hi) else ""
        return noun + (f" with {rng}" if rng else "") + (f" ({self.unit})" if self.unit else "")


def _pos(unit: str, doc: str, default: Any = _REQUIRED) -> Key:
    return Key("float", default, low=0.0, low_open=True, unit=unit, doc=doc)


def _nonneg(unit: str, doc: str, default: Any = _REQUIRED) -> Key:
    return Key("float", default, low=0.0, unit=unit, doc=doc)


SCHEMA: dict[str, dict[str, Key]] = {
    "case": {
        "name": Key("str", doc="case name"),
        "model": Key("str", choices=("suspended_wheelset", "bogie", "car", "trainset"),
                     doc="vehicle model: one suspended wheelset; a bogie under a fixed body; a car "
                         "(see \"Vehicles\" below); N cars and their couplers (\"Trainsets\")"),
        "kinematics": Key("str", "exact", choices=("exact", "textbook"),
                          doc="contact kinematics of the native linkage model"),
        "description": Key("str", "", doc="free text"),
        "source": Key("str", "", doc="where the numbers come from"),
    },
    "wheelset": {
        "m_w": _pos("kg", "wheelset mass"),
        "I_x_w": _pos("kg m^2", "roll moment of inertia"),
        "I_y_w": _nonneg("kg m^2", "spin moment of inertia (0: no gyroscopic coupling)"),
        "I_z_w": _pos("kg m^2", "yaw moment of inertia"),
        "r_0": _pos("m", "nominal rolling radius (profiles: the tape circle is at r_0 from the axle)"),
        "a": _pos("m", "half the distance between the contact points", default=None),
        "W": _pos("N", "vertical axle load (default m_w * g)", default=None),
        "profile": Key("str", choices=("conical", "profiles"),
                       doc="wheel/rail profile pair: cones on knife edges, or real profiles ([profiles])"),
        "gamma": Key("float", None, low=0.0, high=0.5, low_open=True, high_open=True, unit="-",
                     doc="conicity (tread slope dr/dy)"),
    },
    "creep": {
        "f11": _pos("N", "lateral creep coefficient", default=None),
        "f12": _nonneg("N m", "lateral/spin creep coefficient", default=None),
        "f22": _nonneg("N m^2", "spin creep coefficient", default=None),
        "f33": _pos("N", "longitudinal creep coefficient", default=None),
        "reduction": Key("float", 1.0, low=0.0, high=1.0, low_open=True, unit="-",
                         doc="creep reduction factor applied to all coefficients"),
    },
    "material": {
        "E": _pos("Pa", "Young's modulus of wheel and rail", default=None),
        "nu": Key("float", None, low=0.0, high=0.5, high_open=True, unit="-",
                  doc="Poisson's ratio of wheel and rail"),
        "E_w": _pos("Pa", "Young's modulus of the wheel", default=None),
        "nu_w": Key("float", None, low=0.0, high=0.5, high_open=True, unit="-",
                    doc="Poisson's ratio of the wheel"),
        "E_r": _pos("Pa", "Young's modulus of the rail", default=None),
        "nu_r": Key("float", None, low=0.0, high=0.5, high_open=True, unit="-",
                    doc="Poisson's ratio of the rail"),
        "R_r": _pos("m", "rail crown radius (Hertz needs a finite curvature)", default=None),
    },
    "profiles": {
        "wheel": Key("str", doc="wheel profile: a built-in profile name or a .prw file (path relative "
                                "to the case file's folder)"),
        "rail": Key("str", doc="rail profile: a built-in profile name or a .prr file (path relative "
                               "to the case file's folder)"),
        "gauge": _pos("m", "track gauge between the gauge faces at gauge_depth below the top of rail",
                      default=1.435),
        "gauge_depth": _pos("m", "depth below the top of rail at which the gauge is measured", default=0.014),
        "rail_inclination": Key("float", INCLINATION_1_40, low=-0.1, high=0.1, unit="rad",
                                doc="cant of the rails towards the track centre (1:40 = atan(1/40))"),
        "flange_back_distance": _pos("m", "distance between the backs of the two wheel flanges",
                                     default=1.360),
        "y_max": Key("float", 0.010, low=0.0, high=0.03, low_open=True, unit="m",
                     doc="half-range of the contact table in y"),
        "n_table": Key("int", 201, low=3, high=100001, doc="entries of the contact table (odd: y = 0 is one)"),
    },
    "primary": {
        "k_x_p": _nonneg("N/m", "longitudinal stiffness per axlebox"),
        "k_y_p": _nonneg("N/m", "lateral stiffness per axlebox"),
        "k_z_p": _nonneg("N/m", "vertical stiffness per axlebox", default=0.0),
        "c_x_p": _nonneg("N s/m", "longitudinal damping per axlebox"),
        "c_y_p": _nonneg("N s/m", "lateral damping per axlebox"),
        "c_z_p": _nonneg("N s/m", "vertical damping per axlebox", default=0.0),
        "d_p": _pos("m", "lateral semi-distance between the axleboxes"),
    },
    "speed": {
        "V_min": _pos("m/s", "lowest forward speed searched"),
        "V_max": _pos("m/s", "highest forward speed searched"),
        "n_scan": Key("int", 40, low=3, high=100000, doc="scan points before refinement"),
    },
    "contact_forces": {
        "saturation": Key("str", "shen_hedrick_elkins", choices=tuple(SATURATION_LAWS),
                          doc="creep saturation law applied to the linear creep forces (\"linear\": none)"),
        "mu": _pos("-", "friction coefficient of the saturation law", default=0.3),
        "flange": Key("str", "auto", choices=("auto", "spring", "none"),
                      doc="lateral flange contact: \"auto\" a dead-band spring for conical treads, none for "
                          "real profiles (their flange is in the contact table); \"spring\"; \"none\""),
        "flange_clearance": _pos("m", "flange clearance of the dead-band spring", default=COOPERRIDER_FLANGE_CLEARANCE),
        "flange_stiffness": _pos("N/m", "stiffness of the dead-band spring", default=COOPERRIDER_FLANGE_STIFFNESS),
        "flange_smoothing": _nonneg("m", "smoothing width of the spring's corners (0: sharp)", default=0.0),
        "creep_coefficients": Key("str", "frozen", choices=CREEP_COEFFICIENT_MODES,
                                  doc="\"frozen\": the case's creep coefficients everywhere; \"hertz\": Hertz and "
                                      "Kalker at each contact (profile cases with [material])"),
    },
}

_REQUIRED_SECTIONS = ("case", "wheelset", "primary", "speed")


def _check_value(source: str, section: str, name: str, key: Key, value: Any) -> Any:
    where = f"{section}.{name}"
    if key.kind == "str":
        if not isinstance(value, str):
            raise CaseError(source, where, f"got {value!r}, expected {key.allowed()}")
        if key.choices is not None and value not in key.choices:
            raise CaseError(source, where, f"got {value!r}, expected {key.allowed()}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CaseError(source, where, f"got {value!r}, expected {key.allowed()}")
    if key.kind == "int" and not isinstance(value, int):
        raise CaseError(source, where, f"got {value!r}, expected {key.allowed()}")
    if not math.isfinite(value):
        raise CaseError(source, where, f"got {value!r}, expected {key.allowed()}")
    too_low = key.low is not None and (value <= key.low if key.low_open else value < key.low)
    too_high = key.high is not None and (value >= key.high if key.high_open else value > key.high)
    if too_low or too_high:
        raise CaseError(source, where, f"got {value!r}, expected {key.allowed()}")
    return float(value) if key.kind == "float" else int(value)


def _read_section(source: str, data: Mapping[str, Any], section: str) -> dict[str, Any]:
    raw = data.get(section, {})
    if not isinstance(raw, Mapping):
        raise CaseError(source, section, f"expected a table [{section}], got {raw!r}")
    spec = SCHEMA[section]
    for name in raw:
        if name not in spec:
            raise CaseError(source, f"{section}.{name}",
                            f"unknown key; allowed keys in [{section}]: {', '.join(spec)}")
    out: dict[str, Any] = {}
    for name, key in spec.items():
        if name in raw:
            out[name] = _check_value(source, section, name, key, raw[name])
        elif key.default is _REQUIRED:
            raise CaseError(source, f"{section}.{name}",
                            f"missing required key ({key.doc}; {key.allowed()})")
        else:
            out[name] = key.default
    return out


def _material(source: str, m: dict[str, Any], conical: bool) -> Material:
    pairs = {"E": ("E_w", "E_r"), "nu": ("nu_w", "nu_r")}
    values = {}
    for common, (w, r) in pairs.items():
        if m[common] is not None:
            for specific in (w, r):
                if m[specific] is not None:
                    raise CaseError(source, f"material.{specific}",
                                    f"given together with material.{common}; give either "
                                    f"{common} or both {w} and {r}")
            values[w] = values[r] = m[common]
        else:
            for specific in (w, r):
                if m[specific] is None:
                    raise CaseError(source, f"material.{specific}",
                                    f"missing required key; give material.{common} or both {w} and {r}")
                values[specific] = m[specific]
    key = SCHEMA["material"]["R_r"]
    if conical and m["R_r"] is None:
        raise CaseError(source, "material.R_r", f"missing required key ({key.doc}; {key.allowed()})")
    if not conical and m["R_r"] is not None:
        raise CaseError(source, "material.R_r",
                        f"got {m['R_r']!r}, but R_r is not allowed with wheelset.profile = 'profiles': the "
                        "transverse curvature of the rail at the contact comes from the rail profile")
    return Material(R_r=m["R_r"], **values)


def _creep(source: str, data: Mapping[str, Any], wheelset: Wheelset) -> Creep:
    c, material = _creep_tables(source, data, wheelset.is_conical)
    return _creep_of(source, data, c, material, wheelset, "profiles")


def _creep_tables(source: str, data: Mapping[str, Any], conical: bool) -> tuple[dict, Material | None]:
    """[creep] as read, and the [material] of Hertz + Kalker when the case gives one (not both)."""
    c = _read_section(source, data, "creep")
    if "material" not in data:
        return c, None
    given = [k for k in ("f11", "f12", "f22", "f33") if c[k] is not None]
    if given:
        raise CaseError(source, f"creep.{given[0]}",
                        "creep coefficients given together with [material]; give either "
                        "f11, f12, f22, f33 or [material] (then only creep.reduction is allowed)")
    return c, _material(source, _read_section(source, data, "material"), conical)


def _creep_of(source: str, data: Mapping[str, Any], c: dict, material: Material | None,
              wheelset: Wheelset, path: str) -> Creep:
    """The creep coefficients of a wheelset's contacts: [creep] as given (``c``, read), or Hertz
    and Kalker from ``material`` at the wheelset's static load ``W`` and its centred contact
    (a vehicle calls it per wheelset and side; ``path`` names the profiles in errors)."""
    from railcore.creep.coefficients import CreepCoefficients

    if material is not None:
        from railcore.contact_loads import hertz_curvature_sums, static_creep_coefficients

        if not wheelset.is_conical:
            A, B = hertz_curvature_sums(wheelset, material)
            if not (A > 0.0 and B > 0.0):
                c0 = wheelset.profile.centred.left
                raise CaseError(source, path,
                                f"the centred contact is not Hertzian (curvature sums A = {A:.6g} 1/m, "
                                f"B = {B:.6g} 1/m, both must be > 0; wheel {c0.kappa_wheel:.6g} 1/m, rail "
                                f"{c0.kappa_rail:.6g} 1/m across): [material] cannot give creep coefficients; "
                                "give [creep] f11, f12, f22, f33")
        try:
            coefficients = static_creep_coefficients(wheelset, material)
        except ValueError as exc:  # e.g. Kalker's spin coefficient C33 not tabulated for this nu
            raise CaseError(source, "material.nu", f"cannot compute the creep coefficients: {exc}") from None
        return Creep(coefficients.scaled(c["reduction"]), c["reduction"], "hertz-kalker", material)
    if "creep" not in data:
        raise CaseError(source, "creep", "missing table: give [creep] f11, f12, f22, f33 or [material]")
    for k in ("f11", "f12", "f22", "f33"):
        if c[k] is None:
            raise CaseError(source, f"creep.{k}",
                            f"missing required key ({SCHEMA['creep'][k].doc}; {SCHEMA['creep'][k].allowed()})")
    raw = CreepCoefficients(f11=c["f11"], f12=c["f12"], f22=c["f22"], f33=c["f33"])
    return Creep(raw.scaled(c["reduction"]), c["reduction"], "given", None)


# --------------------------------------------------------------------------------------------------
# [profiles]
# --------------------------------------------------------------------------------------------------

#: Position of the flange back in the profile frame assumed for wheel files given by path, m:
#: the EN 13715 / S1002 convention (tape circle 70 mm from the back of the flange).
WHEEL_FLANGE_BACK = -0.070


def builtin_profile_names() -> list[str]:
    """Names of the profiles shipped with railhunt (file stems in ``railcore/data/profiles``)."""
    return list(_builtin_profile_names())


@functools.lru_cache(maxsize=1)
def _builtin_profile_names() -> tuple[str, ...]:
    # the package's own data: listed once per process, not once per profile read
    from railcore.profiles import PROFILE_DIR

    return tuple(sorted(Path(p).stem for p in Path(PROFILE_DIR).iterdir() if p.suffix.lower() in (".prw", ".prr")))


def _read_profile(source: str, key: str, value: str, kind: str, base_dir: Path, where: str | None = None):
    """The Profile named by [profiles] wheel/rail ``value``, and its resolved path.

    Built-in names are read as :func:`railcore.profiles.manchester_benchmark_profiles` reads
    them (the MBench UIC60 file is already canted 1:40, so its ``inclination`` is atan(1/40));
    files given by path: wheels with the flange back at ``WHEEL_FLANGE_BACK``, rails with no
    cant in the data (``inclination = 0``, the track's ``rail_inclination`` cants them).
    """
    from railcore.profiles import PROFILE_DIR, manchester_benchmark_profiles, read_simpack_profile

    where = f"profiles.{key}" if where is None else where
    builtin = builtin_profile_names()
    if value in builtin:
        if value in ("MBench_S1002_v3", "MBench_UIC60_v3"):
            wheel, rail = manchester_benchmark_profiles()
            profile = wheel if value == "MBench_S1002_v3" else rail
        else:  # pragma: no cover - only the benchmark pair is shipped now
            ext = ".prw" if (Path(PROFILE_DIR) / f"{value}.prw").exists() else ".prr"
            profile = read_simpack_profile(Path(PROFILE_DIR) / f"{value}{ext}", flange_back=WHEEL_FLANGE_BACK)
        path = Path(profile.source if Path(profile.source).is_absolute() else Path(PROFILE_DIR) / profile.source)
    else:
        path = Path(value)
        if not path.is_absolute():
            path = base_dir / path
        if not path.is_file():
            raise CaseError(source, where, f"got {value!r}: no such profile file ({path.absolute()}) and no built-in "
                            f"profile of that name; built-in profiles: {', '.join(builtin)}")
        try:
            profile = read_simpack_profile(path, flange_back=WHEEL_FLANGE_BACK, inclination=0.0)
        except OSError as exc:
            raise CaseError(source, where, f"cannot read {path} ({exc.strerror})") from None
        except CaseError as exc:
            raise CaseError(source, where, f"bad profile file {path}: {exc}") from None
    if profile.kind != kind:
        raise CaseError(source, where, f"got {value!r}, a {profile.kind} profile; expected a {kind} profile "
                        f"({'.prw' if kind == 'wheel' else '.prr'})")
    return profile, str(path)


def _profiles(source: str, data: Mapping[str, Any], r_0: float, base_dir: Path,
              wheel_name: str | None = None, wheel_where: str | None = None,
              hollow: tuple = (0.0, 0.0, 0.0), hollow_where: str = "") -> WheelRailProfiles:
    """The profile pair of [profiles]; ``wheel_name`` (given at ``wheel_where``) replaces its wheel,
    worn by ``hollow`` = (depth, half-width, shoulder), m (:func:`railcore.profile_wear.hollowed_wheel`)."""
    p = dict(_read_section(source, data, "profiles"))
    if p["n_table"] % 2 == 0:
        raise CaseError(source, "profiles.n_table",
                        f"got {p['n_table']!r}, expected an odd integer (y = 0 must be a table entry)")
    if wheel_name is not None:
        p["wheel"] = wheel_name
    wheel, wheel_path = _read_profile(source, "wheel", p["wheel"], "wheel", base_dir, where=wheel_where)
    rail, rail_path = _read_profile(source, "rail", p["rail"], "rail", base_dir)
    # The profiles as read are the same objects while their files are unchanged (read_simpack_profile
    # caches them by path, size and modification time), so a pair of the same profile objects, table
    # settings, layout and wear is the pair built before: a study's every sample would otherwise
    # place, hash and check the same contact table again (with_parameters reads the whole case).
    return _PAIRS.get((wheel, rail), (wheel_path, rail_path, r_0, hollow, tuple(sorted(p.items()))),
                      lambda: _new_profiles(source, p, r_0, wheel, wheel_path, rail, rail_path, hollow, hollow_where))


#: :func:`_profiles`' pairs built in this process, by the profile objects (by identity), paths, r_0,
#: wear and the [profiles] values: see :func:`_profiles`
_PAIRS = IdentityCache(64, "railcore.case_file profile pairs")


def _new_profiles(source: str, p: dict, r_0: float, wheel, wheel_path: str, rail, rail_path: str, hollow: tuple,
                  hollow_where: str) -> WheelRailProfiles:
    """:func:`_profiles`' pair built and its contact table checked (``p``: the [profiles] values read)."""
    from railcore.profiles import TrackLayout

    p = dict(p)
    if hollow[0] > 0.0:
        from railcore.profile_wear import hollow_suffix, hollowed_wheel

        try:
            wheel = hollowed_wheel(wheel, *hollow)
        except CaseError as exc:
            raise CaseError(source, hollow_where, exc.detail) from None
        p["wheel"] = p["wheel"] + hollow_suffix(*hollow)  # the pair's name tells the worn wheel apart
    layout = TrackLayout(gauge=p["gauge"], gauge_depth=p["gauge_depth"], rail_inclination=p["rail_inclination"],
                         flange_back_distance=p["flange_back_distance"], r0=r_0)
    profiles = WheelRailProfiles(wheel_name=p["wheel"], rail_name=p["rail"], wheel_path=wheel_path,
                                 rail_path=rail_path, layout=layout, y_max=p["y_max"], n_table=p["n_table"],
                                 wheel=wheel, rail=rail)
    hint = (f"check gauge ({p['gauge']:g} m), gauge_depth, rail_inclination, flange_back_distance "
            f"({p['flange_back_distance']:g} m) and y_max ({p['y_max']:g} m)")
    try:
        table = profiles.table()
    except (ValueError, RuntimeError) as exc:  # CaseError is a ValueError (e.g. no gauge point)
        raise CaseError(source, "profiles", f"the wheel does not touch the rail: contact search failed "
                        f"({exc}); {hint}") from None
    for c in table.contacts:
        for side in (c.left, c.right):
            if side.edge:
                name = "left" if side.side > 0 else "right"
                raise CaseError(source, "profiles",
                                f"the wheel does not touch the rail properly: at y = {c.y * 1e3:+.3f} mm the "
                                f"{name} contact is at the end of the searched wheel profile (u = "
                                f"{side.u_wheel * 1e3:+.2f} mm), i.e. the wheel runs off the rail; {hint}")
    return profiles


def _wheelset(source: str, data: Mapping[str, Any], case: dict[str, Any], base_dir: Path) -> Wheelset:
    w = _read_section(source, data, "wheelset")
    W = w["W"] if w["W"] is not None else w["m_w"] * GRAVITY
    spec = SCHEMA["wheelset"]
    if w["profile"] == "conical":
        for k in ("a", "gamma"):
            if w[k] is None:
                raise CaseError(source, f"wheelset.{k}",
                                f"missing required key ({spec[k].doc}; {spec[k].allowed()})")
        if "profiles" in data:
            raise CaseError(source, "profiles", "a [profiles] table is given but wheelset.profile = 'conical'; "
                            "set profile = \"profiles\" (then without gamma and a) or remove [profiles]")
        wheelset = Wheelset(m_w=w["m_w"], I_x_w=w["I_x_w"], I_y_w=w["I_y_w"], I_z_w=w["I_z_w"],
                            r_0=w["r_0"], a=w["a"], W=W, profile=ConicalProfile(gamma=w["gamma"]))
        if wheelset.r_0 * wheelset.gamma >= wheelset.a:
            raise CaseError(source, "wheelset.gamma",
                            f"got {wheelset.gamma!r}: the contact normals must meet above the axle, "
                            f"which needs r_0 * gamma < a (here r_0 * gamma = {wheelset.r_0 * wheelset.gamma:g} m, "
                            f"a = {wheelset.a:g} m)")
        return wheelset
    for k in ("gamma", "a"):
        if w[k] is not None:
            raise CaseError(source, f"wheelset.{k}",
                            f"got {w[k]!r}, but {k} is not allowed with profile = 'profiles': it follows from "
                            "the profiles (the contact table at y = 0)")
    if "profiles" not in data:
        raise CaseError(source, "profiles", "missing required table [profiles] (wheelset.profile = 'profiles'): "
                        "give at least wheel and rail")
    if case["kinematics"] != "exact":
        raise CaseError(source, "case.kinematics",
                        f"got {case['kinematics']!r}, expected 'exact' for wheelset.profile = 'profiles': the "
                        "textbook kinematics linearise cones on knife-edge rails about one conicity, which "
                        "real profiles do not have")
    profiles = _profiles(source, data, w["r_0"], base_dir)
    return Wheelset(m_w=w["m_w"], I_x_w=w["I_x_w"], I_y_w=w["I_y_w"], I_z_w=w["I_z_w"],
                    r_0=w["r_0"], a=profiles.a, W=W, profile=profiles)


def case_from_mapping(data: Mapping[str, Any], source: str = "<mapping>",
                      base_dir: str | Path | None = None) -> SuspendedWheelsetCase | VehicleCase:
    """Build and validate a case from a parsed TOML mapping.

    ``case.model = "suspended_wheelset"`` gives a :class:`railcore.parameters.SuspendedWheelsetCase`
    (a :class:`railcore.vehicle.SuspendedWheelsetCaseWithForces` when the file has
    ``[contact_forces]``); ``"bogie"`` and ``"car"`` a :class:`railcore.vehicle.VehicleCase`, read
    by components (``docs/case_files.md``, "Vehicles").

    Parameters
    ----------
    data : mapping
        The TOML document as nested mappings.
    source : str
        Used in error messages (normally the file name).
    base_dir : path, optional
        Folder that relative profile paths in [profiles] are taken from (the case
        file's folder; default: the current directory).

    Raises
    ------
    CaseError
        On any missing, unknown, mistyped or out-of-range key.
    """
    return _case_from_mapping(data, source, base_dir)


def _case_from_mapping(data: Mapping[str, Any], source: str, base_dir: str | Path | None,
                       document: CaseDocument | None = None):
    """:func:`case_from_mapping`; ``document``: ``data`` as a :class:`CaseDocument` already (a private
    copy that nothing changes, as :func:`with_parameters` makes it), kept on the case instead of a
    new deep copy of ``data``."""
    base_dir = Path(".") if base_dir is None else Path(base_dir)
    header = data.get("case")
    if isinstance(header, Mapping) and header.get("model") == "trainset":
        return read_trainset(data, source, base_dir)  # N cars and their couplers (docs/trainsets.md)
    if isinstance(header, Mapping) and header.get("model") in VEHICLE_MODELS:
        return _vehicle_case(data, source, base_dir, document)
    for section in data:
        if section not in SCHEMA:
            raise CaseError(source, section,
                            f"unknown table [{section}]; allowed tables: {', '.join(SCHEMA)}")
    for section in _REQUIRED_SECTIONS:
        if section not in data:
            raise CaseError(source, section, f"missing required table [{section}]")
    case = _read_section(source, data, "case")
    wheelset = _wheelset(source, data, case, base_dir)
    creep = _creep(source, data, wheelset)
    p = _read_section(source, data, "primary")
    primary = PrimarySuspension(**p)
    s = _read_section(source, data, "speed")
    if s["V_min"] >= s["V_max"]:
        raise CaseError(source, "speed.V_max",
                        f"got V_max = {s['V_max']!r} <= V_min = {s['V_min']!r}; expected V_min < V_max (m/s)")
    speed = SpeedRange(**s)
    fields = dict(
        name=case["name"], wheelset=wheelset, creep=creep, primary=primary, speed=speed,
        kinematics=case["kinematics"], description=case["description"], source=case["source"],
        origin=source, model=case["model"],
        document=CaseDocument.from_mapping(data, base_dir) if document is None else document,
    )
    if "contact_forces" in data:  # without the table: contact_forces is not set, today's defaults apply
        from railcore.vehicle import SuspendedWheelsetCaseWithForces

        forces = _contact_forces(source, data, "contact_forces", conical=wheelset.is_conical)
        return SuspendedWheelsetCaseWithForces(**fields, contact_forces=forces)
    return SuspendedWheelsetCase(**fields)


def _contact_forces(source: str, data: Mapping[str, Any], path: str, conical: bool):
    """The :class:`railcore.contact_model.ContactForceModel` of ``[contact_forces]`` (its defaults for
    a missing table); ``conical``: the flange "auto" is a dead-band spring (cones on knife edges have
    no flange of their own), else none (real profiles carry the flange in the contact table)."""
    from railcore.contact_model import ContactForceModel
    from railcore.flange import FlangeContact

    c = _read_section(source, data, "contact_forces")
    raw = data.get("contact_forces", {})
    spring = c["flange"] == "spring" or (c["flange"] == "auto" and conical)
    if not spring:
        for k in ("flange_clearance", "flange_stiffness", "flange_smoothing"):
            if k in raw:
                raise CaseError(source, f"{path}.{k}",
                                f"got {raw[k]!r}, but there is no flange spring (flange = {c['flange']!r}"
                                + (" on real profiles, whose flange is in the contact table" if c["flange"] == "auto"
                                   else "") + "); set flange = \"spring\" or remove the key")
    try:
        flange = FlangeContact(c["flange_clearance"], c["flange_stiffness"], c["flange_smoothing"]) if spring else None
    except ValueError as exc:
        raise CaseError(source, f"{path}.flange_smoothing", str(exc)) from None
    return ContactForceModel(c["saturation"], c["mu"], flange, creep_coefficients=c["creep_coefficients"])


def read_case_file(path: str | Path) -> SuspendedWheelsetCase | VehicleCase:
    """Read and validate a TOML case file.

    Raises
    ------
    CaseError
        If the file cannot be read, is not valid TOML, or fails validation.
    """
    path = Path(path)
    source = str(path)
    try:
        text = path.read_bytes()
    except OSError as exc:
        raise CaseError(source, "", f"cannot read file ({exc.strerror})") from None
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise CaseError(source, "", f"not a valid TOML file ({exc})") from None
    return case_from_mapping(data, source, base_dir=path.parent)


def _kind_of_case(text: str) -> tuple[bool, bool]:
    """(a profile case, a vehicle case) of a case file's text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return False, False
    wheelset = data.get("wheelset", {})
    header = data.get("case", {})
    vehicle = isinstance(header, Mapping) and header.get("model") in VEHICLE_MODELS + ("trainset",)
    return isinstance(wheelset, Mapping) and wheelset.get("profile") == "profiles", vehicle


def builtin_case_names(include_profile_cases: bool = False, include_vehicle_cases: bool = False) -> list[str]:
    """Names of the cases shipped with railhunt (file stems in ``railcore/cases``).

    Cases with real wheel/rail profiles (``wheelset.profile = "profiles"``) are
    listed only with ``include_profile_cases=True`` (as ``railhunt cases`` and
    ``railhunt validate`` ask for them); without it, the conical cases only.
    Vehicle cases (``model = "bogie"`` or ``"car"``) are listed only with
    ``include_vehicle_cases=True`` (``railhunt cases`` and ``railhunt validate`` ask for them). :func:`load_case` finds every built-in case by name.
    """
    folder = resources.files("railcore.cases")
    names = []
    for p in folder.iterdir():
        if not p.name.endswith(".toml"):
            continue
        profile, vehicle = _kind_of_case(p.read_text(encoding="utf-8"))
        if (profile and not include_profile_cases and not vehicle) or (vehicle and not include_vehicle_cases):
            continue
        names.append(p.name[:-5])
    return sorted(names)


def load_case(name_or_path: str | Path) -> SuspendedWheelsetCase | VehicleCase:
    """Load a built-in case by name, or a case file by path.

    Raises
    ------
    CaseError
        If it is neither a built-in name nor a readable, valid case file.
    """
    text = str(name_or_path)
    if text in builtin_case_names(include_profile_cases=True, include_vehicle_cases=True):
        folder = resources.files("railcore.cases")
        resource = folder / f"{text}.toml"
        data = tomllib.loads(resource.read_text(encoding="utf-8"))
        return case_from_mapping(data, f"<built-in {text}>", base_dir=Path(str(folder)))
    path = Path(text)
    if not path.exists():
        raise CaseError(text, "", "no such file and no built-in case of that name; built-in cases: "
                        + ", ".join(builtin_case_names(include_profile_cases=True, include_vehicle_cases=True)))
    return read_case_file(path)


@dataclass(frozen=True)
class CaseHeader:
    """The ``[case]`` table of a case file, validated, without the rest of the case.

    name : the built-in name (file stem); title : ``case.name``; model, kinematics, description,
    source : as in :class:`railcore.parameters.SuspendedWheelsetCase`.
    """

    name: str
    title: str
    model: str
    kinematics: str
    description: str
    source: str


def builtin_case_header(name: str) -> CaseHeader:
    """The ``[case]`` table of the built-in case ``name``, read and validated on its own.

    For listings (``railhunt cases``): unlike :func:`load_case` it builds nothing else, so a
    profile case costs no contact table. The rest of the file is validated when the case is
    loaded.

    Raises
    ------
    CaseError
        If ``name`` is not a built-in case, or its ``[case]`` table is invalid.
    """
    names = builtin_case_names(include_profile_cases=True, include_vehicle_cases=True)
    if name not in names:
        raise CaseError(name, "", "no built-in case of that name; built-in cases: " + ", ".join(names))
    source = f"<built-in {name}>"
    data = tomllib.loads((resources.files("railcore.cases") / f"{name}.toml").read_text(encoding="utf-8"))
    if "case" not in data:
        raise CaseError(source, "case", "missing required table [case]")
    c = _read_section(source, data, "case")
    return CaseHeader(name=name, title=c["name"], model=c["model"], kinematics=c["kinematics"],
                      description=c["description"], source=c["source"])


# --------------------------------------------------------------------------------------------------
# Vehicles: bogie and car cases by components
# --------------------------------------------------------------------------------------------------

#: Case models described by components (``railcore.vehicle.Vehicle``); the suspended wheelset is read
#: by the tables of :data:`SCHEMA`.
VEHICLE_MODELS = ("bogie", "car")

#: The wheel's tread-hollowing keys (railcore.profile_wear), given per kind, wheelset or side.
HOLLOW_KEYS = ("hollow_depth", "hollow_half_width", "hollow_shoulder")

#: Keys of the component kinds of a vehicle case: the defaults of every component of that kind
#: (``[wheelset]``), overridden per component (``[wheelset.w3]``) and, where it matters, per side
#: (``[primary.w2.left]``); see :func:`vehicle_schema` and ``docs/case_files.md``, "Vehicles".
VEHICLE_KEYS: dict[str, dict[str, Key]] = {
    "wheelset": {
        "m_w": _pos("kg", "wheelset mass m^wj"),
        "I_x_w": _pos("kg m^2", "roll moment of inertia I_x^wj"),
        "I_y_w": _nonneg("kg m^2", "spin moment of inertia I_y^wj (0: no gyroscopic coupling)"),
        "I_z_w": _pos("kg m^2", "yaw moment of inertia I_z^wj"),
        "r_0": _pos("m", "nominal rolling radius r_0^wj (profiles: the tape circle is at r_0 from the axle)"),
        "profile": Key("str", choices=("conical", "profiles"),
                       doc="cones on knife edges, or real profiles (the rails and track of [profiles])"),
        "a": _pos("m", "half the distance between the contact points (conical only)", default=None),
        "gamma": Key("float", None, low=0.0, high=0.5, low_open=True, high_open=True, unit="-",
                     doc="conicity gamma^wj (conical only)"),
        "wheel": Key("str", None, doc="wheel profile of both wheels (profiles only; default profiles.wheel): a "
                                      "built-in name or a .prw path; per side in [wheelset.wJ.left]/[.right]"),
        # tread hollowing of the wheel profile (railcore.profile_wear, eq. W1), per side too
        "hollow_depth": Key("float", 0.0, low=0.0, high=0.003, unit="m",
                            doc="tread hollowing depth d of the wheel (profiles only; railcore.profile_wear)"),
        "hollow_half_width": Key("float", 0.012, low=0.0, high=0.04, low_open=True, unit="m",
                                 doc="half-width a of the hollow band's bottom, about the tape circle"),
        "hollow_shoulder": Key("float", 0.010, low=0.0, high=0.04, low_open=True, unit="m",
                               doc="width b of each C2 shoulder of the hollow band"),
    },
    "bogie": {
        "m_b": _pos("kg", "bogie frame mass m^bk"),
        "I_x_b": _pos("kg m^2", "roll moment of inertia I_x^bk"),
        "I_y_b": _pos("kg m^2", "pitch moment of inertia I_y^bk"),
        "I_z_b": _pos("kg m^2", "yaw moment of inertia I_z^bk"),
        "l_x_b": _pos("m", "half wheelbase l_x^bk: bogie centre to each of its axles, along x"),
        "l_y_b": _pos("m", "lateral semi-spacing l_y^bk of the primary suspension: track centreline to the "
                           "primary spring of each axlebox"),
        "h_b": _pos("m", "height of the frame's CG above the top of rail"),
        "dx_b": Key("float", 0.0, unit="m", doc="CG offset ahead of the bogie centre (static loads)"),
    },
    "carbody": {
        "m_c": _pos("kg", "carbody mass m^c"),
        "I_x_c": _pos("kg m^2", "roll moment of inertia I_x^c"),
        "I_y_c": _pos("kg m^2", "pitch moment of inertia I_y^c"),
        "I_z_c": _pos("kg m^2", "yaw moment of inertia I_z^c"),
        "l_x_c": _pos("m", "half the bogie-centre distance l_x^c: vehicle origin to each bogie centre, along x"),
        "l_y_c": _pos("m", "lateral semi-spacing l_y^c of the secondary suspension: track centreline to the "
                           "secondary spring of each bogie side"),
        "h_c": _pos("m", "height of the carbody's CG above the top of rail"),
        "dx_c": Key("float", 0.0, unit="m", doc="CG offset ahead of the midpoint between the bogie centres"),
        "W_c": _nonneg("N", "vertical load of the fixed body on the bogie, at the bogie centre", default=0.0),
    },
    "primary": {
        "k_x_p": _nonneg("N/m", "longitudinal stiffness per axlebox"),
        "k_y_p": _nonneg("N/m", "lateral stiffness per axlebox"),
        "k_z_p": _nonneg("N/m", "vertical stiffness per axlebox"),
        "c_x_p": _nonneg("N s/m", "longitudinal damping per axlebox", default=0.0),
        "c_y_p": _nonneg("N s/m", "lateral damping per axlebox", default=0.0),
        "c_z_p": _nonneg("N s/m", "vertical damping per axlebox", default=0.0),
        "h_p": _pos("m", "height of the primary suspension above the top of rail (default: the axle, r_0)",
                    default=None),
    },
    "secondary": {
        "k_x_s": _nonneg("N/m", "longitudinal stiffness per bogie side"),
        "k_y_s": _nonneg("N/m", "lateral stiffness per bogie side"),
        "k_z_s": _nonneg("N/m", "vertical stiffness per bogie side"),
        "c_x_s": _nonneg("N s/m", "longitudinal damping per bogie side", default=0.0),
        "c_y_s": _nonneg("N s/m", "lateral damping per bogie side", default=0.0),
        "c_z_s": _nonneg("N s/m", "vertical damping per bogie side", default=0.0),
        "h_s": _pos("m", "height of the secondary suspension above the top of rail"),
    },
    "yaw_damper": {
        "c_yd": _nonneg("N s/m", "damping of the yaw damper along x, per bogie side"),
        "k_yd": _pos("N/m", "series stiffness of the yaw damper"),
        "l_y_yd": _pos("m", "lateral semi-spacing of the yaw dampers: track centreline to each damper"),
        "h_yd": _pos("m", "height of the yaw damper above the top of rail (default: h_s)", default=None),
    },
}

#: Keys of ``[carbody]`` per model: the car's carbody, or the fixed body above a bogie.
_CARBODY_KEYS = {"car": ("m_c", "I_x_c", "I_y_c", "I_z_c", "l_x_c", "l_y_c", "h_c", "dx_c"),
                 "bogie": ("l_y_c", "W_c")}

#: Tables of a vehicle case: the component kinds, then the tables shared with :data:`SCHEMA`.
_VEHICLE_TABLES = ("case", "wheelset", "bogie", "carbody", "primary", "secondary", "yaw_damper",
                   "creep", "material", "profiles", "contact_forces", "speed")
_VEHICLE_REQUIRED = ("case", "wheelset", "bogie", "carbody", "primary", "secondary", "speed")


def _topology(model: str) -> tuple[int, int]:
    from railcore.vehicle import TOPOLOGIES

    return TOPOLOGIES[model]


def _components(model: str, kind: str) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """(component names, side names, keys allowed per side) of a component kind in ``model``."""
    n_w, n_b = _topology(model)
    wheelsets = tuple(f"w{j}" for j in range(1, n_w + 1))
    bogies = tuple(f"b{k}" for k in range(1, n_b + 1))
    return {"wheelset": (wheelsets, ("left", "right"), ("wheel", *HOLLOW_KEYS)),
            "bogie": (bogies, (), ()),
            "carbody": ((), (), ()),
            "primary": (wheelsets, ("left", "right"), tuple(VEHICLE_KEYS["primary"])),
            "secondary": (bogies, ("left", "right"), tuple(VEHICLE_KEYS["secondary"])),
            "yaw_damper": (bogies, ("left", "right"), tuple(VEHICLE_KEYS["yaw_damper"]))}[kind]


def _kind_keys(model: str, kind: str) -> dict[str, Key]:
    keys = VEHICLE_KEYS[kind]
    if kind == "carbody":
        return {k: keys[k] for k in _CARBODY_KEYS[model]}
    return dict(keys)


@functools.lru_cache(maxsize=None)
def vehicle_schema(model: str) -> dict[str, Any]:
    """The schema of a ``model`` case as a tree of tables (nested dicts) and :class:`Key` leaves.

    ``"suspended_wheelset"``: :data:`SCHEMA`. ``"bogie"``, ``"car"``: each component kind with
    its keys, and below it its components (``w1`` .. ``w4``, ``b1``, ``b2``: the same keys) and
    their sides (``left``, ``right``); then [creep], [material], [profiles], [contact_forces],
    [speed] as in :data:`SCHEMA`. Parameter paths (``"wheelset.w3.gamma"``,
    ``"primary.w2.left.k_x_p"``) are paths in this tree. The tree is built once per model and
    shared by every caller (a study resolves its paths for every sample): read it, do not change it.
    """
    if model not in VEHICLE_MODELS:
        return SCHEMA
    tree: dict[str, Any] = {}
    for table in _VEHICLE_TABLES:
        if table not in VEHICLE_KEYS:
            tree[table] = dict(SCHEMA[table])
            continue
        keys = _kind_keys(model, table)
        names, sides, side_keys = _components(model, table)
        node: dict[str, Any] = dict(keys)
        for name in names:
            sub: dict[str, Any] = dict(keys)
            for side in sides:
                sub[side] = {k: keys[k] for k in side_keys}
            node[name] = sub
        tree[table] = node
    return tree


def _plain_keys(node: Mapping[str, Any]) -> list[str]:
    return [k for k, v in node.items() if isinstance(v, Key)]


def _scan_table(source: str, raw: Any, path: str, keys: Mapping[str, Key], subtables: tuple[str, ...],
                what: str) -> tuple[dict[str, tuple[Any, str]], dict[str, Mapping]]:
    """The checked keys of one table (value and the path it was given at) and its subtables."""
    if not isinstance(raw, Mapping):
        raise CaseError(source, path, f"expected a table [{path}], got {raw!r}")
    values: dict[str, tuple[Any, str]] = {}
    subs: dict[str, Mapping] = {}
    for name, value in raw.items():
        if name in keys:
            values[name] = (_check_value(source, path, name, keys[name], value), f"{path}.{name}")
        elif name in subtables:
            if not isinstance(value, Mapping):
                raise CaseError(source, f"{path}.{name}", f"expected a table [{path}.{name}], got {value!r}")
            subs[name] = value
        elif isinstance(value, Mapping):
            allowed = (f"allowed {what}s: {', '.join(subtables)}" if subtables else f"[{path}] has no {what}s")
            raise CaseError(source, f"{path}.{name}", f"unknown {what} [{path}.{name}]; {allowed}"
                            + (" (left at +y)" if what == "side" else ""))
        elif name == "W" and path.startswith("wheelset"):
            raise CaseError(source, f"{path}.W", f"got {value!r}, but W is not given for a vehicle: the axle loads "
                            "follow from the masses and the geometry (railcore.vehicle.static_axle_loads)")
        else:
            tables = f"; tables: {', '.join(f'[{path}.{t}]' for t in subtables)}" if subtables else ""
            raise CaseError(source, f"{path}.{name}",
                            f"unknown key; allowed keys in [{path}]: {', '.join(keys)}{tables}")
    return values, subs


_COMPONENT_WORDS = {"wheelset": "wheelset", "bogie": "bogie", "primary": "wheelset",
                    "secondary": "bogie", "yaw_damper": "bogie", "carbody": "component"}


def _resolve_kind(source: str, data: Mapping[str, Any], model: str, kind: str) -> dict[tuple[str, str], dict]:
    """Each component (and side) of ``kind``: name -> (value, path given at or the default's path).

    Keys are ``(component, side)`` with side ``""`` for kinds without sides (and the wheelset's
    own keys); a key not given anywhere takes its default, a required one is an error naming the
    component's path.
    """
    keys = _kind_keys(model, kind)
    names, sides, side_keys = _components(model, kind)
    top, subs = _scan_table(source, data.get(kind, {}), kind, keys, names, _COMPONENT_WORDS[kind])
    out: dict[tuple[str, str], dict] = {}
    for name in names or ("",):
        comp_values, side_tables = ({}, {}) if not name else _scan_table(
            source, subs.get(name, {}), f"{kind}.{name}", keys, sides, "side")
        merged = {**top, **comp_values}
        for side in (sides if kind != "wheelset" else ("",)) or ("",):
            side_values = {}
            if side:
                side_values, _ = _scan_table(source, side_tables.get(side, {}), f"{kind}.{name}.{side}",
                                             {k: keys[k] for k in side_keys}, (), "table")
            here = {**merged, **side_values}
            path = ".".join(p for p in (kind, name, side) if p)
            resolved = {}
            for k, key in keys.items():
                if k in here:
                    resolved[k] = here[k]
                elif key.default is _REQUIRED:
                    where = f"[{kind}]" + (f" or [{kind}.{name}]" if name else "") + (f" or [{path}]" if side else "")
                    raise CaseError(source, f"{path}.{k}", f"missing required key ({key.doc}; {key.allowed()}); "
                                    f"give it in {where}")
                else:
                    resolved[k] = (key.default, f"{path}.{k}")
            resolved["@path"] = path
            out[(name, side)] = resolved
        if kind == "wheelset" and name:
            for side in sides:
                side_values, _ = _scan_table(source, side_tables.get(side, {}), f"{kind}.{name}.{side}",
                                             {k: keys[k] for k in side_keys}, (), "table")
                out[(name, side)] = side_values
    return out


def _unknown_components(source: str, data: Mapping[str, Any], model: str) -> None:
    """An override of a component the topology does not have (``wheelset.w5`` on a car) names the allowed ones."""
    for kind in VEHICLE_KEYS:
        raw = data.get(kind)
        if not isinstance(raw, Mapping):
            continue
        names, _, _ = _components(model, kind)
        keys = _kind_keys(model, kind)
        for name, value in raw.items():
            if isinstance(value, Mapping) and name not in names and name not in keys:
                allowed = (f"this {model} has {', '.join(f'[{kind}.{n}]' for n in names)}, numbered from the front"
                           if names else f"[{kind}] has no components to override (one {kind} per {model})")
                raise CaseError(source, f"{kind}.{name}", f"unknown component; {allowed}")


def _value(resolved: dict, key: str) -> Any:
    return resolved[key][0]


def _vehicle_case(data: Mapping[str, Any], source: str, base_dir: Path, document: CaseDocument | None = None):
    """Read a ``model = "bogie"`` or ``"car"`` case (see :func:`case_from_mapping`)."""
    from railcore import vehicle as V

    case = _read_section(source, data, "case")
    model = case["model"]
    if "bogie" not in data:
        raise CaseError(source, "case.model",
                        f"got {model!r}, but the file has no [bogie] table: model {model!r} is described by "
                        "components ([wheelset], [bogie], [carbody], [primary], [secondary]; docs/case_files.md, "
                        "\"Vehicles\"); a file of one suspended wheelset is model 'suspended_wheelset'")
    for section in data:
        if section not in _VEHICLE_TABLES:
            raise CaseError(source, section, f"unknown table [{section}]; allowed tables for model {model!r}: "
                            + ", ".join(_VEHICLE_TABLES))
    for section in _VEHICLE_REQUIRED:
        if section not in data:
            raise CaseError(source, section, f"missing required table [{section}]")
    _unknown_components(source, data, model)
    n_w, n_b = _topology(model)
    wheel_vals = _resolve_kind(source, data, model, "wheelset")
    bogie_vals = _resolve_kind(source, data, model, "bogie")
    body = _resolve_kind(source, data, model, "carbody")[("", "")]
    primary_vals = _resolve_kind(source, data, model, "primary")
    secondary_vals = _resolve_kind(source, data, model, "secondary")
    damper_vals = _resolve_kind(source, data, model, "yaw_damper") if "yaw_damper" in data else None

    # bodies and the static loads
    bogies_raw = [bogie_vals[(f"b{k}", "")] for k in range(1, n_b + 1)]
    l_x_b = [_value(b, "l_x_b") for b in bogies_raw]
    if model == "car":
        l_x_c = _value(body, "l_x_c")
        if 2.0 * l_x_c <= l_x_b[0] + l_x_b[1]:
            raise CaseError(source, "carbody.l_x_c",
                            f"got {l_x_c!r}: the bogies overlap (2 l_x_c = {2 * l_x_c:g} m <= l_x_b1 + l_x_b2 = "
                            f"{l_x_b[0] + l_x_b[1]:g} m); expected the rear axle of b1 ahead of the front axle of b2")
        carbody = V.Carbody(**{k: _value(body, k) for k in _CARBODY_KEYS["car"]})
        fixed = None
        centres = [l_x_c, -l_x_c]
    else:
        l_x_c = 0.0
        carbody = None
        fixed = V.FixedBody(l_y_c=_value(body, "l_y_c"), W_c=_value(body, "W_c"))
        centres = [0.0]
    l_y_c = _value(body, "l_y_c")
    wheel_own = [wheel_vals[(f"w{j}", "")] for j in range(1, n_w + 1)]
    m_w = [_value(w, "m_w") for w in wheel_own]
    try:
        loads = V.static_axle_loads(m_w, [_value(b, "m_b") for b in bogies_raw], l_x_b,
                                    [_value(b, "dx_b") for b in bogies_raw],
                                    m_c=None if carbody is None else carbody.m_c, l_x_c=l_x_c,
                                    dx_c=0.0 if carbody is None else carbody.dx_c,
                                    W_c=0.0 if fixed is None else fixed.W_c)
    except ValueError as exc:
        bad = [b for k, b in enumerate(bogies_raw, 1) if f"bogie b{k}'s" in str(exc)]
        where = bad[0]["dx_b"][1] if bad else "carbody.dx_c" if carbody is not None else "bogie.dx_b"
        raise CaseError(source, where, str(exc)) from None
    x = V.wheelset_positions(l_x_b, l_x_c)
    bogies = tuple(V.BogieFrame(index=k, **{n: _value(b, n) for n in VEHICLE_KEYS["bogie"]}, x=centres[k - 1],
                                wheelsets=(2 * k - 1, 2 * k)) for k, b in enumerate(bogies_raw, 1))

    # wheelsets and their creep
    any_profiles = any(_value(w, "profile") == "profiles" for w in wheel_own)
    if any_profiles and case["kinematics"] != "exact":
        raise CaseError(source, "case.kinematics",
                        f"got {case['kinematics']!r}, expected 'exact' with profile = 'profiles' (the textbook "
                        "kinematics linearise cones on knife-edge rails about one conicity)")
    if "profiles" in data and not any_profiles:
        raise CaseError(source, "profiles", "a [profiles] table is given but every wheelset is conical; set "
                        "profile = \"profiles\" (then without gamma and a) or remove [profiles]")
    if any_profiles and "profiles" not in data:
        raise CaseError(source, "profiles", "missing required table [profiles] (a wheelset has profile = "
                        "'profiles'): give at least wheel and rail")
    c, material = _creep_tables(source, data, any(_value(w, "profile") == "conical" for w in wheel_own))
    tables: dict[tuple, WheelRailProfiles] = {}

    def pair(wheel: str, where: str, r_0: float, hollow: tuple, hollow_where: str) -> WheelRailProfiles:
        if (wheel, r_0, hollow) not in tables:
            tables[(wheel, r_0, hollow)] = _profiles(source, data, r_0, base_dir, wheel_name=wheel, wheel_where=where,
                                                     hollow=hollow, hollow_where=hollow_where)
        return tables[(wheel, r_0, hollow)]

    wheelsets, creeps = [], []
    for j, (w, W) in enumerate(zip(wheel_own, loads), 1):
        path = f"wheelset.w{j}"
        sides = {s: wheel_vals[(f"w{j}", s)] for s in V.SIDES}
        inertia = {k: _value(w, k) for k in ("m_w", "I_x_w", "I_y_w", "I_z_w", "r_0")}
        if _value(w, "profile") == "conical":
            for k in ("a", "gamma"):
                if _value(w, k) is None:
                    spec = VEHICLE_KEYS["wheelset"][k]
                    raise CaseError(source, f"{path}.{k}", f"missing required key ({spec.doc}; {spec.allowed()}); "
                                    f"give it in [wheelset] or [{path}]")
            for s in V.SIDES:
                if "wheel" in sides[s] or _value(w, "wheel") is not None:
                    bad = sides[s]["wheel"][1] if "wheel" in sides[s] else w["wheel"][1]
                    raise CaseError(source, bad, "a wheel profile is given but the wheelset is conical (profile = "
                                    "'conical'); set profile = \"profiles\" or remove it")
                depth = sides[s].get("hollow_depth") or w["hollow_depth"]
                if depth[0] != 0.0:
                    raise CaseError(source, depth[1], f"got {depth[0]!r}, but tread hollowing deforms a wheel "
                                    "profile and the wheelset is conical (profile = 'conical'): vary gamma instead, "
                                    "or set profile = \"profiles\"")
            wheelset = Wheelset(**inertia, a=_value(w, "a"), W=float(W), profile=ConicalProfile(_value(w, "gamma")))
            if wheelset.r_0 * wheelset.gamma >= wheelset.a:
                raise CaseError(source, f"{path}.gamma",
                                f"got {wheelset.gamma!r}: the contact normals must meet above the axle, which needs "
                                f"r_0 * gamma < a (here r_0 * gamma = {wheelset.r_0 * wheelset.gamma:g} m, "
                                f"a = {wheelset.a:g} m)")
            side_sets = {s: wheelset for s in V.SIDES}
        else:
            for k in ("a", "gamma"):
                if _value(w, k) is not None:
                    raise CaseError(source, w[k][1], f"got {_value(w, k)!r}, but {k} is not allowed with profile = "
                                    "'profiles': it follows from the profiles (the contact table at y = 0)")
            default_wheel = _read_section(source, data, "profiles")["wheel"]
            pairs = {}
            for s in V.SIDES:
                given = sides[s].get("wheel") or w["wheel"]
                name, where = (given if given[0] is not None else (default_wheel, "profiles.wheel"))
                wear = [sides[s].get(k) or w[k] for k in HOLLOW_KEYS]  # the side's own, else inherited
                pairs[s] = pair(name, where, inertia["r_0"], tuple(float(v) for v, _ in wear), wear[0][1])
            profile = pairs["left"] if pairs["left"] == pairs["right"] else V.SidedWheelProfiles(**pairs)
            wheelset = Wheelset(**inertia, a=profile.a, W=float(W), profile=profile)
            side_sets = {s: Wheelset(**inertia, a=pairs[s].a, W=float(W), profile=pairs[s]) for s in V.SIDES}
        if side_sets["left"].profile is side_sets["right"].profile:
            # both sides on the same pair (and load): one side's coefficients are the other's
            one = _creep_of(source, data, c, material, side_sets["left"], path)
            creeps.append(V.SideCreep(left=one, right=one))
        else:
            creeps.append(V.SideCreep(**{s: _creep_of(source, data, c, material, side_sets[s], path)
                                         for s in V.SIDES}))
        wheelsets.append(wheelset)

    # suspensions
    primary = []
    for j in range(1, n_w + 1):
        k = (j + 1) // 2
        for s in V.SIDES:
            p = primary_vals[(f"w{j}", s)]
            vals = {n: _value(p, n) for n in VEHICLE_KEYS["primary"]}
            vals["h_p"] = wheelsets[j - 1].r_0 if vals["h_p"] is None else vals["h_p"]
            primary.append(V.PrimarySuspension(wheelset=j, side=s, y=(1 if s == "left" else -1) * bogies[k - 1].l_y_b,
                                               bogie=k, **vals))
    secondary, dampers = [], []
    for k in range(1, n_b + 1):
        for s in V.SIDES:
            sgn = 1.0 if s == "left" else -1.0
            q = {n: _value(secondary_vals[(f"b{k}", s)], n) for n in VEHICLE_KEYS["secondary"]}
            secondary.append(V.SecondarySuspension(bogie=k, side=s, y=sgn * l_y_c, **q))
            if damper_vals is not None:
                d = {n: _value(damper_vals[(f"b{k}", s)], n) for n in VEHICLE_KEYS["yaw_damper"]}
                h = q["h_s"] if d["h_yd"] is None else d["h_yd"]
                dampers.append(V.YawDamper(bogie=k, side=s, c_yd=d["c_yd"], k_yd=d["k_yd"], y=sgn * d["l_y_yd"],
                                           h_yd=h))
    s = _read_section(source, data, "speed")
    if s["V_min"] >= s["V_max"]:
        raise CaseError(source, "speed.V_max",
                        f"got V_max = {s['V_max']!r} <= V_min = {s['V_min']!r}; expected V_min < V_max (m/s)")
    vehicle = V.Vehicle(model=model, wheelsets=tuple(wheelsets), wheelset_x=tuple(float(v) for v in x),
                        wheelset_bogie=tuple((j + 1) // 2 for j in range(1, n_w + 1)), creep=tuple(creeps),
                        bogies=bogies, carbody=carbody, fixed_body=fixed, primary=tuple(primary),
                        secondary=tuple(secondary), yaw_dampers=tuple(dampers))
    forces = _contact_forces(source, data, "contact_forces", conical=not any_profiles)
    return V.VehicleCase(name=case["name"], model=model, vehicle=vehicle, contact_forces=forces,
                         speed=SpeedRange(**s), kinematics=case["kinematics"], description=case["description"],
                         source=case["source"], origin=source,
                         document=CaseDocument.from_mapping(data, base_dir) if document is None else document)


def require_model_implementation(case: Any, command: str | None = None) -> Any:
    """``case`` if ``command`` can run it, else :class:`railcore.errors.ModelError`.

    Bogie, car and trainset cases run wherever ``command`` is None (critical speed, validation,
    studies, the Python API, ``contact`` per wheelset; bogies and cars also in ``nonlinear-speed``
    and ``bifurcation``, which refuse trainsets themselves). A command that runs suspended
    wheelsets only calls this with its name on every case it loads (none does today).
    """
    from railcore.vehicle import VehicleCase

    if isinstance(case, VehicleCase) and command is not None:
        raise ModelError(f"{case.origin}: model {case.model!r}: {command} runs suspended wheelsets only so far "
                         "(vehicles run in critical-speed, nonlinear-speed, bifurcation, contact, study and validate)")
    return case


# --------------------------------------------------------------------------------------------------
# Parameters by case-file path
# --------------------------------------------------------------------------------------------------

def _schema_paths(node: Mapping[str, Any] = SCHEMA, prefix: str = "") -> list[str]:
    out = []
    for name, sub in node.items():
        if isinstance(sub, Key):
            out.append(prefix + name)
        else:
            out += _schema_paths(sub, f"{prefix}{name}.")
    return out


def _model_of(case_or_model: Any) -> str:
    if case_or_model is None:
        return "suspended_wheelset"
    return case_or_model if isinstance(case_or_model, str) else getattr(case_or_model, "model", "suspended_wheelset")


def parameter_paths(model: Any = None) -> list[str]:
    """Every parameter path, ``"TABLE.KEY"`` in schema order (e.g. ``"wheelset.gamma"``).

    ``model``: a case or a model name; default (None) the suspended wheelset (:data:`SCHEMA`). For
    ``"bogie"`` and ``"car"`` the paths of :func:`vehicle_schema`: the kind tables' keys
    (``"wheelset.gamma"``, the defaults of all wheelsets) and each component's and side's
    (``"wheelset.w3.gamma"``, ``"primary.w2.left.k_x_p"``).
    """
    return _schema_paths(vehicle_schema(_model_of(model)))


def _suggestions(path: str, model: str = "suspended_wheelset") -> str:
    """``"; did you mean ...?"`` with up to three valid paths near ``path``, or ``""``.

    In order: the same key in another table, a near key in the same table, a near key in
    a near table.
    """
    split = [p.rsplit(".", 1) for p in parameter_paths(model)]
    table, _, key = path.rpartition(".")
    out = [f"{t}.{k}" for t, k in split if k == key and t != table]
    out += [f"{table}.{k}" for k in difflib.get_close_matches(key, [k for t, k in split if t == table], 3, 0.6)]
    for near in difflib.get_close_matches(table, sorted({t for t, _ in split}), 2, 0.6):
        out += [f"{near}.{k}" for k in difflib.get_close_matches(key, [k for t, k in split if t == near], 1, 0.6)]
    out = [p for i, p in enumerate(out) if p != path and p not in out[:i]]
    return f"; did you mean {', '.join(out[:3])}?" if out else ""


def _resolve(source: str, path: str, model: str = "suspended_wheelset") -> tuple[tuple[str, ...], Key]:
    """The table names and key of ``path`` in :data:`SCHEMA`, and its :class:`Key`.

    The path is the TOML table path and the key, as in the case file, split at dots; it is
    resolved by walking :data:`SCHEMA` as a tree, so nested tables (``wheelset.w3.gamma``)
    resolve once the schema has them.

    Raises
    ------
    CaseError
        Naming ``path``, for an unknown table or key (listing the allowed ones and the
        nearest valid paths), or a path that ends at a table.
    """
    if not isinstance(path, str) or not path:
        raise CaseError(source, str(path), "expected a parameter path TABLE.KEY as in the case file, "
                        "e.g. 'wheelset.gamma'")
    parts = tuple(path.split("."))
    schema = vehicle_schema(model)
    node: Any = schema
    for depth, name in enumerate(parts):
        table = ".".join(parts[:depth])
        if isinstance(node, Key):
            raise CaseError(source, path, f"{table} is a key, not a table" + _suggestions(path, model))
        if name not in node:
            subtables = [k for k, v in node.items() if not isinstance(v, Key)]
            if depth == 0:
                what = (f"unknown table [{name}]; allowed tables: {', '.join(schema)}" if len(parts) > 1 else
                        "expected a parameter path TABLE.KEY as in the case file, e.g. 'wheelset.gamma'")
            elif depth < len(parts) - 1 and depth == 1 and parts[0] in VEHICLE_KEYS and model in VEHICLE_MODELS:
                what = (f"unknown component [{table}.{name}]; this {model} has "
                        f"{', '.join(f'[{table}.{k}]' for k in subtables)}, numbered from the front"
                        if subtables else f"unknown component; [{table}] has no components to override")
            else:
                allowed = ", ".join(k for k, v in node.items() if isinstance(v, Key))
                what = f"unknown key; allowed keys in [{table}]: {allowed}"
                if subtables:
                    what += f"; tables: {', '.join(f'[{table}.{k}]' for k in subtables)}"
            raise CaseError(source, path, what + _suggestions(path, model))
        node = node[name]
    if not isinstance(node, Key):
        raise CaseError(source, path, f"[{path}] is a table, not a key; keys in it: "
                        + ", ".join(k for k, v in node.items() if isinstance(v, Key)))
    return parts, node


#: :func:`_resolve`'s table names and key of the paths resolved so far, by (path, model): the schema
#: is constant per model, and a study resolves the same paths for every sample (a bad path is not
#: kept: it raises with its own source every time)
_PATHS = IdentityCache(1024, "railcore.case_file resolved parameter paths")


def _resolved_parts(source: str, path: str, model: str) -> tuple[str, ...]:
    """``_resolve(source, path, model)[0]``, kept by (path, model)."""
    if not isinstance(path, str):
        return _resolve(source, path, model)[0]
    return _PATHS.get((), (path, model), lambda: _resolve(source, path, model)[0])


def _document(case: SuspendedWheelsetCase) -> CaseDocument:
    document = getattr(case, "document", None)
    if document is None:
        raise CaseError(case.origin, "", "the case was not read by railcore.case_file (no case-file tables "
                        "to change); load it with load_case, read_case_file or case_from_mapping")
    return document


def get_parameter(case: SuspendedWheelsetCase, path: str) -> Any:
    """The value of a case-file parameter, by its path: ``get_parameter(case, "wheelset.gamma")``.

    Parameters
    ----------
    case : SuspendedWheelsetCase
        A case read by this module.
    path : str
        Table path and key as in the case file, e.g. ``"wheelset.gamma"`` (-),
        ``"primary.k_x_p"`` (N/m); :func:`parameter_paths` lists them, ``docs/case_files.md``
        gives their units.

    Returns
    -------
    float, int, str or None
        The value as given in the case file (checked and converted as the reader does:
        numbers of float keys as float), else the key's default, else None for a key that
        is not given and has no fixed default (a derived value: ``wheelset.W`` -> m_w g,
        ``wheelset.a`` of a profile case, ``creep.f11`` with [material]; read the values the
        models use from the dataclasses: ``case.wheelset.W``, ``case.creep.coefficients.f11``).
        For a bogie or car case, a component's path (``"wheelset.w3.gamma"``,
        ``"primary.w2.left.k_x_p"``) gives the value that applies to that component: its own
        table's, else inherited from its component's and then its kind's table, else the default.

    Raises
    ------
    CaseError
        For an unknown path (naming it and the nearest valid ones), or a component the vehicle
        does not have (naming the ones it has).
    """
    if getattr(case, "model", None) == "trainset":
        return get_trainset_parameter(case, path)
    model = _model_of(case)
    parts, key = _resolve(case.origin, path, model)
    tables = _document(case).tables
    # a component's key not given in its own table is inherited: side -> component -> kind table
    chain = [parts[:-1]]
    if model in VEHICLE_MODELS and parts[0] in VEHICLE_KEYS:
        chain = [parts[:n] for n in range(len(parts) - 1, 0, -1)]
    for tables_path in chain:
        node: Any = tables
        for name in tables_path:
            node = node.get(name, {}) if isinstance(node, Mapping) else {}
        if isinstance(node, Mapping) and parts[-1] in node:
            return _check_value(case.origin, ".".join(tables_path), parts[-1], key, node[parts[-1]])
    return None if key.default is _REQUIRED else key.default


#: the cases already found equal to a fresh read of their tables, by id (the weak reference tells a
#: live case from a new object at a recycled id); cases are frozen, so the check holds for good
_MATCHED: dict[int, weakref.ref] = {}


def _matches_its_tables(case, document: CaseDocument, base_dir: Path) -> bool:
    """Whether ``case`` equals a fresh read of its own tables (it was not changed with
    ``dataclasses.replace`` since): read once per case object, not once per call, since a study
    changes the same base case for each of its samples."""
    ref = _MATCHED.get(id(case))
    if ref is not None and ref() is case:
        return True
    rebuilt = case_from_mapping(document.tables, case.origin, base_dir=base_dir)
    if replace(rebuilt, origin=case.origin) != case:
        return False
    try:
        _MATCHED[id(case)] = weakref.ref(case, lambda _, key=id(case): _MATCHED.pop(key, None))
    except TypeError:  # not weakly referable: check again next time
        pass
    return True


def _python_scalar(value: Any) -> Any:
    """NumPy scalars as the Python scalars TOML would give (np.float64(1.0) -> 1.0)."""
    return value.item() if isinstance(value, np.generic) else value


def with_parameters(case: SuspendedWheelsetCase, changes: Mapping[str, Any]) -> SuspendedWheelsetCase:
    """A new case with parameters changed by their case-file paths, validated as a case file.

    The case's tables as written (``case.document``) are copied, each path is set, and the
    copy is read again by :func:`case_from_mapping`: every check of a case file applies,
    including those across keys, and every derived value follows (creep coefficients from
    [material] with the new geometry, ``W = m_w g`` when W is not given, the contact table of
    new profiles). ``case`` itself is not changed.

    Parameters
    ----------
    case : SuspendedWheelsetCase
        A case read by this module (:func:`load_case`, :func:`read_case_file`,
        :func:`case_from_mapping`, or an earlier :func:`with_parameters`).
    changes : mapping of str to value
        Path (TOML table path and key, e.g. ``"wheelset.gamma"``, ``"primary.k_x_p"``; see
        :func:`parameter_paths`) to the new value in the case file's units (SI). ``None``
        removes the key, as if it were left out of the file (its default applies). For a bogie
        or car, a component's path changes that component only (``"wheelset.w3.gamma"``,
        ``"primary.w2.left.k_x_p"``; the others stay equal), a kind's (``"wheelset.gamma"``)
        every component that does not override it.

    Returns
    -------
    SuspendedWheelsetCase
        The new case; its ``origin`` names the changed paths.

    Raises
    ------
    CaseError
        For an unknown path (listing the allowed keys of the table and the nearest valid
        paths), or an invalid value, with the case file's message, e.g.
        ``"<built-in suspended_wheelset_textbook>: wheelset.gamma: got -1, expected a finite
        number with 0 < value < 0.5 (-)"``; also when ``case`` no longer matches its tables
        (changed with ``dataclasses.replace``: the change would be lost).

    Examples
    --------
    >>> case = load_case("suspended_wheelset_textbook")
    >>> stiffer = with_parameters(case, {"wheelset.gamma": 0.1, "primary.k_x_p": 1e6})
    >>> stiffer.wheelset.gamma, stiffer.primary.k_x_p
    (0.1, 1000000.0)
    """
    if getattr(case, "model", None) == "trainset":
        return trainset_with_parameters(case, changes)
    document = _document(case)
    base_dir = Path(document.base_dir)
    if not _matches_its_tables(case, document, base_dir):
        raise CaseError(case.origin, "", "the case differs from the case-file tables it was read from (changed "
                        "with dataclasses.replace?), so with_parameters would lose that change; make every "
                        "change with with_parameters")
    model = _model_of(case)
    resolved = [(_resolved_parts(case.origin, path, model), _python_scalar(value)) for path, value in dict(changes).items()]
    for parts, value in resolved:
        document = document.with_value(parts, value)
    # the changed document is a private copy already (CaseDocument.with_value): kept as it is
    changed = _case_from_mapping(document.tables, case.origin, base_dir, CaseDocument(document.tables, str(base_dir)))
    names = ", ".join(".".join(parts) for parts, _ in resolved)
    return replace(changed, origin=f"{case.origin} + with_parameters({names})" if names else case.origin)


# --------------------------------------------------------------------------------------------------
# Trainsets (model = "trainset"; the description: railcore.trainset, docs/trainsets.md)
# --------------------------------------------------------------------------------------------------

def _trainset_number(source: str, path: str, value: Any, unit: str, lower: float, strict: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CaseError(source, path, f"got {value!r}, expected a finite number ({unit})")
    if value < lower or (strict and value == lower):
        raise CaseError(source, path, f"got {value!r}, expected a number {'>' if strict else '>='} {lower:g} ({unit})")
    return float(value)


def _coupler_table(source: str, raw: Mapping, path: str, inherited: dict) -> dict:
    vals = dict(inherited)
    for key, value in raw.items():
        if isinstance(value, Mapping):
            continue
        if key not in COUPLER_KEYS:
            raise CaseError(source, f"{path}.{key}", "unknown key; allowed keys: " + ", ".join(
                f"{k} ({u}: {d})" for k, (u, d, *_r) in COUPLER_KEYS.items()))
        unit, _doc, _default, lower, strict = COUPLER_KEYS[key]
        vals[key] = _trainset_number(source, f"{path}.{key}", value, unit, lower, strict)
    return vals


def _couplers(source: str, data: Mapping, n_cars: int) -> tuple[Coupler, ...]:
    raw = data.get("coupler", {})
    if n_cars > 1 and "coupler" not in data:
        raise CaseError(source, "coupler", "missing required table [coupler] (a trainset of more than one car "
                        "needs its couplers: at least l_r, l_f and h)")
    if not isinstance(raw, Mapping):
        raise CaseError(source, "coupler", f"got {raw!r}, expected a table")
    for key, value in raw.items():
        if isinstance(value, Mapping):
            m = _COUPLER.fullmatch(key)
            if m is None or not 1 <= int(m.group(1)) <= n_cars - 1:
                raise CaseError(source, f"coupler.{key}", f"unknown coupler; this trainset of {n_cars} cars has "
                                + (", ".join(f"k{k}" for k in range(1, n_cars)) or "none"))
    base = _coupler_table(source, raw, "coupler", {k: v[2] for k, v in COUPLER_KEYS.items() if v[2] is not None})
    out = []
    for k in range(1, n_cars):
        path = f"coupler.k{k}"
        own = raw.get(f"k{k}", {})
        vals = _coupler_table(source, own, path, base)
        for key, (unit, doc, default, *_r) in COUPLER_KEYS.items():
            if key not in vals:
                raise CaseError(source, f"{path}.{key}", f"missing required key ({doc}, {unit}); give it in "
                                f"[coupler] or [{path}]")
        out.append(Coupler(index=k, **vals))
    return tuple(out)


def _trainset_merge(base: Mapping, over: Mapping) -> dict:
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _trainset_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _car_file(source: str, path: str, name: str, base_dir: Path) -> tuple[dict, Path, str]:
    """The tables of a car case file given by built-in name or path (relative to the trainset file)."""
    if name in builtin_case_names(include_profile_cases=True, include_vehicle_cases=True):
        folder = resources.files("railcore.cases")
        return tomllib.loads((folder / f"{name}.toml").read_text(encoding="utf-8")), Path(str(folder)), \
            f"<built-in {name}>"
    p = Path(name) if Path(name).is_absolute() else base_dir / name
    try:
        return tomllib.loads(p.read_text(encoding="utf-8")), p.parent, str(p)
    except OSError as exc:
        raise CaseError(source, path, f"got {name!r}: no built-in car of that name and the file cannot be read "
                        f"({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(source, path, f"{p}: not a valid TOML file ({exc})") from None


def read_trainset(data: Mapping[str, Any], source: str, base_dir: Path) -> TrainsetCase:
    """Read a ``model = "trainset"`` case (``docs/case_files.md``, "Trainsets").

    Each car is the car case of ``[trainset] car`` (a built-in name or a file; or ``cars``, one per
    car), or the component tables written under ``[car]`` (``[car.wheelset]``, ``[car.carbody]``,
    ...), with the tables under ``[car]`` merged over the file's and ``[car.c<i>]`` over those for
    car i (``[car.c2.carbody] m_c = ...``, ``[car.c2.wheelset.w1]``). A car's error names its
    path in the trainset (``car.c2.carbody.m_c``); a coupler's ``coupler.k1.k_y``.

    Raises
    ------
    CaseError
    """
    for section in data:
        if section not in TRAINSET_TABLES:
            raise CaseError(source, section, f"unknown table [{section}]; allowed tables for model 'trainset': "
                            + ", ".join(TRAINSET_TABLES))
    header = data["case"]
    t = data.get("trainset")
    if not isinstance(t, Mapping):
        raise CaseError(source, "trainset", "missing required table [trainset] (n_cars, and car or cars)")
    for key in t:
        if key not in TRAINSET_KEYS:
            raise CaseError(source, f"trainset.{key}", "unknown key; allowed keys: n_cars (number of cars, >= 1), "
                            "car (built-in name or file of every car), cars (one per car)")
    n = t.get("n_cars")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise CaseError(source, "trainset.n_cars", f"got {n!r}, expected an integer >= 1 (number of cars)")
    files = t.get("cars")
    if files is not None:
        if not (isinstance(files, list) and len(files) == n and all(isinstance(f, str) for f in files)):
            raise CaseError(source, "trainset.cars", f"got {files!r}, expected a list of {n} car case files or "
                            "built-in names, one per car")
        if "car" in t:
            raise CaseError(source, "trainset.car", "give either car (every car) or cars (one per car), not both")
    inline = data.get("car", {})
    if not isinstance(inline, Mapping):
        raise CaseError(source, "car", f"got {inline!r}, expected a table")
    per_car = {k: v for k, v in inline.items() if _CAR.fullmatch(k)}
    shared = {k: v for k, v in inline.items() if not _CAR.fullmatch(k)}
    for k in per_car:
        if not 1 <= int(_CAR.fullmatch(k).group(1)) <= n:
            raise CaseError(source, f"car.{k}", f"unknown car; this trainset has c1 .. c{n}")
    speed = data.get("speed")
    cases = []
    for i in range(1, n + 1):
        name = files[i - 1] if files is not None else t.get("car")
        if name is not None:
            tables, car_dir, car_source = _car_file(source, "trainset.cars" if files else "trainset.car", name,
                                                    base_dir)
        else:
            tables, car_dir, car_source = {}, base_dir, source
        tables = _trainset_merge(tables, shared)
        tables = _trainset_merge(tables, per_car.get(f"c{i}", {}))
        tables["case"] = {**tables.get("case", {}), "name": f"{header.get('name', 'trainset')}.c{i}",
                          "model": tables.get("case", {}).get("model", "car"),
                          "kinematics": header.get("kinematics", tables.get("case", {}).get("kinematics", "exact"))}
        if speed is not None:
            tables["speed"] = speed
        if "contact_forces" in data:
            tables["contact_forces"] = data["contact_forces"]
        if "speed" not in tables:
            raise CaseError(source, "speed", "missing required table [speed] (neither the trainset nor its car "
                            "file gives one)")
        try:
            car = case_from_mapping(tables, car_source, base_dir=car_dir)
        except CaseError as exc:
            raise CaseError(source, f"car.c{i}.{exc.key}" if exc.key else f"car.c{i}",
                            f"{exc.detail}" + ("" if car_source == source else f" (car file {car_source})")) from None
        if car.model != "car":
            raise CaseError(source, f"car.c{i}", f"got a {car.model!r} case; a trainset couples cars (model 'car')")
        cases.append(car)
    couplers = _couplers(source, data, n)
    h = _read_section(source, data, "case")
    vehicle = trainset_vehicle([c.vehicle for c in cases], couplers)
    return TrainsetCase(name=h["name"], model="trainset", vehicle=vehicle, contact_forces=cases[0].contact_forces,
                        speed=cases[0].speed,
                        kinematics=h["kinematics"], description=h["description"], source=h["source"], origin=source,
                        document=CaseDocument.from_mapping(data, base_dir), cars=tuple(cases))


# --------------------------------------------------------------------------------------------------
# Parameters by path
# --------------------------------------------------------------------------------------------------

def _path_parts(case: TrainsetCase, path: str) -> tuple[str, ...]:
    parts = tuple(path.split("."))
    n = case.vehicle.n_cars
    if parts[0] == "coupler":
        if len(parts) == 3 and _COUPLER.fullmatch(parts[1]):
            k = int(parts[1][1:])
            if not 1 <= k <= n - 1:
                raise CaseError(case.origin, path, f"unknown coupler {parts[1]}; this trainset has "
                                + (", ".join(f"k{j}" for j in range(1, n)) or "none"))
        elif len(parts) != 2:
            raise CaseError(case.origin, path, "expected coupler.<key> or coupler.k<k>.<key>")
        if parts[-1] not in COUPLER_KEYS:
            raise CaseError(case.origin, path, "unknown coupler key; allowed: " + ", ".join(COUPLER_KEYS))
        return parts
    if parts[0] == "car" and len(parts) >= 3:
        if _CAR.fullmatch(parts[1]) and not 1 <= int(parts[1][1:]) <= n:
            raise CaseError(case.origin, path, f"unknown car {parts[1]}; this trainset has c1 .. c{n}")
        return parts
    raise CaseError(case.origin, path, "a trainset's parameters are car.<table>.<key> (every car), "
                    "car.c<i>.<table>.<key> (car i), coupler.<key> or coupler.k<k>.<key>")


def get_trainset_parameter(case: TrainsetCase, path: str) -> Any:
    """The value of a trainset parameter by path: ``"car.c2.carbody.m_c"`` (car 2's, as it applies
    to that car), ``"car.carbody.m_c"`` (car 1's), ``"coupler.k1.k_y"`` or ``"coupler.k_y"`` (coupler 1's)."""
    parts = _path_parts(case, path)
    if parts[0] == "coupler":
        k = int(parts[1][1:]) if len(parts) == 3 else 1
        if not case.vehicle.couplers:
            raise CaseError(case.origin, path, "this trainset of one car has no coupler")
        return getattr(case.vehicle.couplers[k - 1], parts[-1])
    i, rest = (int(parts[1][1:]), parts[2:]) if _CAR.fullmatch(parts[1]) else (1, parts[1:])
    try:
        return get_parameter(case.cars[i - 1], ".".join(rest))
    except CaseError as exc:
        raise CaseError(case.origin, path, exc.detail) from None


def trainset_with_parameters(case: TrainsetCase, changes: Mapping[str, Any]) -> TrainsetCase:
    """A new trainset with parameters changed by path (see :func:`get_trainset_parameter`), read
    again from the changed tables: ``"car.carbody.m_c"`` changes every car, ``"car.c2.carbody.m_c"``
    car 2, ``"coupler.k_y"`` every coupler, ``"coupler.k1.k_y"`` coupler 1."""
    if case.document is None:
        raise CaseError(case.origin, "", "the case was not read by railcore.case_file (no tables to change)")
    document = case.document
    names = []
    for path, value in dict(changes).items():
        parts = _path_parts(case, path)
        value = value.item() if isinstance(value, np.generic) else value
        document = document.with_value(parts, value)
        names.append(path)
    changed = read_trainset(document.tables, case.origin, Path(document.base_dir))
    return replace(changed, origin=f"{case.origin} + with_parameters({', '.join(names)})" if names else case.origin)
