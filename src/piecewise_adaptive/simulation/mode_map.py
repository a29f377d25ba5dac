"""The modes of a run: the plant's (the scenario's, in order) and the slots a detecting controller created.

A plant mode that is not declared (``Mode.declared = False``) has no slot of its own in the controller; a
detecting bank law takes it up in one of its created slots (``auto-1``, ...). A run's ``mode_names`` are the
plant's modes followed by the created slots, so that the true mode and the mode used index one list.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from piecewise_adaptive._typing import IntArray
from piecewise_adaptive.controllers.bank_law import BankLaw
from piecewise_adaptive.controllers.base import Controller
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.modes import Mode


@dataclass(frozen=True)
class ModeMap:
    """``plant``: the plant's mode names; ``controller``: the controller's; ``names``: the run's (plant, then the
    controller's created slots); ``of_controller``: the run index of each controller mode; ``hidden``: the run
    indices of the plant modes the controller is not told."""

    plant: list[str]
    controller: list[str]
    names: list[str]
    of_controller: IntArray
    hidden: list[int]
    created: list[int]  # the controller's indices of the slots it may create

    @classmethod
    def make(cls, modes: Sequence[Mode], controller: Controller) -> ModeMap:
        """The map of a run of ``controller`` on the plant ``modes``; ConfigError if they do not fit together."""
        if not isinstance(controller, Controller):
            raise ConfigError("controller", type(controller).__name__,
                              "a law (Scenario.build_controller(), pa.build_controller); of a RealtimeController, "
                              "pass its .law")
        plant = [m.name for m in modes]
        own = list(controller.bank.mode_names) if isinstance(controller, BankLaw) else plant
        detector = getattr(controller, "detector", None)
        created = [] if detector is None else np.flatnonzero(detector.auto).tolist()  # the detector says which
        hidden = [i for i, m in enumerate(modes) if not m.declared]
        unknown = [n for i, n in enumerate(own) if n not in plant and i not in created]
        if unknown:
            raise ConfigError("controller mode", unknown[0], f"a mode of the plant: {plant}")
        if hidden and not created:
            raise ConfigError(f"mode {plant[hidden[0]]!r} declared", False,
                              "true, or a controller with [detection] new_slots >= 1 (it is not told this mode)")
        names = plant + [n for n in own if n not in plant]
        return cls(plant, own, names, np.array([names.index(n) for n in own], dtype=np.int64), hidden, created)

    def controller_index(self, plant_index: int) -> int:
        """The controller's index of a plant mode it is told; for a hidden one, its first created slot (whose gains
        the controller uses there until it detects the mode)."""
        name = self.plant[plant_index]
        if name in self.controller:
            return self.controller.index(name)
        return self.created[0]
