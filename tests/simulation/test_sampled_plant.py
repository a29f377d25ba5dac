"""The sampled loop's plant is the continuous loop's: a model's own joint friction acts in both."""

from __future__ import annotations

import numpy as np
from helpers import friction_arm

import piecewise_adaptive as pa


def test_the_sampled_plant_has_the_models_friction_like_the_continuous_one() -> None:
    """Found while building the learning study: the sampled plant ran ABA without the mode's own friction (only the
    plant-only friction of [simulation]), so a robot loaded with friction = true moved differently there. The
    nominal law compensates the friction it knows, so the two loops agree only if both plants have it: measured
    2.8e-4 rad apart after 1 s (the held torque of a 2 kHz loop); without the fix the sampled run ran away (686
    rad); bound 1e-3."""
    arm, modes = friction_arm()
    mode_list = [pa.Mode(name, robot) for name, robot in modes.items()]
    reference = pa.Sinusoid(6, amplitude=0.3, frequency=0.5, offset=[0.0, -1.2, 1.5, -1.9, -1.5, 0.0])
    schedule = pa.PeriodicSchedule(["empty"], 1.0)
    q0, v0, _ = reference.evaluate(0.0)
    runs = {}
    for control in ("continuous", "sampled"):
        settings = pa.SimulationSettings(duration=1.0, dt=5e-4, control=control, control_rate=2000.0)
        ctrl = pa.build_controller(pa.ControllerSettings(kind="nominal"), arm, mode_list)
        run = pa.simulate if control == "continuous" else pa.simulate_sampled
        runs[control] = run(mode_list, schedule, reference, ctrl, q0, v0, settings)
    gap = np.abs(runs["continuous"].q[-1] - runs["sampled"].q[-1]).max()
    assert gap < 1e-3
