"""``identify``: an arm's parameters, or one working mode's, from a log of (t, q, [q̇], τ).

The steps, each its own module: the log matched to the model's joints (``log_files.match_joints``), put on the
robot's ticks (``ticks.to_ticks``: repeats dropped, skipped ticks filled in), filtered (``signals.filtered``: one
zero-phase filter for q and τ, q̇ and q̈ from the filtered q), stacked into W at the measured ticks of the first
``1 − holdout`` of the log, fitted (``fit``: weighted least squares on the base parameters, then the physically
consistent fit with the model's values as the prior), and checked on the last ``holdout`` of the log, which the
fit never saw (``report``).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.identification.base import base_parameters
from piecewise_adaptive.identification.fit import consistent_fit, weighted_least_squares
from piecewise_adaptive.identification.log import JointLog
from piecewise_adaptive.identification.log_files import match_joints, read_log
from piecewise_adaptive.identification.report import Holdout, Identification, holdout_report
from piecewise_adaptive.identification.signals import Velocity, filtered, zero_phase
from piecewise_adaptive.identification.ticks import to_ticks
from piecewise_adaptive.identification.units import check_units
from piecewise_adaptive.model import consistency
from piecewise_adaptive.model.robot import Robot

DEFAULT_HOLDOUT = 0.3  # the last 30 % of the log checks the fit
DEFAULT_PRIOR_WEIGHT = 0.01  # the prior counts as this fraction of the data: λ = 0.01 · (fit samples × joints)
EDGE = 0.3  # [s] the hold-out's end whose error is compared with its interior's (``Holdout.edge_ratio``)


def identify(
    robot: Robot,
    log: JointLog | str | Path,
    *,
    mode: str | None = None,
    friction: bool | None = None,
    offsets: bool = True,
    consistent: bool = True,
    prior: FloatArray | None = None,
    prior_weight: float = DEFAULT_PRIOR_WEIGHT,
    cutoff: float | None = None,
    velocity: Velocity = "derived",
    holdout: float = DEFAULT_HOLDOUT,
    period: float | None = None,
    max_gap: int = 50,
    topic: str | None = None,
) -> Identification:
    """Fit ``robot``'s parameters θ to ``log`` (a ``JointLog`` or the path of a CSV, NPZ or ROS 2 bag).

    ``friction``: viscous and Coulomb friction per joint (None: as ``robot.friction``); ``offsets``: a constant
    torque offset per joint (a sensor's bias; reported, not part of θ); ``consistent``: the physically consistent
    fit (every body's pseudo-inertia ≻ 0, armature and friction ≥ 0) with ``prior`` (default ``robot.parameters()``,
    its inertial part made consistent where it is not) weighted by ``prior_weight`` (the log-det divergence from it
    counts as that fraction of the data's rows: λ = prior_weight · samples · joints); otherwise weighted least
    squares on the base parameters, the undetermined combinations taken from the prior. ``cutoff`` [Hz] of the
    zero-phase filter (None: from the spectrum of q); ``velocity``: ``"derived"`` from q or the log's
    ``"logged"`` one; ``holdout``: the fraction at the end of the log kept out of the fit to check it; ``period``
    [s]: the robot's tick (None: estimated from the log); ``max_gap`` [ticks]: the longest run of missing ticks
    filled in (``to_ticks``); ``topic``: a bag's JointState topic where it has several.

    A log whose positions leave the model's joint ranges, or whose logged velocity disagrees with dq/dt by more than
    a factor 2 (degrees for radians, milliseconds for seconds, another arm), is refused with a LogError saying so.
    The log is in [s], [rad or m], [rad/s or m/s] and [N·m or N]; θ comes back in the model's units.

    Raises LogError (an unreadable or malformed log, joints the log lacks, other units, a bad ``period``,
    ``max_gap``, ``cutoff`` or ``velocity``, too few ticks for the filter), ConfigError (``holdout`` not in (0, 1),
    ``prior_weight`` <= 0, a ``prior`` of the wrong length, too few measured samples for the parameters).
    """
    started = time.perf_counter()
    if not isinstance(log, JointLog):
        log = read_log(log, topic=topic, mode=mode)
    _check_options(holdout, prior_weight)
    friction = robot.friction if friction is None else bool(friction)
    model = _with_friction(robot, friction)
    log = match_joints(log, model)
    check_units(log, model)
    ticks = to_ticks(log, period, max_gap=max_gap)
    sig = filtered(ticks, cutoff, velocity)
    n, p = model.nv, model.n_parameters
    extra = tuple(f"{j}.offset" for j in model.joint_names) if offsets else ()
    columns = p + len(extra)
    w = np.zeros((sig.q.shape[0], n, columns))
    block = np.zeros((n, p))
    for k in range(sig.q.shape[0]):  # one Pinocchio call per tick: the log's length, not the control loop
        w[k, :, :p] = model.regressor_into(block, sig.q[k], sig.v[k], sig.a[k])
    if offsets:
        w[:, :, p:] = np.eye(n)
    # the same filter on both sides of τ = Wθ (linear in θ, so F(τ) = F(W)θ exactly): a Coulomb step, which the
    # filter smears in τ, is smeared alike in W's column (Gautier's parallel filtering)
    w = zero_phase(w.reshape(w.shape[0], -1), sig.cutoff, sig.period).reshape(w.shape)
    split = round((1.0 - holdout) * sig.q.shape[0])
    fit_rows = np.flatnonzero(sig.measured[:split])
    if fit_rows.size * n < 2 * columns:
        raise ConfigError("identify: the log", f"{fit_rows.size} measured samples before the hold-out",
                          f"at least {int(np.ceil(2 * columns / n))} for {columns} parameters")
    base = base_parameters(model, extra)
    wls = weighted_least_squares(w[fit_rows], sig.tau[fit_rows], base.independent)
    theta0 = _prior(model, prior)
    x0 = np.concatenate([theta0, np.zeros(len(extra))])
    if consistent:
        lam = prior_weight * fit_rows.size * n
        x, iterations = _consistent(model, w[fit_rows], sig.tau[fit_rows], wls.sigma, x0, lam, columns)
    else:
        # the base parameters from the data; each dependent column at its prior value, the base column it folds
        # into taking β − K θ_D
        x = x0.copy()
        x[base.independent] = wls.x - base.K @ x0[base.dependent]
        iterations = 0
    theta, offset = x[:p], (x[p:] if offsets else None)
    hold = split + np.flatnonzero(sig.measured[split:])  # the samples the robot measured, none filled in
    report: Holdout = holdout_report(w[hold] @ x, sig.tau[hold], ticks.log.tau[hold], sig.t[hold], EDGE)
    prior_report: Holdout = holdout_report(w[hold, :, :p] @ theta0, sig.tau[hold], ticks.log.tau[hold], sig.t[hold],
                                           EDGE)
    return Identification(
        robot=model.with_parameters(theta), theta=theta, offsets=offset, prior=theta0, mode=mode or log.mode,
        source=log.source, base=base, wls=wls, holdout=report, prior_holdout=prior_report,
        method="consistent" if consistent else "least squares", prior_weight=prior_weight, cutoff=sig.cutoff,
        period=sig.period, velocity_lag=sig.lag, ticks=ticks, iterations=iterations,
        seconds=time.perf_counter() - started, fit_samples=int(fit_rows.size), holdout_samples=int(hold.size),
    )


def _check_options(holdout: float, prior_weight: float) -> None:
    if isinstance(holdout, bool) or not isinstance(holdout, int | float) or not 0.0 < holdout < 1.0:
        raise ConfigError("holdout", holdout, "a fraction of the log in (0, 1), e.g. 0.3")
    if isinstance(prior_weight, bool) or not isinstance(prior_weight, int | float) or not (
            np.isfinite(prior_weight) and prior_weight > 0.0):
        raise ConfigError("prior_weight", prior_weight, "a finite number > 0")


def _with_friction(robot: Robot, friction: bool) -> Robot:
    """A copy of ``robot`` whose θ has the friction columns or not."""
    if robot.friction == friction:
        return robot.copy()
    out = Robot(robot.model.copy(), name=robot.name, friction=friction, urdf_xml=robot.urdf_xml,
                package_dirs=robot.package_dirs, locked_joints=robot.locked_joints, mjcf_path=robot.mjcf_path,
                urdf_path=robot.urdf_path, check=False)
    out.payloads, out.tool_frame = robot.payloads, robot.tool_frame
    return out


def _prior(model: Robot, prior: FloatArray | None) -> FloatArray:
    """The prior θ⁰: each body's pseudo-inertia made positive definite where the model's is not (a massless link:
    J⁰ + δ·1 with δ a thousandth of the arm's mean body trace)."""
    theta = model.parameters() if prior is None else np.asarray(prior, dtype=float).copy()
    if theta.shape != (model.n_parameters,) or not np.isfinite(theta).all():
        raise ConfigError("prior", getattr(prior, "shape", prior),
                          f"a finite θ of {model.n_parameters} entries in the order of robot.parameter_names()")
    inertial = theta[model.layout.inertial].reshape(-1, 10)
    j = consistency.pseudo_inertias(inertial.reshape(-1))
    traces = np.einsum("bxx->b", j)
    delta = 1e-3 * max(float(np.mean(np.abs(traces))), 1e-9)
    for b in np.flatnonzero(consistency.smallest_eigenvalues(inertial.reshape(-1)) <= delta * 1e-3):
        lowest = float(np.linalg.eigvalsh(j[b])[0])
        fixed = j[b] + (delta - min(lowest, 0.0)) * np.eye(4)
        inertial[b] = fixed.reshape(16) @ consistency._E_PINV_T
    theta[model.layout.inertial] = inertial.reshape(-1)
    return theta


def _consistent(model: Robot, w: FloatArray, tau: FloatArray, sigma: FloatArray, x0: FloatArray,
                prior_weight: float, columns: int) -> tuple[FloatArray, int]:
    """The consistent fit on the weighted rows, from the prior with armature and friction lifted off 0."""
    a = (w / sigma[None, :, None]).reshape(-1, columns)
    y = (tau / sigma).reshape(-1)
    gram, rhs, y2 = a.T @ a, a.T @ y, float(y @ y)
    lay = model.layout
    nonnegative = [np.arange(lay.armature.start, lay.armature.stop)]
    if lay.viscous is not None and lay.coulomb is not None:
        nonnegative += [np.arange(lay.viscous.start, lay.viscous.stop), np.arange(lay.coulomb.start, lay.coulomb.stop)]
    index = np.concatenate(nonnegative).astype(np.int64)
    start = x0.copy()
    # strictly inside the bounds: a hundredth of the prior's largest such value, or of 1 (SI) where all are 0
    lift = 1e-2 * max(float(np.abs(x0[index]).max()), 1.0)
    start[index] = np.maximum(start[index], lift)
    nb = (lay.inertial.stop - lay.inertial.start) // 10
    # every scalar (armature, friction, offsets) gets a Gaussian prior at the model's value whose width is the value
    # that alone would explain its joint's RMS torque: nothing where the data sees the parameter, a hold where it
    # does not (a Coulomb friction and an offset on a joint that never reverses, the data's own null direction)
    scalar = np.arange(lay.armature.start, columns)
    joint = np.argmax(np.abs(w[:, :, scalar]).sum(axis=0), axis=0)  # the joint each diagonal column acts on
    column_rms = np.sqrt(np.mean(w[:, joint, scalar] ** 2, axis=0))
    torque_rms = np.sqrt(np.mean(tau**2, axis=0))[joint]
    width = np.where(column_rms > 0.0, torque_rms / np.where(column_rms > 0.0, column_rms, 1.0), 1.0)
    width = np.maximum(width, 1e-12 * max(float(width.max()), 1e-300))
    result = consistent_fit(gram, rhs, y2, x0[lay.inertial], nb, index, prior_weight, start,
                            (scalar.astype(np.int64), x0[scalar], width))
    return result.x, result.iterations
