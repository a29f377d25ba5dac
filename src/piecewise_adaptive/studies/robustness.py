"""Robustness of the recommended settings on the UR5 cycle: gains from 0.1× to 100×, warm starts, drift.

``robustness_report(path)`` runs three studies and writes one Markdown report:

1. the four adaptive laws for 200 s with Γ at 0.1×, 1×, 10× and 100× the recommended value;
2. a warm start from the bank a cold run saved, against the cold start;
3. 1000 s of the two-link arm with viscous friction the model omits and noisy q̈, with and without
   σ-modification.
"""

from __future__ import annotations

import dataclasses
import functools
import tempfile
import time
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import joblib
import numpy as np

from piecewise_adaptive._typing import ControllerKind
from piecewise_adaptive.controllers import BankLaw
from piecewise_adaptive.errors import ConfigError, SimulationError
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.result import Result
from piecewise_adaptive.scenario import SCENARIO_DIR, Scenario, load_scenario
from piecewise_adaptive.studies import _report
from piecewise_adaptive.studies._conditions import STUDY_LEARNING
from piecewise_adaptive.sweep import SweepRun, sweep

LAWS: tuple[ControllerKind, ...] = ("mode_bank", "computed_torque", "slotine_li_bank", "slotine_li")
BANK_OF = {"computed_torque": "mode_bank", "slotine_li": "slotine_li_bank"}
MULTIPLIERS = (0.1, 1.0, 10.0, 100.0)


@dataclass(frozen=True)
class GainRun:
    """One run of the gain sweep: per-visit RMS errors [rad] by mode, or why it stopped."""

    law: str
    multiplier: float
    rms: dict[str, list[float]]
    stopped: str | None


def sweep_scenario(law: ControllerKind, multiplier: float, duration: float) -> Scenario:
    """The bundled UR5 cycle run with ``law`` and Γ = multiplier × the recommended value."""
    scenario = load_scenario("ur5_payload_cycle")
    gamma = scenario.controller.gamma
    if not isinstance(gamma, (int, float)):
        raise ConfigError("ur5_payload_cycle gamma", gamma, "a number (the recommended body gain)")
    settings = dataclasses.replace(scenario.controller, kind=law, gamma=float(gamma) * multiplier,
                                   learning=STUDY_LEARNING)
    return scenario.replace(controller=settings, duration=duration, name=f"{law} {multiplier:g}x")


def gain_sweep(
    duration: float = 200.0, multipliers: Sequence[float] = MULTIPLIERS, workers: int = -1
) -> list[GainRun]:
    """Every law at every multiplier, through ``pa.sweep`` (``workers`` joblib jobs, -1: every core). The runs are
    handed out longest first (Slotine–Li's stiffer loop takes 3–5× more steps, and more at higher gains), so that
    no core waits for a long run started last; the result is in the order of ``LAWS`` and ``multipliers``."""
    order = sorted(((law, m) for law in LAWS for m in multipliers),
                   key=lambda run: (not run[0].startswith("slotine"), -run[1]))
    runs = [SweepRun({"law": law, "multiplier": m}, functools.partial(sweep_scenario, law, m, duration))
            for law, m in order]
    table = sweep(runs, n_jobs=workers, progress=False)
    done = {(str(r.labels["law"]), float(r.labels["multiplier"])): r for r in table.runs()}
    return [GainRun(law, float(m), done[law, float(m)].rms, done[law, float(m)].stopped)
            for law in LAWS for m in multipliers]


def warm_start(duration: float = 16.0, kind: ControllerKind = "mode_bank") -> tuple[Result, Result]:
    """(cold run, warm run): the warm one starts from the bank the cold one saved to a file."""
    scenario = load_scenario("ur5_payload_cycle")
    scenario = scenario.replace(controller=dataclasses.replace(scenario.controller, kind=kind, learning=STUDY_LEARNING),
                                duration=duration)
    controller = scenario.build_controller()
    cold = scenario.run(controller=controller)
    if not isinstance(controller, BankLaw):
        raise ConfigError("kind", kind, "an adaptive law")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "shift1.bank"
        controller.bank.save(path)
        bank = ModeBank.load(path, scenario.robot, scenario.controller_modes)
    return cold, scenario.run(bank=bank)


def drift_scenario(sigma: float, duration: float = 1000.0) -> Scenario:
    """The two-link arm (Table 5.3 modes) with unmodelled viscous friction and noisy q̈."""
    data = tomllib.loads((SCENARIO_DIR / "thesis_case1_adaptive.toml").read_text())
    data["controller"].update(
        {"consistency": "none", "gamma": 1.0, "gamma_convention": "multiply", "Q": 1.0, "K0": 25.0, "K1": 10.0,
         "sigma": sigma, "modes": {}}
    )
    data["initial"] = {"q": "reference", "v": "reference"}
    data["simulation"] = {"dt": 0.01, "duration": duration, "log_every": 10, "viscous": 2.0,
                          "acceleration_noise": 3.0, "seed": 7, "integrator": "rk4"}
    data["name"] = f"drift sigma={sigma:g}"
    return Scenario.from_dict(data)


def _drift_one(sigma: float) -> tuple[float, Result | str]:
    try:
        return sigma, drift_scenario(sigma).run()
    except SimulationError as error:
        return sigma, str(error)


def robustness_report(path: str | Path, duration: float = 200.0, workers: int = -1) -> Path:
    """Run the three studies and write the report to ``path``; ``duration`` [s] of each gain-sweep run,
    ``workers``: joblib jobs (-1: every core). Returns ``path``. Raises ConfigError (a report path that cannot be
    written: checked before any run)."""
    path = _report.check_path(path)
    start = time.perf_counter()
    runs = gain_sweep(duration, workers=workers)
    cold, warm = warm_start()
    drift = joblib.Parallel(n_jobs=workers)(joblib.delayed(_drift_one)(sigma) for sigma in (0.0, 0.1))
    seconds = time.perf_counter() - start
    _report.write(path, _render(runs, cold, warm, drift, duration, seconds))
    return path


def _render(
    runs: list[GainRun], cold: Result, warm: Result, drift: list[tuple[float, Result | str]], duration: float,
    seconds: float,
) -> str:
    scenario = load_scenario("ur5_payload_cycle")
    settings = scenario.controller
    lines = [
        "# Robustness of the recommended settings",
        "",
        _report.generated("piecewise-adaptive robustness", seconds),
        "",
        f"## Gain sweep: the UR5 cycle for {duration:g} s",
        "",
        f"Recommended settings (`scenarios/ur5_payload_cycle.toml`): consistency = `{settings.consistency}`, "
        f"Γ = {settings.gamma} on the log-det metric, K0 = {settings.k0}, K1 = {settings.k1}, "
        f"Λ = {settings.lam}, K_D = {settings.kd}, integrator {scenario.simulation.integrator}, learning "
        f"`{STUDY_LEARNING}`. Entries: RMS "
        "‖q − q_d‖ [rad] of each mode's first and fifth visit and their ratio.",
        "",
        "| law | Γ × | empty 1st | empty 5th | ratio | carrying 1st | carrying 5th | ratio | outcome |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in runs:
        if r.stopped:
            lines.append(f"| {r.law} | {r.multiplier:g} | – | – | – | – | – | – | stopped: {r.stopped} |")
            continue
        cells = []
        for mode in ("empty", "carrying"):
            v = r.rms[mode]
            fifth = v[4] if len(v) > 4 else float("nan")
            cells += [f"{v[0]:.2e}", f"{fifth:.2e}", f"{fifth / v[0]:.3f}"]
        lines.append(f"| {r.law} | {r.multiplier:g} | " + " | ".join(cells) + f" | ran {duration:g} s |")
    lines.append("")
    lines += _floor_verdicts(runs)
    lines += ["", "## Warm start from a saved bank", ""]
    cv, wv = cold.visits(), warm.visits()
    lines.append("| mode | cold first-visit RMS [rad] | warm first-visit RMS [rad] | warm / cold |")
    lines.append("| --- | --- | --- | --- |")
    for c, w in zip(cv, wv, strict=True):
        if c.number == 1:
            lines.append(f"| {c.mode} | {c.rms_error:.3e} | {w.rms_error:.3e} | {w.rms_error / c.rms_error:.3f} |")
    lines += ["", "The warm run loads the bank the cold run saved (`ModeBank.save` / `load`, the CLI's "
              "`--bank-out` / `--bank-in`).", "", "## Drift: unmodelled friction and noisy q̈, 1000 s", ""]
    lines.append("Two-link arm, modes of Table 5.3 switching every 10 s, computed-torque mode bank without the "
                 "log-det metric (Γ = 1, K0 = 25, K1 = 10, dt = 10 ms), viscous friction 2 N·m·s/rad in the plant "
                 "only and Gaussian noise of 3 rad/s² on the q̈ the law reads.")
    lines.append("")
    lines.append("| σ [1/s] | outcome | ‖θ̂‖ start → max → end, per mode | RMS first → last visit [rad] |")
    lines.append("| --- | --- | --- | --- |")
    for sigma, outcome in drift:
        if isinstance(outcome, str):
            lines.append(f"| {sigma:g} | stopped: {outcome} | – | – |")
            continue
        norms = np.linalg.norm(outcome.theta_hat, axis=2)
        spans = "; ".join(
            f"{name} {norms[0, s]:.2f} → {norms[:, s].max():.2f} → {norms[-1, s]:.2f}"
            for s, name in enumerate(outcome.mode_names)
        )
        visits = outcome.visits()
        lines.append(f"| {sigma:g} | ran 1000 s | {spans} | {visits[0].rms_error:.2e} → {visits[-1].rms_error:.2e} |")
    lines += ["", "What to read from it: see the explanation page on consistent estimates, *Robust modifications*.", ""]
    return "\n".join(lines) + "\n"


def _floor_verdicts(runs: list[GainRun]) -> list[str]:
    out = []
    by = {(r.law, r.multiplier): r for r in runs}
    failed = [r for r in runs if r.stopped and r.multiplier <= 10.0]
    out.append(f"- Runs that stopped with Γ from 0.1× to 10×: {len(failed)}"
               + ("" if not failed else " (" + ", ".join(f"{r.law} {r.multiplier:g}×" for r in failed) + ")") + ".")
    for law in ("mode_bank", "slotine_li_bank"):
        r = by.get((law, 1.0))
        if r and not r.stopped:
            ratios = {m: v[4] / v[0] for m, v in r.rms.items() if len(v) > 4}
            verdict = "meets" if all(x <= 0.25 for x in ratios.values()) else "does NOT meet"
            out.append(f"- {law} at 1×: fifth / first visit " + ", ".join(f"{m} {x:.3f}" for m, x in ratios.items())
                       + f" — {verdict} the 25 % floor.")
    for single, bank in BANK_OF.items():
        a, b = by.get((single, 1.0)), by.get((bank, 1.0))
        if a and b and not a.stopped and not b.stopped:
            pairs = [(m, i, a.rms[m][i], b.rms[m][i]) for m in b.rms for i in range(1, len(b.rms[m]))]
            above = all(x > y for _, _, x, y in pairs)
            out.append(f"- {single} against {bank} at 1×, every return visit: the single estimate's RMS is "
                       f"{'above' if above else 'NOT always above'} the bank's (ratios "
                       f"{min(x / y for *_, x, y in pairs):.2f}–{max(x / y for *_, x, y in pairs):.2f}).")
    return out
