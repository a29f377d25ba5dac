"""Bounds on θ̂: with the log-det metric a mass bound scales its body, a bound that leaves out the true mass is
named, and bounds on first moments and inertia entries are refused; without it entries are clipped."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.bounds import Bounds
from piecewise_adaptive.errors import EstimateConsistencyError
from piecewise_adaptive.model import consistency
from piecewise_adaptive.studies.robustness import sweep_scenario


def _controller(**changes: object) -> pa.BankLaw:
    sc = sweep_scenario("mode_bank", 1.0, 1.0)
    ctrl = sc.replace(controller=dataclasses.replace(sc.controller, **changes)).build_controller()  # type: ignore[arg-type]
    assert isinstance(ctrl, pa.BankLaw)
    return ctrl


def test_bounds_are_enforced_after_each_step() -> None:
    ctrl = _controller(bounds={"wrist_3_link.m": [0.1, 3.5]})
    z = ctrl.begin_segment(1)
    index = ctrl.robot.parameter_names().index("wrist_3_link.m")
    z[index] = 12.0
    ctrl.post_step(z)
    assert z[index] == 3.5
    assert consistency.is_consistent(z[:60])  # the body scaled onto the bound, not its mass alone clipped


def test_a_body_at_its_mass_bound_keeps_its_rate_less_its_scaling_rate() -> None:
    """In continuous time, a body pushed across its mass bound moves by dπ − (ṁ/m) π: no mass rate left, and the
    rest of the body scaled with the mass it could not take (a rate away from the bound is left alone)."""
    ctrl = _controller(bounds={"wrist_3_link.m": [0.1, 3.5]})
    z = ctrl.begin_segment(1)
    index = ctrl.robot.parameter_names().index("wrist_3_link.m")
    body = slice(index, index + 10)
    ctrl.bounds.enforce(z)
    z[body] *= 3.5 / z[index]  # a consistent body exactly at its upper bound
    rng = np.random.default_rng(2)
    dz = rng.normal(size=z.size)
    for push in (1.0, -1.0):
        rate = dz.copy()
        rate[index] = push
        out = rate.copy()
        ctrl.bounds.block(z, out)
        if push > 0.0:  # across the bound
            np.testing.assert_allclose(out[body], rate[body] - (push / 3.5) * z[body], rtol=1e-15)
            assert out[index] == 0.0
        else:
            np.testing.assert_array_equal(out[:60], rate[:60])  # the inertial block (armatures sit on their bound 0)
        np.testing.assert_array_equal(out[:index], rate[:index])  # other bodies untouched



def _bound_scenario(base: Path, kind: str, control: str, bound: list[float], gamma: float = 100.0) -> pa.Scenario:
    """An own 4-joint arm whose part mode makes the last link 2.0 kg; the estimate starts at 0.6 of the truth and a
    high gain overshoots it (2.55 kg unbounded), so that an upper bound on that mass binds."""
    (base / "arm.urdf").write_text(arm_urdf(4, masses=(4.0, 2.5, 1.2, 0.5)))
    return pa.Scenario.from_dict({
        "robot": {"urdf": "arm.urdf"},
        "modes": [{"name": "empty"}, {"name": "part", "payloads": [{"mass": 1.5, "com": [0.02, 0.0, 0.05]}]}],
        "schedule": {"kind": "periodic", "sequence": ["empty", "part"], "period": 1.5},
        "reference": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 3, "fraction": 0.5},
        "controller": {"kind": kind, "gamma": gamma, "bounds": {"link4.m": bound},
                       "initial_estimate": {"source": "true", "scale": 0.6}},
        "simulation": {"duration": 3.0, "control": control},
    }, base)


@pytest.mark.parametrize(("kind", "control"), [("mode_bank", "sampled"), ("slotine_li_bank", "sampled"),
                                               ("mode_bank", "continuous")])
@pytest.mark.slow
@pytest.mark.mutation
def test_a_mass_bound_that_binds_scales_its_body_and_keeps_it_consistent(tmp_path: Path, kind: str,
                                                                         control: str) -> None:
    """From the independent check: with the log-det metric, a mass bound that bound stopped the run as "too
    coarse" (at 1.51 s here, every law and loop): the mass was held while its body's first moment and inertia
    moved on, out of the consistent set. The body is now scaled onto the bound: the run ends, the mass reaches
    the bound and no more, and every logged estimate is consistent."""
    result = _bound_scenario(tmp_path, kind, control, [0.1, 2.05]).run()
    assert result.t[-1] == pytest.approx(3.0)
    mass = result.theta_hat[:, :, result.parameter_names.index("link4.m")]
    assert mass.max() == 2.05
    inertial = slice(0, 40)
    assert all(consistency.is_consistent(result.theta_hat[k, s, inertial])
               for k in range(0, len(result.t), 20) for s in range(result.theta_hat.shape[1]))


@pytest.mark.slow
@pytest.mark.mutation
def test_a_mass_bound_that_leaves_out_the_true_mass_is_named_with_advice_that_works(tmp_path: Path) -> None:
    """A bound far below the true 2.0 kg at a high gain: the body's other parameters take up what the mass cannot
    until they leave the consistent set. The stop names the body and the bound (not the step); widening the bound,
    as it says, runs."""
    with pytest.raises(pa.InconsistentEstimateError, match="^simulation stopped at t = .* in mode 'part': " + re.escape(
            "body 'link4' left the physically consistent set with its mass held at its bound (1.25 kg): its first "
            "moment and inertia took up what the mass could not, which is what a bound that leaves out the true mass "
            "does. Widen bounds['link4.m'] (now [0.1, 1.25])")):
        _bound_scenario(tmp_path, "mode_bank", "sampled", [0.1, 1.25]).run()
    assert _bound_scenario(tmp_path, "mode_bank", "sampled", [0.1, 2.2]).run().t[-1] == pytest.approx(3.0)


def test_with_the_logdet_metric_only_masses_armatures_and_friction_are_bounded() -> None:
    """A bound on one first moment or inertia entry cannot be kept without leaving the consistent set: refused by
    name with the log-det metric, taken (and clipped) with consistency = 'none'."""
    with pytest.raises(pa.ConfigError, match=r"bounds: got \['wrist_3_link.mc_z'\], expected bounds on masses, "
                                             r"armatures and friction only with consistency = 'logdet'"):
        _controller(bounds={"wrist_3_link.mc_z": [0.0, 0.1], "wrist_3_link.m": [0.1, 3.0]})
    plain = _controller(bounds={"wrist_3_link.mc_z": [-0.1, 0.1]}, consistency="none")
    z = plain.begin_segment(0)
    index = plain.robot.parameter_names().index("wrist_3_link.mc_z")
    z[index] = 5.0
    plain.post_step(z)
    assert z[index] == 0.1


def _lowest_eigenvalue(body: np.ndarray) -> float:
    """The smallest eigenvalue of a body's pseudo-inertia J = [[½tr(I)1 − I, h], [hᵀ, m]], written from the
    parameters (m, h = m c, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz) here, not by ``consistency``."""
    m, h = body[0], body[1:4]
    ixx, ixy, iyy, ixz, iyz, izz = body[4:]
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    j = np.zeros((4, 4))
    j[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    j[:3, 3] = j[3, :3] = h
    j[3, 3] = m
    return float(np.linalg.eigvalsh(j)[0])


def test_blame_names_only_a_body_whose_mass_is_on_a_bound_and_that_is_not_consistent() -> None:
    """``blame`` (the reason the log-det law stops) on an arm of three rods with mass bounds link1 [2, 4], link2
    [1.5, 6], link3 [1, 4] (true masses 4, 3, 2): a body on its bound that is still consistent (link1 at 4 kg, its
    smallest pseudo-inertia eigenvalue 0.002 kg·m², below 1) and an inconsistent one inside its bounds (link2,
    I_xx = −1) are not blamed; a body on its lower bound exactly (link3 scaled to 1 kg, where ``enforce`` puts a
    mass) that is inconsistent is, and so is a point mass at the body's origin held at its upper bound (smallest
    eigenvalue exactly 0: not positive definite, hence not consistent)."""
    robot = pa.Robot.from_urdf_text(arm_urdf(3), name="three")
    names, p = robot.parameter_names(), robot.n_parameters
    lower, upper = np.full(p, -np.inf), np.full(p, np.inf)
    for name, (low, high) in {"link1.m": (2.0, 4.0), "link2.m": (1.5, 6.0), "link3.m": (1.0, 4.0)}.items():
        lower[names.index(name)], upper[names.index(name)] = low, high
    bounds = Bounds(robot, lower, upper, logdet=True)
    theta = robot.parameters()
    assert theta[[0, 10, 20]].tolist() == [4.0, 3.0, 2.0]
    z = theta.copy()
    z[14] = -1.0  # link2.I_xx: inconsistent, mass inside its bounds
    lowest = [_lowest_eigenvalue(z[10 * b : 10 * b + 10]) for b in range(3)]
    assert 0.0 < lowest[0] <= 1.0  # link1, on its upper bound: measured 0.002
    assert lowest[1] < 0.0
    bounds.blame(z)  # neither is blamed
    held_low = z.copy()
    held_low[20:30] *= 0.5  # link3 at 1 kg, its lower bound exactly
    held_low[24] = -1.0
    assert held_low[20] == 1.0
    assert _lowest_eigenvalue(held_low[20:30]) < 0.0
    with pytest.raises(EstimateConsistencyError, match=re.escape(
            "body 'link3' left the physically consistent set with its mass held at its bound (1 kg)")) as info:
        bounds.blame(held_low)
    assert "Widen bounds['link3.m'] (now [1, 4])" in str(info.value)
    point = theta.copy()
    point[10:20] = 0.0
    point[10] = 6.0  # link2: a point mass at its origin, on its upper bound
    assert _lowest_eigenvalue(point[10:20]) == 0.0
    with pytest.raises(EstimateConsistencyError, match=re.escape("body 'link2' left the physically consistent set "
                                                                 "with its mass held at its bound (6 kg)")):
        bounds.blame(point)
