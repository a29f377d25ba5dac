"""piecewise_adaptive: adaptive control of robot arms whose parameters jump between known modes.

``pa.plotting``, ``pa.viz``, ``pa.studies``, ``pa.identification`` and ``pa.identify`` are imported on first
use (they need matplotlib, meshcat, SciPy's filters or rosbags, or run long studies), so ``import
piecewise_adaptive`` stays light.
"""

import importlib
from collections.abc import Callable
from importlib.metadata import version as _distribution_version
from types import ModuleType

from piecewise_adaptive.controllers import (
    Adaptation,
    AdaptiveComputedTorque,
    BankLaw,
    Controller,
    ControllerSettings,
    Detection,
    Learning,
    LoopState,
    ModeGains,
    ModeSettings,
    NominalComputedTorque,
    PassivityGains,
    PassivityNominal,
    SlotineLi,
    build_controller,
)
from piecewise_adaptive.errors import (
    BankFileError,
    ConfigError,
    DivergenceError,
    EstimateBoundError,
    EstimateConsistencyError,
    EstimateInertiaError,
    HealthError,
    HealthWarning,
    InconsistentEstimateError,
    LogError,
    PiecewiseAdaptiveError,
    ResultFileError,
    RobotLoadError,
    ScenarioError,
    ShapeError,
    SimulationError,
    SingularInertiaError,
    UnknownNameError,
    VizError,
)
from piecewise_adaptive.estimators import ModeBank, Stack
from piecewise_adaptive.loop.realtime import RealtimeController
from piecewise_adaptive.model.energy import energy_regressor, friction_power_regressor
from piecewise_adaptive.model.payloads import Payload
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.modes import Mode, PeriodicSchedule, Schedule, Segment, SwitchTable
from piecewise_adaptive.reference import Reference, Sinusoid
from piecewise_adaptive.result import HealthEvent, Result, RobotRecord, RunInfo, Visit, Visits
from piecewise_adaptive.scenario import Scenario, bundled_scenarios, load_scenario, make_controller
from piecewise_adaptive.simulation import SimulationSettings, simulate, simulate_sampled
from piecewise_adaptive.simulation.settings import HealthSettings
from piecewise_adaptive.sweep import SweepRun, SweepTable, draws, grid, sweep
from piecewise_adaptive.validation import ValidationVisit, ValidationVisits, validation_errors, validation_motion

__version__ = _distribution_version("piecewise_adaptive")

#: attribute -> module imported on first use
_LAZY = {
    "plotting": "piecewise_adaptive.plotting",
    "viz": "piecewise_adaptive.viz",
    "studies": "piecewise_adaptive.studies",
    "reproduction": "piecewise_adaptive.studies.reproduction",
    "comparison": "piecewise_adaptive.studies.comparison",
    "robustness": "piecewise_adaptive.studies.robustness",
    "identification": "piecewise_adaptive.identification",
}
#: function -> its module, imported on first use (SciPy's filters and rosbags load only for identification)
_LAZY_FUNCTIONS = {"identify": "piecewise_adaptive.identification.pipeline"}


def __getattr__(name: str) -> ModuleType | Callable[..., object]:
    """``pa.plotting``, ``pa.viz``, ``pa.studies`` (and the studies by name), ``pa.identification`` and
    ``pa.identify`` on first use."""
    if name in _LAZY:
        return importlib.import_module(_LAZY[name])
    if name in _LAZY_FUNCTIONS:
        function: Callable[..., object] = getattr(importlib.import_module(_LAZY_FUNCTIONS[name]), name)
        return function
    raise AttributeError(f"module 'piecewise_adaptive' has no attribute {name!r}")


__all__ = [
    "Adaptation",
    "AdaptiveComputedTorque",
    "BankFileError",
    "BankLaw",
    "ConfigError",
    "Controller",
    "ControllerSettings",
    "Detection",
    "DivergenceError",
    "EstimateBoundError",
    "EstimateConsistencyError",
    "EstimateInertiaError",
    "HealthError",
    "HealthEvent",
    "HealthSettings",
    "HealthWarning",
    "InconsistentEstimateError",
    "Learning",
    "LogError",
    "LoopState",
    "Mode",
    "ModeBank",
    "ModeGains",
    "ModeSettings",
    "NominalComputedTorque",
    "PassivityGains",
    "PassivityNominal",
    "Payload",
    "PeriodicSchedule",
    "PiecewiseAdaptiveError",
    "RealtimeController",
    "Reference",
    "Result",
    "ResultFileError",
    "Robot",
    "RobotLoadError",
    "RobotRecord",
    "RunInfo",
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
    "Stack",
    "SweepRun",
    "SweepTable",
    "SwitchTable",
    "UnknownNameError",
    "ValidationVisit",
    "ValidationVisits",
    "Visit",
    "Visits",
    "VizError",
    "__version__",
    "build_controller",
    "bundled_scenarios",
    "draws",
    "energy_regressor",
    "friction_power_regressor",
    "grid",
    "load_scenario",
    "make_controller",
    "simulate",
    "simulate_sampled",
    "sweep",
    "validation_errors",
    "validation_motion",
]
