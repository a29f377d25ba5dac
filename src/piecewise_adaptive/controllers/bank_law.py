"""Shared machinery of the adaptive laws: a ModeBank, per-slot gains Γ, robust modifications, the θ̃ part of V."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from piecewise_adaptive import _checks, native
from piecewise_adaptive._typing import CONSISTENCIES, SIGMA_TARGETS, Consistency, FloatArray, IntArray, SigmaTarget
from piecewise_adaptive.controllers.base import Applied, Controller, LoopState, Trace
from piecewise_adaptive.controllers.bounds import Bounds
from piecewise_adaptive.controllers.detection import Detection, Detector
from piecewise_adaptive.controllers.learning import Learner, Learning
from piecewise_adaptive.controllers.transfer import Transfer
from piecewise_adaptive.errors import ConfigError, EstimateConsistencyError, HealthWarning, ShapeError, user_stacklevel
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.model import consistency
from piecewise_adaptive.model.robot import Robot


@dataclass(frozen=True)
class Adaptation:
    """How the estimate moves beyond the plain gradient law; every modification is off by default.

    ``consistency="logdet"``: the inertial block moves by γ_b H(θ̂)⁻¹ (log-det metric), which keeps every
    body's pseudo-inertia positive definite; ``body_gain`` [n_slots × n_bodies] holds γ_b.
    ``sigma`` [1/s]: leakage −σ(θ̂ − θ_ref) towards the estimate at the mode's last entry or the prior.
    ``sigma_target``: "entry" or "prior". ``dead_zone`` [rad]: no adaptation while ‖q − q_d‖ is below it.
    ``lower``/``upper`` [units of θ, p]: bounds on θ̂, enforced after every step. Raises UnknownNameError (another
    consistency or sigma_target), ConfigError (a negative sigma or dead_zone).
    """

    consistency: Consistency = "none"
    body_gain: FloatArray | None = None
    sigma: float = 0.0
    sigma_target: SigmaTarget = "entry"
    dead_zone: float = 0.0
    lower: FloatArray | None = None
    upper: FloatArray | None = None

    def __post_init__(self) -> None:
        _checks.choice(self.consistency, CONSISTENCIES, "consistency")
        _checks.choice(self.sigma_target, SIGMA_TARGETS, "sigma_target")
        _checks.nonnegative(self.sigma, "sigma [1/s]")
        _checks.nonnegative(self.dead_zone, "dead_zone [rad]")


class BankLaw(Controller):
    """An adaptive law whose state z is the active slot's estimate θ̂, with diagonal gains Γ per slot.

    With ``learning`` other than "gradient", z = (θ̂, the filtered torque H¹[τ], H²[τ] of the segment [N·m],
    which a continuous loop integrates), and the gradient gains the prediction terms of ``controllers.learning``.
    ``gains``: one entry per mode; ``gamma`` Γ: a number, a p-vector or [n_slots × p]. Raises ShapeError (a bank,
    gamma or body_gain of another shape), ConfigError (gains not one per mode, gamma < 0, detection on a law with
    a shared estimate, an initial estimate not physically consistent under consistency = "logdet").
    """

    def __init__(
        self, robot: Robot, bank: ModeBank, gains: Sequence[object], gamma: ArrayLike, kind: str,
        adaptation: Adaptation | None = None, learning: Learning | None = None, detection: Detection | None = None,
    ) -> None:
        self.kind = kind
        self.robot = robot
        self.bank = bank
        p = robot.n_parameters
        if bank.n_parameters != p:
            raise ShapeError("bank estimates", bank.estimates.shape, f"(n_slots, {p})")
        if len(gains) != len(bank.mode_names):
            raise ConfigError("gains", len(gains), f"one entry per mode ({len(bank.mode_names)})")
        gam = _checks.array(gamma, "gamma")
        if gam.ndim == 0:
            gam = np.full((bank.n_slots, p), float(gam))
        elif gam.ndim == 1:
            gam = np.tile(gam, (bank.n_slots, 1))
        if gam.shape != (bank.n_slots, p):
            raise ShapeError("gamma", gam.shape, f"a number, ({p},) or ({bank.n_slots}, {p})")
        if np.any(gam < 0.0):
            raise ConfigError("gamma", gamma, "entries >= 0 (0 freezes a parameter)")
        self.gamma: FloatArray = gam
        self.learning = learning or Learning()
        self.learner: Learner | None = None
        self.warned_early = False  # a mode left before learn_time was warned of (once per law; or before the run)
        if self.learning.method != "gradient":
            self.learner = Learner(robot, self.learning, bank)
            self.observe_step = self.learner.hold_step
        self.detection = detection or Detection()
        self.detector: Detector | None = None
        if self.detection.enabled:
            if len(set(bank.slot_of_mode.tolist())) != len(bank.mode_names):
                raise ConfigError("[detection] enabled", True,
                                  f"a law with one estimate per mode (mode_bank, slotine_li_bank), not {kind!r}")
            self.detector = Detector(robot, self.detection, bank.mode_names)
        self._adapting = True  # False while a detecting law distrusts the mode in use (no adaptation, no rows)
        self._recording = True  # False while it distrusts the mode's data (no rows; provisional: adapting)
        self._provisional: FloatArray | None = None  # the estimate a settling mode was switched to, returned to
        self._entered = 0.0  # the detector's age at the last switch [s]
        self._trusted = bank.estimates[int(bank.slot_of_mode[0])].copy()  # the estimate at the last trusted step
        self._p = p
        self.n_state = p + (self.learner.tail if self.learner is not None else 0)
        self._tau = np.zeros(robot.nv)
        self.mode = 0
        self._slot = int(bank.slot_of_mode[0])
        self._gamma_active: FloatArray = gam[self._slot]
        self.adaptation = adaptation or Adaptation()
        self._inertial = robot.layout.inertial
        self._prior = bank.estimates.copy()
        self.transfer: Transfer | None = None  # new_from "transferred": set when the detector starts
        self._ref = self._prior[self._slot].copy()
        adaptation = self.adaptation
        self._logdet = adaptation.consistency == "logdet"
        self.bounds = Bounds(robot, adaptation.lower, adaptation.upper, self._logdet)
        if self._logdet:
            nb = robot.model.njoints - 1
            if adaptation.body_gain is None or adaptation.body_gain.shape != (bank.n_slots, nb):
                shape = () if adaptation.body_gain is None else adaptation.body_gain.shape
                raise ShapeError("body_gain", shape, (bank.n_slots, nb))
            self._body_gain: FloatArray = np.repeat(np.asarray(adaptation.body_gain, dtype=float), 10, axis=1)
            for slot in range(bank.n_slots):
                lowest = consistency.smallest_eigenvalues(bank.estimates[slot, self._inertial])
                if lowest.min() <= 0.0:
                    body = int(np.argmin(lowest))
                    raise ConfigError(
                        f"initial estimate of slot {slot}, body {robot.parameter_names()[10 * body].split('.')[0]!r}",
                        f"pseudo-inertia eigenvalue {lowest.min():.3g}",
                        "a physically consistent estimate (the bank's or the initial one) for consistency 'logdet'",
                    )

    def begin_segment(self, mode: int, start: FloatArray | None = None) -> FloatArray:
        """z at the start of a segment of ``mode``: its slot's estimate, or ``start`` (a new payload's first)."""
        self.mode = mode
        self._slot = int(self.bank.slot_of_mode[mode])
        self._gamma_active = self.gamma[self._slot]
        theta = self.bank.estimates[self._slot] if start is None else start
        self._ref = theta.copy() if self.adaptation.sigma_target == "entry" else self._prior[self._slot]
        self._trusted, self._adapting, self._recording, self._provisional = theta.copy(), True, True, None
        z = np.zeros(self.n_state)
        z[: self._p] = theta
        return z

    def select_mode(self, mode: int) -> None:
        """Use ``mode``'s gains and its slot (which slot z is, for V's parameter energy), touching no estimate."""
        super().select_mode(mode)
        self._slot = int(self.bank.slot_of_mode[mode])
        self._gamma_active = self.gamma[self._slot]

    def restart(self, q: FloatArray, v: FloatArray, z: FloatArray,
                pieces: tuple[FloatArray, FloatArray] | None = None) -> None:
        if self.learner is not None:  # (``pieces``: the filter's regressors at (q, q̇), where the caller has them)
            self.learner.restart(self._slot, q, v, self.directions, self.metric_roots, z[: self._p], pieces)
        detector = self.detector
        if detector is not None:
            if detector.started:  # told a mode: the detector follows
                detector.mode = self.mode
            else:  # a saved bank's learnt modes; its created slots belong to the hint they were found under (None: any)
                # new_from "transferred": from the mode it starts in (not a created slot: its prior is a copy)
                if self.detection.new_from == "transferred" and not detector.auto[self.mode]:
                    self.transfer = Transfer(self._prior[self.bank.slot_of_mode], ~detector.auto, self.mode)
                detector.restart(q, v, self.mode, self._mode_estimates(z), self.bank.learnt())
                self._entered = 0.0
                detector.created_under = tuple(self.bank.hints.get(m) for m in self.bank.mode_names)

    def _mode_estimates(self, z: FloatArray) -> FloatArray:
        """Each mode's θ̂ [modes × parameters], the active one from z (settling: the estimate switched to)."""
        out: FloatArray = self.bank.estimates[self.bank.slot_of_mode]
        out[self.mode] = z[: self._p] if self._provisional is None else self._provisional
        if self.transfer is not None and self.detector is not None:  # the declared modes never used: the learnt arm
            self.transfer.predict(out, self.detector.used_for)
        return out

    def observe(
        self, q: FloatArray, v: FloatArray, z: FloatArray, h: float, applied: Applied | None = None,
        torque: FloatArray | None = None, hint: str | None = None, told: bool = False,
    ) -> bool:
        changed = self._learn(q, v, z, h, applied)
        detector = self.detector
        if detector is None or torque is None:
            return changed
        pieces = self.learner.filter.last if self.learner is not None and h > 0.0 else None  # (Y_p, Y_ℓ) at (q, q̇)
        mode = detector.observe(q, v, h, torque, self._mode_estimates(z), hint, pieces, told)
        return self.decided(mode, q, v, z, told) or changed

    def decided(self, mode: int, q: FloatArray, v: FloatArray, z: FloatArray, told: bool = False) -> bool:
        """After the detector chose ``mode`` at (q, q̇): switch where it is not the one in use (z, in place, becomes its
        slot's), then adapt only while the detector trusts the mode (or it was ``told``); whether it switched. A
        learnt mode switched to out of a settled visit adapts provisionally from ``dwell`` (no longer a pick to
        correct) until it settles: as a told law would, but the detector judges it by the estimate switched to, it
        gives that back if left, and z returns to it once settled (the adaptation rejects the delay's tracking
        error; learnt from that error, the slot would drift)."""
        detector = self.detector
        assert detector is not None  # noqa: S101  (only a detecting law decides)
        switched = mode != self.mode
        if switched:  # detected: the slot in use changes, z with it; the old slot gets back the estimate
            used = float(detector.used_for[self.mode])
            if 0.0 < used < detector.settings.learn_time and not self.warned_early:
                self.warned_early = True
                warnings.warn(HealthWarning(
                    f"detection: mode {self.bank.mode_names[self.mode]!r} was left after {used:.3g} s of use, before "
                    f"[detection] learn_time = {detector.settings.learn_time:.3g} s: a mode still being learnt is "
                    "trusted whatever it predicts, so its slot may have learnt from the next mode's data until this "
                    "switch (set learn_time below your visits)"), stacklevel=user_stacklevel())
            self.end_segment(self.mode, self._trusted)  # it had before its prediction went bad (rolled back)
            created = detector.new_payload and bool(detector.auto[mode])  # a slot created: no declared payload
            closest = detector.new_payload and (created or self.detection.new_from == "closest")  # a new payload:
            start = self.bank.estimates[int(self.bank.slot_of_mode[detector.closest])] if closest else None  # it
            if detector.new_payload and not closest and (transfer := self.transfer) is not None:  # the learnt arm
                start = transfer.start(mode, self.bank.estimates[int(self.bank.slot_of_mode[transfer.base])],
                                       self.bounds, self._inertial if self._logdet else None)  # (None: its prior)
            z[:] = self.begin_segment(mode, None if start is None else start.copy())  # starts from the closest model
            if created:
                name = self.bank.mode_names[mode]
                self.bank.found = (*self.bank.found, name)
                self.bank.hints = {**self.bank.hints, name: detector.created_under[mode]}  # replaced: snapshots
            if (learner := self.learner) is not None:  # (its filter's last regressors are at (q, q̇): observe's)
                learner.restart(self._slot, q, v, self.directions, self.metric_roots, z[: self._p], learner.filter.last)
        settling, s = not told and detector.settling, detector.settings
        if switched:  # (out of a visit shorter than settle: a pick corrected or models alternating, not a return)
            settled, self._entered = detector.age - self._entered >= s.settle, detector.age
            self._provisional = z[: self._p].copy() if settling and settled else None
        elif self._provisional is not None and not settling:  # settled (or told): back to the estimate switched to
            z[: self._p], self._provisional = self._provisional, None
            if self.learner is not None:  # (this step's composite gain at it, as the compiled step takes it)
                self.learner.regain(z[: self._p], self.directions)
        self._recording = told or detector.trusts  # (a told mode adapts as a told controller's does)
        self._adapting = self._recording or (self._provisional is not None and detector.since >= s.dwell)
        if self._recording:
            self._trusted = z[: self._p].copy()
        return switched

    def _learn(self, q: FloatArray, v: FloatArray, z: FloatArray, h: float, applied: Applied | None) -> bool:
        learner = self.learner
        if learner is None:
            return False
        learner.observe(q, v, h, applied, z[self._p :] if applied is None else None, self.directions,
                        self.metric_roots, z[: self._p], self._recording)
        return True

    def direction(self, theta: FloatArray, gradient: FloatArray) -> FloatArray:
        """Γ g for the active slot: the diagonal gains, and on the inertial block the log-det metric's γ_b H(θ̂)⁻¹ g."""
        out: FloatArray = self._gamma_active * gradient
        if self._logdet:
            inertial = self._inertial
            out[inertial] = self._body_gain[self._slot, inertial] * consistency.natural_direction(
                theta[inertial], gradient[inertial])
        return out

    def directions(self, theta: FloatArray, rows: FloatArray) -> FloatArray:
        """``direction`` of every row of ``rows`` [m × p] at θ̂, in one batch."""
        out: FloatArray = self._gamma_active * rows
        if self._logdet:
            inertial = self._inertial
            out[:, inertial] = self._body_gain[self._slot, inertial] * consistency.natural_directions(
                theta[inertial], rows[:, inertial])
        return out

    def metric_roots(self, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
        """A root S of the metric (S Sᵀ = Γ) and its pseudo-inverse S⁺ [p × p] for the active slot at θ̂ (block
        diagonal: √γ on the diagonal; with the log-det metric, ``consistency.metric_roots`` per body; frozen
        parameters, Γ = 0, get 0 in both)."""
        gam = self._gamma_active
        root = np.sqrt(gam)
        half = np.diag(root)
        inverse = np.diag(np.where(gam > 0.0, 1.0 / np.where(gam > 0.0, root, 1.0), 0.0))
        if self._logdet:
            inertial = self._inertial
            roots, inverses = consistency.metric_roots(theta[inertial], self._body_gain[self._slot, inertial][::10])
            half[inertial, inertial] = consistency.block_diagonal(roots)
            inverse[inertial, inertial] = consistency.block_diagonal(inverses)
        return half, inverse

    def segment_state(self) -> object:
        learner = self.learner.snapshot() if self.learner is not None else None
        detector = self.detector.snapshot() if self.detector is not None else None
        # a detected switch writes the slot it leaves into the bank within the step (observe): keep the estimates
        estimates = self.bank.estimates.copy() if self.detector is not None else None
        return (self.mode, self._slot, self._gamma_active, self._ref, learner, detector, estimates, self._adapting,
                self._recording, self._provisional, self._entered, self._trusted, self.bank.found, self.bank.hints)

    def restore_segment(self, saved: object) -> None:
        values = cast("tuple[Any, ...]", saved)
        self.mode, self._slot, self._gamma_active, self._ref, learning, detection, estimates = values[:7]
        (self._adapting, self._recording, self._provisional, self._entered, self._trusted, self.bank.found,
         self.bank.hints) = values[7:]
        if self.learner is not None:
            self.learner.restore(learning)
        if self.detector is not None:
            self.detector.restore(detection)
        if estimates is not None:
            self.bank.estimates[:] = estimates

    def error_norm(self, state: LoopState) -> float:
        """‖q − q_d‖ [rad] where a dead zone needs it, else +inf (no work)."""
        if self.adaptation.dead_zone > 0.0:
            return float(np.linalg.norm(state.q - state.q_des))
        return float("inf")

    def update(self, z: FloatArray, gradient: FloatArray, error_norm: float = float("inf")) -> FloatArray:
        """ż [units of z per s]: θ̂̇ from the law's gradient g (θ̂̇ = −Γ g for the plain law) with the learning terms
        and the modifications applied (``error_norm`` ‖q − q_d‖ [rad] for the dead zone), then the rates of z's tail
        (the filter's torque sections [N·m/s], from the law's last torque) where it has one."""
        adaptation = self.adaptation
        learner = self.learner
        p = self._p
        theta = z[:p]
        if learner is not None:
            learner.add_gradient(theta, gradient)
        if error_norm < adaptation.dead_zone or not self._adapting:
            dz = np.zeros(p)
        else:
            dz = -self._gamma_active * gradient
            if self._logdet:
                inertial = self._inertial
                natural = consistency.natural_direction(z[inertial], gradient[inertial])
                dz[inertial] = -self._body_gain[self._slot] * natural
        if adaptation.sigma > 0.0:
            dz -= adaptation.sigma * (theta - self._ref)
        self.bounds.block(theta, dz)
        if learner is None:
            return dz
        return np.concatenate([dz, learner.tail_rate(z[p:], self._tau)])

    def project(self, z: FloatArray) -> None:
        self.bounds.enforce(z[: self._p])

    def post_step(self, z: FloatArray) -> None:
        """Enforce the bounds on θ̂ in place; EstimateConsistencyError if a body left the consistent set
        (EstimateBoundError, its subclass, if its mass sat on its bound)."""
        kernel = native.kernel_of(self) or native.learning_kernel_of(self)  # compiled; a failure: Python says why
        if kernel is not None and z.ndim == 1 and z.flags.c_contiguous and kernel.post_step(z[: self._p]):
            return
        self.bounds.enforce(z[: self._p])
        if self._logdet and not consistency.is_consistent(z[self._inertial]):
            self.bounds.blame(z[: self._p])
            raise EstimateConsistencyError(
                "an estimate left the physically consistent set within one step: the step is too coarse "
                "for this adaptation gain (lower gamma, or shorten the step: dt, or raise control_rate in a "
                "sampled loop)"
            )

    def end_segment(self, mode: int, z: FloatArray) -> None:
        self.bank.estimates[int(self.bank.slot_of_mode[mode])] = z[: self._p]

    @property
    def estimate_shape(self) -> tuple[int, int]:
        return (self.bank.n_slots, self.bank.n_parameters)

    def estimates(self, z: FloatArray) -> FloatArray:
        out = self.bank.estimates.copy()
        out[self._slot] = z[: self._p]
        return out

    def slot_of_mode(self) -> IntArray:
        out: IntArray = self.bank.slot_of_mode
        return out

    def parameter_energy_many(self, trace: Trace, theta_true: FloatArray) -> FloatArray:
        """``parameter_energy`` at every logged sample, batched over samples, slots and bodies."""
        est = trace.estimates  # (S, slots, p)
        samples, slots, _ = est.shape
        first = np.array([int(np.flatnonzero(self.bank.slot_of_mode == s)[0]) for s in range(slots)])
        target = np.broadcast_to(theta_true[first], est.shape).copy()
        active = self.bank.slot_of_mode[trace.mode]
        target[np.arange(samples), active] = theta_true[trace.mode]
        err = est - target
        live = self.gamma > 0.0  # (slots, p)
        if self._logdet:
            live[:, self._inertial] = False
        inverse = np.where(live, 1.0 / np.where(live, self.gamma, 1.0), 0.0)
        value: FloatArray = np.einsum("ksp,sp->k", err**2, inverse)
        if self._logdet:
            inertial = self._inertial
            div = native.bregman(target[:, :, inertial].reshape(-1, 10), est[:, :, inertial].reshape(-1, 10))
            gains = self._body_gain[:, inertial][:, ::10]  # (slots, bodies)
            value += np.sum(2.0 * div.reshape(samples, slots, -1) / gains, axis=(1, 2))
        return value

    def parameter_energy(self, z: FloatArray, theta_true: FloatArray) -> float:
        """Σ_j θ̃_jᵀ Γ_j⁻¹ θ̃_j over the slots, frozen parameters (Γ = 0) left out (analysis only).

        With the log-det metric, the inertial block contributes Σ_b 2 d(π*_b‖π̂_b) / γ_b instead.
        """
        value = 0.0
        est = self.estimates(z)
        for slot in range(self.bank.n_slots):
            modes = np.flatnonzero(self.bank.slot_of_mode == slot)
            target = theta_true[self.mode] if self.mode in modes else theta_true[modes[0]]
            err = est[slot] - target
            live = self.gamma[slot] > 0.0
            if self._logdet:
                live[self._inertial] = False
                inertial = self._inertial
                div = consistency.bregman(target[inertial], est[slot, inertial])
                value += float(np.sum(2.0 * div / self._body_gain[slot, inertial][::10]))
            value += float(np.sum(err[live] ** 2 / self.gamma[slot][live]))
        return value

