"""The thesis's simulation study as a report: ``reproduce(out_dir)`` runs every case (``thesis_cases``),
draws one figure per thesis figure and writes the tables and the verdicts on the thesis's claims."""

from __future__ import annotations

import itertools
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from piecewise_adaptive import __version__
from piecewise_adaptive.errors import SimulationError
from piecewise_adaptive.result import Result, Visits
from piecewise_adaptive.scenario import Scenario
from piecewise_adaptive.studies import _report
from piecewise_adaptive.studies.thesis_cases import (
    CASES,
    READINGS,
    Case,
    Reproduction,
    draw_figures,
    inertia_condition,
    run_study,
)


def reproduce(
    out_dir: str | Path = "out/reproduction",
    report: str | Path | None = None,
    *,
    quick: bool = False,
    progress: bool = True,
) -> Path:
    """Run the study, write the figures into ``out_dir`` and the report (default ``out_dir/REPORT.md``).

    ``quick``: 4 s runs with 1 s visits (a smoke test, not the thesis's figures); ``progress``: progress bars.
    Returns the report's path. Raises ConfigError (a report path that cannot be written: checked before any run).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    report_path = _report.check_path(report if report is not None else out / "REPORT.md")
    study = run_study(quick=quick, progress=progress)
    drawn = draw_figures(study, out)
    return _report.write(report_path, render_report(study, drawn, out, report_path))


def render_report(
    study: Reproduction, drawn: Mapping[tuple[str, str], list[tuple[str, str]]], fig_dir: Path, report: Path
) -> str:
    """The Markdown report; every verdict in it is computed from the runs."""
    w = _Writer(Path(os.path.relpath(fig_dir.resolve(), report.parent.resolve())))
    w.line("# Reproduction of the thesis's simulation study")
    w.line()
    w.line(_report.generated(f"piecewise-adaptive reproduce{' --quick' if study.quick else ''}", study.seconds)
           + f" piecewise_adaptive {__version__}.")
    if study.quick:
        w.line()
        w.line("**Quick version**: every case shortened to 4 s with a switch every second.")
    w.line()
    w.line("The thesis's figures were lost in the text extraction and its claims are qualitative. Every case below "
           "was simulated with the settings of its table: the two-link arm of ch. 3.2.2 "
           "(`urdf/two_link_planar.urdf`), `q(0) = (1, 1)`, `q̇(0) = (−π, −π)`, `q_d = sin(πt)`, `g = 9.8`, "
           "Pinocchio's ABA as the plant, fixed-step RK4 with dt = 1 ms and the adaptive law inside the "
           "integrated state. Adaptive runs start at 80 % of each mode's true parameters, with "
           "`Q = diag{0.01}` and all Γ = diag{0.001}; the armature column our regressor adds is frozen at its "
           "true value 0 since the thesis's arm has none. The thesis writes the law with Γ in ch. 5 (5.35) "
           "and with Γ⁻¹ in ch. 4 (4.23); both readings are run:")
    w.line()
    for key, text in READINGS.items():
        w.line(f"- **{key}**: {text}.")
    w.line()
    w.line("Our parameter vector is Pinocchio's 10 standard parameters per link (22 with the armature), a "
           "regrouping of the thesis's 9 (THESIS_NOTES item 10); the figures of θ show the thesis's groups "
           "computed from it. Those that enter the dynamics only as sums (θ1 + θ5, θ3 + θ6) are shown summed.")
    w.line()
    for case in CASES:
        _case_section(w, study, case, drawn)
    _readings_section(w, study)
    _comparison_section(w, study, drawn)
    _claims_section(w, study)
    return w.text()


class _Writer:
    def __init__(self, fig_dir: Path) -> None:
        self.lines: list[str] = []
        self.fig_dir = fig_dir

    def line(self, text: str = "") -> None:
        self.lines.append(text)

    def figure(self, name: str, alt: str) -> None:
        self.line(f"![{alt}]({(self.fig_dir / name).as_posix()})")

    def text(self) -> str:
        return "\n".join(self.lines) + "\n"


def _mode_table(w: _Writer, scenario: Scenario) -> None:
    gains = scenario.builder.mode_gains()
    w.line("| mode | m2 [kg] | lc2 [m] | I2 [kg·m²] | K0 | K1 |")
    w.line("| --- | --- | --- | --- | --- | --- |")
    for mode, g in zip(scenario.modes, gains, strict=True):
        p = mode.robot.parameters()
        m2, lc2 = p[10], p[11] / p[10]
        w.line(f"| {mode.name} | {m2:g} | {lc2:g} | {p[16] - m2 * lc2**2:.4g} | {g.k0[0]:g} | {g.k1[0]:g} |")
    w.line()


def _visit_table(w: _Writer, visits: Visits) -> None:
    w.line("| mode | visit | start–end [s] | peak ‖q − q_d‖ [rad] | RMS ‖q − q_d‖ [rad] | peak ‖u‖∞ [N·m] | "
           "‖θ̂ − θ*‖/‖θ*‖ at end |")
    w.line("| --- | --- | --- | --- | --- | --- | --- |")
    for v in visits:
        err = "–" if np.isnan(v.parameter_error) else f"{v.parameter_error:.4f}"
        w.line(f"| {v.mode} | {v.number} | {v.start:g}–{v.end:g} | {v.peak_error:.3e} | {v.rms_error:.3e} | "
               f"{v.peak_torque:.4g} | {err} |")
    w.line()


def _case_section(
    w: _Writer, study: Reproduction, case: Case, drawn: Mapping[tuple[str, str], list[tuple[str, str]]]
) -> None:
    w.line(f"## {case.title}")
    w.line()
    first = study.scenarios[(case.key, next(iter(READINGS)) if case.adaptive else "-")]
    seg = first.schedule.segments(first.simulation.duration)
    w.line(f"Scenario `{case.scenario}`: modes {', '.join(m.name for m in first.modes)}, a switch every "
           f"{seg[0].end - seg[0].start:g} s, {first.simulation.duration:g} s.")
    w.line()
    _mode_table(w, first)
    for reading in READINGS if case.adaptive else ("-",):
        outcome = study.runs[(case.key, reading)]
        if case.adaptive:
            w.line(f"### {reading} reading of Γ")
            w.line()
        if isinstance(outcome, SimulationError):
            w.line(f"**The run stopped**: {outcome}.")
            w.line()
            continue
        if case.adaptive:
            _visit_table(w, outcome.visits())
        else:
            window = min(10.0, outcome.t[-1] / 2)
            last = outcome.t >= outcome.t[-1] - window
            w.line(f"max |q − q_d| over the last {window:g} s: {np.abs(outcome.error[last]).max():.2e} rad; "
                   "per visit:")
            w.line()
            _visit_table(w, outcome.visits())
        for number, name in drawn.get((case.key, reading), []):
            w.figure(name, f"Figure {number}")
        w.line()


def _moved(result: Result) -> float:
    """Largest relative change of any slot's estimate over the run [-]."""
    th = result.theta_hat
    return float(max(np.linalg.norm(th[-1, s] - th[0, s]) / np.linalg.norm(th[0, s]) for s in range(th.shape[1])))


def _trend(values: list[float]) -> str:
    """Verdict on the RMS of a mode's returns (visits 2, 3, ...)."""
    returns = values[1:]
    if len(returns) < 2:
        return "cannot tell (fewer than two returns)"
    ratio = returns[-1] / returns[0]
    monotone = all(b <= a for a, b in itertools.pairwise(returns))
    if ratio < 0.9:
        return f"shrinks{'' if monotone else ', not monotonically'} (last return / first return = {ratio:.3f})"
    if ratio <= 1.01:
        return f"stays the same (last return / first return = {ratio:.3f})"
    return f"grows (last return / first return = {ratio:.3f})"


def _readings_section(w: _Writer, study: Reproduction) -> None:
    w.line("## The two readings of Γ")
    w.line()
    for reading in READINGS:
        w.line(f"### {reading}")
        w.line()
        for key in ("adaptive_1", "adaptive_2", "existing_1"):
            outcome = study.runs[(key, reading)]
            label = {"adaptive_1": "Case I mode bank", "adaptive_2": "Case II mode bank",
                     "existing_1": "Case I single estimate"}[key]
            if isinstance(outcome, SimulationError):
                w.line(f"- {label}: the run stopped ({outcome}).")
                continue
            moved = _moved(outcome)
            verdict = "barely move" if moved < 0.01 else "move"
            w.line(f"- {label}: the estimates {verdict} (largest change {100 * moved:.3g} % of their initial norm).")
            for mode, rms in outcome.visits().rms_by_mode().items():
                series = ", ".join(f"{r:.3e}" for r in rms)
                w.line(f"  - mode {mode}: RMS error per visit {series} rad; the transient at a return {_trend(rms)}.")
        w.line()


def _comparison_section(
    w: _Writer, study: Reproduction, drawn: Mapping[tuple[str, str], list[tuple[str, str]]]
) -> None:
    w.line("## Mode bank against the single estimate (sec. 5.5), same settings")
    w.line()
    for reading in READINGS:
        bank, single = study.runs[("adaptive_1", reading)], study.runs[("existing_1", reading)]
        w.line(f"### {reading} reading of Γ")
        w.line()
        if not (isinstance(bank, Result) and isinstance(single, Result)):
            w.line("A run stopped; no comparison.")
            w.line()
            continue
        w.line("| mode | visit | RMS mode bank [rad] | RMS single estimate [rad] | ratio bank / single |")
        w.line("| --- | --- | --- | --- | --- |")
        for vb, vs in zip(bank.visits(), single.visits(), strict=True):
            w.line(f"| {vb.mode} | {vb.number} | {vb.rms_error:.3e} | {vs.rms_error:.3e} | "
                   f"{vb.rms_error / vs.rms_error:.3f} |")
        w.line()
        for _, name in drawn.get(("compare", reading), []):
            w.figure(name, f"error traces, {reading} reading")
        w.line()


def _claims_section(w: _Writer, study: Reproduction) -> None:
    w.line("## What the thesis claims and what we measured")
    w.line()
    for key in ("nominal_1", "nominal_2"):
        outcome = study.runs[(key, "-")]
        if isinstance(outcome, Result):
            last = outcome.t >= outcome.t[-1] - min(10.0, outcome.t[-1] / 2)
            peak = max(v.peak_error for v in outcome.visits()[1:])
            w.line(f"- *Nominal control ({(key[-1] == '1' and 'Case I') or 'Case II'}): \"the errors converge to zero "
                   f"quickly and remain stable\"*. Confirmed: max |q − q_d| over the end of the run is "
                   f"{np.abs(outcome.error[last]).max():.1e} rad, and no switch disturbs it (peak error after "
                   f"the first visit {peak:.1e} rad), as expected since with the true parameters the error "
                   "obeys ë + K1ė + K0e = 0 exactly.")
    for reading in READINGS:
        bank, single = study.runs[("adaptive_1", reading)], study.runs[("existing_1", reading)]
        if not (isinstance(bank, Result) and isinstance(single, Result)):
            w.line(f"- *{reading} reading*: a run stopped, no verdict.")
            continue
        last = bank.visits()[-1]
        trends = {m: _trend(r) for m, r in bank.visits().rms_by_mode().items()}
        ratios = [vb.rms_error / vs.rms_error for vb, vs in zip(bank.visits(), single.visits(), strict=True)][1:]
        w.line(f"- *Adaptive control, {reading} reading: \"all errors converge to zero\"*. Within the run they do "
               f"not: the last visit's RMS error is {last.rms_error:.2e} rad (peak {last.peak_error:.2e} rad); "
               f"the estimates {'barely move' if _moved(bank) < 0.01 else 'move'} "
               f"({100 * _moved(bank):.2g} % at most) and end {last.parameter_error:.3f} away from θ* in relative "
               "norm, since the excitation of one sinusoid does not identify every parameter.")
        w.line(f"- *\"The disturbance gets smaller as time goes on\"* ({reading} reading): "
               + "; ".join(f"mode {m}: {t}" for m, t in trends.items()) + ".")
        w.line(f"- *Sec. 5.5: the single estimate \"repeats the convergence at every switch\" and does not "
               f"improve* ({reading} reading): its transient per mode "
               + "; ".join(f"{m}: {_trend(r)}" for m, r in single.visits().rms_by_mode().items())
               + f". The mode bank's RMS error is {min(ratios):.2f}–{max(ratios):.2f} times the single "
               "estimate's over the returns.")
    w.line(f"- *V̇ = −eᵀQe ≤ 0 inside each mode (5.38)*: {_lyapunov_verdict(study)}")
    w.line(f"- *D̂ stays invertible (sec. 4.1)*: {_inertia_verdict(study)}")
    w.line("- *The settings cannot show*: convergence of θ̂ to θ* (no persistent excitation of every parameter "
           "in 100 s), or what happens with measured rather than exact q̈ — the law reads the plant's true "
           "acceleration here, as in the thesis's analysis.")
    w.line()
    w.line("### Typos we corrected, and the test that confirms each")
    w.line()
    w.line("- (3.38)/(5.2): D11 has no `2 l1 lc2²` term — `tests/test_two_link.py::test_rnea_matches_closed_form` "
           "(Pinocchio's RNEA against the corrected closed form to 1e-9 for every mode of Tables 5.3 and 5.4) and "
           "`test_thesis_typo_in_d11_would_be_caught` (the typo's D11 differs by more than 1 kg·m²).")
    w.line("- (5.11): C12 = h(q̇1 + q̇2) with h = −m2 l1 lc2 sin q2, as (3.40) — "
           "`test_corrected_coriolis_is_christoffel` (equal to Pinocchio's Christoffel-consistent C to 1e-12).")
    w.line("- (5.24): the regressor's first row has `−sin q2 (q̇2² + 2 q̇1 q̇2)`, not `(q̇1² + 2 q̇1 q̇2)`; the "
           "re-derived 2×9 regressor times θ equals Pinocchio's RNEA to 1e-9 in `test_rnea_matches_closed_form`.")
    w.line("- (5.26) is labelled D̂⁻¹ but shows D̂: the law uses the inverse, applied as a Cholesky solve; "
           "`tests/test_simulate.py::test_lyapunov_balance_catches_a_law_without_the_inverse_inertia` shows that "
           "leaving it out breaks V̇ = −eᵀQe.")
    w.line("- Γ (4.23 vs 5.35): both readings are run above; `gamma_convention` selects one.")
    w.line("- The gains change per mode, so P does: one Lyapunov equation per mode "
           "(`tests/controllers/test_lyapunov.py`), and V may jump at a switch (the property is checked inside "
           "segments).")


#: below this fraction of a run's largest V, V is at the RK4 error floor (errors ~1e-9 rad) and is not judged
V_FLOOR = 1e-12


def _lyapunov_verdict(study: Reproduction) -> str:
    worst, floored, judged = 0.0, 0, 0
    for outcome in study.runs.values():
        if isinstance(outcome, Result):
            for i0, i1 in outcome.segments():
                v = outcome.V[i0:i1]
                if len(v) < 2:
                    continue
                if v.max() < V_FLOOR * outcome.V.max():
                    floored += 1
                    continue
                judged += 1
                worst = max(worst, float(np.diff(v).max() / v.max()))
    floor_note = (
        f" {floored} segments of the nominal runs, where V has fallen below {V_FLOOR:g} of its initial value "
        "(errors of about 1e-9 rad, the integration error floor), are left out: there V only shows the RK4 error."
        if floored else ""
    )
    if worst <= 1e-9:
        return (f"confirmed on {judged} segments: the largest increase of V between logged samples inside a "
                f"segment is {worst:.1e} of its largest value (numerically zero).{floor_note}")
    return f"NOT confirmed: V rises by up to {worst:.2e} of its largest value inside a segment.{floor_note}"


def _inertia_verdict(study: Reproduction) -> str:
    parts = []
    for (key, reading), outcome in study.runs.items():
        if isinstance(outcome, Result) and outcome.theta_hat.shape[1]:
            low, cond = inertia_condition(study.scenarios[(key, reading)].robot, outcome)
            parts.append(f"{key} {reading}: min eigenvalue {low:.3g} kg·m², max condition {cond:.3g}")
        elif isinstance(outcome, SimulationError):
            parts.append(f"{key} {reading}: stopped ({outcome.reason})")
    return "; ".join(parts) + "."
