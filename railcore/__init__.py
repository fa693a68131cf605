"""railcore: the formulation-neutral definition of a hunting problem, shared by every model.

Both :mod:`native_model` and :mod:`exudyn_models` import railcore; railcore imports
neither. SI units and thesis notation throughout (``docs/notation.md``).

What it holds, with the main entry points:

- case files: :func:`railcore.case_file.load_case` (a built-in name or a TOML path),
  :func:`railcore.case_file.with_parameters` (change parameters by their case-file
  path, re-validated), :data:`railcore.case_file.SCHEMA` (every key, unit and range);
- the problem data as frozen dataclasses: :mod:`railcore.parameters`
  (:class:`~railcore.parameters.SuspendedWheelsetCase`, ``Wheelset``, ``Creep``,
  ``PrimarySuspension``, ``SpeedRange``);
- wheel and rail profiles and the track layout: :mod:`railcore.profiles`; contact
  geometry: :mod:`railcore.geometry`; Hertz: :mod:`railcore.contact`; creep
  coefficients and laws: :mod:`railcore.creep`; saturation and flange:
  :mod:`railcore.contact_model`, :mod:`railcore.flange`; equivalent conicity:
  :mod:`railcore.conicity`;
- the analyses shared by the models: linear systems and speed families
  (:mod:`railcore.linear_system`), the linear critical-speed search
  (:func:`railcore.critical_speed.find_critical_speeds`), the nonlinear critical speed
  and bifurcation diagrams by simulation (:mod:`railcore.nonlinear_speed`);
- :class:`railcore.errors.CaseError` (bad input, naming the file and key) and
  :class:`railcore.errors.ModelError` (a valid case a model cannot analyse);
- ``__version__``, the railhunt version (:mod:`railcore.version`).

The one-call Python API over all packages is :mod:`railhunt` (``docs/python_api.md``).
"""

__all__ = ["__version__"]


def __getattr__(name: str):
    """``__version__`` from :mod:`railcore.version` on first use (importlib.metadata is slow to import)."""
    if name == "__version__":
        from railcore.version import __version__

        return __version__
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
