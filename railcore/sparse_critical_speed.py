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

* :func:`find_critical_speeds_cms` (the default of the trainset path) finds them by component mode
  synthesis instead (T14-T17): each car's least-damped modes (its dense diagonal block, left and
  right vectors) placed in the car, the oblique projection W^H A Q per cluster as the estimates,
  the balancing S^-1 A S of the non-normal chain of car modes, block shift-invert subspace
  iteration from the Ritz vectors on the sparse LU, Brent on the crossing cluster's rightmost
  eigenvalue, and an ARPACK check at the crossing; the Arnoldi search above is its twin.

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

__all__ = ["DEFAULT_K", "DEFAULT_MERGE", "DEFAULT_SEED_DEPTH", "DEFAULT_SEED_ZETA", "Cluster", "ComponentSpace",
           "LeastDamped", "SparseLaurentFamily", "check_rightmost", "component_clusters", "find_critical_speeds_cms",
           "find_critical_speeds_sparse", "least_damped", "least_damped_cms", "merged_frequencies", "refine_block"]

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
    components : tuple of int arrays, optional
        A partition of the states into components (a trainset's cars: each car's q, q' and s,
        a coupler's damper states with the car ahead of it), the blocks of the component mode
        synthesis (T14); empty: no partition known (only the Arnoldi search then).
    """

    A0: sp.csr_matrix
    A_inv: sp.csr_matrix
    A_lin: sp.csr_matrix
    coordinates: tuple[str, ...]
    mass_blocks: tuple = ()
    components: tuple = ()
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
        comps = tuple(np.asarray(c, dtype=np.int64) for c in self.components)
        if comps:
            every = np.sort(np.concatenate(comps))
            if every.size != N or np.any(every != np.arange(N)):
                raise ValueError("components must partition the states 0 .. N-1")
        object.__setattr__(self, "components", comps)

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


def _shift_invert(A, sigma: complex, k: int, vectors: bool, tol: float = 1e-12, v0=None, maxiter=None):
    """The k eigenvalues of A nearest sigma (and vectors, else None), by ARPACK in shift-invert mode
    on one sparse LU of A - sigma I (``v0``: a start vector, e.g. the mode followed; ``maxiter``:
    ARPACK's restarts, default 50 N); what did not converge is left out."""
    from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigs, splu

    N = A.shape[0]
    k = min(k, N - 2)
    lu = splu((A - sigma * sp.eye(N, format="csc")).tocsc())
    op = LinearOperator((N, N), matvec=lu.solve, dtype=complex)
    try:
        out = eigs(op, k=k, which="LM", tol=tol, return_eigenvectors=vectors, ncv=min(N - 1, max(2 * k + 1, 20)),
                   maxiter=50 * N if maxiter is None else int(maxiter), v0=v0)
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
    return _result(family, V_min, V_max, speeds, scans, growth, unstable, crossings, count[0])


def _result(family, V_min, V_max, speeds, scans, growth, unstable, crossings, n_evaluations) -> CriticalSpeedResult:
    """The search's CriticalSpeedResult: its status from the scan's first point and the crossings,
    and the eigenvalues found at each scan speed (``scans[i].eigenvalues``) padded with NaN."""
    status = "unstable_at_V_min" if unstable[0] else ("crossings" if crossings else "stable")
    width = max((s.eigenvalues.size for s in scans), default=0)
    table = np.full((speeds.size, width), np.nan + 0j)
    for r, s in enumerate(scans):
        table[r, :s.eigenvalues.size] = s.eigenvalues
    return CriticalSpeedResult(status=status, crossings=tuple(crossings), V_min=float(V_min), V_max=float(V_max),
                               zeta_min=0.0, excluded_modes=(), scan_speeds=speeds, scan_growth=growth,
                               scan_eigenvalues=table, n_evaluations=n_evaluations, coordinates=family.coordinates)


def _describe(family, V, eigenvalue, vector, pair, direction) -> CriticalSpeed:
    """A CriticalSpeed from the crossing eigenvalue and its eigenvector (as the dense search's)."""
    return crossing_description(V, eigenvalue, np.asarray(vector)[:family.n_dof], family.coordinates, pair,
                                direction)


# --------------------------------------------------------------------------------------------------
# Component mode synthesis and the balanced block refinement (T14-T17)
# --------------------------------------------------------------------------------------------------

#: Ritz vectors of a cluster refined together (the block of the shift-invert subspace iteration, T16)
CMS_BLOCK = 8
#: the refinement stops when the rightmost Ritz value moves by less than CMS_STEP_TOL max(1, |lambda|)
#: from one iteration to the next and its residual ||A x - lambda x|| is below CMS_RES_TOL ||A||_1 (x
#: unit, balanced coordinates). The residual alone is no measure here: ||A||_1 (1e5 to 1e6 1/s) is set
#: by the wheelsets' contact stiffness, and a residual of 2.8e-14 ||A||_1 still meant 1e-9 1/s of
#: error on a 3.3 rad/s carbody mode; the iteration converges superlinearly (its shift follows the
#: Ritz value), so the error after a step below 1e-10 |lambda| is far smaller than that step
#: (measured: 1e-9, then 1e-14)
CMS_STEP_TOL = 1e-10
CMS_RES_TOL = 1e-10
#: block iterations at most per refinement (measured: 2 to 4)
CMS_MAXIT = 12
#: each new shift is the current rightmost Ritz value pushed right by this (1/s): never on an eigenvalue
CMS_DELTA = 1e-5
#: clusters whose synthesis estimate lies within this (1/s) of the best one are refined at each scan
#: speed (the synthesis error measured 3e-5 to 4e-5 1/s, N = 10 and 100)
CMS_MARGIN = 0.05
#: the components' modes closer than this (1/s) form one cluster (the end cars' version of a mode lies
#: within 2e-3 of the inner cars'; the Manchester car's two hunting modes are 0.06 apart)
CMS_MERGE = 0.02
#: the check at a crossing (T17): shift-invert Arnoldi at this distance (1/s) right of the crossing
#: eigenvalue, CMS_CHECK_K eigenvalues
CMS_CHECK_OFFSET = 0.01
CMS_CHECK_K = 6
#: the check's ARPACK tolerance and restarts at most (the 100-car crossing: 0.3 s CPU; for 20 cars with
#: yaw couplers of 1e9 N m/rad only 5 of 6 (or of 12) converge: without a bound on the restarts it ran
#: for more than ten minutes at tol 1e-10, with 40 restarts at tol 1e-8 it takes 0.6 s)
CMS_CHECK_TOL = 1e-8
CMS_CHECK_RESTARTS = 40
#: the check fails on an eigenvalue more than this (1/s) right of the followed one (ARPACK's own error
#: there measured 3e-8 1/s at tol 1e-10 and at 1e-8; 1e-6 1/s is 7e-6 m/s of V_cr)
CMS_CHECK_MARGIN = 1e-6


class ComponentSpace:
    """The component structure of a :class:`SparseLaurentFamily` with ``components`` (T14): the
    family permuted component by component and, for each component, where its diagonal block's
    entries lie in the permuted CSR data (so that the blocks of A(V) cost one gather per speed)."""

    def __init__(self, family: SparseLaurentFamily):
        if not family.components:
            raise ValueError("the component mode synthesis needs the family's components (a trainset's cars)")
        self.family = family
        self.perm = np.concatenate(family.components)
        sizes = np.array([c.size for c in family.components])
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        p = self.perm
        self.permuted = SparseLaurentFamily(family.A0[p][:, p], family.A_inv[p][:, p], family.A_lin[p][:, p],
                                            family.coordinates)
        pat = self.permuted._pattern.tocoo()
        owner = np.searchsorted(self.offsets, np.arange(p.size), side="right") - 1
        ro, co = owner[pat.row], owner[pat.col]
        inside = ro == co  # an entry inside a diagonal block (CSR order: pat.data index = position)
        self._blocks = []
        for i in range(sizes.size):
            where = np.flatnonzero(inside & (ro == i))
            self._blocks.append((pat.row[where] - self.offsets[i], pat.col[where] - self.offsets[i], where))
        self.owner = owner

    @property
    def n_components(self) -> int:
        return self.offsets.size - 1

    def matrix(self, V: float) -> sp.csr_matrix:
        """A(V) in the component order (CSR)."""
        return self.permuted.state_matrix(V)

    def diagonal_blocks(self, Ap: sp.csr_matrix) -> list:
        """The components' dense diagonal blocks D_i of A (component order)."""
        out = []
        for i, (r, c, where) in enumerate(self._blocks):
            m = int(self.offsets[i + 1] - self.offsets[i])
            D = np.zeros((m, m))
            D[r, c] = Ap.data[where]
            out.append(D)
        return out

    def original(self, x: np.ndarray) -> np.ndarray:
        """A vector of the component order in the family's own state order."""
        out = np.empty_like(x)
        out[self.perm] = x
        return out


@dataclass
class Cluster:
    """One cluster of the synthesis (T15): the components' modes merged, their basis and estimates.

    Attributes
    ----------
    theta : ndarray of complex
        The eigenvalues of the oblique projection B = W^H A Q (1/s): the synthesis estimates.
    Q : scipy.sparse matrix (n_states, m)
        The components' right eigenvectors placed in their components (component order).
    B : ndarray (m, m)
        The projection W^H A Q.
    scale : ndarray (n_states,)
        The balancing s (T16): A is refined as S^-1 A S, S = diag(scale).
    car_modes : ndarray of complex
        The components' own eigenvalues that the cluster merges (1/s).
    """

    theta: np.ndarray
    Q: sp.spmatrix
    B: np.ndarray
    scale: np.ndarray
    car_modes: np.ndarray

    @property
    def rightmost(self) -> complex:
        return complex(self.theta[np.argmax(self.theta.real)])

    def ritz_vectors(self, sigma: complex, count: int) -> np.ndarray:
        """The ``count`` Ritz vectors Q y of the estimates nearest sigma, in the balanced coordinates
        (x~ = S^-1 Q y), as columns."""
        theta, Y = np.linalg.eig(self.B)
        near = np.argsort(np.abs(theta - sigma))[:count]
        return (self.Q @ Y[:, near]) / self.scale[:, None]


def component_clusters(space: ComponentSpace, Ap, *, depth: float = DEFAULT_SEED_DEPTH,
                       zeta: float = DEFAULT_SEED_ZETA, merge: float = CMS_MERGE) -> list:
    """The synthesis (T14, T15) at one speed: each distinct diagonal block's eigenvalues with left
    and right vectors (equal cars share one), the least-damped of them (within ``depth`` 1/s of the
    largest real part of all blocks, or damping ratio below ``zeta``; upper half-plane), merged
    into clusters within ``merge`` (1/s) of each other, and per cluster the oblique projection
    W^H A Q of the modes placed in their components, its eigenvalues and the balancing (T16)."""
    import scipy.linalg as sl

    blocks = space.diagonal_blocks(Ap)
    kinds, cache = [], {}
    for D in blocks:
        key = D.tobytes()
        if key not in cache:
            mu, W, R = sl.eig(D, left=True, right=True)
            cache[key] = (mu, W, R)
        kinds.append(key)
    top = max(float(np.max(v[0].real)) for v in cache.values())
    chosen = {}
    for key, (mu, W, R) in cache.items():
        j = np.flatnonzero((mu.imag >= 0.0) & ((mu.real > top - depth) | (-mu.real < zeta * np.abs(mu))))
        chosen[key] = j
    # the clusters: single linkage of the chosen component eigenvalues within ``merge``
    keys = list(chosen)
    modes = np.concatenate([cache[k][0][chosen[k]] for k in keys])
    where = [(k, int(j)) for k in keys for j in chosen[k]]
    label = np.arange(modes.size)
    for a in range(modes.size):
        for b in range(a):
            if abs(modes[a] - modes[b]) <= merge and label[a] != label[b]:
                label[label == label[a]] = label[b]
    by_label: dict = {}
    for (key, j), lab in zip(where, label):
        mu, W, R = cache[key]
        v, w = R[:, j], W[:, j]
        by_label.setdefault(int(lab), {}).setdefault(key, []).append((v, w / np.conj(np.vdot(w, v))))  # w^H v = 1
    N = Ap.shape[0]
    out = []
    for lab, per_kind in by_label.items():
        rows, cols, qv, wv, comp = [], [], [], [], []
        m = 0
        for i, key in enumerate(kinds):
            r = np.arange(space.offsets[i], space.offsets[i + 1])
            for v, w in per_kind.get(key, ()):
                rows.append(r)
                cols.append(np.full(r.size, m))
                qv.append(v)
                wv.append(w)
                comp.append(i)
                m += 1
        if m == 0:
            continue
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        Q = sp.csc_matrix((np.concatenate(qv), (rows, cols)), shape=(N, m))
        Wm = sp.csc_matrix((np.concatenate(wv), (rows, cols)), shape=(N, m))
        B = (Wm.conj().T @ (Ap @ Q)).toarray()
        scale = _balance(B, np.array(comp), space)
        out.append(Cluster(np.linalg.eigvals(B), Q, B, scale, modes[label == lab]))
    return out


def _balance(B: np.ndarray, comp: np.ndarray, space: ComponentSpace) -> np.ndarray:
    """The balancing of (T16): per component a scalar s_i with s_i+1 / s_i = sqrt(|B_i+1,i| / |B_i,i+1|)
    (the coupling between neighbouring components in the projection, Frobenius norms), so that
    S^-1 A S couples the chain equally both ways; 1 across a link without coupling. ``comp``: each
    column's component, non-decreasing."""
    n_c = space.n_components
    start = np.searchsorted(comp, np.arange(n_c + 1))
    s = np.ones(n_c)
    for i in range(n_c - 1):
        a, b, c = start[i], start[i + 1], start[i + 2]
        up = np.linalg.norm(B[a:b, b:c]) if a < b < c else 0.0
        dn = np.linalg.norm(B[b:c, a:b]) if a < b < c else 0.0
        s[i + 1] = s[i] * (math.sqrt(dn / up) if up > 0.0 and dn > 0.0 else 1.0)
    s /= np.max(s)
    return s[space.owner]


def _norm1(A) -> float:
    return float(abs(A).sum(axis=0).max())


def refine_block(As, X, sigma: complex, *, tol: float = CMS_STEP_TOL, maxit: int = CMS_MAXIT,
                 delta: float = CMS_DELTA, move: bool = True):
    """Block shift-invert subspace iteration with Rayleigh-Ritz (T16) on the balanced ``As``: X <-
    orth((As - sigma I)^-1 X), the Ritz pairs of X^H As X; with ``move`` each iteration shifts to
    the rightmost Ritz value + ``delta`` (one sparse LU per shift), until that value moves by less
    than ``tol`` max(1, |lambda|) in one iteration with a residual below CMS_RES_TOL ||As||_1.

    Returns
    -------
    (ritz values, ritz vectors (unit columns), index of the rightmost, its residual, iterations, the block X)
    """
    from scipy.sparse.linalg import splu

    N = As.shape[0]
    eye = sp.eye(N, format="csc")
    norm = _norm1(As)
    X, _ = np.linalg.qr(np.asarray(X, dtype=complex))
    lu = None
    prev = None
    for it in range(1, maxit + 1):
        if lu is None or move:
            lu = splu((As - sigma * eye).tocsc(), permc_spec="MMD_ATA")
        X, _ = np.linalg.qr(lu.solve(X))
        AX = As @ X
        theta, Y = np.linalg.eig(X.conj().T @ AX)
        Y /= np.linalg.norm(Y, axis=0)
        res = np.linalg.norm(AX @ Y - (X @ Y) * theta, axis=0) / norm
        k = int(np.argmax(theta.real))
        if prev is not None and abs(theta[k] - prev) <= tol * max(1.0, abs(prev)) and res[k] <= CMS_RES_TOL:
            break
        if it == maxit and tol > 0.0:
            import warnings

            warnings.warn(f"block refinement: the rightmost Ritz value {complex(theta[k]):.10g} 1/s still moved by "
                          f"{abs(theta[k] - prev) if prev is not None else math.inf:.3g} after {maxit} iterations "
                          f"(residual {res[k]:.3g} of ||A||_1)", RuntimeWarning, stacklevel=2)
        prev = complex(theta[k])
        if move:
            sigma = complex(theta[k]) + delta
    return theta, X @ Y, k, float(res[k]), it, X


def least_damped_cms(space: ComponentSpace, V: float, *, block: int = CMS_BLOCK, margin: float = CMS_MARGIN,
                     depth: float = DEFAULT_SEED_DEPTH, zeta: float = DEFAULT_SEED_ZETA,
                     merge: float = CMS_MERGE):
    """The least-damped eigenvalues at the speed V by the synthesis (T14, T15) and the balanced
    block refinement (T16) of every cluster within ``margin`` (1/s) of the best estimate.

    Returns
    -------
    (LeastDamped with the refined clusters' converged Ritz values (residual below CMS_RES_TOL) and
    the other clusters' synthesis estimates, the refined state of the rightmost cluster: a dict with
    ``"block"``, ``"scale"``, ``"cluster"``, ``"vector"`` (its eigenvector, family order))
    """
    Ap = space.matrix(V)
    clusters = component_clusters(space, Ap, depth=depth, zeta=zeta, merge=merge)
    best = max(c.rightmost.real for c in clusters)
    found, solves, state, sig, rad = [], 0, None, [], []
    for c in clusters:
        if c.rightmost.real < best - margin:
            found.append(c.theta)
            continue
        As = _balanced(Ap, c.scale)
        sigma = c.rightmost + CMS_DELTA
        theta, vec, k, res, it, X = refine_block(As, c.ritz_vectors(sigma, block), sigma)
        solves += it
        ok = np.abs(np.linalg.norm(As @ vec - vec * theta, axis=0)) <= CMS_RES_TOL * _norm1(As)
        ok[k] = True
        found.append(theta[ok])
        sig.append(sigma)
        rad.append(float(np.max(np.abs(theta - sigma))))
        if state is None or theta[k].real > state["eigenvalue"].real:
            state = {"eigenvalue": complex(theta[k]), "block": X, "scale": c.scale, "cluster": c,
                     "vector": space.original(c.scale * vec[:, k])}
    lam = np.concatenate(found)
    lam = lam[lam.imag >= -1e-9 * np.maximum(1.0, np.abs(lam))]
    lam = lam[np.argsort(-lam.real, kind="stable")]
    return LeastDamped(lam, None, np.array(sig), np.array(rad), solves), state


def _balanced(Ap, scale):
    """S^-1 A S (T16), S = diag(scale)."""
    return (sp.diags(1.0 / scale) @ Ap @ sp.diags(scale)).tocsr()


def check_rightmost(space: ComponentSpace, V: float, state: dict, *, offset: float = CMS_CHECK_OFFSET,
                    k: int = CMS_CHECK_K, maxiter: int = CMS_CHECK_RESTARTS):
    """The check at a crossing (T17), independent of the synthesis: shift-invert Arnoldi (ARPACK,
    random start) on the balanced matrix at sigma = lambda_c + ``offset``, the k eigenvalues
    nearest sigma, at most ``maxiter`` restarts. When all k converge, every eigenvalue in the disc
    |z - sigma| < r (r: the distance of the farthest) is among them (as for T8).

    Returns
    -------
    (the rightmost found eigenvalue (1/s) or None, r (1/s), the number converged)
    """
    As = _balanced(space.matrix(V), state["scale"])
    sigma = complex(state["eigenvalue"]) + offset
    lam, _ = _shift_invert(As, sigma, k, False, tol=CMS_CHECK_TOL, maxiter=maxiter)
    if lam.size == 0:
        return None, 0.0, 0
    return complex(lam[np.argmax(lam.real)]), float(np.max(np.abs(lam - sigma))), int(lam.size)


def find_critical_speeds_cms(family: SparseLaurentFamily, V_min: float, V_max: float, *, n_scan: int = 8,
                             tol: float = 1e-6, coordinate_pair: tuple[str, str] = ("y", "psi"),
                             check: bool = True, progress=None) -> CriticalSpeedResult:
    """Every sign change of g(V) = max Re lambda (T9) in [V_min, V_max] by the component mode
    synthesis and the balanced block refinement (T14-T16), each refined to ``tol`` (m/s) by Brent's
    method on the crossing cluster's rightmost eigenvalue, followed from speed to speed by its
    block; ``check``: the crossing cluster's whole basis at the crossing (T17), a RuntimeError if it
    holds an eigenvalue right of the followed one.

    Parameters and result as :func:`find_critical_speeds_sparse` (the family must have
    ``components``; ``n_evaluations``: block iterations, one sparse LU each).
    """
    from scipy.optimize import brentq

    if not (0.0 < V_min < V_max and math.isfinite(V_max)):
        raise ValueError(f"need 0 < V_min < V_max (m/s), got {V_min!r}, {V_max!r}")
    if isinstance(n_scan, bool) or not isinstance(n_scan, (int, np.integer)) or n_scan < 2:
        raise ValueError(f"n_scan must be an integer >= 2, got {n_scan!r}")
    space = ComponentSpace(family)
    speeds = np.linspace(V_min, V_max, int(n_scan))
    count = [0]
    scans, states = [], []
    for V in speeds:
        ld, state = least_damped_cms(space, V)
        count[0] += ld.solves
        scans.append(ld)
        states.append(state)
        if progress is not None:
            progress(f"  V = {V:8.3f} m/s: g = {ld.growth:+.6g} 1/s ({ld.solves} block iterations)")
    growth = np.array([s.growth for s in scans])
    unstable = growth >= 0.0

    def follow(V: float, st: dict) -> dict:
        """The followed cluster's rightmost eigenvalue at V from the block of the last speed (T16)."""
        As = _balanced(space.matrix(V), st["scale"])
        theta, vec, k, res, it, X = refine_block(As, st["block"], st["eigenvalue"] + CMS_DELTA)
        count[0] += it
        return {**st, "eigenvalue": complex(theta[k]), "block": X,
                "vector": space.original(st["scale"] * vec[:, k])}

    crossings = []
    for i in np.flatnonzero(unstable[:-1] != unstable[1:]):
        lo, hi = float(speeds[i]), float(speeds[i + 1])
        j = i + 1 if unstable[i + 1] else i  # start from the unstable end's rightmost
        st = [states[j]]

        def g(V):
            if V in (lo, hi):
                return float(growth[i] if V == lo else growth[i + 1])
            st[0] = follow(V, st[0])
            return st[0]["eigenvalue"].real
        V_star = float(brentq(g, lo, hi, xtol=tol, rtol=4.0 * np.finfo(float).eps, maxiter=200))
        if min(V_star - lo, hi - V_star) <= 2.0 * tol:
            raise RuntimeError(f"component-synthesis critical-speed search: the crossing mode followed from "
                               f"{states[j]['eigenvalue']:.6g} 1/s has no root inside [{lo:.6g}, {hi:.6g}] m/s")
        final = follow(V_star, st[0])
        lam = final["eigenvalue"]
        if check:
            top, r, n_ok = check_rightmost(space, V_star, final)
            if progress is not None:
                progress(f"  check at {V_star:.6f} m/s: {n_ok} of {CMS_CHECK_K} eigenvalues converged, within "
                         f"{r:.3g} 1/s of sigma = lambda_c + {CMS_CHECK_OFFSET:g}, rightmost {top}")
            if n_ok < CMS_CHECK_K:
                import warnings

                warnings.warn(f"component-synthesis critical-speed search at {V_star:.6g} m/s: the Arnoldi check "
                              f"converged {n_ok} of {CMS_CHECK_K} eigenvalues in {CMS_CHECK_RESTARTS} restarts: "
                              "the disc around the crossing is not fully checked", RuntimeWarning, stacklevel=2)
            if top is not None and top.real > lam.real + CMS_CHECK_MARGIN:
                raise RuntimeError(f"component-synthesis critical-speed search at {V_star:.6g} m/s: the crossing "
                                   f"cluster has an eigenvalue {top} right of the followed one {lam:.10g}")
        crossings.append(_describe(family, V_star, lam, final["vector"], coordinate_pair,
                                   direction=1 if unstable[i + 1] else -1))
    return _result(family, V_min, V_max, speeds, scans, growth, unstable, crossings, count[0])
