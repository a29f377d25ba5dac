"""What every figure of a run shares: the mode strip on the time axis, y-limits that the first transient
does not flatten (with what was cut off written on the axes), legends outside the data, joint units
([rad] or [m], [N·m] or [N]) and the parameter groups of θ.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence
from typing import Literal

import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.transforms import blended_transform_factory
from numpy.typing import NDArray

from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.result import Result

FloatArray = NDArray[np.float64]
Quantity = Literal["position", "velocity", "effort"]

MODE_COLOURS = ("#dbe9f6", "#fde2cf", "#d9f0d3", "#ece1f2", "#f9f3c9", "#e0e0e0")
STRIP_COLOURS = ("#6a9fd4", "#f0a064", "#74b866", "#a584c0", "#d8c44a", "#9a9a9a")
#: [s] the start of a run left out of the y-limits (the first transient of a computed-torque law)
TRANSIENT = 0.2
#: parameter groups of θ, by the suffix of their names (``parameters`` module)
GROUPS: dict[str, tuple[str, ...]] = {
    "masses": (".m",), "first moments": (".mc_x", ".mc_y", ".mc_z"),
    "inertias": (".I_xx", ".I_xy", ".I_yy", ".I_xz", ".I_yz", ".I_zz"), "armature": (".armature",),
    "friction": (".viscous", ".coulomb"),
}
GROUP_COLOURS = {"masses": "#1f77b4", "first moments": "#ff7f0e", "inertias": "#2ca02c", "armature": "#9467bd",
                 "friction": "#8c564b"}
MODE_STYLES = ("-", "--", ":", "-.")


def shade_modes(ax: Axes, result: Result, strip: bool = True) -> None:
    """Shade the background of ``ax`` by active mode, with a stronger strip along its bottom edge; where the
    controller detected its modes, a second strip above it shows the mode it used (``strip=False``: no strips).
    The x-limits become the run's [s]."""
    along = blended_transform_factory(ax.transData, ax.transAxes)
    for i0, i1 in result.segments():
        m = int(result.mode[i0])
        start, end = result.t[i0], result.t[min(i1, len(result.t) - 1)]
        ax.axvspan(start, end, color=MODE_COLOURS[m % len(MODE_COLOURS)], lw=0, zorder=0)
        if strip:
            ax.fill_between([start, end], 0.0, 0.025, transform=along, color=STRIP_COLOURS[m % len(STRIP_COLOURS)],
                            lw=0, zorder=1)
    if strip and not np.array_equal(result.mode_used, result.mode):
        change = np.flatnonzero(np.diff(result.mode_used)) + 1
        for i0, i1 in itertools.pairwise([0, *change.tolist(), len(result.t)]):
            m = int(result.mode_used[i0])
            start, end = result.t[i0], result.t[min(i1, len(result.t) - 1)]
            ax.fill_between([start, end], 0.03, 0.055, transform=along, color=STRIP_COLOURS[m % len(STRIP_COLOURS)],
                            lw=0, zorder=1, hatch="//", alpha=0.8)
    ax.set_xlim(result.t[0], result.t[-1])


def mode_handles(result: Result) -> list[Patch]:
    """Legend entries of the modes' colours."""
    names = [name if name.startswith("mode") else f"mode {name}" for name in result.mode_names]
    return [Patch(color=STRIP_COLOURS[m % len(STRIP_COLOURS)], label=name) for m, name in enumerate(names)]


def data_lines(ax: Axes) -> list[Line2D]:
    """The lines of ``ax`` that carry a label (not the off-scale markers)."""
    return [line for line in ax.get_lines() if not str(line.get_label()).startswith("_")]


def legend_outside(ax: Axes, handles: Sequence[object] | None = None, title: str | None = None) -> None:
    """The legend to the right of the axes, out of the data."""
    kwargs: dict[str, object] = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0,
                                 "fontsize": 7, "title": title, "title_fontsize": 7, "frameon": False}
    if handles is not None:
        kwargs["handles"] = handles
    ax.legend(**kwargs)


def robust_ylim(ax: Axes, t: FloatArray, data: FloatArray, unit: str, skip: float = TRANSIENT,
                include: Sequence[float] = ()) -> None:
    """y-limits from the data after the first ``skip`` s (at most a quarter of the run), padded 8 %;
    the full range when the start does not double it (a smooth decay is drawn whole, a spike is not).
    What lies outside is noted."""
    data = np.asarray(data, float).reshape(len(t), -1)
    finite = np.isfinite(data).all(axis=1)
    if not finite.any():
        return
    skip = min(skip, 0.25 * float(t[-1] - t[0]))
    late = finite & (t >= t[0] + skip)
    late = late if late.any() else finite
    low, high = float(np.min(data[late])), float(np.max(data[late]))
    full_low, full_high = float(np.min(data[finite])), float(np.max(data[finite]))
    for value in include:
        low, high = min(low, value), max(high, value)
        full_low, full_high = min(full_low, value), max(full_high, value)
    span = max(high - low, 1e-12 * max(1.0, abs(high)))
    if (full_high - full_low) <= 2.0 * span:
        low, high, span = full_low, full_high, max(full_high - full_low, span)
    ax.set_ylim(low - 0.08 * span, high + 0.08 * span)
    ax.ticklabel_format(axis="y", useOffset=False)
    note_clipped(ax, t, data, unit)


def note_clipped(ax: Axes, t: FloatArray, data: FloatArray, unit: str) -> None:
    """Mark and write the extreme value beyond each y-limit of ``ax``, e.g. '↑ 1.25e+05 N·m at t = 0 s'."""
    data = np.asarray(data, float).reshape(len(t), -1)
    low, high = ax.get_ylim()
    along = blended_transform_factory(ax.transData, ax.transAxes)
    for side, beyond, pick in (("top", data > high, np.nanargmax), ("bottom", data < low, np.nanargmin)):
        if not beyond.any():
            continue
        flat = int(pick(np.where(beyond, data, np.nan)))
        i, j = divmod(flat, data.shape[1])
        y, arrow, va = (0.985, "↑", "top") if side == "top" else (0.04, "↓", "bottom")
        ax.plot([t[i]], [y], marker="^" if side == "top" else "v", color="black", ms=5, transform=along,
                clip_on=False, zorder=5)
        ax.text(0.99, y, f"{arrow} off scale: {data[i, j]:.3g} {unit} at t = {t[i]:.2g} s", transform=ax.transAxes,
                ha="right", va=va, fontsize=7, bbox={"facecolor": "white", "alpha": 0.8, "lw": 0, "pad": 1.5},
                zorder=6)


@functools.lru_cache(maxsize=8)
def _prismatic(urdf_xml: str, locked: tuple[tuple[str, float], ...]) -> tuple[bool, ...]:
    robot = Robot.from_urdf_text(urdf_xml, check=False)  # the recorded URDF has its locked joints fixed already
    return tuple(bool(p) for p in robot.prismatic)


def prismatic(result: Result) -> NDArray[np.bool_]:
    """Which joints of the run's arm slide (from the URDF it recorded; all turn without one)."""
    record = result.info.robot
    n = result.q.shape[1]
    if record.urdf_xml is None:
        return np.zeros(n, dtype=bool)
    flags = np.array(_prismatic(record.urdf_xml, record.locked_joints), dtype=bool)
    return flags if flags.size == n else np.zeros(n, dtype=bool)


_UNITS = {"position": ("rad", "m"), "velocity": ("rad/s", "m/s"), "effort": ("N·m", "N")}


def unit_label(result: Result, quantity: Quantity) -> str:
    """'rad', 'm' or 'rad or m' (likewise for velocities and efforts) for the run's joints."""
    kinds = set(prismatic(result).tolist())
    turn, slide = _UNITS[quantity]
    return " or ".join(unit for unit, flag in ((turn, False), (slide, True)) if flag in kinds)


def joint_labels(result: Result, quantity: Quantity, prefix: str = "joint ") -> list[str]:
    """One legend label per joint, with its unit where the arm mixes turning and sliding joints."""
    slides = prismatic(result)
    mixed = 0 < slides.sum() < slides.size
    return [f"{prefix}{j + 1}" + (f" [{_UNITS[quantity][int(s)]}]" if mixed else "") for j, s in enumerate(slides)]


def parameter_groups(names: Sequence[str]) -> dict[str, NDArray[np.intp]]:
    """Group name -> indices into θ (groups with no parameter left out)."""
    out = {}
    for group, suffixes in GROUPS.items():
        idx = np.array([i for i, n in enumerate(names) if n.endswith(suffixes)], dtype=np.intp)
        if idx.size:
            out[group] = idx
    return out


def group_errors(result: Result) -> dict[tuple[str, str], FloatArray]:
    """(mode, group) -> ‖θ̂_g − θ*_g‖ / ‖θ*_g‖ over the run, of that mode's own estimate (groups whose true
    value is zero are left out: their relative error has no scale)."""
    out = {}
    for m, mode in enumerate(result.mode_names):
        estimate = result.theta_hat[:, result.slot_of_mode[m]]
        for group, idx in parameter_groups(result.parameter_names).items():
            scale = float(np.linalg.norm(result.theta_true[m, idx]))
            if scale > 0:
                out[(mode, group)] = np.linalg.norm(estimate[:, idx] - result.theta_true[m, idx], axis=1) / scale
    return out


def group_handles(result: Result, errors: dict[tuple[str, str], FloatArray]) -> list[Line2D]:
    """Legend entries: one colour per group shown, one line style per mode."""
    groups = list(dict.fromkeys(g for _, g in errors))
    handles = [Line2D([], [], color=GROUP_COLOURS[g], lw=1.2, label=g) for g in groups]
    shared = len(set(result.slot_of_mode.tolist())) < len(result.mode_names)  # one estimate for several modes
    if len(result.mode_names) > 1:
        handles += [Line2D([], [], color="black", lw=1.0, ls=MODE_STYLES[m % len(MODE_STYLES)],
                           label=rf"shared $\hat\theta$ vs $\theta^*$ of {n}" if shared else rf"$\hat\theta$ of {n}")
                    for m, n in enumerate(result.mode_names)]
    return handles
