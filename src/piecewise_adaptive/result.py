"""Result of a run: logged arrays, per-visit metrics, save and load."""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from piecewise_adaptive.errors import ConfigError

FloatArray = NDArray[np.float64]

_ARRAYS = (
    "t", "q", "v", "q_des", "v_des", "tau", "mode", "theta_hat", "theta_true", "V", "slot_of_mode", "saturations",
)


@dataclass(frozen=True)
class Visit:
    """One stay in a mode: error metrics over [start, end] [s]."""

    mode: str
    number: int  # 1 for the mode's first visit, 2 for its second...
    start: float
    end: float
    peak_error: float  # max ‖q − q_d‖ [rad]
    rms_error: float  # RMS of ‖q − q_d‖ [rad]
    peak_torque: float  # max |u| over joints [N·m]
    parameter_error: float  # ‖θ̂ − θ*‖ / ‖θ*‖ at the end of the visit (NaN without an estimate)
    saturations: int = 0  # control samples with a torque at its limit


class Visits(list[Visit]):
    """The visits of a run, printed as a table."""

    def __str__(self) -> str:
        head = (f"{'mode':<14}{'visit':>6}{'start':>9}{'end':>9}{'peak|e|':>11}{'rms|e|':>11}{'peak|u|':>10}"
                f"{'θ err':>9}{'sat':>7}")
        rows = [head, "-" * len(head)]
        for v in self:
            rows.append(
                f"{v.mode:<14}{v.number:>6}{v.start:>9.2f}{v.end:>9.2f}{v.peak_error:>11.3e}"
                f"{v.rms_error:>11.3e}{v.peak_torque:>10.1f}{v.parameter_error:>9.3f}{v.saturations:>7d}"
            )
        return "\n".join(rows)


@dataclass
class Result:
    """Logged run. Arrays have one row per logged sample; ``theta_hat`` is [sample, slot, parameter]."""

    t: FloatArray
    q: FloatArray
    v: FloatArray
    q_des: FloatArray
    v_des: FloatArray
    tau: FloatArray
    mode: NDArray[np.int64]
    theta_hat: FloatArray
    theta_true: FloatArray  # [mode, parameter]
    V: FloatArray
    slot_of_mode: NDArray[np.int64]
    mode_names: list[str]
    parameter_names: list[str]
    meta: dict[str, object] = field(default_factory=dict)
    saturations: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __post_init__(self) -> None:
        if self.saturations.shape != self.t.shape:
            self.saturations = np.zeros(len(self.t), dtype=np.int64)

    @property
    def error(self) -> FloatArray:
        """q − q_d [rad]."""
        return self.q - self.q_des

    @property
    def velocity_error(self) -> FloatArray:
        """q̇ − q̇_d [rad/s]."""
        return self.v - self.v_des

    def segments(self) -> list[tuple[int, int]]:
        """[i0, i1) sample ranges of the visits, in time order (the last one holds the final sample)."""
        change = np.flatnonzero(np.diff(self.mode) != 0) + 1
        bounds = np.concatenate([[0], change, [len(self.t)]])
        return [(int(a), int(b)) for a, b in itertools.pairwise(bounds)]

    def visits(self) -> Visits:
        """One row per visit of a mode, in time order."""
        out = Visits()
        counts: dict[str, int] = {}
        enorm = np.linalg.norm(self.error, axis=1)
        for i0, i1 in self.segments():
            m = int(self.mode[i0])
            name = self.mode_names[m]
            counts[name] = counts.get(name, 0) + 1
            last = i1 - 1
            out.append(
                Visit(
                    mode=name,
                    number=counts[name],
                    start=float(self.t[i0]),
                    end=float(self.t[i1] if i1 < len(self.t) else self.t[-1]),
                    peak_error=float(enorm[i0:i1].max()),
                    rms_error=float(np.sqrt(np.mean(enorm[i0:i1] ** 2))),
                    peak_torque=float(np.abs(self.tau[i0:i1]).max()),
                    parameter_error=self._parameter_error(last, m),
                    saturations=int(self.saturations[i0:i1].sum()),
                )
            )
        return out

    def _parameter_error(self, index: int, mode: int) -> float:
        if self.theta_hat.shape[1] == 0:
            return float("nan")
        est = self.theta_hat[index, self.slot_of_mode[mode]]
        true = self.theta_true[mode]
        return float(np.linalg.norm(est - true) / np.linalg.norm(true))

    def active_estimate(self) -> FloatArray:
        """θ̂ of the active mode's slot at each sample [sample, parameter]."""
        if self.theta_hat.shape[1] == 0:
            raise ConfigError("active_estimate", self.meta.get("controller"), "a run with an adaptive controller")
        slots = self.slot_of_mode[self.mode]
        return self.theta_hat[np.arange(len(self.t)), slots]

    def animate(self, html: str | Path | None = None, live: bool = False) -> Path | None:
        """Write a self-contained HTML animation of the run and/or play it in a live meshcat viewer."""
        from piecewise_adaptive import viz  # noqa: PLC0415 (meshcat is imported only when needed)

        return viz.animate(self, html, live=live)

    def save(self, path: str | Path) -> None:
        """Write the run to a compressed ``.npz`` file."""
        path = Path(path)
        if not path.parent.is_dir():
            raise ConfigError("result path", str(path), "a file in an existing folder")
        meta = {"mode_names": self.mode_names, "parameter_names": self.parameter_names, "meta": self.meta}
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        with path.open("wb") as handle:
            np.savez_compressed(handle, meta=np.array(json.dumps(meta)), **arrays)

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a run written by ``save``."""
        path = Path(path)
        if not path.is_file():
            raise ConfigError("result path", str(path), "an existing .npz file written by Result.save")
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in (*_ARRAYS, "meta") if k not in data and k != "saturations"]
            if missing:
                raise ConfigError("result file", str(path), f"a Result file (missing {missing})")
            meta = json.loads(str(data["meta"]))
            arrays = {name: np.array(data[name]) for name in _ARRAYS if name in data}
        return cls(**arrays, mode_names=meta["mode_names"], parameter_names=meta["parameter_names"], meta=meta["meta"])
