"""Linear second-order systems and their dependence on the forward speed.

A linearised rail vehicle is

    M q'' + C q' + K q = 0,

with the state ``x = [q; q']`` and the first-order form ``x' = A x``,

    A = [[0, I], [-M^-1 K, -M^-1 C]].

Creep forces make ``C`` and ``K`` depend on the forward speed ``V`` (m/s). For the usual
wheelset models (creepages proportional to ``q'/V``, gyroscopic and centrifugal terms
proportional to ``V``) the dependence is a short Laurent polynomial

    C(V) = C0 + C_inv / V + C_lin * V,
    K(V) = K0 + K_inv / V + K_lin * V,

with a constant mass matrix ``M``. :class:`LaurentSpeedFamily` stores the six matrices and
assembles ``A(V)`` cheaply, which is what a critical-speed search evaluates many times.

Force elements with an internal state (a yaw damper: a dashpot in series with a spring, whose
elongation is not a coordinate of any body) add m first-order states s (:class:`FirstOrderStates`):

    M q'' + C q' + K q + F s = 0,      s' = G q + H q' + E s,

with the state ``x = [q; q'; s]`` and

    A = [[0, I, 0], [-M^-1 K, -M^-1 C, -M^-1 F], [G, H, E]].

They do not depend on the speed; a system without them has m = 0 and the plain 2n form.

All quantities are SI: speeds in m/s, ``M`` in kg (or kg m^2), ``C`` in N s/m (N m s/rad),
``K`` in N/m (N m/rad), eigenvalues in 1/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Protocol, Sequence, runtime_checkable

import numpy as np

__all__ = [
    "FirstOrderStates",
    "LinearSystem",
    "SpeedFamily",
    "LaurentSpeedFamily",
    "state_matrix",
    "DECOUPLING_RTOL",
]


def _square(name: str, value, n: int | None) -> np.ndarray:
    """Return ``value`` as a read-only float (n, n) array, or raise ValueError."""
    arr = np.array(value, dtype=float)  # copy: the caller may mutate its own array later
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise ValueError(f"{name} must be a square 2-D array, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} must be {n} x {n}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    arr.setflags(write=False)
    return arr


def _coordinates(coordinates, n: int) -> tuple[str, ...]:
    coords = tuple(str(c) for c in coordinates)
    if len(coords) != n:
        raise ValueError(f"{len(coords)} coordinate names given for {n} degrees of freedom")
    if len(set(coords)) != n:
        raise ValueError(f"coordinate names must be unique, got {coords}")
    return coords


def _solve_mass(M: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError as exc:
        raise ValueError("mass matrix M is singular") from exc


@dataclass(frozen=True, eq=False)
class FirstOrderStates:
    """m first-order internal states ``s`` coupled to ``M q'' + C q' + K q + F s = 0``.

    Parameters
    ----------
    names : tuple of str
        One per state, e.g. ``("yaw_damper.b1.left",)``.
    F : (n, m) array_like
        Generalized forces per unit state (sign as in the equation above), N/m or N m/m.
    G, H : (m, n) array_like
        State rates per unit displacement (1/s per unit) and per unit velocity (-).
    E : (m, m) array_like
        State rates per unit state, 1/s.
    """

    names: tuple[str, ...]
    F: np.ndarray
    G: np.ndarray
    H: np.ndarray
    E: np.ndarray

    def __post_init__(self) -> None:
        names = tuple(str(x) for x in self.names)
        m = len(names)
        E = _square("E", self.E, m)
        F, G, H = (np.array(getattr(self, k), dtype=float) for k in ("F", "G", "H"))
        n = F.shape[0] if F.ndim == 2 else -1
        if F.ndim != 2 or F.shape[1] != m or G.shape != (m, n) or H.shape != (m, n):
            raise ValueError(f"first-order states: F must be n x {m}, G and H {m} x n; got F {F.shape}, "
                             f"G {G.shape}, H {H.shape}")
        for k, arr in (("F", F), ("G", G), ("H", H)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{k} contains NaN or inf")
            arr.setflags(write=False)
            object.__setattr__(self, k, arr)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "E", E)

    @property
    def n_states(self) -> int:
        """Number of internal states m."""
        return len(self.names)

    def augment(self, A2: np.ndarray, M: np.ndarray) -> np.ndarray:
        """The (2n + m) state matrix from the (2n) matrix ``A2`` of the second-order part."""
        n, m = M.shape[0], self.n_states
        A = np.zeros((2 * n + m, 2 * n + m))
        A[:2 * n, :2 * n] = A2
        A[n:2 * n, 2 * n:] = -_solve_mass(M, self.F)
        A[2 * n:, :n] = self.G
        A[2 * n:, n:2 * n] = self.H
        A[2 * n:, 2 * n:] = self.E
        return A


def _check_first_order(first_order, n: int):
    if first_order is None or first_order.n_states == 0:
        return None
    if first_order.F.shape[0] != n:
        raise ValueError(f"first-order states couple to {first_order.F.shape[0]} coordinates, the system has {n}")
    return first_order


def state_matrix(M, C, K) -> np.ndarray:
    """First-order state matrix of ``M q'' + C q' + K q = 0``.

    Parameters
    ----------
    M, C, K : (n, n) array_like
        Mass, damping and stiffness matrices (SI units).

    Returns
    -------
    A : (2n, 2n) ndarray
        ``[[0, I], [-M^-1 K, -M^-1 C]]`` for the state ordering ``[q; q']`` (1/s, 1/s^2).
    """
    M = np.asarray(M, dtype=float)
    n = M.shape[0]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    # One solve with both right-hand sides instead of forming M^-1 explicitly.
    A[n:, :] = -_solve_mass(M, np.hstack((np.asarray(K, float), np.asarray(C, float))))
    return A


@dataclass(frozen=True, eq=False)
class LinearSystem:
    """A linear second-order system ``M q'' + C q' + K q = 0`` at one forward speed.

    Parameters
    ----------
    M, C, K : (n, n) array_like
        Mass (kg, kg m^2), damping (N s/m, ...) and stiffness (N/m, ...) matrices. Stored as
        read-only float copies.
    coordinates : tuple of str
        Names of the generalised coordinates ``q``, e.g. ``("y", "psi")``.
    speed : float
        Forward speed at which the system was linearised (m/s).
    first_order : FirstOrderStates, optional
        Internal first-order states (yaw dampers); the state is then ``[q; q'; s]``.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    coordinates: tuple[str, ...]
    speed: float
    first_order: FirstOrderStates | None = None

    def __post_init__(self) -> None:
        M = _square("M", self.M, None)
        n = M.shape[0]
        object.__setattr__(self, "first_order", _check_first_order(self.first_order, n))
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "C", _square("C", self.C, n))
        object.__setattr__(self, "K", _square("K", self.K, n))
        object.__setattr__(self, "coordinates", _coordinates(self.coordinates, n))
        speed = float(self.speed)
        if not math.isfinite(speed):
            raise ValueError(f"speed must be finite, got {self.speed!r}")
        object.__setattr__(self, "speed", speed)

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom ``n``."""
        return self.M.shape[0]

    @property
    def n_states(self) -> int:
        """Size of the first-order state: 2n plus the internal states."""
        return 2 * self.n_dof + (0 if self.first_order is None else self.first_order.n_states)

    def state_matrix(self) -> np.ndarray:
        """State matrix ``[[0, I], [-M^-1 K, -M^-1 C]]`` (state ``[q; q']``), shape (2n, 2n);
        with internal states the (2n + m) form of the module docstring."""
        A = state_matrix(self.M, self.C, self.K)
        return A if self.first_order is None else self.first_order.augment(A, self.M)

    def eigen(self) -> tuple[np.ndarray, np.ndarray]:
        """Eigenvalues and right eigenvectors of the state matrix.

        Returns
        -------
        eigenvalues : (2n + m,) complex ndarray
            In 1/s; ``Re`` is the growth rate, ``Im / (2 pi)`` the frequency in Hz.
        eigenvectors : (2n + m, 2n + m) complex ndarray
            Column ``k`` belongs to ``eigenvalues[k]``; rows ``:n`` are the displacements
            ``q``, rows ``n:`` the velocities ``q'`` (unit 2-norm, as returned by LAPACK).
        """
        return np.linalg.eig(self.state_matrix())


def _assemble(parts: tuple, V: float) -> np.ndarray:
    """A(V) = A_inv / V + A_0 + A_lin V from the padded parts (None: a term absent)."""
    constant, inverse, linear = parts
    if inverse is not None:
        A = inverse * (1.0 / V)
        A += constant
    else:
        A = constant.copy()
    if linear is not None:
        A += linear * V
    return A


class _GroupMatrix:
    """V -> A(V) of fixed parts (:func:`_assemble`)."""

    __slots__ = ("parts",)

    def __init__(self, parts: tuple):
        self.parts = parts

    def __call__(self, V: float) -> np.ndarray:
        return _assemble(self.parts, V)


def _components(coupled: np.ndarray) -> tuple[np.ndarray, ...]:
    """The connected components of the symmetric boolean adjacency ``coupled`` (N x N), each as its
    sorted indices, ordered by their smallest index. Every index takes the smallest label of its
    closed neighbourhood, then its label's label (pointer jumping), until nothing changes: a
    component's labels only decrease and stay inside it, and at the fixed point they are equal
    across every edge, so each component carries its smallest index."""
    N = coupled.shape[0]
    if N == 0:
        return ()
    label = np.arange(N)
    while True:
        nxt = np.minimum(np.where(coupled, label[None, :], N).min(axis=1), label)
        nxt = nxt[nxt]
        if np.array_equal(nxt, label):
            break
        label = nxt
    return tuple(np.flatnonzero(label == root) for root in np.unique(label))


@runtime_checkable
class SpeedFamily(Protocol):
    """A linear system that depends on the forward speed ``V`` (m/s).

    Anything with ``coordinates``, ``at(V)`` and a fast ``state_matrix(V)`` can be handed to
    :func:`railcore.critical_speed.find_critical_speeds`.
    """

    coordinates: tuple[str, ...]

    def at(self, V: float) -> LinearSystem:
        """The linear system at speed ``V`` (m/s)."""
        ...

    def state_matrix(self, V: float) -> np.ndarray:
        """The (2n, 2n) state matrix at speed ``V`` (m/s)."""
        ...


#: Relative size (of the largest entry of the state matrix over the speed range) below which an
#: entry is taken as coupling noise by :meth:`LaurentSpeedFamily.decoupled_blocks`: the
#: difference-quotient and complex-step linearizations leave 1e-13 to 3e-13 between a laterally
#: symmetric car's lateral and vertical-longitudinal motions, which do not couple.
DECOUPLING_RTOL = 1e-10

# Relative tolerance of the fourth-speed consistency check in from_samples. The fit itself is
# exact up to rounding, amplified by the condition number of the 3x3 speed matrix (about 10
# for the default speeds), so 1e-9 leaves many digits of margin while catching any V^2 or sqrt(V)
# dependence of practical size.
_FROM_SAMPLES_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class LaurentSpeedFamily:
    """Linear system with ``C(V) = C0 + C_inv/V + C_lin V``, ``K(V) = K0 + K_inv/V + K_lin V``.

    Parameters
    ----------
    M : (n, n) array_like
        Constant mass matrix (kg, kg m^2). Must be non-singular.
    C0, C_inv, C_lin : (n, n) array_like
        Damping parts: constant (N s/m), times ``1/V`` (N), times ``V`` (N s^2/m^2).
    K0, K_inv, K_lin : (n, n) array_like
        Stiffness parts: constant (N/m), times ``1/V`` (N/s), times ``V`` (N s/m^2).
    coordinates : tuple of str
        Names of the ``n`` generalised coordinates.
    first_order : FirstOrderStates, optional
        Speed-independent internal states (yaw dampers).

    Notes
    -----
    The products ``-M^-1 [K_j, C_j]`` are formed once at construction (padded to 2n x 2n,
    the constant one with the identity block), so :meth:`state_matrix` is one scaled copy
    plus one addition per speed term present: about 1 us for n = 3, against about 11 us
    for ``numpy.linalg.eigvals`` of the 6 x 6 result.
    """

    M: np.ndarray
    C0: np.ndarray
    C_inv: np.ndarray
    C_lin: np.ndarray
    K0: np.ndarray
    K_inv: np.ndarray
    K_lin: np.ndarray
    coordinates: tuple[str, ...]
    first_order: FirstOrderStates | None = None
    _parts: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        M = _square("M", self.M, None)
        n = M.shape[0]
        object.__setattr__(self, "M", M)
        fo = _check_first_order(self.first_order, n)
        object.__setattr__(self, "first_order", fo)
        N = 2 * n + (0 if fo is None else fo.n_states)
        for name in ("C0", "C_inv", "C_lin", "K0", "K_inv", "K_lin"):
            object.__setattr__(self, name, _square(name, getattr(self, name), n))
        object.__setattr__(self, "coordinates", _coordinates(self.coordinates, n))
        # Padded (2n, 2n) blocks -M^-1 [K_j, C_j] so that state_matrix is two or three
        # whole-array operations without any slicing.
        parts = []
        for K, C in ((self.K0, self.C0), (self.K_inv, self.C_inv), (self.K_lin, self.C_lin)):
            block = np.zeros((N, N))
            block[n:2 * n, :2 * n] = -_solve_mass(M, np.hstack((K, C)))
            parts.append(block)
        parts[0][:n, n:2 * n] = np.eye(n)
        if fo is not None:  # speed-independent: all in the constant block
            parts[0][:] = fo.augment(parts[0][:2 * n, :2 * n], M)
        for block in parts:
            block.setflags(write=False)
        # None marks an absent speed term so state_matrix skips it (the textbook family has
        # only the 1/V damping and a constant stiffness).
        object.__setattr__(
            self, "_parts", (parts[0],) + tuple(b if np.any(b) else None for b in parts[1:])
        )

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom ``n``."""
        return self.M.shape[0]

    def damping(self, V: float) -> np.ndarray:
        """Damping matrix ``C(V)`` at speed ``V`` (m/s)."""
        return self.C0 + self.C_inv / V + self.C_lin * V

    def stiffness(self, V: float) -> np.ndarray:
        """Stiffness matrix ``K(V)`` at speed ``V`` (m/s)."""
        return self.K0 + self.K_inv / V + self.K_lin * V

    def at(self, V: float) -> LinearSystem:
        """The :class:`LinearSystem` at forward speed ``V`` (m/s, non-zero)."""
        V = float(V)
        if V == 0.0 or not math.isfinite(V):
            raise ValueError(f"speed must be finite and non-zero, got {V!r}")
        return LinearSystem(self.M, self.damping(V), self.stiffness(V), self.coordinates, V, self.first_order)

    @property
    def n_states(self) -> int:
        """Size of the first-order state: 2n plus the internal states."""
        return self._parts[0].shape[0]

    def decoupled_blocks(self, V_min: float, V_max: float, rtol: float = DECOUPLING_RTOL) -> tuple[np.ndarray, ...]:
        """The state indices in groups that :meth:`state_matrix` does not couple on ``[V_min, V_max]``.

        An entry of ``A(V)`` is bounded on the range by ``B = |A_0| + |A_inv| / V_min + |A_lin| V_max``
        (the three padded parts); it couples states i and j when ``B_ij`` or ``B_ji`` exceeds
        ``rtol max B``. The groups are the connected components of that graph, so every entry
        between two groups is at most ``rtol max B`` in both directions (``docs/vehicle_model.md``,
        eq. S5: dropping them moves an eigenvalue by the product of the two directions' couplings
        over its distance to the other group's eigenvalues, second order).

        Parameters
        ----------
        V_min, V_max : float
            Speed range (m/s), ``0 < V_min <= V_max``.
        rtol : float
            Relative size below which an entry is coupling noise (default :data:`DECOUPLING_RTOL`).

        Returns
        -------
        tuple of int ndarray
            Sorted state indices per group, the groups ordered by their smallest index; one group
            holding every state when nothing decouples.
        """
        constant, inverse, linear = self._parts
        bound = np.abs(constant)
        if inverse is not None:
            bound = bound + np.abs(inverse) / V_min
        if linear is not None:
            bound = bound + np.abs(linear) * V_max
        coupled = bound > rtol * float(np.max(bound))
        return _components(coupled | coupled.T)

    def group_state_matrices(self, groups: Sequence[np.ndarray]) -> tuple[Callable[[float], np.ndarray], ...]:
        """The state matrix restricted to each group of states, as functions of the speed.

        Parameters
        ----------
        groups : sequence of int ndarray
            State indices per group (e.g. :meth:`decoupled_blocks`).

        Returns
        -------
        tuple of callables
            ``f_g(V)`` is ``state_matrix(V)[np.ix_(g, g)]`` bit for bit (the same operations on the
            same entries), from the parts restricted once: the critical-speed search's inner loop
            then neither assembles nor slices the whole matrix.
        """
        out = []
        for g in groups:
            grid = np.ix_(g, g)
            parts = tuple(None if p is None else np.ascontiguousarray(p[grid]) for p in self._parts)
            out.append(_GroupMatrix(parts))
        return tuple(out)

    def state_matrix(self, V: float) -> np.ndarray:
        """State matrix ``A(V)`` for the state ``[q; q']`` (``[q; q'; s]`` with internal states),
        shape (2n, 2n) (or 2n + m).

        Parameters
        ----------
        V : float
            Forward speed (m/s, non-zero). Not validated: this is the inner loop of the
            critical-speed search.
        """
        return _assemble(self._parts, V)

    @classmethod
    def from_samples(
        cls,
        linearize: Callable[[float], LinearSystem],
        speeds: Sequence[float] = (10.0, 40.0, 160.0),
        *,
        check_speed: float | None = None,
        rtol: float = _FROM_SAMPLES_RTOL,
        check: Callable[["LaurentSpeedFamily", float], float] | None = None,
    ) -> "LaurentSpeedFamily":
        """Recover the six Laurent matrices from linearisations at three speeds.

        Parameters
        ----------
        linearize : callable
            ``linearize(V) -> LinearSystem`` for a speed ``V`` in m/s.
        speeds : sequence of 3 floats
            Distinct positive sample speeds (m/s).
        check_speed : float, optional
            A fourth speed (m/s) at which the recovered family is compared with
            ``linearize``. Default: the geometric mean of the two largest sample speeds.
        rtol : float
            Relative tolerance of that comparison (default 1e-9).
        check : callable, optional
            ``check(family, check_speed) -> relative misfit``: the fourth-speed comparison made
            by the caller instead of a whole linearization at ``check_speed`` (e.g. the state
            matrix's action on a probe direction against its own differences there); the family
            is refused when the misfit exceeds ``rtol``.

        Returns
        -------
        LaurentSpeedFamily

        Raises
        ------
        ValueError
            If the speeds are invalid, the samples disagree in ``M`` or coordinates, or the
            fourth-speed check fails (the system is not of the Laurent form).

        Notes
        -----
        Every entry ``X(V)`` of ``C`` or ``K`` satisfies ``X0 + X_inv/V_i + X_lin V_i = X(V_i)``
        for ``i = 1, 2, 3``: a 3 x 3 Vandermonde-like system, shared by all entries and solved
        once with all entries as right-hand sides. To keep it well conditioned the speeds are
        scaled by their geometric mean ``V_ref``, i.e. the unknowns are
        ``(X0, X_inv/V_ref, X_lin V_ref)``, which have the size of the terms they produce.
        For the default speeds (10, 40, 160) m/s the 2-norm condition number is 10.2
        (10, 20, 40: 22; 20, 25, 30: 225), so the
        coefficients carry an error of a few ulps of the largest term at the sample speeds;
        speeds that are close together (ratio -> 1) make the system nearly singular
        (condition number growing like 1 / (relative spread)^2), which is why the default spans a
        factor of 16. A coefficient whose term is tiny at all sample speeds is recovered with
        a correspondingly larger relative error, but its contribution stays exact to rounding.

        The check compares ``C`` and ``K`` at ``check_speed`` with a tolerance relative to the
        magnitude of the three terms there (not of their sum, which may cancel), and
        ``M`` and the coordinates of all samples.
        """
        V = np.array(speeds, dtype=float)
        if V.shape != (3,):
            raise ValueError(f"exactly three sample speeds are needed, got {speeds!r}")
        if not np.all(np.isfinite(V)) or np.any(V <= 0):
            raise ValueError(f"sample speeds must be finite and positive, got {speeds!r}")
        if len(set(V.tolist())) != 3:
            raise ValueError(f"sample speeds must be distinct, got {speeds!r}")
        if check_speed is None:
            Vs = np.sort(V)
            check_speed = float(math.sqrt(Vs[1] * Vs[2]))
        check_speed = float(check_speed)
        if not math.isfinite(check_speed) or check_speed <= 0 or check_speed in V.tolist():
            raise ValueError(
                f"check_speed must be positive and differ from the sample speeds, got {check_speed!r}"
            )

        samples = [linearize(float(v)) for v in V]
        ref = samples[0]
        n = ref.M.shape[0]
        for v, s in zip(V, samples):
            if s.coordinates != ref.coordinates:
                raise ValueError(f"coordinates differ between samples: {s.coordinates} vs {ref.coordinates}")
            if s.n_states != ref.n_states:
                raise ValueError(f"the number of internal states differs between samples (V = {v} m/s)")
            if not (np.array_equal(s.M, ref.M) or np.allclose(s.M, ref.M, rtol=rtol, atol=rtol * np.max(np.abs(ref.M)))):
                raise ValueError(f"mass matrix depends on the speed (sample at V = {v} m/s)")

        V_ref = float(np.exp(np.mean(np.log(V))))
        t = V / V_ref
        basis = np.column_stack((np.ones(3), 1.0 / t, t))
        # rows: speeds; columns: all entries of C then K
        rhs = np.stack([np.concatenate((s.C.ravel(), s.K.ravel())) for s in samples])
        coef = np.linalg.solve(basis, rhs)
        X0, X_inv, X_lin = coef[0], coef[1] * V_ref, coef[2] / V_ref
        m = n * n
        family = cls(
            M=ref.M,
            C0=X0[:m].reshape(n, n),
            C_inv=X_inv[:m].reshape(n, n),
            C_lin=X_lin[:m].reshape(n, n),
            K0=X0[m:].reshape(n, n),
            K_inv=X_inv[m:].reshape(n, n),
            K_lin=X_lin[m:].reshape(n, n),
            coordinates=ref.coordinates,
            first_order=ref.first_order,
        )

        if check is not None:
            misfit = float(check(family, check_speed))
            if not misfit <= rtol:
                raise ValueError(
                    f"the linear system is not of the form X0 + X_inv/V + X_lin*V: at the check speed "
                    f"{check_speed:g} m/s the relative misfit is {misfit:.3e} > {rtol:.1e}"
                )
            return family
        check = linearize(check_speed)
        if check.coordinates != ref.coordinates or check.M.shape != ref.M.shape:
            raise ValueError("the check sample has different coordinates or size")
        Vc = check_speed
        for name, actual, parts in (
            ("M", check.M, (ref.M,)),
            ("C", check.C, (family.C0, family.C_inv / Vc, family.C_lin * Vc)),
            ("K", check.K, (family.K0, family.K_inv / Vc, family.K_lin * Vc)),
        ):
            predicted = sum(parts)
            scale = sum(np.linalg.norm(p) for p in parts) + np.linalg.norm(actual)
            err = np.linalg.norm(predicted - actual)
            if err > rtol * scale:
                raise ValueError(
                    f"{name}(V) is not of the form X0 + X_inv/V + X_lin*V: at the check speed "
                    f"{Vc:g} m/s the relative misfit is {err / scale:.3e} > {rtol:.1e}"
                )
        return family
