"""Nonlinear path: ``scipy.integrate.solve_ivp`` on a model's :class:`NonlinearSystem`.

The input is the same as on the linear path: the torque samples held between
sample instants (ZOH: constant, FOH: linear), so the two paths differ by the
model alone. The run is split where the held input has kinks or jumps that
matter: around the non-zero part of the input (FOH) or at every change of value
(ZOH), and the zero-input stretches are integrated with ``u = 0``. (ZOH of a
series that changes at every sample therefore costs one ``solve_ivp`` call per
sample: use FOH for long sampled series.)

A terminal event stops the run when ``|roll|`` reaches ``roll_limit_rad``
(capsize); a failing integrator stops it too. Both are reported, with what was
computed up to then.

Default integrator: LSODA (switches between Adams and BDF). The exact tyre-lag
states make the equations stiff (time constants sigma/V ~ 1.4 ms at 65 km/h),
where the explicit Runge-Kutta methods need ~10x more right-hand-side calls.

Linear-split integrator. A system that carries its exact linearisation at the
operating point (``system.linear_split = (A, B)``, e.g. the 16-DOF multibody
model, whose tyre, suspension and lever roots reach -9e5 1/s and whose
right-hand side costs ~0.25 ms in interpreted code) is integrated by
:func:`simulate_split` instead: ``x = x_lin + y``, where ``x_lin`` is the exact
sampled response of ``x' = A x + B u`` (the linear path, :mod:`.linear`) and
``y' = A y + r(x)`` carries the nonlinear remainder ``r(x) = f(x, u) - A x - B u``.
The remainder is evaluated once per coarse step of ``H = K h`` (``K`` a power of
two up to :data:`SPLIT_MAX_COARSE_SAMPLES` samples, chosen step by step) and
taken as the quadratic in time through the last two nodes and the new one across
it (exponential Adams-Moulton of third order, predictor-corrector in PEC form: the
predictor extrapolates the previous step's quadratic, exponential Adams-Bashforth of
the same order: the exponential multistep methods of Hochbruck & Ostermann, Acta
Numerica 19 (2010) 209-286); the stiff linear part is integrated
exactly, so the step is limited by how fast the remainder changes, not by the
stiff roots. The samples inside a coarse step follow from the same exact
propagators. Error control: the corrector's change of the node state divided by
:data:`MILNE`, scaled by ``atol + rtol`` times the largest ``|x|`` of the state
so far, in the RMS norm over the states (solve_ivp's norm; default rtol
:data:`SPLIT_RTOL`); a step where it
exceeds 1 is repeated with half the coarse step, down to one sample, from where
``solve_ivp`` (LSODA) finishes the run. The tests and the README compare it with
LSODA and Radau at rtol 1e-9 to 1e-10 (an explicit reference such as DOP853
cannot run these equations: the lever root limits its step to ~4 us).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp

from ..models.base import NonlinearSystem
from .linear import discretise, expm, propagate

#: Longest coarse step of the linear-split integrator, in samples (64 ms at 1 kHz).
SPLIT_MAX_COARSE_SAMPLES = 64
#: Milne's device: the local error of the corrected step is about the corrector's change / MILNE.
#: For slow states (e^{As} ~ 1 over the step) with equal steps, the remainder's quadratic
#: extrapolation errs by r3/6 s (s+H) (s+2H) and its interpolation by r3/6 s (s+H) (s-H)
#: (r3 = d^3 r / dt^3); integrated over [0, H]: 9/4 and -1/4 (times r3 H^4 / 6), so the
#: corrector's error is 1/4 / (9/4 + 1/4) = 1/10 of the difference.
MILNE = 10.0
#: Default relative tolerances (``rtol=None``): solve_ivp's, and the linear-split integrator's. The
#: split integrator scales its error by each state's largest |x| of the run (solve_ivp by the
#: current |x|), and at 1e-4 its outputs (delta, phi, lever) are closer to Radau at rtol 1e-10 than
#: LSODA's at 1e-6 (20 N m pulse at 65 km/h, 10 s: 4e-7 against 2e-6 of their peaks, every state
#: within 2e-3 of its peak; bench/bench_simulation.py --accuracy).
SOLVE_IVP_RTOL = 1e-6
SPLIT_RTOL = 1e-4


@dataclass(frozen=True, eq=False)
class NonlinearRun:
    """States on the sample grid up to the end or the termination of the run.

    ``x`` is (n, K) at ``time_s[:K]`` (K = ``n_samples``). When the run stopped
    early, ``kind`` is ``'capsize'`` or ``'failure'``, ``stop_time_s`` says when
    and ``message`` (failures) why.
    """

    x: np.ndarray
    n_samples: int
    stop_time_s: float | None = None
    kind: str | None = None
    message: str | None = None


def _segments(u: np.ndarray, hold: str) -> list[tuple[int, int, bool]]:
    """Sample-index ranges ``(i0, i1, forced)`` covering the grid; ``forced`` False where the held input is 0."""
    N = u.size
    nz = np.flatnonzero(u)
    if nz.size == 0:
        return [(0, N - 1, False)]
    if hold == "foh":
        a, b = max(int(nz[0]) - 1, 0), min(int(nz[-1]) + 1, N - 1)
        cuts = [(0, a, False), (a, b, True), (b, N - 1, False)]
    else:  # zoh: constant on [t_k, t_k+1); a new segment wherever the value changes
        edges = [0, *(np.flatnonzero(np.diff(u)) + 1).tolist(), N - 1]
        cuts = [(i0, i1, bool(u[i0] != 0.0)) for i0, i1 in zip(edges[:-1], edges[1:])]
    return [c for c in cuts if c[1] > c[0]]


def _zero(t: float) -> float:
    return 0.0


def _held_input(time_s: np.ndarray, u: np.ndarray, hold: str, i0: int, i1: int) -> Callable[[float], float]:
    """Scalar held input on ``[time_s[i0], time_s[i1]]``."""
    if hold == "zoh":
        value = float(u[i0])
        return lambda t: value
    t0 = float(time_s[0])
    rate = 1.0 / float(time_s[1] - time_s[0])
    vals = u.tolist()
    lo, hi = i0, i1 - 1

    def foh(t: float) -> float:
        k = min(max(int(math.floor((t - t0) * rate)), lo), hi)
        frac = (t - t0) * rate - k
        return vals[k] + (vals[k + 1] - vals[k]) * frac

    return foh


def simulate_nonlinear(system: NonlinearSystem, time_s: np.ndarray, u: np.ndarray, x0: np.ndarray, *,
                       hold: str, input_index: int, roll_index: int | None,
                       roll_fn: Callable[[np.ndarray], float] | None, roll_limit_rad: float,
                       rtol: float | None, atol: float, solver: str = "LSODA") -> NonlinearRun:
    """Integrate ``system`` over the grid with the held samples ``u``.

    Parameters
    ----------
    system : the model's nonlinear system at one speed.
    time_s : (N,) sample instants [s], evenly spaced.
    u : (N,) steering-torque samples [N m].
    x0 : (n,) state at ``time_s[0]``.
    hold : ``'zoh'`` | ``'foh'`` (how u is read between samples).
    input_index : position of the steering torque in the system's input vector.
    roll_index : index of the roll angle in the state (or None, then ``roll_fn(x)`` is used).
    roll_limit_rad : |roll| at which the run stops (inf: never).
    rtol, atol : integrator tolerances (rtol None: :data:`SPLIT_RTOL` for the linear-split integrator,
        :data:`SOLVE_IVP_RTOL` for solve_ivp).
    solver : any ``solve_ivp`` method name.
    """
    split = getattr(system, "linear_split", None)
    if split is not None and time_s.size > 2:
        run = simulate_split(system, split[0], split[1], time_s, u, x0, hold=hold, input_index=input_index,
                             roll_index=roll_index, roll_limit_rad=roll_limit_rad,
                             rtol=SPLIT_RTOL if rtol is None else rtol, atol=atol,
                             handover_rtol=SOLVE_IVP_RTOL if rtol is None else rtol)
        if run is not None:
            return run
    if rtol is None:
        rtol = SOLVE_IVP_RTOL
    n = x0.size
    N = time_s.size
    m_in = len(system.input_names)
    ubuf = np.zeros(m_in)
    X = np.empty((n, N))
    X[:, 0] = x0
    x = np.array(x0, dtype=float)

    events = None
    if math.isfinite(roll_limit_rad):
        lim2 = roll_limit_rad * roll_limit_rad
        if roll_index is not None:
            def capsize(t, y):
                return lim2 - y[roll_index] * y[roll_index]
        else:
            def capsize(t, y):
                r = roll_fn(y)
                return lim2 - r * r
        capsize.terminal = True
        capsize.direction = -1
        events = [capsize]

    for i0, i1, forced in _segments(u, hold):
        uf = _held_input(time_s, u, hold, i0, i1) if forced else _zero

        def fun(t, y, _uf=uf):
            ubuf[input_index] = _uf(t)
            return system.rhs(t, y, ubuf)

        jac = None
        if system.jacobian is not None:
            def jac(t, y, _uf=uf):
                ubuf[input_index] = _uf(t)
                return system.jacobian(t, y, ubuf)

        sol = solve_ivp(fun, (float(time_s[i0]), float(time_s[i1])), x, method=solver,
                        t_eval=time_s[i0:i1 + 1], events=events, rtol=rtol, atol=atol, jac=jac)
        k = sol.t.size
        finite = np.isfinite(sol.y).all(axis=0)
        if not finite.all():  # an integrator may "succeed" on a NaN right-hand side
            j = int(np.argmin(finite))
            X[:, i0 + 1:i0 + j] = sol.y[:, 1:j]
            return NonlinearRun(X[:, :i0 + j], i0 + j, float(sol.t[j]), "failure",
                                "the state is no longer finite")
        if k > 1:
            X[:, i0 + 1:i0 + k] = sol.y[:, 1:]
        if sol.status == 1 and sol.t_events and sol.t_events[0].size:
            return NonlinearRun(X[:, :i0 + k], i0 + k, float(sol.t_events[0][0]), "capsize", None)
        if sol.status != 0:
            t_fail = float(sol.t[-1]) if k else float(time_s[i0])
            return NonlinearRun(X[:, :i0 + max(k, 1)], i0 + max(k, 1), t_fail, "failure", str(sol.message))
        x = sol.y[:, -1].copy()
    return NonlinearRun(X, N, None, None, None)



def _split_propagators(A: np.ndarray, h: float, kmax: int) -> np.ndarray:
    """``P[j-1] = [E_j, F1_j, F2_j, F3_j]`` (kmax, n, 4n) at t = j h, j = 1..kmax.

    ``exp(t [[A, I, 0, 0], [0, 0, I, 0], [0, 0, 0, I], [0, 0, 0, 0]])`` has the top block row
    ``[E(t), F1(t), F2(t), F3(t)]`` with ``E = e^{At}`` and ``F_k(t) = int_0^t e^{A(t-s)} s^(k-1)/(k-1)! ds``
    (Van Loan's block-triangular exponential): the response of ``y' = A y + r(s)`` to
    ``r = r0 + a s + b s^2`` over ``[0, t]`` is ``E y0 + F1 r0 + F2 a + 2 F3 b``.
    """
    n = A.shape[0]
    M = np.zeros((4 * n, 4 * n))
    M[:n, :n] = A * h
    eye = np.eye(n) * h
    M[:n, n:2 * n] = eye
    M[n:2 * n, 2 * n:3 * n] = eye
    M[2 * n:3 * n, 3 * n:] = eye
    Phi = expm(M)
    P = np.empty((kmax, n, 4 * n))
    P[0] = Phi[:n]
    for j in range(1, kmax):                             # top rows only: Phi^(j+1)[:n] = Phi^j[:n] Phi
        P[j] = P[j - 1] @ Phi
    return P


def simulate_split(system: NonlinearSystem, A: np.ndarray, B: np.ndarray, time_s: np.ndarray, u: np.ndarray,
                   x0: np.ndarray, *, hold: str, input_index: int, roll_index: int | None, roll_limit_rad: float,
                   rtol: float, atol: float, max_coarse_samples: int = SPLIT_MAX_COARSE_SAMPLES,
                   first_coarse_samples: int = 1, handover_rtol: float | None = None) -> NonlinearRun | None:
    """The linear-split integration of ``system`` (module docstring); None if the error control fails.

    Third order: across a coarse step of K samples (``H = K h``, K a power of two up to
    ``max_coarse_samples``) the remainder is the quadratic through the last two nodes and the new
    one (an exponential Adams-Moulton step; the first step, without a history, takes it linear);
    the predictor extrapolates the previous step's quadratic (exponential Adams-Bashforth of the
    same order), and the corrector's change of the node state over :data:`MILNE` is the error
    estimate, scaled per state by ``atol + rtol * s_i`` with ``s_i`` the largest |x_i| so far (of
    the run and of its linear part over the whole record), in the RMS norm over the states. A step
    above 1 is repeated with half of K; K is doubled after a step below 1/16 (the local error
    scales with H^4). From a step rejected at K = 1 on (strong nonlinearity: saturating tyres with
    a locked lever, a capsize towards 1 rad) the run is finished by solve_ivp (LSODA); a
    non-finite estimate returns None (the caller then runs solve_ivp from the start).

    Parameters
    ----------
    A : (n, n) [1/s], B : (n, m) the exact linearisation ``x' = A x + B w`` of ``system.rhs``.
    handover_rtol : solve_ivp's rtol where it takes over (None: ``rtol``).
    Other parameters as :func:`simulate_nonlinear` (the roll is read from ``system.outputs`` when
    ``roll_index`` is None).
    """
    N = time_s.size
    n = x0.size
    h = float(time_s[1] - time_s[0])
    m_in = len(system.input_names)
    kmax = 1 << max(0, int(max_coarse_samples).bit_length() - 1)     # a power of two
    b_in = B[:, input_index]
    Phi, b_xi, d = discretise(A, b_in, h, hold)
    with np.errstate(over="ignore", invalid="ignore"):
        Xl = propagate(Phi, b_xi, np.asarray(x0, float) - d * u[0], u) + d[:, None] * u[None, :]
    P = _split_propagators(A, h, kmax)                   # (kmax, n, 4n)
    w = np.zeros(m_in)
    rhs = system.rhs
    t0 = float(time_s[0])
    uu = u.tolist()

    def remainder(k: int, x: np.ndarray) -> np.ndarray:
        w[input_index] = uu[k]
        return rhs(t0 + k * h, x, w) - A @ x - B @ w

    X = np.empty((n, N))
    X[:, 0] = x0
    scale = np.max(np.abs(Xl), axis=1)
    scale = np.where(np.isfinite(scale), scale, 0.0)
    y = np.zeros(n)
    r_n = remainder(0, Xl[:, 0])
    # the last accepted step's quadratic about the current node: r(s) = r_n + a_n s + b_n s^2
    a_n = np.zeros(n)
    b_n = np.zeros(n)
    r_prev = None                                        # r at the node before (None: no history yet)
    H_prev = 0.0
    lim = roll_limit_rad
    k0 = 0
    K = max(1, min(kmax, int(first_coarse_samples)))
    with np.errstate(over="ignore", invalid="ignore"):
        while k0 < N - 1:
            K = min(K, N - 1 - k0)
            H = K * h
            Pk = P[K - 1]
            k1 = k0 + K
            y_p = Pk @ np.concatenate([y, r_n, a_n, 2.0 * b_n])
            x_p = Xl[:, k1] + y_p
            if not np.isfinite(x_p).all() or (roll_index is not None and abs(x_p[roll_index]) > lim):
                a, b = a_n, b_n                          # the samples below find where exactly
                est = 0.0
            else:
                r_c = remainder(k1, x_p)
                d1 = (r_c - r_n) / H
                if r_prev is None:                       # first step: linear
                    a, b = d1, np.zeros(n)
                else:
                    b = (d1 - (r_n - r_prev) / H_prev) / (H + H_prev)
                    a = d1 - b * H
                corr = Pk[:, 2 * n:] @ np.concatenate([a - a_n, 2.0 * (b - b_n)])
                e = corr / (atol + rtol * np.maximum(scale, np.abs(x_p)))
                est = math.sqrt(float(e @ e) / n) / MILNE        # RMS norm, as solve_ivp's
                if not math.isfinite(est):
                    return None
                if est > 1.0 and K > 1:
                    K //= 2
                    continue
                if est > 1.0:                    # one sample is still too long: solve_ivp from here on
                    return _hand_over(system, time_s, u, X, k0, hold, input_index, roll_index, roll_limit_rad,
                                      rtol if handover_rtol is None else handover_rtol, atol)
            # the samples of this step: E_j y + F1_j r_n + F2_j a + 2 F3_j b, j = 1..K
            Z = np.concatenate([y, r_n, a, 2.0 * b])
            X[:, k0 + 1:k1 + 1] = Xl[:, k0 + 1:k1 + 1] + (P[:K] @ Z).T
            seg = X[:, k0 + 1:k1 + 1]
            roll = seg[roll_index] if roll_index is not None else \
                np.asarray(system.outputs(seg)["roll_angle"], float).reshape(-1)
            mag = np.abs(seg).max(axis=1)                # NaN where a state is not finite
            if not (np.isfinite(mag).all() and float(np.abs(roll).max()) <= lim):
                bad = ~np.isfinite(seg).all(axis=0)
                over = np.abs(roll) > lim
                j_over = int(np.argmax(over)) if over.any() else K
                j_bad = int(np.argmax(bad)) if bad.any() else K
                if j_over <= j_bad:
                    k = k0 + 1 + j_over
                    prev = X[roll_index, k - 1] if roll_index is not None else \
                        float(np.asarray(system.outputs(X[:, k - 1:k])["roll_angle"]).ravel()[0])
                    r0_, r1_ = abs(prev), abs(roll[j_over])
                    t_cross = float(time_s[k - 1] + (lim - r0_) / (r1_ - r0_) * h)
                    return NonlinearRun(X[:, :k], k, t_cross, "capsize", None)
                k = k0 + 1 + j_bad
                return NonlinearRun(X[:, :k], k, float(time_s[k]), "failure", "the state is no longer finite")
            scale = np.maximum(scale, mag)
            y = seg[:, -1] - Xl[:, k1]
            r_prev, r_n = r_n, r_n + a * H + b * (H * H)       # = r_c (the extrapolation where not corrected)
            a_n, b_n = a + 2.0 * b * H, b                      # the same quadratic about the new node
            H_prev = H
            k0 = k1
            if est < 0.0625 and 2 * K <= kmax:
                K *= 2
    return NonlinearRun(X, N, None, None, None)



def _hand_over(system: NonlinearSystem, time_s: np.ndarray, u: np.ndarray, X: np.ndarray, k0: int, hold: str,
               input_index: int, roll_index: int | None, roll_limit_rad: float, rtol: float,
               atol: float) -> NonlinearRun:
    """The run from sample k0 on by solve_ivp (LSODA), joined to the samples before it."""
    import dataclasses

    plain = dataclasses.replace(system, linear_split=None)

    def roll_fn(x):
        return float(np.asarray(plain.outputs(x[:, None])["roll_angle"]).ravel()[0])

    rest = simulate_nonlinear(plain, time_s[k0:], u[k0:], X[:, k0].copy(), hold=hold, input_index=input_index,
                              roll_index=roll_index, roll_fn=roll_fn, roll_limit_rad=roll_limit_rad,
                              rtol=rtol, atol=atol)
    k = k0 + rest.n_samples
    X[:, k0:k] = rest.x
    return NonlinearRun(X[:, :k], k, rest.stop_time_s, rest.kind, rest.message)
