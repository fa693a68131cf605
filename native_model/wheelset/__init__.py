"""The suspended wheelset as a DeNOC linkage mechanism (``docs/linkage.md``).

Main entry points:

- :func:`native_model.wheelset.equations_of_motion.wheelset_model`: the model of a case (chain,
  contact kinematics ``"textbook"`` or ``"exact"``, contact forces); ``dynamics`` / ``accelerations``
  evaluate its equations of motion (E1);
- :func:`native_model.wheelset.linearization.linearize` (M, C(V), K(V) about the centred run, by
  complex step) and :func:`native_model.wheelset.linearization.speed_family` (the exact Laurent form
  in V, the input of :func:`railcore.critical_speed.find_critical_speeds`);
- :func:`native_model.wheelset.static.centred_run`: the equilibrium the linearization is taken about;
- :func:`native_model.wheelset.simulation.simulate`: time integration (reference DeNOC path or the
  compiled twin, :mod:`~native_model.wheelset.compiled_dynamics`, ``docs/compiled_dynamics.md``), and
  :func:`native_model.wheelset.nonlinear_simulator.native_simulator`, the
  :class:`railcore.nonlinear_speed.Simulator` of the nonlinear critical-speed searches.

Kinematics: :mod:`~native_model.wheelset.mechanism` (chain, textbook and exact cone),
:mod:`~native_model.wheelset.profile_kinematics` (the instantaneous linkage on contact tables,
``docs/instantaneous_linkage.md``), :mod:`~native_model.wheelset.roll_centre` (virtual links).
"""
