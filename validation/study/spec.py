"""Study files: what to vary, how to sample it and what to compute (docs/studies.md).

A study file is TOML::

    [study]
    name = "uneven_wear_car"
    case = "manchester_car"          # built-in case name, or a case file relative to this file
    design = "lhs"                   # oat | grid | lhs | morris | sobol
    samples = 1000                   # lhs: samples; morris: trajectories; sobol: base samples (2^k)
    levels = 4                       # oat, grid: levels per parameter; morris: grid levels (even)
    seed = 1
    design_speed = 55.6              # m/s: the report gives P(V_cr < design_speed)

    [speed]                          # optional: replaces the base case's [speed] keys given
    V_min = 30.0

    [parameters]
    "wheelset.w1.m_w" = { range = ["-5%", "+5%"] }           # uniform, relative to the base value
    "primary.w*.k_x_p" = { range = ["-30%", "+10%"] }         # one parameter per matching path
    "carbody.m_c" = { distribution = "normal", mean = "+0%", sd = "3%" }
    "bogie.b1.I_z_b" = { distribution = "truncnorm", range = [2800.0, 3300.0], mean = 3067.0, sd = 100.0 }

A value is a number (absolute, SI units of the case file) or a string ``"+10%"`` / ``"-30 %"``
(relative to the parameter's value in the base case). :func:`read_study` checks every key and
every range end against the case file's own allowed range, so that a bad study fails before any
sample runs, with the file, the key and what is allowed (:class:`StudyError`).
"""

from __future__ import annotations

import hashlib
import math
import re
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from railcore.errors import CaseError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10 only
    import tomli as tomllib

#: Designs and what their ``samples`` / ``levels`` mean.
DESIGNS = ("oat", "grid", "lhs", "morris", "sobol")
#: Distributions of a parameter, and SALib's names for them.
DISTRIBUTIONS = {"uniform": "unif", "normal": "norm", "truncnorm": "truncnorm"}
#: What a study computes per sample (``[study] compute``): the linear critical speed and its
#: crossings, or also the nonlinear critical speed (``[nonlinear]``: validation/study/nonlinear.py).
COMPUTE = ("linear", "nonlinear")
MODELS = ("native", "exudyn")
#: A full-factorial grid beyond this many samples is refused (a typo in ``levels`` is likelier than intent).
MAX_GRID_SAMPLES = 200_000

_STUDY_KEYS = {"name", "description", "case", "design", "samples", "levels", "seed", "design_speed", "model",
               "zeta_min", "compute", "batch_size"}
_PARAMETER_KEYS = {"range", "distribution", "mean", "sd"}
_SPEED_KEYS = {"V_min", "V_max", "n_scan"}
_RELATIVE = re.compile(r"^\s*([+-]?\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|[+-]?\.\d+)\s*%\s*$")


class StudyError(CaseError):
    """A study file is invalid: the message names the file, the key and what is allowed."""


@dataclass(frozen=True)
class StudyParameter:
    """One varied parameter, its values resolved to absolute SI numbers.

    Attributes
    ----------
    path : str
        Case-file path (``"primary.w2.k_x_p"``).
    base : float
        Its value in the base case (SI).
    distribution : {"uniform", "normal", "truncnorm"}
    lower, upper : float or None
        Range ends (uniform, truncnorm; None for normal).
    mean, sd : float or None
        Normal and truncated normal.
    """

    path: str
    base: float
    distribution: str
    lower: float | None = None
    upper: float | None = None
    mean: float | None = None
    sd: float | None = None

    @property
    def bounded(self) -> bool:
        return self.lower is not None

    def salib_bounds(self) -> list[float]:
        """SALib's ``bounds`` entry: [lo, hi] (uniform), [mean, sd] (normal), [lo, hi, mean, sd]."""
        if self.distribution == "uniform":
            return [self.lower, self.upper]
        if self.distribution == "normal":
            return [self.mean, self.sd]
        return [self.lower, self.upper, self.mean, self.sd]

    @property
    def component(self) -> str:
        """The component the path belongs to: ``"wheelset.w3"``, ``"primary.w2"``, ``"carbody"``."""
        parts = self.path.split(".")
        return ".".join(parts[:2]) if len(parts) > 2 else parts[0]


@dataclass(frozen=True)
class Study:
    """A study file, read and checked.

    Attributes
    ----------
    source : str
        The file (or ``"<built-in NAME>"``).
    name, description : str
    case : str
        The base case: a built-in name or an absolute case-file path.
    design : str
        One of :data:`DESIGNS`.
    samples, levels : int or None
        As the design needs them.
    seed : int
    parameters : tuple of StudyParameter
    speed : dict
        ``[speed]`` keys replacing the base case's (m/s; n_scan).
    model : {"native", "exudyn"}
    zeta_min : float
    design_speed : float or None
        m/s.
    batch_size : int or None
        Samples per task (None: chosen from the number of samples and workers).
    compute : {"linear", "nonlinear"}
        "nonlinear": also each sample's nonlinear critical speed.
    nonlinear : validation.study.nonlinear.NonlinearSettings or None
        Its search settings (``[nonlinear]``; defaults when the table is left out).
    text : str
        The study file's text.
    digest : str
        SHA-256 of the study file's text and of the base case file's (what a study folder is bound to).
    """

    source: str
    name: str
    description: str
    case: str
    design: str
    samples: int | None
    levels: int | None
    seed: int
    parameters: tuple[StudyParameter, ...]
    speed: dict = field(default_factory=dict)
    model: str = "native"
    zeta_min: float = 0.0
    design_speed: float | None = None
    batch_size: int | None = None
    text: str = ""
    digest: str = ""
    compute: str = "linear"
    nonlinear: Any = None

    @property
    def paths(self) -> list[str]:
        return [p.path for p in self.parameters]

    def salib_problem(self) -> dict:
        """The SALib problem: names, bounds and distributions of :attr:`parameters`."""
        return {"num_vars": len(self.parameters), "names": self.paths,
                "bounds": [p.salib_bounds() for p in self.parameters],
                "dists": [DISTRIBUTIONS[p.distribution] for p in self.parameters]}


# ----------------------------------------------------------------------------------------------
def builtin_study_names() -> list[str]:
    """The studies shipped with railhunt (``railcore/studies/*.toml``)."""
    return sorted(p.name[:-5] for p in resources.files("railcore.studies").iterdir() if p.name.endswith(".toml"))


def _study_text(name_or_path: str | Path) -> tuple[str, str, Path]:
    """(text, source, folder of relative paths) of a built-in study or a study file."""
    text = str(name_or_path)
    if text in builtin_study_names():
        resource = resources.files("railcore.studies") / f"{text}.toml"
        return resource.read_text(encoding="utf-8"), f"<built-in study {text}>", Path(str(resource)).parent
    path = Path(text)
    if not path.exists():
        raise StudyError(text, "", "no such file and no built-in study of that name; built-in studies: "
                         + ", ".join(builtin_study_names()))
    try:
        return path.read_text(encoding="utf-8"), str(path), path.resolve().parent
    except (OSError, UnicodeDecodeError) as exc:
        raise StudyError(text, "", f"cannot read file ({getattr(exc, 'strerror', None) or exc})") from None


def _number(source: str, key: str, value: Any, base: float | None, what: str = "a number (SI) or 'X%'") -> float:
    """An absolute number, or ``"+10%"`` relative to ``base``."""
    if isinstance(value, str):
        m = _RELATIVE.match(value)
        if m is None:
            raise StudyError(source, key, f"got {value!r}, expected {what}, e.g. -30% (relative to the base value)")
        if base is None:
            raise StudyError(source, key, f"got {value!r}: relative to what? the base case gives no value for it "
                             "(a derived value): give absolute numbers")
        if base == 0.0:
            raise StudyError(source, key, f"got {value!r}, relative to a base value of 0: give absolute numbers")
        return base * (1.0 + float(m.group(1)) / 100.0)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise StudyError(source, key, f"got {value!r}, expected {what}")
    return float(value)


def _spread(source: str, key: str, value: Any, base: float | None) -> float:
    """A standard deviation: absolute, or ``"3%"`` of the base value."""
    if isinstance(value, str):
        m = _RELATIVE.match(value)
        if m is None or base is None:
            return _number(source, key, value, base, "a positive number (SI) or 'X%' of the base value")
        sd = abs(base) * float(m.group(1)) / 100.0
    else:
        sd = _number(source, key, value, base, "a positive number (SI) or 'X%' of the base value")
    if not sd > 0.0:
        raise StudyError(source, key, f"got {value!r}, expected a standard deviation > 0")
    return sd


def _integer(source: str, key: str, value: Any, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low or (high is not None and value > high):
        hi = "" if high is None else f" <= {high}"
        raise StudyError(source, key, f"got {value!r}, expected an integer with {low} <= value{hi}")
    return value


def _allowed_value(base_case, path: str) -> Any:
    """The case-file :class:`railcore.case_file.Key` of ``path`` (its type and allowed range)."""
    from railcore.case_file import vehicle_schema

    node: Any = vehicle_schema(getattr(base_case, "model", "suspended_wheelset"))
    for name in path.split("."):
        node = node[name]
    return node


def _check_end(source: str, key: str, base_case, path: str, value: float) -> None:
    """A range end must be a value the case file accepts (its key's own range)."""
    from railcore.case_file import _check_value

    table, _, name = path.rpartition(".")
    try:
        _check_value(source, table, name, _allowed_value(base_case, path), value)
    except CaseError as exc:
        raise StudyError(source, key, f"{value:g} is outside what the case accepts for {path}: {exc.detail}") from None


def _expand(source: str, key: str, pattern: str, base_case) -> list[str]:
    """The parameter paths a key names: itself, or every path its ``*`` / ``?`` match (within a name)."""
    from railcore.case_file import get_parameter, parameter_paths

    if not any(c in pattern for c in "*?"):
        try:
            get_parameter(base_case, pattern)
        except CaseError as exc:
            raise StudyError(source, key, exc.detail) from None
        return [pattern]
    # '*' and '?' stand within one name between dots: primary.w*.k_x_p is each wheelset's table,
    # not also its sides' (primary.w1.left.k_x_p)
    regex = re.compile("".join("[^.]*" if c == "*" else "[^.]" if c == "?" else re.escape(c) for c in pattern))
    matches = [p for p in parameter_paths(base_case) if regex.fullmatch(p)]
    if not matches:
        raise StudyError(source, key, f"no parameter path of {base_case.origin} matches {pattern!r} "
                         "(paths as in the case file, e.g. 'wheelset.w*.m_w')")
    return matches


def _parameter(source: str, path: str, spec: Any, base_case, key: str) -> StudyParameter:
    from railcore.case_file import get_parameter

    if not isinstance(spec, Mapping):
        raise StudyError(source, key, f"got {spec!r}, expected a table, e.g. {{ range = [\"-30%\", \"+10%\"] }}")
    unknown = sorted(set(spec) - _PARAMETER_KEYS)
    if unknown:
        raise StudyError(source, f"{key}.{unknown[0]}", f"unknown key; allowed: {', '.join(sorted(_PARAMETER_KEYS))}")
    base = get_parameter(base_case, path)
    if base is not None and (isinstance(base, bool) or not isinstance(base, (int, float))):
        raise StudyError(source, key, f"{path} is {base!r} in the base case, not a number: only numeric "
                         "parameters can be varied")
    if _allowed_value(base_case, path).kind != "float":
        raise StudyError(source, key, f"{path} is not a real-valued parameter (its case-file type: "
                         f"{_allowed_value(base_case, path).kind}); only real-valued parameters can be varied")
    base = None if base is None else float(base)
    dist = spec.get("distribution", "uniform")
    if dist not in DISTRIBUTIONS:
        raise StudyError(source, f"{key}.distribution", f"got {dist!r}, expected one of "
                         + ", ".join(repr(d) for d in DISTRIBUTIONS))
    lower = upper = mean = sd = None
    if dist in ("uniform", "truncnorm"):
        rng = spec.get("range")
        if not isinstance(rng, list) or len(rng) != 2:
            raise StudyError(source, f"{key}.range", f"got {rng!r}, expected two values [lower, upper], numbers "
                             "(SI) or relative to the base value, e.g. [\"-30%\", \"+10%\"]")
        lower, upper = (_number(source, f"{key}.range", v, base) for v in rng)
        if not lower < upper:
            raise StudyError(source, f"{key}.range", f"got {rng!r} = [{lower:g}, {upper:g}], expected lower < upper")
        for end in (lower, upper):
            _check_end(source, f"{key}.range", base_case, path, end)
    elif "range" in spec:
        raise StudyError(source, f"{key}.range", "a normal distribution has no range; use distribution = "
                         "'truncnorm' to bound it")
    if dist in ("normal", "truncnorm"):
        for k in ("mean", "sd"):
            if k not in spec:
                raise StudyError(source, f"{key}.{k}", f"missing: a {dist} distribution needs mean and sd")
        mean = _number(source, f"{key}.mean", spec["mean"], base)
        sd = _spread(source, f"{key}.sd", spec["sd"], base)
        if dist == "normal":
            _check_end(source, f"{key}.mean", base_case, path, mean)
        elif not lower <= mean <= upper:
            raise StudyError(source, f"{key}.mean", f"got {mean:g}, expected within the range [{lower:g}, {upper:g}]")
    elif "mean" in spec or "sd" in spec:
        raise StudyError(source, f"{key}.{'mean' if 'mean' in spec else 'sd'}",
                         "only for distribution = 'normal' or 'truncnorm'")
    if base is None:
        base = mean if mean is not None else 0.5 * (lower + upper)
    return StudyParameter(path, base, dist, lower, upper, mean, sd)


def _base_case_ref(source: str, value: Any, folder: Path) -> tuple[str, str]:
    """(built-in name or absolute path, text of the case file) of ``[study] case``."""
    from railcore.case_file import builtin_case_names

    if not isinstance(value, str) or not value:
        raise StudyError(source, "study.case", f"got {value!r}, expected a built-in case name or a case file")
    if value in builtin_case_names(include_profile_cases=True, include_vehicle_cases=True):
        text = (resources.files("railcore.cases") / f"{value}.toml").read_text(encoding="utf-8")
        return value, text
    path = Path(value) if Path(value).is_absolute() else folder / value
    if not path.is_file():
        raise StudyError(source, "study.case", f"got {value!r}: no built-in case of that name and no file {path}; "
                         "built-in cases: " + ", ".join(builtin_case_names(True, True)))
    return str(path.resolve()), path.read_text(encoding="utf-8")


def base_case(study: Study):
    """The study's base case: its case with the study's ``[speed]`` keys applied."""
    from railcore.case_file import load_case, with_parameters

    case = load_case(study.case)
    return with_parameters(case, {f"speed.{k}": v for k, v in study.speed.items()}) if study.speed else case


def read_study(name_or_path: str | Path) -> Study:
    """Read and check a study file (or a built-in study by name).

    Raises
    ------
    StudyError
        Naming the file, the key and what is allowed (also for an invalid base case, an unknown
        parameter path, a range end the case refuses, a design without its ``samples``/``levels``).
    """
    text, source, folder = _study_text(name_or_path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(source, "", f"not a valid TOML file ({exc})") from None
    unknown = sorted(set(data) - {"study", "speed", "parameters", "nonlinear"})
    if unknown:
        raise StudyError(source, unknown[0], "unknown table; allowed tables: [study], [speed], [parameters], "
                         "[nonlinear]")
    s = data.get("study")
    if not isinstance(s, Mapping):
        raise StudyError(source, "study", "missing table [study] (name, case, design, ...)")
    unknown = sorted(set(s) - _STUDY_KEYS)
    if unknown:
        raise StudyError(source, f"study.{unknown[0]}",
                         f"unknown key; allowed keys in [study]: {', '.join(sorted(_STUDY_KEYS))}")
    name = s.get("name", Path(source).stem if not source.startswith("<") else "study")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise StudyError(source, "study.name",
                         f"got {name!r}, expected letters, digits, '_', '-', '.' (it names the folder)")
    case_ref, case_text = _base_case_ref(source, s.get("case"), folder)
    design = s.get("design")
    if design not in DESIGNS:
        raise StudyError(source, "study.design", f"got {design!r}, expected one of {', '.join(map(repr, DESIGNS))}")
    samples = levels = None
    if design in ("lhs", "morris", "sobol"):
        if "samples" not in s:
            raise StudyError(source, "study.samples", f"missing: design '{design}' needs samples ("
                             + {"lhs": "the number of samples", "morris": "the number of trajectories",
                                "sobol": "the base sample count N, a power of 2"}[design] + ")")
        samples = _integer(source, "study.samples", s["samples"], 2 if design == "morris" else 1, 10_000_000)
        if design == "sobol" and samples & (samples - 1):
            raise StudyError(source, "study.samples", f"got {samples}, expected a power of 2 for the Sobol "
                             "sequence (Saltelli's scheme: N (k + 2) samples)")
    elif "samples" in s:
        raise StudyError(source, "study.samples", f"design '{design}' takes levels, not samples")
    if design in ("oat", "grid", "morris"):
        levels = _integer(source, "study.levels", s.get("levels", 4 if design == "morris" else 3), 2, 1000)
        if design == "morris" and levels % 2:
            raise StudyError(source, "study.levels", f"got {levels}, expected an even number of Morris grid levels")
    elif "levels" in s:
        raise StudyError(source, "study.levels", f"design '{design}' takes samples, not levels")
    seed = _integer(source, "study.seed", s.get("seed", 0), 0, 2**32 - 1)
    model = s.get("model", "native")
    if model not in MODELS:
        raise StudyError(source, "study.model", f"got {model!r}, expected one of {', '.join(map(repr, MODELS))}")
    compute = s.get("compute", "linear")
    if compute not in COMPUTE:
        raise StudyError(source, "study.compute", f"got {compute!r}, expected 'linear' (the linear critical speed "
                         "and its crossings) or 'nonlinear' (also the nonlinear critical speed, settings in "
                         "[nonlinear])")
    from validation.study.nonlinear import NonlinearSettings, check_settings

    nonlinear = check_settings(data["nonlinear"], source, StudyError) if "nonlinear" in data else NonlinearSettings()
    if compute == "nonlinear" and model != "native":
        raise StudyError(source, "study.model", f"got {model!r} with compute = 'nonlinear': the nonlinear "
                         "critical speed per sample runs on the native model (its compiled engine); use "
                         "model = 'native'")
    zeta_min = s.get("zeta_min", 0.0)
    if isinstance(zeta_min, bool) or not isinstance(zeta_min, (int, float)) or not 0.0 <= zeta_min < 1.0:
        raise StudyError(source, "study.zeta_min", f"got {zeta_min!r}, expected a number 0 <= value < 1")
    design_speed = s.get("design_speed")
    if design_speed is not None and (isinstance(design_speed, bool) or not isinstance(design_speed, (int, float))
                                     or not math.isfinite(design_speed) or design_speed <= 0):
        raise StudyError(source, "study.design_speed", f"got {design_speed!r}, expected a speed > 0 (m/s)")
    batch_size = s.get("batch_size")
    if batch_size is not None:
        batch_size = _integer(source, "study.batch_size", batch_size, 1, 100_000)
    description = s.get("description", "")
    if not isinstance(description, str):
        raise StudyError(source, "study.description", f"got {description!r}, expected a string")

    speed = data.get("speed", {})
    if not isinstance(speed, Mapping):
        raise StudyError(source, "speed", "expected a table of V_min, V_max (m/s), n_scan")
    unknown = sorted(set(speed) - _SPEED_KEYS)
    if unknown:
        raise StudyError(source, f"speed.{unknown[0]}", "unknown key; allowed keys in [speed]: V_min, V_max, n_scan")
    from railcore.case_file import load_case, with_parameters

    try:
        case = load_case(case_ref)
    except CaseError as exc:
        raise StudyError(source, "study.case", str(exc)) from None
    try:
        case = with_parameters(case, {f"speed.{k}": v for k, v in speed.items()}) if speed else case
    except CaseError as exc:
        raise StudyError(source, exc.key or "speed", exc.detail) from None
    if design_speed is not None and not case.speed.V_min <= design_speed <= case.speed.V_max:
        raise StudyError(source, "study.design_speed", f"got {design_speed:g} m/s, expected within the speed range "
                         f"[{case.speed.V_min:g}, {case.speed.V_max:g}] m/s (beyond it V_cr is not resolved)")

    table = data.get("parameters")
    if not isinstance(table, Mapping) or not table:
        raise StudyError(source, "parameters", "missing or empty: give at least one parameter, e.g. "
                         "\"wheelset.w1.m_w\" = { range = [\"-5%\", \"+5%\"] }")
    parameters, seen = [], {}
    for pattern, spec in table.items():
        key = f"parameters.{pattern!r}" if "." in pattern else f"parameters.{pattern}"
        nested = isinstance(spec, Mapping) and all(isinstance(v, Mapping) for v in spec.values())
        if nested and not set(spec) & _PARAMETER_KEYS:
            # an unquoted dotted key ([parameters] wheelset.w1.m_w = ...) parses as nested tables
            raise StudyError(source, key, "quote the parameter path: \"wheelset.w1.m_w\" = { range = [...] }")
        for path in _expand(source, key, pattern, case):
            if path in seen:
                raise StudyError(source, key, f"{path} is already varied by parameters.{seen[path]!r}")
            seen[path] = pattern
            try:
                parameters.append(_parameter(source, path, spec, case, key))
            except StudyError as exc:
                if path == pattern:
                    raise
                raise StudyError(source, exc.key, f"{path}: {exc.detail}") from None  # which of the matches
    n_total = len(parameters)
    if design == "grid" and levels ** n_total > MAX_GRID_SAMPLES:
        raise StudyError(source, "study.levels", f"a full-factorial grid of {n_total} parameters at {levels} levels "
                         f"is {levels}^{n_total} samples, more than {MAX_GRID_SAMPLES}: use design 'lhs' or 'sobol'")
    if design in ("oat", "grid", "morris"):
        unbounded = [p.path for p in parameters if not p.bounded]
        if unbounded:
            raise StudyError(source, "parameters", f"design '{design}' needs a range for every parameter; "
                             f"{unbounded[0]} has a normal distribution (no ends): use 'truncnorm' or design "
                             "'lhs'/'sobol'")
    if design == "morris":
        shaped = [p.path for p in parameters if p.distribution != "uniform"]
        if shaped:
            raise StudyError(source, "parameters", f"design 'morris' screens uniform ranges; {shaped[0]} has a "
                             f"{[p for p in parameters if p.path == shaped[0]][0].distribution} distribution")
    digest = hashlib.sha256(text.encode() + b"\0" + case_text.encode()).hexdigest()
    return Study(source, name, description, case_ref, design, samples, levels, seed, tuple(parameters),
                 dict(speed), model, float(zeta_min), None if design_speed is None else float(design_speed),
                 batch_size, text, digest, compute, nonlinear)


def with_nonlinear(study: Study) -> Study:
    """``study`` computing also the nonlinear critical speed (``railhunt study --nonlinear``).

    Its digest changes with it (a study folder holds the rows of one computation: a linear
    study's folder is refused for the nonlinear one unless ``--new``); a study whose file
    already says ``compute = "nonlinear"`` is returned as it is.
    """
    from dataclasses import replace

    if study.compute == "nonlinear":
        return study
    if study.model != "native":
        raise StudyError(study.source, "study.model", f"got {study.model!r} with --nonlinear: the nonlinear "
                         "critical speed per sample runs on the native model; use model = 'native'")
    digest = hashlib.sha256(study.digest.encode() + b"\0compute=nonlinear").hexdigest()
    return replace(study, compute="nonlinear", digest=digest)


__all__ = ["COMPUTE", "DESIGNS", "DISTRIBUTIONS", "MODELS", "Study", "StudyError", "StudyParameter",
           "base_case", "builtin_study_names", "read_study", "with_nonlinear"]
