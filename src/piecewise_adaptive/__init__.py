"""piecewise_adaptive: adaptive control of robot arms whose parameters jump between known modes."""

from piecewise_adaptive.controllers import (
    Adaptation,
    AdaptiveComputedTorque,
    BankLaw,
    Controller,
    ModeGains,
    NominalComputedTorque,
    PassivityGains,
    PassivityNominal,
    SlotineLi,
)
from piecewise_adaptive.errors import (
    BankFileError,
    ConfigError,
    DivergenceError,
    InconsistentEstimateError,
    PiecewiseAdaptiveError,
    RobotLoadError,
    ScenarioError,
    ShapeError,
    SimulationError,
    SingularInertiaError,
    UnknownNameError,
)
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.modes import Mode, PeriodicSchedule, Schedule, Segment, SwitchTable
from piecewise_adaptive.realtime import RealtimeController, make_controller
from piecewise_adaptive.reference import Reference, Sinusoid
from piecewise_adaptive.result import Result, Visit, Visits
from piecewise_adaptive.robot import Robot
from piecewise_adaptive.scenario import ControllerSettings, ModeSettings, Scenario, bundled_scenarios, load_scenario
from piecewise_adaptive.simulate import SimulationSettings, simulate

__version__ = "0.1.0"


def __getattr__(name: str) -> object:
    """``pa.viz`` on first use: it imports meshcat, which the rest of the library does not need."""
    if name == "viz":
        import importlib  # noqa: PLC0415

        return importlib.import_module("piecewise_adaptive.viz")
    raise AttributeError(f"module 'piecewise_adaptive' has no attribute {name!r}")

__all__ = [
    "Adaptation",
    "AdaptiveComputedTorque",
    "BankFileError",
    "BankLaw",
    "ConfigError",
    "Controller",
    "ControllerSettings",
    "DivergenceError",
    "InconsistentEstimateError",
    "Mode",
    "ModeBank",
    "ModeGains",
    "ModeSettings",
    "NominalComputedTorque",
    "PassivityGains",
    "PassivityNominal",
    "PeriodicSchedule",
    "PiecewiseAdaptiveError",
    "RealtimeController",
    "Reference",
    "Result",
    "Robot",
    "RobotLoadError",
    "Scenario",
    "ScenarioError",
    "Schedule",
    "Segment",
    "ShapeError",
    "SimulationError",
    "SimulationSettings",
    "SingularInertiaError",
    "Sinusoid",
    "SlotineLi",
    "SwitchTable",
    "UnknownNameError",
    "Visit",
    "Visits",
    "__version__",
    "bundled_scenarios",
    "load_scenario",
    "make_controller",
    "simulate",
]
