"""The ``[detection]`` settings: how a bank law detects its working mode (``controllers.detection``), checked when
they are made."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import NEW_MODE_STARTS, IntArray, NewModeStart
from piecewise_adaptive.errors import ConfigError, UnknownNameError

#: the most slots detection may create (each costs a model evaluation per step once it is used)
MAX_NEW = 16
#: the names of the created slots: auto-1, auto-2, ...
AUTO_PREFIX = "auto-"


def auto_names(count: int) -> list[str]:
    """The names of ``count`` created slots."""
    return [f"{AUTO_PREFIX}{i + 1}" for i in range(count)]


@dataclass(frozen=True)
class Detection:
    """The ``[detection]`` settings. ``alpha``, ``beta``: weights of the instantaneous and the averaged normalised
    prediction error [-]; ``forgetting`` λ [1/s]; ``hysteresis`` [-] in [0, 1); ``dwell`` [s]; ``bandwidth`` [1/s] of
    the detection filter (well above the tracking loop's ~10 1/s and at most about a fifth of the control rate: 200
    1/s is 5 samples at 1 kHz); ``margin`` [noise floors]: how much a better index must win by; ``hints``: hint name
    -> the modes it allows (e.g. {"closed": ["part", "tool"]}); ``give_hint``: in a simulation, the controller is
    given the hint the true mode belongs to (the gripper's open/closed signal of a real cell). A mode is a candidate
    once it has been in use for ``learn_time`` [s] (its model learnt); when the mode in use and every learnt
    candidate predict worse than ``novelty`` [noise floors] for ``novelty_dwell`` [s], the next mode never used yet is
    taken (a payload not seen before); ``new_from``: it starts from its own initial estimate ("prior", as a told mode
    does: the user declared its payload), from that plus what the mode the loop started in has learnt ("transferred":
    the learnt arm with the declared payload, ``controllers.transfer``; a declared mode never used is also tested by
    that model) or from the estimate of the learnt mode that predicts best then ("closest": for a spare mode whose
    declared payload is only a placeholder). ``new_slots`` [-]: how many slots the controller
    may create beyond the declared modes, named ``auto-1``, ``auto-2``, ... and taken, once the declared modes are
    all used, for a payload no mode explains; a created slot starts from the estimate of the learnt mode that
    predicts best. They are reserved when the controller is built, so that the loop's state keeps its size.
    ``settle`` [s]: after a switch to a learnt mode, its data are not trusted this long (its slot adapts only
    provisionally: ``BankLaw.decided``). ``threshold`` [-]: the log-likelihood ratio a candidate must gather against
    a learnt mode in use to take over (the sequential test of ``change_test``; a step counts at most half of it, so
    a switch takes two steps at least).

    Raises ConfigError (a value out of its range, new_slots > 0 without enabled), UnknownNameError (another
    new_from)."""

    enabled: bool = False
    alpha: float = 1.0
    beta: float = 1.0
    forgetting: float = 100.0
    hysteresis: float = 0.3
    dwell: float = 0.05
    bandwidth: float = 200.0
    margin: float = 3.0
    give_hint: bool = False
    learn_time: float = 2.0
    novelty: float = 10.0
    novelty_dwell: float = 0.1
    new_from: NewModeStart = "prior"
    new_slots: int = 0
    settle: float = 1.0
    threshold: float = 20.0
    hints: Mapping[str, Sequence[str]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("enabled", "give_hint"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"detection {name}", getattr(self, name), "true or false")
        _checks.nonnegative(self.alpha, "detection alpha")
        _checks.nonnegative(self.beta, "detection beta")
        if self.alpha + self.beta <= 0.0:
            raise ConfigError("detection alpha + beta", self.alpha + self.beta, "a positive sum")
        _checks.positive(self.forgetting, "detection forgetting [1/s]")
        _checks.nonnegative(self.dwell, "detection dwell [s]")
        _checks.positive(self.bandwidth, "detection bandwidth [1/s]")
        if not (0.0 <= self.hysteresis < 1.0):
            raise ConfigError("detection hysteresis", self.hysteresis, "a number in [0, 1)")
        _checks.nonnegative(self.margin, "detection margin [noise floors]")
        _checks.nonnegative(self.learn_time, "detection learn_time [s]")
        if not _checks.scalar(self.novelty, "detection novelty [noise floors]") > 1.0:  # (≤ 1: its floor is novel)
            raise ConfigError("detection novelty [noise floors]", self.novelty, "a number above 1")
        _checks.nonnegative(self.novelty_dwell, "detection novelty_dwell [s]")
        _checks.nonnegative(self.settle, "detection settle [s]")
        _checks.positive(self.threshold, "detection threshold [-]")
        _checks.choice(self.new_from, NEW_MODE_STARTS, "detection new_from")
        slots = self.new_slots
        if isinstance(slots, bool) or not isinstance(slots, int) or not 0 <= slots <= MAX_NEW:
            raise ConfigError("detection new_slots", self.new_slots, f"a whole number in 0..{MAX_NEW}")
        if self.give_hint and not self.hints:
            raise ConfigError("detection give_hint", self.give_hint, "false unless hints are given (a hint names the "
                                                                     "modes it allows: hints = {closed = [...]})")
        if self.new_slots and not self.enabled:
            raise ConfigError("detection new_slots", self.new_slots, "0 unless detection is enabled (only a "
                                                                     "detecting controller creates slots)")

    def hint_of(self, mode: str) -> str | None:
        """The first hint whose modes include ``mode`` (None if none does)."""
        return next((hint for hint, modes in self.hints.items() if mode in modes), None)

    def candidates(self, mode_names: Sequence[str]) -> dict[str, IntArray]:
        """Each hint's allowed mode indices; UnknownNameError for a mode the scenario does not have."""
        out = {}
        for hint, modes in self.hints.items():
            for m in modes:
                if m not in mode_names:
                    raise UnknownNameError(f"[detection] hints.{hint} mode", m, list(mode_names))
            out[hint] = np.array([mode_names.index(m) for m in modes], dtype=np.int64)
        return out
