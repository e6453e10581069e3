"""Starting values: a strided matrix pencil (Hua & Sarkar 1990) on a Hankel matrix.

For a sum of exponentials ``y_i = sum_k c_k z_k^i`` the Hankel matrix with
columns lagged by a stride ``s``, ``H[i, j] = y[i + j s]``, has rank equal to the
number of exponentials, and its right singular vectors are shift invariant:
``V[1:] = V[:-1] Z`` with eigenvalues ``z_k^s``. Stacking the Hankel matrices of
several channels vertically keeps the invariance, so the poles come out shared.

The stride lets a few dozen columns span about a third of the record (where the
pencil is most accurate) without an (n/3 x n/3) SVD; it is capped so that the
highest frequency carrying signal power stays below the strided Nyquist
frequency ``1 / (2 s dt)`` (see :func:`spectral_extent_hz`). Every sample still
enters the matrix (the rows step by one sample).

References
----------
Y. Hua, T. K. Sarkar, Matrix pencil method for estimating parameters of
exponentially damped/undamped sinusoids in noise, IEEE Trans. ASSP 38(5), 1990.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.lib.stride_tricks import sliding_window_view

from .basis import uniform_exponentials
from .linalg import tdot


@dataclass(frozen=True)
class PencilResult:
    """Poles from :func:`pencil_poles`.

    Attributes
    ----------
    poles : (n,) continuous-time poles [1/s] (conjugate pairs both present).
    singular_values : (n_cols,) singular values of the stacked Hankel matrix.
    stride : column lag [samples].
    n_cols : number of Hankel columns.
    nyquist_rad_s : ``pi / (stride dt)``, the highest unambiguous frequency [rad/s].
    """

    poles: np.ndarray
    singular_values: np.ndarray
    stride: int
    n_cols: int
    nyquist_rad_s: float


def spectral_extent_hz(Y: np.ndarray, dt: float, quantile: float = 0.995) -> float:
    """Frequency below which ``quantile`` of the above-noise power lies [Hz].

    The periodogram of each (weighted, mean-removed) channel is summed; the noise
    floor is the median of the upper half of the band; power more than ten times
    the floor counts as signal.
    """
    Y = np.asarray(Y, dtype=float)
    n = Y.shape[0]
    X = np.fft.rfft(Y - Y.mean(axis=0), axis=0)
    P = np.sum(np.abs(X) ** 2, axis=1)
    f = np.fft.rfftfreq(n, dt)
    floor = np.median(P[P.size // 2:]) if P.size > 8 else 0.0
    excess = np.clip(P - 10.0 * floor, 0.0, None)
    excess[0] = 0.0
    total = excess.sum()
    if total <= 0.0:
        return float(f[-1])
    k = int(np.searchsorted(np.cumsum(excess), quantile * total))
    return float(f[min(k, f.size - 1)])


def pencil_poles(Y: np.ndarray, dt: float, n_poles: int, *, n_cols: int | None = None,
                 f_max_hz: float | None = None) -> PencilResult:
    """Estimate ``n_poles`` exponential poles shared by the columns of Y.

    Parameters
    ----------
    Y : (n, C) uniformly sampled channels (weighted to comparable noise).
    dt : sample interval [s].
    n_poles : model order (number of complex exponentials, a damped mode counts 2).
    n_cols : Hankel columns (default ``max(24, 2 n_poles + 4)``).
    f_max_hz : highest signal frequency [Hz]; default from :func:`spectral_extent_hz`.
    """
    Y = np.asarray(Y, dtype=float)
    n, C = Y.shape
    if n_cols is None:
        n_cols = max(24, 2 * n_poles + 4)
    n_cols = int(min(n_cols, max(n // 3, n_poles + 2)))
    lags = n_cols - 1
    if f_max_hz is None:
        f_max_hz = spectral_extent_hz(Y, dt)
    stride_span = max(1, n // (3 * lags))
    stride_nyq = max(1, int(np.floor(1.0 / (2.0 * max(f_max_hz, 1e-9) * dt * 1.5))))
    stride = int(min(stride_span, stride_nyq))
    # Right singular vectors of the stacked Hankel matrix from its Gram matrix
    # (n_cols x n_cols): the same subspace as an SVD at a fraction of the cost.
    G = np.zeros((n_cols, n_cols))
    for c in range(C):
        Hc = sliding_window_view(Y[:, c], lags * stride + 1)[:, ::stride]
        G += tdot(Hc, Hc)
    # dsyev (QR iteration): numpy's eigh uses divide and conquer above n = 25,
    # whose threaded BLAS calls cost 100x more than the decomposition on a busy machine.
    w, U = sla.eigh(G, driver="ev", check_finite=False)
    order = np.argsort(w)[::-1]
    S = np.sqrt(np.clip(w[order], 0.0, None))
    r = int(min(n_poles, lags))
    V = U[:, order[:r]]
    Z = sla.lstsq(V[:-1], V[1:], lapack_driver="gelsy", check_finite=False)[0]
    z = np.linalg.eigvals(Z)
    z = z[np.abs(z) > 1e-300]
    poles = np.log(z.astype(complex)) / (stride * dt)
    return PencilResult(poles=poles, singular_values=S, stride=stride, n_cols=n_cols,
                        nyquist_rad_s=float(np.pi / (stride * dt)))


def pole_energies(Y: np.ndarray, dt: float, poles: np.ndarray, with_offset: bool = True) -> np.ndarray:
    """Energy of each pole's component in a joint least-squares fit of all poles.

    A conjugate pair enters as one real pair of columns (``Re``, ``Im`` of
    ``z^i``), a real pole as one column; the energy is the squared norm of the
    fitted component, summed over channels (the same value for both members of a
    pair). Used only to rank candidate poles, so long records are subsampled to
    about 1000 rows (every ``step``-th sample, i.e. the poles seen at ``step dt``;
    energies scaled back by ``step``); degenerate fits give zeros.
    """
    Y = np.asarray(Y, dtype=float)
    step = max(1, Y.shape[0] // 1000)
    Y = Y[::step]
    dt = dt * step
    n = Y.shape[0]
    poles = np.asarray(poles, dtype=complex)
    energy = np.zeros(poles.size)
    keep = np.flatnonzero(poles.imag >= 0)
    if keep.size == 0:
        return energy
    E = uniform_exponentials(poles[keep], n, dt)
    cols, owner = [], []
    for j, i in enumerate(keep):
        cols.append(E[:, j].real)
        owner.append(j)
        if poles[i].imag > 0:
            cols.append(E[:, j].imag)
            owner.append(j)
    if with_offset:
        cols.append(np.ones(n))
        owner.append(-1)
    B = np.column_stack(cols)
    if not np.all(np.isfinite(B)):
        B = np.nan_to_num(B, nan=0.0, posinf=0.0, neginf=0.0)
    G = tdot(B, B)
    G = G + 1e-10 * np.trace(G) / G.shape[0] * np.eye(G.shape[0])
    try:
        coef = np.linalg.solve(G, tdot(B, Y))
    except np.linalg.LinAlgError:
        return energy
    owner = np.asarray(owner)
    for j, i in enumerate(keep):
        sel = np.flatnonzero(owner == j)
        e = float(np.sum(coef[sel] * (G[np.ix_(sel, sel)] @ coef[sel])))
        energy[i] = e * step if np.isfinite(e) else 0.0
        if poles[i].imag > 0:
            partner = np.flatnonzero((poles.imag < 0) & (np.abs(poles - np.conj(poles[i])) < 1e-9 * abs(poles[i])))
            energy[partner] = energy[i]
    return energy


def best_damped_sinusoid(R: np.ndarray, dt: float, exclude_rad_s=(), n_best: int = 6) -> tuple[float, float]:
    """The (sigma [1/s], omega [rad/s]) whose damped cosine/sine pair explains most of R.

    A greedy start for one more mode (matching pursuit): for decay rates
    ``sigma T in {-1, 0, 1, 3, 9, 27, 81}`` the ``n_best`` largest bins of the 4x
    zero-padded periodogram of ``R e^{-sigma tau}`` (plus the half- and
    one-period bins, which a short window cannot show as peaks) are scored by the
    exact least-squares projection of every channel of R on
    ``[e^{-sigma tau} cos(omega tau), e^{-sigma tau} sin(omega tau), 1]``
    beyond the constant. Frequencies within ``pi / T`` of ``exclude_rad_s`` are skipped.
    """
    R = np.asarray(R, dtype=float)
    n = R.shape[0]
    T = n * dt
    tau = np.arange(n) * dt
    Rc = R - R.mean(axis=0)
    base = float(np.sum(Rc ** 2))
    best, arg = -np.inf, (1.0 / T, np.pi / T)
    nfft = 1 << int(np.ceil(np.log2(4 * n)))
    omega = 2 * np.pi * np.fft.rfftfreq(nfft, dt)
    guard = np.pi / T
    excl = np.asarray(list(exclude_rad_s), dtype=float)
    for x in (-1.0, 0.0, 1.0, 3.0, 9.0, 27.0, 81.0):
        sigma = x / T
        env = np.exp(-sigma * tau)
        P = np.sum(np.abs(np.fft.rfft(Rc * env[:, None], nfft, axis=0)) ** 2, axis=1)
        P[0] = 0.0
        cand = set(np.argsort(-P)[:n_best].tolist())
        cand |= {int(round(w / (omega[1] - omega[0]))) for w in (np.pi / T, 2 * np.pi / T)}
        for k in cand:
            w = float(omega[min(k, omega.size - 1)])
            if w <= 0 or (excl.size and np.min(np.abs(excl - w)) < guard):
                continue
            B = np.column_stack([env * np.cos(w * tau), env * np.sin(w * tau), np.ones(n)])
            G = tdot(B, B)
            try:
                coef = np.linalg.solve(G + 1e-12 * np.trace(G) * np.eye(3), tdot(B, R))
            except np.linalg.LinAlgError:
                continue
            explained = float(np.sum(coef * (G @ coef)))
            score = explained - (float(np.sum(R ** 2)) - base)   # beyond the constant alone
            if score > best:
                best, arg = score, (sigma, w)
    return arg
