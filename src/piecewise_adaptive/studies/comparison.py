"""The four adaptive laws side by side at matched closed-loop bandwidth, as tables, figures and a report.

Computed torque puts the error on ë + K1 ė + K0 e = 0, with roots r_slow ≤ r_fast of
s² + K1 s + K0 per joint. Slotine–Li puts it on ė = −Λ e + s and D ṡ ≈ −K_D s; choosing
Λ = diag(r_slow) and K_D = D(q̄)^½ diag(r_fast) D(q̄)^½ at the reference's centre q̄ gives the same two
poles, so the laws are compared at the same bandwidth.

The adaptation rates differ even at the same Γ: computed torque moves θ̂ along Wᵀ D̂⁻¹ BᵀP e and, for
these gains, BᵀP e ≈ p22 (ė + Λ e) = p22 s with p22 the velocity block of P (5e-6 for K = 1000 and
Q = 0.01), while Slotine–Li moves it along Yᵀ s. So the Slotine–Li laws run twice: with the same Γ,
and with Γ·p22 (``"matched"``), which equates the two updates up to D̂⁻¹.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from piecewise_adaptive._typing import ControllerKind
from piecewise_adaptive.controllers import ModeSettings
from piecewise_adaptive.errors import ConfigError, SimulationError
from piecewise_adaptive.plotting import plot_error_comparison
from piecewise_adaptive.reference import Sinusoid
from piecewise_adaptive.result import Result
from piecewise_adaptive.scenario import Scenario, load_scenario
from piecewise_adaptive.studies import _report
from piecewise_adaptive.studies._conditions import STUDY_LEARNING
from piecewise_adaptive.sweep import SweepRun, sweep

FloatArray = NDArray[np.float64]

#: column key -> (controller kind, Γ variant, label)
LAWS: dict[str, tuple[ControllerKind, str, str]] = {
    "computed_torque": ("computed_torque", "same", "computed torque, single estimate"),
    "mode_bank": ("mode_bank", "same", "computed torque, mode bank"),
    "slotine_li": ("slotine_li", "same", "Slotine–Li, single estimate, same Γ"),
    "slotine_li_bank": ("slotine_li_bank", "same", "Slotine–Li, mode bank, same Γ"),
    "slotine_li_matched": ("slotine_li", "matched", "Slotine–Li, single estimate, Γ·p22"),
    "slotine_li_bank_matched": ("slotine_li_bank", "matched", "Slotine–Li, mode bank, Γ·p22"),
}
#: system -> (bundled scenario, controller overrides, description)
SYSTEMS: dict[str, tuple[str, dict[str, object], str]] = {
    "ur5": ("ur5_payload_cycle", {}, "UR5 payload cycle (empty ↔ 3 kg every 8 s, 80 s), recommended settings"),
    "two_link": ("thesis_case1_adaptive", {"gamma_convention": "inverse"},
                 "thesis Case I arm (Table 5.3, 100 s), Γ read as eq. 4.23 (gain 1000)"),
}


def matched_passivity(scenario: Scenario, scale_gamma: bool = False) -> dict[str, ModeSettings]:
    """Per-mode settings with Λ and K_D matched to each mode's K0, K1 (see the module docstring).

    With ``scale_gamma`` each mode's Γ becomes its effective Γ times p22, to use with the "multiply"
    convention.
    """
    centre = scenario.reference.offset if isinstance(scenario.reference, Sinusoid) else scenario.q0
    d = scenario.robot.mass_matrix(centre)
    half = np.real(scipy.linalg.sqrtm(d))
    out = {}
    for mode, gains in zip(scenario.modes, scenario.builder.mode_gains(), strict=True):
        disc = gains.k1**2 - 4.0 * gains.k0
        if np.any(disc < 0.0):  # complex poles: match the natural frequency instead
            slow = fast = np.sqrt(gains.k0)
        else:
            slow = 0.5 * (gains.k1 - np.sqrt(disc))
            fast = 0.5 * (gains.k1 + np.sqrt(disc))
        kd = half @ np.diag(fast) @ half
        base = scenario.controller.modes.get(mode.name, ModeSettings())
        settings = dataclasses.replace(base, lam=np.diag(slow), kd=0.5 * (kd + kd.T))
        if scale_gamma:
            n = scenario.robot.nv
            p22 = float(np.mean(np.diagonal(gains.p)[n:]))
            body_gain = scenario.builder.adaptation([mode]).body_gain
            if body_gain is not None:  # log-det metric: one gain per body, scale it
                settings = dataclasses.replace(settings, gamma=float(body_gain[0, 0]) * p22)
            else:
                gamma = scenario.builder.gamma_matrix([mode])[0]  # effective Γ, convention applied, frozen entries 0
                settings = dataclasses.replace(settings, gamma=np.where(gamma > 0.0, gamma * p22, 1.0))
        out[mode.name] = settings
    return out


def comparison_scenario(system: str, law: str, duration: float | None = None) -> Scenario:
    """The system's scenario run with ``law`` at matched bandwidth."""
    if system not in SYSTEMS:
        raise ConfigError("system", system, f"one of {sorted(SYSTEMS)}")
    if law not in LAWS:
        raise ConfigError("law", law, f"one of {sorted(LAWS)}")
    name, overrides, _ = SYSTEMS[system]
    kind, variant, _ = LAWS[law]
    scenario = load_scenario(name)
    settings = dataclasses.replace(scenario.controller, kind=kind, **({"learning": STUDY_LEARNING} | overrides))  # type: ignore[arg-type]
    scenario = scenario.replace(controller=settings)
    modes = matched_passivity(scenario, scale_gamma=variant == "matched")
    settings = dataclasses.replace(scenario.controller, modes=modes)
    if variant == "matched":
        settings = dataclasses.replace(settings, gamma_convention="multiply")
    scenario = scenario.replace(controller=settings, name=f"{system} {law}")
    return scenario if duration is None else scenario.replace(duration=duration)


def run_comparison(
    duration: float | None = None, progress: bool = True
) -> dict[tuple[str, str], Result | SimulationError]:
    """Every (system, law) run; a run that stops is kept as its SimulationError."""
    keys = [(system, law) for system in SYSTEMS for law in LAWS]
    jobs = [SweepRun({"system": system, "law": law}, functools.partial(comparison_scenario, system, law, duration))
            for system, law in keys]
    table = sweep(jobs, n_jobs=-1, progress=progress, keep_results=True)
    return dict(zip(keys, table.results, strict=True))


def compare(
    out_dir: str | Path = "out/comparison", report: str | Path | None = None, *,
    duration: float | None = None, progress: bool = True,
) -> Path:
    """Run the comparison, write its figures into ``out_dir`` and the report (default ``out_dir/COMPARISON.md``).

    ``duration`` [s] of each run (None: the systems' own); ``progress``: progress bars. Returns the report's path.
    Raises ConfigError (a report path that cannot be written: checked before any run).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = _report.check_path(report if report is not None else out / "COMPARISON.md")
    start = time.perf_counter()
    runs = run_comparison(duration, progress)
    seconds = time.perf_counter() - start
    figures = {}
    for system in SYSTEMS:
        done = {LAWS[law][2]: r for (s, law), r in runs.items() if s == system and isinstance(r, Result)}
        if done:
            name = f"compare_laws_{system}.png"
            plot_error_comparison(done, out / name, f"{SYSTEMS[system][2]}", size=(9.0, 3.6))
            figures[system] = name
    rel = Path(os.path.relpath(out.resolve(), path.parent.resolve()))
    _report.write(path, render(runs, figures, rel, seconds, duration))
    return path


def _cell(outcome: Result | SimulationError, index: int) -> str:
    if isinstance(outcome, SimulationError):
        return f"stopped at {outcome.t:.3g} s" if index == 0 else "–"
    visits = outcome.visits()
    return f"{visits[index].rms_error:.2e}" if index < len(visits) else "–"


def render(
    runs: Mapping[tuple[str, str], Result | SimulationError], figures: Mapping[str, str], fig_dir: Path,
    seconds: float, duration: float | None,
) -> str:
    """The Markdown report: per-visit RMS ‖q − q_d‖ [rad] of each law, and what the numbers say."""
    lines = ["# Four adaptive laws at matched bandwidth", ""]
    short = f" --duration {duration:g}" if duration is not None else ""
    lines += [_report.generated(f"piecewise-adaptive compare{short}", seconds) + " "
              "Computed torque (needs q̈; here the plant's exact q̈) and Slotine–Li (needs no q̈), each with one "
              "estimate for all modes and with a mode bank. Slotine–Li's Λ and K_D are matched to each mode's "
              "K0, K1: same closed-loop poles (see `piecewise_adaptive/studies/comparison.py`). At the same Γ the "
              "Slotine–Li update is about 1/p22 times faster than computed torque's (p22 = the velocity block of "
              "P, 5e-6 to 3e-2 here), so Slotine–Li runs both with the scenario's Γ and with Γ·p22, which "
              "matches the two updates up to D̂⁻¹. Entries: RMS ‖q − q_d‖ over the visit [rad].", ""]
    for system, (scenario, _, text) in SYSTEMS.items():
        lines += [f"## {text}", "", f"Scenario `{scenario}`.", ""]
        results = {law: runs[(system, law)] for law in LAWS}
        ref = next((r for r in results.values() if isinstance(r, Result)), None)
        if ref is None:
            lines += ["Every run stopped.", ""]
            continue
        visits = ref.visits()
        lines.append("| mode | visit | " + " | ".join(label for _, _, label in LAWS.values()) + " |")
        lines.append("| --- | --- |" + " --- |" * len(LAWS))
        for i, v in enumerate(visits):
            lines.append(f"| {v.mode} | {v.number} | " + " | ".join(_cell(results[law], i) for law in LAWS) + " |")
        lines.append("")
        if system in figures:
            lines += [f"![{text}]({(fig_dir / figures[system]).as_posix()})", ""]
        lines += _verdicts(results)
    lines += ["## Which law when", "", *_recommendation(runs), ""]
    return "\n".join(lines) + "\n"


def _last_returns(result: Result) -> dict[str, tuple[float, float]]:
    """Per mode: (RMS of the first visit, RMS of the last visit) [rad]."""
    return {m: (r[0], r[-1]) for m, r in result.visits().rms_by_mode().items()}


def _verdicts(results: Mapping[str, Result | SimulationError]) -> list[str]:
    lines = []
    for law, outcome in results.items():
        if isinstance(outcome, SimulationError):
            lines.append(f"- {LAWS[law][2]}: stopped — {outcome}.")
            continue
        parts = [f"{m} {first:.2e} → {last:.2e} ({last / first:.2f}×)" for m, (first, last) in
                 _last_returns(outcome).items()]
        lines.append(f"- {LAWS[law][2]}: first → last visit per mode: " + "; ".join(parts) + ".")
    pairs = (
        ("computed_torque", "mode_bank"), ("slotine_li", "slotine_li_bank"),
        ("slotine_li_matched", "slotine_li_bank_matched"),
    )
    for single, bank in pairs:
        a, b = results[single], results[bank]
        if isinstance(a, Result) and isinstance(b, Result):
            ratios = [vb.rms_error / va.rms_error for va, vb in zip(a.visits(), b.visits(), strict=True)][2:]
            if ratios:
                lines.append(f"- {LAWS[bank][2]} / {LAWS[single][2]}, visits after the first two: RMS ratio "
                             f"{min(ratios):.2f}–{max(ratios):.2f}.")
    lines.append("")
    return lines


def _recommendation(runs: Mapping[tuple[str, str], Result | SimulationError]) -> list[str]:
    lines = []
    for system, (_, _, text) in SYSTEMS.items():
        finals = {}
        for law in LAWS:
            r = runs[(system, law)]
            if isinstance(r, Result):
                finals[law] = float(np.mean([last for _, last in _last_returns(r).values()]))
        if finals:
            best = min(finals, key=lambda k: finals[k])
            ranking = ", ".join(f"{LAWS[k][2]} {v:.2e}" for k, v in sorted(finals.items(), key=lambda kv: kv[1]))
            lines.append(f"- {text}: mean RMS of each mode's last visit — {ranking}; lowest: **{LAWS[best][2]}**.")
    lines += [
        "- Without a clean q̈ (the usual case on a real arm) only the Slotine–Li laws apply; with several modes "
        "that come back, take the mode bank (`slotine_li_bank`), which keeps each mode's estimate.",
        "- Computed torque (`mode_bank`) needs q̈ and an invertible D̂; where both hold, compare the numbers above "
        "on your arm before choosing it.",
        "- The single-estimate laws (`computed_torque`, `slotine_li`) are for arms with one working mode: "
        "with modes that "
        "alternate they re-learn at every switch, as the tables show.",
    ]
    return lines
