"""Trainsets: N cars of the vehicle description in a row, adjacent carbodies joined by an
equivalent coupler (``docs/trainsets.md``).

A trainset is not a new kind of dynamics: it is the cars' bodies and force elements side by side
and a few more spring-dampers of law (A1) (:func:`railcore.vehicle_assembly.spring_damper_force`)
between neighbouring carbodies, the couplers. :func:`trainset_vehicle` merges the cars into one
:class:`TrainsetVehicle` (a :class:`railcore.vehicle.Vehicle` whose wheelsets, bogies and
suspensions are the cars', numbered along the train, so that every model's per-wheelset lookup
works unchanged), and :func:`assemble_trainset` gives its
:class:`railcore.vehicle_assembly.VehicleAssembly`, which :func:`railcore.vehicle_assembly.assemble`
returns for a trainset. Both models (the native DeNOC forest, the Exudyn rigid bodies) read that
assembly and nothing else about the topology.

Names
-----
Car i (1 = front) has the bodies ``"c<i>.w1"`` .. ``"c<i>.w4"``, ``"c<i>.b1"``, ``"c<i>.b2"``,
``"c<i>.c"`` (its carbody), coordinates ``"c<i>.w1.y"``, ...; its force elements keep their car
paths behind ``"car.c<i>."`` (``"car.c2.primary.w1.left"``). Coupler k (1 = front) joins car k to
car k + 1: ``"coupler.k<k>.lateral"``, ``"coupler.k<k>.yaw.left"``, ``"coupler.k<k>.yaw.right"``.

The equivalent coupler (``docs/trainsets.md``, eqs. T1-T4)
-----------------------------------------------------------
Pivot P_k on the front car at l_r behind its carbody CG, pivot Q_k on the rear car at l_f ahead
of its CG, both at height h above the rail, L apart (so the carbody CGs are l_r + L + l_f
apart). Between them:

* a lateral spring-damper (k_y, c_y) from P_k to Q_k (law A1 along y), and
* a yaw spring-damper (k_psi, c_psi) on the relative yaw of the two carbodies, realised as a pair
  of longitudinal spring-dampers at y = +-l_y_psi between the pivots' cross-sections with
  k_x = k_psi / (2 l_y_psi^2), c_x = c_psi / (2 l_y_psi^2) each (eq. T3: their yaw moment is
  -k_psi (psi_u - psi_l) exactly to first order).

Optional inter-car yaw dampers (c_yd > 0): a pair of longitudinal Maxwell elements (law A2,
:class:`railcore.vehicle_assembly.MaxwellDamper`) at y = +-l_y_yd between the same cross-sections
(T5), as the bogies' yaw dampers.

A coupler with all five values k_y, c_y, k_psi, c_psi, c_yd zero has no element: the cars are then
independent.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from railcore.errors import CaseError
from railcore.vehicle import Vehicle, VehicleCase

#: The keys of a ``[coupler]`` table: (unit, doc, default or None for required, lower bound, strict).
COUPLER_KEYS = {
    "l_r": ("m", "pivot on the front car, behind its carbody CG", None, 0.0, False),
    "l_f": ("m", "pivot on the rear car, ahead of its carbody CG", None, 0.0, False),
    "h": ("m", "pivot height above the top of rail", None, 0.0, True),
    "L": ("m", "coupler length between the two pivots", 0.0, 0.0, False),
    "k_y": ("N/m", "lateral stiffness between the pivots", 0.0, 0.0, False),
    "c_y": ("N s/m", "lateral damping between the pivots", 0.0, 0.0, False),
    "k_psi": ("N m/rad", "yaw stiffness between the carbodies", 0.0, 0.0, False),
    "c_psi": ("N m s/rad", "yaw damping between the carbodies", 0.0, 0.0, False),
    "l_y_psi": ("m", "half spacing of the longitudinal pair that carries the yaw stiffness", 0.5, 0.0, True),
    "c_yd": ("N s/m", "inter-car yaw damper, each of the pair (0: none)", 0.0, 0.0, False),
    "k_yd": ("N/m", "series stiffness of each inter-car yaw damper", 1e7, 0.0, True),
    "l_y_yd": ("m", "half spacing of the inter-car yaw dampers", 1.2, 0.0, True),
}
#: The keys of ``[trainset]``.
TRAINSET_KEYS = ("n_cars", "car", "cars")
#: A trainset file's tables.
TRAINSET_TABLES = ("case", "trainset", "car", "coupler", "speed", "contact_forces")
#: A per-car table name under ``[car]``.
_CAR = re.compile(r"c(\d+)")
_COUPLER = re.compile(r"k(\d+)")


@dataclass(frozen=True)
class Coupler:
    """The equivalent coupler k between car k (front) and car k + 1 (``docs/trainsets.md``).

    Attributes
    ----------
    index : int
        k, 1 for the front coupler.
    l_r, l_f : float
        Pivot distances behind the front car's and ahead of the rear car's carbody CG, m.
    h : float
        Pivot height above the top of rail, m.
    L : float
        Length between the pivots, m.
    k_y, c_y : float
        Lateral stiffness (N/m) and damping (N s/m) between the pivots.
    k_psi, c_psi : float
        Yaw stiffness (N m/rad) and damping (N m s/rad) between the carbodies.
    l_y_psi : float
        Half spacing of the longitudinal pair that carries the yaw stiffness, m (T3).
    c_yd, k_yd, l_y_yd : float
        Inter-car yaw dampers: a pair of longitudinal Maxwell elements (law A2) at y = +-l_y_yd
        between the pivots' cross-sections, dashpot c_yd (N s/m, 0: none) in series with k_yd
        (N/m) each (T5).
    """

    index: int
    l_r: float
    l_f: float
    h: float
    L: float = 0.0
    k_y: float = 0.0
    c_y: float = 0.0
    k_psi: float = 0.0
    c_psi: float = 0.0
    l_y_psi: float = 0.5
    c_yd: float = 0.0
    k_yd: float = 1e7
    l_y_yd: float = 1.2

    @property
    def path(self) -> str:
        """``"coupler.k<index>"``."""
        return f"coupler.k{self.index}"

    @property
    def spacing(self) -> float:
        """Distance between the two carbody CGs, l_r + L + l_f, m."""
        return self.l_r + self.L + self.l_f

    @property
    def is_free(self) -> bool:
        """No stiffness and no damping: the coupler transmits nothing."""
        return self.k_y == self.c_y == self.k_psi == self.c_psi == self.c_yd == 0.0


@dataclass(frozen=True)
class TrainsetVehicle(Vehicle):
    """N cars and their couplers as one vehicle (model ``"trainset"``).

    The inherited fields are the cars' components in train order, renumbered along the train
    (wheelset 4 (i - 1) + j is wheelset j of car i, bogie 2 (i - 1) + k its bogie k, positions
    shifted to car i's place), so that the models' per-wheelset lookups (``wheelset(j)``,
    ``creep[j - 1]``, ``primary_of(j, side)``) serve the whole train.

    Attributes
    ----------
    cars : tuple of railcore.vehicle.Vehicle
        Each car as read (its own frame and numbering), front first.
    car_x : tuple of float
        Where each car's origin sits along x in the train frame (car 1 at 0), m.
    couplers : tuple of Coupler
        N - 1 couplers, front first.
    """

    cars: tuple[Vehicle, ...] = ()
    car_x: tuple[float, ...] = ()
    couplers: tuple[Coupler, ...] = ()

    @property
    def n_cars(self) -> int:
        return len(self.cars)

    @property
    def total_mass(self) -> float:
        """Mass of every car's moving bodies, kg."""
        return float(sum(c.total_mass for c in self.cars))

    def car_of_wheelset(self, j: int) -> tuple[int, int]:
        """(car, wheelset within the car), 1-based, of train wheelset ``j``."""
        for i, car in enumerate(self.cars, start=1):
            if j <= len(car.wheelsets):
                return i, j
            j -= len(car.wheelsets)
        raise IndexError(f"the trainset has {len(self.wheelsets)} wheelsets, not {j}")


@dataclass(frozen=True)
class TrainsetCase(VehicleCase):
    """A trainset case (``model = "trainset"``): a :class:`railcore.vehicle.VehicleCase` whose
    vehicle is a :class:`TrainsetVehicle`, plus each car's own case.

    Attributes
    ----------
    cars : tuple of railcore.vehicle.VehicleCase
        Each car's case as read with its overrides (for the car's own analysis).
    """

    cars: tuple[VehicleCase, ...] = field(default=(), repr=False)

    @property
    def trainset(self) -> TrainsetVehicle:
        return self.vehicle


# --------------------------------------------------------------------------------------------------
# The merged vehicle and its assembly
# --------------------------------------------------------------------------------------------------

def car_positions(cars, couplers) -> tuple[float, ...]:
    """Each car's origin along the train, m: car 1 at 0, and each coupler puts the rear car's
    carbody CG ``coupler.spacing`` behind the front car's (eq. T1)."""
    x = [0.0]
    for k, c in enumerate(couplers):
        front, rear = cars[k].carbody, cars[k + 1].carbody
        x.append(x[-1] + front.dx_c - c.spacing - rear.dx_c)
    return tuple(x)


def trainset_vehicle(cars, couplers) -> TrainsetVehicle:
    """The cars (front first) and the N - 1 couplers as one :class:`TrainsetVehicle`.

    Raises
    ------
    ValueError
        For a car that is not a car (a bogie has no carbody to couple) or a wrong number of couplers.
    """
    cars, couplers = tuple(cars), tuple(couplers)
    for i, car in enumerate(cars, start=1):
        if car.model != "car" or car.carbody is None:
            raise ValueError(f"car c{i}: a trainset couples cars (model 'car'), got model {car.model!r}")
    if len(couplers) != len(cars) - 1:
        raise ValueError(f"{len(cars)} cars need {len(cars) - 1} couplers, got {len(couplers)}")
    xs = car_positions(cars, couplers)
    wheelsets, wx, wb, creep, bogies, primary, secondary, dampers = [], [], [], [], [], [], [], []
    nw = nb = 0
    for car, x0 in zip(cars, xs):
        wheelsets += car.wheelsets
        wx += [x + x0 for x in car.wheelset_x]
        wb += [None if b is None else b + nb for b in car.wheelset_bogie]
        creep += car.creep
        bogies += [replace(b, index=b.index + nb, x=b.x + x0, wheelsets=tuple(j + nw for j in b.wheelsets))
                   for b in car.bogies]
        primary += [replace(p, wheelset=p.wheelset + nw, bogie=None if p.bogie is None else p.bogie + nb)
                    for p in car.primary]
        secondary += [replace(s, bogie=s.bogie + nb) for s in car.secondary]
        dampers += [replace(d, bogie=d.bogie + nb) for d in car.yaw_dampers]
        nw, nb = nw + len(car.wheelsets), nb + len(car.bogies)
    return TrainsetVehicle(model="trainset", wheelsets=tuple(wheelsets), wheelset_x=tuple(wx),
                           wheelset_bogie=tuple(wb), creep=tuple(creep), bogies=tuple(bogies), carbody=None,
                           primary=tuple(primary), secondary=tuple(secondary), yaw_dampers=tuple(dampers),
                           cars=cars, car_x=xs, couplers=couplers)


def car_prefix(i: int) -> str:
    """The body-name prefix of car ``i``: ``"c<i>."``."""
    return f"c{i}."


def coupler_elements(coupler: Coupler, front, rear) -> list:
    """The spring-dampers (A1) of one coupler (eqs. T2, T3) between the carbody bodies ``front``
    (upper) and ``rear`` (lower) of the assembly (:class:`railcore.vehicle_assembly.Body`, train
    frame).

    Returns
    -------
    list of railcore.vehicle_assembly.SpringDamper
        ``lateral`` (if k_y or c_y) and the yaw pair ``yaw.left``, ``yaw.right`` (if k_psi or
        c_psi); no preload (the couplers carry nothing in the reference pose).
    """
    from railcore.vehicle_assembly import SpringDamper

    P = np.array([front.position[0] - coupler.l_r, 0.0, coupler.h])  # on the front car (T1)
    Q = np.array([rear.position[0] + coupler.l_f, 0.0, coupler.h])   # on the rear car
    zero = np.zeros(3)
    out = []
    if coupler.k_y or coupler.c_y:
        out.append(SpringDamper(f"{coupler.path}.lateral", front.name, rear.name, P - front.position,
                                Q - rear.position, np.array([0.0, coupler.k_y, 0.0]),
                                np.array([0.0, coupler.c_y, 0.0]), zero))
    if coupler.k_psi or coupler.c_psi:
        b = coupler.l_y_psi
        k, c = coupler.k_psi / (2.0 * b * b), coupler.c_psi / (2.0 * b * b)  # (T3)
        for side, s in (("left", 1.0), ("right", -1.0)):
            dy = np.array([0.0, s * b, 0.0])
            out.append(SpringDamper(f"{coupler.path}.yaw.{side}", front.name, rear.name, P + dy - front.position,
                                    Q + dy - rear.position, np.array([k, 0.0, 0.0]), np.array([c, 0.0, 0.0]), zero))
    return out


def coupler_dampers(coupler: Coupler, front, rear) -> list:
    """The inter-car yaw dampers of one coupler (T5): two Maxwell elements (A2) along x at
    y = +-l_y_yd in the pivots' cross-sections (at height h), from the front carbody (upper) to the
    rear one (lower); none when c_yd = 0 (a dashpot without resistance transmits nothing)."""
    from railcore.vehicle_assembly import MaxwellDamper

    if coupler.c_yd == 0.0:
        return []
    P = np.array([front.position[0] - coupler.l_r, 0.0, coupler.h])
    Q = np.array([rear.position[0] + coupler.l_f, 0.0, coupler.h])
    out = []
    for side, s in (("left", 1.0), ("right", -1.0)):
        dy = np.array([0.0, s * coupler.l_y_yd, 0.0])
        out.append(MaxwellDamper(f"{coupler.path}.yaw_damper.{side}", front.name, rear.name, P + dy - front.position,
                                 Q + dy - rear.position, np.array([1.0, 0.0, 0.0]), coupler.c_yd, coupler.k_yd))
    return out


def assemble_trainset(vehicle: TrainsetVehicle, kinematics: str = "exact"):
    """The :class:`railcore.vehicle_assembly.VehicleAssembly` of a trainset: every car's bodies and
    elements renamed (module docstring) and placed at the car's position, then the couplers.

    Parameters
    ----------
    vehicle : TrainsetVehicle
    kinematics : {"exact", "textbook"}
    """
    from railcore.vehicle_assembly import WHEELSET, FRAME, VehicleAssembly, assemble

    bodies, elements, dampers = [], [], []
    nw = nb = 0
    for i, (car, x0) in enumerate(zip(vehicle.cars, vehicle.car_x), start=1):
        a = assemble(car, kinematics)
        pre = car_prefix(i)
        shift = np.array([x0, 0.0, 0.0])
        for b in a.bodies:
            index = b.index + (nw if b.kind == WHEELSET else nb if b.kind == FRAME else 0)
            bodies.append(replace(b, name=pre + b.name, position=b.position + shift, index=index))

        def moved(e):
            upper = None if e.upper is None else pre + e.upper
            return replace(e, name=f"car.{pre}{e.name}", upper=upper, lower=pre + e.lower)

        elements += [moved(e) for e in a.elements]
        dampers += [moved(d) for d in a.dampers]
        nw, nb = nw + len(car.wheelsets), nb + len(car.bogies)
    by_name = {b.name: b for b in bodies}
    for c in vehicle.couplers:
        elements += coupler_elements(c, by_name[f"c{c.index}.c"], by_name[f"c{c.index + 1}.c"])
        dampers += coupler_dampers(c, by_name[f"c{c.index}.c"], by_name[f"c{c.index + 1}.c"])
    return VehicleAssembly(vehicle, kinematics, tuple(bodies), tuple(elements), 0.0, tuple(dampers))


# --------------------------------------------------------------------------------------------------
# The case file
# --------------------------------------------------------------------------------------------------

def _number(source: str, path: str, value: Any, unit: str, lower: float, strict: bool) -> float:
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
        vals[key] = _number(source, f"{path}.{key}", value, unit, lower, strict)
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


def _deep_merge(base: Mapping, over: Mapping) -> dict:
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _car_file(source: str, path: str, name: str, base_dir: Path) -> tuple[dict, Path, str]:
    """The tables of a car case file given by built-in name or path (relative to the trainset file)."""
    import tomllib
    from importlib import resources

    from railcore.case_file import builtin_case_names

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
    from railcore.case_document import CaseDocument
    from railcore.case_file import _read_section, case_from_mapping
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
        tables = _deep_merge(tables, shared)
        tables = _deep_merge(tables, per_car.get(f"c{i}", {}))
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
    from railcore.case_file import get_parameter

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


__all__ = ["COUPLER_KEYS", "Coupler", "TrainsetCase", "TrainsetVehicle", "assemble_trainset", "car_positions",
           "car_prefix", "coupler_dampers", "coupler_elements", "get_trainset_parameter", "read_trainset",
           "trainset_vehicle",
           "trainset_with_parameters"]
