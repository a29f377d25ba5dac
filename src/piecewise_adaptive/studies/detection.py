"""Modes detected, not told: the bank laws on the UR5 cycle (and the thesis's arms) told, detected, and detected
with the gripper's open/closed hint, in a 1 kHz digital loop, clean and with measurement noise.

``detection_report(path, out_dir)`` runs every case in parallel (joblib) and writes the report: per visit the
RMS ‖q − q_d‖, the detection delay and the time on a wrong slot, the number of false switches, and for one
run per law a figure of the true and detected mode strips, the indices J_i and the tracking error.
"""

from __future__ import annotations

import dataclasses
import time
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import joblib
import numpy as np
from matplotlib.figure import Figure

from piecewise_adaptive import native
from piecewise_adaptive._typing import ControllerKind, LearningMethod
from piecewise_adaptive.controllers.bank_law import BankLaw
from piecewise_adaptive.errors import SimulationError
from piecewise_adaptive.loop import realtime
from piecewise_adaptive.plotting import save
from piecewise_adaptive.result import Result
from piecewise_adaptive.scenario import SCENARIO_DIR, Scenario, load_scenario
from piecewise_adaptive.simulation import simulate_sampled
from piecewise_adaptive.studies import _report
from piecewise_adaptive.validation import validation_errors

LAWS: tuple[ControllerKind, ...] = ("mode_bank", "slotine_li_bank")
HOW = ("told", "detected", "detected + hint")
#: case -> (bundled scenario, what it is)
CASES = {"ur5": ("ur5_payload_cycle", "UR5 payload cycle, 80 s, concurrent learning, clean measurements"),
         "ur5_noise": ("ur5_payload_cycle", "UR5 payload cycle with noise (q 1e-4 rad, q̇ 1e-3 rad/s)"),
         "ur5_unseen": ("ur5_payload_cycle", "UR5 cycle with a payload never seen before (1.5 kg, its centre of mass "
                        "off the axis) at 40 s and 64 s, a mode the detecting controller is not told (declared = "
                        "false): it has one slot to create (new_slots = 1), which starts from the learnt mode that "
                        "predicts best; clean measurements (the told runs are told it)"),
         "case1": ("thesis_case1_adaptive", "thesis Case I arm, its own settings"),
         "case2": ("thesis_case2_adaptive", "thesis Case II arm, its own settings")}


@dataclass(frozen=True)
class DetectionRun:
    """One run's figures per visit (mode, RMS [rad], detection delay [s], wrong time [s]) and its false switches."""

    case: str
    law: str
    how: str
    visits: list[tuple[str, float, float, float]]
    false_switches: int
    stopped: str | None
    figure: str | None
    validation: tuple[float, ...] = ()  # per visit, the visited slot's validation error at its end [-]


def scenario_for(case: str, law: ControllerKind, how: str, duration: float | None = None) -> Scenario:
    """The scenario of one run: sampled at 1 kHz, the law, concurrent learning on the UR5, detection as ``how``."""
    name, _ = CASES[case]
    sc = _with_unseen_payload(declared=how == "told") if case == "ur5_unseen" else load_scenario(name)
    learning = "concurrent" if case.startswith("ur5") else sc.controller.learning_method
    sc = detecting(sc, how, noise=case == "ur5_noise", law=law, learning=learning,
                   new_slots=1 if case == "ur5_unseen" and how != "told" else 0)
    return sc.replace(duration=duration, name=f"{case} {law} {how}")


def detecting(sc: Scenario, how: str, *, noise: bool = False, law: ControllerKind | None = None,
              learning: LearningMethod | None = None, new_slots: int = 0) -> Scenario:
    """Any scenario as the study runs it: sampled at 1 kHz, logged at every sample, detection as ``how`` (the hint
    open for its first mode, closed for the others, unless the scenario has hints; its other ``[detection]`` settings
    kept), ``noise``: q 1e-4 rad and q̇ 1e-3 rad/s; ``law`` and ``learning`` replace the scenario's where given."""
    sim = dataclasses.replace(sc.simulation, control="sampled", control_rate=1000.0,
                              position_noise=1e-4 if noise else 0.0, velocity_noise=1e-3 if noise else 0.0, seed=1,
                              log_every=1)  # every sample: delays to the control period
    names = [m.name for m in sc.modes if m.declared]
    own = sc.controller.detection  # the scenario's other [detection] settings are kept (bandwidth, learn_time, ...)
    detection = dataclasses.replace(own, enabled=how != "told", give_hint=how == "detected + hint",
                                    hints=own.hints or {"open": names[:1], "closed": names[1:]},
                                    new_slots=0 if how == "told" else new_slots or own.new_slots)
    controller = dataclasses.replace(sc.controller, kind=law or sc.controller.kind,
                                     learning=learning or sc.controller.learning, detection=detection)
    return dataclasses.replace(sc, controller=controller, simulation=sim)


def told_late(sc: Scenario, delay: float) -> Result:
    """``sc`` (a told scenario, sampled) run with each switch told ``delay`` [s] late: an oracle detector, never
    wrong, that needs ``delay`` to see a switch (the mode of t − delay at each sample; ``RealtimeController.step``
    wrapped, on the Python core, which runs that step at every sample)."""
    segments = sc.schedule.segments(sc.simulation.duration)
    starts, names = np.array([s.start for s in segments]), [s.mode for s in segments]
    step = realtime.RealtimeController.step

    def late(self: realtime.RealtimeController, t: float, q: object, v: object, mode: object = None,
             a_meas: object = None, **kwargs: object) -> object:
        if mode is not None:
            mode = names[max(0, int(np.searchsorted(starts, float(t) - delay + 1e-12, side="right")) - 1)]
        return step(self, t, q, v, mode, a_meas, **kwargs)  # type: ignore[arg-type]

    realtime.RealtimeController.step = late  # type: ignore[assignment,method-assign]
    try:
        with native.using("python"):
            return sc.run()
    finally:
        realtime.RealtimeController.step = step  # type: ignore[method-assign]


def _with_unseen_payload(declared: bool) -> Scenario:
    """The cycle with a third mode, a 1.5 kg payload off the axis, first at 40 s and again at 64 s; ``declared``:
    whether the controller is told it exists."""
    data = tomllib.loads((SCENARIO_DIR / "ur5_payload_cycle.toml").read_text(encoding="utf-8"))
    data["modes"].append({"name": "unseen", "declared": declared, "payloads": [{"mass": 1.5, "com": [0.04, 0.02, 0.06],
                                                          "inertia": [0.002, 0.003, 0.002], "frame": "tool0"}]})
    data["schedule"]["sequence"] = ["empty", "carrying", "empty", "carrying", "empty", "unseen", "empty", "carrying",
                                    "unseen", "empty"]
    if not declared:  # a controller that is not told it must detect, with a slot to create
        data["detection"] = {"enabled": True, "new_slots": 1}
    return Scenario.from_dict(data, SCENARIO_DIR)


def run_one(case: str, law: ControllerKind, how: str, out_dir: Path | None, duration: float | None = None
            ) -> DetectionRun:
    """Run one case and reduce it to its figures (and a figure for the detected UR5 runs)."""
    sc = scenario_for(case, law, how, duration)
    ctrl = sc.build_controller()
    indices: list[np.ndarray] = []
    if isinstance(ctrl, BankLaw) and ctrl.detector is not None:
        detector = ctrl.detector
        observe = detector.observe

        def recorded(*args: object, **kwargs: object) -> int:
            mode = observe(*args, **kwargs)  # type: ignore[arg-type]
            indices.append(detector.index.copy())
            return mode

        detector.observe = recorded  # type: ignore[method-assign]
    try:
        result = simulate_sampled(sc.modes, sc.schedule, sc.reference, ctrl, sc.q0, sc.v0, sc.simulation)
    except SimulationError as error:
        return DetectionRun(case, law, how, [], 0, str(error), None)
    visits = [(v.mode, v.rms_error, v.detection_delay, v.wrong_time) for v in result.visits()]
    validation = tuple(v.prediction_error for v in validation_errors(result, sc.robot)) if case == "ur5_unseen" else ()
    used_switches = int(np.count_nonzero(np.diff(result.mode_used)))
    true_switches = int(np.count_nonzero(np.diff(result.mode)))
    figure = None
    if out_dir is not None and case == "ur5" and how == "detected":
        figure = f"detection_{law}.png"
        _figure(result, np.array(indices), sc.simulation.control_rate, out_dir / figure)
    return DetectionRun(case, law, how, visits, max(0, used_switches - true_switches), None, figure, validation)


def _figure(result: Result, indices: np.ndarray, rate: float, path: Path) -> None:
    """True and detected mode strips, the indices J_i, and ‖q − q_d‖ over the run."""
    fig = Figure(figsize=(11, 7), layout="constrained")
    ax = fig.subplots(3, 1, sharex=True)
    ax[0].step(result.t, result.mode, where="post", label="true mode", lw=2)
    ax[0].step(result.t, result.mode_used + 0.05, where="post", label="mode used (detected)", lw=1)
    ax[0].set_yticks(range(len(result.mode_names)), result.mode_names)
    ax[0].legend(loc="upper right", fontsize=8)
    t_index = np.arange(1, len(indices) + 1) / rate
    for i, name in enumerate(result.mode_names):
        ax[1].semilogy(t_index, np.maximum(indices[:, i], 1e-12), lw=0.8, label=f"J of {name}")
    ax[1].set_ylabel("index J_i [-]")
    ax[1].legend(loc="upper right", fontsize=8)
    ax[2].plot(result.t, 1e3 * np.linalg.norm(result.error, axis=1), lw=0.8)
    ax[2].set_ylabel("‖q − q_d‖ [mrad]")
    ax[2].set_xlabel("time t [s]")
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle(f"{result.info.name}: true vs detected mode, indices, tracking error")
    save(fig, path)


def detection_report(path: str | Path, out_dir: str | Path, duration: float | None = None, workers: int = -1
                     ) -> Path:
    """Run every case and write the report to ``path``, figures in ``out_dir``; ``duration`` [s] of each run (None:
    the study's), ``workers``: joblib jobs (-1: every core). Returns ``path``. Raises ConfigError (a report path
    that cannot be written: checked before any run)."""
    path = _report.check_path(path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    jobs = [(case, law, how) for case in CASES for law in LAWS for how in HOW]
    runs: list[DetectionRun] = joblib.Parallel(n_jobs=workers)(
        joblib.delayed(run_one)(case, law, how, out, duration) for case, law, how in jobs)
    rel = Path(out.name) if out.parent == path.parent else out
    return _report.write(path, render(runs, time.perf_counter() - start, rel))


def _row(values: Sequence[float], scale: float, digits: int = 1) -> str:
    return " → ".join("∞" if not np.isfinite(v) else f"{scale * v:.{digits}f}" for v in values)


def render(runs: list[DetectionRun], seconds: float, figures: Path) -> str:
    """The report's Markdown."""
    lines = ["# Modes detected, not told", "",
             _report.generated("piecewise-adaptive detect", seconds) + " Sampled at 1 kHz; the detected runs are "
             "told only the first mode; *+ hint* runs also get the gripper's open/closed signal (open: the first "
             "mode, closed: the others). Per visit, in time order: RMS ‖q − q_d‖ [mrad], detection delay [ms] "
             "(until the controller uses the true mode), time on a wrong slot [ms]; false switches = switches of "
             "the mode used beyond the true ones.", ""]
    for case, (_, title) in CASES.items():
        rows = [r for r in runs if r.case == case]
        lines += [f"## {title}", "", "| law | mode | RMS [mrad] | delay [ms] | wrong [ms] | false switches |",
                  "| --- | --- | --- | --- | --- | ---: |"]
        for r in rows:
            if r.stopped is not None:
                lines.append(f"| {r.law} | {r.how} | stopped: {r.stopped.splitlines()[0][:150]} | | | |")
                continue
            lines.append(f"| {r.law} | {r.how} | {_row([v[1] for v in r.visits], 1e3, 2)} | "
                         f"{_row([v[2] for v in r.visits], 1e3, 0)} | {_row([v[3] for v in r.visits], 1e3, 0)} | "
                         f"{r.false_switches} |")
        lines.append("")
        checked = [r for r in rows if r.validation]
        if checked:
            modes = " → ".join(v[0] for v in checked[0].visits)
            lines += [f"Validation error [%] of the visited slot at the end of each visit ({modes}):", ""]
            lines += [f"- {r.law}, {r.how}: {_row(r.validation, 100.0, 2)}" for r in checked]
            lines.append("")
        for r in rows:
            if r.figure is not None:
                lines += [f"![{r.law}, detected]({(figures / r.figure).as_posix()})", ""]
    lines += ["Regenerate with `make detect` at a clean commit.", ""]
    return "\n".join(lines)
