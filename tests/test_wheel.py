"""The wheel and the sdist as a user gets them: built, installed into a fresh venv, run from elsewhere."""

from __future__ import annotations

import email
import importlib.metadata
import os
import shutil
import subprocess
import sys
import tarfile
import time
import zipfile
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "piecewise_adaptive"
SCENARIOS = sorted(p.name for p in (PACKAGE / "scenarios").glob("*.toml"))
DATA = ["urdf/two_link_planar.urdf", "py.typed", *(f"scenarios/{name}" for name in SCENARIOS)]


def run(args: list[str | Path], *, cwd: Path, env: dict[str, str] | None = None, timeout: float = 600) -> str:
    """Run a command, fail the test with its output if it fails, return its stdout."""
    done = subprocess.run(  # noqa: S603 (our own commands: git, build, pip and the wheel's)
        [str(a) for a in args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout, check=False,
    )
    assert done.returncode == 0, f"{args} exited {done.returncode}:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def clean_copy(destination: Path) -> Path:
    """The repository's files as a fresh clone plus local changes would have them (no build leftovers).

    Building in the work tree itself could hide missing package data: setuptools adds the files
    listed in a stale ``src/*.egg-info/SOURCES.txt`` to the sdist.
    """
    listed = run(["git", "-C", ROOT, "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT)
    for name in filter(None, listed.split("\0")):
        source, target = ROOT / name, destination / name
        if source.is_symlink() or source.is_file():  # deleted but still tracked files are skipped
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target, follow_symlinks=False)
    return destination


def declared_closure(wheel: Path) -> set[str]:
    """The distributions a user's pip installs with ``wheel``: its Requires-Dist without extras, and theirs in turn
    (each with the extras asked of it), as this environment's metadata declares them [canonical names]."""
    with zipfile.ZipFile(wheel) as zf:
        (metadata,) = (n for n in zf.namelist() if n.endswith(".dist-info/METADATA"))
        todo = [(Requirement(r), "") for r in email.message_from_bytes(zf.read(metadata)).get_all("Requires-Dist", [])]
    seen: set[tuple[str, str]] = set()
    while todo:
        requirement, extra = todo.pop()
        if requirement.marker is not None and not requirement.marker.evaluate({"extra": extra}):
            continue
        for asked in ("", *sorted(requirement.extras)):
            if (canonicalize_name(requirement.name), asked) not in seen:
                seen.add((canonicalize_name(requirement.name), asked))
                requires = importlib.metadata.distribution(requirement.name).requires or []
                todo += [(Requirement(r), asked) for r in requires]
    return {name for name, _ in seen}


def link_installed(names: set[str], site_packages: Path) -> None:
    """Symlink into ``site_packages`` the installed files of the distributions ``names`` (their top-level entries,
    dist-info included, so that pip sees them installed): a fresh venv holding exactly what pip would install from
    the wheel's declarations, without writing their ~34 000 files again (36–72 s of the suite measured). Only
    ``cmeel.prefix`` is shared with a distribution not among them (cmeel-eigen's headers, a build-time package)."""
    for dist in importlib.metadata.distributions():
        if canonicalize_name(dist.metadata["Name"]) not in names:
            continue
        for top in {f.parts[0] for f in dist.files or [] if f.parts[0] not in {"..", "__pycache__"}}:
            if not (site_packages / top).exists():
                (site_packages / top).symlink_to(Path(str(dist.locate_file(top))))


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_repository(tmp_path: Path) -> None:
    assert len(SCENARIOS) >= 6
    timings: dict[str, float] = {}
    start = time.monotonic()
    dist, source = tmp_path / "dist", clean_copy(tmp_path / "source")
    run([sys.executable, "-m", "build", "--outdir", dist, source], cwd=source)  # the sdist, then the wheel from it
    timings["build"] = time.monotonic() - start

    (sdist,) = dist.glob("piecewise_adaptive-*.tar.gz")
    (wheel,) = dist.glob("piecewise_adaptive-*-py3-none-any.whl")
    version = wheel.name.split("-")[1]
    with tarfile.open(sdist) as tar:
        members = set(tar.getnames())
    top = f"piecewise_adaptive-{version}"
    for name in [*(f"src/piecewise_adaptive/{d}" for d in DATA), "LICENSE", "NOTICE", "README.md", "pyproject.toml"]:
        assert f"{top}/{name}" in members, f"the sdist lacks {name}"
    with zipfile.ZipFile(wheel) as zf:
        members = set(zf.namelist())
    for name in [*(f"piecewise_adaptive/{d}" for d in DATA), f"{top}.dist-info/licenses/LICENSE",
                 f"{top}.dist-info/licenses/NOTICE"]:
        assert name in members, f"the wheel lacks {name}"

    step = time.monotonic()
    venv = tmp_path / "venv"
    # without a pip of its own (ensurepip's install took 6–15 s): this environment's pip installs into it (--python)
    run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp_path)
    python, command = venv / "bin" / "python", venv / "bin" / "piecewise-adaptive"
    # the wheel and every dependency it declares, as a user's pip resolves them: the declared ones already installed
    # here are linked in (nothing else of this environment is, neither its test tools nor the compiled core), so pip
    # checks their versions against the wheel's requirements and fetches only what they would lack
    (site_packages,) = venv.glob("lib/python*/site-packages")
    declared = declared_closure(wheel)
    assert {"numpy", "scipy", "pin", "meshcat", "matplotlib", "joblib", "example-robot-data"} <= declared
    assert not declared & {"pytest", "hypothesis", "mutmut", "mujoco", "piecewise-adaptive-core"}
    link_installed(declared, site_packages)
    installed = run([sys.executable, "-m", "pip", "--python", python, "install", "--disable-pip-version-check",
                     "--no-compile", wheel], cwd=tmp_path)
    assert "Successfully installed piecewise_adaptive" in installed.replace("-", "_"), installed
    timings["install"] = time.monotonic() - step

    step = time.monotonic()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV"}}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"

    listed = run([command, "list"], cwd=elsewhere, env=env)
    for name in SCENARIOS:
        assert f"  {name.removesuffix('.toml')} " in listed, f"{name} not listed:\n{listed}"
    for robot in ("two_link", "ur5", "panda"):
        assert f"  {robot}\n" in listed

    visits = run([command, "run", "thesis_case1_adaptive", "--duration", "2", "--quiet"], cwd=elsewhere, env=env)
    header, rule, *rows = visits.strip().splitlines()
    assert header.split() == ["mode", "visit", "start", "end", "peak|e|", "rms|e|", "peak|u|", "θ", "err", "sat"]
    assert set(rule) == {"-"}
    assert [row.split()[:4] for row in rows] == [["heavy", "1", "0.00", "2.00"]]

    imported = run([python, "-c", "import importlib.util, piecewise_adaptive as pa; "
                    "arm = pa.Robot.from_example('two_link'); print(pa.__file__); "
                    "print(pa.__version__, arm.nv, pa.Robot.from_example('ur5').nv, "
                    "importlib.util.find_spec('piecewise_adaptive_core'), importlib.util.find_spec('pytest'))"],
                   cwd=elsewhere, env=env)
    where, numbers = imported.splitlines()
    assert Path(where).is_relative_to(venv), f"imported from {where}, not from the installed wheel"
    assert numbers.split() == [version, "2", "6", "None", "None"]  # as a user has it: no compiled core, no test tools
    timings["run"] = time.monotonic() - step
    print("wheel test [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items())
          + f", total {time.monotonic() - start:.1f}")
