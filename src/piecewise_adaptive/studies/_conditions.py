"""The conditions of a digital loop the studies share (docs/realtime.md): the UR5 cycle under (a)–(d).

``STUDY_LEARNING``: the studies of the digital loop, the comparison, the robustness sweeps and the Monte Carlo runs
were measured with gradient learning (the default until concurrent learning became it) and keep it, so that their
reports stay what they measured; the learning study (``studies.learning``) compares the methods.
"""

from __future__ import annotations

import dataclasses

from piecewise_adaptive._typing import ControllerKind, LearningMethod
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.scenario import Scenario, load_scenario

#: the learning method of the studies other than the learning study (module docstring)
STUDY_LEARNING: LearningMethod = "gradient"

CONDITIONS = {
    "a": "continuous time, exact q̈",
    "b": "sampled 1 kHz, finite-difference q̈",
    "c": "(b) + noise (q 1e-5 rad, q̇ 1e-3 rad/s) + unmodelled friction (0.5 N·m·s/rad, 0.5 N·m), σ = 0.05 1/s",
    "d": "(c) at 500 Hz with the URDF's torque limits; Slotine–Li's K_D = 10·D̂_i(q0) (KD_bandwidth, the default) "
         "instead of the cycle's absolute K_D = 10, whose 597 1/s wrist pole the pre-run check refuses at 500 Hz",
}


def condition_scenario(law: ControllerKind, condition: str, duration: float | None = None) -> Scenario:
    """The bundled UR5 cycle with ``law`` under one of CONDITIONS."""
    if condition not in CONDITIONS:
        raise ConfigError("condition", condition, f"one of {sorted(CONDITIONS)}")
    scenario = load_scenario("ur5_payload_cycle")
    controller = dataclasses.replace(scenario.controller, kind=law, learning=STUDY_LEARNING)
    sim = scenario.simulation
    if condition != "a":
        sim = dataclasses.replace(sim, control="sampled", control_rate=1000.0, acceleration="finite_difference",
                                  torque_limit="none")
    if condition in ("c", "d"):
        sim = dataclasses.replace(sim, position_noise=1e-5, velocity_noise=1e-3, viscous=0.5, coulomb=0.5, seed=3)
        controller = dataclasses.replace(controller, sigma=0.05)
    if condition == "d":
        sim = dataclasses.replace(sim, control_rate=500.0, torque_limit="urdf")
        controller = dataclasses.replace(controller, kd=None)
    scenario = dataclasses.replace(scenario, controller=controller, simulation=sim)
    return scenario.replace(name=f"{law} ({condition})", duration=duration)
