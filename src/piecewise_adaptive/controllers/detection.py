"""Modes detected, not told: the bank's estimates as a bank of models, the best predictor of the measured torques
taken as the active mode (multiple-model identification, Narendra & Balakrishnan, IEEE TAC 1997).

Each mode's model predicts the torque through the momentum balance ṗ = u − β(q, q̇) (no q̈) over each step of a
digital loop; its filtered residual [N·m], normalised by the torque, gives an index J_i, and the controller uses the
candidate with the smallest one, with hysteresis, a margin over the noise floor and a dwell time against chattering.
A mode predicting worse than ``novelty`` times its own floor is distrusted and does not adapt; one no learnt model
explains takes up a mode never used (a new payload). The residual, the switching rule and the failures behind each
default: docs/site/explanation/detection.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, cast

import numpy as np

from piecewise_adaptive._typing import FloatArray, IntArray
from piecewise_adaptive.controllers.change_test import ChangeTest, carried
from piecewise_adaptive.controllers.detection_settings import MAX_NEW, Detection, auto_names
from piecewise_adaptive.controllers.momentum import MomentumRegressor, mean_sign
from piecewise_adaptive.errors import UnknownNameError
from piecewise_adaptive.model.robot import Robot

__all__ = ["MAX_NEW", "RESOLUTION", "Detection", "Detector", "auto_names"]

#: the lowest floor [-]: no model is trusted to predict the torque better than 0.1 % of its RMS (an index of 1e-6),
#: however well it has done. Learnt to 0.02 % (a floor of 2e-7 on the UR5 cycle), a model's ordinary residual
#: after a switch stayed above 10 floors for longer than novelty_dwell, and a spare mode was taken up for a payload
#: that was not there.
RESOLUTION = 1e-6


def _union(k: int, a: IntArray, b: IntArray | int) -> IntArray:
    """The sorted union of two sets of mode indices in 0..k (``np.union1d`` without its sort)."""
    mask = np.zeros(k, dtype=bool)
    mask[a] = True
    mask[b] = True
    return np.flatnonzero(mask)


class Detector:
    """The residuals and indices J_i of every mode and the decision; state replaced, never changed in place."""

    def __init__(self, robot: Robot, settings: Detection, mode_names: Sequence[str]) -> None:
        self.settings = settings
        self.robot = robot
        self.mode_names = list(mode_names)
        k = len(self.mode_names)
        #: the slots detection may create: the last ``new_slots`` modes
        self.auto = np.arange(k) >= k - settings.new_slots
        self.allowed = settings.candidates(self.mode_names)
        self._all = np.arange(k)  # the modes no hint limits
        self.regressor = MomentumRegressor(robot)  # every mode's p and β: Y_p θ̂_i, −Y_ℓ θ̂_i (no model per mode)
        coulomb = robot.layout.coulomb
        self._smooth = robot.n_parameters if coulomb is None else coulomb.start  # the columns before F_c (the last)
        self._coulomb_of = coulomb  # F_c's columns (None: no friction), averaged over each step apart (mean_sign)
        self.started = False
        self.mode = 0
        self._reset(np.zeros(robot.nv), np.zeros(robot.nv), np.zeros((len(self.mode_names), robot.n_parameters)))

    def _reset(self, q: FloatArray, v: FloatArray, estimates: FloatArray) -> None:
        k, n = len(self.mode_names), self.robot.nv
        self.p_last, self.beta_last = self._balances(estimates, *self.regressor.at(q, v))
        self.v_last = self.v_before = self.v_oldest = v.copy()
        self.w_p = np.zeros((k, n))
        self.w_beta = np.zeros((k, n))
        self.w_u = np.zeros(n)
        self.memory = np.zeros(k)
        self.index = np.zeros(k)  # J_i
        self.power = 0.0  # running mean of ‖avg u‖² [N²·m²]
        self.floors = np.full(k, np.nan)  # each learnt mode's index while it explains the motion, over ~1 s (NaN: none)
        self.since = math.inf  # [s] since the last switch
        self.left = -1  # the mode the last switch left (-1: none yet)
        self.age = 0.0  # [s] since the start
        self.used_for = np.zeros(k)  # [s] each mode has been in use
        self.alone = False
        self.unexplained = 0.0  # [s] every learnt model has predicted worse than the novelty threshold
        self.closest = -1  # the learnt mode that predicted best when the last new payload was taken up (-1: none)
        self.created_under: tuple[str | None, ...] = (None,) * k  # the hint under which each created slot was taken
        self.new_payload = False  # whether the last observe took up a new payload (a mode never used)
        self.test = ChangeTest(k, 2, n)  # the switch between learnt modes: the raw and the filtered residual

    def _balances(self, estimates: FloatArray, momentum: FloatArray, rest: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Every mode's p = D_i(q) q̇ [N·m·s] and β = g_i(q) + F_v,i q̇ − C_i(q, q̇)ᵀq̇ [N·m] [modes × joints] from the
        ``estimates`` [modes × parameters] and the regressors (Y_p, Y_ℓ) at (q, q̇) (the Coulomb term apart)."""
        smooth = self._smooth  # (einsum, not BLAS: two modes of one model get the same bits, a tie the first mode)
        p: FloatArray = np.einsum("ip,jp->ij", estimates, momentum)
        beta: FloatArray = -np.einsum("ip,jp->ij", estimates[:, :smooth], rest[:, :smooth])
        return p, beta

    def restart(
        self, q: FloatArray, v: FloatArray, mode: int, estimates: FloatArray, learnt: Sequence[bool] | None = None,
    ) -> None:
        """The loop starts at (q, q̇) using ``mode``; ``estimates`` [modes × parameters] is each mode's θ̂;
        ``learnt``: the modes whose estimates were learnt before (a bank from an earlier shift), candidates at once."""
        self._reset(q, v, estimates)
        if learnt is not None:
            self.used_for = np.where(np.asarray(learnt, dtype=bool), self.settings.learn_time, 0.0)
        self.mode, self.started = mode, True

    def observe(
        self, q: FloatArray, v: FloatArray, h: float, torque: FloatArray, estimates: FloatArray,
        hint: str | None = None, pieces: tuple[FloatArray, FloatArray] | None = None, told: bool = False,
    ) -> int:
        """Absorb a step of h [s] under the held ``torque`` [N·m] that ended at (q, q̇); return the mode to use (the
        one in use if ``told``). ``pieces``: (Y_p, Y_ℓ) at (q, q̇) where the caller has them, else computed here."""
        if hint is not None and hint not in self.allowed:
            raise UnknownNameError("detection hint", hint, sorted(self.allowed))
        s = self.settings
        k = len(self.mode_names)
        self.new_payload = False
        p, beta = self._models_at(q, v, estimates, pieces)
        beta_step = 0.5 * (beta + self.beta_last)  # β over the step [N·m]
        if self._coulomb_of is not None:  # F_c times the mean sign of a q̇ linear over the step
            beta_step += estimates[:, self._coulomb_of] * mean_sign(self.v_last, v)
        dp = p - self.p_last
        raw = dp / h + beta_step - torque  # each step's own residual [N·m]
        keep = math.exp(-s.bandwidth * h)
        self.w_p = keep * self.w_p + ((1.0 - keep) / h) * dp
        self.w_beta = keep * self.w_beta + (1.0 - keep) * beta_step
        self.w_u = keep * self.w_u + (1.0 - keep) * torque
        self.test.measure_velocity(v - 3.0 * self.v_last + 3.0 * self.v_before - self.v_oldest, h)
        self.p_last, self.beta_last = p, beta
        self.v_last, self.v_before, self.v_oldest = v.copy(), self.v_last, self.v_before
        residual = self.w_p + self.w_beta - self.w_u
        forget = math.exp(-s.forgetting * h)
        self.power = forget * self.power + (1.0 - forget) * float(self.w_u @ self.w_u)
        e2 = np.einsum("ij,ij->i", residual, residual) / (self.power + 1e-12)
        self.memory = forget * self.memory + (1.0 - forget) * e2
        before = float(self.index[self.mode])
        self.index = s.alpha * e2 + s.beta * self.memory
        self.since += h
        self.age += h
        slow = math.exp(-h)
        self.used_for[self.mode] += h
        if told:  # (filters and clocks only)
            return self.mode
        allowed = self.modes_allowed(hint, k)
        self.alone = allowed.size == 1  # the hint leaves no other mode: nothing to distrust the one in use for
        learnt = allowed[self.used_for[allowed] >= s.learn_time]
        if hint is not None and not np.any(allowed == self.mode):  # the hint rules the mode in use out: the best
            # mode it allows, now
            untaken = self.auto[allowed] & (self.used_for[allowed] == 0.0)  # their indices are copies: not models yet
            pool = learnt if learnt.size else allowed[~untaken]
            if pool.size:
                self.left = self.mode
                self.mode, self.since, self.unexplained = int(pool[np.argmin(self.index[pool])]), 0.0, 0.0
                self.test.reset()
            elif allowed.size:  # only created slots not taken up: a new payload under it, from the closest learnt one
                known = np.flatnonzero(self.used_for >= s.learn_time)
                self.closest = int(known[np.argmin(self.index[known])]) if known.size else self.mode
                self.left = self.mode
                self.mode, self.since, self.unexplained, self.new_payload = int(allowed[0]), 0.0, 0.0, True
                self._create(self.mode, self.closest, hint)
                self.test.reset()
            return self.mode  # (a hint that allows no slot any more: the mode in use is kept)
        if self.age < 1.0 / s.bandwidth + 1.0 / s.forgetting:  # the filters are still filling
            return self.mode
        candidates = _union(k, learnt, self.mode)
        current = float(self.index[self.mode])
        if self.used_for[self.mode] >= s.learn_time:  # its floor, from learnt models only (not one being learnt)
            own = float(self.floors[self.mode])
            if math.isnan(own) or current <= s.novelty * own:
                self._set_floor(self.mode, current if math.isnan(own) else slow * own + (1.0 - slow) * current)
        floor = self.noise
        explained = bool(np.any(self.index[candidates] <= s.novelty * self._reference(candidates, floor)))
        learning = self.used_for[self.mode] < s.learn_time  # a mode being learnt is expected to predict badly
        # an index still falling at half the forgetting rate or faster is the filters forgetting the last switch:
        # the better the model, the lower its floor and the longer that takes (about 0.1 s for 1e5 floors)
        settling = current < before * math.sqrt(forget)  # sqrt(exp(−λh)): half the forgetting rate
        if explained or learning:
            self.unexplained = 0.0
        elif not settling:
            self.unexplained += h
        fresh = allowed[self.used_for[allowed] == 0.0]
        if self.unexplained >= s.novelty_dwell:
            if fresh.size:  # a mode never used yet: a new payload, from the closest learnt mode's estimate
                self.closest = int(candidates[np.argmin(self.index[candidates])])
                self.left = self.mode
                self.mode, self.since, self.unexplained, self.new_payload = int(fresh[0]), 0.0, 0.0, True
                if self.auto[self.mode]:
                    self._create(self.mode, self.closest, hint)
                self.test.reset()
                return self.mode
            if int(candidates[np.argmin(self.index[candidates])]) == self.mode:  # none better, none new: the motion
                self._set_floor(self.mode, current)  # changed, not the mode; its model is the best there is
                self.unexplained = 0.0
        if self.used_for[self.mode] >= s.learn_time:
            used = self.used_for[allowed]  # a mode used for less than learn_time (a visit cut short), by what it learnt
            tested = _union(k, learnt, allowed[(used > 0.0) & (used < s.learn_time)])
            if s.new_from != "closest":  # and a declared mode never used, by the model its prior gives
                tested = _union(k, tested, fresh[~self.auto[fresh]])
            residuals = np.stack([raw, residual], axis=1)
            # learnt models carried (a prior's errors are its own, not the noise's: carried, the box's took our arm's
            # tool's visit); with new_from "transferred" the declared ones never used too (the learnt arm's models)
            moved = tested[((self.used_for[tested] > 0.0) | (s.new_from == "transferred")) & (tested != self.mode)]
            if moved.size and self.test.ready(self.mode):
                inertias = self.regressor.inertias(q, estimates)
                share = self.test.share(self.mode, inertias[self.mode], h)
                residuals = carried(inertias, self.mode, residuals, moved, share)
            if self._tested(residuals, keep, h, tested, current):
                return self.mode
        best = int(candidates[np.argmin(self.index[candidates])])  # (the mode in use itself: never better, below)
        gain = self.index[self.mode] - self.index[best]
        better = self.index[best] < (1.0 - s.hysteresis) * self.index[self.mode] and gain > s.margin * floor
        if self.used_for[self.mode] < s.learn_time:  # a mode still being learnt is left only for one that explains
            better = better and bool(self.index[best] <= s.novelty * self._reference_of(best))
        if better and self.since >= s.dwell:
            self.left = self.mode
            self.mode, self.since = best, 0.0
        return self.mode

    def _tested(self, residuals: FloatArray, keep: float, h: float, candidates: IntArray, current: float) -> bool:
        """A learnt mode in use: measure its noise while it explains the motion (``current``: its index), and once
        measured take the sequential test against the ``candidates`` on the raw and the filtered
        ``residuals`` [modes × 2 × joints] [N·m] (switching if one wins). Returns whether the test decided the step."""
        s = self.settings
        if current <= s.novelty * self._reference_of(self.mode):
            self.test.measure(self.mode, residuals[self.mode], h, RESOLUTION * self.power / self.robot.nv)
        if not self.test.ready(self.mode):
            return False
        scales = np.array([1.0, (1.0 - keep) / (1.0 + keep)])  # a filtered sample holds (1 − e)/(1 + e) of one
        winners = self.test.update(self.mode, residuals, scales, candidates, s.threshold)
        learnt = winners[self.used_for[winners] >= s.learn_time]  # most evidence; of priors, the first declared
        settled = self.since >= s.dwell
        if not settled:  # within the dwell, a learnt mode that the raw channel picks (the filtered channel still
            # remembers the samples before the last switch), but not the one that switch left: a first pick corrected
            # (a heavy return taken for a lighter mode was left 50 ms late), not two wrong models alternating
            learnt = learnt[(self.test.evidence[learnt, 0] >= s.threshold) & (learnt != self.left)]
            winners = learnt
        if winners.size:
            winner = self.test.strongest(learnt, channels=2 if settled else 1) if learnt.size else int(winners[0])
            self.new_payload = bool(self.used_for[winner] == 0.0)  # a declared mode's first use: its own prior
            self.closest = self.mode if self.new_payload else self.closest
            self.left = self.mode
            self.mode, self.since, self.unexplained = winner, 0.0, 0.0
            self.test.reset()
        return True

    def _models_at(self, q: FloatArray, v: FloatArray, estimates: FloatArray,
                   pieces: tuple[FloatArray, FloatArray] | None) -> tuple[FloatArray, FloatArray]:
        """p_i and β_i of every mode's model at (q, q̇); a created slot not taken up yet keeps its (copied) values."""
        p, beta = self._balances(estimates, *(self.regressor.at(q, v) if pieces is None else pieces))
        if not self.settings.new_slots:
            return p, beta
        idle = self.auto & (self.used_for == 0.0)
        idle[self.mode] = False  # a slot just taken up (in use for no time yet)
        p[idle], beta[idle] = self.p_last[idle], self.beta_last[idle]
        return p, beta

    def modes_allowed(self, hint: str | None, k: int) -> IntArray:
        """The modes a hint allows: its declared ones, the created slots taken up under it or under no known hint,
        the slots not taken up."""
        if hint is None:
            return self._all
        if not self.settings.new_slots:
            return self.allowed[hint]
        # (a slot of unknown hint, created without one or loaded from a bank file, which keeps no hints: under any)
        mine = [i for i in np.flatnonzero(self.auto) if self.created_under[i] in (None, hint)]
        return np.union1d(self.allowed[hint], np.array(mine, dtype=np.int64))

    def _create(self, slot: int, source: int, hint: str | None) -> None:
        """A created slot taken up: its model will carry ``source``'s estimate, so its filters start from source's."""
        for name in ("p_last", "beta_last", "w_p", "w_beta", "memory", "index"):
            values = getattr(self, name).copy()  # replaced, never changed in place (snapshots hold the old arrays)
            values[slot] = values[source]
            setattr(self, name, values)
        self.test.copy_slot(slot, source)
        under = list(self.created_under)
        under[slot] = hint
        self.created_under = tuple(under)

    @property
    def trusts(self) -> bool:
        """Whether the mode in use explains the motion (its index within ``novelty`` noise floors), or is still being
        learnt (in use for less than ``learn_time``): only then are its data trusted. A learnt mode whose prediction
        goes bad is probably no longer the active one: learning from that data would corrupt it. For ``settle`` [s]
        after a switch to a learnt mode they are not trusted either (``settling``): the tracking error that the
        detection delay left behind drives the adaptation (Slotine–Li's gradient turns the energy of s into
        parameter error) until it dies out, so the law adapts then only provisionally (``BankLaw.decided``)."""
        if self._learning:
            return True
        if self.since < self.settings.settle:  # a learnt mode just switched to
            return False
        return bool(self.index[self.mode] <= self.settings.novelty * self._reference_of(self.mode))

    @property
    def settling(self) -> bool:
        """Whether the mode in use is a learnt one switched to less than ``settle`` [s] ago."""
        return self.since < self.settings.settle and not self._learning

    @property
    def _learning(self) -> bool:
        """Whether the loop is warming up, the mode in use still being learnt, or the only one."""
        s = self.settings
        return self.age < 1.0 / s.bandwidth + 1.0 / s.forgetting or self.used_for[self.mode] < s.learn_time or \
            self.alone

    @property
    def noise(self) -> float:
        """The noise floor: the smallest of the learnt modes' floors (0 while none has one)."""
        known = self.floors[~np.isnan(self.floors)]
        return float(known.min()) if known.size else 0.0

    def _set_floor(self, mode: int, value: float) -> None:
        floors = self.floors.copy()  # replaced, never changed in place (snapshots hold the old array)
        floors[mode] = max(value, RESOLUTION)
        self.floors = floors

    def _reference(self, modes: IntArray, noise: float) -> FloatArray:
        """What each mode's index is judged against: its own floor (a model is as good as it has been), the noise
        floor ``noise`` (``self.noise``) for a mode with none yet, and +inf while no mode has one (everything explains
        the motion then)."""
        if np.all(np.isnan(self.floors)):
            return np.full(modes.shape, np.inf)
        own = self.floors[modes]
        out: FloatArray = np.where(np.isnan(own), noise, own)
        return out

    def _reference_of(self, mode: int) -> float:
        """``_reference`` of one mode, without building arrays (it runs at every control sample)."""
        own = float(self.floors[mode])
        return own if not math.isnan(own) else math.inf if np.all(np.isnan(self.floors)) else self.noise

    def snapshot(self) -> object:
        return (self.v_last, self.v_before, self.v_oldest, self.p_last, self.beta_last, self.w_p, self.w_beta,
                self.w_u, self.memory, self.index, self.power, self.floors, self.since, self.age, self.mode,
                self.started, self.used_for.copy(), self.unexplained, self.alone, self.created_under, self.left,
                *self.test.snapshot())

    def restore(self, saved: object) -> None:
        values = cast("tuple[Any, ...]", saved)
        (self.v_last, self.v_before, self.v_oldest, self.p_last, self.beta_last, self.w_p, self.w_beta, self.w_u,
         self.memory, self.index, self.power, self.floors, self.since, self.age, self.mode, self.started,
         self.used_for, self.unexplained, self.alone, self.created_under, self.left) = values[:21]
        self.test.restore(values[21:])
        self.used_for = self.used_for.copy()  # observe adds to it in place: the snapshot may be restored again
