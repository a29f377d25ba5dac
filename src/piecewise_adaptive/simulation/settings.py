"""How a run is simulated: step, duration, logging, and what the plant has that the model lacks."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import (
    ACCELERATION_SOURCES,
    CONTROL_MODES,
    INTEGRATORS,
    PLANT_KINDS,
    AccelerationSource,
    ControlMode,
    FloatArray,
    Integrator,
    PlantKind,
)
from piecewise_adaptive.errors import ConfigError, UnknownNameError

#: the longest log a run keeps (samples): beyond it the arrays alone take tens of gigabytes
MAX_LOG_SAMPLES = 10_000_000

OnFailure = Literal["warn", "stop"]
ON_FAILURE: tuple[str, ...] = get_args(OnFailure)


@dataclass(frozen=True)
class HealthSettings:
    """When a loop is failing, and what then: the health monitor's thresholds (``[simulation.health]``).

    The monitor judges the loop every ``window`` [s] of control steps. Tracking: a joint's RMS error over a window
    beyond ``error_bound`` [rad or m] if given, else beyond max(``error_floor`` [rad or m], min(``error_factor`` ×
    the RMS of ‖q − q_d‖ over the first window, ``reference_share`` × the span of that joint's q_d so far)), judged
    from the second window on. Clipping: torques clipped on more than ``clip_share`` of a window's samples. Estimate:
    ‖θ̂‖ beyond ``drift`` × its first value, or non-finite. Range: a joint past its position limits by more than
    ``range_margin`` [rad or m]. ``on_failure`` "warn" (HealthWarning, once per kind and run) or "stop"
    (HealthError); every onset is kept in the run's record. ``enabled = false`` turns the monitor off.
    ``error_factor``, ``reference_share``, ``clip_share`` and ``drift`` are pure numbers.

    Raises UnknownNameError (another on_failure), ConfigError (a value out of its range: clip_share outside [0, 1),
    a drift <= 1, a window <= 0).
    """

    enabled: bool = True
    on_failure: OnFailure = "warn"
    window: float = 1.0
    error_bound: float | None = None
    error_factor: float = 10.0
    error_floor: float = 0.1
    reference_share: float = 0.5
    clip_share: float = 0.2
    drift: float = 1e3
    range_margin: float = 0.1

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ConfigError("simulation health enabled", self.enabled, "true or false")
        _checks.choice(self.on_failure, ON_FAILURE, "simulation health on_failure")
        _checks.positive(self.window, "simulation health window [s]")
        if self.error_bound is not None:
            _checks.positive(self.error_bound, "simulation health error_bound [rad or m]")
        _checks.positive(self.error_factor, "simulation health error_factor [-]")
        _checks.nonnegative(self.error_floor, "simulation health error_floor [rad or m]")
        _checks.positive(self.reference_share, "simulation health reference_share [-]")
        share = _checks.nonnegative(self.clip_share, "simulation health clip_share [-]")
        if share >= 1.0:
            raise ConfigError("simulation health clip_share [-]", self.clip_share, "a share in [0, 1)")
        if _checks.positive(self.drift, "simulation health drift [-]") <= 1.0:
            raise ConfigError("simulation health drift [-]", self.drift, "a factor > 1")
        _checks.nonnegative(self.range_margin, "simulation health range_margin [rad or m]")


@dataclass(frozen=True)
class SimulationSettings:
    """How a run is integrated and logged, and what the plant has that the model lacks.

    ``integrator`` "rk45" (the default: Dormand–Prince 5(4) with error control, tolerances ``rtol``
    and ``atol`` [rad, rad/s; θ̂ relative to its initial scale], steps between ``min_step`` and
    ``max_step`` [s]) or "rk4" (fixed steps of at most ``dt`` [s], whole steps per segment). The log keeps
    one sample every ``log_every`` · ``dt`` [s] either way. ``max_speed`` [rad/s] counts as divergence.

    What the model lacks, for robustness studies: ``viscous`` [N·m·s/rad] and ``coulomb`` [N·m] joint
    friction in the plant only (numbers or one per joint; Coulomb with ``integrator = "rk4"`` or the sampled loop,
    since error control cannot follow its jumps), and Gaussian noise of standard deviation
    ``acceleration_noise`` [rad/s²] on the q̈ the controller reads (drawn once per step, ``seed``).
    ``health``: when the run is failing, and whether it then warns or stops (HealthSettings).

    ``plant``: "model" (the modes' Pinocchio models, ABA) or "mujoco" (MuJoCo's arm, ``simulation.mujoco``: built
    from ``plant_file``, an MJCF path, default the robot's own URDF or MJCF file; the sampled loop at
    ``control_rate``, so ``control = "sampled"``; the plant-only friction and noise keys do not apply to it).

    ``duration`` [s] of the run. The sampled loop's keys (``control = "sampled"``, ``simulate_sampled``):
    ``control_rate`` [Hz]; ``acceleration`` "exact" (the plant's q̈ at the sample), "noisy" (plus
    ``acceleration_noise``) or "finite_difference" (a backward difference of the measured q̇); ``position_noise``
    [rad] and ``velocity_noise`` [rad/s], standard deviations of the measurement noise; ``delay`` 0 or 1 [samples];
    ``torque_limit`` "urdf" (the effort limits), "none", or one value or one per joint [N·m].

    Raises UnknownNameError (an unknown plant, control, integrator, acceleration or torque_limit name), ConfigError
    (a value out of its range, keys that do not go together, e.g. Coulomb friction or acceleration noise with rk45
    in continuous time, a log of more than 1e7 samples).
    """

    duration: float
    dt: float = 1e-3
    log_every: int = 1
    max_speed: float = 1e4
    viscous: float | tuple[float, ...] = 0.0
    coulomb: float | tuple[float, ...] = 0.0
    acceleration_noise: float = 0.0
    seed: int = 0
    control: ControlMode = "continuous"
    control_rate: float = 1000.0
    acceleration: AccelerationSource = "exact"
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    delay: int = 0
    torque_limit: str | float | tuple[float, ...] = "urdf"
    integrator: Integrator = "rk45"
    rtol: float = 1e-6
    atol: float = 1e-8
    max_step: float = 0.02
    min_step: float = 1e-9
    health: HealthSettings = field(default_factory=HealthSettings)
    plant: PlantKind = "model"
    plant_file: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.health, HealthSettings):
            raise ConfigError("simulation health", self.health, "a HealthSettings")
        _checks.choice(self.plant, PLANT_KINDS, "simulation plant")
        if self.plant_file is not None and self.plant != "mujoco":
            raise ConfigError("simulation plant_file", self.plant_file,
                              f"no plant_file with plant = {self.plant!r} (it names the MJCF of plant = 'mujoco')")
        if self.plant_file is not None and not isinstance(self.plant_file, str):
            raise ConfigError("simulation plant_file", self.plant_file, "an MJCF file's path (a string)")
        if self.plant == "mujoco":
            self._check_mujoco()
        _checks.choice(self.control, CONTROL_MODES, "simulation control")
        _checks.choice(self.integrator, INTEGRATORS, "simulation integrator")
        for key in ("rtol", "atol", "max_step", "min_step"):
            _checks.positive(getattr(self, key), f"simulation {key}")
        if self.min_step >= self.max_step:
            raise ConfigError("simulation min_step [s]", self.min_step, f"less than max_step ({self.max_step} s)")
        if self.integrator == "rk45" and self.control == "continuous" and self.acceleration_noise > 0.0:
            raise ConfigError("simulation acceleration_noise", self.acceleration_noise,
                              "0 with integrator = 'rk45' (the noise is drawn once per fixed step: use 'rk4')")
        _checks.choice(self.acceleration, ACCELERATION_SOURCES, "simulation acceleration")
        _checks.positive(self.control_rate, "simulation control_rate [Hz]")
        _checks.nonnegative(self.position_noise, "simulation position_noise [rad]")
        _checks.nonnegative(self.velocity_noise, "simulation velocity_noise [rad/s]")
        if self.delay not in (0, 1):
            raise ConfigError("simulation delay", self.delay, "0 or 1 (samples)")
        if isinstance(self.torque_limit, str) and self.torque_limit not in ("urdf", "none"):
            raise UnknownNameError("simulation torque_limit", self.torque_limit, ("urdf", "none", "a number"))
        _checks.nonnegative(self.acceleration_noise, "simulation acceleration_noise [rad/s²]")
        for name in ("viscous", "coulomb"):
            value = _checks.array(getattr(self, name), f"simulation {name}")
            if np.any(value < 0.0):
                raise ConfigError(f"simulation {name}", getattr(self, name), "numbers >= 0")
        _checks.positive(self.dt, "simulation dt [s]")
        _checks.positive(self.duration, "simulation duration [s]")
        _checks.positive(self.max_speed, "simulation max_speed [rad/s]")
        if not isinstance(self.log_every, int) or isinstance(self.log_every, bool) or self.log_every < 1:
            raise ConfigError("simulation log_every", self.log_every, "an integer >= 1")
        if not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool) or self.seed < 0:
            raise ConfigError("simulation seed", self.seed, "an integer >= 0")
        if self.dt > self.duration:
            raise ConfigError("simulation dt [s]", self.dt, f"at most the duration ({self.duration} s)")
        if self.control == "continuous" and self.integrator == "rk45" and np.any(np.asarray(self.coulomb) != 0.0):
            raise ConfigError(
                "simulation coulomb [N·m]", self.coulomb,
                "0 with integrator = 'rk45': the plant's F_c·sign(q̇) jumps at every velocity reversal, where error "
                "control cannot get small enough; use integrator = 'rk4' (fixed steps of dt) or control = 'sampled'",
            )
        samples = self.duration / (self.dt * self.log_every)
        if samples > MAX_LOG_SAMPLES:
            raise ConfigError(
                "simulation duration [s]", self.duration,
                f"a log of at most {MAX_LOG_SAMPLES:.0e} samples ({samples:.3g} at dt = {self.dt:g} s and log_every = "
                f"{self.log_every}): raise log_every or dt, or split the run",
            )

    def _check_mujoco(self) -> None:
        """ConfigError naming the first key MuJoCo's loop would not honour."""
        if self.control != "sampled":
            raise ConfigError("simulation control", self.control,
                              "'sampled' with plant = 'mujoco' (MuJoCo steps once per control period)")
        for key, why in (("viscous", "its friction is the MJCF file's"), ("coulomb", "its friction is the MJCF file's"),
                         ("acceleration_noise", "the controller differences q̇ itself"),
                         ("position_noise", "its q and q̇ are MuJoCo's: add noise in a loop of your own"),
                         ("velocity_noise", "its q and q̇ are MuJoCo's: add noise in a loop of your own"),
                         ("delay", "the controller reads MuJoCo's state of the same sample")):
            if np.any(np.asarray(getattr(self, key)) != 0):
                raise ConfigError(f"simulation {key}", getattr(self, key), f"0 with plant = 'mujoco' ({why})")
        if self.acceleration != "exact":
            raise ConfigError("simulation acceleration", self.acceleration,
                              "'exact' (the default) with plant = 'mujoco': the controller's loop differences q̇ "
                              "itself (RealtimeController)")

    def plant_friction(self, n: int) -> tuple[FloatArray, FloatArray]:
        """Plant-only viscous [N·m·s/rad] and Coulomb [N·m] coefficients, one per joint."""
        viscous = np.broadcast_to(_checks.array(self.viscous, "simulation viscous"), (n,)).copy()
        coulomb = np.broadcast_to(_checks.array(self.coulomb, "simulation coulomb"), (n,)).copy()
        return viscous, coulomb
