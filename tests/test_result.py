"""Result: per-visit metrics on a synthetic run, save/load round trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import piecewise_adaptive as pa


def _synthetic() -> pa.Result:
    t = np.linspace(0.0, 4.0, 401)
    mode = (t >= 1.0).astype(np.int64) - (t >= 2.0) + (t >= 3.0)  # a, b, a, b
    err = np.where(mode[:, None] == 0, 0.3, 0.4) * np.ones((len(t), 2)) / np.sqrt(2)
    err[0] = [3.0, 4.0]  # a peak of norm 5 in the first visit
    q_des = np.zeros((len(t), 2))
    theta_true = np.array([[1.0, 0.0], [0.0, 2.0]])
    theta_hat = np.tile(np.array([[1.1, 0.0], [0.0, 2.0]]), (len(t), 1, 1))
    return pa.Result(
        t=t, q=err, v=np.zeros_like(err), q_des=q_des, v_des=np.zeros_like(err), tau=np.ones_like(err),
        mode=mode, theta_hat=theta_hat, theta_true=theta_true, V=np.zeros(len(t)),
        slot_of_mode=np.array([0, 1]), mode_names=["a", "b"], parameter_names=["p0", "p1"], info=pa.RunInfo(name="x"),
    )


def test_visits_count_and_metrics() -> None:
    visits = _synthetic().visits()
    assert [(v.mode, v.number) for v in visits] == [("a", 1), ("b", 1), ("a", 2), ("b", 2)]
    assert visits[0].peak_error == pytest.approx(5.0)
    assert visits[1].rms_error == pytest.approx(0.4)
    assert visits[2].rms_error == pytest.approx(0.3)
    assert visits[1].start == pytest.approx(1.0)
    assert visits[0].end == pytest.approx(1.0)
    assert visits[0].parameter_error == pytest.approx(0.1)
    assert visits[1].parameter_error == pytest.approx(0.0)
    table = str(visits)
    assert table.splitlines()[0].split()[:2] == ["mode", "visit"]
    assert len(table.splitlines()) == 6


def test_save_load_round_trip(tmp_path: Path) -> None:
    result = _synthetic()
    path = tmp_path / "run.npz"
    result.save(path)
    back = pa.Result.load(path)
    for name in ("t", "q", "tau", "mode", "theta_hat", "theta_true", "slot_of_mode"):
        assert np.array_equal(getattr(back, name), getattr(result, name))
    assert back.mode_names == ["a", "b"]
    assert back.info == result.info
    assert str(back.visits()) == str(result.visits())


def test_save_and_load_errors(tmp_path: Path) -> None:
    with pytest.raises(pa.ConfigError, match="existing folder"):
        _synthetic().save(tmp_path / "missing" / "run.npz")
    with pytest.raises(pa.ResultFileError, match="no result file"):
        pa.Result.load(tmp_path / "nothing.npz")
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(2))
    with pytest.raises(pa.ResultFileError, match=r"not a piecewise_adaptive\.result file"):
        pa.Result.load(other)


def test_a_saved_run_records_each_modes_payload_whole(tmp_path: Path) -> None:
    """The record of a run with a payload of mass, centre of mass and inertia rebuilds the mode's θ* exactly
    from the saved file (the inertia used to be dropped)."""
    from piecewise_adaptive.viz import robot_of  # noqa: PLC0415

    arm = pa.Robot.from_example("two_link")
    inertia = np.array([[2e-3, 1e-4, 0.0], [1e-4, 3e-3, 0.0], [0.0, 0.0, 4e-3]])
    part = arm.with_payload(0.7, [0.01, 0.0, 0.02], inertia)
    sc = pa.Scenario(
        robot=arm, modes=[pa.Mode("empty", arm), pa.Mode("part", part)],
        schedule=pa.PeriodicSchedule(["empty", "part"], 0.02), reference=pa.Sinusoid(2),
        controller=pa.ControllerSettings(), q0=np.zeros(2), v0=np.zeros(2),
        simulation=pa.SimulationSettings(duration=0.04), name="record",
    )
    loaded = pa.Result.load(sc.run().save(tmp_path / "run.npz"))
    rebuilt = robot_of(loaded)
    for p in loaded.info.payloads_of("part"):
        rebuilt = rebuilt.with_payload(p.mass, p.com, np.reshape(p.inertia, (3, 3)), p.frame)
    np.testing.assert_array_equal(rebuilt.parameters(), loaded.theta_true[1])
    assert not np.array_equal(part.parameters(), arm.with_payload(0.7, [0.01, 0.0, 0.02]).parameters())


def test_health_events_are_counted_per_visit_and_saved(tmp_path: Path) -> None:
    """A failure lasting from 0.5 s to 2.5 s overlaps visits 1-3 (a, b, a: 1 s each); one at 3.5 s the fourth; the
    events go through a save; a file written before the health record loads with none."""
    synthetic = _synthetic()
    events = (pa.HealthEvent("tracking", 1.5, "b", "j2", 0.3, 0.1, "health: ...", 0.5, 2.5, 2),
              pa.HealthEvent("clipping", 3.5, "b", "j1", 0.4, 0.2, "", 3.4, 3.5, 1))
    result = pa.Result(**{**vars(synthetic), "info": pa.RunInfo(name="x", health=events)})
    assert [v.health for v in result.visits()] == [1, 1, 1, 1]
    assert str(result.visits()).splitlines()[0].split()[-1] == "health"
    assert "health" not in str(synthetic.visits())  # the column only where a failure was seen
    back = pa.Result.load(result.save(tmp_path / "run.npz"))
    assert back.info.health == events
    assert [v.health for v in back.visits()] == [1, 1, 1, 1]
    old = result.info.to_dict()
    del old["health"]
    assert pa.RunInfo.from_dict(old).health == ()
    brief = {k: v for k, v in vars(events[0]).items() if k not in ("message", "start", "end", "windows")}
    assert pa.RunInfo.from_dict({"health": [brief]}).health[0] == pa.HealthEvent(
        "tracking", 1.5, "b", "j2", 0.3, 0.1, "", 1.5, 1.5, 1)
