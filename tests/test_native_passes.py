"""The compiled core's one-pass regressors (native/src/passes.hpp): Slotine–Li's regressor is the polarized bilinear
form Python builds from three regressor calls, and the momentum pieces are exact where Python's central difference
errs by its truncation and rounding."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive import native
from piecewise_adaptive.controllers import momentum
from piecewise_adaptive.controllers.computed_torque import SINGULAR_PIVOT_RATIO, AdaptiveComputedTorque
from piecewise_adaptive.controllers.slotine_li import SlotineLi
from tests.helpers import arm_urdf

#: Python's central difference (momentum.DELTA = 1e-5) against the exact pieces, relative to their largest entry:
#: measured 4.8e-12 (two-link) to 1.1e-10 (Panda) over these states (its rounding ε/δ is 2e-11, its truncation grows
#: with |q̇|²); 4.5× the largest
CENTRAL = 5e-10
#: Richardson's extrapolation (4 D(δ/2) − D(δ))/3 of two central differences (δ = 1e-3): truncation O(δ⁴), rounding
#: (4 + 1)/3 · ε/(δ/2) = 7.4e-13 of the regressor; measured 1e-13–7.5e-13 of the largest entry over these states
RICHARDSON = 3e-12
DELTA = momentum.DELTA  # (the tests below change it)
EPS = float(np.finfo(float).eps)


def _arms(tmp_path: Path) -> list[pa.Robot]:
    (tmp_path / "slide.urdf").write_text(arm_urdf(5, prismatic=(2,), masses=(3.0, 2.0, 1.5, 0.6, 0.3)))
    return [pa.Robot.from_example("two_link"), pa.Robot.from_example("ur5"), pa.Robot.from_example("panda"),
            pa.Robot.from_urdf(tmp_path / "slide.urdf")]


def _kernel(robot: pa.Robot, kind: str, passes: bool) -> Any:
    """The compiled law with the learner of a ``kind`` law on ``robot``, built with the one-pass regressors or not."""
    settings = pa.ControllerSettings(kind=kind, learning="composite")  # type: ignore[arg-type]
    with native.using("native"):
        law = pa.make_controller(robot=robot, modes=[pa.Mode("empty", robot)], settings=settings).law
    base = SlotineLi if isinstance(law, SlotineLi) else AdaptiveComputedTorque
    ratio = 0.0 if base is SlotineLi else SINGULAR_PIVOT_RATIO
    kernel = native._with_learner(law, native._build(law, base, ratio, passes=passes))
    assert kernel is not None
    return kernel


def _states(robot: pa.Robot, count: int = 12) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(7)
    model = robot.model
    return [(pin.integrate(model, pin.neutral(model), rng.uniform(-1.5, 1.5, robot.nv)),
             rng.uniform(-2.0, 2.0, robot.nv)) for _ in range(count)]


def _central(robot: pa.Robot, q: np.ndarray, v: np.ndarray, delta: float, monkeypatch: pytest.MonkeyPatch
             ) -> tuple[np.ndarray, np.ndarray]:
    monkeypatch.setattr(momentum, "DELTA", delta)
    return momentum.MomentumRegressor(robot).at(q, v)


@pytest.mark.numerics
def test_the_momentum_pieces_are_exact(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for robot in _arms(tmp_path):
        kernel = _kernel(robot, "mode_bank", passes=True)
        n, p = robot.nv, robot.n_parameters
        for q, v in _states(robot):
            out = np.empty((2 * n, p))
            assert kernel.momentum_pieces(q, v, out)
            python = np.vstack(_central(robot, q, v, DELTA, monkeypatch))
            coarse, fine = (np.vstack(_central(robot, q, v, d, monkeypatch)) for d in (1e-3, 5e-4))
            scale = np.abs(python).max()
            assert np.abs(out - python).max() <= CENTRAL * scale, robot.name
            assert np.abs(out - (4.0 * fine - coarse) / 3.0).max() <= RICHARDSON * scale, robot.name


@pytest.mark.numerics
@pytest.mark.parametrize("kind", ["slotine_li_bank", "mode_bank"])
def test_the_one_pass_torque_is_the_three_calls(tmp_path: Path, kind: str) -> None:
    """The torque of either law with the one-pass regressors and with Pinocchio's calls: the same bilinear form, so
    they differ by rounding only, a sum of p products each within a few ε (p ε ≈ 2e-14 here; measured 2e-16–7e-16
    of the torque's largest entry)."""
    for robot in _arms(tmp_path):
        fast, calls = (_kernel(robot, kind, passes) for passes in (True, False))
        theta = robot.parameters()
        rng = np.random.default_rng(3)
        for q, v in _states(robot):
            qd, vd, ad = q + rng.normal(0.0, 0.1, robot.nv), rng.normal(0.0, 1.0, robot.nv), \
                rng.normal(0.0, 3.0, robot.nv)
            taus = []
            for kernel in (fast, calls):
                tau = np.empty(robot.nv)
                assert kernel.torque(0, q, v, qd, vd, ad, theta, -1, tau)
                taus.append(tau)
            assert np.abs(taus[0] - taus[1]).max() <= robot.n_parameters * EPS * np.abs(taus[1]).max(), robot.name


def test_every_bundled_arm_qualifies_and_a_wrong_configuration_does_not(tmp_path: Path) -> None:
    for robot in _arms(tmp_path):
        kernel = _kernel(robot, "slotine_li_bank", passes=False)
        model = robot.model
        assert kernel.use_passes(pin.neutral(model), pin.integrate(model, pin.neutral(model), np.ones(robot.nv)))
        assert not kernel.use_passes(np.zeros(model.nq + 1), np.zeros(model.nq + 1))


@pytest.mark.numerics
@pytest.mark.parametrize("kind", ["slotine_li_bank", "mode_bank"])
def test_the_compiled_trace_is_the_learners(tmp_path: Path, kind: str) -> None:
    """The learner's tr(Φ Γ Φᵀ) from the core (``Learner.trace``, set where the law is compiled) is Python's sum of Φ
    against ``directions``: the same terms summed in another order (measured up to 2.2e-15 of it on three BLAS
    kernels; bound p ε, 1.6e-14 for p = 72); a slot it has not is refused (NaN, so Python computes it)."""
    rng = np.random.default_rng(5)
    for robot in _arms(tmp_path):
        settings = pa.ControllerSettings(kind=kind, learning="composite")  # type: ignore[arg-type]
        with native.using("native"):
            law = pa.make_controller(robot=robot, modes=[pa.Mode("empty", robot)], settings=settings).law
        learner = law.learner  # type: ignore[attr-defined]
        assert learner.trace is not None
        theta = robot.parameters()
        for _ in range(5):
            phi = rng.normal(0.0, 1.0, (robot.nv, robot.n_parameters))
            python = float(np.einsum("jp,jp->", phi, law.directions(theta, phi)))  # type: ignore[attr-defined]
            assert abs(learner.trace(theta, 0, phi) - python) <= robot.n_parameters * EPS * abs(python), robot.name
        assert np.isnan(learner.trace(theta, 7, phi))
