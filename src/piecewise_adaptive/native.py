"""The compiled core: which implementation of the laws' step and of the sampled plant runs.

``piecewise_adaptive_core`` (the ``native/`` package, C++ on the headers and libraries of the ``pin`` wheel,
built by pip) computes the adaptive laws' torque and update and the sampled loop's plant; the pure-Python
path in ``controllers`` and ``simulation`` is the reference it is tested against (same results to 1e-12, 1e-11 with
learning, relative to the largest value; Φ to 1e-10: Python takes Ḋ q̇ by a central difference, the core exactly
in one sweep, ``native/src/passes.hpp``, as it does Slotine–Li's regressor; over seconds of concurrent learning, a
stack reload amplifies rounding as a 1-ulp change of Python's input does). The choice is made when a law or a loop
is built: ``set_core("python")``, ``set_core("native")`` or ``set_core("auto")`` (the default: native where it is
installed and supports the law), or the environment variable ``PIECEWISE_ADAPTIVE_CORE`` with the same values.
The native core covers the gradient laws (``computed_torque``, ``mode_bank``, ``slotine_li``, ``slotine_li_bank``,
with any consistency, σ, dead zone and bounds), the health monitor's accumulation (``accumulate``), and in
``RealtimeController.step`` (so the sampled loop too) also with composite or concurrent learning and with mode
detection (the law's step, then the detector's, ``detect_step``, between it and its commit; a switch between known
modes decided compiled too, a new payload by Python's detector, the new mode's step compiled) and a stack reload's
metric root and λ_max (reload.cpp); the continuous loop with learning has its right-hand side compiled
(``closed_loop_learning``), the learner's observe of each accepted step in Python; with detection it runs in Python.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from types import ModuleType
from typing import Any, Literal, cast, get_args

import numpy as np
import pinocchio as pin

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.estimators import Stack
from piecewise_adaptive.kernel_types import LawKernel, PlantKernel
from piecewise_adaptive.model import consistency

Core = Literal["auto", "native", "python"]
CORES: tuple[str, ...] = get_args(Core)
ENVIRONMENT = "PIECEWISE_ADAPTIVE_CORE"
#: the compiled core's interface this package calls (its ``interface``; 1: the builds before it had one)
INTERFACE = 8


def _load() -> tuple[ModuleType | None, str]:
    """The compiled module, or None and why it cannot be used."""
    try:
        import piecewise_adaptive_core as module  # type: ignore[import-untyped]  # noqa: PLC0415  (optional: native/)
    except ImportError as error:
        return None, f"piecewise_adaptive_core is not installed ({error}); pip install ./native"
    if getattr(module, "interface", 1) != INTERFACE:
        return None, (f"piecewise_adaptive_core has interface {getattr(module, 'interface', 1)}, this package calls "
                      f"{INTERFACE}: rebuild it (pip install --force-reinstall ./native)")
    if module.pinocchio_version != pin.__version__:
        return None, (f"piecewise_adaptive_core was built against Pinocchio {module.pinocchio_version}, this is "
                      f"{pin.__version__}: rebuild it (pip install --force-reinstall ./native)")
    return module, ""


_MODULE, _WHY = _load()


def _checked(value: str, what: str) -> Core:
    if value not in CORES:
        raise ConfigError(what, value, f"one of {list(CORES)}")
    if value == "native" and _MODULE is None:
        raise ConfigError(what, value, f"'auto' or 'python': {_WHY}")
    return value  # type: ignore[return-value]


def _from_environment(raw: str | None) -> Core:
    """The choice the environment variable makes: case and blanks do not matter, unset or empty is "auto"."""
    return _checked((raw or "").strip().lower() or "auto", f"environment variable {ENVIRONMENT}")


_choice: Core = _from_environment(os.environ.get(ENVIRONMENT))


def available() -> bool:
    """Whether the compiled core is installed and matches this Pinocchio."""
    return _MODULE is not None


def unavailable_reason() -> str:
    """Why the compiled core cannot be used ("" when it can)."""
    return _WHY


def core() -> Core:
    """The current choice: "auto", "native" or "python"."""
    return _choice


def set_core(choice: Core) -> None:
    """Choose the implementation for the laws and loops built from now on (see the module's docstring)."""
    global _choice  # noqa: PLW0603  (one process-wide choice, like NumPy's print options)
    _choice = _checked(choice, "core")


@contextmanager
def using(choice: Core) -> Iterator[None]:
    """``with using("python"): ...`` builds laws and loops with that core, then restores the previous choice."""
    previous = _choice
    set_core(choice)
    try:
        yield
    finally:
        set_core(previous)


def _wanted() -> bool:
    return _MODULE is not None and _choice != "python"


#: the methods the compiled law replaces: a law that overrides one (a subclass, or a method set on the instance)
#: runs in Python, so that what it changed is what runs
COMPILED_METHODS = ("torque", "state_derivative", "update", "post_step", "error_norm")
_COMPILED = frozenset(COMPILED_METHODS)
_LEARNING = _COMPILED | {"observe"}  # and the one that feeds the learner


def law_kernel(law: Any, base: type, singular_ratio: float = 0.0) -> LawKernel | None:  # noqa: ANN401  (a BankLaw: no import
    # of the laws here, which import this module)
    """The compiled law for ``law`` (a computed-torque or Slotine–Li BankLaw of class ``base``), or None where
    Python runs it. ``singular_ratio``: below this ratio of its Cholesky pivots D̂ counts as singular (computed
    torque without the log-det metric)."""
    if law.learner is not None:
        return None
    return _build(law, base, singular_ratio)


def learning_kernel(law: Any, base: type, singular_ratio: float = 0.0) -> LawKernel | None:  # noqa: ANN401
    """The compiled law with the learner (composite or concurrent learning, no detection) for ``law``, or None where
    Python runs it. Only ``RealtimeController.step`` uses it (and so the sampled loop, which steps one), on a told
    mode's steps (a stack offer and a reload's stages run in Python around them, on compiled parts); the continuous
    loop computes its right-hand side on it (``closed_loop_learning``) and observes the accepted steps in Python."""
    if law.learner is None:
        return None
    return _with_learner(law, _build(law, base, singular_ratio))


def detecting_kernel(law: Any, base: type, singular_ratio: float = 0.0) -> LawKernel | None:  # noqa: ANN401
    """The compiled law for a detecting ``law`` (with its learner where it has one), or None where Python runs it:
    ``RealtimeController.step`` runs the law's step on it and the detector (``loop.compiled_detector``) between the
    compiled step and its commit, redoing in Python the steps whose decision changes the mode or the trust
    (``compiled_step``)."""
    if law.detector is None:
        return None
    return _with_learner(law, _build(law, base, singular_ratio, detecting=True))


def _with_learner(law: Any, kernel: LawKernel | None) -> LawKernel | None:  # noqa: ANN401
    learner = law.learner
    if kernel is not None and learner is not None:
        kernel.set_learning(learner.settings.bandwidth, learner.settings.rate, learner.filter.order,
                            learner.settings.stick_speed)
    if kernel is not None:  # the learner's filter and the detector take their pieces from the core (exact, one sweep)
        for user in (learner.filter if learner is not None else None, law.detector):
            if user is not None:
                user.regressor = CompiledPieces(kernel, user.regressor)
    if kernel is not None and learner is not None:
        learner.trace = kernel.metric_trace
    return kernel


def momentum_pieces(kernel: LawKernel, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """(Y_p, Y_ℓ) [n × p each] at (q, q̇) from ``kernel`` (exact, in one sweep where the arm's joints allow it), or
    None where it refuses them (a size, a value not finite, an array the binding cannot take as it is)."""
    n = v.shape[0]
    out = np.empty((2 * n, kernel.p))
    try:
        return (out[:n], out[n:]) if kernel.momentum_pieces(q, v, out) else None
    except TypeError:
        return None


class CompiledPieces:
    """``MomentumRegressor.at``'s (Y_p, Y_ℓ) from the compiled core (``momentum_pieces``), ``python``'s where the core
    refuses them."""

    def __init__(self, kernel: LawKernel, python: Any) -> None:  # noqa: ANN401
        self.kernel, self.python = kernel, python

    def __reduce__(self) -> tuple[Callable[[Any], Any], tuple[Any]]:  # pickled and copied as Python's (the law's
        return copy.copy, (self.python,)  # kernels, this one with them, are built again on load: CompiledKernels)

    def at(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        pieces = momentum_pieces(self.kernel, q, v)
        return self.python.at(q, v) if pieces is None else pieces

    def inertias(self, q: FloatArray, estimates: FloatArray) -> FloatArray:
        """``MomentumRegressor.inertias``' D_i(q) [modes × n × n] from the compiled core (``mode_inertias``, CRBA)."""
        n = self.python.robot.nv
        out = np.empty((estimates.shape[0], n * n))
        try:
            done = self.kernel.mode_inertias(q, estimates, out)
        except TypeError:
            done = False
        return out.reshape(-1, n, n) if done else cast("FloatArray", self.python.inertias(q, estimates))


def _build(law: Any, base: type, singular_ratio: float, detecting: bool = False,  # noqa: ANN401
           passes: bool = True) -> LawKernel | None:
    if not _wanted() or (law.detector is not None) != detecting:
        return None
    if law.bounds.masses.size:  # mass bounds under the log-det metric (kept by scaling the body): Python
        return None
    if any(getattr(type(law), name) is not getattr(base, name) for name in COMPILED_METHODS):
        return None
    robot, lay = law.robot, law.robot.layout
    nb = (lay.inertial.stop - lay.inertial.start) // 10
    gains = list(law.gains)
    computed = hasattr(gains[0], "btp_q")
    adaptation = law.adaptation
    p = robot.n_parameters
    lower = adaptation.lower if adaptation.lower is not None else np.full(p, -np.inf)
    upper = adaptation.upper if adaptation.upper is not None else np.full(p, np.inf)
    body_gain = law._body_gain if law._logdet else np.zeros((law.bank.n_slots, 10 * nb))
    estimate = law._estimate.model if computed else robot.model
    kernel = cast(LawKernel, _MODULE.Law(  # type: ignore[union-attr]
        robot.model, estimate, 0 if computed else 1, nb,
        -1 if lay.viscous is None else lay.viscous.start, -1 if lay.coulomb is None else lay.coulomb.start,
        [g.k0 for g in gains] if computed else [], [g.k1 for g in gains] if computed else [],
        [g.btp_q for g in gains] if computed else [], [g.btp_v for g in gains] if computed else [],
        [] if computed else [g.lam for g in gains], [] if computed else [g.kd for g in gains],
        law.gamma, body_gain, law._logdet, adaptation.sigma, adaptation.dead_zone,
        np.asarray(lower, dtype=float), np.asarray(upper, dtype=float),
        consistency._ET, consistency._F_T, consistency._E_PINV_T, singular_ratio,
    ))
    if passes:  # one sweep for Slotine–Li's regressor and the momentum pieces, where every joint qualifies
        model = robot.model
        kernel.use_passes(pin.neutral(model), pin.integrate(model, pin.neutral(model), np.linspace(0.3, 1.1, model.nv)))
    return kernel


def kernel_of(law: object) -> LawKernel | None:
    """The compiled law a loop may use for ``law`` now: None if it has none or one of its compiled methods was
    replaced on the instance since it was built (a spy or a patch: then Python runs it)."""
    kernel: LawKernel | None = getattr(law, "_native", None)
    if kernel is None or not vars(law).keys().isdisjoint(_COMPILED):  # (once per step: a set test, no loop)
        return None
    return kernel


def learning_kernel_of(law: object) -> LawKernel | None:
    """``kernel_of`` for the compiled law with the learner (``learning_kernel``)."""
    kernel: LawKernel | None = getattr(law, "_native_learning", None)
    if kernel is None or not vars(law).keys().isdisjoint(_LEARNING):
        return None
    return kernel


def detecting_kernel_of(law: object) -> LawKernel | None:
    """``kernel_of`` for the compiled law of a detecting law (``detecting_kernel``)."""
    kernel: LawKernel | None = getattr(law, "_native_detecting", None)
    if kernel is None or not vars(law).keys().isdisjoint(_LEARNING):
        return None
    return kernel


def inside_function() -> Callable[[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray], bool] | None:
    """``InputBounds.inside``'s test compiled (q, q̇, low, high, speed: one call), or None where NumPy's runs."""
    return cast("Callable[[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray], bool]",
                _MODULE.inside) if _wanted() else None  # type: ignore[union-attr]


def accumulate_function() -> Callable[..., bool] | None:
    """``HealthMonitor.step``'s accumulation within a window compiled (``accumulate``), or None where NumPy's runs."""
    return cast("Callable[..., bool]", _MODULE.accumulate) if _wanted() else None  # type: ignore[union-attr]


def accumulate(q: FloatArray, q_des: FloatArray, e: FloatArray, acc: FloatArray, q_max: FloatArray,
               q_min: FloatArray, d_max: FloatArray, d_min: FloatArray) -> bool:
    """e = (q − q_d)², acc += e and the extremes of q and q_d (NumPy's maximum and minimum), in place in one call;
    False (nothing written) where the core is not there or cannot take the arrays as they are."""
    try:
        return _MODULE is not None and bool(_MODULE.accumulate(q, q_des, e, acc, q_max, q_min, d_max, d_min))
    except TypeError:  # (an array the binding cannot take as it is)
        return False


def detect_function() -> Callable[..., tuple[int, float, float, bool]] | None:
    """The compiled detector step (detect.cpp's ``detect_step``, ``loop.compiled_detector``), or None where Python's
    ``Detector.observe`` runs."""
    return cast("Callable[..., tuple[int, float, float, bool]]", _MODULE.detect_step) if _wanted() else None  # type: ignore[union-attr]


def compiled(law: object) -> bool:
    """Whether the compiled law runs ``law`` (a law from ``make_controller(...).law`` or ``build_controller``): its
    own kernel, or the one with the learner or the detector that ``RealtimeController.step`` runs it on."""
    return kernel_of(law) is not None or learning_kernel_of(law) is not None or detecting_kernel_of(law) is not None


def bregman(true: FloatArray, estimate: FloatArray) -> FloatArray:
    """``consistency.bregman`` of rows of bodies [rows × 10], compiled where the core is there and every
    pseudo-inertia is positive definite (analysis after a run: V's θ̃ terms)."""
    if _wanted():
        out: FloatArray = _MODULE.bregman(  # type: ignore[union-attr]
            np.ascontiguousarray(true), np.ascontiguousarray(estimate), consistency._ET)
        if not np.isnan(out).any():
            return out
    return consistency.bregman(true, estimate)


def kinetic(model: pin.Model, q: FloatArray, s: FloatArray) -> FloatArray | None:
    """½ sᵀ D(q) s at every row of q and s [rows × nv] on ``model``, compiled; None where Python computes it."""
    if not _wanted():
        return None
    out: FloatArray = _MODULE.kinetic(model, np.ascontiguousarray(q), np.ascontiguousarray(s))  # type: ignore[union-attr]
    return out


def absorb(stack: Stack, phi: FloatArray, y: FloatArray) -> Stack:
    """``stack.absorb(phi, y)``, compiled where the core is there and the stack's rows are a QR's triangle (core.cpp's
    ``absorb``: the same reflectors as LAPACK's, O(k p²)); Python's otherwise."""
    if _wanted() and y.shape[0] > 0:
        rows = np.column_stack([stack.phi, stack.y])
        out = np.empty((min(stack.rows + y.shape[0], rows.shape[1]), rows.shape[1]))
        if _MODULE.absorb(rows, np.column_stack([phi, y]), out):  # type: ignore[union-attr]
            return Stack(out[:, :-1].copy(), out[:, -1].copy(), stack.count + int(y.shape[0]))
    return stack.absorb(phi, y)


def metric_roots(theta: FloatArray, gamma: FloatArray, gains: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """``BankLaw.metric_roots``'s S and S⁺ [p × p] at θ̂, compiled (reload.cpp): ``gamma`` [p] the slot's diagonal
    gains, ``gains`` [bodies] its log-det metric's γ_b (none without it); None where Python computes them."""
    if not _wanted():
        return None
    p = gamma.shape[0]
    half, inverse = np.empty((p, p)), np.empty((p, p))
    if _MODULE.metric_roots(theta, gamma, gains, consistency._ET, consistency._F_T,  # type: ignore[union-attr]
                            consistency._E_PINV_T, half, inverse):
        return half, inverse
    return None


def largest_eigenvalue(gram: FloatArray, iterations: int, tolerance: float) -> float | None:
    """``learning._largest_eigenvalue`` of ``gram``, compiled (reload.cpp); None where Python computes it."""
    if not _wanted():
        return None
    out = float(_MODULE.largest_eigenvalue(gram, iterations, tolerance))  # type: ignore[union-attr]
    return None if math.isnan(out) else out


def plant_kernel(models: Sequence[pin.Model], viscous: Sequence[FloatArray], coulomb: Sequence[FloatArray]
                 ) -> PlantKernel | None:
    """The compiled plant of the sampled loop (ABA per mode with friction, RK4), or None where Python runs it."""
    if not _wanted():
        return None
    return cast(PlantKernel, _MODULE.Plant(  # type: ignore[union-attr]
        list(models), [np.asarray(x, dtype=float) for x in viscous], [np.asarray(x, dtype=float) for x in coulomb]))
