"""The carbody floor points at which both vehicle models report accelerations
(``docs/vehicle_model.md``, "Time simulation": ride comfort, EN 12299, is measured at floor level
on the centreline above the bogie centres and at mid-car).

The bogie frames' points above each wheelset's centre (:func:`frame_points`, EN 14363's simplified
method) likewise. One definition, read from the assembly (:mod:`railcore.vehicle_assembly`), for the native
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


@dataclass(frozen=True)
class FramePoint:
    """A point of a bogie frame above one of its wheelsets' centres (EN 14363's simplified method
    measures the frame's lateral acceleration there).

    Attributes
    ----------
    name : str
        ``"b1.w1"``: frame ``b1`` above wheelset ``w1``.
    body, wheelset : str
        The frame and the wheelset.
    point : ndarray (3,)
        Its reference position in the vehicle frame, m: the wheelset's reference x, y = 0, the
        frame's reference CG height.
    arm : ndarray (3,)
        From the frame's reference CG, frame axes, m.
    """

    name: str
    body: str
    wheelset: str
    point: np.ndarray
    arm: np.ndarray


def frame_points(assembly) -> tuple[FramePoint, ...]:
    """The points of every bogie frame above its wheelsets' centres (front first), from the
    primary suspension of ``assembly`` (:class:`railcore.vehicle_assembly.VehicleAssembly`): a
    wheelset belongs to the frame its primary springs hang from. None without frames."""
    bodies = {b.name: b for b in assembly.bodies}
    pairs = []
    for e in assembly.elements:
        lo, up = bodies.get(e.lower), bodies.get(e.upper)
        if lo is None or up is None or lo.kind != "wheelset" or up.kind != "frame":
            continue
        if (up.name, lo.name) not in pairs:
            pairs.append((up.name, lo.name))
    out = []
    for frame, wheelset in sorted(pairs, key=lambda p: [b.name for b in assembly.bodies].index(p[1])):
        c_ref = np.asarray(bodies[frame].position, dtype=float)
        point = np.array([float(bodies[wheelset].position[0]), 0.0, c_ref[2]])
        out.append(FramePoint(f"{frame}.{wheelset}", frame, wheelset, point, point - c_ref))
    return tuple(out)


__all__ = ["DEFAULT_FLOOR_HEIGHT", "FloorPoint", "FramePoint", "floor_points", "frame_points"]
