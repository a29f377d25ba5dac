"""Control laws, one module per family."""

from piecewise_adaptive.controllers.base import Controller
from piecewise_adaptive.controllers.computed_torque import (
    AdaptiveComputedTorque,
    ModeGains,
    NominalComputedTorque,
)

__all__ = ["AdaptiveComputedTorque", "Controller", "ModeGains", "NominalComputedTorque"]
