"""What a user chooses about a law: its kind, gains, adaptation gain and modifications (validated here, once)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import (
    CONSISTENCIES,
    CONTROLLER_KINDS,
    ESTIMATE_SOURCES,
    GAMMA_CONVENTIONS,
    RENAMED_KINDS,
    SIGMA_TARGETS,
    Consistency,
    ControllerKind,
    EstimateSource,
    GammaConvention,
    LearningMethod,
    SigmaTarget,
)
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.controllers.learning import Learning
from piecewise_adaptive.errors import ConfigError

#: Groups ``freeze`` accepts besides single parameter names.
FREEZE_GROUPS = ("armature", "friction")


@dataclass(frozen=True)
class ModeSettings:
    """Per-mode gains; None means the controller-wide value (TOML ``[controller.modes.NAME]``)."""

    k0: Any = None
    k1: Any = None
    gamma: Any = None
    lam: Any = None
    kd: Any = None
    kd_bandwidth: Any = None


@dataclass(frozen=True)
class ControllerSettings:
    """Which law and its gains; the Python names of the TOML ``[controller]`` keys.

    ``k0`` = K0 [1/s²], ``k1`` = K1 [1/s], ``q_weight`` = Q (computed torque); ``lam`` = Lambda [1/s],
    ``kd_bandwidth`` = KD_bandwidth [1/s]: K_D = kd_bandwidth · D̂_i(q0), the inertia of the model mode i
    starts with (its slot's θ̂_i(0); the first mode's for a single estimate), so that s decays at that
    rate on any arm; ``kd`` = KD [N·m·s/rad], an absolute K_D that, when given,
    replaces the bandwidth (Slotine–Li); ``gamma`` = Γ, which multiplies in θ̂̇ = −Γ(D̂⁻¹W)ᵀBᵀPe
    (or divides, ``gamma_convention = "inverse"``); ``estimate_source``/``estimate_scale`` =
    ``initial_estimate = {source, scale}``; ``modes`` = ``[controller.modes.NAME]``. The other
    names are the TOML keys themselves. ``Scenario.from_dict`` takes the TOML names in Python.
    """

    kind: ControllerKind = "mode_bank"
    k0: Any = 100.0
    k1: Any = 20.0
    q_weight: Any = 1.0
    lam: Any = 10.0
    kd: Any = None
    kd_bandwidth: Any = 10.0
    gamma: Any = 1.0
    gamma_convention: GammaConvention = "multiply"
    freeze: tuple[str, ...] = ()
    estimate_source: EstimateSource = "true"
    estimate_scale: float = 0.8
    modes: Mapping[str, ModeSettings] = field(default_factory=dict)
    consistency: Consistency = "logdet"
    gamma_scale: float = 1.0
    gamma_floor: float = 0.1
    sigma: float = 0.0
    sigma_target: SigmaTarget = "entry"
    dead_zone: float = 0.0
    bounds: Mapping[str, Sequence[float]] = field(default_factory=dict)
    learning: LearningMethod = "gradient"
    filter_bandwidth: float = 10.0
    prediction_rate: float = 5.0
    stack_size: int = 0
    stack_rate: float = 20.0
    detection: Detection = field(default_factory=Detection)

    def __post_init__(self) -> None:
        if isinstance(self.kind, str) and self.kind in RENAMED_KINDS:  # a list would not hash
            new = RENAMED_KINDS[self.kind]
            warnings.warn(
                f"controller kind {self.kind!r} is now called {new!r}; the old name goes in 0.3.0",
                FutureWarning, stacklevel=3,
            )
            object.__setattr__(self, "kind", new)
        _checks.choice(self.kind, CONTROLLER_KINDS, "controller kind")
        _checks.choice(self.gamma_convention, GAMMA_CONVENTIONS, "gamma_convention")
        _checks.choice(self.estimate_source, ESTIMATE_SOURCES, "initial_estimate source")
        _checks.choice(self.consistency, CONSISTENCIES, "consistency")
        _checks.choice(self.sigma_target, SIGMA_TARGETS, "sigma_target")
        _checks.scalar(self.estimate_scale, "initial_estimate scale")
        _checks.positive(self.gamma_scale, "gamma_scale")
        _checks.nonnegative(self.gamma_floor, "gamma_floor")
        _checks.nonnegative(self.sigma, "sigma [1/s]")
        _checks.nonnegative(self.dead_zone, "dead_zone [rad]")
        if self.learning != "gradient" and not self.is_adaptive:
            raise ConfigError("learning", self.learning, f"'gradient' for controller kind {self.kind!r} (no estimate)")
        self.learning_settings()  # checks the learning keys

    def learning_settings(self) -> Learning:
        """The ``learning`` keys as the laws take them."""
        return Learning(self.learning, self.filter_bandwidth, self.prediction_rate, self.stack_size, self.stack_rate)

    @property
    def is_bank(self) -> bool:
        """One estimate per mode (mode_bank, slotine_li_bank)."""
        return self.kind in ("mode_bank", "slotine_li_bank")

    @property
    def is_adaptive(self) -> bool:
        """The law has estimates (every kind but the two nominal ones)."""
        return self.kind not in ("nominal", "passivity_nominal")
