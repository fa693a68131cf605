"""validation: the ``railhunt`` command line, the cross-checks and the public Python API.

The only package that imports all the others (railcore, native_model, exudyn_models).

- :mod:`validation.api`: the one-call Python API (``load_case``, ``with_parameters``,
  ``critical_speed``, ``nonlinear_critical_speed``, ``validation_report``), re-exported by the
  top-level :mod:`railhunt` package (``docs/python_api.md``);
- :mod:`validation.cli` (``railhunt``), :mod:`validation.nonlinear_cli` (``nonlinear-speed``,
  ``bifurcation``), :mod:`validation.contact_cli` (``contact``);
- :mod:`validation.report`: ``railhunt validate``, REPORT.md and metrics.json
  (:func:`validation.report.validate`), with :mod:`validation.provenance` (version, commit, date,
  command line);
- references and comparisons: :mod:`validation.routh_hurwitz` (closed-form textbook critical
  speed), :mod:`validation.exudyn_comparison` and :mod:`validation.nonlinear_comparison` (native vs
  Exudyn, linear and nonlinear), :mod:`validation.kinematic_tree` (DeNOC vs Exudyn's
  ``ObjectKinematicTree``), :mod:`validation.formulation_comparison` (textbook vs exact
  kinematics), :mod:`validation.compare` (metrics), :mod:`validation.plots`.
"""
