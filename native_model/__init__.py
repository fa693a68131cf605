"""native_model: the DeNOC linkage-mechanism model of the suspended wheelset.

Independent of :mod:`exudyn_models`; built from a :class:`railcore.parameters.SuspendedWheelsetCase`.

- :mod:`native_model.denoc`: DeNOC (Decoupled Natural Orthogonal Complement) dynamics of serial
  chains, one algorithm per module (forward kinematics, N_l and N_d, generalized inertia, convective
  inertia, generalized forces, recursive inverse and forward dynamics);
- :mod:`native_model.wheelset`: the wheelset as a DeNOC linkage (textbook, exact-cone and
  instantaneous-linkage kinematics), its equations of motion, linearization and speed family
  (:func:`native_model.wheelset.linearization.speed_family`, the input of
  :func:`railcore.critical_speed.find_critical_speeds`), the centred run, and time simulation
  (reference path and compiled engine).

One-call use: :func:`railhunt.critical_speed` with ``model="native"`` (``docs/python_api.md``).
"""
