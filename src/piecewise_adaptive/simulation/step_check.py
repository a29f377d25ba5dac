"""Before a run: does the step resolve the fastest closed-loop rate? If not, say which gain and what step works.

Fixed-step RK4 is stable on a decaying mode λ while |λ| h ≤ 2.78 (the real-axis edge of its stability
region); we ask |λ| h ≤ 2.5. The sampled loop updates the torque once per period T with the state it
read, so a mode decays by (1 − |λ| T) per period: it oscillates above |λ| T = 1 and grows above 2; we ask
|λ| T ≤ 1. The rates come from the law's gains and the plant's inertia D(q) along the reference.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers.base import Controller
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.modes import Mode, Schedule
from piecewise_adaptive.reference import Reference
from piecewise_adaptive.simulation.mode_map import ModeMap
from piecewise_adaptive.simulation.settings import SimulationSettings

RK4_LIMIT = 2.5
SAMPLED_LIMIT = 1.0
SAMPLES = 25


def fastest_rate(
    modes: Sequence[Mode], schedule: Schedule, reference: Reference, controller: Controller, duration: float
) -> tuple[float, str, str]:
    """(rate [1/s], mode, gain) of the fastest closed-loop mode over the modes the schedule uses."""
    names = [m.name for m in modes]
    mode_map = ModeMap.make(modes, controller)
    q = reference.evaluate_many(np.linspace(0.0, duration, SAMPLES))[0]
    best = (0.0, names[0], "")
    for name in schedule.mode_names():
        index = names.index(name)
        robot = modes[index].robot
        for qk in q:
            rate, gain, _ = rate_at(controller, mode_map.controller_index(index), robot, qk)
            if rate > best[0]:
                best = (rate, name, gain)
    return best


def rate_at(controller: Controller, mode: int, robot: Robot, q: FloatArray) -> tuple[float, str, str]:
    """(rate [1/s], the gain that sets it, the joint it acts on or "") of the controller's ``mode`` on ``robot``'s
    inertia at q [rad]: what a loop's period must resolve (a loop that learns its period checks it as it runs)."""
    rate, gain = controller.fastest_rate(mode, robot.mass_matrix(q))
    if "#" not in gain:
        return rate, gain, ""
    joint = robot.joint_names[int(gain.split("#")[1])]
    return rate, f"{gain.split(' #')[0]} (K_D/D on joint {joint!r})", joint


def loop_rate(controller: Controller, robot: Robot, mode: int, q: FloatArray) -> tuple[float, str, str]:
    """``rate_at`` in the order a loop binds its arguments (``functools.partial(loop_rate, law, robot)``)."""
    return rate_at(controller, mode, robot, q)


def _round(x: float, up: bool) -> float:
    """``x`` to two significant digits, rounded up or down (so that the advised value is on the safe side)."""
    scale = 10.0 ** (math.floor(math.log10(x)) - 1)
    return (math.ceil(x / scale) if up else math.floor(x / scale)) * scale


def _advice(gain: str) -> str:
    if gain.startswith("KD"):
        return "or lower KD (KD_bandwidth, the default, sets K_D = KD_bandwidth · D(q0): the same rate on every joint)"
    return f"or lower {gain}"


def check_step(
    modes: Sequence[Mode], schedule: Schedule, reference: Reference, controller: Controller,
    settings: SimulationSettings,
) -> None:
    """ConfigError naming the gain and a step that works when the step cannot follow the closed loop."""
    rate, mode, gain = fastest_rate(modes, schedule, reference, controller, settings.duration)
    if rate == 0.0:
        return
    if settings.control == "sampled":
        period = 1.0 / settings.control_rate
        if rate * period > SAMPLED_LIMIT:
            raise ConfigError(
                "simulation control_rate [Hz]", settings.control_rate,
                f"at least {_round(rate / SAMPLED_LIMIT, up=True):g} Hz: in mode {mode!r} the closed loop has a rate "
                f"of {rate:.3g} 1/s (set by {gain}), which a loop updated every {period:.3g} s cannot follow; "
                f"{_advice(gain)}",
            )
        return
    if settings.integrator == "rk45":
        if RK4_LIMIT / rate < 0.1 * settings.dt:  # ten times finer than fixed steps of dt would be
            warnings.warn(
                f"in mode {mode!r} the closed loop has a rate of {rate:.3g} 1/s (set by {gain}): rk45 will take "
                f"steps of about {RK4_LIMIT / rate:.2g} s and the run will be slow; {_advice(gain)}",
                UserWarning, stacklevel=4,
            )
        return
    if rate * settings.dt > RK4_LIMIT:
        raise ConfigError(
            "simulation dt [s]", settings.dt,
            f"at most {_round(RK4_LIMIT / rate, up=False):g} s: in mode {mode!r} the closed loop has a rate of "
            f"{rate:.3g} 1/s (set by {gain}), too fast for RK4 at this step; {_advice(gain)}",
        )
