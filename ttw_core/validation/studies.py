"""Synthetic validation studies with a hidden effect (the validation loop, step 5).

Each study is a set of track-test logs made by a *truth* model that contains
something the vehicle under test lacks: an effect, a wrong parameter, or nothing
(the control). The logs look like the paper's (Sect. 4): a quiet pre-trigger, a
hand hit on the handlebar (a half-sine of unknown peak, start and duration),
the free decay, 12-bit potentiometers over 110 deg, white noise of about 1.5 %
of the channel's peak, a small offset and drift, no torque channel, delta and
phi_l (tilting-lever angle) channels, 1 kHz.

The truth is not the code path under test. The vehicle is evaluated by
:mod:`.jointfit` through the linear path (exact ZOH/FOH recursion,
:mod:`ttw_core.simulation.linear`) on sampled torque; the truth is integrated
here by ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10) at 10 kHz on the
*continuous* half-sine and then decimated to 1 kHz, from the descriptor system
``E x' = A x + B u`` of the truth model, or, for the nonlinear effects, its
nonlinear right-hand side. Where an independently derived (sympy/Kane)
assembly of the equivalent model exists (``ttw_core.models._sharp71_generated``),
the truth's base matrices come from it instead of the hand-derived ones.

Independent truths. The frame and rider studies use the truth's effect with
values other than the candidates' defaults (another twist-axis height; a rider
with another mass, hinge height, centre-of-mass height and inertia), so a
candidate at its fixed defaults cannot simply reproduce them. The dry-friction
study's truth is a friction law written in :mod:`.truths`, apart from the
effects registry: an algebraic sigmoid where the candidate uses tanh, with
another width (the candidate fits its width). The
structural truths still use the generated multibody equations for their
coupling terms (see the README's known limits).

Shipped data: ``ttw_core/validation/data/<study>/`` (CSV logs + ``study.json``),
made by ``python -m ttw_core.validation.studies`` (deterministic seeds).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import scipy.integrate

from ..io import TrackLog, read_csv, write_csv
from ..models import build_model
from ..models.base import Model
from ..params.presets import get_preset
from .truths import AlgebraicSteerFriction, KarnoppSteerFriction

DATA_DIR = Path(__file__).resolve().parent / "data"
POT_RANGE_DEG = 110.0
ADC_BITS = 12
RATE_HZ = 1000.0
FINE_FACTOR = 10
DURATION_S = 3.0
PRE_TRIGGER_S = 0.5


@dataclass(frozen=True)
class StudySpec:
    """A study: the vehicle under test, the truth, the speeds, and what the diagnosis should find."""

    name: str
    description: str
    preset: str
    speeds_kmh: tuple[float, ...]
    truth_effects: tuple[tuple[str, dict[str, float]], ...] = ()
    truth_parameters: dict[str, float] = field(default_factory=dict)
    expected_verdict: str = "adequate"
    expected_candidate: str | None = None
    noise_fraction: float = 0.015
    seed: int = 0
    #: a truth mechanism written apart from the effects registry (:mod:`.truths`)
    truth_mechanism: AlgebraicSteerFriction | KarnoppSteerFriction | None = None
    #: the truth is another model: its preset (default: the vehicle's own ``preset``)
    truth_preset: str | None = None
    #: integrate the truth's nonlinear equations (full kinematics, saturating tyres) with an
    #: implicit Runge-Kutta method (Radau, for the stiff multibody model) instead of its linear ones
    truth_nonlinear: bool = False


#: Twist-axis height of the torsional-compliance truth [m] (the candidate's default is 0.25 m).
TRUTH_TWIST_AXIS_HEIGHT_M = 0.35
#: The loose rider of the rider-lean truth (the candidate's defaults: 50 kg, 1.96 / 0.55 kg m^2,
#: hinge 0.55 m, centre of mass 0.90 m high and 0.10 m behind G).
TRUTH_RIDER = {"mass_kg": 58.0, "roll_inertia_kgm2": 2.6, "yaw_inertia_kgm2": 0.7, "hinge_height_m": 0.50,
               "cg_height_m": 0.86, "cg_ahead_of_g_m": -0.15}

STUDIES: dict[str, StudySpec] = {s.name: s for s in (
    StudySpec("control", "The truth is the vehicle's own model: nothing is missing.", "ttw_ct29",
              (30.0, 45.0, 60.0, 75.0, 90.0), seed=11),
    StudySpec("steer_damping_mismatch", "The steering damping of the truth is 11 N m s/rad, not 17.",
              "ttw_ct29", (30.0, 45.0, 60.0, 75.0, 90.0), truth_parameters={"steer_damping_Nms_per_rad": 11.0},
              expected_verdict="recalibrate", expected_candidate="steer_damping_Nms_per_rad", seed=12),
    StudySpec("hidden_frame_torsional_compliance",
              "The truth's front assembly twists on a frame ten times softer than Table 3 (2e4 N m/rad).",
              "ttw_ct29", (30.0, 45.0, 60.0, 75.0, 90.0),
              truth_effects=(("frame_torsional_compliance", {"stiffness_Nm_per_rad": 2.0e4,
                                                             "axis_height_m": TRUTH_TWIST_AXIS_HEIGHT_M}),),
              expected_verdict="add_effect", expected_candidate="frame_torsional_compliance", seed=13),
    StudySpec("hidden_frame_lateral_compliance",
              "The truth's front body moves sideways on a frame ten times softer than Table 3 (5.64e4 N/m).",
              "ttw_ct29", (30.0, 45.0, 60.0, 75.0, 90.0),
              truth_effects=(("frame_lateral_compliance", {"stiffness_N_per_m": 5.64e4}),),
              expected_verdict="add_effect", expected_candidate="frame_lateral_compliance", seed=14),
    StudySpec("hidden_rider_lean",
              "The truth's rider sits loosely: a passive upper body of 58 kg leaning on 700 N m/rad and "
              "40 N m s/rad about a hinge 0.50 m high.",
              "ttw_ct29", (30.0, 45.0, 60.0, 75.0, 90.0),
              truth_effects=(("rider_lean", dict(TRUTH_RIDER, stiffness_Nm_per_rad=700.0, damping_Nms_per_rad=40.0)),),
              expected_verdict="add_effect", expected_candidate="rider_lean", seed=15),
    StudySpec("hidden_tyre_relaxation_lag",
              "The truth's tyres lag with exact first-order states and a 0.15 m relaxation length.",
              "ttw_ct29", (20.0, 30.0, 40.0, 55.0, 70.0),
              truth_effects=(("tyre_relaxation_lag", {"front_relaxation_length_m": 0.15,
                                                      "rear_relaxation_length_m": 0.15}),),
              expected_verdict="add_effect", expected_candidate="tyre_relaxation_lag", seed=16),
    StudySpec("hidden_steering_coulomb_friction",
              "The truth's steering has 1.0 N m of dry friction besides its viscous damping, smoothed by an "
              "algebraic sigmoid over 0.005 rad/s (the candidate uses tanh).",
              "ttw_ct29", (30.0, 45.0, 60.0, 75.0, 90.0),
              truth_mechanism=AlgebraicSteerFriction(friction_torque_Nm=1.0, width_radps=0.005),
              expected_verdict="add_effect", expected_candidate="steering_coulomb_friction", seed=17),
    StudySpec("roll_inertia_mismatch",
              "The truth's roll inertia about the ground line is 161.2 kg m^2, not 128.98 (+25 %, 2.5 sd).",
              "ttw_ct29", (30.0, 45.0, 60.0, 75.0, 90.0), truth_parameters={"Jx_kgm2": 161.2},
              expected_verdict="recalibrate", expected_candidate="Jx_kgm2", seed=18),
    StudySpec("front_cornering_stiffness_mismatch",
              "The truth's front cornering stiffness per load is 5.5 1/rad, not 7.579 (-27 %, 2.1 sd).",
              "ttw_ct29", (30.0, 45.0, 60.0, 75.0, 90.0), truth_parameters={"C1alpha_per_load": 5.5},
              expected_verdict="recalibrate", expected_candidate="C1alpha_per_load", seed=19),
    StudySpec("multibody_truth",
              "The truth is the 16-DOF multibody model (ttw16_ct29: frame compliance, suspension, tilting lever, "
              "steering linkage, three tyres; nonlinear, integrated by Radau); the vehicle under test is the "
              "equivalent motorcycle of the same vehicle (ttw_ct29).",
              "ttw_ct29", (30.0, 45.0, 60.0, 75.0, 90.0), truth_preset="ttw16_ct29", truth_nonlinear=True,
              expected_verdict="change_model", expected_candidate="ttw_multibody", seed=20),
)}


def truth_model(spec: StudySpec) -> Model:
    preset = get_preset(spec.truth_preset or spec.preset)
    params = preset.params.with_overrides(spec.truth_parameters) if spec.truth_parameters else preset.params
    effects = []
    if spec.truth_effects:
        from ..effects import get_effect
        for name, values in spec.truth_effects:
            effects.append(get_effect(name)(**values))
    return build_model(preset.model, params, effects)


def vehicle_model(spec: StudySpec) -> Model:
    """The model under test: the preset, no effects."""
    preset = get_preset(spec.preset)
    return build_model(preset.model, preset.params)


def _half_sine(peak: float, start: float, dur: float):
    def u(t: float) -> float:
        return peak * math.sin(math.pi * (t - start) / dur) if start <= t <= start + dur else 0.0
    return u


def _truth_response(model: Model, speed_mps: float, peak: float, start: float, dur: float,
                    t_fine: np.ndarray,
                    mechanism: AlgebraicSteerFriction | KarnoppSteerFriction | None = None,
                    nonlinear: bool = False) -> dict[str, np.ndarray]:
    """Integrate the truth on a fine grid; outputs steer_angle, tilt_lever_angle (rad).

    DOP853 at rtol 1e-10 on the linear equations (or the nonlinear ones of a nonlinear effect);
    with ``nonlinear`` the model's nonlinear equations by Radau at rtol 1e-9 (the multibody
    model's tyre, suspension and lever roots reach -1e5 1/s, too stiff for an explicit method).
    """
    u = _half_sine(peak, start, dur)
    linear = all(getattr(e, "linear", True) for e in model.effects) and mechanism is None and not nonlinear
    jac = None
    if mechanism is not None:
        sysn = model.nonlinear_system(speed_mps)
        rhs = mechanism.wrap(sysn, u)
        n = len(sysn.state_names)
    elif linear:
        E, A, B = model.descriptor([speed_mps])
        Ad = np.linalg.solve(E[0], A[0]); Bd = np.linalg.solve(E[0], B[0])[:, 0]
        rhs = lambda t, x: Ad @ x + Bd * u(t)  # noqa: E731
        n = Ad.shape[0]
        _, _, Cy = model.output_matrix(speed_mps)
        out_names = model.output_matrix(speed_mps)[0]
    else:
        sysn = model.nonlinear_system(speed_mps)
        rhs = lambda t, x: sysn.rhs(t, x, np.array([u(t)]))  # noqa: E731
        n = len(sysn.state_names)
        if nonlinear and sysn.jacobian is not None:
            jac = lambda t, x: sysn.jacobian(t, x, None)  # noqa: E731
    # a friction law switches (nearly) discontinuously: a tight rtol would only make the steps tiny there
    rtol, atol = (1e-10, 1e-13) if mechanism is None else (1e-8, 1e-11)
    method, options = "DOP853", {}
    if nonlinear:
        method, rtol, atol = "Radau", 1e-9, 1e-12
        options = {"jac": jac} if jac is not None else {}
    segs = [(t_fine[0], start), (start, start + dur), (start + dur, t_fine[-1])]
    x = np.zeros(n)
    pieces = []
    for a, b in segs:
        sel = (t_fine >= a) & (t_fine <= b) if not pieces else (t_fine > a) & (t_fine <= b)
        # t_eval does not change the steps taken; b is appended to carry the state to the next segment
        t_seg = t_fine[sel]
        extra = not (t_seg.size and t_seg[-1] == b)
        sol = scipy.integrate.solve_ivp(rhs, (a, b), x, method=method,
                                        t_eval=np.append(t_seg, b) if extra else t_seg, rtol=rtol, atol=atol,
                                        **options)
        if not sol.success:
            raise RuntimeError(f"truth integration failed: {sol.message}")
        pieces.append(sol.y[:, :-1] if extra else sol.y)
        x = sol.y[:, -1]
    X = np.concatenate(pieces, axis=1)
    if linear:
        Y = Cy @ X
        return {"steer_angle": Y[out_names.index("steer_angle")],
                "tilt_lever_angle": Y[out_names.index("tilt_lever_angle")]}
    outs = sysn.outputs(X)
    return {"steer_angle": np.asarray(outs["steer_angle"]), "tilt_lever_angle": np.asarray(outs["tilt_lever_angle"])}


def _quantise(angle_rad: np.ndarray) -> np.ndarray:
    step = math.radians(POT_RANGE_DEG) / 2 ** ADC_BITS
    return np.round(angle_rad / step) * step


def generate(spec: StudySpec) -> list[TrackLog]:
    """Make the logs of a study (deterministic in ``spec.seed``)."""
    rng = np.random.default_rng(spec.seed)
    model = truth_model(spec)
    logs = []
    t = np.arange(-PRE_TRIGGER_S * RATE_HZ, DURATION_S * RATE_HZ + 1) / RATE_HZ
    t_fine = np.arange(-PRE_TRIGGER_S * RATE_HZ * FINE_FACTOR, DURATION_S * RATE_HZ * FINE_FACTOR + 1) / (RATE_HZ * FINE_FACTOR)
    for i, v_kmh in enumerate(spec.speeds_kmh):
        peak = float(rng.uniform(15.0, 30.0) * rng.choice([-1.0, 1.0]))
        start = float(rng.uniform(0.0, 0.1))
        dur = float(rng.uniform(0.03, 0.08))
        resp = _truth_response(model, v_kmh / 3.6, peak, start, dur, t_fine, spec.truth_mechanism,
                               spec.truth_nonlinear)
        channels = {}
        for name, y in resp.items():
            y = y[::FINE_FACTOR]
            amp = float(np.max(np.abs(y)))
            offset = float(rng.normal(0.0, 0.002))
            drift = float(rng.normal(0.0, 0.0005))   # rad/s
            noisy = y + offset + drift * (t - t[0]) + rng.normal(0.0, spec.noise_fraction * amp, y.size)
            channels[name] = _quantise(noisy)
        logs.append(TrackLog(time_s=t, channels=channels, speed_mps=v_kmh / 3.6,
                             castor_trail_m=get_preset(spec.preset).params.castor_trail_m,
                             name=f"{spec.name}_{int(v_kmh)}kmh",
                             notes=(f"synthetic study {spec.name}: {spec.description} "
                                    f"[truth pulse: peak {peak:.3f} N m, start {start:.4f} s, duration {dur:.4f} s]")))
    return logs


def write_study(spec: StudySpec, directory: Path | None = None) -> Path:
    out = (directory or DATA_DIR) / spec.name
    out.mkdir(parents=True, exist_ok=True)
    logs = generate(spec)
    files = []
    for log in logs:
        path = out / f"{log.name}.csv"
        # degrees with 5 decimals: 1e-5 deg is far below the 12-bit step of 0.027 deg
        write_csv(log, path, angle_unit="deg", float_format="%.5f")
        files.append({"file": path.name, "speed_kmh": log.speed_kmh})
    meta = {"name": spec.name, "description": spec.description, "preset": spec.preset,
            "expected_verdict": spec.expected_verdict, "expected_candidate": spec.expected_candidate,
            "truth_effects": [{"name": n, "parameters": v} for n, v in spec.truth_effects],
            "truth_parameters": spec.truth_parameters, "noise_fraction": spec.noise_fraction,
            "truth_preset": spec.truth_preset or spec.preset, "truth_nonlinear": spec.truth_nonlinear,
            "truth_mechanism": None if spec.truth_mechanism is None else spec.truth_mechanism.to_dict(),
            "seed": spec.seed, "logs": files,
            "generator": "ttw_core.validation.studies (solve_ivp DOP853 at 10 kHz, continuous pulse, decimated)"}
    (out / "study.json").write_text(json.dumps(meta, indent=2))
    return out


def load_study_meta(name: str, directory: Path | None = None) -> dict[str, Any]:
    """Metadata of a shipped study (``study.json``)."""
    meta_path = (directory or DATA_DIR) / name / "study.json"
    if not meta_path.exists():
        raise KeyError(f"no shipped study {name!r}; studies: {available_studies(directory)}")
    return json.loads(meta_path.read_text())


def load_study(name: str, directory: Path | None = None) -> tuple[dict[str, Any], list[TrackLog]]:
    """Read a shipped study: (metadata, logs)."""
    base = (directory or DATA_DIR) / name
    meta = load_study_meta(name, directory)
    logs = [read_csv(base / f["file"], speed_kmh=f["speed_kmh"], name=Path(f["file"]).stem) for f in meta["logs"]]
    return meta, logs


def available_studies(directory: Path | None = None) -> list[str]:
    base = directory or DATA_DIR
    return sorted(p.parent.name for p in base.glob("*/study.json"))


def main(argv: Sequence[str] | None = None) -> None:  # pragma: no cover - data generation
    import argparse
    ap = argparse.ArgumentParser(description="write the shipped synthetic validation studies")
    ap.add_argument("names", nargs="*", help="studies to write (default: all)")
    args = ap.parse_args(argv)
    for name in args.names or list(STUDIES):
        print(write_study(STUDIES[name]))


if __name__ == "__main__":  # pragma: no cover
    main()
