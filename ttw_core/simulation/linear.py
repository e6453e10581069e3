"""Linear path: exact sampled-data response of ``x' = A x + b u``.

One matrix exponential of an augmented matrix per speed gives the exact
zero-order-hold (ZOH) or first-order-hold (FOH) discretisation (Franklin,
Powell & Workman, *Digital Control of Dynamic Systems*, 3rd ed., Sect. 6.3.2;
the same construction as ``scipy.signal.cont2discrete``):

* ZOH (u constant on each sample interval)::

      expm([[A, b], [0, 0]] h) = [[Phi, G0], [0, 1]]
      x[k+1] = Phi x[k] + G0 u[k]

* FOH (u linear between samples)::

      expm([[A h, b h, 0], [0, 0, 1], [0, 0, 0]]) = [[Phi, G0, G1], ...]
      x[k+1] = Phi x[k] + (G0 - G1) u[k] + G1 u[k+1]

  written with ``xi[k] = x[k] - G1 u[k]`` as ``xi[k+1] = Phi xi[k] + (Phi G1 + G0 - G1) u[k]``.

The recursion is evaluated in blocks of m ~ sqrt(N) samples: with the powers
``Phi^0 ... Phi^m`` (by doubling) the block start states follow from ~N/m
matrix-vector steps, and every sample inside a block from one matrix product
(free part) plus, for blocks where the input is non-zero, a Toeplitz product
with the impulse response ``Phi^i b`` (forced part). There is no Python loop per
sample; a short pulse costs little more than a free decay. The
result is the recursion's own result up to rounding, not an approximation.
"""

from __future__ import annotations

import math

import numpy as np

HOLDS = ("zoh", "foh")

#: Longest block of the recursion (bounds the power table (m+1, n, n) and the per-block Toeplitz work).
MAX_BLOCK = 512


# Higham (2005), SIAM J. Matrix Anal. Appl. 26(4) 1179-1193: [13/13] Pade coefficients and the
# 1-norm bound theta_13 below which it is accurate to double precision without scaling.
_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
           129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
           40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with the [13/13] Pade approximant (Higham 2005).

    Higham's algorithm as in ``scipy.linalg.expm`` (the tests compare the two),
    always with the degree-13 approximant, written with numpy only: numpy and
    scipy each bring an OpenBLAS with its own thread pool, and on a two-core
    machine scipy's small LAPACK calls after numpy's threaded work stalled for
    milliseconds (measured 0.02 ms -> 6-8 ms per call, which alone broke the
    2 ms budget of a 10 s record).
    """
    norm = float(np.abs(M).sum(axis=0).max())
    s = max(0, int(math.ceil(math.log2(norm / _THETA13)))) if norm > _THETA13 else 0
    A = M / 2.0 ** s if s else M
    b = _PADE13
    eye = np.eye(M.shape[0])
    A2 = A @ A
    A4 = A2 @ A2
    A6 = A4 @ A2
    U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * eye)
    V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * eye
    R = np.linalg.solve(V - U, V + U)
    for _ in range(s):
        R = R @ R
    return R


def discretise(A: np.ndarray, b: np.ndarray, h: float, hold: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretisation with sample period ``h`` [s].

    Parameters
    ----------
    A : (n, n) state matrix [1/s].
    b : (n,) input column.
    h : sample period [s].
    hold : ``'zoh'`` or ``'foh'``.

    Returns
    -------
    Phi : (n, n) ``expm(A h)``.
    b_xi : (n,) input vector of the recursion ``xi[k+1] = Phi xi[k] + b_xi u[k]``.
    d : (n,) feed-through ``x[k] = xi[k] + d u[k]`` (zero for ZOH).
    """
    n = A.shape[0]
    if hold == "zoh":
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n] = A * h
        aug[:n, n] = b * h
        E = expm(aug)
        return E[:n, :n], E[:n, n].copy(), np.zeros(n)
    if hold == "foh":
        aug = np.zeros((n + 2, n + 2))
        aug[:n, :n] = A * h
        aug[:n, n] = b * h
        aug[n, n + 1] = 1.0
        E = expm(aug)
        Phi, g0, g1 = E[:n, :n], E[:n, n], E[:n, n + 1]
        return Phi, Phi @ g1 + g0 - g1, g1.copy()
    raise ValueError(f"hold must be one of {HOLDS}, got {hold!r}")


def matrix_powers(Phi: np.ndarray, m: int) -> np.ndarray:
    """``Phi^0 ... Phi^m`` as an (m + 1, n, n) array, by doubling (log2(m) batched products)."""
    n = Phi.shape[0]
    P = np.empty((m + 1, n, n))
    P[0] = np.eye(n)
    k = 1  # P[:k] is filled
    while k <= m:
        Pk = P[k - 1] @ Phi  # Phi^k
        count = min(k, m + 1 - k)
        P[k:k + count] = P[:count] @ Pk
        k += count
    return P


def propagate(Phi: np.ndarray, b_xi: np.ndarray, xi0: np.ndarray, u: np.ndarray,
              block: int | None = None) -> np.ndarray:
    """All states of ``xi[k+1] = Phi xi[k] + b_xi u[k]``, ``xi[0] = xi0``.

    Parameters
    ----------
    Phi : (n, n); b_xi : (n,); xi0 : (n,); u : (N,) input samples.
    block : block length m. Default: ~sqrt(N) (at most :data:`MAX_BLOCK`), shorter
        when the input is non-zero on a large fraction f of the samples
        (~64/sqrt(f), at least 16), balancing the ~N/m loop steps against the
        ~f N m n multiply-adds of the forced part.

    Returns
    -------
    (n, N) array, column k is ``xi[k]``.
    """
    N = u.size
    n = Phi.shape[0]
    if block is None:
        block = int(math.ceil(math.sqrt(N)))
        frac = np.count_nonzero(u) / N
        if frac > 0:
            block = min(block, max(16, int(math.ceil(64.0 / math.sqrt(frac)))))
    m = max(1, min(N, MAX_BLOCK, block))
    nb = -(-N // m)
    U = np.zeros(nb * m)
    U[:N] = u
    U = U.reshape(nb, m)
    P = matrix_powers(Phi, m)                            # (m+1, n, n)
    Q = P[:m] @ b_xi                                     # (m, n): Q[i] = Phi^i b_xi
    carry = U @ Q[::-1]                                  # (nb, n): forced part of each block's end state
    Z = np.empty((nb, n))                                # block start states
    z = np.asarray(xi0, dtype=float)
    Pm = P[m]
    # For records of ~1e4 samples every product below is a stack of small products that
    # OpenBLAS runs on one thread (no thread wake-up costs on the hot path).
    with np.errstate(over="ignore", invalid="ignore"):
        for j in range(nb):
            Z[j] = z
            z = Pm @ z + carry[j]
        # Free part: X[s, j, i] = (Phi^i Z[j])[s].
        X = Z @ np.ascontiguousarray(P[:m].transpose(1, 2, 0))          # (n, nb, m)
        active = np.flatnonzero(np.any(U != 0.0, axis=1))
        if active.size:
            # Forced part inside a block: sum_{j<i} Q[i-1-j] u[j] = (Q.T @ W)[:, i], with the
            # Toeplitz matrix W[j, i] = u[i-1-j] (zero for i <= j), a strided view of the padded input.
            padded = np.concatenate([np.zeros((active.size, m)), U[active]], axis=1)
            W = np.lib.stride_tricks.sliding_window_view(padded, m, axis=1)[:, m - 1::-1, :]
            X[:, active, :] += (Q.T @ W).transpose(1, 0, 2)
    return X.reshape(n, nb * m)[:, :N]


def simulate_linear(A: np.ndarray, b: np.ndarray, x0: np.ndarray, u: np.ndarray, h: float,
                    hold: str) -> np.ndarray:
    """Exact sampled response of ``x' = A x + b u`` to the held samples ``u``.

    Parameters
    ----------
    A : (n, n) [1/s]; b : (n,); x0 : (n,) state at the first sample; u : (N,)
    input samples; h : sample period [s]; hold : ``'zoh'`` | ``'foh'``.

    Returns
    -------
    (n, N) states at the sample instants.
    """
    Phi, b_xi, d = discretise(A, b, h, hold)
    xi = propagate(Phi, b_xi, x0 - d * u[0], u)
    if hold == "foh":
        on = np.flatnonzero(u)
        xi[:, on] += d[:, None] * u[on]
    return xi
