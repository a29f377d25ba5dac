"""Bounds on θ̂: clipped entries, and with the log-det metric mass bounds kept by scaling the whole body.

A body's pseudo-inertia J_b(π_b) is linear in its 10 parameters, so scaling them by c > 0 keeps J_b positive
definite and moves the mass to c·m: the mass is put on its bound without leaving the consistent set, where clipping
the mass alone while the first moment and inertia move on does leave it. A bound on one first moment or inertia
entry has no such projection, and is refused with that metric.
"""

from __future__ import annotations

import numpy as np

from piecewise_adaptive._typing import FloatArray, IntArray
from piecewise_adaptive.errors import ConfigError, EstimateBoundError
from piecewise_adaptive.model import consistency
from piecewise_adaptive.model.robot import Robot

_BODY = np.arange(10)  # a body's parameters from its mass on: m, m c (3), I (6)


class Bounds:
    """``lower``/``upper`` [units of θ] on a robot's parameters; ``logdet``: the masses' bounds scale their bodies."""

    def __init__(self, robot: Robot, lower: FloatArray | None, upper: FloatArray | None, logdet: bool) -> None:
        p = robot.n_parameters
        low = lower if lower is not None else np.full(p, -np.inf)
        high = upper if upper is not None else np.full(p, np.inf)
        bounded = np.flatnonzero(np.isfinite(low) | np.isfinite(high))
        inertial = bounded[bounded < robot.layout.inertial.stop] if logdet else bounded[:0]
        if np.any(inertial % 10 != 0):
            names = robot.parameter_names()
            raise ConfigError(
                "bounds", [names[int(i)] for i in inertial if i % 10],
                "bounds on masses, armatures and friction only with consistency = 'logdet' (a bound on one first "
                "moment or inertia entry cannot be kept without leaving the physically consistent set; the metric "
                "keeps them physical), or consistency = 'none'")
        self.names = robot.parameter_names()
        self._inertial = robot.layout.inertial
        self.masses: IntArray = inertial  # the bounded masses' indices in θ
        self._mass_lower, self._mass_upper = low[inertial], high[inertial]
        self._clipped: IntArray = np.setdiff1d(bounded, inertial)
        self._lower, self._upper = low[self._clipped], high[self._clipped]

    def block(self, z: FloatArray, dz: FloatArray) -> None:
        """The projection onto the bounds in continuous time, on the rate dz of θ̂ = z, in place: no push across a
        bound (a body at its mass bound keeps its rate less its scaling rate ṁ/m π_b, which has no mass rate)."""
        if self._clipped.size:
            index = self._clipped
            value, rate = z[index], dz[index]
            blocked = ((value <= self._lower) & (rate < 0.0)) | ((value >= self._upper) & (rate > 0.0))
            if blocked.any():
                dz[index[blocked]] = 0.0
        if self.masses.size:
            index = self.masses
            value, rate = z[index], dz[index]
            blocked = ((value <= self._mass_lower) & (rate < 0.0)) | ((value >= self._mass_upper) & (rate > 0.0))
            if blocked.any():
                rows = index[blocked][:, None] + _BODY
                dz[rows] -= (rate[blocked] / value[blocked])[:, None] * z[rows]

    def enforce(self, z: FloatArray) -> None:
        """θ̂ = z into its bounds, in place: a mass by scaling its body, the others by clipping."""
        if self._clipped.size:
            index = self._clipped
            z[index] = np.clip(z[index], self._lower, self._upper)
        if self.masses.size:
            index = self.masses
            mass = z[index]
            target = np.clip(mass, self._mass_lower, self._mass_upper)
            out = (target != mass) & (mass > 0.0)  # a mass <= 0 is inconsistent: the caller reports it
            if out.any():
                rows = index[out][:, None] + _BODY
                z[rows] *= (target[out] / mass[out])[:, None]
                z[index[out]] = target[out]  # exactly on the bound

    def blame(self, z: FloatArray) -> None:
        """EstimateBoundError naming a body that left the consistent set while its mass sat on its bound: its
        other parameters took up what the mass could not, the sign of a bound that leaves the true mass out."""
        if not self.masses.size:
            return
        index = self.masses
        mass = z[index]
        held = (mass <= self._mass_lower) | (mass >= self._mass_upper)
        lowest = consistency.smallest_eigenvalues(z[self._inertial])
        for k in np.flatnonzero(held & (lowest[index // 10] <= 0.0)):
            name = self.names[int(index[k])]
            raise EstimateBoundError(
                f"body {name.split('.')[0]!r} left the physically consistent set with its mass held at its bound "
                f"({float(mass[k]):g} kg): its first moment and inertia took up what the mass could not, which is "
                f"what a bound that leaves out the true mass does. Widen bounds[{name!r}] "
                f"(now [{self._mass_lower[k]:g}, {self._mass_upper[k]:g}])")
