"""Types shared by the modules: float arrays and the option names, as ``Literal`` types mypy checks."""

from __future__ import annotations

from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Control laws. Computed torque (reads q̈): "nominal", "computed_torque" (one shared estimate),
#: "mode_bank" (one estimate per mode). Slotine–Li (no q̈): "passivity_nominal", "slotine_li",
#: "slotine_li_bank". "adaptive" is the old name of "computed_torque" (accepted, with a warning).
ControllerKind = Literal[
    "nominal", "computed_torque", "mode_bank", "passivity_nominal", "slotine_li", "slotine_li_bank"
]
Consistency = Literal["logdet", "none"]
SigmaTarget = Literal["entry", "prior"]
GammaConvention = Literal["multiply", "inverse"]
EstimateSource = Literal["true", "robot"]
ControlMode = Literal["continuous", "sampled"]
PlantKind = Literal["model", "mujoco"]
AccelerationSource = Literal["exact", "finite_difference", "noisy"]
Integrator = Literal["rk45", "rk4"]
#: How a slot learns: the tracking error only, + the filtered torque equation, + a history stack per slot.
LearningMethod = Literal["gradient", "composite", "concurrent"]
#: Where a mode taken up as a new payload starts: the closest learnt mode's estimate, its own initial one, or that plus
#: what the mode the loop started in learnt (controllers.transfer).
NewModeStart = Literal["closest", "prior", "transferred"]

CONTROLLER_KINDS: tuple[str, ...] = get_args(ControllerKind)
CONSISTENCIES: tuple[str, ...] = get_args(Consistency)
SIGMA_TARGETS: tuple[str, ...] = get_args(SigmaTarget)
GAMMA_CONVENTIONS: tuple[str, ...] = get_args(GammaConvention)
ESTIMATE_SOURCES: tuple[str, ...] = get_args(EstimateSource)
CONTROL_MODES: tuple[str, ...] = get_args(ControlMode)
PLANT_KINDS: tuple[str, ...] = get_args(PlantKind)
ACCELERATION_SOURCES: tuple[str, ...] = get_args(AccelerationSource)
INTEGRATORS: tuple[str, ...] = get_args(Integrator)
LEARNING_METHODS: tuple[str, ...] = get_args(LearningMethod)
NEW_MODE_STARTS: tuple[str, ...] = get_args(NewModeStart)

#: Old names still accepted, with a FutureWarning: old -> new.
RENAMED_KINDS: dict[str, str] = {"adaptive": "computed_torque"}
#: What a RealtimeController's tau_meas is: a sensor's sample at t (linear between samples), or the torque held over
#: the period that ends at t.
MeasuredTorque = Literal["sampled", "held"]
MEASURED_TORQUES: tuple[MeasuredTorque, ...] = ("sampled", "held")
