"""What the arm learnt, carried to the modes not used yet: ``controllers.transfer``."""

from __future__ import annotations

import numpy as np
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.bounds import Bounds
from piecewise_adaptive.controllers.transfer import Transfer


def _arm() -> tuple[pa.Robot, np.ndarray]:
    """Our 3-joint arm and the priors of four modes: empty, 1 kg, 0.3 kg (declared) and a created slot's copy."""
    arm = pa.Robot.from_urdf_text(arm_urdf(3), name="three_joints")
    priors = np.array([arm.parameters(), arm.with_payload(1.0, [0.0, 0.0, 0.05]).parameters(),
                       arm.with_payload(0.3, [0.02, 0.0, 0.04]).parameters(), arm.parameters()])
    return arm, 0.8 * priors


def test_a_declared_mode_never_used_is_its_prior_plus_what_the_base_mode_learnt() -> None:
    """Mode 0 (the base) learnt: its estimate moved from its prior. Mode 1 was used (it keeps its own estimate),
    mode 2 never was (its prior plus the base's correction), the created slot 3 neither, but its prior is a copy:
    untouched."""
    _, priors = _arm()
    transfer = Transfer(priors, np.array([True, True, True, False]), base=0)
    estimates = priors.copy()
    estimates[0] = 1.1 * priors[0]
    estimates[1] = 1.2 * priors[1]
    original = estimates.copy()
    transfer.predict(estimates, np.array([3.0, 1.0, 0.0, 0.0]))
    np.testing.assert_array_equal(estimates[[0, 1, 3]], original[[0, 1, 3]])
    expected = priors[2] + 0.1 * priors[0]
    assert np.abs(estimates[2] - expected).max() <= 4.5e-16 * np.abs(priors).max()  # (a sum of three: 2 ε)
    transfer.predict(estimates, np.array([3.0, 1.0, 0.5, 0.0]))  # used now: its own
    assert np.abs(estimates[2] - expected).max() <= 4.5e-16 * np.abs(priors).max()


def test_a_start_is_put_into_the_bounds_and_refused_where_it_leaves_the_consistent_set() -> None:
    """A start from the base's estimate: within the bounds on a mass (clipped, the body scaled), and None where the
    base's correction (its first link 40 % lighter than the prior says, the mode's prior 0.3 of the base's) leaves a
    body with a negative mass, so that the slot starts from its prior."""
    arm, priors = _arm()
    inertial = arm.layout.inertial
    transfer = Transfer(priors, np.array([True, True, True, False]), base=0)
    free = Bounds(arm, None, None, logdet=True)
    base = 1.05 * priors[0]
    start = transfer.start(2, base, free, inertial)
    assert start is not None
    assert np.abs(start - (priors[2] + 0.05 * priors[0])).max() <= 4.5e-16 * np.abs(priors).max()
    upper = np.full(arm.n_parameters, np.inf)
    upper[0] = 0.9 * start[0]  # the first link's mass
    bounded = transfer.start(2, base, Bounds(arm, None, upper, logdet=True), inertial)
    assert bounded is not None
    assert bounded[0] == upper[0]
    lighter = priors.copy()
    lighter[2, :10] = 0.3 * priors[0, :10]  # the mode's first link lighter than the base's correction takes away
    base = priors[0].copy()
    base[:10] *= 0.6
    refused = Transfer(lighter, np.array([True, True, True, False]), base=0)
    assert refused.start(2, base, free, inertial) is None
    assert refused.start(2, base, free, None) is not None  # (no consistency asked for: the start as it is)
