"""``make mutate``: mutmut over the core, one worker, module by module; then docs/mutation.md.

    python tests/mutation_run.py run MODULE...   # mutants of each module without a verdict yet (cached in mutants/)
    python tests/mutation_run.py report PATH MODULE...  # the report from the results and tests/mutation_notes.toml
    python tests/mutation_run.py sample MODULE SIZE SEED  # a random sample of the mutants not run (names printed),
                                                          # for `mutmut run NAME...` in mutants/MODULE: the report
                                                          # then estimates the whole module's score from it

A module is a dotted name under ``piecewise_adaptive`` ("robot", "controllers", "simulation.sampled"); each runs in
its own working copy mutants/<module>/, whose pyproject narrows [tool.mutmut] to that module and the test files of
``TESTS``, so that a surviving mutant costs the time of those files only. The verdicts live in mutmut's own cache
(mutants/<module>/mutants/**/*.meta). A survivor is explained in tests/mutation_notes.toml: either
``equivalent = "why"`` (no test can tell it from the original) or ``killed_by = "test id"`` (a test written since the
run kills it; the next run checks that). Run at a clean commit: the report names it.
"""

from __future__ import annotations

import datetime
import json
import math
import os
import shutil
import subprocess
import sys
import tomllib
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / "mutants"  # one working copy per module: mutants/<module>/ (mutmut keeps its own mutants/ there)
NOTES = ROOT / "tests" / "mutation_notes.toml"
MUTMUT = Path(sys.executable).with_name("mutmut")
#: the fast tests that a module's mutants run against (mutmut then picks, per mutated function, those that reach it)
TESTS = {
    "model.parameters": ["tests/model/test_parameters.py", "tests/model/test_robot.py"],
    "model.consistency": ["tests/model/test_consistency.py", "tests/controllers/test_bank_law.py"],
    "simulation.integrators": ["tests/simulation/test_integrators.py", "tests/simulation/test_continuous.py"],
    "controllers": ["tests/controllers/", "tests/simulation/test_continuous.py", "tests/loop/test_realtime.py",
                    "tests/test_scenario.py", "tests/test_bad_inputs.py", "tests/test_bank_files.py",
                    "tests/test_native.py", "tests/simulation/test_mode_map.py",
                    "tests/studies/test_detection_slots.py"],
    "estimators": ["tests/test_estimators.py", "tests/test_bank_files.py", "tests/loop/test_realtime.py"],
    "loop.realtime": ["tests/loop/test_realtime.py", "tests/simulation/test_sampled.py",
                      "tests/controllers/test_detection.py", "tests/simulation/test_mode_map.py",
                      "tests/test_native.py"],
    "simulation.sampled": ["tests/simulation/test_sampled.py", "tests/simulation/test_sampled_plant.py",
                           "tests/simulation/test_mode_map.py", "tests/test_native.py"],  # native: compiled loop
    "simulation.continuous": ["tests/simulation/test_continuous.py", "tests/controllers/test_slotine_li.py",
                              "tests/test_two_link.py", "tests/simulation/test_error_control.py",
                              "tests/controllers/test_learning.py", "tests/simulation/test_mode_map.py"],
    "model.urdf": ["tests/model/test_urdf.py", "tests/model/test_robot.py", "tests/model/test_payloads.py",
                   "tests/test_bad_inputs.py"],
    "model.robot": ["tests/model/test_robot.py", "tests/model/test_payloads.py", "tests/test_two_link.py",
                    "tests/model/test_urdf.py"],
}
COPIED = ("src", "tests", "urdf", "scenarios", "examples")
#: mutmut's exit codes (mutmut.stats.status_by_exit_code), as the report counts them
STATUS = {1: "killed", 3: "killed", 0: "survived", 5: "no tests", 33: "no tests", 34: "skipped", 36: "timeout",
          -24: "timeout", 24: "timeout", 152: "timeout", 255: "timeout", 37: "killed", -11: "crashed", -9: "crashed",
          None: "not run"}


UNKILLED = ("survived", "no tests", "suspicious", "crashed")


def _source(module: str) -> Path:
    path = Path("src", "piecewise_adaptive", *module.split("."))
    return path if (ROOT / path / "__init__.py").is_file() else path.with_suffix(".py")  # urdf/ holds data


def _meta_files(module: str) -> list[Path]:
    mutated = WORK / module / "mutants" / _source(module)
    if mutated.is_dir():
        return sorted(p for p in mutated.rglob("*.py.meta") if p.name != "__init__.py.meta")
    meta = mutated.with_name(mutated.name + ".meta")
    return [meta] if meta.is_file() else []


def results(module: str) -> dict[str, int | None]:
    """mutant name -> mutmut's exit code (None: not run yet) for every mutant of ``module``."""
    out: dict[str, int | None] = {}
    for meta in _meta_files(module):
        out.update(json.loads(meta.read_text())["exit_code_by_key"])
    return out


def _config(module: str) -> str:
    """pyproject.toml of the module's working copy: ours, with [tool.mutmut] narrowed to the module and its tests."""
    text = (ROOT / "pyproject.toml").read_text()
    head, _, rest = text.partition("[tool.mutmut]")
    base = tomllib.loads(text)["tool"]["mutmut"]
    source = _source(module)
    base["only_mutate"] = [f"{source}/*" if source.suffix == "" else str(source)]
    base["pytest_add_cli_args_test_selection"] = TESTS[module]
    tail = rest[rest.find("\n[", 1):] if "\n[" in rest else ""
    body = "\n".join(f"{key} = {json.dumps(value)}" for key, value in base.items())
    return f"{head}[tool.mutmut]\n{body}\n{tail}"


def run(modules: list[str]) -> None:
    for module in modules:
        work = WORK / module
        work.mkdir(parents=True, exist_ok=True)
        # the checkout these verdicts belong to is the one copied now (commits made during the run are not in it);
        # stamped before the run, so that a run stopped part-way is stamped too
        stamp = _commit()
        for name in COPIED:  # the checkout as it is now (mutmut re-mutates what changed, keeps other verdicts)
            shutil.copytree(ROOT / name, work / name, dirs_exist_ok=True,
                            ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        (work / "pyproject.toml").write_text(_config(module))
        (work / "judged_at").write_text(stamp)
        # which tests reach which function, collected afresh: mutmut collects it only for tests it has not seen, so
        # a function written since the last run (realtime's _step_python) kept only the new tests, and its mutants
        # survived the tests that do reach it
        (work / "mutants" / "mutmut-stats.json").unlink(missing_ok=True)
        print(f"{module}: mutmut against {' '.join(TESTS[module])}", flush=True)
        # the survivors of an earlier run first: tests may have been written since (mutmut reruns what it is named)
        again = [name for name, code in results(module).items() if _status(code) in UNKILLED]
        # the mutants are of the Python code: the compiled core would run in its place for the laws it covers
        env = os.environ | {"PIECEWISE_ADAPTIVE_CORE": "python"}
        if again:
            subprocess.run([str(MUTMUT), "run", "--max-children", "1", *again], cwd=work, check=True, env=env)  # noqa: S603
        subprocess.run([str(MUTMUT), "run", "--max-children", "1"], cwd=work, check=True, env=env)  # noqa: S603


def _commit(report: Path | None = None) -> str:
    """The checkout's commit (12 hex digits), "+" if its tracked files (but the ``report`` being rewritten) have
    uncommitted changes."""
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short=12", "HEAD"],  # noqa: S603, S607
                            capture_output=True, text=True, check=True).stdout.strip()
    inside = report is not None and report.resolve().is_relative_to(ROOT)  # a report elsewhere is no tracked file
    exclude = [f":(exclude){report.resolve().relative_to(ROOT)}"] if inside else []  # type: ignore[union-attr]
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no", "--", ".",  # noqa: S603, S607
                            *exclude], capture_output=True, text=True, check=True).stdout.strip()
    return commit + ("+" if dirty else "")


def _judged_at(module: str) -> str:
    stamp = WORK / module / "judged_at"
    return stamp.read_text().strip() if stamp.is_file() else "?"


def _status(code: int | None) -> str:
    return STATUS.get(code, "suspicious")


def _verdict(name: str, code: int | None, notes: dict[str, dict[str, str]]) -> str:
    """killed (a timeout or a test written since included), equivalent, unkilled, or not run."""
    status = _status(code)
    if status in UNKILLED:
        note = notes.get(name, {})
        return "equivalent" if "equivalent" in note else "killed" if "killed_by" in note else "unkilled"
    return "not run" if status == "not run" else "killed"


def _wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of a proportion k/n."""
    centre, half = (k + z * z / 2) / (n + z * z), z * math.sqrt(k * (n - k) / n + z * z / 4) / (n + z * z)
    return centre - half, centre + half


def _estimate(module: str, res: dict[str, int | None], notes: dict[str, dict[str, str]]) -> str:
    """The whole module's score estimated from a uniform random sample of the mutants a run left (``sample.json``
    in its working copy, written by ``sample``): the judged rest counted as they are, the sample's kill rate (95 %
    Wilson interval) applied to the mutants not run. The rate is mutmut's own verdicts on the sample: tests written
    since for its survivors kill them, but not necessarily the like of them among the mutants not run, so the rate
    counting them (also given) leans high. Empty without a sample."""
    path = WORK / module / "sample.json"
    if not path.is_file():
        return ""
    drawn = json.loads(path.read_text())
    sample = set(drawn["names"])
    verdicts = Counter(_verdict(n, res[n], notes) for n in sample)
    judged = verdicts["killed"] + verdicts["unkilled"]
    if not judged:
        return f"; a random sample of {len(sample)} of the {drawn['from']} not run is not judged yet"
    by_mutmut = sum(_status(res[n]) in ("killed", "timeout") for n in sample)  # before any test written for them
    rest = Counter(_verdict(n, c, notes) for n, c in res.items() if n not in sample)
    # the mutants not run (the sample's population): the sample's share of equivalents left out, its kill rate in
    live = (rest["not run"] + len(sample)) * judged / (judged + verdicts["equivalent"])
    low, high = _wilson(by_mutmut, judged)
    known, total = rest["killed"], rest["killed"] + rest["unkilled"] + live

    def whole(rate: float) -> float:
        return 100.0 * (known + rate * live) / total

    return (f"; the whole module estimated {whole(by_mutmut / judged):.1f} % (95 %: {whole(low):.1f}–"
            f"{whole(high):.1f} %) from a random sample of {judged} judged of the {drawn['from']} not run"
            f" ({by_mutmut} killed by the run, {judged - by_mutmut} not, {verdicts['equivalent']} equivalent;"
            f" {whole(verdicts['killed'] / judged):.1f} % counting the {verdicts['killed'] - by_mutmut} killed since"
            f" by tests written for them)")


def sample(module: str, size: int, seed: int) -> None:
    """Draw ``size`` of the module's mutants not run yet, uniformly (``seed``), into its sample.json; print their
    names, which ``mutmut run NAME...`` in the working copy then judges first."""
    import random  # noqa: PLC0415

    left = sorted(n for n, c in results(module).items() if c is None)
    names = sorted(random.Random(seed).sample(left, min(size, len(left))))  # noqa: S311 (a sample, not a secret)
    (WORK / module / "sample.json").write_text(json.dumps({"seed": seed, "from": len(left), "names": names}, indent=1))
    print(" ".join(names))


def report(path: Path, modules: list[str]) -> None:
    notes = tomllib.loads(NOTES.read_text()) if NOTES.is_file() else {}
    commit = _commit(path)
    dirty = commit.endswith("+")
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        "# Mutation testing of the core",
        "",
        f"Generated by `make mutate` (mutmut, one worker) at commit {commit.rstrip('+')}"
        f"{' with uncommitted changes' if dirty else ''} on {stamp}; each module's verdicts belong to the commit"
        " in its *judged at* column (a later run re-judges the functions changed since). " + " ".join([
            "Each mutant runs against the fast tests and those marked `mutation` (`-m 'not slow or mutation'`) that",
            "reach the mutated function, among the",
            "module's test files (the table; `TESTS` in tests/mutation_run.py); error-message text (`raise`",
            "statements) is not mutated. A survivor is *equivalent* when no test could tell it from the original",
            "(the reason is given), or *killed since* when a test written after the run kills it (named; each such",
            "mutant was planted by hand and seen to fail that test). The score is killed / (mutants − equivalent),",
            "timeouts counting as killed (a mutant that hangs the loop is caught). A module too big to judge whole in",
            "a session shows the score of the mutants judged (mutmut takes the cheapest functions first, so that",
            "part leans high) and, from a uniform random sample of the mutants left (`mutation_run.py sample`), the",
            "whole module's score estimated with its 95 % Wilson interval; unexplained survivors count as not killed.",
        ]),
        "",
        "| module | judged at | test files | mutants | killed | timeout | survived | equivalent | killed since "
        "| not run | score |",
        "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    survivors: list[str] = []
    for module in modules:
        res = results(module)
        count = Counter(_status(c) for c in res.values())
        surv = sorted(n for n, c in res.items() if _status(c) in UNKILLED)
        equivalent = [n for n in surv if "equivalent" in notes.get(n, {})]
        since = [n for n in surv if "killed_by" in notes.get(n, {})]
        killed = count["killed"] + count["timeout"] + len(since)
        judged = len(res) - count["not run"] - len(equivalent)
        if not judged:
            score = "–"
        elif count["not run"]:  # a run stopped part-way: the score of the mutants judged, said as such
            score = f"{100.0 * killed / judged:.1f} % of {judged} judged" + _estimate(module, res, notes)
        else:
            score = f"{100.0 * killed / judged:.1f} %"
        files = ", ".join(f.removeprefix("tests/") for f in TESTS[module])
        lines.append(f"| `{module}` | {_judged_at(module)} | {files} | {len(res)} |"
                     f" {count['killed']} | {count['timeout']} | {len(surv)} | "
                     f"{len(equivalent)} | {len(since)} | {count['not run']} | {score} |")
        for name in surv:
            note = notes.get(name, {})
            why = (f"equivalent: {note['equivalent']}" if "equivalent" in note else
                   f"killed since by `{note['killed_by']}`" if "killed_by" in note else "**unexplained**")
            survivors.append(f"- `{name.removeprefix('piecewise_adaptive.')}` ({_status(res[name])}): {why}")
    left = [m for m in TESTS if m not in modules]
    if left:
        lines += ["", f"Not judged in this report: {', '.join(f'`{m}`' for m in left)}."]
    lines += ["", "## Survivors", "", *(survivors or ["None."]), ""]
    path.write_text("\n".join(lines))


if __name__ == "__main__":
    if sys.argv[1] == "run":
        run(sys.argv[2:])
    elif sys.argv[1] == "sample":
        sample(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
    else:
        report(Path(sys.argv[2]), sys.argv[3:])
