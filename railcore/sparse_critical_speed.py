"""Linear critical speeds of large systems from their least-damped eigenvalues only
(``docs/trainsets.md``, "Large N", eqs. T6-T10).

A trainset of N cars has a state matrix of size ~58 N (N = 100: 5800 states). Its dense
eigenproblem costs O(N^3) per speed (and O(N^2) memory per Laurent term), but the matrix is
block-banded (each car couples to its neighbours only through the couplers) and the critical speed
depends only on the eigenvalues nearest the imaginary axis. This module is formulation-neutral:

* :class:`SparseLaurentFamily` holds the three sparse Laurent parts of the state matrix,

      A(V) = A_0 + A_inv / V + A_lin V                                                   (T6)

  on one common sparsity pattern (so that A(V) is one vector operation on the CSR data), the
  form :class:`railcore.linear_system.LaurentSpeedFamily` has densely.
* :func:`least_damped` finds the eigenvalues of a sparse A nearest the imaginary axis in a band
  0 <= Im(lambda) <= Omega by shift-invert Arnoldi (ARPACK through :func:`scipy.sparse.linalg.eigs`)
  at several shifts sigma_j = i omega_j on the axis (eq. T7). Each shift returns the k eigenvalues
  nearest sigma_j, so every eigenvalue inside the disc |lambda - sigma_j| < r_j (r_j: the distance
  of the k-th) is found; the discs' union covers, at each frequency omega of the band, the real
  parts |Re lambda| < d(omega) = max_j sqrt(r_j^2 - (omega - omega_j)^2) (T8). Shifts are added
  (a gap bisected, k doubled where a disc is small) until d(omega) >= depth over the whole band:
  the strategy for not missing a mode. What it does not see, and says: an eigenvalue with
  Im > Omega (the band comes from the cars' own spectra, see :func:`band_of`), or one with
  |Re| > d in the covered band, i.e. strongly damped (irrelevant) or strongly unstable.
* :func:`find_critical_speeds_sparse` scans g(V) = max Re lambda over the found eigenvalues (T9),
  brackets each sign change and refines it by Brent's method on g with one shift at the crossing
  eigenvalue (T10), and returns a :class:`railcore.critical_speed.CriticalSpeedResult` like the
  dense search.

The dense search :func:`railcore.critical_speed.find_critical_speeds` on the same matrices is the
check (``tests/test_trainset_sparse.py``: the same crossings to 1e-6 relative for N = 2 .. 5).
Speeds in m/s, eigenvalues in 1/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from railcore.critical_speed import CriticalSpeed, CriticalSpeedResult, crossing_description

__all__ = ["DEFAULT_K", "DEFAULT_MERGE", "DEFAULT_SEED_DEPTH", "DEFAULT_SEED_ZETA", "LeastDamped", "SparseLaurentFamily",
           "find_critical_speeds_sparse", "least_damped", "merged_frequencies"]

#: eigenvalues asked per shift (ARPACK's k)
DEFAULT_K = 24
#: seeds: the eigenvalues of the small dense systems within DEFAULT_SEED_DEPTH (1/s) of their largest
#: real part (a trainset's modes near the axis are its sub-trains' moved by less: docs/trainsets.md)
DEFAULT_SEED_DEPTH = 0.25
#: seeds: also every eigenvalue of the small systems with a damping ratio below this (a lightly
#: damped mode whose train version the couplers may move further: stiff yaw couplers make the
#: carbodies' hunting a collective mode that depends on N, docs/trainsets.md)
DEFAULT_SEED_ZETA = 0.05
#: seeds closer than this (rad/s) share one shift
DEFAULT_MERGE = 0.5
#: ARPACK's tolerance of the runs that only locate a cluster's rightmost member (T7)
LOCATE_TOL = 1e-6
#: the refinement follows the rightmost eigenvalue within this fraction of the crossing mode's
#: frequency (its cluster; the frequency moves ~1 rad/s over a 20 m/s bracket)
WINDOW = 0.1


@dataclass(frozen=True, eq=False)
class SparseLaurentFamily:
    """A(V) = A_0 + A_inv / V + A_lin V (T6) with sparse parts on one pattern.

    Parameters
    ----------
    A0, A_inv, A_lin : scipy.sparse matrix (N, N)
        The state matrix's parts (1/s, m/s^2, 1/m); any sparse format, stored as CSR on their
        union pattern.
    coordinates : tuple of str
        The n generalized coordinates; the state is [q; q'; s] (n + n + m = N).
    mass_blocks : tuple of (slice, ndarray)
        The mass matrix's diagonal blocks (where in q, kg or kg m^2), for kinetic energies.
    """

    A0: sp.csr_matrix
    A_inv: sp.csr_matrix
    A_lin: sp.csr_matrix
    coordinates: tuple[str, ...]
    mass_blocks: tuple = ()
    _pattern: sp.csr_matrix = field(init=False, repr=False)
    _data: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        parts = [sp.csr_matrix(a, dtype=float) for a in (self.A0, self.A_inv, self.A_lin)]
        shape = parts[0].shape
        if shape[0] != shape[1] or any(p.shape != shape for p in parts):
            raise ValueError(f"the three parts must be equal square matrices, got {[p.shape for p in parts]}")
        if shape[0] < 2 * len(self.coordinates):
            raise ValueError(f"{shape[0]} states for {len(self.coordinates)} coordinates: need at least 2n")
        # the union pattern of the three, as sorted linear indices row * N + col; each part's values
        # scattered onto it (zeros where a part has no entry)
        N = shape[0]
        coo = [p.tocoo() for p in parts]
        keys = [c.row.astype(np.int64) * N + c.col for c in coo]
        union = np.unique(np.concatenate(keys))
        data = []
        for c, key in zip(coo, keys):
            d = np.zeros(union.size)
            np.add.at(d, np.searchsorted(union, key), c.data)
            data.append(d)
        rows, cols = union // N, union % N
        indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=N))])
        pattern = sp.csr_matrix((np.ones(union.size), cols.astype(np.int32), indptr), shape=shape)
        object.__setattr__(self, "_pattern", pattern)
        object.__setattr__(self, "_data", tuple(data))
        object.__setattr__(self, "A0", parts[0])
        object.__setattr__(self, "A_inv", parts[1])
        object.__setattr__(self, "A_lin", parts[2])
        object.__setattr__(self, "coordinates", tuple(self.coordinates))

    @property
    def n_states(self) -> int:
        return self._pattern.shape[0]

    @property
    def n_dof(self) -> int:
        return len(self.coordinates)

    def state_matrix(self, V: float) -> sp.csr_matrix:
        """Sparse A(V) (CSR) at the speed V (m/s, non-zero; not validated: the inner loop)."""
        d0, di, dl = self._data
        return sp.csr_matrix((d0 + di * (1.0 / V) + dl * V, self._pattern.indices, self._pattern.indptr),
                             shape=self._pattern.shape)

    def dense_state_matrix(self, V: float) -> np.ndarray:
        """A(V) as a dense array (the dense path's input, for checks at small N)."""
        return self.state_matrix(V).toarray()


# --------------------------------------------------------------------------------------------------
# The least-damped eigenvalues (T7, T8)
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class LeastDamped:
    """The eigenvalues near the imaginary axis found by :func:`least_damped`.

    Attributes
    ----------
    eigenvalues : ndarray of complex
        Every eigenvalue found with Im >= 0 (1/s), distinct, by decreasing real part.
    vectors : ndarray (N, len(eigenvalues)) or None
        Their right eigenvectors (with ``vectors=True``).
    shifts : ndarray of complex
        The final shift sigma_j of each seed group (1/s).
    radii : ndarray
        r_j: every eigenvalue with |lambda - sigma_j| < r_j is among ``eigenvalues`` (1/s, T8).
    solves : int
        Shift-invert Arnoldi runs (each one sparse LU).
    """

    eigenvalues: np.ndarray
    vectors: np.ndarray | None
    shifts: np.ndarray
    radii: np.ndarray
    solves: int

    @property
    def growth(self) -> float:
        """g = max Re lambda over the found eigenvalues (1/s); -inf if none (T9)."""
        return float(self.eigenvalues[0].real) if self.eigenvalues.size else -math.inf


def _shift_invert(A, sigma: complex, k: int, vectors: bool, tol: float = 1e-12, v0=None):
    """The k eigenvalues of A nearest sigma (and vectors, else None), by ARPACK in shift-invert mode
    on one sparse LU of A - sigma I (``v0``: a start vector, e.g. the mode followed); what did not
    converge is left out."""
    from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigs, splu

    N = A.shape[0]
    k = min(k, N - 2)
    lu = splu((A - sigma * sp.eye(N, format="csc")).tocsc())
    op = LinearOperator((N, N), matvec=lu.solve, dtype=complex)
    try:
        out = eigs(op, k=k, which="LM", tol=tol, return_eigenvectors=vectors, ncv=min(N - 1, max(2 * k + 1, 20)),
                   maxiter=50 * N, v0=v0)
    except ArpackNoConvergence as exc:
        out = (exc.eigenvalues, exc.eigenvectors) if vectors else exc.eigenvalues
    theta, vec = out if vectors else (out, None)
    return sigma + 1.0 / np.asarray(theta), vec


def merged_frequencies(eigenvalues, *, depth: float = DEFAULT_SEED_DEPTH, zeta: float = DEFAULT_SEED_ZETA,
                       merge: float = DEFAULT_MERGE):
    """The seed frequencies (rad/s, >= 0) of the eigenvalues within ``depth`` (1/s) of the largest
    real part or with a damping ratio -Re/|lambda| below ``zeta``, those closer than ``merge``
    rad/s in one (their mean): one shift per group (T7)."""
    lam = np.asarray(eigenvalues)
    if lam.size == 0:
        return []
    light = -lam.real < zeta * np.abs(lam)
    w = np.sort(np.abs(lam[(lam.real > np.max(lam.real) - depth) | light].imag))
    groups: list[list[float]] = []
    for x in w:
        if groups and x - groups[-1][-1] <= merge:
            groups[-1].append(float(x))
        else:
            groups.append([float(x)])
    return [float(np.mean(g)) for g in groups]


def _climb(A, omega: float, k: int, *, window: float = math.inf, vectors: bool = False, v0=None, steps: int = 5):
    """Shift-invert runs that climb to the rightmost eigenvalue near the frequency ``omega`` (T7):
    the first at sigma = i omega (loose, to locate), then each at sigma = lambda_r + r / 2 (the
    rightmost eigenvalue found within ``window`` of omega in frequency, pushed right by half the
    last disc's radius r), until lambda_r stops moving (1e-9 of |lambda_r|). The last disc
    |lambda - sigma| < r then holds lambda_r and nothing to its right (T8).

    Returns
    -------
    (eigenvalues, vectors or None, index of lambda_r, sigma, r, runs)
    """
    s = complex(1e-7, float(omega))  # a hair off the axis: an eigenvalue at the shift would be singular
    prev = None
    runs = 0
    for it in range(steps + 1):
        final = it == steps
        lam, vec = _shift_invert(A, s, k, vectors, tol=LOCATE_TOL if it == 0 else 1e-12, v0=v0)
        runs += 1
        near = np.flatnonzero(np.abs(np.abs(lam.imag) - abs(omega)) <= window)
        if near.size == 0:
            return lam, vec, None, s, 0.0, runs
        j = int(near[np.argmax(lam[near].real)])
        r = float(np.max(np.abs(lam - s)))
        top = complex(lam[j].real, abs(lam[j].imag))
        if final or (it > 0 and prev is not None and abs(top - prev) <= 1e-9 * max(1.0, abs(top))):
            return lam, vec, j, s, r, runs
        prev = top
        s = complex(top.real + 0.5 * r, top.imag)
    return lam, vec, j, s, r, runs


def least_damped(A, seeds, *, k: int = DEFAULT_K, vectors: bool = False) -> LeastDamped:
    """The rightmost eigenvalues of the sparse real ``A`` near each seed frequency (T7, T8).

    At each seed omega_s, shift-invert Arnoldi climbs from sigma = i omega_s to the rightmost
    eigenvalue near it (:func:`_climb`): each run returns the k eigenvalues nearest its shift, and
    the next shift is the rightmost of them pushed right by half the disc's radius. A cluster of
    nearly equal eigenvalues (N equal cars weakly coupled hunt in N nearly equal modes) is thus
    searched from its rightmost member, also when that member is unstable and others are nearer
    the axis.

    Parameters
    ----------
    A : scipy.sparse matrix (N, N)
        Real state matrix, 1/s.
    seeds : sequence of float
        Frequencies (rad/s) where least-damped eigenvalues are expected (:func:`merged_frequencies`).
    k : int
        Eigenvalues per shift.
    vectors : bool
        Also return the right eigenvectors.

    Returns
    -------
    LeastDamped
    """
    A = sp.csr_matrix(A)
    found_l, found_v, sig, rad = [], [], [], []
    solves = 0
    for w in seeds:
        lam, vec, j, s, r, runs = _climb(A, float(w), k, vectors=vectors)
        solves += runs
        if lam.size == 0:
            continue
        sig.append(s)
        rad.append(r * (1.0 - 1e-9))
        found_l.append(lam)
        if vectors:
            found_v.append(vec)
    lam = np.concatenate(found_l) if found_l else np.zeros(0, complex)
    vec = np.concatenate(found_v, axis=1) if vectors and found_v else None
    keep = lam.imag >= -1e-9 * np.maximum(1.0, np.abs(lam))  # the upper half (A is real)
    lam, vec = lam[keep], (vec[:, keep] if vec is not None else None)
    order = np.argsort(-lam.real, kind="stable")
    lam, vec = lam[order], (vec[:, order] if vec is not None else None)
    unique: list[int] = []  # overlapping discs find some eigenvalues twice
    for i, z in enumerate(lam):
        if not any(abs(z - lam[j]) <= 1e-9 * max(1.0, abs(z)) for j in unique):
            unique.append(i)
    lam, vec = lam[unique], (vec[:, unique] if vec is not None else None)
    return LeastDamped(lam, vec, np.array(sig), np.array(rad), solves)


# --------------------------------------------------------------------------------------------------
# The search (T9, T10)
# --------------------------------------------------------------------------------------------------

def find_critical_speeds_sparse(family: SparseLaurentFamily, V_min: float, V_max: float, *, seeds,
                                n_scan: int = 8, k: int = DEFAULT_K, tol: float = 1e-6,
                                coordinate_pair: tuple[str, str] = ("y", "psi"), progress=None) -> CriticalSpeedResult:
    """Every sign change of g(V) = max Re lambda over the least-damped eigenvalues (T9) in
    [V_min, V_max], refined to ``tol`` (m/s) on the crossing eigenvalue alone (T10).

    Parameters
    ----------
    family : SparseLaurentFamily
    V_min, V_max : float
        Speed range, m/s.
    seeds : callable
        ``seeds(V)`` -> the seed frequencies (rad/s) at the speed V (m/s), e.g.
        :func:`merged_frequencies` of the eigenvalues of small dense systems (a trainset's cars and
        short sub-trains: :func:`native_model.vehicle.trainset_linearization.trainset_seeds`).
    n_scan : int
        Even scan speeds (the dense grid search's ``np.linspace(V_min, V_max, n_scan)``: with the
        same n_scan both bracket the same sign changes).
    k : int
        Eigenvalues per shift.
    tol : float
        Brent's absolute tolerance on a crossing, m/s.
    coordinate_pair : (str, str)
        The mode ratio's pair, as the dense search.
    progress : callable(str), optional
        Told each scan speed as it finishes.

    Returns
    -------
    CriticalSpeedResult
        As :func:`railcore.critical_speed.find_critical_speeds` (``scan_eigenvalues``: the found
        eigenvalues of each scan speed, padded with NaN; ``excluded_modes`` empty: a trainset has
        no rigid-body mode, the carbodies' x being held).
    """
    from scipy.optimize import brentq

    if not (0.0 < V_min < V_max and math.isfinite(V_max)):
        raise ValueError(f"need 0 < V_min < V_max (m/s), got {V_min!r}, {V_max!r}")
    if isinstance(n_scan, bool) or not isinstance(n_scan, (int, np.integer)) or n_scan < 2:
        raise ValueError(f"n_scan must be an integer >= 2, got {n_scan!r}")
    speeds = np.linspace(V_min, V_max, int(n_scan))
    count = [0]
    scans: list[LeastDamped] = []
    for V in speeds:
        ld = least_damped(family.state_matrix(V), seeds(V), k=k)
        count[0] += ld.solves
        scans.append(ld)
        if progress is not None:
            progress(f"  V = {V:8.3f} m/s: g = {ld.growth:+.6g} 1/s ({ld.solves} shift-invert runs, "
                     f"{ld.eigenvalues.size} eigenvalues)")
    growth = np.array([s.growth for s in scans])
    unstable = growth >= 0.0

    last = [None]

    def local(V: float, z: complex):
        """The crossing mode's cluster alone (T10): the climb from its frequency, the eigenvalues
        within WINDOW of it in frequency (eigenvalue, vector)."""
        window = max(DEFAULT_MERGE, WINDOW * abs(z.imag))
        lam, vec, j, _, _, runs = _climb(family.state_matrix(V), abs(z.imag), k, window=window, vectors=True,
                                         v0=last[0])
        count[0] += runs
        if j is None:
            raise RuntimeError(f"sparse critical-speed search: no eigenvalue near Im = {abs(z.imag):.6g} 1/s "
                               f"at {V:.6g} m/s: the crossing mode was lost")
        last[0] = vec[:, j]  # the next speed starts from this mode
        return complex(lam[j]), vec[:, j]

    crossings = []
    for i in np.flatnonzero(unstable[:-1] != unstable[1:]):
        lo, hi = float(speeds[i]), float(speeds[i + 1])
        z = [(scans[i + 1] if unstable[i + 1] else scans[i]).eigenvalues[0]]  # the rightmost at the unstable end

        def g(V):
            if V in (lo, hi):  # the bracket's ends: the scan's (global) g
                return float(growth[i] if V == lo else growth[i + 1])
            z[0] = local(V, z[0])[0]  # follow the crossing mode's frequency
            return z[0].real
        V_star = float(brentq(g, lo, hi, xtol=tol, rtol=4.0 * np.finfo(float).eps, maxiter=200))
        if min(V_star - lo, hi - V_star) <= 2.0 * tol:
            # the followed mode's real part has no root inside: it is not the mode that changes the sign
            # of g at the scan speeds (a wrong number would otherwise come out as a crossing)
            raise RuntimeError(f"sparse critical-speed search: the crossing mode followed from Im = "
                               f"{abs(z[0].imag):.6g} 1/s has no root inside [{lo:.6g}, {hi:.6g}] m/s")
        lam, vec = local(V_star, z[0])
        crossings.append(_describe(family, V_star, lam, vec, coordinate_pair, direction=1 if unstable[i + 1] else -1))
    status = "unstable_at_V_min" if unstable[0] else ("crossings" if crossings else "stable")
    width = max((s.eigenvalues.size for s in scans), default=0)
    table = np.full((speeds.size, width), np.nan + 0j)
    for r, s in enumerate(scans):
        table[r, :s.eigenvalues.size] = s.eigenvalues
    return CriticalSpeedResult(status=status, crossings=tuple(crossings), V_min=float(V_min), V_max=float(V_max),
                               zeta_min=0.0, excluded_modes=(), scan_speeds=speeds, scan_growth=growth,
                               scan_eigenvalues=table, n_evaluations=count[0], coordinates=family.coordinates)


def _describe(family, V, eigenvalue, vector, pair, direction) -> CriticalSpeed:
    """A CriticalSpeed from the crossing eigenvalue and its eigenvector (as the dense search's)."""
    return crossing_description(V, eigenvalue, np.asarray(vector)[:family.n_dof], family.coordinates, pair,
                                direction)
