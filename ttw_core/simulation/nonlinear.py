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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp

from ..models.base import NonlinearSystem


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
                       rtol: float, atol: float, solver: str = "LSODA") -> NonlinearRun:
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
    rtol, atol : integrator tolerances.
    solver : any ``solve_ivp`` method name.
    """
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
