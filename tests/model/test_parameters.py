"""The parameter vector θ: names follow the layout; writing θ into a model and reading it back is exact."""

from __future__ import annotations

import numpy as np

import piecewise_adaptive as pa


def test_with_parameters_round_trips(ur5: pa.Robot, rng: np.random.Generator) -> None:
    theta = ur5.parameters() * rng.uniform(0.5, 1.5, ur5.n_parameters)
    assert np.allclose(ur5.with_parameters(theta).parameters(), theta, atol=1e-12)


def test_parameter_names_follow_layout(ur5: pa.Robot) -> None:
    names = ur5.parameter_names()
    assert len(names) == ur5.n_parameters
    assert names[0] == "shoulder_link.m"
    assert names[ur5.layout.armature.start] == "shoulder_pan_joint.armature"
    friction = pa.Robot.from_example("ur5", friction=True)
    assert friction.parameter_names()[-1] == "wrist_3_joint.coulomb"



def test_friction_parameters_are_written_into_the_model(rng: np.random.Generator) -> None:
    """With friction columns, θ's viscous and Coulomb parts reach the model: read back, and in the dynamics."""
    robot = pa.Robot.from_example("ur5", friction=True)
    lay = robot.layout
    assert lay.viscous is not None
    assert lay.coulomb is not None
    theta = robot.parameters() * rng.uniform(0.5, 1.5, robot.n_parameters)
    theta[lay.viscous] = np.linspace(0.1, 0.6, 6)
    theta[lay.coulomb] = np.linspace(0.7, 0.2, 6)
    other = robot.with_parameters(theta)
    assert np.allclose(other.parameters(), theta, rtol=1e-12, atol=1e-12)
    assert np.array_equal(other.model.damping, theta[lay.viscous])
    assert np.array_equal(other.model.friction, theta[lay.coulomb])
    q, v, a = rng.uniform(-1.0, 1.0, (3, 6))
    assert np.allclose(other.inverse_dynamics(q, v, a), robot.regressor(q, v, a) @ theta, rtol=0.0, atol=1e-9)
