"""railhunt: hunting-stability analysis of rail vehicles, the Python API.

This package holds no code of its own: it re-exports the facade :mod:`validation.api`,
so that a script needs one import whatever model it uses::

    import railhunt as rh

    case = rh.load_case("suspended_wheelset_textbook")          # built-in name or TOML path
    case = rh.with_parameters(case, {"wheelset.gamma": 0.1})    # by case-file path, validated
    rh.critical_speed(case).critical_speed.speed                # m/s, native DeNOC model
    rh.critical_speed("suspended_wheelset_exact", model="exudyn")
    rh.nonlinear_critical_speed("s1002_uic60_wheelset")         # bisection, as the CLI
    rh.validation_report(["suspended_wheelset_textbook"], "report/")

The implementation lives in the four packages: :mod:`railcore` (problem definition,
case files, critical-speed searches), :mod:`native_model` (DeNOC), :mod:`exudyn_models`
(Exudyn) and :mod:`validation` (CLI, reports, comparisons). ``docs/python_api.md``
documents the API with a worked example.
"""

from validation.api import *  # noqa: F401,F403 - the facade is this package's whole content
from validation.api import __all__, __version__  # noqa: F401
