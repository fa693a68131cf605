"""The rails' velocity the wheels' creepages are measured against, on irregular track: the one law
of every model (``docs/track_irregularities.md``, "The creepage twin", eq. T15).

A wheel's creepages are its material velocity at the contact relative to the rail's, divided by
V (``railcore.contact_law``, L1). On irregular track two versions of the rail's velocity are
kept, twins (``creep_velocity``):

- ``"material"`` (default): the rails are fixed in the ground, so in the vehicle axes (moving
  at V e_x) their material runs at -V e_x whatever their shape. Exact at the true contact point;
  the models evaluate it at the contact of the rails' 2-D geometry (no rail pitch), below the
  centre, where a wheel rolling up a rising rail reads the rail's vertical velocity V z_rail' as
  the lateral slip sin(delta) V z_rail'.
- ``"rail_geometry"``: the velocity of the rails' moving shape in translation and roll plus their
  material's running speed along the rails' yawed axis,

      w(O + r) = O' + omega_roll x r - V R e_x,   omega_rail = omega_roll,                   (T15)

  O' = V (0, y_t', z_t'), omega_roll = V phi_t' R_z(psi_t) e_x, R e_x = (cos psi_t, sin psi_t, 0),
  r from the rails' centre O = (0, y_t, z_t) at the top of rail to the point (vehicle axes); the
  rail's angular velocity omega_roll enters the spin creepage. To first order it is the material
  velocity at the true contact point, shifted along the pitched rail: the vertical velocity of
  the shape under the wheel, V (z_t' +- b phi_t'), is what that shift cancels. Laterally the
  moving shape's V y_t' and the yawed rail's V sin(psi_t) cancel (to third order in psi_t), as
  would a rail's gauge rate +- V g'/2 and its own yaw +- g'/2, so the gauge does not enter: the
  lateral creepage of a rolling wheelset stays y'/V - psi in the vehicle axes, y_r'/V -
  (psi - psi_t - s g'/2) relative to rail s.

:func:`rail_velocity` is plain numeric code (numba compiles it as it is for the compiled native
path); the native reference path and the Exudyn contact user functions call it as it is.
"""

from __future__ import annotations

import math

from railcore.errors import ModelError

#: The twins, by name; :func:`creep_velocity_code` gives the code :func:`rail_velocity` takes.
CREEP_VELOCITIES = ("material", "rail_geometry")
MATERIAL, RAIL_GEOMETRY = 0, 1


def creep_velocity_code(name: str) -> int:
    """The code of ``name`` in :data:`CREEP_VELOCITIES`.

    Raises
    ------
    railcore.errors.ModelError
        ``name`` is not one of them.
    """
    if name not in CREEP_VELOCITIES:
        raise ModelError(f"creep_velocity must be one of {CREEP_VELOCITIES}, got {name!r}")
    return CREEP_VELOCITIES.index(name)


def rail_velocity(mode, pose, V, r, out):
    """The rails' velocity at the point O + ``r`` and their angular velocity, eq. (T15): fills
    ``out``.

    Parameters
    ----------
    mode : int
        :data:`MATERIAL` or :data:`RAIL_GEOMETRY` (:func:`creep_velocity_code`).
    pose : ndarray (4, 3)
        :func:`railcore.track_input.rail_pose` at the wheelset's distance (values, d/ds, d2/ds2 of
        y_t, z_t, phi_t, g; m, rad and their derivatives along s).
    V : float
        Speed, m/s (d/dt = V d/ds).
    r : ndarray (3,)
        The point from the rails' centre O = (0, y_t, z_t) at the top of rail, vehicle axes, m.
    out : ndarray (6,)
        Written: the velocity (m/s, out[0:3]) and the angular velocity (rad/s, out[3:6]) of the rail
        material the wheel's material velocity is measured against, vehicle axes.
    """
    for k in range(6):
        out[k] = 0.0
    if mode == MATERIAL:
        out[0] = -V
        return
    psi = pose[0, 1]
    c, s = math.cos(psi), math.sin(psi)
    wr = V * pose[2, 1]  # the roll rate, about the yawed track axis R_z(psi_t) e_x
    wx, wy = wr * c, wr * s
    # O' + omega_roll x r - V R e_x (omega_roll has no z component)
    out[0] = wy * r[2] - V * c
    out[1] = V * pose[0, 1] - wx * r[2] - V * s
    out[2] = V * pose[1, 1] + wx * r[1] - wy * r[0]
    out[3], out[4] = wx, wy


__all__ = ["CREEP_VELOCITIES", "MATERIAL", "RAIL_GEOMETRY", "creep_velocity_code", "rail_velocity"]
