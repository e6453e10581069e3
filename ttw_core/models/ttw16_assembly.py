"""Run-time assembly of a generated multibody system (Kane's equations from tools/derive_ttw16.py)
with its tyres and force elements: the linear state matrices (batched over speed, from the analytic
derivatives at straight running) and the nonlinear right-hand side.

The generated module gives, per assembly, the mass matrix ``M(q)``, the forcing ``f(q, u)``
(inertial velocity terms and gravity), the load map ``W(q) = d f / d L`` of the tyre loads
``L = (Fx, Fy, Fz, Mz)`` of each wheel and the tyre kinematics (sin camber, crown-centre height
and rate, lateral / longitudinal / forward contact velocity). This module adds

* the tyres (Amati 2011 Sect. 3.2): vertical load from the radial spring-damper between the
  crown centre and the ground (Eq. 2; on the round profile the line from the crown centre to the
  contact is vertical, so Eq. 3 gives Fz = Fr), side force and aligning torque from
  Magic-Formula curves whose slopes are the per-load coefficients (Fig. 7; ``TyreShape``),
  camber from the wheel's own geometry and slip from the contact velocity (Appendix 1, Eq. A9),
  first-order relaxation (Eq. A10, length sigma, lag time sigma / V), contact-point migration
  (Eq. 4: the forces act at the migrated contact point of the toroidal profile), and a linear
  longitudinal slip force that ties each wheel's spin to the ground;
* linear force elements (springs, dampers, preloads, the steering torque) given as generalised
  forces ``Q = Q0 + Kq q + Cu du + Bu w`` on the speeds' equations.

States: ``x = (q, du, alphabar)`` with q every coordinate (``y`` the lateral displacement in the
yawing frame, whose rate is the speed ``v``; the wheel spin angles relative to steady rolling),
du the speeds relative to straight running (spins relative to V / R0), and the lagged slips of
the tyres with sigma > 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _ttw16_generated as gen


@dataclass(frozen=True)
class TyreSet:
    """Per-wheel tyre data (arrays of shape (nw,)) [SI]; ``shape`` None: linear characteristics."""

    Fz0_N: np.ndarray
    radial_stiffness_N_per_m: np.ndarray
    radial_damping_Ns_per_m: np.ndarray
    crown_radius_m: np.ndarray
    c_alpha_per_load: np.ndarray
    c_gamma_per_load: np.ndarray
    c_mz_per_load_m: np.ndarray
    c_kappa_per_load: np.ndarray
    relaxation_length_m: np.ndarray
    shape: object | None = None

    @property
    def pen0_m(self) -> np.ndarray:
        return self.Fz0_N / self.radial_stiffness_N_per_m


@dataclass(frozen=True)
class Elements:
    """Linear generalised forces on the speeds' equations (nu rows; q columns over all coordinates)."""

    Q0: np.ndarray
    Kq: np.ndarray
    Cu: np.ndarray
    Bu: np.ndarray


def _mf(D, C, B, x):
    return D * np.sin(C * np.arctan(B * x))


def _mf_slope(D, C, B, x):
    return D * np.cos(C * np.arctan(B * x)) * C * B / (1.0 + (B * x) ** 2)


#: ``TTW_NUMBA=1``: compile the generated ``<variant>_rhs_terms`` with numba (optional; ``pip install
#: numba``), cached on disk. Off by default: the first compilation of ``ttw_rhs_terms`` costs ~13 s of
#: CPU (35 s on a loaded two-core machine), once per numba cache; a call then costs ~8 us instead of
#: ~180 us (bench/bench_simulation.py). The results equal the interpreted code's (tested to 1e-12).
NUMBA_ENV = "TTW_NUMBA"
_COMPILED: dict = {}


def compiled_rhs_terms(variant: str, *, force: bool = False):
    """The numba-compiled ``<variant>_rhs_terms`` with the interpreted one's call signature (lists or
    arrays in, ``(M, f, W, kin)`` out), or None when ``TTW_NUMBA`` is not ``1`` (and not ``force``)
    or numba is not installed."""
    import os

    if not (force or os.environ.get(NUMBA_ENV, "") == "1"):
        return None
    if variant not in _COMPILED:
        try:
            import numba
        except ImportError:
            return None
        jit = numba.njit(cache=True)(getattr(gen, f"{variant}_rhs_terms"))
        asarray = np.asarray

        def terms(q, u, p, consts, _jit=jit):
            M, f, W, kin = _jit(asarray(q, dtype=float), asarray(u, dtype=float), asarray(p, dtype=float),
                                tuple(consts))
            return M, f, W, list(kin)

        _COMPILED[variant] = terms
    return _COMPILED[variant]


@dataclass
class MultibodySystem:
    """A generated assembly (``'ttw'`` or ``'bicycle'``) with its parameters, tyres and elements.

    ``keep``: indices of the coordinates kept (a locked joint's coordinate is removed with its
    speed: a holonomic constraint q = 0 whose reaction does no work on the others).
    """

    variant: str
    params: dict
    tyres: TyreSet
    elements: Elements
    keep: np.ndarray
    rolling_radii_m: np.ndarray
    info: dict = field(init=False)

    def __post_init__(self):
        self.info = getattr(gen, f"{self.variant.upper()}_INFO")
        self._fn = {k: getattr(gen, f"{self.variant}_{k}") for k in
                    ("mass_matrix", "forcing", "load_map", "tyre_kinematics", "linear_terms")}
        self._fn_const = getattr(gen, f"{self.variant}_constants")
        self._fn_terms = compiled_rhs_terms(self.variant) or getattr(gen, f"{self.variant}_rhs_terms")
        self.nu = len(self.info["u_names"])
        self.nq = len(self.info["q_names"])        # generated coordinates (all but y and the spins)
        self.nw = len(self.info["wheel_names"])
        self.spin_idx = np.arange(self.nu - self.nw, self.nu)
        missing = [n for n in self.info["params"] if n != "V" and n not in self.params]
        if missing:
            raise ValueError(f"{self.variant}: parameters missing for the generated code: {missing}")
        self.lagged = np.flatnonzero(self.tyres.relaxation_length_m > 0)
        self._poly = self._linear_polynomials()

    # -- parameter vector ---------------------------------------------------------------------
    def pvec(self, V: float) -> np.ndarray:
        return np.array([V if n == "V" else self.params[n] for n in self.info["params"]], dtype=float)

    def u0(self, V: float) -> np.ndarray:
        u = np.zeros(self.nu)
        u[self.spin_idx] = V / self.rolling_radii_m
        return u

    def static_loads(self) -> np.ndarray:
        L = np.zeros(4 * self.nw)
        L[2::4] = self.tyres.Fz0_N
        return L

    # -- the analytic derivatives at straight running, as polynomials in V ----------------------
    def _linear_polynomials(self):
        L0 = self.static_loads()
        keys = ("M0", "f_q", "f_u", "W0", "WL_q", "kin0", "kin_q", "kin_u")
        samples = [dict(zip(keys, self._fn["linear_terms"](self.pvec(V), L0))) for V in (0.0, 1.0, 2.0)]
        poly = {}
        for k in keys:
            a0, a1, a2 = (s[k] for s in samples)
            c0, c2 = a0, 0.5 * (a2 - 2 * a1 + a0)
            poly[k] = (c0, a1 - a0 - c2, c2)
        probe = dict(zip(keys, self._fn["linear_terms"](self.pvec(3.7), L0)))
        for k in keys:
            c0, c1, c2 = poly[k]
            err = np.max(np.abs(c0 + 3.7 * c1 + 3.7 ** 2 * c2 - probe[k]))
            if err > 1e-8 * max(1.0, np.max(np.abs(probe[k]))):
                raise RuntimeError(f"{self.variant}: linear term {k} is not quadratic in V (error {err:.3g})")
        return poly

    def _term(self, k, v):
        c0, c1, c2 = self._poly[k]
        v = v[:, None, None]
        return c0[None] + v * c1[None] + v * v * c2[None]

    # -- linear model ----------------------------------------------------------------------------
    def state_matrices(self, v: np.ndarray):
        """Batched (A, B) over speeds v (s,) [m/s] for x = (q, du, alphabar) of the kept coordinates."""
        s, nu, nq, nw = v.size, self.nu, self.nq, self.nw
        T = self.tyres
        M0 = self._poly["M0"][0]
        f_q, f_u = self._term("f_q", v), self._term("f_u", v)
        WL_q, W0 = self._term("WL_q", v), self._poly["W0"][0]
        kin_q, kin_u = self._term("kin_q", v), self._term("kin_u", v)
        # kinematic rows per wheel: s, h, hd, vlat, vlong, vfwd
        r = 6 * np.arange(nw)
        inv_v = (1.0 / v)[:, None, None]
        # slips and loads as linear functions of (q_gen, du, alphabar)
        dalpha_q = -kin_q[:, r + 3, :] * inv_v
        dalpha_u = -kin_u[:, r + 3, :] * inv_v
        nl = self.lagged.size
        dL_q = np.zeros((s, 4 * nw, nq)); dL_u = np.zeros((s, 4 * nw, nu)); dL_a = np.zeros((s, 4 * nw, nl))
        Fz0 = T.Fz0_N
        for i in range(nw):
            dL_q[:, 4 * i] = -(Fz0[i] * T.c_kappa_per_load[i]) * kin_q[:, r[i] + 4] / v[:, None]
            dL_u[:, 4 * i] = -(Fz0[i] * T.c_kappa_per_load[i]) * kin_u[:, r[i] + 4] / v[:, None]
            dL_q[:, 4 * i + 1] = -Fz0[i] * T.c_gamma_per_load[i] * kin_q[:, r[i]]
            dL_u[:, 4 * i + 1] = -Fz0[i] * T.c_gamma_per_load[i] * kin_u[:, r[i]]
            dL_q[:, 4 * i + 2] = -T.radial_stiffness_N_per_m[i] * kin_q[:, r[i] + 1] - T.radial_damping_Ns_per_m[i] * kin_q[:, r[i] + 2]
            dL_u[:, 4 * i + 2] = -T.radial_stiffness_N_per_m[i] * kin_u[:, r[i] + 1] - T.radial_damping_Ns_per_m[i] * kin_u[:, r[i] + 2]
            ca, cm = Fz0[i] * T.c_alpha_per_load[i], -Fz0[i] * T.c_mz_per_load_m[i]
            if i in self.lagged:
                j = int(np.flatnonzero(self.lagged == i)[0])
                dL_a[:, 4 * i + 1, j] = ca
                dL_a[:, 4 * i + 3, j] = cm
            else:                                     # no relaxation: the slip acts directly
                dL_q[:, 4 * i + 1] += ca * dalpha_q[:, i]
                dL_u[:, 4 * i + 1] += ca * dalpha_u[:, i]
                dL_q[:, 4 * i + 3] += cm * dalpha_q[:, i]
                dL_u[:, 4 * i + 3] += cm * dalpha_u[:, i]
        E = self.elements
        gq = np.arange(1, 1 + nq)                    # generated coordinates among all coordinates
        Fq = f_q + WL_q + W0[None] @ dL_q + E.Kq[None][:, :, gq]
        Fu = f_u + W0[None] @ dL_u + E.Cu[None]
        Fa = W0[None] @ dL_a
        k = self.keep
        nk = k.size
        # a locked coordinate is a holonomic constraint q = 0: its equation (which would carry the
        # reaction) is dropped and the kept equations are solved with the kept block of M, as in rhs
        Minv = np.linalg.inv(M0[np.ix_(k, k)])
        N = 2 * nk + nl
        A = np.zeros((s, N, N)); B = np.zeros((s, N, E.Bu.shape[1]))
        A[:, :nk, nk:2 * nk] = np.eye(nk)
        Aq = np.zeros((s, nu, nu)); Aq[:, :, gq] = Fq
        A[:, nk:2 * nk, :nk] = Minv[None] @ Aq[:, k][:, :, k]
        A[:, nk:2 * nk, nk:2 * nk] = Minv[None] @ Fu[:, k][:, :, k]
        A[:, nk:2 * nk, 2 * nk:] = Minv[None] @ Fa[:, k]
        B[:, nk:2 * nk, :] = (Minv @ E.Bu[k])[None]
        if nl:
            sig = T.relaxation_length_m[self.lagged]
            rate = v[:, None] / sig[None]                            # (s, nl)
            Aa_q = np.zeros((s, nl, nu)); Aa_q[:, :, gq] = dalpha_q[:, self.lagged]
            A[:, 2 * nk:, :nk] = (rate[:, :, None] * Aa_q)[:, :, k]
            A[:, 2 * nk:, nk:2 * nk] = (rate[:, :, None] * dalpha_u[:, self.lagged])[:, :, k]
            jj = np.arange(nl)
            A[:, 2 * nk + jj, 2 * nk + jj] = -rate
        return A, B

    # -- nonlinear model -------------------------------------------------------------------------
    def full_vectors(self, x: np.ndarray, V: float):
        """(q_all (nu,), u (nu,), alphabar (nl,)) from a state of the kept coordinates."""
        nk, nl = self.keep.size, self.lagged.size
        q_all = np.zeros(self.nu); du = np.zeros(self.nu)
        q_all[self.keep] = x[:nk]; du[self.keep] = x[nk:2 * nk]
        return q_all, du, x[2 * nk:2 * nk + nl]

    def tyre_loads(self, kin: np.ndarray, abar: np.ndarray, V: float, saturating: bool = True):
        """Loads L (4 nw,) and slips alpha (nw,) from the kinematics and the lagged slips."""
        T = self.tyres
        k = kin.reshape(self.nw, 6)
        sgam, h, hd, vlat, vlong, vfwd = k.T
        gamma = np.arcsin(np.clip(sgam, -1.0, 1.0))
        alpha = -np.arctan2(vlat, vfwd)
        a_eff = alpha.copy()
        a_eff[self.lagged] = abar
        Fz = np.maximum(T.radial_stiffness_N_per_m * (T.pen0_m + T.crown_radius_m - h) - T.radial_damping_Ns_per_m * hd, 0.0)
        if saturating and T.shape is not None:
            ts = T.shape
            Dy, Cy = ts.side_force_peak_per_load, ts.side_force_shape
            By = T.c_alpha_per_load / (Cy * Dy)
            Dg, Cg = ts.camber_force_peak_per_load, ts.camber_force_shape
            Bg = T.c_gamma_per_load / (Cg * Dg)
            Dm, Cm = ts.aligning_peak_per_load_m, ts.aligning_shape
            Bm = T.c_mz_per_load_m / (Cm * Dm)
            fy = _mf(Dy, Cy, By, a_eff) - _mf(Dg, Cg, Bg, gamma)
            mz = -_mf(Dm, Cm, Bm, a_eff)
        else:
            fy = T.c_alpha_per_load * a_eff - T.c_gamma_per_load * gamma
            mz = -T.c_mz_per_load_m * a_eff
        fx = -T.c_kappa_per_load * vlong / V
        L = np.empty(4 * self.nw)
        L[0::4] = Fz * fx; L[1::4] = Fz * fy; L[2::4] = Fz; L[3::4] = Fz * mz
        return L, alpha

    def _scalar_tyres(self, V: float, saturating: bool):
        """``loads(kin, abar) -> (L list (4 nw), alpha list (nw))``: :meth:`tyre_loads` in Python floats.

        The same equations per wheel with ``math`` on floats: numpy's per-call overhead on arrays of
        three dominates at this size (measured in bench/bench_simulation.py).
        """
        T = self.tyres
        nw = self.nw
        kr = T.radial_stiffness_N_per_m.tolist(); cr = T.radial_damping_Ns_per_m.tolist()
        free = (T.pen0_m + T.crown_radius_m).tolist()           # Fz = kr (pen0 + rt - h) - cr hd
        fx_gain = (-T.c_kappa_per_load / V).tolist()
        slot = [-1] * nw                                          # index in abar, -1: no relaxation
        for j, i in enumerate(self.lagged.tolist()):
            slot[i] = j
        mf = saturating and T.shape is not None
        if mf:
            ts = T.shape
            Dy, Cy = float(ts.side_force_peak_per_load), float(ts.side_force_shape)
            Dg, Cg = float(ts.camber_force_peak_per_load), float(ts.camber_force_shape)
            Dm, Cm = float(ts.aligning_peak_per_load_m), float(ts.aligning_shape)
            By = (T.c_alpha_per_load / (Cy * Dy)).tolist()
            Bg = (T.c_gamma_per_load / (Cg * Dg)).tolist()
            Bm = (T.c_mz_per_load_m / (Cm * Dm)).tolist()
        else:
            ca, cg, cm = T.c_alpha_per_load.tolist(), T.c_gamma_per_load.tolist(), T.c_mz_per_load_m.tolist()
        asin, atan, atan2, sin = math.asin, math.atan, math.atan2, math.sin

        def loads(kin, abar):
            L = [0.0] * (4 * nw)
            alpha = [0.0] * nw
            for i in range(nw):
                sgam, h, hd, vlat, vlong, vfwd = kin[6 * i:6 * i + 6]
                gamma = asin(min(max(sgam, -1.0), 1.0))
                al = -atan2(vlat, vfwd)
                alpha[i] = al
                a = abar[slot[i]] if slot[i] >= 0 else al
                Fz = max(kr[i] * (free[i] - h) - cr[i] * hd, 0.0)
                if mf:
                    fy = Dy * sin(Cy * atan(By[i] * a)) - Dg * sin(Cg * atan(Bg[i] * gamma))
                    mz = -Dm * sin(Cm * atan(Bm[i] * a))
                else:
                    fy = ca[i] * a - cg[i] * gamma
                    mz = -cm[i] * a
                L[4 * i] = Fz * (fx_gain[i] * vlong)
                L[4 * i + 1] = Fz * fy
                L[4 * i + 2] = Fz
                L[4 * i + 3] = Fz * mz
            return L, alpha

        return loads

    def rhs_factory(self, V: float, saturating: bool = True):
        """x' = f(t, x, w) at constant speed V for inputs w (Bu's columns).

        One generated call gives M, f, W and the tyre kinematics (``<variant>_rhs_terms``, one
        common-subexpression pass over all four, the parameter-only subexpressions computed once
        here by ``<variant>_constants``); the tyres in Python floats (:meth:`_scalar_tyres`).
        """
        p = self.pvec(V).tolist()                  # Python floats: the generated code is scalar
        c = self._fn_const(p)
        terms = self._fn_terms
        u0 = self.u0(V)
        E = self.elements
        k, nk, nl = self.keep, self.keep.size, self.lagged.size
        sig = self.tyres.relaxation_length_m[self.lagged]
        lag_rate = V / sig if nl else np.zeros(0)
        tyres = self._scalar_tyres(V, saturating)

        nu, nq = self.nu, self.nq
        every = nk == nu                            # no locked coordinate: no sub-blocks to take
        KC = np.hstack([E.Kq, E.Cu])                # Q = Q0 + [Kq Cu] [q; du] + Bu w
        Q0 = E.Q0
        Bu = E.Bu
        z = np.zeros(2 * nu)
        kk = np.ix_(k, k)
        lagged = self.lagged
        solve = np.linalg.solve

        def rhs(t, x, w):
            if every:
                z[:] = x[:2 * nu]
            else:
                z[k] = x[:nk]
                z[nu + k] = x[nk:2 * nk]
            abar = x[2 * nk:2 * nk + nl].tolist()
            q = z[1:1 + nq].tolist()
            u = (u0 + z[nu:]).tolist()
            M, f, W, kin = terms(q, u, p, c)
            L, alpha = tyres(kin, abar)
            rhs_u = f + W @ L + Q0 + KC @ z + Bu @ w
            acc = solve(M, rhs_u) if every else solve(M[kk], rhs_u[k])
            dx = np.empty(2 * nk + nl)
            dx[:nk] = x[nk:2 * nk]
            dx[nk:2 * nk] = acc
            if nl:
                dx[2 * nk:] = lag_rate * (np.array(alpha)[lagged] - x[2 * nk:2 * nk + nl])
            return dx

        return rhs
