"""Published reference numbers of the Whipple bicycle benchmark.

Meijaard J.P., Papadopoulos J.M., Ruina A. & Schwab A.L. (2007), *Linearized
dynamics equations for the balance and steer of a bicycle: a benchmark and
review*, Proc. R. Soc. A 463, 1955-1982, doi:10.1098/rspa.2007.1857.

The paper itself is not in the repository. Every number below was copied from
public transcriptions of the paper, and each was checked against at least one
other transcription (listed per block). Nothing was typed from memory.
Meijaard's signs throughout (x forward, y right, z down; lean and steer right
positive).
"""

from __future__ import annotations

import math

# ----------------------------------------------------------------------------------
# Table 1: benchmark design parameters (SI), keyed by Meijaard's symbols.
# Source: moorepants/DynamicistToolKit, dtk/bicycle.py, ``benchmark_parameters()``
#   ("the benchmark bicycle parameters from [Meijaard2007]"), commit b38b9cf0.
# Cross-check: moorepants/BicycleParameters,
#   data/bicycles/Benchmark/Parameters/BenchmarkBenchmark.txt, commit 0262c86c
#   (same 26 values; lam given there as 0.314159265358979323846 = pi/10).
# ----------------------------------------------------------------------------------
TABLE1 = {
    "w": 1.02, "c": 0.08, "lambda": math.pi / 10.0, "g": 9.81,
    "rR": 0.3, "mR": 2.0, "IRxx": 0.0603, "IRyy": 0.12,
    "xB": 0.3, "zB": -0.9, "mB": 85.0, "IBxx": 9.2, "IByy": 11.0, "IBzz": 2.8, "IBxz": 2.4,
    "xH": 0.9, "zH": -0.7, "mH": 4.0, "IHxx": 0.05892, "IHyy": 0.06, "IHzz": 0.00708, "IHxz": -0.00756,
    "rF": 0.35, "mF": 3.0, "IFxx": 0.1405, "IFyy": 0.28,
}

# ----------------------------------------------------------------------------------
# Canonical matrices of the benchmark, Appendix A eqs. (A21) M, (A23) K0, (A25) K2, (A27) C1
# (the equation numbers follow the (A1)-(A27) comments of the transcription below).
# Source: moorepants/DynamicistToolKit, dtk/bicycle.py, ``benchmark_matrices()``
#   ("the entries to the M, C1, K0, and K2 matrices for the benchmark parameter set
#   printed in [Meijaard2007]"), commit b38b9cf0.
# Cross-check: oliverlee/bicycle, src/parameters.cc, namespace parameters::benchmark,
#   commit 0a6e811b (identical digits; C1[1][1] written there as 1.6854039739756,
#   the same number without the trailing zero).
# ----------------------------------------------------------------------------------
M = [[80.81722, 2.31941332208709],
     [2.31941332208709, 0.29784188199686]]
C1 = [[0.0, 33.86641391492494],
      [-0.85035641456978, 1.68540397397560]]
K0 = [[-80.95, -2.59951685249872],
      [-2.59951685249872, -0.80329488458618]]
K2 = [[0.0, 76.59734589573222],
      [0.0, 2.65431523794604]]

# ----------------------------------------------------------------------------------
# Table 2: eigenvalues [1/s] of the benchmark at v = 0, 1, ..., 10 m/s.
# Source: hazelnusse/OBD, whipple/tests/whipple-eigs-unittest.cpp, commit 0e6fa416
#   (D. L. Peterson: "Every eigenvalue they published in Table 2 of that paper is
#   hand coded as written in that paper"; array ``evals``, a 4 x 11 complex
#   matrix: row 0 capsize/real, rows 1-2 weave pair (real pair at v = 0),
#   row 3 castoring; column = speed).
# Cross-checks: hazelnusse/OBD, src/whippleeig.cpp, commit 0bf67cc8 (the same table as
#   a MATLAB matrix in a comment, trailing zeros dropped); and an independent
#   Python transcription ("pathfinder" test, repository not resolved by the
#   index) at v = 0, 4, 5, 10, which agrees to <= 3e-14 (it prints the
#   castoring roots as -12.15861426576447 and -14.07838969279822 where OBD has
#   ...76450 and ...79820: last-digit transcription noise).
# Each entry: the set of four eigenvalues at that speed (order irrelevant).
# ----------------------------------------------------------------------------------
TABLE2_SPEEDS = tuple(float(v) for v in range(11))
_CAPSIZE = [-3.13164324790656, -3.13423125066578, -3.07158645641514, -2.63366137253667,
            -1.42944427361326, -0.32286642900409, -0.00406690076970, 0.10268170574766,
            0.14327879765713, 0.15790184030917, 0.16105338653172]
_WEAVE = [None,  # v = 0: two real roots, below
          3.52696170990070 + 0.8077402751993j, 2.68234517512745 + 1.68066296590675j,
          1.70675605663975 + 2.31582447384325j, 0.41325331521125 + 3.07910818603206j,
          -0.77534188219585 + 4.46486771378823j, -1.52644486584142 + 5.87673060598709j,
          -2.13875644258362 + 7.19525913329805j, -2.69348683581097 + 8.46037971396931j,
          -3.21675402252485 + 9.69377351531791j, -3.72016840437287 + 10.90681139476287j]
_CASTOR = [5.53094371765393,  # v = 0: the castoring slot holds +5.53 (and the weave slots +3.13, -5.53)
           -7.11008014637442, -8.67387984831735, -10.35101467245920, -12.15861426576450,
           -14.07838969279820, -16.08537123098030, -18.15788466125262, -20.27940894394569,
           -22.43788559040858, -24.62459635017404]

TABLE2_EIGENVALUES: dict[float, tuple[complex, ...]] = {
    0.0: (-3.13164324790656 + 0j, 3.13164324790656 + 0j, -5.53094371765393 + 0j, 5.53094371765393 + 0j),
}
for _i in range(1, 11):
    TABLE2_EIGENVALUES[float(_i)] = (complex(_CAPSIZE[_i]), _WEAVE[_i], _WEAVE[_i].conjugate(),
                                     complex(_CASTOR[_i]))
assert TABLE2_EIGENVALUES[0.0][0] == _CAPSIZE[0] and TABLE2_EIGENVALUES[0.0][3] == _CASTOR[0]

#: Table 2 rows by mode for v >= 1 m/s: the real capsize root, the weave pair (positive imaginary part), castoring.
TABLE2_CAPSIZE = dict(zip(TABLE2_SPEEDS[1:], _CAPSIZE[1:]))
TABLE2_WEAVE = dict(zip(TABLE2_SPEEDS[1:], _WEAVE[1:]))
TABLE2_CASTOR = dict(zip(TABLE2_SPEEDS[1:], _CASTOR[1:]))

# ----------------------------------------------------------------------------------
# Table 2 part (a): characteristic speeds [m/s].
# Source: hazelnusse/OBD, whipple/tests/whipple-eigs-unittest.cpp, commit 0e6fa416
#   ("Values from Table 2 part (a) // bifurcation speed, weave speed, capsize speed").
# Cross-checks for V_WEAVE and V_CAPSIZE: oliverlee/bicycle (example using
#   parameters::benchmark: ``vw = 4.29238253634111``, ``vc = 6.02426201538837``);
#   the "pathfinder" test above (``stability_boundaries() == [4.29238253634111,
#   6.02426201538837]``); the EXUDYN example bicycleIftommBenchmark.py
#   (J. Gerstmayr, jgerstmayr/EXUDYN docs: "stable velocity limits according to
#   linear theory: vMin = 4.29238253634111, vMax = 6.02426201538837").
# ----------------------------------------------------------------------------------
V_BIFURCATION = 0.68428307889246   # v_d: the two positive real roots meet and become the weave pair
V_WEAVE = 4.29238253634111         # v_w: Hopf crossing of the weave pair
V_CAPSIZE = 6.02426201538837       # v_c: the capsize root crosses zero

#: Eigenvalues at those speeds (same source, same test): the double real root at v_d,
#: and the weave frequency at v_w (eigenvalues +-i * WEAVE_IMAG_AT_VW).
DOUBLE_ROOT_AT_VD = 3.78290405129320
WEAVE_IMAG_AT_VW = 3.43503384866144

# ----------------------------------------------------------------------------------
# State-space matrices printed to 8 decimals (numpy repr) in the doctests of
# moorepants/DynamicistToolKit, dtk/bicycle.py, ``benchmark_state_space_vs_speed``
# (v = 0, 5, 10) and ``benchmark_state_space`` (v = 5.2), commit b38b9cf0. States
# (phi, delta, phi_dot, delta_dot); only the two acceleration rows are given here
# (the upper rows are [0 I]) and the steer-torque column of B. These were computed
# by that library from the matrices above (not printed in the paper): an
# independent check of the first-order conversion, to the printed 8 decimals.
# ----------------------------------------------------------------------------------
DTK_A_LOWER = {
    0.0: [[9.48977445, -0.57152317, -0.0, -0.0],
          [11.71947687, 30.90875339, -0.0, -0.0]],
    5.0: [[9.48977445, -22.85146663, -0.52761225, -1.65257699],
          [11.71947687, -18.38412373, 18.38402617, -15.42432764]],
    5.2: [[9.48977445, -24.66951001, -0.54871674, -1.71868007],
          [11.71947687, -22.40642251, 19.11938721, -16.04130074]],
    10.0: [[9.48977445, -89.69129698, -1.0552245, -3.30515399],
           [11.71947687, -166.26275511, 36.76805233, -30.84865527]],
}
DTK_B_STEER_LOWER = [-0.12409203, 4.32384018]
DTK_PRINT_ATOL = 5.000001e-9  # half a unit in the 8th decimal
