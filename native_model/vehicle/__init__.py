"""The native DeNOC model of bogies and cars: a forest of chains coupled by force elements
(``docs/vehicle_model.md``, "Native DeNOC model").

- :func:`~native_model.vehicle.model.vehicle_model`: the model of a bogie or car case, of a
  suspended-wheelset case (the one-wheelset vehicle) or of a :class:`railcore.vehicle.Vehicle`;
- :func:`~native_model.vehicle.equations_of_motion.residual` (eq. V2) and
  :func:`~native_model.vehicle.equations_of_motion.accelerations` (linear creep);
- :func:`~native_model.vehicle.steady_state.steady_state`: the steady run q_ss by Newton on the
  whole vehicle (the centred pose for a symmetric vehicle, off centre for an uneven one);
- :func:`~native_model.vehicle.linearization.linearize` (about that steady state, part by part) and
  :func:`~native_model.vehicle.linearization.speed_family`, the input of
  :func:`railcore.critical_speed.find_critical_speeds`.

Chains: :mod:`~native_model.vehicle.wheelset_linkage` (a wheelset: the suspended wheelset's
linkage as a sub-assembly), :mod:`~native_model.vehicle.floating_chain` (a frame or the carbody);
their couplings: :mod:`~native_model.vehicle.force_elements`.
"""
