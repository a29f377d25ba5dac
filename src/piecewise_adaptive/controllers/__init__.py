"""Control laws, one module per family, their settings and the factory that builds them."""

from piecewise_adaptive.controllers.bank_law import Adaptation, BankLaw
from piecewise_adaptive.controllers.base import Controller, LoopState
from piecewise_adaptive.controllers.computed_torque import (
    AdaptiveComputedTorque,
    ModeGains,
    NominalComputedTorque,
)
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.controllers.factory import LAWS, ControllerBuilder, build_controller
from piecewise_adaptive.controllers.learning import Learner, Learning
from piecewise_adaptive.controllers.settings import ControllerSettings, ModeSettings
from piecewise_adaptive.controllers.slotine_li import PassivityGains, PassivityNominal, SlotineLi

__all__ = [
    "LAWS",
    "Adaptation",
    "AdaptiveComputedTorque",
    "BankLaw",
    "Controller",
    "ControllerBuilder",
    "ControllerSettings",
    "Detection",
    "Learner",
    "Learning",
    "LoopState",
    "ModeGains",
    "ModeSettings",
    "NominalComputedTorque",
    "PassivityGains",
    "PassivityNominal",
    "SlotineLi",
    "build_controller",
]
