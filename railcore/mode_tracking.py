"""Follow the modes of a speed-dependent system across a speed scan, and name them.

At each scan speed ``np.linalg.eig`` returns the eigenvalues in no useful order, and ordering by
value swaps two branches wherever they cross. :func:`track_modes` matches the eigenvalues of
consecutive speeds by the optimal (Hungarian) assignment on a cost that combines

* the relative distance of each eigenvalue from its branch's linear extrapolation from the two
  previous speeds (so that two branches crossing head-on keep their identities), and
* ``1 - MAC`` of the mode shapes, when they are given (modal assurance criterion: 1 for parallel
  shapes, 0 for orthogonal ones), which separates branches that pass through the same point.

:func:`name_modes` names each tracked branch by its character: the branch of a crossing is the
hunting mode; a branch that is nearly critically damped at the lowest speed and whose damping falls
with speed (the creep forces act as dampers ``f / V``) is creep-damped; the others by the coordinate that
dominates their mode shape (``y`` lateral, ``psi`` yaw, ``lateral-yaw`` for two that share the shape, ...).

Eigenvalues in 1/s, speeds in m/s; pure functions on arrays.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

# scipy.optimize (about 1 s to import) is imported in assignment: railcore.critical_speed imports
# this module, and the CLI imports that at start-up, also for `railhunt cases` and `--help`

__all__ = ["MOTIONS", "motion_name", "mac_matrix", "assignment", "track_modes", "dominant_coordinates", "name_modes", "conjugate_partners"]

#: The motion each coordinate name describes, for legends (track axes: x forward, y left, z up).
MOTIONS = {"x": "longitudinal", "y": "lateral", "z": "bounce", "phi": "roll", "psi": "yaw",
           "theta": "pitch", "beta": "spin", "chi": "spin"}

#: Vehicle coordinates ``"<body>.<coord>"`` (railcore.vehicle_assembly): chi is a body's pitch.
_BODY_MOTIONS = {**MOTIONS, "chi": "pitch"}


def motion_name(coordinate: str) -> str:
    """The legend name of a coordinate: ``"y"`` -> ``"lateral"``, ``"b1.psi"`` -> ``"b1 yaw"``."""
    body, dot, coord = coordinate.rpartition(".")
    if not dot:
        return MOTIONS.get(coordinate, coordinate)
    return f"{body} {_BODY_MOTIONS.get(coord, coord)}"


#: At most this many coordinates name a mode (a wheelset's three all fit).
_NAMED_COORDINATES = 3

# Damping by creep scales as 1/V: a mode that is (nearly) critically damped at the lowest speed
# and whose |lambda| falls by a factor 2 over the scan is creep-damped; the suspension and
# kinematic modes have |lambda| growing or staying put with speed.
_CREEP_DECAY = 0.5
_CREEP_ZETA = 0.7


def mac_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between the columns of ``a`` and of ``b``.

    Parameters
    ----------
    a, b : (n, m) complex ndarray
        Mode shapes as columns (any scaling).

    Returns
    -------
    (m, m) ndarray
        ``|a_j^H b_k|^2 / (|a_j|^2 |b_k|^2)`` in [0, 1]; 0 where a shape is zero.
    """
    a, b = np.asarray(a, complex), np.asarray(b, complex)
    return _mac(a, b, _squared_norms(a), _squared_norms(b))


def assignment(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The optimal assignment of the rows of a square cost matrix to its columns, as
    ``scipy.optimize.linear_sum_assignment`` gives it (rows 0..m-1 and their columns).

    When every row's smallest cost is strictly below its second smallest and the rows' smallest
    lie in distinct columns, that is the one optimal assignment (any other takes some row off its
    own strict minimum, and no total is below the sum of the row minima), found without the
    Hungarian method; otherwise (ties, a column wanted twice, a cost that is not finite) the
    Hungarian method decides (and refuses what it refuses).
    """
    m = cost.shape[0]
    if m >= 2 and cost.shape == (m, m):
        cols = np.argmin(cost, axis=1)
        if np.bincount(cols, minlength=m).max() == 1 and np.isfinite(cost).all():
            two = np.partition(cost, 1, axis=1)
            if np.all(two[:, 0] < two[:, 1]):
                return np.arange(m), cols
    from scipy.optimize import linear_sum_assignment

    return linear_sum_assignment(cost)


def _squared_norms(a: np.ndarray) -> np.ndarray:
    """|a_j|^2 of every column (of every row's shapes for a 3-D stack), summed over the rows in order."""
    return np.sum(np.abs(a) ** 2, axis=-2)


def _mac(a: np.ndarray, b: np.ndarray, na: np.ndarray, nb: np.ndarray) -> np.ndarray:
    """:func:`mac_matrix` of complex ``a``, ``b`` with their columns' squared norms ``na``, ``nb``."""
    cross = np.abs(a.conj().T @ b) ** 2
    norms = np.outer(na, nb)
    if na.size and nb.size and na.min() > 0.0 and nb.min() > 0.0:
        cross /= norms  # no zero shape: the plain quotient
        return cross
    return np.divide(cross, norms, out=np.zeros_like(cross), where=norms > 0.0)


def track_modes(eigenvalues: np.ndarray, shapes: np.ndarray | None = None,
                speeds: Sequence[float] | None = None) -> np.ndarray:
    """Column order of each scan speed that makes every column follow one mode.

    Parameters
    ----------
    eigenvalues : (n_scan, m) complex ndarray
        Eigenvalues at each scan speed (1/s), in any order per row.
    shapes : (n_scan, n, m) complex ndarray, optional
        Mode shape of each eigenvalue (column ``k`` of row ``i`` belongs to
        ``eigenvalues[i, k]``), e.g. the displacement part of the right eigenvectors.
    speeds : (n_scan,) sequence of float, optional
        Scan speeds (m/s) for the extrapolation; default an even grid.

    Returns
    -------
    (n_scan, m) int ndarray
        ``order[0]`` is the identity; ``np.take_along_axis(eigenvalues, order, axis=1)`` has
        one mode per column (shapes: ``shapes[i][:, order[i]]``).

    Notes
    -----
    The cost of giving eigenvalue ``k`` of row ``i`` to branch ``j`` is
    ``|p_j - lambda_k| / (|p_j| + |lambda_k| + floor) + (1 - MAC_jk)``, with ``p_j`` the branch
    extrapolated linearly in speed from rows ``i-1`` and ``i-2``; both terms lie in [0, 1]. Where
    two real eigenvalues merge into a complex pair the assignment is genuinely ambiguous.
    """
    lam = np.asarray(eigenvalues, complex)
    if lam.ndim != 2:
        raise ValueError(f"eigenvalues must be (n_scan, m), got shape {lam.shape}")
    n_scan, m = lam.shape
    if shapes is not None:
        shapes = np.asarray(shapes, complex)
        if shapes.ndim != 3 or shapes.shape[0] != n_scan or shapes.shape[2] != m:
            raise ValueError(f"shapes must be (n_scan, n, {m}), got shape {shapes.shape}")
    V = np.arange(n_scan, dtype=float) if speeds is None else np.asarray(speeds, float)
    order = np.empty((n_scan, m), dtype=int)
    order[0] = np.arange(m)
    # each speed's column norms once (a column's norm does not depend on the order of the columns)
    norms = None if shapes is None else _squared_norms(shapes)
    for i in range(1, n_scan):
        prev = lam[i - 1, order[i - 1]]
        if i >= 2:
            ratio = (V[i] - V[i - 1]) / (V[i - 1] - V[i - 2])
            prev = prev + ratio * (prev - lam[i - 2, order[i - 2]])
        floor = 1e-9 * max(float(np.max(np.abs(lam[i]))), 1e-300)
        cost = np.abs(prev[:, None] - lam[i][None, :]) / (np.abs(prev)[:, None] + np.abs(lam[i])[None, :] + floor)
        if shapes is not None:
            prior = order[i - 1]
            cost += 1.0
            cost -= _mac(shapes[i - 1][:, prior], shapes[i], norms[i - 1][prior], norms[i])
        _, cols = assignment(cost)
        order[i] = cols
    return order


def dominant_coordinates(shape: np.ndarray, share: float = 0.5) -> list[int]:
    """Indices of the components of a mode shape within ``share`` of the largest, in order.

    Translations (m) and rotations (rad) are compared as they stand, i.e. a rotation counts as
    the displacement it makes at a lever of 1 m, the order of a wheelset's half gauge.
    """
    size = np.abs(np.asarray(shape))
    return [int(k) for k in np.flatnonzero(size >= share * size.max())]


def name_modes(speeds: np.ndarray, eigenvalues: np.ndarray, shapes: np.ndarray | None,
               coordinates: Sequence[str], crossing_speeds: Sequence[float] = (),
               crossing_eigenvalues: Sequence[complex] = ()) -> list[str]:
    """A short name for each tracked branch (column), for legends.

    Parameters
    ----------
    speeds : (n_scan,) ndarray
        Scan speeds (m/s).
    eigenvalues : (n_scan, m) complex ndarray
        Tracked eigenvalues (1/s), one branch per column (see :func:`track_modes`).
    shapes : (n_scan, n, m) complex ndarray or None
        Their mode shapes, ordered as ``coordinates``; None: names from the eigenvalues alone.
    coordinates : sequence of str
        Coordinate names (``x``, ``y``, ``psi``, ...), mapped to motions by :data:`MOTIONS`.
    crossing_speeds, crossing_eigenvalues : sequences
        Stability crossings (m/s, 1/s); the branch through each is named ``"hunting"``
        (``"divergence"`` for a real crossing).

    Returns
    -------
    list of str
        One name per column, unique (repeats get " 2", " 3", ...). A conjugate partner gets
        the name of its pair.
    """
    speeds = np.asarray(speeds, float)
    lam = np.asarray(eigenvalues, complex)
    partner = conjugate_partners(lam)
    names: list[str | None] = [None] * lam.shape[1]
    for V, z in zip(crossing_speeds, crossing_eigenvalues):
        i = int(np.argmin(np.abs(speeds - V)))
        j = int(np.argmin(np.abs(lam[i] - z)))
        if names[j] is None:
            names[j] = "hunting" if abs(complex(z).imag) > 0.0 else "divergence"
            if partner[j] >= 0:
                names[partner[j]] = names[j]
    for j in range(lam.shape[1]):
        if names[j] is None:
            column = lam[:, j]
            if shapes is not None and len(coordinates):
                dominant = dominant_coordinates(shapes[0][:, j])
                size = np.abs(shapes[0][dominant, j])
                # a vehicle mode may involve a dozen coordinates: name the two largest, count the rest
                top = sorted(dominant[k] for k in np.argsort(-size)[:_NAMED_COORDINATES])
                motion = "-".join(motion_name(coordinates[k]) for k in top)
                if len(dominant) > _NAMED_COORDINATES:
                    motion += f" +{len(dominant) - _NAMED_COORDINATES}"
            else:
                motion = "real" if column[0].imag == 0.0 else "oscillatory"
            zeta = -column[0].real / max(abs(column[0]), 1e-300)
            creep = zeta > _CREEP_ZETA and abs(column[-1]) < _CREEP_DECAY * abs(column[0])
            names[j] = f"creep-damped {motion}" if creep else motion
        if partner[j] >= 0:
            names[partner[j]] = names[j]
    # a conjugate pair is one mode: one number for both members
    groups = [min(j, int(partner[j])) if partner[j] >= 0 else j for j in range(lam.shape[1])]
    unique = dict(zip(sorted(set(groups)), _unique([names[g] for g in sorted(set(groups))])))
    return [unique[g] for g in groups]


def conjugate_partners(eigenvalues: np.ndarray, rtol: float = 1e-9) -> np.ndarray:
    """For each tracked branch, the column that is its complex conjugate at every speed, or -1.

    Parameters
    ----------
    eigenvalues : (n_scan, m) complex ndarray
        Tracked eigenvalues (1/s).
    rtol : float, optional
        Match tolerance relative to the largest |lambda| of each row.

    Returns
    -------
    (m,) int ndarray
        Real branches and branches that are real somewhere (two real modes that merge into a
        pair at higher speed) have no partner.
    """
    lam = np.asarray(eigenvalues, complex)
    tol = rtol * np.max(np.abs(lam), axis=1, keepdims=True)
    partner = np.full(lam.shape[1], -1)
    complex_everywhere = np.all(np.abs(lam.imag) > tol, axis=0)
    for j in np.flatnonzero(complex_everywhere):
        if partner[j] >= 0:
            continue
        for k in np.flatnonzero(complex_everywhere & (partner < 0)):
            if k != j and np.all(np.abs(lam[:, k] - np.conj(lam[:, j])) <= tol[:, 0] + 1e-12):
                partner[j], partner[k] = k, j
                break
    return partner


def _unique(names: list[str]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name} {seen[name]}")
    return out
