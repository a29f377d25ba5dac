"""Sweeps: a grid and random draws over settings run in parallel, on every core and on a Dask cluster, to
the same table; CSV round trip; a run that stops is a row with its reason."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import joblib
import pytest

import piecewise_adaptive as pa

BASE = {
    "robot": {"example": "two_link", "gravity": [0.0, 0.0, -9.8]},
    "modes": [{"name": "light"}, {"name": "heavy", "payloads": [{"mass": 2.0, "com": [0.1, 0.0, 0.0]}]}],
    "schedule": {"kind": "periodic", "sequence": ["light", "heavy"], "period": 0.5},
    "reference": {"kind": "sinusoid", "amplitude": 0.5, "frequency": 0.5},
    "controller": {"kind": "slotine_li_bank"},
    "simulation": {"duration": 1.0},
}


def _values(table: pa.SweepTable) -> list[tuple[object, ...]]:
    return [tuple(row[c] for c in table.columns if c != "stopped") for row in table.rows]


@pytest.mark.slow
def test_a_grid_runs_every_combination_in_order(tmp_path: Path) -> None:
    runs = pa.grid(BASE, {"controller.gamma": [0.5, 5.0], "modes.1.payloads.0.mass": [1.0, 3.0]})
    assert [r.labels for r in runs][1] == {"controller.gamma": 0.5, "modes.1.payloads.0.mass": 3.0}
    table = pa.sweep(runs, n_jobs=2, progress=False, keep_results=True)
    assert table.columns[:2] == ["controller.gamma", "modes.1.payloads.0.mass"]
    assert len(table.rows) == 4 * 2  # two visits per run
    assert sorted({row["run"] for row in table.rows}) == [0, 1, 2, 3]
    heavy = table.where(**{"modes.1.payloads.0.mass": 3.0, "mode": "heavy"})
    assert len(heavy) == 2
    # each row is the visit of its own run: the table matches the results it came from
    for row in table.rows:
        result = table.results[row["run"]]
        assert isinstance(result, pa.Result)
        visit = result.visits()[row["visit"] - 1 + (row["mode"] == "heavy")]
        assert row["rms_error"] == visit.rms_error
    back = pa.SweepTable.from_csv(table.to_csv(tmp_path / "sweep.csv"))
    assert back.columns == table.columns
    assert _values(back) == _values(table)  # floats are written with repr: exact


def test_draws_are_seeded_and_in_range() -> None:
    laws = {"modes.1.payloads.0.mass": (0.5, 4.0), "controller.gamma": lambda rng: 10 ** rng.uniform(-1, 1)}
    runs = pa.draws(BASE, laws, n=5, seed=3)
    again = pa.draws(BASE, laws, n=5, seed=3)
    assert [r.labels for r in runs] == [r.labels for r in again]
    masses = [r.labels["modes.1.payloads.0.mass"] for r in runs]
    assert all(0.5 <= m <= 4.0 for m in masses)
    assert len(set(masses)) == 5
    assert runs[2].scenario["modes"][1]["payloads"][0]["mass"] == masses[2]  # type: ignore[index]


def _stopping() -> pa.Scenario:
    return pa.Scenario.from_dict({**BASE, "simulation": {"duration": 1.0, "max_speed": 0.01}})


def test_a_run_that_stops_is_a_row_with_its_reason() -> None:
    table = pa.sweep([pa.SweepRun({"case": "fast"}, functools.partial(_stopping)), BASE], n_jobs=1, progress=False)
    stopped = table.where(case="fast")
    assert len(stopped) == 1
    assert stopped[0]["stopped"].startswith("simulation stopped at t = ")
    assert math.isnan(stopped[0]["rms_error"])
    assert [row["stopped"] for row in table.rows[1:]] == ["", ""]


def test_bad_sweeps_are_refused() -> None:
    with pytest.raises(pa.ConfigError, match="at least one run"):
        pa.sweep([], progress=False)
    with pytest.raises(pa.ScenarioError, match="'5' is not an index of a list of 2"):
        pa.grid(BASE, {"modes.5.name": ["x"]})
    with pytest.raises(pa.ConfigError, match="a Scenario object holds Pinocchio models"):
        pa.sweep([pa.load_scenario("thesis_case1_nominal")], progress=False)


@pytest.mark.slow
def test_a_dask_cluster_gives_the_same_table() -> None:
    distributed = pytest.importorskip("distributed", reason="the [cluster] extra (make test installs it)")
    runs = pa.grid(BASE, {"controller.gamma": [0.5, 5.0]})
    local = pa.sweep(runs, n_jobs=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        with joblib.parallel_config(backend="dask"):
            remote = pa.sweep(runs, progress=False)
    assert remote.columns == local.columns
    assert _values(remote) == _values(local)  # bit for bit: the same computation on other processes


def test_runs_summarise_each_run() -> None:
    table = pa.sweep([pa.SweepRun({"case": "fast"}, functools.partial(_stopping)), BASE], n_jobs=1, progress=False)
    fast, normal = table.runs()
    assert (fast.labels, fast.stopped is not None, fast.rms) == ({"case": "fast", "name": ""}, True, {})
    assert normal.stopped is None
    assert normal.rms == {"light": [table.rows[1]["rms_error"]], "heavy": [table.rows[2]["rms_error"]]}


def test_a_missing_table_file_is_our_error(tmp_path: Path) -> None:
    with pytest.raises(pa.ConfigError, match=r"sweep table file.*readable CSV"):
        pa.SweepTable.from_csv(tmp_path / "none.csv")
