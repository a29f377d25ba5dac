"""The scenario format: every bad key or value refused before any work, naming the culprit."""

from __future__ import annotations

import copy
import tomllib
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import event, given, reject
from hypothesis import strategies as st

import piecewise_adaptive as pa
from piecewise_adaptive.scenario import SCENARIO_DIR


@pytest.mark.parametrize(
    ("path", "value", "error", "match"),
    [
        (["controller", "kind"], "mode_bnak", pa.UnknownNameError, "'computed_torque', 'mode_bank', 'nominal'"),
        (["schedule", "sequence"], ["heavy", "medium"], pa.UnknownNameError, "'medium'"),
        (["simulation", "dt"], -0.001, pa.ConfigError, "dt"),
        (["simulation", "duration"], 0.0, pa.ConfigError, "duration"),
        (["robot", "example"], "ur7", pa.UnknownNameError, "'ur5'"),
        (["initial", "q"], [1.0, 1.0, 1.0], pa.ShapeError, r"\(2,\)"),
        (["controller", "modes", "heavy", "K0"], -1.0, pa.ConfigError, "K0"),
        (["controller", "modes", "medium"], {"K0": 1.0}, pa.UnknownNameError, "'heavy', 'light'"),
        (["controller", "Q"], [1.0, 2.0], pa.ShapeError, "Q"),
        (["controller", "gamma"], 0.0, pa.ConfigError, "gamma"),
        (["controller", "gamma_convention"], "divide", pa.UnknownNameError, "'inverse', 'multiply'"),
        (["controller", "freeze"], ["armatures"], pa.UnknownNameError, "'armature'"),
        (["controller", "gain"], 1.0, pa.ScenarioError, "unknown key 'gain'"),
        (["modes", "links", "mass"], -6.0, pa.ConfigError, "mass"),
        (["modes", "links", "link"], "link3", pa.UnknownNameError, "'link2'"),
        (["schedule", "kind"], "random", pa.UnknownNameError, "'periodic', 'table'"),
    ],
)
def test_bad_scenarios_are_refused_before_any_work(
    path: list[str], value: object, error: type[Exception], match: str
) -> None:
    with pytest.raises(error, match=match):
        pa.Scenario.from_dict(_with(path, value))


def test_negative_payload_mass() -> None:
    data = _with(["modes"], [{"name": "empty"}, {"name": "carrying", "payloads": [{"mass": -3.0, "com": [0, 0, 0]}]}],
                 "ur5_payload_cycle")
    with pytest.raises(pa.ConfigError, match="payload mass"):
        pa.Scenario.from_dict(data)


def test_unknown_payload_frame() -> None:
    data = _with(["modes"], [{"name": "empty"}, {"name": "carrying", "payloads": [
        {"mass": 3.0, "com": [0, 0, 0], "frame": "flange"}]}], "ur5_payload_cycle")
    with pytest.raises(pa.UnknownNameError, match="'tool0'"):
        pa.Scenario.from_dict(data)


def _data(name: str = "thesis_case1_adaptive") -> dict[str, object]:
    return tomllib.loads((SCENARIO_DIR / f"{name}.toml").read_text())


def _with(path: list[str], value: object, name: str = "thesis_case1_adaptive") -> dict[str, object]:
    data = copy.deepcopy(_data(name))
    node: dict[str, object] = data
    for key in path[:-1]:
        nxt = node[key]
        node = nxt[0] if isinstance(nxt, list) else nxt  # type: ignore[assignment]
    node[path[-1]] = value
    return data



# ---------------------------------------------------------------- fuzzing (Hypothesis): only our own errors
BASES = ("thesis_case1_adaptive", "thesis_case2_adaptive", "ur5_payload_cycle", "ur5_pick_and_place")
NASTY = st.one_of(
    st.none(), st.booleans(), st.integers(-(10**30), 10**30), st.sampled_from([0, -1, 1, 2, 10**9]),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([float("nan"), float("inf"), -1e308, 1e308, -0.5]),
    st.text(max_size=6), st.sampled_from(["", "none", "empty", "rk4", "sampled", "urdf"]),
    st.lists(st.floats(-1e3, 1e3), max_size=8), st.lists(st.text(max_size=3), max_size=3),
    st.just({"bogus": 1}), st.just([[1.0, 2.0], [3.0]]), st.just([{"name": "x"}]),
)


def _paths(node: object, prefix: tuple[object, ...] = ()) -> list[tuple[object, ...]]:
    """Every key path into a nested dict/list (the node itself included)."""
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


def _mutate(data: dict[str, object], draw: st.DrawFn) -> dict[str, object]:
    data = copy.deepcopy(data)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(_paths(data)[1:]))
        parent: object = data
        for key in path[:-1]:
            parent = parent[key]  # type: ignore[index]
        op = draw(st.sampled_from(["delete", "replace", "replace", "extra"]))
        if op == "delete":
            del parent[path[-1]]  # type: ignore[attr-defined]
        elif op == "replace":
            parent[path[-1]] = copy.deepcopy(draw(NASTY))  # type: ignore[index]
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(["bogus", "Gamma", "k0", "dt ", ""]))] = copy.deepcopy(draw(NASTY))
    return data


#: known and reported, not fixed here: a run whose log NumPy cannot allocate (simulation dt = 1e-300, or a duration of
#: 1e300 s sampled by the limit check) raises NumPy's ValueError; see the two xfail tests below
KNOWN = ("Maximum allowed dimension exceeded", "Maximum allowed size exceeded")


def _only_our_errors(attempt: Callable[[], pa.Result | None], shown: object) -> None:
    """Run ``attempt``: a finite run or a PiecewiseAdaptiveError; anything else fails the test, showing the input.
    (NumPy's overflow warnings in a trial stage that the integrator then rejects are tolerated.)"""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            result = attempt()
        except pa.PiecewiseAdaptiveError as error:
            event(type(error).__name__)
            return
        except ValueError as error:
            if str(error) not in KNOWN:
                pytest.fail(f"ValueError: {error}\nfrom the input\n{shown!r}")
            reject()
        except Exception as error:  # noqa: BLE001 (what this test is about)
            pytest.fail(f"{type(error).__name__}: {error}\nfrom the input\n{shown!r}")
    event("accepted")
    if result is not None:
        assert np.isfinite(result.q).all(), shown
        assert np.isfinite(result.theta_hat).all(), shown


def _build_and_start(data: dict[str, object]) -> pa.Result:
    sc = pa.Scenario.from_dict(data, SCENARIO_DIR)
    sc.build_controller()
    return sc.replace(duration=min(sc.simulation.duration, 0.01)).run()  # the first 10 ms of the run


@pytest.mark.slow
@given(base=st.sampled_from(BASES), data=st.data())
def test_random_scenario_dicts_raise_only_our_errors(base: str, data: st.DataObject) -> None:
    mutated = _mutate(_data(base), data.draw)
    _only_our_errors(lambda: _build_and_start(mutated), mutated)


TOKENS = ["nan", "inf", "-inf", "-1", "0", "1e400", "1e308", "-1e308", '"x"', "[1, 2", "[]", "{}", "true", "[[1], [2]]",
          '["heavy"]', "2024-01-01", "0x10", '"""', "= 1", "[simulation]", "[[modes]]", "bogus = 1"]


@pytest.mark.slow
@given(base=st.sampled_from(BASES), data=st.data())
def test_mutated_toml_files_raise_only_our_errors(
    base: str, data: st.DataObject, tmp_path_factory: pytest.TempPathFactory,
) -> None:
    lines = (SCENARIO_DIR / f"{base}.toml").read_text().splitlines()
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(lines) - 1))
        op = data.draw(st.sampled_from(["delete", "duplicate", "value", "value", "insert"]))
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "value" and "=" in lines[i]:
            lines[i] = lines[i].split("=", 1)[0] + "= " + data.draw(st.sampled_from(TOKENS))
        else:
            lines.insert(i, data.draw(st.sampled_from(TOKENS)))
    text = "\n".join(lines) + "\n"
    path = tmp_path_factory.mktemp("toml") / f"{base}.toml"
    path.write_text(text)
    _only_our_errors(lambda: _start(path), text)


def _start(path: Path) -> pa.Result:
    sc = pa.load_scenario(path)
    return sc.replace(duration=min(sc.simulation.duration, 0.01)).run()


def test_a_step_too_small_to_log_is_refused() -> None:
    with pytest.raises(pa.ConfigError, match=r"simulation duration.*at most 1e\+07 samples.*raise log_every"):
        _build_and_start(_with(["simulation", "dt"], 1e-300))


def test_a_duration_too_long_to_check_is_refused() -> None:
    with pytest.raises(pa.ConfigError, match="simulation duration"):
        pa.Scenario.from_dict(_with(["simulation", "duration"], 1e300), SCENARIO_DIR)


# found by the fuzzers above (each raised a TypeError or a NumPy error before the fix)
@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        (["controller", "kind"], [], "controller kind"),
        (["reference", "kind"], [], "reference kind"),
        (["schedule", "sequence"], 0.0, "'sequence' must be a list"),
        (["simulation", "seed"], 1.5, "seed"),
        (["simulation", "seed"], -1, "seed"),
        (["modes", "links"], 3, "'links' and 'payloads' must be lists"),
        (["schedule", "period"], None, "schedule period"),
        (["schedule", "period"], [[1.0, 2.0], [3.0]], "schedule period"),
        (["controller", "modes"], None, "expected a table"),
        (["controller", "bounds"], None, "expected a table"),
    ],
)
def test_fuzzed_inputs_are_refused_by_our_errors(path: list[str], value: object, match: str) -> None:
    with pytest.raises(pa.PiecewiseAdaptiveError, match=match):
        pa.Scenario.from_dict(_with(path, value), SCENARIO_DIR)


def test_a_huge_initial_estimate_fails_as_ours_or_runs() -> None:
    """initial_estimate = 937 (a scale of θ*) on the UR5: a trial stage overflowed, and naming the faulty body
    raised NumPy's LinAlgError from the non-finite estimate; now the stage is rejected and the run goes on."""
    data = _with(["controller", "initial_estimate"], 937, "ur5_payload_cycle")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = _build_and_start(data)
    assert np.isfinite(result.q).all()


def test_the_health_table_is_read_and_checked() -> None:
    """[simulation.health]: the keys of HealthSettings (the defaults for the keys left out); an unknown key, a
    value out of range or a health that is not a table is refused naming it."""
    toml = tomllib.loads((SCENARIO_DIR / "thesis_case1_adaptive.toml").read_text() +
                         '\n[simulation.health]\non_failure = "stop"\nerror_bound = 0.3\n')
    health = pa.Scenario.from_dict(toml).simulation.health
    assert health == pa.HealthSettings(on_failure="stop", error_bound=0.3)
    for value, error, match in (({"on_failure": "halt"}, pa.UnknownNameError, "'stop', 'warn'"),
                                ({"clip_share": 2.0}, pa.ConfigError, "clip_share"),
                                ({"window_s": 1.0}, pa.ScenarioError, r"\[simulation.health\]: unknown key 'window_s'"),
                                ("stop", pa.ScenarioError, r"\[simulation.health\]: expected a table")):
        with pytest.raises(error, match=match):
            pa.Scenario.from_dict(_with(["simulation", "health"], value))
