"""From ControllerSettings to a law: per-mode gains, Γ, modifications, the bank, and the kind registry."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal, TypeVar

import numpy as np
from numpy.typing import NDArray

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers import settings as rule
from piecewise_adaptive.controllers.bank_law import Adaptation
from piecewise_adaptive.controllers.base import Controller
from piecewise_adaptive.controllers.computed_torque import AdaptiveComputedTorque, ModeGains, NominalComputedTorque
from piecewise_adaptive.controllers.detection import auto_names
from piecewise_adaptive.controllers.settings import ControllerSettings, ModeSettings
from piecewise_adaptive.controllers.slotine_li import PassivityGains, PassivityNominal, SlotineLi
from piecewise_adaptive.errors import BankFileError, ConfigError, UnknownNameError
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.model import urdf
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.modes import Mode

_T = TypeVar("_T")


@dataclass(frozen=True)
class ControllerBuilder:
    """Builds the law ``settings`` describes for ``robot`` and its ``modes``.

    ``first_mode`` is the mode active at t = 0: a single shared estimate starts from its values.
    """

    settings: ControllerSettings
    robot: Robot
    modes: Sequence[Mode]
    first_mode: str | None = None
    q0: FloatArray | None = None  # [rad] where D(q0) sets K_D from its bandwidth (default: q = 0)
    control_rate: float = rule.CONTROL_RATE  # [Hz] the loop's: the friction floors set no rate above its LOOP_SHARE

    def __post_init__(self) -> None:
        self.settings.check_robot(self.robot)
        created = auto_names(self.settings.detection.new_slots)
        clash = [m.name for m in self.modes if m.name in created]
        if clash:
            raise ConfigError("mode name", clash[0], f"a name other than {', '.join(created)} (the names of the slots "
                                                     "detection creates)")
        hidden = [m.name for m in self.modes if not m.declared]
        if hidden and not (self.settings.detection.enabled and created):
            raise ConfigError(f"mode {hidden[0]!r} declared", False, "true, or [detection] enabled = true with "
                                                                     "new_slots >= 1 (only a detecting bank law can "
                                                                     "take up a mode it is not told)")
        if self.first_mode in hidden:
            raise ConfigError("first mode", self.first_mode, f"a declared mode (the controller is told it at t = 0): "
                                                              f"{[m.name for m in self.modes if m.declared]}")
        declared = [m for m in self.modes if m.declared]
        if not declared:
            raise ConfigError("modes", [m.name for m in self.modes], "at least one declared mode")
        if created:  # reserved slots, each a placeholder until detection takes it up (then: the closest estimate)
            first = next((m for m in declared if m.name == self.first_mode), declared[0])
            declared += [Mode(n, first.robot) for n in created]
        object.__setattr__(self, "modes", declared)
        names = [m.name for m in self.modes]
        for key in self.settings.modes:
            if key not in names:
                raise UnknownNameError("mode in [controller.modes]", key, names)
        if self.first_mode is not None and self.first_mode not in names:
            raise UnknownNameError("first mode", self.first_mode, names)

    @property
    def mode_names(self) -> list[str]:
        return [m.name for m in self.modes]

    def build(self, bank: ModeBank | None = None) -> Controller:
        """The law (a fresh bank unless one is given; a given bank is checked and used in place)."""
        return LAWS[self.settings.kind](self, bank)

    # ------------------------------------------------------------------ gains
    def mode_gains(self) -> list[ModeGains]:
        """K0, K1 and P of every mode (computed torque); with friction in the model, K0 and K1 per joint with the
        damping floor of ``settings.friction_k0_k1`` on D̂(q0) of the model the law starts the mode with."""
        c, n = self.settings, self.robot.nv
        begin = {"mode_bank": "bank", "computed_torque": "shared"}.get(c.kind, "true")

        def make(m: Mode, mode: ModeSettings) -> ModeGains:
            k0 = _checks.diagonal_gain(c.k0 if mode.k0 is None else mode.k0, n, "K0")
            k1 = _checks.diagonal_gain(c.k1 if mode.k1 is None else mode.k1, n, "K1")
            if (friction := self._friction()) is not None:
                k0, k1 = rule.friction_k0_k1(k0, k1, np.diag(self._start_inertia(m, begin)), friction)
            return ModeGains.make(k0, k1, c.q_weight, n)

        return self._per_mode(make)

    def passivity_gains(self, start: Literal["bank", "shared", "true"] | None = None) -> list[PassivityGains]:
        """Λ and K_D of every mode (Slotine–Li): K_D absolute where given, else bandwidth · D̂(q0).

        D̂ is the inertia of the model the law starts the mode with, what the controller knows before it
        runs: ``start`` "bank" the mode's own initial estimate (``slotine_li_bank``), "shared" the first
        mode's (``slotine_li``, a single estimate), "true" the mode's true model (``passivity_nominal``);
        None: the one of the settings' kind. With friction in the model, a K_D from the bandwidth has each
        diagonal entry at least ``settings.friction_kd``.
        """
        c, n = self.settings, self.robot.nv
        kind_start: dict[str, Literal["bank", "shared", "true"]] = {"slotine_li_bank": "bank", "slotine_li": "shared"}
        begin = kind_start.get(c.kind, "true") if start is None else start

        def make(mode: Mode, settings: ModeSettings) -> PassivityGains:
            kd, lam = (c.kd if settings.kd is None else settings.kd), (c.lam if settings.lam is None else settings.lam)
            if kd is not None and settings.kd_bandwidth is None:
                return PassivityGains.make(lam, kd, n)
            bandwidth = c.kd_bandwidth if settings.kd_bandwidth is None else settings.kd_bandwidth
            inertia = self._start_inertia(mode, begin)
            gains = PassivityGains.make(lam, _checks.positive(bandwidth, "KD_bandwidth [1/s]") * inertia, n)
            friction = self._friction()
            if friction is None:
                return gains
            return PassivityGains(gains.lam, rule.friction_passivity(gains.lam, gains.kd, inertia, friction))

        return self._per_mode(make)

    def _start_inertia(self, mode: Mode, begin: str) -> FloatArray:
        """D̂(q0) [kg·m²] of the model the law starts ``mode`` with (see passivity_gains)."""
        start = {"bank": mode, "shared": self._first()}.get(begin)
        return self.starting_inertia(self.initial_estimate(start) if start else mode.robot.parameters())

    def starting_inertia(self, theta: FloatArray) -> FloatArray:
        """D̂(q0) [kg·m²] of the model with parameters θ (armature included)."""
        return self.robot.with_parameters(theta).mass_matrix(self._q0())

    def reference_inertia(self) -> FloatArray:
        """D(q0) [kg·m²] of the arm as loaded (no mode's payload): the scale of the positive parameters."""
        return self.robot.mass_matrix(self._q0())

    def _q0(self) -> FloatArray:
        """Where the gains that depend on D(q) are set: the given q0, else q = 0 brought inside the joint limits."""
        return urdf.neutral_within_limits(self.robot.model) if self.q0 is None else self.q0

    def _friction(self) -> rule.JointFriction | None:
        """The model's joint friction and the rates its floors stay within (None: a model without friction)."""
        m, top = self.robot.model, rule.LOOP_SHARE * _checks.positive(self.control_rate, "control_rate [Hz]")
        return rule.JointFriction(m.damping, m.friction, top, self._least_inertia) if self.robot.friction else None

    @cached_property
    def _least_inertia(self) -> FloatArray:
        return rule.least_inertia(self.robot, self._q0())

    def _first(self) -> Mode:
        """The mode active at t = 0."""
        return self.modes[self.mode_names.index(self.first_mode)] if self.first_mode else self.modes[0]

    def _per_mode(self, make: Callable[[Mode, ModeSettings], _T]) -> list[_T]:
        """``make`` applied to each mode and its settings; a bad value's error names the mode."""
        out = []
        for m in self.modes:
            try:
                out.append(make(m, self.settings.modes.get(m.name, ModeSettings())))
            except ConfigError as error:
                error.add_note(f"in the gains of mode {m.name!r}")
                raise
        return out

    # ------------------------------------------------------------------ estimates and Γ
    def initial_estimate(self, mode: Mode) -> FloatArray:
        """θ̂(0) of a mode's slot: scale × the mode's true θ* or the arm as loaded."""
        source = mode.robot if self.settings.estimate_source == "true" else self.robot
        out: FloatArray = self.settings.estimate_scale * source.parameters()
        return out

    def gamma_matrix(self, slot_modes: Sequence[Mode]) -> FloatArray:
        """Per-slot diagonal gains [n_slots × n_parameters] with the convention and frozen entries applied.

        ``gamma = "relative"``: ``Γ_k = gamma_scale · max(|θ̂_k(0)|, gamma_floor · max_group |θ̂(0)|)²``, the
        group being the parameter's kind (masses, first moments, inertias, armatures, frictions).
        """
        c, p = self.settings, self.robot.n_parameters
        rows = []
        for m in slot_modes:
            value = self._gamma_of(m)
            if isinstance(value, str):
                if value != "relative":
                    raise UnknownNameError(f"gamma of mode {m.name!r}", value, ["relative", "a number", "a vector"])
                if c.gamma_convention != "multiply":
                    raise ConfigError("gamma_convention", c.gamma_convention, "'multiply' with gamma = 'relative'")
                rows.append(self._relative_gamma(m))
                continue
            g = _checks.array(value, f"gamma of mode {m.name!r}")
            g = np.full(p, float(g)) if g.ndim == 0 else _checks.vector(g, p, f"gamma of mode {m.name!r}")
            if np.any(g <= 0.0):
                raise ConfigError(f"gamma of mode {m.name!r}", value, "positive entries (use freeze to fix one)")
            rows.append(1.0 / g if c.gamma_convention == "inverse" else g)
        gam = np.array(rows)
        if c.consistency == "logdet":  # the positive scalars get their scale (see positive_scales)
            gam[:, self.robot.layout.inertial.stop:] *= self.positive_gains()
        gam[:, c.frozen_mask(self.robot)] = 0.0
        return gam

    def positive_gains(self) -> FloatArray:
        """The factor of γ in Γ for each armature [kg·m²], viscous [N·m·s/rad] and Coulomb [N·m] parameter.

        With ``consistency = "logdet"`` these parameters adapt with Γ = γ · this factor (γ the same dimensionless
        number as the inertial block's, units of 1 s folded in) and are kept ≥ 0 by projection (a bound at 0 after
        each step), so that one γ means the same on every joint of any arm, a parameter that starts at 0 can still
        grow, and the Lyapunov balance holds (a component held at 0 whose true value is 0 has θ̃ = 0 and leaves V̇
        unchanged). The factor follows how the law's regressor column reaches the tracking error (D = D(q0) of the
        arm as loaded, b_j its viscous friction if the model has friction): Slotine–Li K_D,jj + b_j, computed torque
        D_jj² and 2 ρ (D_jj K0_j)² for friction (why: the notes in ``settings``).
        """
        c, n, friction = self.settings, self.robot.nv, self._friction()
        diag, b = np.diag(self.reference_inertia()), np.zeros(n) if friction is None else friction.damping
        if c.kind in ("slotine_li", "slotine_li_bank", "passivity_nominal"):
            if c.kd is not None:
                kd = np.diag(PassivityGains.make(c.lam, c.kd, n).kd)
            else:
                kd = _checks.positive(c.kd_bandwidth, "KD_bandwidth [1/s]") * diag
                lam = np.diag(_checks.spd_matrix(c.lam, n, "Lambda"))
                kd = kd if friction is None else np.maximum(kd, rule.friction_kd(diag, lam, friction))
            out: FloatArray = np.tile(kd + b, 1 if friction is None else 3)
            return out
        k0 = _checks.diagonal_gain(c.k0, n, "K0")
        k1 = _checks.diagonal_gain(c.k1, n, "K1")
        stiff = k0 if friction is None else rule.friction_k0_k1(k0, k1, diag, friction)[0]
        rate = 2.0 * rule.COMPUTED_TORQUE_FRICTION_RATE * (diag * stiff) ** 2
        return np.concatenate([diag**2, *([] if friction is None else [rate, rate])])

    def _gamma_of(self, mode: Mode) -> Any:  # noqa: ANN401 (a number, a vector or "relative", checked by the caller)
        mode_settings = self.settings.modes.get(mode.name, ModeSettings())
        return self.settings.gamma if mode_settings.gamma is None else mode_settings.gamma

    def _relative_gamma(self, mode: Mode) -> FloatArray:
        c = self.settings
        theta = np.abs(self.initial_estimate(mode))
        floor = np.zeros_like(theta)  # each group sets its own (they cover every parameter)
        for idx in self._groups():
            floor[idx] = c.gamma_floor * theta[idx].max()
        scale = np.maximum(theta, floor)
        scale[scale == 0.0] = 1.0  # a group that is zero everywhere (e.g. no armature): unit scale
        out: FloatArray = c.gamma_scale * scale**2
        return out

    def _groups(self) -> list[NDArray[np.intp]]:
        lay = self.robot.layout
        body = np.arange(lay.inertial.stop).reshape(-1, 10)
        groups = [body[:, 0].ravel(), body[:, 1:4].ravel(), body[:, 4:].ravel(),
                  np.arange(lay.armature.start, lay.armature.stop)]
        if lay.viscous is not None and lay.coulomb is not None:
            groups += [np.arange(lay.viscous.start, lay.viscous.stop), np.arange(lay.coulomb.start, lay.coulomb.stop)]
        return groups

    def adaptation(self, slot_modes: Sequence[Mode]) -> Adaptation:
        """The modifications of the adaptive law (consistency, leakage, dead zone, bounds) for these slots."""
        c = self.settings
        body_gain = None
        if c.consistency == "logdet":
            names = self.robot.parameter_names()
            if any(names.index(f) < self.robot.layout.inertial.stop for f in c.freeze if f in names):
                raise ConfigError("freeze", list(c.freeze), "no inertial parameter with consistency = 'logdet'")
            rows = []
            for m in slot_modes:
                value = self._gamma_of(m)
                if isinstance(value, str):
                    rows.append(float(c.gamma_scale))
                    continue
                g = _checks.array(value, f"gamma of mode {m.name!r}")
                if g.ndim != 0:
                    raise ConfigError(f"gamma of mode {m.name!r}", value,
                                      "a number or 'relative' with consistency = 'logdet' (its metric sets the scales)")
                rows.append(1.0 / float(g) if c.gamma_convention == "inverse" else float(g))
            body_gain = np.repeat(np.array(rows)[:, None], self.robot.model.njoints - 1, axis=1)
        lower, upper = self._bounds()
        return Adaptation(
            consistency=c.consistency, body_gain=body_gain, sigma=c.sigma, sigma_target=c.sigma_target,
            dead_zone=c.dead_zone, lower=lower, upper=upper,
        )

    def _bounds(self) -> tuple[FloatArray | None, FloatArray | None]:
        """Lower and upper bounds on θ̂: the user's, and ≥ 0 for armature and friction with the log-det metric."""
        logdet = self.settings.consistency == "logdet"
        if not self.settings.bounds and not logdet:
            return None, None
        names = self.robot.parameter_names()
        lower = np.full(self.robot.n_parameters, -np.inf)
        upper = np.full(self.robot.n_parameters, np.inf)
        if logdet:
            lower[self.robot.layout.inertial.stop:] = 0.0
        for name, pair in self.settings.bounds.items():
            if name not in names:
                raise UnknownNameError("bounds entry", name, names)
            if len(pair) != 2:
                raise ConfigError(f"bounds of {name!r}", pair, "[lower, upper]")
            lo, hi = (_checks.scalar(x, f"bounds of {name!r}") for x in pair)
            if lo > hi:
                raise ConfigError(f"bounds of {name!r}", list(pair), "[lower, upper] with lower <= upper")
            index = names.index(name)
            lower[index], upper[index] = max(lo, lower[index]), hi  # never below a physical bound
        return lower, upper

    # ------------------------------------------------------------------ banks
    def single_bank(self, bank: ModeBank | None) -> tuple[ModeBank, FloatArray, Adaptation]:
        """The shared-estimate bank (initial estimate from the first active mode), its gains and modifications."""
        first = self._first()
        if bank is None:
            bank = ModeBank.single(self.mode_names, self.initial_estimate(first), robot=self.robot)
        self._check_bank(bank, 1)
        adaptation = self.adaptation([first])
        self._check_within_bounds(bank, adaptation)
        return bank, self.gamma_matrix([first]), adaptation

    def per_mode_bank(self, bank: ModeBank | None) -> tuple[ModeBank, FloatArray, Adaptation]:
        """One slot per mode, the per-mode gains and the modifications."""
        if bank is None:
            bank = ModeBank.per_mode({m.name: self.initial_estimate(m) for m in self.modes}, robot=self.robot)
        self._check_bank(bank, len(self.modes))
        adaptation = self.adaptation(list(self.modes))
        self._check_within_bounds(bank, adaptation)
        return bank, self.gamma_matrix(list(self.modes)), adaptation

    def _check_within_bounds(self, bank: ModeBank, adaptation: Adaptation) -> None:
        """ConfigError for an estimate the law would start from outside the bounds (the first step would clip it, and
        could leave a body inconsistent: an error that then blamed the step and the gain)."""
        if adaptation.lower is None or adaptation.upper is None:
            return
        names = self.robot.parameter_names()
        outside = (bank.estimates < adaptation.lower) | (bank.estimates > adaptation.upper)
        if not outside.any():
            return
        slot, index = (int(i) for i in np.argwhere(outside)[0])
        modes = [m for m, s in zip(bank.mode_names, bank.slot_of_mode, strict=True) if s == slot]
        value, lo, hi = float(bank.estimates[slot, index]), adaptation.lower[index], adaptation.upper[index]
        user = names[index] in self.settings.bounds
        raise ConfigError(
            f"initial estimate of {names[index]!r} (mode {', '.join(map(repr, modes))})", value,
            f"a value within its bounds [{lo:g}, {hi:g}]"
            + (f": widen bounds[{names[index]!r}] to include it, or start from another estimate" if user else
               " (armature and friction are >= 0 with consistency = 'logdet'): start from an estimate with them >= 0"),
        )

    def _check_bank(self, bank: ModeBank, slots: int) -> None:
        bank.check_compatible(self.robot, self.mode_names)
        if bank.n_slots != slots:
            raise BankFileError(
                f"the bank has {bank.n_slots} slot(s); controller kind {self.settings.kind!r} needs {slots}"
            )


def _nominal(b: ControllerBuilder, bank: ModeBank | None) -> Controller:
    return NominalComputedTorque([m.robot for m in b.modes], b.mode_gains())


def _passivity_nominal(b: ControllerBuilder, bank: ModeBank | None) -> Controller:
    return PassivityNominal([m.robot for m in b.modes], b.passivity_gains("true"))


def _computed_torque(b: ControllerBuilder, bank: ModeBank | None) -> Controller:
    est, gamma, adaptation = b.single_bank(bank)
    return AdaptiveComputedTorque(b.robot, est, b.mode_gains(), gamma, kind="computed_torque", adaptation=adaptation,
                                        learning=b.settings.learning_settings(), detection=b.settings.detection)


def _mode_bank(b: ControllerBuilder, bank: ModeBank | None) -> Controller:
    est, gamma, adaptation = b.per_mode_bank(bank)
    return AdaptiveComputedTorque(b.robot, est, b.mode_gains(), gamma, kind="mode_bank", adaptation=adaptation,
                                        learning=b.settings.learning_settings(), detection=b.settings.detection)


def _slotine_li(b: ControllerBuilder, bank: ModeBank | None) -> Controller:
    est, gamma, adaptation = b.single_bank(bank)
    return SlotineLi(b.robot, est, b.passivity_gains("shared"), gamma, kind="slotine_li", adaptation=adaptation,
                     learning=b.settings.learning_settings(), detection=b.settings.detection)


def _slotine_li_bank(b: ControllerBuilder, bank: ModeBank | None) -> Controller:
    est, gamma, adaptation = b.per_mode_bank(bank)
    return SlotineLi(b.robot, est, b.passivity_gains("bank"), gamma, kind="slotine_li_bank", adaptation=adaptation,
                     learning=b.settings.learning_settings(), detection=b.settings.detection)


#: kind -> builder of the law (the keys are ``ControllerKind``).
LAWS: dict[str, Callable[[ControllerBuilder, ModeBank | None], Controller]] = {
    "computed_torque": _computed_torque,
    "mode_bank": _mode_bank,
    "nominal": _nominal,
    "passivity_nominal": _passivity_nominal,
    "slotine_li": _slotine_li,
    "slotine_li_bank": _slotine_li_bank,
}


def build_controller(
    settings: ControllerSettings, robot: Robot, modes: Sequence[Mode], bank: ModeBank | None = None,
    *, first_mode: str | None = None,
) -> Controller:
    """The law ``settings`` describes, for ``robot`` with ``modes`` (see ControllerBuilder); ``bank``: the estimates
    to start from, checked and updated in place (default: fresh ones); ``first_mode``: the mode active at t = 0.
    Raises ConfigError (a bad gain, gamma, freeze, bound or mode set), UnknownNameError (a mode, parameter or
    gamma name that does not exist), BankFileError (a bank of another robot, modes or slot count)."""
    return ControllerBuilder(settings, robot, modes, first_mode).build(bank)
