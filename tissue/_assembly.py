"""One-pass assembly of the four matrices of the drift problem (SI Eq. 27) on one pattern.

``K(f, D) = D L + Q M + k (f1 B1 + f2 B2)`` is affine in ``f`` and ``D``, so the four
matrices share one sparsity pattern: they are assembled together from scikit-fem's basis
values at the quadrature points (P1, or P2 curved or straight) and stored as four data
arrays on one CSC pattern; a matrix for a new ``(f, D)`` is a linear combination of the data
arrays, with no sparse additions.
"""

from __future__ import annotations

import numpy as np

__all__ = ["assemble_drift"]


def assemble_drift(basis) -> tuple[tuple[np.ndarray, np.ndarray, int], np.ndarray]:
    """``L, M, B1, B2`` of SI Eq. 27 in one pass over the elements.

    Element matrices from scikit-fem's basis values at the quadrature points (the same as
    ``asm`` of the four bilinear forms), summed into one CSC pattern: returns
    ``(indices, indptr, n_dofs)`` and the data ``(4, nnz)`` of ``L, M, B1, B2`` in it.
    """
    dx = basis.dx  # (n_el, n_q)
    phi = np.array([np.asarray(b[0]) for b in basis.basis])  # (n_b, n_el, n_q)
    dphi = np.array([np.asarray(b[0].grad) for b in basis.basis])  # (n_b, 2, n_el, n_q)
    # rows i (test), columns j (trial)
    Le = np.einsum("ikeq,jkeq,eq->ije", dphi, dphi, dx)
    Me = np.einsum("ieq,jeq,eq->ije", phi, phi, dx)
    B1e = -np.einsum("ieq,jeq,eq->ije", dphi[:, 0], phi, dx)
    B2e = -np.einsum("ieq,jeq,eq->ije", dphi[:, 1], phi, dx)
    dofs = basis.element_dofs  # (n_b, n_el)
    n = int(basis.N)
    rows = np.broadcast_to(dofs[:, None, :], Le.shape).ravel()
    cols = np.broadcast_to(dofs[None, :, :], Le.shape).ravel()
    key, inv = np.unique(cols.astype(np.int64) * n + rows, return_inverse=True)
    inv = inv.ravel()
    data = np.stack([np.bincount(inv, weights=e.ravel(), minlength=key.size)
                     for e in (Le, Me, B1e, B2e)])
    indices = (key % n).astype(np.int32)
    indptr = np.searchsorted(key // n, np.arange(n + 1)).astype(np.int32)
    return (indices, indptr, n), data
