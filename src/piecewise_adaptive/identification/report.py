"""What an identification found and how well it predicts what it did not see: ``Identification`` and ``Holdout``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from piecewise_adaptive._files import atomic_write
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.identification.base import BaseParameters
from piecewise_adaptive.identification.fit import LeastSquares
from piecewise_adaptive.identification.ticks import TickLog
from piecewise_adaptive.model import consistency
from piecewise_adaptive.model.robot import Robot


@dataclass(frozen=True)
class Holdout:
    """Torque prediction on the hold-out: ``overall`` = ‖τ̂ − τ‖/‖τ‖ over every joint and sample [-] against the
    filtered torque, ``per_joint`` (n,) [-], ``raw`` [-] the same against the unfiltered torque (sensor noise
    included), ``edge_ratio`` [-] the RMS error of the hold-out's last ``edge`` [s] over that of its interior (its
    first and last ``edge`` seconds left out): 1 means the log's end costs nothing extra. ``t`` [s], ``tau`` and
    ``tau_hat`` [N·m or N, N × n] for plots."""

    overall: float
    per_joint: FloatArray
    raw: float
    edge_ratio: float
    edge: float
    t: FloatArray
    tau: FloatArray
    tau_hat: FloatArray


def holdout_report(tau_hat: FloatArray, tau: FloatArray, raw: FloatArray, t: FloatArray, edge: float) -> Holdout:
    """The prediction ``tau_hat`` against the filtered ``tau`` and the ``raw`` torque [N·m or N, N × n] at times
    ``t`` [s]; ``edge`` [s]: the length of the hold-out's end compared with its interior."""
    error = tau_hat - tau
    per_joint = np.linalg.norm(error, axis=0) / np.maximum(np.linalg.norm(tau, axis=0), 1e-300)
    last = t >= t[-1] - edge
    inner = (t > t[0] + edge) & ~last
    with np.errstate(divide="ignore", invalid="ignore"):  # an interior fitted exactly: inf, not a warning
        ratio = float(np.sqrt(np.mean(error[last] ** 2)) / np.sqrt(np.mean(error[inner] ** 2))) if inner.any() \
            else np.nan
    return Holdout(float(np.linalg.norm(error) / np.linalg.norm(tau)), per_joint,
                   float(np.linalg.norm(tau_hat - raw) / np.linalg.norm(raw)), ratio, edge, t, tau, tau_hat)


@dataclass(frozen=True)
class Identification:
    """The result of ``identify``: the parameters, their analysis, and the hold-out check.

    ``robot`` carries θ = ``theta`` [the model's units, p]; ``offsets`` (n,) [N·m or N] per joint or None; ``prior`` the
    θ⁰ the consistent fit was pulled towards; ``base`` the base parameters and ``wls`` their weighted least-squares fit
    (relative standard deviations, condition number); ``holdout`` the check of the fit and ``prior_holdout`` the prior's
    on the same samples; ``cutoff`` [Hz], ``period`` [s], ``velocity_lag`` [s] (how far the logged q̇ trailed dq/dt),
    ``ticks`` what putting the log on the robot's ticks did; ``seconds`` [s] the run time; ``method`` "consistent" or
    "least squares"; ``prior_weight`` [-]; ``iterations`` of the consistent fit; ``fit_samples`` and
    ``holdout_samples``: the measured ticks fitted and checked.
    """

    robot: Robot
    theta: FloatArray
    offsets: FloatArray | None
    prior: FloatArray
    mode: str | None
    source: str
    base: BaseParameters
    wls: LeastSquares
    holdout: Holdout
    prior_holdout: Holdout
    method: str
    prior_weight: float
    cutoff: float
    period: float
    velocity_lag: float
    ticks: TickLog
    iterations: int
    seconds: float
    fit_samples: int
    holdout_samples: int

    @property
    def condition(self) -> float:
        """Condition number of the weighted, column-scaled base regressor of the fit's samples [-]."""
        return self.wls.condition

    def masses(self) -> FloatArray:
        """Each body's identified mass and the prior's [kg], shape (n_bodies, 2)."""
        lay = self.robot.layout
        return np.stack([self.theta[lay.inertial][::10], self.prior[lay.inertial][::10]], axis=1)

    def smallest_eigenvalues(self) -> FloatArray:
        """Each body's smallest pseudo-inertia eigenvalue [kg·m²]: > 0 where physically consistent."""
        return consistency.smallest_eigenvalues(self.theta[self.robot.layout.inertial])

    def provenance(self) -> dict[str, Any]:
        """Where the slot came from, as the bank file keeps it (JSON-ready)."""
        return {
            "source": self.source, "method": self.method, "holdout_error": self.holdout.overall,
            "holdout_samples": self.holdout_samples, "fit_samples": self.fit_samples, "cutoff_hz": self.cutoff,
            "condition": self.condition, "prior_weight": self.prior_weight,
            "offsets": None if self.offsets is None else [float(o) for o in self.offsets],
        }

    def summary(self) -> str:
        """A few lines: the hold-out error, per joint, the edges, the masses against the prior, the fit's numbers."""
        h, names = self.holdout, self.robot.joint_names
        lines = [
            f"identification of {self.robot.name!r}{'' if self.mode is None else f' in mode {self.mode!r}'} from "
            f"{self.source or 'a log'} ({self.method}, {self.seconds:.1f} s)",
            f"  hold-out torque error {100 * h.overall:.2f} % (raw torque {100 * h.raw:.2f} %; the prior: "
            f"{100 * self.prior_holdout.overall:.1f} %), " + (
                f"error in the last {h.edge:g} s / the interior's {h.edge_ratio:.2f}" if np.isfinite(h.edge_ratio)
                else f"(the hold-out is too short to compare its last {h.edge:g} s with its interior)"),
            "  per joint: " + ", ".join(f"{j} {100 * e:.2f} %" for j, e in zip(names, h.per_joint, strict=True)),
            f"  {self.base.rank} base parameters of {len(self.base.names)}, condition number {self.condition:.3g}, "
            f"largest relative std {100 * float(np.max(self.wls.relative_std)):.3g} %",
            f"  cut-off {self.cutoff:.3g} Hz, tick {1e3 * self.period:.6g} ms, {self.ticks.repeats} repeated and "
            f"{self.ticks.torn} torn samples dropped, {self.ticks.filled} ticks filled in (theirs and skipped "
            f"ones), logged velocity "
            f"{1e3 * self.velocity_lag:.3g} ms behind dq/dt",
            "  masses [kg] (prior): " + ", ".join(
                f"{self.robot.body_name(b + 1)} {m:.3g} ({m0:.3g})" for b, (m, m0) in enumerate(self.masses())),
        ]
        if self.offsets is not None:
            lines.append("  torque offsets: " + ", ".join(f"{o:+.3g}" for o in self.offsets))
        return "\n".join(lines)

    def figure(self, path: str | Path | None = None) -> Figure:
        """Measured (filtered) against predicted torque per joint on the hold-out; saved to ``path`` if given (its
        suffix gives the format, PNG by default). Raises ConfigError (a ``path`` that cannot be written)."""
        h = self.holdout
        n = h.tau.shape[1]
        fig = Figure(figsize=(9.0, 1.6 * n + 0.8), layout="constrained")
        axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
        for j, ax in enumerate(axes):
            ax.plot(h.t, h.tau[:, j], color="black", lw=1.0, label="measured (filtered)")
            ax.plot(h.t, h.tau_hat[:, j], color="tab:orange", lw=1.0, ls="--", label="identified model")
            ax.set_ylabel(f"{self.robot.joint_names[j]}\n[{self.robot.joint_unit(j, 'effort')}]", fontsize=8)
            ax.text(0.99, 0.92, f"{100 * h.per_joint[j]:.2f} %", transform=ax.transAxes, ha="right", va="top",
                    fontsize=8)
        axes[0].legend(loc="upper left", fontsize=8, ncols=2)
        axes[0].set_title(f"hold-out torque, {100 * h.overall:.2f} % overall ({self.method})", fontsize=10)
        axes[-1].set_xlabel("t [s]")
        if path is not None:
            fmt = Path(path).suffix.lstrip(".") or "png"
            atomic_write(path, lambda handle: fig.savefig(handle, dpi=120, format=fmt), "figure path")
        return fig
