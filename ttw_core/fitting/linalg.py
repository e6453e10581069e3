"""Tall-skinny products kept single-threaded, and a least-squares solve without LAPACK QR.

OpenBLAS starts threads for products above a size threshold (about 2.6e5
multiply-adds for GEMM, 9.2e3 elements for GEMV). For the (n x p), p <= ~20,
matrices of the Eq. 9 fit the start-up costs more than the arithmetic, and on a
loaded two-core machine a threaded QR of a (5000 x 7) matrix took 5 ms instead of
0.15 ms. Splitting the rows into chunks keeps every call below the threshold;
the least-squares solves use normal equations on column-scaled Gram matrices
(p x p), whose conditioning is checked. Symmetric eigenproblems use LAPACK
dsyev: numpy's eigh switches to divide and conquer above n = 25, and its
threaded BLAS calls made a (26 x 26) decomposition take 11 ms instead of 0.2 ms.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

_MAX_WORK = 200_000


def tdot(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A.T @ B`` for tall A (n, p) and B (n, q), accumulated over row chunks."""
    n = A.shape[0]
    work = max(1, A.shape[1] * (B.shape[1] if B.ndim == 2 else 1))
    chunk = max(256, _MAX_WORK // work)
    if n <= chunk:
        return A.T @ B
    out = A[:chunk].T @ B[:chunk]
    for a in range(chunk, n, chunk):
        out = out + A[a:a + chunk].T @ B[a:a + chunk]
    return out


def dot(A: np.ndarray, W: np.ndarray) -> np.ndarray:
    """``A @ W`` for tall A (n, p) and small W (p, q), computed over row chunks."""
    n = A.shape[0]
    work = max(1, A.shape[1] * (W.shape[1] if W.ndim == 2 else 1))
    chunk = max(256, _MAX_WORK // work)
    if n <= chunk:
        return A @ W
    out = np.empty((n,) + W.shape[1:], dtype=np.result_type(A, W))
    for a in range(0, n, chunk):
        out[a:a + chunk] = A[a:a + chunk] @ W
    return out


class GramSolver:
    """Solves ``(Phi^T Phi) X = B`` for a tall Phi via its column-scaled Gram matrix.

    ``ok`` is False when Phi is numerically rank deficient (condition number of
    the scaled Gram matrix above ``max_cond``). The symmetric eigendecomposition
    that checks the condition also gives the scaled inverse, so each :meth:`solve`
    is one (p x p) product: a fit solves with the same basis two to five times, and
    a Cholesky factor's two triangular solves per call cost more in call overhead
    than in arithmetic at p <= ~20 (fit_log 8 % faster, measured 2026-12-15).
    """

    def __init__(self, Phi: np.ndarray, max_cond: float = 1e12):
        G = tdot(Phi, Phi)
        d = np.sqrt(np.diag(G))
        self.ok = bool(np.all(np.isfinite(d)) and np.all(d > 0))
        if not self.ok:
            return
        Gs = G / np.outer(d, d)
        w, V = sla.eigh(Gs, driver="ev", check_finite=False)
        if not (w[0] > 0 and w[-1] / w[0] < max_cond):
            self.ok = False
            return
        self.d = d
        self._inv_scaled = (V / w) @ V.T          # Gs^-1; the column scales stay apart (their product may overflow)

    def solve(self, B: np.ndarray) -> np.ndarray:
        """``(Phi^T Phi)^-1 B`` for B (p, q) or (p,)."""
        d = self.d[:, None] if B.ndim == 2 else self.d
        return (self._inv_scaled @ (B / d)) / d


def se_of(var: float) -> float:
    """Standard error from a variance: ``sqrt(var)``, inf when the variance is not finite or negative."""
    return float(np.sqrt(var)) if np.isfinite(var) and var >= 0 else float("inf")


def quad_form(g: np.ndarray, cov: np.ndarray) -> float:
    """``g^T cov g`` (delta-method variance), inf when ``cov`` holds a non-finite entry."""
    if not np.all(np.isfinite(cov)):
        return float("inf")
    return float(g @ cov @ g)
