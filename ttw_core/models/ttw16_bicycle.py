"""The multibody building blocks of the TTW model assembled as the Meijaard et al. (2007)
benchmark bicycle (rear frame with rider, front frame steering about an inclined axis, two
rolling wheels), with force tyres in place of the nonholonomic rolling constraints.

With knife-edge (crown radius 0), camber-free tyres whose lateral, longitudinal and radial
stiffnesses grow without bound, the contact points can no longer slip or sink, and the roots of
the assembly converge to those of the Whipple benchmark (its holonomic contact and nonholonomic
rolling constraints). This is the limit check of the multibody derivation: the same
``rolling_wheel``, revolute-joint and rigid-body blocks as the TTW (``tools/derive_ttw16.py``),
none of the Whipple model's own code.

Meijaard's parameters (Table 1: x forward, y right, z down) are converted once: heights
``z -> -z``, and the xz tensor entries change sign.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
from scipy.optimize import brentq

from .ttw16_assembly import Elements, MultibodySystem, TyreSet

#: Nominal tyre data scaled by ``stiffness_scale``: per-load lateral and longitudinal slip
#: stiffness [1/rad], radial stiffness [N/m].
BASE_SLIP_PER_LOAD = 10.0
BASE_RADIAL_N_PER_M = 1.0e5


def bicycle_system(table: Mapping[str, float], stiffness_scale: float) -> MultibodySystem:
    """The benchmark bicycle from Meijaard's symbols (``w, c, lambda, g, rR, mR, IRxx, ...``).

    Parameters
    ----------
    table : Meijaard 2007 Table 1 values, SI, Meijaard's axes (z down).
    stiffness_scale : multiplies the slip stiffnesses (10 per unit load) and the radial
        stiffness (1e5 N/m) of both tyres; the rigid-contact limit is ``stiffness_scale -> inf``.
    """
    t = dict(table)
    if stiffness_scale <= 0:
        raise ValueError(f"stiffness_scale must be > 0, got {stiffness_scale}")
    p = dict(g=t["g"], xB=t["xB"], zB=-t["zB"], mB=t["mB"], IBxx=t["IBxx"], IByy=t["IByy"], IBzz=t["IBzz"],
             IBxz=-t["IBxz"], lam=t["lambda"], w=t["w"], c=t["c"], xH=t["xH"], zH=-t["zH"], mH=t["mH"],
             IHxx=t["IHxx"], IHyy=t["IHyy"], IHzz=t["IHzz"], IHxz=-t["IHxz"], rR=t["rR"], mR=t["mR"],
             IRxx=t["IRxx"], IRyy=t["IRyy"], rtR=0.0, rF=t["rF"], mF=t["mF"], IFxx=t["IFxx"], IFyy=t["IFyy"], rtF=0.0)
    m = t["mB"] + t["mH"] + t["mR"] + t["mF"]
    x_cm = (t["mB"] * t["xB"] + t["mH"] * t["xH"] + t["mF"] * t["w"]) / m
    W = m * t["g"]
    Fz = np.array([W * (t["w"] - x_cm) / t["w"], W * x_cm / t["w"]])     # rear, front (lever rule)
    S = float(stiffness_scale)
    two = np.ones(2)
    tyres = TyreSet(Fz0_N=Fz, radial_stiffness_N_per_m=BASE_RADIAL_N_PER_M * S * two,
                    radial_damping_Ns_per_m=0.0 * two, crown_radius_m=0.0 * two,
                    c_alpha_per_load=BASE_SLIP_PER_LOAD * S * two, c_gamma_per_load=0.0 * two,
                    c_mz_per_load_m=0.0 * two, c_kappa_per_load=BASE_SLIP_PER_LOAD * S * two,
                    relaxation_length_m=0.0 * two, shape=None)
    n = 8                       # y, z, psi, theta, phi, delta, rear spin, front spin
    Bu = np.zeros((n, 1)); Bu[5, 0] = 1.0
    el = Elements(np.zeros(n), np.zeros((n, n)), np.zeros((n, n)), Bu)
    return MultibodySystem("bicycle", p, tyres, el, np.arange(n), np.array([t["rR"], t["rF"]]))


def whipple_roots(system: MultibodySystem, speeds_mps, limit_per_s: float = 40.0) -> list[np.ndarray]:
    """The bicycle's roots with 1e-6 < |lambda| < ``limit_per_s`` at each speed (the Whipple set).

    The other roots are the neutral coordinates (lateral position, yaw and wheel-spin angles: 0)
    and the contact roots, which move to -inf as the tyre stiffness grows.
    """
    v = np.atleast_1d(np.asarray(speeds_mps, dtype=float))
    A, _ = system.state_matrices(v)
    ev = np.linalg.eigvals(A)
    out = []
    for row in ev:
        keep = row[(np.abs(row) > 1e-6) & (np.abs(row) < limit_per_s)]
        out.append(np.sort_complex(keep))
    return out


def whipple_critical_speeds(system: MultibodySystem, *, weave_bracket_mps=(4.0, 4.6),
                            capsize_bracket_mps=(5.5, 6.5), xtol: float = 1e-12) -> tuple[float, float]:
    """(weave, capsize) critical speeds [m/s] of the bicycle: where the weave pair's real part and the real root
    nearest zero (the capsize root) cross zero, by Brent's method inside the brackets (Meijaard 2007 Sect. 5:
    4.292 and 6.024 m/s for the benchmark)."""
    def weave_real_part(v):
        r = whipple_roots(system, [v])[0]
        return float(r[np.argmax(r.imag)].real)

    def capsize_root(v):
        r = whipple_roots(system, [v])[0]
        real = r[np.abs(r.imag) < 1e-9].real
        return float(real[np.argmin(np.abs(real))])

    return (brentq(weave_real_part, *weave_bracket_mps, xtol=xtol),
            brentq(capsize_root, *capsize_bracket_mps, xtol=xtol))
