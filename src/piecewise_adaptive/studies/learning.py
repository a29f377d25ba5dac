"""Learning the model: gradient vs composite vs concurrent learning for the four adaptive laws.

``learning_report(path)`` runs, in parallel (joblib), the UR5 payload cycle (80 s) and the thesis's Case I
arm with every law and learning method, then the bank laws under the digital-loop conditions of
docs/realtime.md: (b) sampled at 1 kHz with finite-difference q̈; (c) (b) with measurement noise and
plant friction, the controller's model including friction (its columns adapted and kept ≥ 0); (c) with a
model *without* friction, where the torque equation is biased by the friction the model lacks, with and
without the σ-modification and dead-zone remedies; and a 7-joint arm of ours with a light wrist under
(c)'s noise with its friction modelled, three payloads. It reports per-visit RMS, the validation error of
each mode's estimate per visit (``validation_errors``), the time each mode's first visit takes to bring
it below 2 %, and the peak parameter error of the biased runs.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import joblib
import numpy as np

from piecewise_adaptive._typing import ControllerKind, LearningMethod
from piecewise_adaptive.errors import ConfigError, SimulationError
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.scenario import SCENARIO_DIR, Scenario, load_scenario
from piecewise_adaptive.studies import _report
from piecewise_adaptive.studies._arms import rod_arm_urdf
from piecewise_adaptive.studies._conditions import condition_scenario
from piecewise_adaptive.validation import prediction_error, stacked_regressor, validation_errors, validation_motion

LAWS: tuple[ControllerKind, ...] = ("mode_bank", "computed_torque", "slotine_li_bank", "slotine_li")
METHODS: tuple[LearningMethod, ...] = ("gradient", "composite", "concurrent")
BANK_LAWS: tuple[ControllerKind, ...] = ("mode_bank", "slotine_li_bank")
#: case -> what it is, for the report
CASES = {
    "ur5": "UR5 payload cycle, continuous time, 80 s",
    "case1": "thesis Case I arm (two links, payload switching), its own settings but consistency = \"logdet\"",
    "case1_plain": "thesis Case I arm with its own consistency = \"none\" (the thesis's plain law) and the prediction "
                   "terms (with the power balance they drove D̂ indefinite and the run stopped at 1.007 s)",
    "b": "UR5 cycle, condition (b): sampled 1 kHz, finite-difference q̈",
    "c_model": "UR5 cycle, condition (c) (noise q 1e-5 rad, q̇ 1e-3 rad/s, plant friction 0.5 N·m·s/rad and 0.5 N·m, "
               "σ = 0.05 1/s) with the friction in the controller's model",
    "c_biased": "UR5 cycle, condition (c) with a model without friction: the torque equation biased by it",
    "light": "a 7-joint arm of ours with a light wrist (0.4 to 0.05 kg links), three payloads of 3 s, 45 s, sampled "
             "1 kHz, finite-difference q̈, (c)'s noise, friction 0.1 N·m·s/rad and 0.1 N·m in the plant and the model",
}
#: remedies tried on the biased case: label -> controller overrides
REMEDIES: dict[str, dict[str, float]] = {"none": {"sigma": 0.0}, "σ = 0.05 1/s": {"sigma": 0.05},
                                         "dead zone 2 mrad": {"sigma": 0.0, "dead_zone": 0.002}}


@dataclass(frozen=True)
class LearningRun:
    """One run's figures: per mode, the visits' RMS [rad] and validation errors [-], the time [s] its first visit
    took to bring the validation error below 2 % (None: never), the peak ‖θ̂ − θ*‖/‖θ*‖ over the run, and where
    the error sits: per joint, the RMS of q − q_d [rad] over the run's second half, D_jj(q0) [kg·m²], the tracking
    error a steady torque error makes [rad/(N·m)] (computed torque 1/(K0_j D_jj), Slotine–Li 1/(K_D,jj Λ_jj), the
    first mode's gains), and (a model with friction) the errors of the last mode's viscous [N·m·s/rad] and Coulomb
    [N·m] estimates at the end."""

    case: str
    law: str
    method: str
    remedy: str
    rms: dict[str, list[float]]
    validation: dict[str, list[float]]
    to_two_percent: dict[str, float | None]
    peak_parameter_error: float
    stopped: str | None
    seconds: float
    joint_rms: tuple[float, ...] = ()
    inertia: tuple[float, ...] = ()
    viscous_error: tuple[float, ...] = ()
    coulomb_error: tuple[float, ...] = ()
    sensitivity: tuple[float, ...] = ()  # per joint, the tracking error a steady torque error makes [rad/(N·m)]


def scenario_for(case: str, law: ControllerKind, method: LearningMethod, remedy: str = "none",
                 duration: float | None = None) -> Scenario:
    """The scenario of one run of the study."""
    if case == "ur5":
        sc = load_scenario("ur5_payload_cycle")
    elif case in ("case1", "case1_plain"):
        sc = load_scenario("thesis_case1_adaptive")
        if case == "case1":
            sc = sc.replace(controller=dataclasses.replace(sc.controller, consistency="logdet"))
    elif case == "light":
        sc = _light_wrist(law)
    elif case == "c_model":  # the plant's friction in every mode's model (θ* has it), none plant-only
        data = tomllib.loads((SCENARIO_DIR / "ur5_payload_cycle.toml").read_text())
        data["robot"]["friction"] = True
        plain = condition_scenario(law, "c")
        sc = Scenario.from_dict(data, SCENARIO_DIR)
        sim = plain.simulation
        modes = [dataclasses.replace(m, robot=_with_friction(m.robot, sim.viscous, sim.coulomb)) for m in sc.modes]
        sc = dataclasses.replace(sc, robot=_with_friction(sc.robot, sim.viscous, sim.coulomb), modes=modes,
                                 simulation=dataclasses.replace(sim, viscous=0.0, coulomb=0.0),
                                 controller=plain.controller)
    else:
        sc = condition_scenario(law, "b" if case == "b" else "c")
    controller = dataclasses.replace(sc.controller, kind=law, learning=method)
    if case == "c_biased":
        controller = dataclasses.replace(controller, **REMEDIES[remedy])  # type: ignore[arg-type]
    return sc.replace(controller=controller, duration=duration, name=f"{case} {law} {method} {remedy}")


#: the light-wrist arm: rods along z, joint axes, lengths [m] and masses [kg]
LIGHT_AXES = ("0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "0 0 1", "0 1 0")
LIGHT_LENGTHS = (0.3, 0.4, 0.35, 0.1, 0.1, 0.08, 0.06)
LIGHT_MASSES = (6.0, 4.0, 3.0, 0.4, 0.2, 0.1, 0.05)


def light_wrist_urdf() -> str:
    """The study's 7-joint arm with a light wrist, as URDF text (a rod per link, limits ±3 rad)."""
    return rod_arm_urdf("light_wrist", LIGHT_AXES, LIGHT_LENGTHS, LIGHT_MASSES, effort=150.0, spin=1e-3,
                        tool="flange")


def _light_wrist(law: ControllerKind) -> Scenario:
    """The light-wrist case (CASES["light"]); its URDF is written to a temporary folder for the scenario to read."""
    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "light_wrist.urdf").write_text(light_wrist_urdf())
        sc = Scenario.from_dict({
            "robot": {"urdf": "light_wrist.urdf", "friction": True},
            "modes": [{"name": "part", "payloads": [{"mass": 0.3, "com": [0, 0, 0.05]}]},
                      {"name": "heavy", "payloads": [{"mass": 0.8, "com": [0.03, 0, 0.08]}]},
                      {"name": "tool", "payloads": [{"mass": 0.2, "com": [0, 0.05, 0.12],
                                                     "inertia": [0.002, 0.003, 0.001]}]}],
            "schedule": {"kind": "periodic", "sequence": ["part", "heavy", "tool"], "period": 3.0},
            "reference": {"kind": "fourier", "base_frequency": 0.25, "harmonics": 3, "fraction": 0.5},
            "controller": {"kind": law},
            "simulation": {"duration": 45.0, "control": "sampled", "control_rate": 1000.0,
                           "acceleration": "finite_difference", "position_noise": 1e-5, "velocity_noise": 1e-3,
                           "seed": 3},
        }, Path(folder))
    modes = [dataclasses.replace(m, robot=_with_friction(m.robot, 0.1, 0.1)) for m in sc.modes]
    return dataclasses.replace(sc, robot=_with_friction(sc.robot, 0.1, 0.1), modes=modes)


def _with_friction(robot: Robot, viscous: float | tuple[float, ...], coulomb: float | tuple[float, ...]) -> Robot:
    """``robot`` (loaded with friction = true) with these joint friction coefficients in its parameters."""
    theta = robot.parameters()
    lay = robot.layout
    if lay.viscous is None or lay.coulomb is None:
        raise ConfigError("robot", robot.name, "a robot loaded with friction = true")
    theta[lay.viscous] = np.broadcast_to(np.asarray(viscous, dtype=float), (robot.nv,))
    theta[lay.coulomb] = np.broadcast_to(np.asarray(coulomb, dtype=float), (robot.nv,))
    return robot.with_parameters(theta)


def run_one(case: str, law: ControllerKind, method: LearningMethod, remedy: str = "none",
            duration: float | None = None) -> LearningRun:
    """Run one scenario of the study and reduce it to its figures (in the worker: Results stay there)."""
    start = time.perf_counter()
    sc = scenario_for(case, law, method, remedy, duration)
    try:
        result = sc.run()
    except SimulationError as error:
        return LearningRun(case, law, method, remedy, {}, {}, {}, float("nan"), str(error), time.perf_counter() - start)
    validation = validation_errors(result, sc.robot).by_mode()
    motion = validation_motion(sc.robot)
    w = stacked_regressor(sc.robot, motion, float(getattr(motion, "period", 10.0)), 200)
    first: dict[str, float | None] = {}
    for i0, i1 in result.segments():
        mode = int(result.mode[i0])
        name = result.mode_names[mode]
        if name in first:
            continue
        rows = np.arange(i0, i1, max(1, (i1 - i0) // 200))
        est = result.theta_hat[rows, result.slot_of_mode[mode]]
        err = prediction_error(w, est, result.theta_true[mode])
        below = np.flatnonzero(err <= 0.02)
        first[name] = float(result.t[rows[below[0]]] - result.t[i0]) if below.size else None
    true = result.theta_true[result.mode]
    active = result.theta_hat[np.arange(len(result.t)), result.slot_of_mode[result.mode]]
    peak = float(np.max(np.linalg.norm(active - true, axis=1) / np.linalg.norm(true, axis=1)))
    late = result.t >= 0.5 * result.t[-1]
    joint_rms = tuple(float(x) for x in np.sqrt(np.mean((result.q - result.q_des)[late] ** 2, axis=0)))
    lay, last = sc.robot.layout, int(result.mode[-1])
    end = result.theta_hat[-1, result.slot_of_mode[last]] - result.theta_true[last]
    viscous = () if lay.viscous is None else tuple(float(x) for x in end[lay.viscous])
    coulomb = () if lay.coulomb is None else tuple(float(x) for x in end[lay.coulomb])
    d = np.diag(sc.builder.reference_inertia())
    if law in ("slotine_li", "slotine_li_bank"):
        g = sc.builder.passivity_gains()[0]
        per_torque = 1.0 / (np.diag(g.kd) * np.diag(g.lam))
    else:
        per_torque = 1.0 / (sc.builder.mode_gains()[0].k0 * d)
    inertia, sensitivity = tuple(float(x) for x in d), tuple(float(x) for x in per_torque)
    return LearningRun(case, law, method, remedy, result.visits().rms_by_mode(), validation, first, peak, None,
                       time.perf_counter() - start, joint_rms, inertia, viscous, coulomb, sensitivity)


def study_runs() -> list[tuple[str, ControllerKind, LearningMethod, str]]:
    """Every (case, law, method, remedy) of the study."""
    out: list[tuple[str, ControllerKind, LearningMethod, str]] = []
    out += [(case, law, m, "none") for case in ("ur5", "case1") for law in LAWS for m in METHODS]
    out += [("case1_plain", law, "concurrent", "none") for law in ("mode_bank", "computed_torque")]
    out += [(case, law, m, "none") for case in ("b", "c_model") for law in BANK_LAWS
            for m in ("gradient", "concurrent")]
    out += [("c_biased", law, "concurrent", r) for law in BANK_LAWS for r in REMEDIES]
    out += [("light", law, m, "none") for law in BANK_LAWS for m in ("gradient", "concurrent")]
    return out


def learning_report(path: str | Path, duration: float | None = None, workers: int = -1) -> Path:
    """Run the study and write the report to ``path``; ``duration`` [s] of each run (None: each case's own),
    ``workers``: joblib jobs (-1: every core). Returns ``path``. Raises ConfigError (a report path that cannot be
    written: checked before any run)."""
    path = _report.check_path(path)
    start = time.perf_counter()
    jobs = study_runs()
    runs: list[LearningRun] = joblib.Parallel(n_jobs=workers)(
        joblib.delayed(run_one)(case, law, m, r, duration) for case, law, m, r in jobs)
    return _report.write(path, render(runs, time.perf_counter() - start))


def _pct(values: Sequence[float]) -> str:
    return " → ".join(f"{100 * v:.2f}" for v in values) if values else "–"


def _mrad(values: Sequence[float]) -> str:
    return " → ".join(f"{1e3 * v:.2f}" for v in values) if values else "–"


def render(runs: list[LearningRun], seconds: float) -> str:
    """The report's Markdown."""
    lines = ["# Learning the model: gradient, composite, concurrent", "",
             _report.generated("piecewise-adaptive learning", seconds) + " Cases:", ""]
    lines += [f"- **{k}**: {v}" for k, v in CASES.items()]
    lines += ["", "Validation error: ‖W(θ̂_i − θ*_i)‖/‖Wθ*_i‖ of each mode's estimate at the end of each visit, on a "
              "Fourier motion the controller never tracked (`pa.validation_errors`). *To 2 %*: the time [s] the "
              "mode's first visit takes to bring it below 2 % (– : never within the visit). RMS of ‖q − q_d‖ per "
              "visit [mrad]. Modes in the order of the run; arrows run over visits.", ""]
    for case, title in CASES.items():
        rows = [r for r in runs if r.case == case]
        if not rows:
            continue
        lines += [f"## {title}", ""]
        if case == "c_biased":
            lines += ["| law | remedy | validation error per visit [%] | RMS per visit [mrad] | peak ‖θ̃‖/‖θ*‖ |",
                      "| --- | --- | --- | --- | ---: |"]
        else:
            lines += ["| law | learning | validation error per visit [%] | to 2 % [s] | RMS per visit [mrad] |",
                      "| --- | --- | --- | --- | --- |"]
        for r in rows:
            if r.stopped is not None:
                lines.append(f"| {r.law} | {r.method if case != 'c_biased' else r.remedy} | stopped: "
                             f"{r.stopped.splitlines()[0][:160]} | | |")
                continue
            val = "; ".join(f"{m}: {_pct(v)}" for m, v in r.validation.items())
            rms = "; ".join(f"{m}: {_mrad(v)}" for m, v in r.rms.items())
            if case == "c_biased":
                lines.append(f"| {r.law} | {r.remedy} | {val} | {rms} | {r.peak_parameter_error:.3g} |")
            else:
                two = "; ".join(f"{m}: {'–' if t is None else f'{t:.2f}'}" for m, t in r.to_two_percent.items())
                lines.append(f"| {r.law} | {r.method} | {val} | {two} | {rms} |")
        lines.append("")
    lines += _real_conditions(runs)
    lines += _light_against_gradient(runs)
    lines += ["Regenerate with `make learning` (writes this file) at a clean commit.", ""]
    return "\n".join(lines)


def _ratio_from_third(c: Sequence[float], b: Sequence[float]) -> float:
    """The largest RMS ratio (c)/(b) over the visits from the 3rd on (NaN: fewer than three)."""
    pairs = [x / y for x, y in zip(c[2:], b[2:], strict=False) if y > 0.0]
    return max(pairs) if pairs else float("nan")


def _light_against_gradient(runs: list[LearningRun]) -> list[str]:
    """The light-wrist arm under noise: each law's concurrent RMS over its gradient RMS, from the 3rd visit."""
    by_key = {(r.law, r.method): r for r in runs if r.case == "light" and r.stopped is None}
    laws = [law for law in BANK_LAWS if (law, "gradient") in by_key and (law, "concurrent") in by_key]
    if not laws:
        return []
    lines = ["## Concurrent against gradient learning on the light wrist under noise", "",
             "The largest ratio of concurrent learning's per-visit RMS to gradient learning's over the visits from the "
             "3rd on, each mode (below 1: concurrent tracks better).", "",
             "| law | concurrent / gradient, from the 3rd visit |", "| --- | --- |"]
    for law in laws:
        c, g = by_key[(law, "concurrent")], by_key[(law, "gradient")]
        ratio = "; ".join(f"{m}: {_ratio_from_third(c.rms[m], g.rms.get(m, [])):.2f}×" for m in c.rms)
        lines.append(f"| {law} | {ratio} |")
    return [*lines, ""]


def _real_conditions(runs: list[LearningRun]) -> list[str]:
    """Condition (c) against (b), law by law, and where the error of each (c) run sits joint by joint."""
    by_key = {(r.case, r.law, r.method): r for r in runs if r.stopped is None}
    pairs = [(by_key[("c_model", law, m)], by_key[("b", law, m)]) for (case, law, m) in list(by_key)
             if case == "c_model" and ("b", law, m) in by_key]
    if not pairs:
        return []
    lines = ["## Condition (c) against (b), and where the error sits", "",
             "*(c)/(b)*: the largest ratio of the per-visit RMS under (c), friction modelled, to the same law's under "
             "(b), over the visits from the 3rd on (the issue's floor is 3×); *validation after the 3rd visit* under "
             "(c), friction included (floor 2 %). Per joint, over the run's second half: the RMS of q − q_d [mrad], "
             "and at the end the error of the last mode's viscous [N·m·s/rad] and Coulomb [N·m] estimates.", "",
             "| law | learning | (c)/(b) per mode | validation after the 3rd visit [%] | RMS per joint (c) [mrad] | "
             "RMS per joint (b) [mrad] | viscous error | Coulomb error |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for c, b in pairs:
        ratio = "; ".join(f"{m}: {_ratio_from_third(c.rms[m], b.rms.get(m, [])):.2f}×" for m in c.rms)
        third = "; ".join(f"{m}: {100 * v[2]:.2f}" if len(v) > 2 else f"{m}: –" for m, v in c.validation.items())
        joints = " ".join(f"{1e3 * x:.2f}" for x in c.joint_rms)
        joints_b = " ".join(f"{1e3 * x:.2f}" for x in b.joint_rms)
        visc = " ".join(f"{x:+.3f}" for x in c.viscous_error) or "–"
        coul = " ".join(f"{x:+.3f}" for x in c.coulomb_error) or "–"
        lines.append(f"| {c.law} | {c.method} | {ratio} | {third} | {joints} | {joints_b} | {visc} | {coul} |")
    inertia = pairs[0][0].inertia
    light = int(np.argmin(inertia))
    per = {c.law: c.sensitivity for c, _ in pairs}
    lines += ["", f"D_jj(q0) [kg·m²], joint by joint: {' '.join(f'{x:.4f}' for x in inertia)}. A steady torque error "
              f"Δτ_j on joint j makes a tracking error of about Δτ_j/(K0_j·D_jj) under computed torque (K0 e = D̂⁻¹Δτ) "
              f"and Δτ_j/(K_D,jj·Λ_jj) under Slotine–Li (K_D s = Δτ, e ≈ Λ⁻¹s). With the cycle's gains, 0.01 N·m "
              f"of friction error on each joint costs, in mrad:", ""]
    lines += [f"- {law}: {' '.join(f'{10.0 * x:.2f}' for x in values)}" for law, values in per.items()]
    lines += ["", f"Computed torque divides by the inertia, so its light joint {light + 1} needs a friction estimate "
              "many times finer than Slotine–Li's with an absolute K_D. The prediction terms read the n torque "
              "equations, filtered, so a light joint's friction has a row of its own rather than a small share of "
              "one scalar power balance.", ""]
    return lines
