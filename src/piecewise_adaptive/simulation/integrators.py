"""Integrators of the closed loop x = (q, q̇, θ̂): fixed-step RK4 and Dormand–Prince 5(4) with error control.

Dormand–Prince uses SciPy's tableau (``scipy.integrate.RK45``: A, B, C, E and the dense-output matrix P)
in a loop of our own, because the closed loop needs what ``solve_ivp`` cannot give: a step whose
stages meet an estimate outside the consistent set (D̂ not positive definite) is rejected and retried
smaller instead of failing; bounds on θ̂ are projected after each accepted step; and when the step
would fall below ``min_step`` the error names the state component that forces it. The error is
measured in the max norm, component by component, against ``atol_k + rtol·|x_k|``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import EstimateConsistencyError, EstimateInertiaError


@functools.cache
def _tableau() -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """SciPy's Dormand–Prince 5(4): A, B, C, E and P (imported on first use: scipy.integrate is slow to load)."""
    from scipy.integrate import RK45  # noqa: PLC0415

    return tuple(np.asarray(x, dtype=float) for x in (RK45.A, RK45.B, RK45.C, RK45.E, RK45.P))  # type: ignore[return-value]

_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 5.0

#: what a stage may raise when the trial step has taken the estimate somewhere it cannot be used
STAGE_ERRORS = (EstimateInertiaError, EstimateConsistencyError, FloatingPointError)

Rhs = Callable[[float, FloatArray], FloatArray]


class StepSizeError(Exception):
    """The step fell below min_step: ``component`` is the index of the state entry that forced it."""

    def __init__(self, t: float, h: float, component: int, cause: BaseException | None) -> None:
        super().__init__(f"step {h:.3g} s at t = {t:.6g} s")
        self.t, self.h, self.component, self.cause = t, h, component, cause


class DormandPrince:
    """Dormand–Prince 5(4) over one segment at a time; switch instants are segment ends, never straddled."""

    def __init__(self, rhs: Rhs, atol: FloatArray, rtol: float, max_step: float, min_step: float) -> None:
        self.rhs = rhs
        self.atol, self.rtol = atol, rtol
        self.max_step, self.min_step = max_step, min_step
        self.k = np.empty((7, atol.shape[0]))
        self._a, self._b, self._c, self._e, self._p = _tableau()
        self.tableau = (self._a, self._b, self._e)  # (A [6 × 5], B [6], E [7]: a compiled trial's)
        self.nodes = np.append(self._c[1:6], 1.0)  # the stages' times after the first, in units of h from t
        self.h = max_step
        self.accepted = self.rejected = 0

    def segment(
        self, t0: float, t1: float, x: FloatArray, f0: FloatArray,
        accept: Callable[[float, float, FloatArray, FloatArray], FloatArray | None],
    ) -> tuple[FloatArray, FloatArray]:
        """Integrate from t0 to t1 [s] from x with f0 = f(t0, x); returns (x(t1), f(t1, x(t1))).

        ``accept(t, h, x, x_new)`` is called after each accepted step (``dense`` then interpolates inside
        it); it may return a changed x_new (a projection), whose rate is then evaluated again.
        """
        k, t = self.k, t0
        k[0] = f0
        last_cause: BaseException | None = None
        while t < t1:
            h = min(self.h, self.max_step)
            if t + 1.01 * h >= t1:  # land exactly on the segment's end
                h = t1 - t
            try:
                x_new, ratio = self._trial(t, h, x)
            except STAGE_ERRORS as error:
                last_cause, ratio = error, np.inf
            if ratio <= 1.0:
                projected = accept(t, h, x, x_new)
                t, x = t + h, x_new
                if projected is not None:
                    x = projected
                    k[0] = self.rhs(t, x)
                else:
                    k[0] = k[6]
                self.accepted += 1
                factor = _MAX_FACTOR if ratio == 0.0 else min(_MAX_FACTOR, _SAFETY * ratio**-0.2)
                self.h = h * factor
                last_cause = None
                continue
            self.rejected += 1
            factor = 0.25 if not np.isfinite(ratio) else max(_MIN_FACTOR, _SAFETY * ratio**-0.2)
            self.h = h * factor
            if self.h < self.min_step:
                raise StepSizeError(t, self.h, int(np.argmax(self._ratios(h, x, x_new))) if np.isfinite(ratio) else -1,
                                    last_cause)
        return x, k[0].copy()

    def _trial(self, t: float, h: float, x: FloatArray) -> tuple[FloatArray, float]:
        """A trial step of h from x at t: x(t + h) and its error ratio (≤ 1: accepted), the stages compiled where the
        right-hand side has them (``ClosedLoop.stages``); FloatingPointError where a value is not finite."""
        compiled = getattr(self.rhs, "stages", None)
        if compiled is not None and (out := compiled(t, h, x, self)) is not None:
            return out  # type: ignore[no-any-return]
        x_new = self._stages(t, h, x)
        ratio = float(self._ratios(h, x, x_new).max())
        if not np.isfinite(ratio):
            raise FloatingPointError("a stage became non-finite")
        return x_new, ratio

    def _ratios(self, h: float, x: FloatArray, x_new: FloatArray) -> FloatArray:
        """Each component's error over its tolerance, atol + rtol max(|x|, |x_new|), of the last trial step."""
        scale = self.atol + self.rtol * np.maximum(np.abs(x), np.abs(x_new))
        out: FloatArray = np.abs(h * (self._e @ self.k)) / scale
        return out

    def _stages(self, t: float, h: float, x: FloatArray) -> FloatArray:
        k, rhs, a, c = self.k, self.rhs, self._a, self._c
        for i in range(1, 6):
            k[i] = rhs(t + c[i] * h, x + h * (a[i, :i] @ k[:i]))
        x_new = x + h * (self._b @ k[:6])
        k[6] = rhs(t + h, x_new)
        return x_new

    def dense(self, x: FloatArray, h: float, theta: float) -> FloatArray:
        """x(t + θh) inside the last accepted step (θ in [0, 1]), 4th order (Dormand–Prince's interpolant)."""
        q = self.k.T @ self._p  # (n_x, 4)
        powers = theta ** np.arange(1, 5)
        out: FloatArray = x + h * (q @ powers)
        return out


def rk4_step(rhs: Rhs, t: float, h: float, x: FloatArray, k1: FloatArray) -> FloatArray:
    """One classical RK4 step from x with k1 = f(t, x)."""
    k2 = rhs(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = rhs(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = rhs(t + h, x + h * k3)
    out: FloatArray = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return out
