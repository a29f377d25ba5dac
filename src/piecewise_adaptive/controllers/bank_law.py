"""Shared machinery of the adaptive laws: a ModeBank, per-slot gains Γ, and the θ̃ part of V."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from piecewise_adaptive import _checks
from piecewise_adaptive.controllers.base import Controller
from piecewise_adaptive.errors import ConfigError, ShapeError
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.robot import Robot

FloatArray = NDArray[np.float64]


class BankLaw(Controller):
    """An adaptive law whose state z is the active slot's estimate θ̂, with diagonal gains Γ per slot."""

    def __init__(self, robot: Robot, bank: ModeBank, gains: Sequence[object], gamma: ArrayLike, kind: str) -> None:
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
        self.n_state = p
        self.mode = 0
        self._slot = int(bank.slot_of_mode[0])
        self._gamma_active: FloatArray = gam[self._slot]

    def begin_segment(self, mode: int) -> FloatArray:
        self.mode = mode
        self._slot = int(self.bank.slot_of_mode[mode])
        self._gamma_active = self.gamma[self._slot]
        z: FloatArray = self.bank.estimates[self._slot].copy()
        return z

    def end_segment(self, mode: int, z: FloatArray) -> None:
        self.bank.estimates[int(self.bank.slot_of_mode[mode])] = z

    @property
    def estimate_shape(self) -> tuple[int, int]:
        return (self.bank.n_slots, self.bank.n_parameters)

    def estimates(self, z: FloatArray) -> FloatArray:
        out = self.bank.estimates.copy()
        out[self._slot] = z
        return out

    def parameter_energy(self, z: FloatArray, theta_true: FloatArray) -> float:
        """Σ_j θ̃_jᵀ Γ_j⁻¹ θ̃_j over the slots, frozen parameters (Γ = 0) left out (analysis only)."""
        value = 0.0
        est = self.estimates(z)
        for slot in range(self.bank.n_slots):
            modes = np.flatnonzero(self.bank.slot_of_mode == slot)
            target = theta_true[self.mode] if self.mode in modes else theta_true[modes[0]]
            err = est[slot] - target
            live = self.gamma[slot] > 0.0
            value += float(np.sum(err[live] ** 2 / self.gamma[slot][live]))
        return value
