"""Trainsets: N cars of the vehicle description in a row, adjacent carbodies joined by an
equivalent coupler (``docs/trainsets.md``).

A trainset is not a new kind of dynamics: it is the cars' bodies and force elements side by side
and a few more spring-dampers of law (A1) (:func:`railcore.vehicle_assembly.spring_damper_force`)
between neighbouring carbodies, the couplers. :func:`trainset_vehicle` merges the cars into one
:class:`TrainsetVehicle` (a :class:`railcore.vehicle.Vehicle` whose wheelsets, bogies and
suspensions are the cars', numbered along the train, so that every model's per-wheelset lookup
works unchanged), and :func:`railcore.vehicle_assembly.assemble_trainset` gives its
:class:`railcore.vehicle_assembly.VehicleAssembly`, which :func:`railcore.vehicle_assembly.assemble`
returns for a trainset; :func:`railcore.case_file.read_trainset` reads a case file of one. This
module is the description only (it imports neither, so that they can import it). Both models (the
native DeNOC forest, the Exudyn rigid bodies) read that assembly and nothing else about the topology.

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

import re
from dataclasses import dataclass, field, replace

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
#: A per-car table or path name (``c2``) and a coupler's (``k1``).
CAR_NAME = re.compile(r"c(\d+)")
COUPLER_NAME = re.compile(r"k(\d+)")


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
# The merged vehicle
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


__all__ = ["CAR_NAME", "COUPLER_KEYS", "COUPLER_NAME", "TRAINSET_KEYS", "TRAINSET_TABLES", "Coupler", "TrainsetCase",
           "TrainsetVehicle", "car_positions", "car_prefix", "trainset_vehicle"]
