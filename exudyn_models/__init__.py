"""Exudyn models of railhunt (independent of :mod:`native_model`).

The suspended wheelset as a genuine Exudyn rigid body (spinning axle, primary suspension as
Exudyn connectors, elastic wheel-rail contact in a user function), built from a
:class:`railcore.parameters.SuspendedWheelsetCase`:

- :func:`build_wheelset` (the model), :func:`steady_state`, :func:`linearize` and
  :class:`ExudynSpeedFamily` (a :class:`railcore.linear_system.SpeedFamily` for
  :func:`railcore.critical_speed.find_critical_speeds`), :func:`simulate` (time responses);
  :class:`ContactSettings` sets the elastic contact (k_n, N/m; d_n, N s/m; linear or Hertz law);
  :func:`check_case` says whether a case can be represented (I_x_w = I_z_w, I_y_w > 0);
- contact laws: cones on knife edges (:mod:`exudyn_models.wheelset`, also as a symbolic user
  function, :mod:`exudyn_models.symbolic_contact`), railcore contact tables
  (:mod:`exudyn_models.profile_contact`) and the contact from the full 3-D pose
  (:mod:`exudyn_models.pose_contact`);
- :func:`exudyn_models.nonlinear_simulator.exudyn_simulator`: the constant-speed
  :class:`railcore.nonlinear_speed.Simulator` of the nonlinear critical-speed searches.

One-call use: :func:`railhunt.critical_speed` with ``model="exudyn"`` (``docs/python_api.md``).
"""

from exudyn_models.wheelset import (
    COORDINATES,
    USER_FUNCTIONS,
    ContactSettings,
    ExudynResponse,
    ExudynSpeedFamily,
    SimulationError,
    SteadyState,
    WheelsetModel,
    build_wheelset,
    check_case,
    linearize,
    simulate,
    steady_state,
)

__all__ = [
    "COORDINATES",
    "USER_FUNCTIONS",
    "ContactSettings",
    "ExudynResponse",
    "ExudynSpeedFamily",
    "SimulationError",
    "SteadyState",
    "WheelsetModel",
    "build_wheelset",
    "check_case",
    "linearize",
    "simulate",
    "steady_state",
]
