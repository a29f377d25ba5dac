"""Matplotlib figures of a Result: errors, inputs, estimates, with the mode strip on the time axis."""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.result import Result

_MODE_COLOURS = ("#dbe9f6", "#fde2cf", "#d9f0d3", "#ece1f2", "#f9f3c9", "#e0e0e0")


def shade_modes(ax: Axes, result: Result) -> None:
    """Shade the background of ``ax`` by active mode."""
    change = np.flatnonzero(np.diff(result.mode) != 0) + 1
    bounds = np.concatenate([[0], change, [len(result.t) - 1]])
    seen: set[int] = set()
    for i0, i1 in itertools.pairwise(bounds):
        m = int(result.mode[i0])
        label = result.mode_names[m] if m not in seen else None
        seen.add(m)
        ax.axvspan(result.t[i0], result.t[i1], color=_MODE_COLOURS[m % len(_MODE_COLOURS)], lw=0, label=label)


def plot_result(result: Result, path: str | Path | None = None, title: str | None = None) -> Figure:
    """The standard set: position error, velocity error, control input and parameter error."""
    rows = 4 if result.theta_hat.shape[1] else 3
    fig = Figure(figsize=(10, 2.4 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True)
    n = result.q.shape[1]
    panels = [
        (result.error, "position error q − q_d [rad]"),
        (result.velocity_error, "velocity error q̇ − q̇_d [rad/s]"),
        (result.tau, "control input u [N·m]"),
    ]
    for ax, (data, label) in zip(axes, panels, strict=False):
        shade_modes(ax, result)
        for j in range(n):
            ax.plot(result.t, data[:, j], lw=0.8, label=f"joint {j + 1}")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=7, ncol=min(n + len(result.mode_names), 8))
    if rows == 4:
        ax = axes[3]
        shade_modes(ax, result)
        for m, name in enumerate(result.mode_names):
            est = result.theta_hat[:, result.slot_of_mode[m]]
            rel = np.linalg.norm(est - result.theta_true[m], axis=1) / np.linalg.norm(result.theta_true[m])
            ax.plot(result.t, rel, lw=1.0, label=f"‖θ̂ − θ*‖/‖θ*‖ of {name}")
        ax.set_ylabel("parameter error [-]")
        ax.legend(loc="upper right", fontsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle(title or f"{result.meta.get('name', 'run')} ({result.meta.get('controller', '')})")
    if path is not None:
        save(fig, path)
    return fig


def plot_error_comparison(
    results: Mapping[str, Result], path: str | Path | None = None, title: str = "tracking error"
) -> Figure:
    """‖q − q_d‖ of several runs on one time axis (log scale), mode strip of the first run."""
    if not results:
        raise ConfigError("results", {}, "at least one labelled Result")
    fig = Figure(figsize=(10, 3.6), layout="constrained")
    ax = fig.subplots()
    first = next(iter(results.values()))
    shade_modes(ax, first)
    for label, res in results.items():
        ax.semilogy(res.t, np.maximum(np.linalg.norm(res.error, axis=1), 1e-16), lw=0.9, label=label)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("‖q − q_d‖ [rad]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)
    if path is not None:
        save(fig, path)
    return fig


def save(fig: Figure, path: str | Path, dpi: int = 110) -> None:
    """Write a figure; ConfigError if the folder does not exist."""
    path = Path(path)
    if not path.parent.is_dir():
        raise ConfigError("plot path", str(path), "a file in an existing folder")
    fig.savefig(path, dpi=dpi)
