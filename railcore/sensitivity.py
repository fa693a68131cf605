r"""Sensitivities of a linear critical speed to named parameters, from eigenvalue derivatives.

At a critical speed ``V_cr`` one eigenvalue ``lambda`` of the state matrix ``A(V, p)`` sits on the
stability boundary

    g(V, p) = Re lambda(V, p) + zeta_min |lambda(V, p)| = 0

(``zeta_min = 0``: ``Re lambda = 0``, the hunting bifurcation). Along the boundary
``dg = g_V dV + g_p dp = 0``, so by the implicit function theorem

    dV_cr/dp = - g_p / g_V,        g_x = Re(lambda_x) + zeta_min Re(conj(lambda) lambda_x) / |lambda|

(for ``zeta_min = 0`` simply ``-Re(lambda_p) / Re(lambda_V)``). The eigenvalue derivatives are
first-order perturbation theory of a simple eigenvalue,

    lambda_x = w^H (dA/dx) v / (w^H v),

with the right eigenvector ``A v = lambda v`` and the left one ``w^H A = lambda w^H``; it needs no
eigenvalue solve at perturbed parameters, only the perturbed state matrices:

* ``dA/dV`` exactly for a :class:`~railcore.linear_system.LaurentSpeedFamily`
  (``dC/dV = -C_inv/V^2 + C_lin``, ``dK/dV = -K_inv/V^2 + K_lin``, ``dA/dV = [[0, 0], -M^-1 [dK/dV,
  dC/dV]]``), else by a central difference of ``family.state_matrix`` with the step
  ``V eps^(1/3)``;
* ``dA/dp`` by a central difference of the STATE MATRIX at ``V_cr`` (not of the eigenvalue and
  not of ``V_cr``): ``(A(V_cr, p + h) - A(V_cr, p - h)) / (2 h)`` from the families
  ``family_of(params)`` with one parameter moved, ``h = rel_step |p|``.

Why ``rel_step = 1e-5``: the error of the central difference is the truncation ``(h/p)^2`` (relative,
for a smooth dependence on the scale ``p``) plus the rounding of the state matrix divided by
``h/p``. The native model's families are exact to rounding, amplified by the three-speed fit of
:meth:`~railcore.linear_system.LaurentSpeedFamily.from_samples` (condition number about 10): noise
``delta ~ 10 eps ~ 2e-15`` relative. The sum is smallest at ``h/p = delta^(1/3) ~ 1.3e-5``, where
both terms are ``~ 2e-10``; 1e-5 is that optimum rounded. A model whose matrices carry more noise
(a finite-difference Jacobian, ``delta ~ 1e-8``) wants ``rel_step ~ delta^(1/3) ~ 2e-3``. A
parameter with a kink (a table interpolated linearly, as Kalker's coefficients are in the contact
ellipse ratio) has no derivative at the kink; the central difference then gives the mean of the
one-sided slopes.

The sensitivity to a path holds every other parameter as given in ``params`` (for a case file:
as written in the file) and lets every derived value follow (for a case: creep coefficients from
[material], ``W = m_w g`` when W is not written).

Units: speeds in m/s, ``dV_cr/dp`` in m/s per unit of ``p`` (the case file's SI unit), the
elasticity ``(p / V_cr) dV_cr/dp`` dimensionless (per cent of ``V_cr`` per per cent of ``p``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from railcore.linear_system import LaurentSpeedFamily, SpeedFamily

__all__ = [
    "DEFAULT_REL_STEP",
    "ParameterSensitivity",
    "SensitivityTable",
    "crossing_eigenpair",
    "eigenvalue_derivative",
    "state_matrix_speed_derivative",
    "critical_speed_sensitivities",
    "case_family_of",
    "case_parameters",
    "case_sensitivities",
]

#: Relative step of the central difference of the state matrix in a parameter (module notes).
DEFAULT_REL_STEP = 1e-5
# A matched eigenvalue must satisfy |g| <= this times |lambda| at V_cr: a speed refined to 1e-6
# m/s gives |g| ~ 1e-8 |lambda| for the wheelsets here; 1e-3 still accepts a V_cr rounded to
# three decimals and rejects a speed that is not a crossing at all (|g| ~ |Re lambda| ~ 0.1 |lambda|).
_CROSSING_RTOL = 1e-3
# w^H v / (|w| |v|) is the reciprocal of the eigenvalue's condition number; below 1e-8 the
# eigenvalue is (nearly) defective and first-order perturbation theory does not hold.
_MIN_COSINE = 1e-8


@dataclass(frozen=True)
class ParameterSensitivity:
    """One row of a :class:`SensitivityTable`.

    Attributes
    ----------
    path : str
        Parameter name, e.g. ``"wheelset.gamma"``.
    value : float
        Its base value (its unit).
    step : float
        Central-difference step ``h`` used for ``dA/dp`` (its unit).
    dlambda_dp : complex
        Derivative of the crossing eigenvalue (1/s per unit).
    dV_dp : float
        ``dV_cr/dp`` (m/s per unit).
    elasticity : float
        ``(value / V_cr) dV_cr/dp`` (-).
    """

    path: str
    value: float
    step: float
    dlambda_dp: complex
    dV_dp: float
    elasticity: float

    def to_dict(self) -> dict[str, Any]:
        return {"path": self.path, "value": self.value, "step": self.step,
                "dlambda_dp": [self.dlambda_dp.real, self.dlambda_dp.imag],
                "dV_dp": self.dV_dp, "elasticity": self.elasticity}


@dataclass(frozen=True)
class SensitivityTable:
    """Sensitivities of one critical speed, rows sorted by ``|elasticity|`` (largest first).

    Attributes
    ----------
    speed : float
        ``V_cr`` (m/s).
    eigenvalue : complex
        The crossing eigenvalue at ``V_cr`` (1/s, ``Im >= 0``).
    frequency_hz : float
        ``Im lambda / (2 pi)`` (Hz).
    zeta_min : float
        Damping-ratio limit of the boundary (-).
    dlambda_dV : complex
        ``d lambda / dV`` at ``V_cr`` (1/s per m/s).
    dg_dV : float
        ``g_V`` (1/s per m/s); positive for a destabilising crossing.
    rows : tuple of ParameterSensitivity
    """

    speed: float
    eigenvalue: complex
    frequency_hz: float
    zeta_min: float
    dlambda_dV: complex
    dg_dV: float
    rows: tuple[ParameterSensitivity, ...]

    def row(self, path: str) -> ParameterSensitivity:
        """The row of ``path``."""
        for r in self.rows:
            if r.path == path:
                return r
        raise KeyError(f"no row {path!r}; the rows are {[r.path for r in self.rows]}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready plain types (complex as ``[re, im]``)."""
        return {"speed": self.speed, "eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
                "frequency_hz": self.frequency_hz, "zeta_min": self.zeta_min,
                "dlambda_dV": [self.dlambda_dV.real, self.dlambda_dV.imag], "dg_dV": self.dg_dV,
                "rows": [r.to_dict() for r in self.rows]}

    def format(self) -> str:
        """A plain-text table: path, value, dV_cr/dp, elasticity."""
        lines = [f"V_cr = {self.speed:.6g} m/s, f = {self.frequency_hz:.6g} Hz, zeta_min = {self.zeta_min:g}",
                 f"{'parameter':<28} {'value':>13} {'dV_cr/dp (m/s per unit)':>24} {'elasticity':>11}"]
        for r in self.rows:
            lines.append(f"{r.path:<28} {r.value:>13.6g} {r.dV_dp:>24.6e} {r.elasticity:>11.5f}")
        return "\n".join(lines)


def _g_derivative(lam: complex, dlam: complex, zeta_min: float) -> float:
    """Derivative of ``g = Re lambda + zeta_min |lambda|`` given ``d lambda``."""
    return dlam.real + zeta_min * (lam.conjugate() * dlam).real / abs(lam)


def crossing_eigenpair(family: SpeedFamily, V_cr: float, frequency_hz: float | None = None, *,
                       zeta_min: float = 0.0) -> tuple[complex, np.ndarray, np.ndarray]:
    """The eigenvalue that crosses at ``V_cr``, with its right and left eigenvectors.

    Parameters
    ----------
    family : SpeedFamily
        Gives ``state_matrix(V)``.
    V_cr : float
        Critical speed (m/s).
    frequency_hz : float, optional
        The reported crossing frequency (Hz, ``CriticalSpeed.frequency_hz``). Given: among the
        eigenvalues with ``Im > 0`` the one with ``Im lambda`` nearest ``2 pi frequency_hz`` (0:
        among the real eigenvalues, a divergence crossing). Not given: the one with ``Im > 0`` and
        the smallest ``|g|``.
    zeta_min : float
        Damping-ratio limit of the boundary ``g = Re lambda + zeta_min |lambda| = 0``.

    Returns
    -------
    lam : complex
        The eigenvalue (1/s).
    v, w : (2n,) complex ndarray
        Right and left eigenvectors, ``A v = lam v``, ``w^H A = lam w^H``.

    Raises
    ------
    ValueError
        If the matched eigenvalue is not on the boundary (``|g| > 1e-3 |lambda|``: ``V_cr`` is
        not a crossing of it) or is (nearly) defective.
    """
    import scipy.linalg

    A = family.state_matrix(float(V_cr))
    lam, w_all, v_all = scipy.linalg.eig(A, left=True, right=True)
    g = lam.real + zeta_min * np.abs(lam)
    scale = float(np.max(np.abs(lam)))
    if frequency_hz is not None and float(frequency_hz) == 0.0:
        candidates = np.flatnonzero(np.abs(lam.imag) <= 1e-12 * scale)
        cost = np.abs(g[candidates])
    else:
        candidates = np.flatnonzero(lam.imag > 1e-12 * scale)
        if frequency_hz is None:
            cost = np.abs(g[candidates])
        else:
            cost = np.abs(lam.imag[candidates] - 2.0 * math.pi * float(frequency_hz))
    if candidates.size == 0:
        raise ValueError(f"no eigenvalue of the requested kind at V = {V_cr!r} m/s")
    k = int(candidates[np.argmin(cost)])
    if abs(g[k]) > _CROSSING_RTOL * abs(lam[k]):
        raise ValueError(
            f"V = {V_cr!r} m/s is not a crossing of the matched eigenvalue {lam[k]!r}: "
            f"Re lambda + zeta_min |lambda| = {g[k]:.3e} 1/s (more than {_CROSSING_RTOL:g} |lambda|)")
    v, w = v_all[:, k], w_all[:, k]
    cosine = abs(np.vdot(w, v)) / (np.linalg.norm(w) * np.linalg.norm(v))
    if cosine < _MIN_COSINE:
        raise ValueError(f"the eigenvalue {lam[k]!r} is (nearly) defective (|w^H v| = {cosine:.1e}): "
                         "its derivative is not defined")
    return complex(lam[k]), v, w


def eigenvalue_derivative(dA: np.ndarray, v: np.ndarray, w: np.ndarray) -> complex:
    """``w^H dA v / (w^H v)``: the derivative of a simple eigenvalue along ``dA``.

    Parameters
    ----------
    dA : (2n, 2n) array_like
        Derivative of the state matrix (1/s per unit of the variable).
    v, w : (2n,) complex array_like
        Right and left eigenvectors of the eigenvalue (any scaling).

    Returns
    -------
    complex
        ``d lambda`` (1/s per unit).
    """
    v, w = np.asarray(v, complex), np.asarray(w, complex)
    return complex(np.vdot(w, np.asarray(dA) @ v) / np.vdot(w, v))


def state_matrix_speed_derivative(family: SpeedFamily, V: float) -> np.ndarray:
    """``dA/dV`` at ``V`` (1/s per m/s): exact for a LaurentSpeedFamily, else a central difference.

    The central difference uses the step ``h = V eps^(1/3)`` (about ``6e-6 V``), the optimum for
    a state matrix exact to rounding (truncation ``(h/V)^2`` and rounding ``eps V/h`` balance).
    """
    V = float(V)
    if isinstance(family, LaurentSpeedFamily):
        n = family.n_dof
        dK = -family.K_inv / V**2 + family.K_lin
        dC = -family.C_inv / V**2 + family.C_lin
        dA = np.zeros((2 * n, 2 * n))
        dA[n:] = -np.linalg.solve(family.M, np.hstack((dK, dC)))
        return dA
    h = V * np.finfo(float).eps ** (1.0 / 3.0)
    return (family.state_matrix(V + h) - family.state_matrix(V - h)) / (2.0 * h)


def _real(path: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{path}: a sensitivity needs a real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{path}: the value must be finite, got {value!r}")
    return value


def critical_speed_sensitivities(
    family_of: Callable[[dict[str, float]], SpeedFamily],
    parameters: Mapping[str, float],
    V_cr: float,
    *,
    frequency_hz: float | None = None,
    paths: Sequence[str] | None = None,
    zeta_min: float = 0.0,
    rel_step: float = DEFAULT_REL_STEP,
    steps: Mapping[str, float] | None = None,
) -> SensitivityTable:
    """``dV_cr/dp`` and elasticities of a critical speed for each named parameter.

    Parameters
    ----------
    family_of : callable
        ``family_of(params) -> SpeedFamily`` for a full parameter dict (path -> value).
    parameters : mapping of str to float
        The base parameters (path -> value, their units), e.g. ``{"wheelset.gamma": 0.05}``.
    V_cr : float
        The critical speed of ``family_of(parameters)`` (m/s), e.g. from
        :func:`railcore.critical_speed.find_critical_speeds`.
    frequency_hz : float, optional
        The crossing's frequency (Hz), to pick the crossing eigenvalue (:func:`crossing_eigenpair`).
    paths : sequence of str, optional
        The parameters to differentiate (default: every key of ``parameters``).
    zeta_min : float
        Damping-ratio limit the critical speed was found for (default 0).
    rel_step : float
        Relative central-difference step of ``dA/dp`` (default 1e-5; see the module notes).
    steps : mapping of str to float, optional
        Absolute steps (parameter units) for some paths, overriding ``rel_step`` (needed for a
        parameter whose value is 0).

    Returns
    -------
    SensitivityTable
        Rows sorted by ``|elasticity|``, largest first (ties keep the order of ``paths``).

    Raises
    ------
    ValueError
        For a path not in ``parameters``, a non-real or zero value without a step in ``steps``, a
        ``V_cr`` that is not a crossing, a family that does not change the state-matrix size, or
        a crossing that does not move with speed (``g_V = 0``).
    """
    base = {p: _real(p, v) for p, v in dict(parameters).items()}
    paths = list(base) if paths is None else list(paths)
    steps = dict(steps or {})
    if not (rel_step > 0.0 and math.isfinite(rel_step)):
        raise ValueError(f"rel_step must be positive, got {rel_step!r}")
    V_cr = float(V_cr)
    family = family_of(dict(base))
    lam, v, w = crossing_eigenpair(family, V_cr, frequency_hz, zeta_min=zeta_min)
    dlam_dV = eigenvalue_derivative(state_matrix_speed_derivative(family, V_cr), v, w)
    dg_dV = _g_derivative(lam, dlam_dV, zeta_min)
    if dg_dV == 0.0:
        raise ValueError(f"the crossing at {V_cr} m/s does not move with speed (d g/dV = 0)")
    size = family.state_matrix(V_cr).shape

    rows = []
    for path in paths:
        if path not in base:
            raise ValueError(f"{path!r} is not among the parameters {sorted(base)}")
        value = base[path]
        h = _real(path, steps[path]) if path in steps else rel_step * abs(value)
        if h <= 0.0:
            raise ValueError(f"{path}: the value is 0, give an absolute step in steps={{{path!r}: ...}}")
        A_plus = family_of({**base, path: value + h}).state_matrix(V_cr)
        A_minus = family_of({**base, path: value - h}).state_matrix(V_cr)
        if A_plus.shape != size or A_minus.shape != size:
            raise ValueError(f"{path}: the perturbed family has another state-matrix size")
        dlam = eigenvalue_derivative((A_plus - A_minus) / (2.0 * h), v, w)
        dV = -_g_derivative(lam, dlam, zeta_min) / dg_dV
        rows.append(ParameterSensitivity(path=path, value=value, step=h, dlambda_dp=dlam, dV_dp=dV,
                                         elasticity=value / V_cr * dV))
    rows.sort(key=lambda r: -abs(r.elasticity))  # stable: ties keep the order of paths
    return SensitivityTable(speed=V_cr, eigenvalue=lam, frequency_hz=lam.imag / (2.0 * math.pi),
                            zeta_min=float(zeta_min), dlambda_dV=dlam_dV, dg_dV=dg_dV, rows=tuple(rows))


# ------------------------------------------------------------------------------------ case files
def case_parameters(case, paths: Iterable[str]) -> dict[str, float]:
    """The values of case-file parameters (:func:`railcore.case_file.get_parameter`).

    Raises
    ------
    ValueError
        For a path whose value is derived and not written in the case (``get_parameter`` gives
        None, e.g. ``wheelset.W`` of a case without W): write it in the case (with
        :func:`~railcore.case_file.with_parameters`) to differentiate with respect to it, which
        also fixes it when the others change.
    """
    from railcore.case_file import get_parameter

    out = {}
    for path in paths:
        value = get_parameter(case, path)
        if value is None:
            raise ValueError(f"{path}: not written in the case and derived from other values; "
                             "set it with with_parameters first to differentiate with respect to it")
        out[path] = _real(path, value)
    return out


def case_family_of(case, model_family: Callable[[Any], SpeedFamily]) -> Callable[[dict[str, float]], SpeedFamily]:
    """``family_of(params)`` for a case: ``model_family(with_parameters(case, params))``.

    Parameters
    ----------
    case : case read by :mod:`railcore.case_file`
    model_family : callable
        ``case -> SpeedFamily``, e.g. ``native_model.wheelset.linearization.speed_family``.

    Returns
    -------
    callable
        ``params (path -> value) -> SpeedFamily``; every change is validated as a case file
        (:func:`~railcore.case_file.with_parameters` raises CaseError for a value out of range).
    """
    from railcore.case_file import with_parameters

    def family_of(params: dict[str, float]) -> SpeedFamily:
        return model_family(with_parameters(case, params))

    return family_of


def case_sensitivities(case, paths: Sequence[str], model_family: Callable[[Any], SpeedFamily], *,
                       V_cr: float | None = None, frequency_hz: float | None = None,
                       zeta_min: float = 0.0, rel_step: float = DEFAULT_REL_STEP,
                       steps: Mapping[str, float] | None = None) -> SensitivityTable:
    """Sensitivities of a case's critical speed to case-file parameters.

    Parameters
    ----------
    case : case read by :mod:`railcore.case_file`
    paths : sequence of str
        Case-file paths, e.g. ``["wheelset.gamma", "primary.k_x_p"]`` (vehicles:
        ``"wheelset.w3.gamma"``, ``"primary.w2.left.k_x_p"``).
    model_family : callable
        ``case -> SpeedFamily``.
    V_cr, frequency_hz : float, optional
        The critical speed (m/s) and its frequency (Hz). Default: the first destabilising crossing
        of :func:`~railcore.critical_speed.find_critical_speeds` over the case's speed range
        (``case.speed``) at ``zeta_min``.
    zeta_min, rel_step, steps
        As in :func:`critical_speed_sensitivities`.

    Returns
    -------
    SensitivityTable

    Raises
    ------
    ValueError
        If ``V_cr`` is not given and the case has no critical speed in its range.
    """
    family_of = case_family_of(case, model_family)
    if V_cr is None:
        from railcore.critical_speed import find_critical_speeds

        s = case.speed
        crit = find_critical_speeds(model_family(case), s.V_min, s.V_max, n_scan=s.n_scan,
                                    zeta_min=zeta_min).critical_speed
        if crit is None:
            raise ValueError(f"{case.origin}: no critical speed in [{s.V_min}, {s.V_max}] m/s")
        V_cr, frequency_hz = crit.speed, crit.frequency_hz
    return critical_speed_sensitivities(family_of, case_parameters(case, paths), V_cr,
                                        frequency_hz=frequency_hz, zeta_min=zeta_min,
                                        rel_step=rel_step, steps=steps)
