"""The 1D pieces of :mod:`tissue._axial`: the axial grid, the SUPG weight, tridiagonal
element matrices (one per stem, shared by all section modes) and their stacking for all
modes, and the argument checks of the transport.

``P(gamma)`` (Petrov-Galerkin mass) and ``C + K(gamma)`` (advection and axial diffusion)
are tridiagonal on the axial grid; the modal system stacks ``K`` copies of them (one per
section mode, coupled only through the mode's rate ``mu``) into one tridiagonal of
``K n_ax`` unknowns, solved by LAPACK ``?gttrf``/``?gttrs`` (see :mod:`tissue._axial`).
"""

from __future__ import annotations

import numpy as np

from ._errors import TissueError, as_count, as_number

__all__ = ["axial_grid"]

_MAX_AXIAL_NODES = 10_000_000  # K n_ax complex unknowns per field: beyond this, memory


def axial_grid(S: np.ndarray, refine: int = 1) -> np.ndarray:
    """The nodes ``S`` ``(n,)`` with every interval split into ``refine`` equal parts,
    ``((n - 1) refine + 1,)``."""
    S = _as_array("S", S, 1)
    r = as_count("refine", refine, minimum=1, maximum=_MAX_AXIAL_NODES)
    if (S.size - 1) * r + 1 > _MAX_AXIAL_NODES:
        raise TissueError("refine", f"{(S.size - 1) * r + 1:,} axial nodes, above "
                                    f"{_MAX_AXIAL_NODES:,}")
    frac = np.arange(r) / r
    inner = (S[:-1, None] + np.diff(S)[:, None] * frac[None, :]).ravel()
    return np.append(inner, S[-1])


def _check(key: str, value: float, *, positive: bool = False) -> float:
    return as_number(key, value, minimum=0.0, strict=positive)


def _as_array(key: str, value, ndim: int | None = None) -> np.ndarray:
    """A finite float array, else a TissueError naming ``key``."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TissueError(key, f"must be an array of numbers, got {value!r}") from None
    if (ndim is not None and a.ndim != ndim) or not np.all(np.isfinite(a)):
        raise TissueError(key, f"must be a finite {ndim}-D array, got shape {a.shape}")
    return a


def _beta(pe: np.ndarray) -> np.ndarray:
    """``(coth Pe - 1/Pe)/2``, ``1/2`` for ``Pe = inf`` and ``Pe/6`` for small ``Pe``."""
    out = np.full(pe.shape, 0.5)
    small = pe < 1e-3
    out[small] = pe[small] / 6.0
    mid = ~small & np.isfinite(pe) & (pe < 50.0)
    out[mid] = 0.5 * (1.0 / np.tanh(pe[mid]) - 1.0 / pe[mid])
    big = np.isfinite(pe) & (pe >= 50.0)
    out[big] = 0.5 * (1.0 - 1.0 / pe[big])
    return out


class _Tri:
    """A tridiagonal matrix ``(n,)``: lower ``l[i] = T[i+1, i]``, diagonal, upper
    ``u[i] = T[i, i+1]`` (``(n - 1,)`` each)."""

    __slots__ = ("l", "d", "u")

    def __init__(self, l, d, u):
        self.l, self.d, self.u = l, d, u

    @classmethod
    def from_elements(cls, e00, e01, e10, e11):
        d = np.zeros(e00.size + 1)
        d[:-1] += e00
        d[1:] += e11
        return cls(e10.copy(), d, e01.copy())

    def rowsum(self) -> np.ndarray:
        r = self.d.copy()
        r[:-1] += self.u
        r[1:] += self.l
        return r


class _Stacked:
    """A 1D tridiagonal ``(n,)`` repeated for ``K`` modes as one flat ``(K n,)``
    tridiagonal (zero couplings between modes), so that applying it to a state ``(K, n)``
    is three contiguous 1D passes (strided 2D slices were 3x slower: measured)."""

    __slots__ = ("l", "d", "u")

    def __init__(self, T: _Tri, K: int):
        self.d = np.tile(T.d, K)
        self.l = np.tile(np.append(T.l, 0.0), K)[:-1]
        self.u = np.tile(np.append(T.u, 0.0), K)[:-1]

    def apply(self, z: np.ndarray) -> np.ndarray:
        """``T z`` for every mode (row) of ``z`` ``(K, n)``, C-contiguous."""
        zf = z.ravel()
        y = self.d * zf
        y[1:] += self.l * zf[:-1]
        y[:-1] += self.u * zf[1:]
        return y.reshape(z.shape)


def _finite_or_refuse(z: np.ndarray, p: np.ndarray, gamma: np.ndarray,
                      dt: float | None = None) -> np.ndarray:
    """``z``, or a TissueError naming the input that made it overflow."""
    if np.all(np.isfinite(z)):
        return z
    if np.abs(p).max() > 1e100:
        key, what = "profile_coeffs", f"data up to {np.abs(p).max():g}"
    elif gamma.max() > 1e100 or gamma.min() < 1e-100:
        key, what = "gamma", f"growth stretch in [{gamma.min():g}, {gamma.max():g}]"
    else:
        key, what = "dt", f"dt = {dt:g}" if dt is not None else "the steady problem"
    raise TissueError(key, f"the transport overflows ({what})")
