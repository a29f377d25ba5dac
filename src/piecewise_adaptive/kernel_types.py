"""The compiled core's classes as this package calls them (``piecewise_adaptive_core.Law`` and ``.Plant``, built
from ``native/``): each call returns whether it succeeded."""

from __future__ import annotations

from typing import Protocol

from piecewise_adaptive._typing import FloatArray


class LawKernel(Protocol):
    """The compiled law (``piecewise_adaptive_core.Law``): each call returns whether it succeeded."""

    @property
    def p(self) -> int: ...

    def torque(self, mode: int, q: FloatArray, v: FloatArray, q_des: FloatArray, v_des: FloatArray,
               a_des: FloatArray, z: FloatArray, key: int, tau: FloatArray, /) -> bool: ...

    def rate(self, mode: int, slot: int, q: FloatArray, v: FloatArray, a: FloatArray, q_des: FloatArray,
             v_des: FloatArray, a_des: FloatArray, z: FloatArray, ref: FloatArray, adapting: bool, key: int,
             dz: FloatArray, /) -> bool: ...

    def step(self, mode: int, slot: int, h: float, h_euler: float, q: FloatArray, v: FloatArray, measured: bool,
             a: FloatArray, v_prev: FloatArray, q_prev: FloatArray, q_des: FloatArray, v_des: FloatArray,
             a_des: FloatArray, z: FloatArray,
             ref: FloatArray, limit: FloatArray, limited: bool, may_adapt: bool, adapting: bool, tau: FloatArray,
             z_out: FloatArray, /) -> int: ...

    def closed_loop(self, mode: int, slot: int, x: FloatArray, q_des: FloatArray, v_des: FloatArray,
                    a_des: FloatArray, plant: PlantKernel, plant_mode: int, noisy: bool, noise: FloatArray,
                    ref: FloatArray, adapting: bool, xdot: FloatArray, tau: FloatArray, /) -> bool: ...

    def dp_stages(self, mode: int, slot: int, h: float, x: FloatArray, k: FloatArray, a: FloatArray, b: FloatArray,
                  e: FloatArray, atol: FloatArray, rtol: float, desired: FloatArray, plant: PlantKernel,
                  plant_mode: int, ref: FloatArray, adapting: bool, x_new: FloatArray, tau: FloatArray, /) -> float: ...

    def dp_stages_learning(self, *args: object) -> float: ...  # dp_stages with the learner's terms (core.cpp)

    def closed_loop_learning(self, *args: object) -> bool: ...  # closed_loop with the learner's terms, z's tail

    def post_step(self, z: FloatArray, /) -> bool: ...

    def set_learning(self, bandwidth: float, rate: float, order: int, stick_speed: float, /) -> None: ...

    def momentum_pieces(self, q: FloatArray, v: FloatArray, out: FloatArray, /) -> bool: ...

    def mode_inertias(self, q: FloatArray, estimates: FloatArray, out: FloatArray, /) -> bool: ...

    def use_passes(self, q0: FloatArray, q1: FloatArray, /) -> bool: ...

    def metric_trace(self, theta: FloatArray, slot: int, phi: FloatArray, /) -> float: ...

    def learn_step(self, *args: object) -> tuple[int, float, float]: ...  # a realtime step with the learner

    def sampled(self, *args: object) -> tuple[int, int, bool, int, int, list[float], int, int, int, int, float]:
        """A run of samples of the sampled loop (see native/src/core.cpp, Law::sampled)."""
        ...


class PlantKernel(Protocol):
    """The compiled plant (``piecewise_adaptive_core.Plant``)."""

    def accel(self, mode: int, q: FloatArray, v: FloatArray, tau: FloatArray, out: FloatArray, /) -> bool: ...

    def rk4(self, mode: int, q: FloatArray, v: FloatArray, tau: FloatArray, h: float, steps: int, /) -> bool: ...
