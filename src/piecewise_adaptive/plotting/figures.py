"""Matplotlib figures of a Result: errors, inputs, estimates, each time axis with the mode strip.

Every figure reads without its first transient: y-limits come from the data after the first 0.2 s
and what they cut off is marked and written on the axes; estimates are shown as the relative error
of each parameter group, ‖θ̂_g − θ*_g‖/‖θ*_g‖ (masses, first moments, inertias, armature, friction),
so learning shows on a scale that starts at zero; legends sit to the right of the data; joints that
slide are in [m], [m/s] and [N]. Every function returns the Figure; given a ``path``, it also saves it there
(``save``: ConfigError for a suffix matplotlib cannot write or a path that cannot be written); ``size`` is the
figure's (width, height) [in].
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Literal

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.transforms import blended_transform_factory
from numpy.typing import NDArray

from piecewise_adaptive._files import atomic_write
from piecewise_adaptive.errors import ConfigError, UnknownNameError
from piecewise_adaptive.plotting.axes import (
    GROUP_COLOURS,
    MODE_STYLES,
    data_lines,
    group_errors,
    group_handles,
    joint_labels,
    legend_outside,
    mode_handles,
    note_clipped,
    robust_ylim,
    shade_modes,
    unit_label,
)
from piecewise_adaptive.result import Result

FloatArray = NDArray[np.float64]
Which = Literal["position", "velocity"]

__all__ = ["plot_control_input", "plot_error_comparison", "plot_joint_tracking", "plot_parameter_errors",
           "plot_parameters", "plot_result", "plot_tracking_error", "save", "shade_modes"]


def plot_result(result: Result, path: str | Path | None = None, title: str | None = None) -> Figure:
    """The standard set: position error, velocity error, control input and the estimates' errors.

    Each panel in the joints' units ([rad], [rad/s], [N·m]; [m], [m/s], [N] for prismatic joints), against t [s];
    ``title`` defaults to the run's name and controller. Raises ConfigError (a ``path`` ``save`` refuses).
    """
    rows = 4 if result.theta_hat.shape[1] else 3
    fig = Figure(figsize=(11, 2.3 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True)
    labels = joint_labels(result, "position")
    panels = [
        (result.error, f"position error q − q_d [{unit_label(result, 'position')}]", unit_label(result, "position")),
        (result.velocity_error, f"velocity error q̇ − q̇_d [{unit_label(result, 'velocity')}]",
         unit_label(result, "velocity")),
        (result.tau, f"control input u [{unit_label(result, 'effort')}]", unit_label(result, "effort")),
    ]
    for ax, (data, label, unit) in zip(axes, panels, strict=False):
        shade_modes(ax, result)
        for j in range(data.shape[1]):
            ax.plot(result.t, data[:, j], lw=0.8, label=labels[j], color=f"C{j}")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
        robust_ylim(ax, result.t, data, unit)
    legend_outside(axes[0], [*data_lines(axes[0]), *mode_handles(result)])
    _mark_saturation(axes[2], result)
    if rows == 4:
        _parameter_panel(axes[3], result)
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle(title or f"{result.info.name} ({result.info.controller})")
    if path is not None:
        save(fig, path)
    return fig


def _mark_saturation(ax: Axes, result: Result) -> None:
    """Red ticks along the bottom of the input panel at the samples with a clipped torque."""
    hit = result.saturations > 0
    if not np.any(hit):
        return
    along = blended_transform_factory(ax.transData, ax.transAxes)
    ticks = ax.plot(result.t[hit], np.full(int(hit.sum()), 0.06), "|", color="red", ms=6, transform=along,
                    label="torque limit hit")
    legend_outside(ax, ticks)


def _parameter_panel(ax: Axes, result: Result) -> None:
    shade_modes(ax, result)
    errors = group_errors(result)
    for (mode, group), values in errors.items():
        style = MODE_STYLES[result.mode_names.index(mode) % len(MODE_STYLES)]
        ax.plot(result.t, values, lw=1.0, ls=style, color=GROUP_COLOURS[group], label=f"{group} of {mode}")
    ax.set_ylabel(r"estimate error $\|\hat\theta_g - \theta^*_g\| / \|\theta^*_g\|$ [-]", fontsize=8)
    ax.grid(alpha=0.3)
    if errors:
        stacked = np.column_stack(list(errors.values()))
        robust_ylim(ax, result.t, stacked, "", include=(0.0,))
        change = float(np.max(np.ptp(stacked, axis=0)))
        low, high = ax.get_ylim()
        if change < 0.01 * (high - low):  # flat at this scale: say how flat
            ax.text(0.5, 0.5, f"the estimates' errors change by at most {change:.2g} over the run",
                    transform=ax.transAxes, ha="center", fontsize=8, bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
    legend_outside(ax, group_handles(result, errors), title="group (colour), estimate (line)")


def plot_parameter_errors(result: Result, title: str | None = None, path: str | Path | None = None,
                          size: tuple[float, float] = (9.0, 3.2)) -> Figure:
    """‖θ̂_g − θ*_g‖/‖θ*_g‖ [-] of each parameter group and mode's estimate over the run. Raises ConfigError (a run
    without estimates, e.g. of a nominal law; a ``path`` ``save`` refuses)."""
    if result.theta_hat.shape[1] == 0:
        raise ConfigError("plot_parameter_errors", result.info.controller, "a run with an adaptive controller")
    fig = Figure(figsize=size, layout="constrained")
    ax = fig.subplots()
    _parameter_panel(ax, result)
    ax.set_xlabel("time t [s]")
    ax.set_title(title or "estimate error per parameter group", fontsize=10)
    if path is not None:
        save(fig, path)
    return fig


def _single(title: str, ylabel: str, result: Result, size: tuple[float, float]) -> tuple[Figure, Axes]:
    fig = Figure(figsize=size, layout="constrained")
    ax = fig.subplots()
    shade_modes(ax, result)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    return fig, ax


def plot_tracking_error(
    result: Result, which: str = "position", title: str | None = None, path: str | Path | None = None,
    size: tuple[float, float] = (9.0, 3.0),
) -> Figure:
    """q − q_d [rad or m] (``which="position"``) or q̇ − q̇_d [rad/s or m/s] (``"velocity"``) of every joint.
    Raises UnknownNameError (another ``which``), ConfigError (a ``path`` ``save`` refuses)."""
    data, label = _pick(result, which, errors=True)
    fig, ax = _single(title or f"{which} tracking error", label, result, size)
    quantity: Which = "position" if which == "position" else "velocity"
    for j, name in enumerate(joint_labels(result, quantity)):
        ax.plot(result.t, data[:, j], lw=0.8, label=name, color=f"C{j}")
    robust_ylim(ax, result.t, data, unit_label(result, quantity))
    legend_outside(ax, [*data_lines(ax), *mode_handles(result)])
    if path is not None:
        save(fig, path)
    return fig


def plot_joint_tracking(
    result: Result, which: str = "position", title: str | None = None, path: str | Path | None = None,
    size: tuple[float, float] = (9.0, 3.0),
) -> Figure:
    """Joint positions [rad or m] (or velocities [rad/s or m/s], ``which="velocity"``) against the desired ones
    (dashed). Raises UnknownNameError (another ``which``), ConfigError (a ``path`` ``save`` refuses)."""
    actual, label = _pick(result, which, errors=False)
    desired = result.q_des if which == "position" else result.v_des
    fig, ax = _single(title or f"joint {which}s and desired ones", label, result, size)
    quantity: Which = "position" if which == "position" else "velocity"
    for j, name in enumerate(joint_labels(result, quantity)):
        ax.plot(result.t, actual[:, j], lw=0.8, label=name, color=f"C{j}")
        ax.plot(result.t, desired[:, j], lw=0.8, ls="--", color=f"C{j}", label=f"{name} desired")
    robust_ylim(ax, result.t, np.column_stack([actual, desired]), unit_label(result, quantity))
    legend_outside(ax, [*data_lines(ax), *mode_handles(result)])
    if path is not None:
        save(fig, path)
    return fig


def plot_control_input(
    result: Result, title: str | None = None, path: str | Path | None = None, size: tuple[float, float] = (9.0, 3.0),
    ylim: tuple[float, float] | None = None,
) -> Figure:
    """Control input u [N·m or N] of every joint; the y-limits leave out the first transient (or ``ylim`` [N·m or
    N]), and the peak they cut off is written on the axes. Raises ConfigError (a ``path`` ``save`` refuses)."""
    unit = unit_label(result, "effort")
    fig, ax = _single(title or "control input", f"control input u [{unit}]", result, size)
    for j, name in enumerate(joint_labels(result, "effort", prefix="u")):
        ax.plot(result.t, result.tau[:, j], lw=0.8, label=name, color=f"C{j}")
    if ylim is None:
        robust_ylim(ax, result.t, result.tau, unit)
    else:
        ax.set_ylim(*ylim)
        note_clipped(ax, result.t, result.tau, unit)
    _mark_saturation(ax, result)
    legend_outside(ax, [*data_lines(ax), *mode_handles(result)])
    if path is not None:
        save(fig, path)
    return fig


def plot_parameters(
    result: Result,
    transform: Callable[[FloatArray], FloatArray] | None = None,
    labels: Sequence[str] | None = None,
    title: str | None = None,
    path: str | Path | None = None,
    size: tuple[float, float] = (9.0, 3.6),
) -> Figure:
    """θ*(t) (dashed) and, for an adaptive run, the active estimate θ̂(t) (solid), one colour per quantity;
    an adaptive run adds a panel of each quantity's relative error ``(θ̂ − θ*)/|θ*|`` [-].

    ``transform`` maps parameter rows [sample × n_parameters] to displayed quantities [sample × k]
    (default: the parameters whose true value changes between modes), ``labels`` their names. The values are in
    SI units (θ: kg, kg·m, kg·m², N·m·s/rad, N·m). Raises ConfigError (a ``path`` ``save`` refuses).
    """
    true = result.theta_true[result.mode]
    if transform is None:
        idx = np.flatnonzero(np.ptp(result.theta_true, axis=0) > 0)
        if idx.size == 0:
            idx = np.arange(min(5, true.shape[1]))
        labels = labels or [result.parameter_names[i] for i in idx]
        transform = lambda rows: rows[:, idx]  # noqa: E731
    shown_true = transform(true)
    labels = list(labels or [f"p{k + 1}" for k in range(shown_true.shape[1])])
    has_estimate = result.theta_hat.shape[1] > 0
    fig = Figure(figsize=(size[0], size[1] * (1.7 if has_estimate else 1.0)), layout="constrained")
    axes = fig.subplots(2 if has_estimate else 1, 1, sharex=True, squeeze=False)[:, 0]
    ax = axes[0]
    shade_modes(ax, result)
    ax.set_title(title or "parameters", fontsize=10)
    ax.set_ylabel("value [SI]")
    ax.grid(alpha=0.3)
    estimate = transform(result.active_estimate()) if has_estimate else shown_true
    for k in range(shown_true.shape[1]):
        ax.plot(result.t, shown_true[:, k], lw=1.0, ls="--", color=f"C{k}", label=f"{labels[k]}*")
        if has_estimate:
            ax.plot(result.t, estimate[:, k], lw=0.9, color=f"C{k}", label=f"{labels[k]} estimate")
    robust_ylim(ax, result.t, np.column_stack([shown_true, estimate]), "")
    legend_outside(ax, [*data_lines(ax), *mode_handles(result)])
    if has_estimate:
        err_ax = axes[1]
        shade_modes(err_ax, result)
        scale = np.where(np.abs(shown_true) > 0, np.abs(shown_true), np.nan)
        rel = (estimate - shown_true) / scale
        for k in range(rel.shape[1]):
            err_ax.plot(result.t, rel[:, k], lw=0.9, color=f"C{k}", label=labels[k])
        err_ax.set_ylabel(r"$(\hat\theta - \theta^*) / |\theta^*|$ [-]")
        err_ax.grid(alpha=0.3)
        robust_ylim(err_ax, result.t, rel, "", include=(0.0,))
        legend_outside(err_ax)
    axes[-1].set_xlabel("time t [s]")
    if path is not None:
        save(fig, path)
    return fig


def _pick(result: Result, which: str, *, errors: bool) -> tuple[FloatArray, str]:
    if which not in ("position", "velocity"):
        raise UnknownNameError("quantity", which, ("position", "velocity"))
    unit = unit_label(result, "position" if which == "position" else "velocity")
    if which == "position":
        return (result.error, f"q − q_d [{unit}]") if errors else (result.q, f"joint position q [{unit}]")
    return (result.velocity_error, f"q̇ − q̇_d [{unit}]") if errors else (result.v, f"joint velocity q̇ [{unit}]")


def plot_error_comparison(
    results: Mapping[str, Result], path: str | Path | None = None, title: str = "tracking error",
    size: tuple[float, float] = (10.0, 3.6),
) -> Figure:
    """‖q − q_d‖ [rad or m] of several runs (label -> Result) on one time axis (log scale), mode strip of the first
    run. Raises ConfigError (no results, a ``path`` ``save`` refuses)."""
    if not results:
        raise ConfigError("results", {}, "at least one labelled Result")
    fig = Figure(figsize=size, layout="constrained")
    ax = fig.subplots()
    first = next(iter(results.values()))
    shade_modes(ax, first)
    floors = []
    for k, (label, res) in enumerate(results.items()):
        norm = np.linalg.norm(res.error, axis=1)
        ax.semilogy(res.t, np.maximum(norm, 1e-16), lw=0.9, label=label, color=f"C{k}")
        positive = norm[norm > 0]
        if positive.size:
            floors.append(float(np.percentile(positive, 0.5)))
    if floors:  # an exact start (error 0) would stretch the axis down to 1e-16
        ax.set_ylim(bottom=0.5 * min(floors))
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(f"‖q − q_d‖ [{unit_label(first, 'position')}]")
    ax.grid(alpha=0.3, which="both")
    legend_outside(ax, [*data_lines(ax), *mode_handles(first)])
    ax.set_title(title)
    if path is not None:
        save(fig, path)
    return fig


def save(fig: Figure, path: str | Path, dpi: int = 90) -> None:
    """Write a figure atomically (the previous file survives any failure) at ``dpi`` [dots per inch], in the format
    of ``path``'s suffix; ConfigError for a bad path or format."""
    path = Path(path)
    formats = fig.canvas.get_supported_filetypes()
    fmt = path.suffix[1:].lower()
    if fmt not in formats:
        raise ConfigError("plot path", str(path), f"a file ending in one of .{', .'.join(sorted(formats))}")
    atomic_write(path, lambda handle: fig.savefig(handle, dpi=dpi, format=fmt), "plot path")
