"""Generalized inertia matrix ``I = N^T M N = N_d^T N_l^T M N_l N_d``.

Two evaluations:

* :func:`generalized_inertia` - the DeNOC matrix product (Saha 1999, ASME J.
  Appl. Mech. 66, sec. 3, "I = N^T M N"; Chaudhary & Saha 2009, sec. 2.3),
  evaluated block-wise as ``sum_k N_k^T M_k N_k`` over the 6-row blocks
  ``N_k`` of ``N`` so the 6n x 6n matrix ``M`` is never formed.

* :func:`generalized_inertia_composite` - Saha's recursive O(n^2) algorithm
  with composite-body inertias (Saha, "A decomposition of the manipulator
  inertia matrix", IEEE Trans. Robot. Autom. 13, 1997; Chaudhary & Saha 2009,
  sec. 2.4).  Composite mass matrix about ``C_i`` of links ``i..n``:

      Mtilde_n = M_n,   Mtilde_i = M_i + B_{i+1,i}^T Mtilde_{i+1} B_{i+1,i},

  and, for ``i >= j``,

      I_ij = I_ji = p_i^T Mtilde_i B_ij p_j.

Both return the same symmetric matrix [kg m^2 / kg m / kg, according to the
joint types of row and column].
"""

from __future__ import annotations

import numpy as np

from ._spatial import shift_matrix, shift_transpose_apply
from .decoupled_noc import natural_orthogonal_complement
from .extended_matrices import link_mass_matrices
from .twist_propagation import joint_motion_propagation_vectors


def generalized_inertia(chain, data, N=None):
    """Generalized inertia ``I = N^T M N`` (n x n) from the DeNOC matrices.

    Requires :func:`forward_kinematics` positions in ``data``. ``N``: the natural orthogonal
    complement (6n x n) of these positions if the caller has it already.
    """
    n = chain.n
    N = (natural_orthogonal_complement(chain, data) if N is None else np.asarray(N)).reshape(n, 6, n)
    Mk = link_mass_matrices(chain, data)
    return np.einsum("kai,kab,kbj->ij", N, Mk, N)


def composite_mass_matrices(chain, data):
    """Composite-body mass matrices ``Mtilde_i`` about ``C_i`` (n, 6, 6)."""
    Mk = link_mass_matrices(chain, data)
    Mt = np.array(Mk, copy=True)
    c = data.c
    for k in range(chain.n - 2, -1, -1):
        B = shift_matrix(c[k + 1] - c[k], data.dtype)
        Mt[k] += B.T @ Mt[k + 1] @ B
    return Mt


def generalized_inertia_composite(chain, data):
    """Generalized inertia by Saha's composite-body recursion, O(n^2).

    Requires :func:`forward_kinematics` positions in ``data``.
    """
    n = chain.n
    p = joint_motion_propagation_vectors(chain, data)
    Mt = composite_mass_matrices(chain, data)
    c = data.c
    I = np.zeros((n, n), dtype=data.dtype)
    for i in range(n):
        # psi = B_ij^T Mtilde_i p_i, carried down the chain to j = i, i-1, ..., 1
        psi = Mt[i] @ p[i]
        I[i, i] = p[i] @ psi
        for j in range(i - 1, -1, -1):
            psi = shift_transpose_apply(c[j + 1] - c[j], psi)
            I[i, j] = I[j, i] = psi @ p[j]
    return I
