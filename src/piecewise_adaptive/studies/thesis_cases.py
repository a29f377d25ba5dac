"""The thesis's simulation study (sec. 5.3.2, 5.4.2, 5.5) as cases and runs, and one figure per thesis figure.

Every case runs under both readings of Γ where it adapts; ``reproduction.reproduce`` writes the report.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from piecewise_adaptive._typing import GammaConvention
from piecewise_adaptive.errors import ConfigError, SimulationError
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.modes import PeriodicSchedule
from piecewise_adaptive.plotting import (
    plot_control_input,
    plot_error_comparison,
    plot_joint_tracking,
    plot_parameters,
    plot_tracking_error,
)
from piecewise_adaptive.result import Result
from piecewise_adaptive.scenario import Scenario, load_scenario
from piecewise_adaptive.sweep import SweepRun, sweep

FloatArray = NDArray[np.float64]

READINGS: dict[GammaConvention, str] = {
    "multiply": "Γ multiplies the gradient, θ̂̇ = −Γ(D̂⁻¹W)ᵀBᵀPe (eq. 5.35): gain 0.001",
    "inverse": "Γ⁻¹ multiplies it, θ̂̇ = −Γ⁻¹(D̂⁻¹W)ᵀBᵀPe (eq. 4.23): gain 1/0.001 = 1000",
}


@dataclass(frozen=True)
class Case:
    """One simulation case of the thesis and the figure numbers it names."""

    key: str
    title: str
    scenario: str
    figures: Mapping[str, str]  # figure kind -> thesis figure number
    adaptive: bool


CASES = (
    Case("nominal_1", "Case I, nominal control (sec. 5.3.2, Table 5.1)", "thesis_case1_nominal",
         {"position_error": "5.3", "velocity_error": "5.4", "parameters": "5.5", "input": "5.6"}, adaptive=False),
    Case("nominal_2", "Case II, nominal control (sec. 5.3.2, Table 5.2)", "thesis_case2_nominal",
         {"position_error": "5.7", "velocity_error": "5.8", "parameters": "5.9", "input": "5.10"}, adaptive=False),
    Case("adaptive_1", "Case I, mode-bank adaptive control (sec. 5.4.2, Table 5.3)", "thesis_case1_adaptive",
         {"parameters": "5.11", "angles": "5.12", "velocities": "5.13", "position_error": "5.14",
          "velocity_error": "5.15", "input": "5.16"}, adaptive=True),
    Case("adaptive_2", "Case II, mode-bank adaptive control (sec. 5.4.2, Table 5.4)", "thesis_case2_adaptive",
         {"parameters": "5.17", "angles": "5.18", "velocities": "5.19", "position_error": "5.20",
          "velocity_error": "5.21", "input": "5.22"}, adaptive=True),
    Case("existing_1", "Case I, the existing single-estimate law (sec. 5.5, settings of Table 5.3)",
         "thesis_case1_existing", {"position_error": "5.23", "velocity_error": "5.24"}, adaptive=True),
)

_CAPTIONS = {
    "position_error": "Position tracking error",
    "velocity_error": "Velocity tracking error",
    "parameters": "System parameters θ*(t)",
    "input": "Control input u(t)",
    "angles": "Joint angles against desired joint angles",
    "velocities": "Joint velocities against desired joint velocities",
}

Outcome = Result | SimulationError


@dataclass
class Reproduction:
    """Every run of the study, keyed by (case key, reading); nominal runs have reading ``"-"``."""

    runs: dict[tuple[str, str], Outcome]
    scenarios: dict[tuple[str, str], Scenario]
    quick: bool
    seconds: float


def case_scenario(case: Case, reading: GammaConvention, quick: bool) -> Scenario:
    """The scenario of a case under a reading of Γ; ``quick`` shortens it to 4 s with 1 s visits."""
    scenario = load_scenario(case.scenario)
    if case.adaptive:
        scenario = scenario.replace(controller=dataclasses.replace(scenario.controller, gamma_convention=reading))
    if quick:
        if not isinstance(scenario.schedule, PeriodicSchedule):
            raise ConfigError("schedule", scenario.schedule, "a periodic schedule")
        faster = PeriodicSchedule(scenario.schedule.sequence, 1.0)
        scenario = dataclasses.replace(scenario, schedule=faster).replace(duration=4.0)
    return scenario


def run_study(quick: bool = False, progress: bool = True) -> Reproduction:
    """Run every case; a run that stops is kept as its SimulationError."""
    start = time.perf_counter()
    keys = [(case, reading) for case in CASES for reading in (READINGS if case.adaptive else ("-",))]
    scenarios = {(case.key, reading): _named(case, reading, quick) for case, reading in keys}
    jobs = [SweepRun({"case": case.key, "reading": reading}, functools.partial(_named, case, reading, quick))
            for case, reading in keys]
    table = sweep(jobs, n_jobs=-1, progress=progress, keep_results=True)
    runs: dict[tuple[str, str], Outcome] = {(case.key, reading): outcome
                                            for (case, reading), outcome in zip(keys, table.results, strict=True)}
    return Reproduction(runs, scenarios, quick, time.perf_counter() - start)


def _named(case: Case, reading: str, quick: bool) -> Scenario:
    scenario = case_scenario(case, "inverse" if reading == "inverse" else "multiply", quick)
    return scenario.replace(name=f"{case.key} {reading}" if case.adaptive else case.key)


# ---------------------------------------------------------------------- thesis parameters
def thesis_parameters(robot: Robot) -> tuple[Callable[[FloatArray], FloatArray], list[str]]:
    """Map θ rows of the two-link arm to the identifiable groups of the thesis's θ (5.7).

    θ1 + θ5 (= m1 lc1² + I1) and θ3 + θ6 only enter the dynamics as sums, so those are shown.
    """
    g = float(np.linalg.norm(robot.gravity))
    l1 = float(robot.model.jointPlacements[2].translation[0])

    def transform(rows: FloatArray) -> FloatArray:
        m2, mc2x, mc1x = rows[:, 10], rows[:, 11], rows[:, 1]
        out: FloatArray = np.column_stack(
            [rows[:, 6], m2 * l1**2, rows[:, 16], l1 * mc2x, g * mc1x, g * l1 * m2, g * mc2x]
        )
        return out

    labels = ["θ1+θ5", "θ2", "θ3+θ6", "θ4", "θ7", "θ8", "θ9"]
    return transform, labels


def inertia_condition(robot: Robot, result: Result, samples: int = 400) -> tuple[float, float]:
    """(smallest eigenvalue [kg·m²], largest condition number) of D̂(θ̂_active, q) along the run."""
    est = robot.copy()
    theta = result.active_estimate()
    lowest, worst = np.inf, 1.0
    for i in np.unique(np.linspace(0, len(result.t) - 1, samples).astype(int)):
        eig = np.linalg.eigvalsh(est.assign_parameters(theta[i]).mass_matrix(result.q[i]))
        lowest = min(lowest, float(eig[0]))
        worst = max(worst, float(eig[-1] / eig[0]) if eig[0] > 0 else np.inf)
    return lowest, worst


# ---------------------------------------------------------------------- figures
def draw_figures(study: Reproduction, out_dir: Path) -> dict[tuple[str, str], list[tuple[str, str]]]:
    """Write one PNG per thesis figure (per reading for the adaptive cases); returns (number, file) lists."""
    drawn: dict[tuple[str, str], list[tuple[str, str]]] = {}
    for case in CASES:
        for reading in READINGS if case.adaptive else ("-",):
            outcome = study.runs[(case.key, reading)]
            if not isinstance(outcome, Result):
                continue
            scenario = study.scenarios[(case.key, reading)]
            law = "adaptive control" if case.key.startswith("adaptive") else (
                "the existing adaptive control" if case.adaptive else "nominal control")
            init = ", θ_i(0) = 80 % θ_i*" if case.adaptive else ""
            tag = f", {reading} reading of Γ" if case.adaptive else ""
            roman = "I" if case.key.endswith("1") else "II"
            files = []
            for kind, number in case.figures.items():
                title = f"Figure {number}: {_CAPTIONS[kind]}\n(Case {roman}: {law}{init}{tag})"
                if kind == "parameters" and case.adaptive:
                    title = title.replace("System parameters θ*(t)", "Estimates θ̂(t) against θ*(t)")
                name = f"fig_{number.replace('.', '_')}{'_' + reading if case.adaptive else ''}.png"
                _draw(kind, outcome, scenario, title, out_dir / name)
                files.append((number, name))
            drawn[(case.key, reading)] = files
    for reading in READINGS:
        bank, single = study.runs.get(("adaptive_1", reading)), study.runs.get(("existing_1", reading))
        if isinstance(bank, Result) and isinstance(single, Result):
            name = f"compare_case1_{reading}.png"
            plot_error_comparison(
                {"mode bank (5.35)": bank, "single estimate (sec. 5.5)": single}, out_dir / name,
                f"Case I: mode bank against single estimate, {reading} reading of Γ", size=(8.0, 3.4),
            )
            drawn[("compare", reading)] = [("", name)]
    return drawn


def _draw(kind: str, result: Result, scenario: Scenario, title: str, path: Path) -> None:
    if kind in ("position_error", "velocity_error"):
        plot_tracking_error(result, kind.split("_", maxsplit=1)[0], title, path)
    elif kind == "input":
        # the initial spike (up to ~1e5 N·m for K = 1000) would flatten the rest: clip the view
        steady = np.abs(result.tau[result.t > 0.5]).max() if np.any(result.t > 0.5) else np.abs(result.tau).max()
        clipped = title.replace("\n", " [initial spike clipped]\n", 1)
        plot_control_input(result, clipped, path, ylim=(-1.3 * steady, 1.3 * steady))
    elif kind == "angles":
        plot_joint_tracking(result, "position", title, path)
    elif kind == "velocities":
        plot_joint_tracking(result, "velocity", title, path)
    elif kind == "parameters":
        transform, labels = thesis_parameters(scenario.robot)
        plot_parameters(result, transform, labels, title, path, size=(8.0, 4.2))
