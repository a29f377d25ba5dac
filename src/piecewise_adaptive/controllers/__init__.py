"""Control laws, one module per family."""

from piecewise_adaptive.controllers.bank_law import Adaptation, BankLaw
from piecewise_adaptive.controllers.base import Controller
from piecewise_adaptive.controllers.computed_torque import (
    AdaptiveComputedTorque,
    ModeGains,
    NominalComputedTorque,
)
from piecewise_adaptive.controllers.slotine_li import PassivityGains, PassivityNominal, SlotineLi

__all__ = [
    "Adaptation",
    "AdaptiveComputedTorque",
    "BankLaw",
    "Controller",
    "ModeGains",
    "NominalComputedTorque",
    "PassivityGains",
    "PassivityNominal",
    "SlotineLi",
]
