"""Many runs at once: ``pa.sweep(runs)`` on every core (joblib), or on a Dask cluster through joblib's Dask backend.

A run is a scenario given as the dict of a TOML file (the TOML keys), a TOML path or bundled name, or
a picklable function that returns a Scenario, with the labels that identify it. ``grid`` crosses the
values of dotted keys (``"controller.gamma"``, ``"modes.1.payloads.0.mass"``); ``draws`` draws them at
random. The answer is a ``SweepTable``, one row per visit of a mode per run, saved as CSV (read by
pandas, R or a spreadsheet); a run that stops gives one row with the reason. The runs are rebuilt in each
worker from their description, so workers need only this package (a Dask cluster: the site's sweeps how-to).
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import math
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import joblib
import numpy as np
from tqdm import tqdm

from piecewise_adaptive import _files
from piecewise_adaptive.errors import ConfigError, ScenarioError, SimulationError
from piecewise_adaptive.result import Result
from piecewise_adaptive.scenario import SCENARIO_DIR, Scenario, load_scenario

ScenarioSource = Mapping[str, Any] | str | Path | Callable[[], Scenario]
#: the per-visit columns every table has, after the runs' labels
VISIT_COLUMNS = ("run", "mode", "visit", "start", "end", "rms_error", "peak_error", "peak_torque", "parameter_error",
                 "saturations", "stopped")


@dataclass(frozen=True)
class SweepRun:
    """One run: its ``labels`` (the columns that tell it apart) and the scenario (dict, path or function);
    ``base_dir``: where a dict's relative paths start."""

    labels: Mapping[str, Any]
    scenario: ScenarioSource
    base_dir: str = "."

    def build(self) -> Scenario:
        """The Scenario (built where the run runs); raises as ``Scenario.from_dict`` or ``load_scenario``."""
        source = self.scenario
        if isinstance(source, Mapping):
            return Scenario.from_dict(source, self.base_dir)
        if isinstance(source, (str, Path)):
            return load_scenario(source)
        return source()


@dataclass
class RunSummary:
    """A run of a sweep: its labels, per-mode RMS errors [rad] by visit, why it stopped, clipped samples."""

    labels: dict[str, Any]
    rms: dict[str, list[float]]
    stopped: str | None
    saturations: int


@dataclass
class SweepTable:
    """One row per visit per run: the labels, then ``VISIT_COLUMNS``; ``results`` when asked for.

    The visit columns: ``run`` (its index), ``mode``, ``visit`` (0: the run stopped), ``start`` and ``end`` [s],
    ``rms_error`` and ``peak_error`` of ‖q − q_d‖ [rad], ``peak_torque`` [N·m], ``parameter_error`` [-],
    ``saturations`` (clipped samples) and ``stopped`` (why the run stopped; "" if it ran to the end)."""

    columns: list[str]
    rows: list[dict[str, Any]]
    results: list[Result | SimulationError] = field(default_factory=list)

    def column(self, name: str) -> list[Any]:
        """A column's values, row by row; ConfigError for a name not in ``columns``."""
        if name not in self.columns:
            raise ConfigError("column", name, f"one of {self.columns}")
        return [row[name] for row in self.rows]

    def where(self, **labels: Any) -> list[dict[str, Any]]:  # noqa: ANN401 (any label value)
        """The rows whose labels equal the given values."""
        return [row for row in self.rows if all(row.get(k) == v for k, v in labels.items())]

    def runs(self) -> list[RunSummary]:
        """One summary per run, in order: its labels, each mode's RMS ‖q − q_d‖ [rad] visit after visit,
        why it stopped (None if it ran to the end) and its clipped samples."""
        out: dict[int, RunSummary] = {}
        for row in self.rows:
            run = out.setdefault(int(row["run"]), RunSummary({k: row[k] for k in self.columns[: -len(VISIT_COLUMNS)]},
                                                             {}, row["stopped"] or None, 0))
            if run.stopped is None:
                run.rms.setdefault(str(row["mode"]), []).append(float(row["rms_error"]))
                run.saturations += int(row["saturations"])
        return [out[k] for k in sorted(out)]

    def to_csv(self, path: str | Path) -> Path:
        """Write the table as CSV (written atomically); returns the path. ConfigError for a path that cannot be
        written (a folder, a missing or read-only folder or file)."""
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=self.columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(self.rows)
        return _files.atomic_write_bytes(path, text.getvalue().encode(), "sweep table path")

    @classmethod
    def from_csv(cls, path: str | Path) -> SweepTable:
        """Read a table written by ``to_csv`` (numbers back as numbers; no ``results``). Raises ConfigError (no such
        file, or not readable)."""
        try:
            with Path(path).open(newline="") as handle:
                reader = csv.DictReader(handle)
                rows = [{k: _number(v) for k, v in row.items()} for row in reader]
                return cls(list(reader.fieldnames or []), rows)
        except OSError as error:
            raise ConfigError("sweep table file", str(path), f"a readable CSV file ({error.strerror})") from error

    def __str__(self) -> str:
        head = "  ".join(f"{c:>12}" for c in self.columns)
        lines = [head] + ["  ".join(f"{_cell(row[c]):>12}" for c in self.columns) for row in self.rows]
        return "\n".join(lines)


def grid(
    base: ScenarioSource, axes: Mapping[str, Sequence[Any]], base_dir: str | Path | None = None
) -> list[SweepRun]:
    """Every combination of the values of ``axes`` (dotted TOML keys) applied to ``base`` (a scenario dict, or
    a TOML path or bundled name; relative paths from ``base_dir``, by default the TOML file's folder). Raises
    ConfigError (another kind of ``base``), UnknownNameError (no such file or bundled scenario), ScenarioError (a
    key that leads into no table, or to no index of a list)."""
    data, folder = _data(base), _folder(base, base_dir)
    keys = list(axes)
    runs = []
    for values in itertools.product(*(axes[k] for k in keys)):
        labels = dict(zip(keys, values, strict=True))
        runs.append(SweepRun(labels, _with(data, labels), folder))
    return runs


def draws(
    base: ScenarioSource, distributions: Mapping[str, tuple[float, float] | Callable[[np.random.Generator], Any]],
    n: int, seed: int = 0, base_dir: str | Path | None = None,
) -> list[SweepRun]:
    """``n`` runs with each dotted key drawn at random: uniform in (low, high), or ``f(rng)`` for anything else,
    from NumPy's generator seeded with ``seed``; labelled ``draw`` (0, 1, ...) and the keys. Raises ConfigError
    (``n`` not an integer ≥ 1), and as ``grid``."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError("draws n", n, "an integer >= 1")
    data, folder = _data(base), _folder(base, base_dir)
    rng = np.random.default_rng(seed)
    runs = []
    for k in range(n):
        labels: dict[str, Any] = {"draw": k}
        for key, law in distributions.items():
            labels[key] = law(rng) if callable(law) else float(rng.uniform(*law))
        runs.append(SweepRun(labels, _with(data, {k: v for k, v in labels.items() if k != "draw"}), folder))
    return runs


def sweep(
    runs: Iterable[SweepRun | Scenario | ScenarioSource], *, n_jobs: int | None = -1, progress: bool = True,
    keep_results: bool = False,
) -> SweepTable:
    """Run every scenario in parallel (joblib; ``n_jobs=-1``: every core, or every worker of the active
    ``joblib.parallel_config``, e.g. a Dask cluster) and tabulate their visits, in the runs' order.

    A run that stops (a SimulationError) gives one row with the reason; any other error of a run is raised here.
    ConfigError for no runs or a Scenario object (pass its dict, path or a function returning it)."""
    jobs = [_as_run(r, k) for k, r in enumerate(runs)]
    if not jobs:
        raise ConfigError("sweep runs", [], "at least one run")
    parallel = joblib.Parallel(n_jobs=n_jobs, return_as="generator")
    outcomes = parallel(joblib.delayed(_run_one)(job) for job in jobs)
    done = list(tqdm(outcomes, total=len(jobs), desc="sweep", unit="run", disable=not progress))
    labels = list(dict.fromkeys(k for job in jobs for k in job.labels))
    columns = labels + list(VISIT_COLUMNS)
    rows = []
    for index, (job, outcome) in enumerate(zip(jobs, done, strict=True)):
        rows += _rows(index, job, outcome, labels)
    return SweepTable(columns, rows, done if keep_results else [])


def _as_run(run: SweepRun | Scenario | ScenarioSource, index: int) -> SweepRun:
    if isinstance(run, SweepRun):
        return run
    if isinstance(run, Scenario):
        raise ConfigError("sweep run", run.name, "a scenario dict, a TOML path or name, or a function returning a "
                                                 "Scenario (a Scenario object holds Pinocchio models)")
    return SweepRun({"name": str(run) if isinstance(run, (str, Path)) else f"run {index}"}, run)


def _run_one(job: SweepRun) -> Result | SimulationError:
    try:
        return job.build().run()
    except SimulationError as error:
        return error


def _rows(index: int, job: SweepRun, outcome: Result | SimulationError, labels: list[str]) -> list[dict[str, Any]]:
    base = {k: job.labels.get(k, "") for k in labels}
    if isinstance(outcome, SimulationError):
        nan = math.nan
        return [{**base, "run": index, "mode": outcome.mode, "visit": 0, "start": outcome.t, "end": outcome.t,
                 "rms_error": nan, "peak_error": nan, "peak_torque": nan, "parameter_error": nan, "saturations": 0,
                 "stopped": str(outcome)}]
    return [{**base, "run": index, "mode": v.mode, "visit": v.number, "start": v.start, "end": v.end,
             "rms_error": v.rms_error, "peak_error": v.peak_error, "peak_torque": v.peak_torque,
             "parameter_error": v.parameter_error, "saturations": v.saturations, "stopped": ""}
            for v in outcome.visits()]


def _data(base: ScenarioSource) -> dict[str, Any]:
    if isinstance(base, Mapping):
        return copy.deepcopy(dict(base))
    if isinstance(base, (str, Path)):
        path = _toml_path(base)
        data = tomllib.loads(path.read_text())
        data.setdefault("name", path.stem)
        return data
    raise ConfigError("sweep base", base, "a scenario dict or a TOML path or bundled name")


def _toml_path(base: str | Path) -> Path:
    """The file of a TOML path or bundled name (checked by loading it)."""
    load_scenario(base)
    return Path(base) if Path(base).is_file() else SCENARIO_DIR / f"{base}.toml"


def _folder(base: ScenarioSource, base_dir: str | Path | None) -> str:
    """Where a run's relative paths start: given, the TOML file's folder, or the current one."""
    if base_dir is not None:
        return str(base_dir)
    if isinstance(base, (str, Path)):
        return str(_toml_path(base).parent)
    return "."


def _with(data: Mapping[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of ``data`` with each dotted key set (list items by index)."""
    out = copy.deepcopy(dict(data))
    for key, value in values.items():
        node: Any = out
        parts = key.split(".")
        for part in parts[:-1]:
            node = _child(node, part, key)
        last = parts[-1]
        if isinstance(node, list):
            node[_index(node, last, key)] = value
        elif isinstance(node, dict):
            node[last] = value
        else:
            raise ScenarioError(key, f"{'.'.join(parts[:-1])} is not a table or a list")
    return out


def _child(node: Any, part: str, key: str) -> Any:  # noqa: ANN401 (a TOML value)
    if isinstance(node, list):
        return node[_index(node, part, key)]
    if isinstance(node, dict):
        return node.setdefault(part, {})
    raise ScenarioError(key, f"cannot descend into {node!r} at {part!r}")


def _index(node: list[Any], part: str, key: str) -> int:
    if not part.isdigit() or int(part) >= len(node):
        raise ScenarioError(key, f"{part!r} is not an index of a list of {len(node)}")
    return int(part)


def _number(text: str | None) -> Any:  # noqa: ANN401 (a cell)
    if text is None:
        return ""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _cell(value: Any) -> str:  # noqa: ANN401 (a cell)
    return f"{value:.4g}" if isinstance(value, float) else str(value)
