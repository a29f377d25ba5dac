"""The faults a real loop meets, one at a time: ``RealtimeController.step`` fed faulty samples (issue 34).

``faults_report(path)`` runs, in parallel (joblib), the UR5 payload cycle and a 4-joint arm of ours with a light
wrist, each on our plant (Pinocchio's ABA, RK4 over the torque held for the period) and on MuJoCo's, with both bank
laws at their default learning: fault-free, then with each fault of ``FAULTS`` injected alone into what the loop
reads (noise of 1e-4 rad and 1e-3 rad/s on every sample, in every run, drawn alike). Per run: completed, or the
error that stopped it; the per-visit RMS of the plant's own q − q_d against the fault-free run's; every estimate
inside the consistent set at every visit's end; every slot not in use unchanged bit for bit over each visit; the
loop's counts (``visits()``) and health events. A refused sample is met with the recovery the how-to on faulty
samples documents (docs/site/howto/faulty-samples.md): the torque of the last step held.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import joblib
import numpy as np

from piecewise_adaptive._typing import ControllerKind, FloatArray
from piecewise_adaptive.controllers.settings import ControllerSettings
from piecewise_adaptive.errors import ConfigError, PiecewiseAdaptiveError
from piecewise_adaptive.loop.realtime import RealtimeController
from piecewise_adaptive.model import consistency
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.modes import Mode
from piecewise_adaptive.reference import Fourier, Reference
from piecewise_adaptive.scenario import load_scenario, make_controller
from piecewise_adaptive.simulation.sampled import HeldTorque
from piecewise_adaptive.studies import _report
from piecewise_adaptive.studies._arms import rod_arm_urdf

if TYPE_CHECKING:
    from piecewise_adaptive.simulation.mujoco import MujocoPlant

RATE = 1000.0  # [Hz]
SUBSTEPS = 4  # RK4 steps of our plant per period
NOISE = (1e-4, 1e-3)  # [rad, rad/s] on every sample
LIMIT_SHARE = 0.8  # the limit fault's limit, of the peak torque the motion needs [-]
REFUSALS = 10  # consecutive refused samples that stop a run (a real loop's supervisor would)
VISITS = 6  # per run, the modes in turn; the figures are from the 3rd visit on
LAWS: tuple[ControllerKind, ...] = ("mode_bank", "slotine_li_bank")
ARMS = ("ur5", "own")
PLANTS = ("model", "mujoco")
#: fault -> what is injected, at what rate and size
FAULTS = {
    "none": "no fault (the noise alone)",
    "repeated": "5 % of samples repeat the previous sample's q and q̇ exactly, the time stamp advancing",
    "jitter": "time stamps ±0.3 ms (uniform) off the 1 ms ticks, and 0.1 % of steps a stall of 8 ms (7 ticks "
              "without a step, the torque held)",
    "dropped": "1 % of ticks dropped singly and 0.1 % in bursts of 10 (no step; the torque held)",
    "outlier": "0.1 % of samples off by 100 × the noise (1e-2 rad and 0.1 rad/s, random signs) on every joint",
    "nan": "0.1 % of samples with a NaN (or, one in two, an inf) on one joint: refused, the last torque held",
    "lag": "the velocity read 5 ms late (q̇ of 5 ticks before)",
    "quantised": "q read by an encoder of 2^17 counts per turn (rounded to 4.8e-5 rad, after the noise)",
    "limit": "for 2 s in the middle of the 3rd visit, each joint's torque limit at 0.8 × the motion's peak "
             "inverse-dynamics torque there",
}
#: fault -> floor on the completed runs' RMS ratio against the fault-free run [-]: 1.5 × the largest measured at
#: 39f0da5 (the report's summary; the limit's from the runs that completed: the others stopped with our error)
FLOORS: dict[str, float] = {"none": 1.0, "repeated": 3.8, "jitter": 2.5, "dropped": 2.4, "outlier": 5.5, "nan": 1.5,
                            "lag": 580.0, "quantised": 1.5, "limit": 1150.0}


@dataclass(frozen=True)
class FaultRun:
    """One run's figures."""

    arm: str
    plant: str
    law: str
    fault: str
    stopped: str  # "" if the run completed, else the error that stopped it
    rms: tuple[float, ...]  # per visit, RMS ‖q − q_d‖ of the plant [rad]
    limit_visit: int  # the visit (0-based) the limit's window is in (-1: none)
    consistent: bool  # every slot's estimate consistent at every visit's end
    untouched: bool  # every slot not in use unchanged over each visit
    counts: dict[str, int]  # visits().totals()
    health: tuple[str, ...]  # the health events' kinds
    seconds: float


def own_arm_urdf() -> str:
    """Our 4-joint arm: a yaw base and three pitch joints, the last a light wrist (0.1 kg at 0.08 m)."""
    return rod_arm_urdf("faults_arm", ("0 0 1", "0 1 0", "0 1 0", "0 1 0"), (0.30, 0.40, 0.35, 0.08),
                        (4.0, 2.5, 1.2, 0.1), effort=200.0, spin=2e-3, tool="tool")


def _case(arm: str, law: ControllerKind) -> tuple[RealtimeController, list[Mode], Reference, float]:
    """The loop, its modes, its reference and the length of a visit [s]."""
    if arm == "ur5":
        sc = load_scenario("ur5_payload_cycle")
        sc = sc.replace(controller=dataclasses.replace(sc.controller, kind=law, learning=None))
        return make_controller(sc), list(sc.modes), sc.reference, 8.0
    robot = Robot.from_urdf_text(own_arm_urdf(), name="faults_arm")
    modes = [Mode("empty", robot), Mode("part", robot.with_payload(0.5, [0.0, 0.0, 0.03], frame="tool"))]
    draft = Fourier.within_limits(robot, 1.0 / 3.0, 3, 0.3)
    scale = np.minimum(1.0, 2.0 / draft.bounds()[1])[:, None]  # at most 2 rad/s
    ref = Fourier(1.0 / 3.0, draft.a * scale, draft.b * scale, draft.offset)
    loop = make_controller(robot=robot, modes=modes, settings=ControllerSettings(kind=law), reference=ref)
    return loop, modes, ref, 3.0


def run_one(arm: str, plant: str, law: ControllerKind, fault: str, visits: int = VISITS, seed: int = 0) -> FaultRun:
    """One loop of ``visits`` visits with ``fault`` injected."""
    start = time.perf_counter()
    loop, modes, ref, visit = _case(arm, law)
    period = 1.0 / RATE
    ticks = round(visits * visit * RATE)
    t: FloatArray = np.arange(ticks, dtype=float) * period
    qd, vd, ad = ref.evaluate_many(t)
    mode_of = (np.floor(t / visit).astype(int)) % len(modes)
    noise = np.random.default_rng(seed)  # the same draws in every run of a case
    faults = np.random.default_rng(seed + 1)
    n = qd.shape[1]
    robot = modes[0].robot
    window = (2.5 * visit - 1.0, 2.5 * visit + 1.0) if fault == "limit" else (np.inf, np.inf)
    need = _need(modes, mode_of, qd, vd, ad, t, window) if fault == "limit" else None
    stale = faults.random(ticks) < 0.05 if fault == "repeated" else np.zeros(ticks, dtype=bool)
    skip = _dropped(faults, ticks) if fault == "dropped" else np.zeros(ticks, dtype=bool)
    if fault == "jitter":
        stamps: FloatArray = t + faults.uniform(-3e-4, 3e-4, ticks)
        for stall in np.flatnonzero(faults.random(ticks) < 1e-3):
            skip[stall + 1: stall + 8] = True
    else:
        stamps = t.copy()
    odd = faults.random(ticks) < 1e-3 if fault in ("outlier", "nan") else np.zeros(ticks, dtype=bool)
    signs = faults.choice([-1.0, 1.0], (ticks, 2, n))
    bad_joint = faults.integers(0, n, ticks)
    step = 2.0 * np.pi / 2**17
    mujoco = _mujoco_plant(robot, modes, period) if plant == "mujoco" else None
    ours = HeldTorque([m.robot.copy() for m in modes], np.zeros(n), np.zeros(n)) if mujoco is None else None
    q, v = qd[0].copy(), vd[0].copy()
    if mujoco is not None:
        mujoco.reset(q, v)
    lagged = [v.copy() for _ in range(5)]
    tau = np.zeros(n)
    err2 = np.zeros(visits)
    counted = np.zeros(visits)
    bank = loop.bank
    if bank is None:
        raise ConfigError("faults study law", law, "a bank law")
    layout_inertial = slice(0, 10 * (robot.model.njoints - 1))
    consistent, untouched = True, True
    snapshot = bank.estimates.copy()
    last: tuple[FloatArray, FloatArray] | None = None
    stopped, refusals = "", 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the health monitor's words are kept in its events
        for k in range(ticks):
            m = int(mode_of[k])
            j = min(int(t[k] // visit), visits - 1)
            if k and m != mode_of[k - 1]:  # a visit ends: judge the bank
                consistent &= _consistent(bank.estimates, layout_inertial)
                untouched &= _untouched(snapshot, bank.estimates, int(bank.slot_of_mode[int(mode_of[k - 1])]))
                snapshot = bank.estimates.copy()
            e = q - qd[k]
            err2[j] += float(e @ e)
            counted[j] += 1
            if need is not None:
                loop.set_torque_limit(need if window[0] <= t[k] < window[1] else None)
            lagged.append(v.copy())
            del lagged[0]
            if not skip[k]:
                q_m = q + NOISE[0] * noise.standard_normal(n)
                v_m = (lagged[0] if fault == "lag" else v) + NOISE[1] * noise.standard_normal(n)
                if fault == "quantised":
                    q_m = np.round(q_m / step) * step
                if stale[k] and last is not None:
                    q_m, v_m = last
                if odd[k] and fault == "outlier":
                    q_m = q_m + 100.0 * NOISE[0] * signs[k, 0]
                    v_m = v_m + 100.0 * NOISE[1] * signs[k, 1]
                last = (q_m, v_m)
                if odd[k] and fault == "nan":
                    q_m = q_m.copy()
                    q_m[bad_joint[k]] = np.nan if k % 2 else np.inf
                try:
                    tau = loop.step(float(stamps[k]), q_m, v_m, modes[m].name, q_des=qd[k], v_des=vd[k], a_des=ad[k])
                    refusals = 0
                except ConfigError as error:  # the documented recovery: the last torque held, for a while
                    refusals += 1
                    if refusals >= REFUSALS:
                        stopped = f"{REFUSALS} samples in a row refused, the last at t = {t[k]:.3f} s: {error}"
                        break
                except PiecewiseAdaptiveError as error:
                    stopped = f"{type(error).__name__}: {error}"
                    break
            if mujoco is not None:
                if m != mujoco.mode:
                    mujoco.set_mode(m)
                mujoco.step(tau)
                q, v = mujoco.q.copy(), mujoco.v.copy()
            else:
                q, v = ours.advance(m, q, v, tau, period / SUBSTEPS, SUBSTEPS)  # type: ignore[union-attr]
            if not (np.isfinite(q).all() and np.abs(v).max() < 1e3):
                stopped = f"the plant diverged at t = {t[k]:.3f} s"
                break
    consistent &= _consistent(bank.estimates, layout_inertial)
    untouched &= stopped != "" or _untouched(snapshot, bank.estimates, int(bank.slot_of_mode[int(mode_of[-1])]))
    rms = tuple(float(np.sqrt(a / c)) if c else float("nan") for a, c in zip(err2, counted, strict=True))
    return FaultRun(arm, plant, law, fault, stopped, rms, int(window[0] // visit) if fault == "limit" else -1,
                    consistent, untouched, loop.visits().totals(), tuple(e.kind for e in loop.health.events),
                    time.perf_counter() - start)


def _need(modes: Sequence[Mode], mode_of: np.ndarray, qd: FloatArray, vd: FloatArray, ad: FloatArray,
          t: FloatArray, window: tuple[float, float]) -> FloatArray:
    """The limit of the window [N·m]: 0.8 × the largest |τ| of the reference's inverse dynamics there (on the true
    modes), per joint: every joint's peaks are clipped, and the arm is slowed, not dropped."""
    inside = np.flatnonzero((t >= window[0]) & (t < window[1]))
    peak = np.zeros(qd.shape[1])
    for k in inside[::5]:
        peak = np.maximum(peak, np.abs(modes[int(mode_of[k])].robot.inverse_dynamics(qd[k], vd[k], ad[k])))
    return np.maximum(LIMIT_SHARE * peak, 1e-3)


def _dropped(rng: np.random.Generator, ticks: int) -> np.ndarray:
    """1 % of ticks dropped singly, 0.1 % starting a burst of 10 (never the first tick)."""
    skip = rng.random(ticks) < 0.01
    for burst in np.flatnonzero(rng.random(ticks) < 1e-3):
        skip[burst: burst + 10] = True
    skip[0] = False
    return skip


def _consistent(estimates: FloatArray, inertial: slice) -> bool:
    return all(consistency.is_consistent(row[inertial]) for row in estimates)


def _untouched(before: FloatArray, after: FloatArray, active: int) -> bool:
    others = np.arange(len(before)) != active
    return bool(np.array_equal(before[others], after[others]))


def _mujoco_plant(robot: Robot, modes: Sequence[Mode], period: float) -> MujocoPlant:
    from piecewise_adaptive.simulation.mujoco import MujocoPlant  # noqa: PLC0415 (MuJoCo only where asked)

    return MujocoPlant(robot, modes, period)


def study_runs() -> list[tuple[str, str, ControllerKind, str]]:
    """Every (arm, plant, law, fault) of the study."""
    return [(a, p, law, f) for a in ARMS for p in PLANTS for law in LAWS for f in FAULTS]


def faults_report(path: str | Path, visits: int | None = None, workers: int = -1) -> Path:
    """Run the study and write the report to ``path``; ``visits`` per run (None: the study's), ``workers``: joblib
    jobs (-1: every core). Returns ``path``. Raises ConfigError (a report path that cannot be written: checked
    before any run)."""
    path = _report.check_path(path)
    start = time.perf_counter()
    runs: list[FaultRun] = joblib.Parallel(n_jobs=workers)(
        joblib.delayed(run_one)(a, p, law, f, visits or VISITS) for a, p, law, f in study_runs())
    return _report.write(path, render(runs, time.perf_counter() - start))


def ratio(run: FaultRun, clean: FaultRun) -> float:
    """The largest per-visit RMS ratio against the fault-free run, from the 3rd visit (the limit's window's visit
    left out: it is reported on its own)."""
    out = [a / b for k, (a, b) in enumerate(zip(run.rms, clean.rms, strict=True))
           if k >= 2 and k != run.limit_visit and b > 0]
    return max(out) if out and not run.stopped else float("inf")


def render(runs: list[FaultRun], seconds: float) -> str:
    clean = {(r.arm, r.plant, r.law): r for r in runs if r.fault == "none"}
    lines = ["# The faults a real loop meets", "", _report.generated("make faults", seconds), "",
             __doc__.split("\n\n", 1)[1].replace("\n", " ").strip(), "", "## Faults", "",
             "| fault | what is injected |", "| --- | --- |"]
    lines += [f"| `{k}` | {v} |" for k, v in FAULTS.items()]
    lines += ["", "## Summary", "",
              "Largest per-visit RMS ratio against the fault-free run from the 3rd visit, over the runs that "
              "completed (both arms, plants and laws); a run that did not complete stopped with the library's own "
              "error, given in its row. The floor is 1.5 × the ratio measured when it was set (`FLOORS`).", "",
              "| fault | runs completed | worst ratio | floor | consistent | unused slots unchanged |",
              "| --- | --- | --- | --- | --- | --- |"]
    for fault in FAULTS:
        mine = [r for r in runs if r.fault == fault]
        worst = max((ratio(r, clean[(r.arm, r.plant, r.law)]) for r in mine if not r.stopped), default=math.inf)
        floor = FLOORS.get(fault)
        met = "" if floor is None else (" (met)" if worst <= floor else " (**not met**)")
        bound = "—" if floor is None else f"{floor:.2f}{met}"
        lines.append(f"| `{fault}` | {sum(not r.stopped for r in mine)}/{len(mine)} | {worst:.3f} | {bound} | "
                     f"{sum(r.consistent for r in mine)}/{len(mine)} | {sum(r.untouched for r in mine)}/{len(mine)} |")
    lines += ["", "What the floors say. A repeated, late, dropped or jittered sample, a NaN and an encoder's "
              "quantisation cost little (the policy of the faulty-samples guide's table); an outlier costs most "
              "where the fault-free run is cleanest (sub-0.1 mrad: the Slotine–Li law on the UR5). A velocity read "
              "5 ms late is the costliest: nothing in one sample shows it, the laws' damping acts on a delayed q̇ and "
              "the learners' filters pair it with a newer q; on the UR5 the Slotine–Li law then clips on most samples. "
              "A limit below the motion's need for 2 s is recovered from on the UR5 with computed torque (the "
              "adaptation paused while clipped, the update halved where it would leave the consistent set); our "
              "arm's light wrist, shaken by the lagging proximal joints, spins past its range, and those runs stop "
              "with the refused measurement named, or recover visits later.",
              "", "## Every run", "",
              "RMS: the largest per-visit RMS of q − q_d from the 3rd visit [mrad]; ratio: against the same case's "
              "fault-free run. Counts from `visits()`.", "",
              "| arm | plant | law | fault | completed | RMS | ratio | adapted | repeated | late | skipped | clipped "
              "| refused | consistent | unchanged | health | s |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in runs:
        c = r.counts
        worst = max((x for k, x in enumerate(r.rms) if k >= 2 and k != r.limit_visit), default=float("nan"))
        extra = f" (in the limit's visit: {r.rms[r.limit_visit] * 1e3:.3g})" if r.limit_visit >= 0 else ""
        lines.append(
            f"| {r.arm} | {r.plant} | `{r.law}` | `{r.fault}` | {'yes' if not r.stopped else 'no: ' + r.stopped} | "
            f"{worst * 1e3:.3g}{extra} | {ratio(r, clean[(r.arm, r.plant, r.law)]):.3f} | {c['adapted']} | "
            f"{c['repeated']} | {c['late']} | {c['skipped']} | {c['clipped']} | {c['refused']} | "
            f"{'yes' if r.consistent else 'no'} | {'yes' if r.untouched else 'no'} | {', '.join(r.health) or '—'} | "
            f"{r.seconds:.0f} |")
    return "\n".join(lines) + "\n"
