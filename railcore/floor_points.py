"""The carbody floor points at which both vehicle models report accelerations
(``docs/vehicle_model.md``, "Time simulation": ride comfort, EN 12299, is measured at floor level
on the centreline above the bogie centres and at mid-car).

One definition, read from the assembly (:mod:`railcore.vehicle_assembly`), for the native
``VehicleResponse`` (:mod:`native_model.vehicle.response`) and the Exudyn vehicle's sensors
(:func:`exudyn_models.vehicle.simulate`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Default carbody floor height above the top of rail, m: a typical passenger coach floor (the
#: Manchester car's CG is at 1.8 m, so 0.6 m below it).
DEFAULT_FLOOR_HEIGHT = 1.2


@dataclass(frozen=True)
class FloorPoint:
    """A point of the carbody floor, fixed in the carbody.

    Attributes
    ----------
    name : str
        ``"b1"`` (above the front bogie centre), ``"mid"`` (mid-car), ``"b2"``.
    point : ndarray (3,)
        Its reference position in the vehicle frame, m (x along the car, y = 0, z the floor height
        above the top of rail).
    arm : ndarray (3,)
        From the carbody's reference CG, carbody axes, m.
    """

    name: str
    point: np.ndarray
    arm: np.ndarray


def floor_points(assembly, floor_height: float | None = None) -> tuple[FloorPoint, ...]:
    """The floor points of the carbody ``"c"`` of ``assembly`` (a
    :class:`railcore.vehicle_assembly.VehicleAssembly`; none for a bogie or a suspended wheelset:
    no carbody).

    Parameters
    ----------
    floor_height : float, optional
        Floor height above the top of rail, m (default :data:`DEFAULT_FLOOR_HEIGHT`).

    Raises
    ------
    ValueError
        A floor height that is not a finite number.
    """
    if "c" not in [b.name for b in assembly.bodies]:
        return ()
    z = DEFAULT_FLOOR_HEIGHT if floor_height is None else float(floor_height)
    if not np.isfinite(z):
        raise ValueError(f"floor_height must be a finite height above the top of rail (m), got {floor_height!r}")
    c_ref = np.asarray(assembly.body("c").position, dtype=float)
    bogies = assembly.vehicle.bogies
    xs = [("b1", bogies[0].x), ("mid", 0.0)] + ([("b2", bogies[1].x)] if len(bogies) > 1 else [])
    return tuple(FloorPoint(n, np.array([x, 0.0, z]), np.array([x, 0.0, z]) - c_ref) for n, x in xs)


__all__ = ["DEFAULT_FLOOR_HEIGHT", "FloorPoint", "floor_points"]
