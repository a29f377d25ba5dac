"""What a user chooses about a law: its kind, gains, adaptation gain and modifications (validated here, once)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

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
    FloatArray,
    GammaConvention,
    LearningMethod,
    SigmaTarget,
)
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.controllers.learning import Learning
from piecewise_adaptive.controllers.lyapunov import slow_pole
from piecewise_adaptive.controllers.torque_filter import STICK_SPEED
from piecewise_adaptive.errors import ConfigError, UnknownNameError

if TYPE_CHECKING:
    from piecewise_adaptive.model.robot import Robot

#: Groups ``freeze`` accepts besides single parameter names.
FREEZE_GROUPS = ("armature", "friction")

# ---- the default gains of a model with friction (``friction = true``): see friction_kd and its measurements in
#      docs/site/explanation/limits.md
#: The feedback's damping on joint j is at least this multiple of the joint's viscous friction b_j: 1, the largest
#: multiple that keeps a sample-and-hold loop stable at any rate (see friction_kd).
DAMPING_MULTIPLE = 1.0
#: [rad] The error at which the feedback's stiffness K_D Λ meets a joint's whole Coulomb friction f_j (Slotine–Li).
STICK_ERROR = 0.01
#: [Hz] The loop rate the floors are kept within when the builder is not told one (the library's default).
CONTROL_RATE = 1000.0
#: The floors set no rate above this share of the loop's rate (the step check refuses rate · T > 1).
LOOP_SHARE = 0.5
#: Configurations drawn within the joint limits (and q0) over which a joint's least inertia is taken.
LEAST_SAMPLES = 64
# Γ's factor of the armature and friction parameters (ControllerBuilder.positive_gains), and why:
# - Slotine–Li: K_D,jj + b_j (K_D absolute where given, else as ``passivity_gains`` sets it from D): s settles to
#   about (K_D + b)⁻¹Wθ̃ (the plant's damping acts on s too), so the rate of a parameter is about
#   Γ_jj E[W_j²] / (K_D,jj + b_j). (A factor D_jj² here made a wrist's friction adapt about 10⁻³ times slower than a
#   shoulder's; K_D alone left a joint whose damping outweighs K_D, the xArm7's wrist, with friction estimates
#   that never moved.)
# - computed torque: D_jj² for the armatures (its regressor is D̂⁻¹W; scaled by (K0_j/K0)² with the floors' K0, a
#   light wrist's armature Γ grew 10⁴-fold and the estimate left the consistent set), and 2 ρ (D_jj K0_j)² for the
#   frictions: with e ≈ Wθ̃/(D K0) and Bᵀ P e ≈ e/(2 K0), a rate of ρ E[W_j²], ρ = COMPUTED_TORQUE_FRICTION_RATE of
#   Slotine–Li's.
#   (D_jj² alone gave them 1/(2 K0²) of it: friction that never moved; Slotine–Li's full rate let them take up
#   the gravity errors this law learns slowly, measured: a frictionless xArm7 diverged.)
#: Computed torque's friction estimates adapt at this share of Slotine–Li's rate (measured: 1/67 to 1/7 hold).
COMPUTED_TORQUE_FRICTION_RATE = 0.05


@dataclass(frozen=True)
class JointFriction:
    """A model's viscous b_j [N·m·s/rad] and Coulomb f_j [N·m] friction per joint, ``top`` [1/s], the highest rate
    the floors may set (LOOP_SHARE of the loop's rate), and ``least`` [kg·m²], per joint the least inertia it shows
    with the other joints free, 1/(D(q)⁻¹)_jj, over configurations within its limits (K_D/that is its rate)."""

    damping: FloatArray
    coulomb: FloatArray
    top: float
    least: FloatArray


def least_inertia(robot: Robot, q0: FloatArray) -> FloatArray:
    """Per joint, the least 1/(D(q)⁻¹)_jj [kg·m²] of ``robot`` at q0 [rad] and at LEAST_SAMPLES configurations drawn
    (seed 0) within its limits (±π where a limit is infinite): the inertia the joint shows with the others free."""
    m = robot.model
    low, high = (np.where(np.isfinite(x), x, sign * np.pi) for x, sign in ((m.lowerPositionLimit, -1.0),
                                                                            (m.upperPositionLimit, 1.0)))
    draws = np.random.default_rng(0).uniform(low, high, (LEAST_SAMPLES, len(low)))
    out: FloatArray = np.min([1.0 / np.diag(np.linalg.inv(robot.mass_matrix(q))) for q in [q0, *draws]], axis=0)
    return out


def friction_kd(inertia: FloatArray, lam: FloatArray, friction: JointFriction) -> FloatArray:
    """The least K_D,jj [N·m·s/rad] of Slotine–Li on joints of inertia D_jj [kg·m²] with Λ_j [1/s], viscous friction
    b_j [N·m·s/rad] and Coulomb friction f_j [N·m]: max(DAMPING_MULTIPLE · b_j, f_j / (Λ_j STICK_ERROR)), at most
    ``top`` · ``least``_j.

    The first: the feedback is not outweighed by the joint's own damping (K_D ≪ b left the s loop and the friction
    estimates to the plant). K_D = b is the most a held torque allows at any control period T: a joint under
    D q̈ = −b q̇ − K_D q̇(kT) keeps a velocity factor e^(−bT/D)(1 + K_D/b) − K_D/b per period, inside (−1, 1) for
    every T only while K_D ≤ b. The second: the stiffness K_D Λ meets the joint's whole Coulomb friction at
    STICK_ERROR of error (at a reversal the friction is all there whatever its estimate), so that a light joint with
    large friction keeps its authority; through K_D, not Λ: Λ scales Slotine–Li's regressor and s alike, and a wrist's
    Λ raised to 75/s made the inertial estimates leave the consistent set (measured on tests' own 5-joint arm). The
    cap, a bandwidth ceiling: that factor is ≥ 0 (no oscillation, what the step check asks) only while K_D ≤ D/T,
    whatever b; where b_j > D_jj/T (a joint whose damping time D/b is shorter than the period: a wrist without rotor
    inertia) no sampled feedback can match the joint's damping, and the floor stops at ``top`` times the least
    inertia the joint shows anywhere in its range (the xArm7's elbow roll: 0.385 kg·m² at q0, 0.0047 at worst).
    """
    floor = np.maximum(DAMPING_MULTIPLE * friction.damping, friction.coulomb / (lam * STICK_ERROR))
    out: FloatArray = np.minimum(floor, friction.top * friction.least)
    return out


def friction_passivity(lam: FloatArray, kd: FloatArray, inertia: FloatArray, friction: JointFriction) -> FloatArray:
    """K_D [N·m·s/rad] (n×n, from the bandwidth rule on the inertia D [kg·m²]) with each diagonal entry raised to
    ``friction_kd`` (Λ [1/s] n×n)."""
    raised: FloatArray = kd + np.diag(np.maximum(friction_kd(np.diag(inertia), np.diag(lam), friction) - np.diag(kd),
                                                 0.0))
    return raised


def friction_k0_k1(k0: FloatArray, k1: FloatArray, inertia: FloatArray, friction: JointFriction
                   ) -> tuple[FloatArray, FloatArray]:
    """Computed torque's K0 [1/s²], K1 [1/s] per joint with the floors of ``friction_kd`` in its terms (D_jj
    [kg·m²]; its feedback is D̂ (K1 ė + K0 e)): D_jj K1_j ≥ DAMPING_MULTIPLE · b_j (the bound of friction_kd holds
    for D̂ K1 − b̂ against the plant's b) and D_jj K0_j ≥ f_j / STICK_ERROR with K1_j raised by √ of K0_j's factor
    (the damping ratio kept); K0_j at least p (K1_j − p), p the slower pole of s² + K1 s + K0 (its real part), so
    that the position error keeps its rate; K1_j and the poles at most ``top`` [1/s] (K0_j ≤ top²/4). Uncapped, a
    wrist's K0 raised 10⁴-fold put D̂'s coupling errors times that gain on the shoulder (the xArm7 saturated)."""
    slow = slow_pole(k0, k1)
    stiff = np.minimum(friction.coulomb / (inertia * STICK_ERROR), friction.top**2 / 4.0)
    damp = np.maximum(DAMPING_MULTIPLE * friction.damping / inertia, k1 * np.sqrt(stiff / k0))
    k1_out = np.maximum(k1, np.minimum(damp, friction.top))
    return np.maximum.reduce([k0, stiff, slow * (k1_out - slow)]), k1_out


@dataclass(frozen=True)
class ModeSettings:
    """Per-mode gains; None means the controller-wide value (TOML ``[controller.modes.NAME]``).

    ``k0`` K0 [1/s²], ``k1`` K1 [1/s], ``gamma`` Γ, ``lam`` Λ [1/s], ``kd`` K_D [N·m·s/rad], ``kd_bandwidth`` [1/s]:
    as in ``ControllerSettings``, checked when the controller is built.
    """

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
    names are the TOML keys themselves. ``Scenario.from_dict`` takes the TOML names in Python. A robot
    loaded with ``friction = true`` raises K_D (or K0, K1) per joint to its friction's floors
    (``friction_kd``, ``friction_k0_k1``); a given KD is used as it is. ``estimate_scale`` [-], ``gamma_scale``
    and ``gamma_floor`` [-] (``gamma = "relative"``), ``sigma`` [1/s], ``dead_zone`` [rad], ``bounds`` [units of
    each parameter], ``filter_bandwidth``, ``prediction_rate`` and ``stack_rate`` [1/s], ``stick_speed`` [rad/s]
    (``Learning``).

    Raises UnknownNameError (an unknown kind, gamma_convention, estimate_source, consistency, sigma_target or
    learning), ConfigError (a value out of its range, a learning other than "gradient" or detection for a nominal
    law); a kind renamed since (``"adaptive"``) warns FutureWarning and is replaced by its new name.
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
    learning: LearningMethod | None = None
    filter_bandwidth: float = 10.0
    prediction_rate: float = 5.0
    stack_rate: float = 20.0
    stick_speed: float = STICK_SPEED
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
        if self.learning not in (None, "gradient") and not self.is_adaptive:
            raise ConfigError("learning", self.learning, f"'gradient' for controller kind {self.kind!r} (no estimate)")
        if self.detection.enabled and not self.is_adaptive:  # (it built, and its step said it was told its mode)
            raise ConfigError("[detection] enabled", True, "a law with one estimate per mode (mode_bank, "
                              f"slotine_li_bank), not {self.kind!r} (no estimate)")
        self.learning_settings()  # checks the learning keys

    @property
    def learning_method(self) -> LearningMethod:
        """``learning``, or where it is not given the default: "concurrent" for an adaptive law
        (:doc:`/explanation/learning`), "gradient" (nothing to learn) for the nominal ones."""
        if self.learning is not None:
            return self.learning
        return "concurrent" if self.is_adaptive else "gradient"

    def learning_settings(self) -> Learning:
        """The ``learning`` keys as the laws take them."""
        return Learning(self.learning_method, self.filter_bandwidth, self.prediction_rate, self.stack_rate,
                        self.stick_speed)

    def check_robot(self, robot: Robot) -> None:
        """ConfigError for a key that does nothing on ``robot``: ``stick_speed`` > 0 without Coulomb friction in its
        model (``friction = true``) or without the stack (``learning = "concurrent"``)."""
        if self.stick_speed > 0.0 and (robot.layout.coulomb is None or self.learning_method != "concurrent"):
            raise ConfigError("[controller] stick_speed [rad/s]", self.stick_speed,
                              "0 here: it keeps rows from the stack of concurrent learning on a model with Coulomb "
                              f"friction ([robot] friction = true), and this is learning = {self.learning_method!r} "
                              f"on a model {'with' if robot.layout.coulomb is not None else 'without'} friction")

    def frozen_mask(self, robot: Robot) -> NDArray[np.bool_]:
        """True for the parameters of ``robot`` that ``freeze`` keeps at their initial value [n_parameters].
        Raises ConfigError ("friction" for a robot without friction), UnknownNameError (an entry that is neither a
        group nor a parameter name)."""
        lay, names = robot.layout, robot.parameter_names()
        mask = np.zeros(robot.n_parameters, dtype=bool)
        for item in self.freeze:
            if item == "armature":
                mask[lay.armature] = True
            elif item == "friction":
                if lay.viscous is None or lay.coulomb is None:
                    raise ConfigError("freeze", item, "'friction' only for a robot with friction = true")
                mask[lay.viscous] = True
                mask[lay.coulomb] = True
            elif item in names:
                mask[names.index(item)] = True
            else:
                raise UnknownNameError("freeze entry", item, [*FREEZE_GROUPS, *names])
        return mask

    @property
    def is_bank(self) -> bool:
        """One estimate per mode (mode_bank, slotine_li_bank)."""
        return self.kind in ("mode_bank", "slotine_li_bank")

    @property
    def is_adaptive(self) -> bool:
        """The law has estimates (every kind but the two nominal ones)."""
        return self.kind not in ("nominal", "passivity_nominal")
