"""The house stays standing: no import cycle, no private name crossing modules, small modules, the core
never importing the studies or the viewers, and one test module per source module."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "piecewise_adaptive"
TESTS = ROOT / "tests"
MAX_LINES = 400
#: the layers above the core: nothing else may import them
EDGE = ("piecewise_adaptive.cli", "piecewise_adaptive.viz", "piecewise_adaptive.plotting", "piecewise_adaptive.studies")
#: modules without a test module of their own, and why
UNTESTED = {
    "piecewise_adaptive._typing": "type aliases and option names only",
    "piecewise_adaptive.viz._meshcat_server": "runs in the server process; exercised by tests/viz/test_viewer.py",
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    is_package = MODULES[module].name == "__init__.py"
    base = base[: len(base) - node.level + (1 if is_package else 0)]
    return ".".join([*base, node.module] if node.module else base)


def imports(module: str) -> list[tuple[str, str | None]]:
    """(imported module, imported name or None) for every import in ``module``, at any depth of the code."""
    tree = ast.parse(MODULES[module].read_text())
    out: list[tuple[str, str | None]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, None) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            source = _resolve(module, node)
            for alias in node.names:
                sub = f"{source}.{alias.name}"
                out.append((sub, None) if sub in MODULES else (source, alias.name))
    return [(m, n) for m, n in out if m.split(".")[0] == "piecewise_adaptive"]


def graph() -> dict[str, set[str]]:
    """module -> the package modules it imports."""
    return {m: {target for target, _ in imports(m) if target in MODULES and target != m} for m in MODULES}


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a path of modules, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt):], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for start in sorted(edges):
        if start not in state and (found := visit(start)):
            return found
    return None


def _subpackage(module: str) -> str:
    return module if MODULES[module].name == "__init__.py" else module.rsplit(".", 1)[0]


@pytest.mark.slow
def test_no_import_cycle() -> None:
    assert find_cycle(graph()) is None


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_private_name_crosses_subpackages() -> None:
    crossing = []
    for module in MODULES:
        for source, name in imports(module):
            private = name is not None and name.startswith("_") and not name.startswith("__")
            if private and source in MODULES and _subpackage(source) != _subpackage(module):
                crossing.append(f"{module} imports {name} from {source}")
    assert crossing == []


@pytest.mark.slow
def test_core_never_imports_the_edge() -> None:
    edges = graph()
    bad = [f"{m} -> {t}" for m, targets in edges.items() if not m.startswith(EDGE) for t in targets
           if t.startswith(EDGE)]
    assert bad == []
    studies = [m for m in MODULES if m.startswith("piecewise_adaptive.studies.")]
    # a study imports the core, never another study (its own private helpers and _report are fine)
    crossing = [f"{m} -> {t}" for m in studies for t in edges[m] if t in studies and t != "piecewise_adaptive.studies"
                and not t.rsplit(".", 1)[1].startswith("_") and not _same_study(m, t)]
    assert crossing == []


def _same_study(a: str, b: str) -> bool:
    """reproduction and its cases are one study."""
    pair = {a.rsplit(".", 1)[1], b.rsplit(".", 1)[1]}
    return pair == {"reproduction", "thesis_cases"}


@pytest.mark.parametrize("module", sorted(MODULES))
def test_modules_are_small(module: str) -> None:
    assert len(MODULES[module].read_text().splitlines()) <= MAX_LINES


def test_every_module_has_its_test_module() -> None:
    missing = []
    for module, path in MODULES.items():
        if path.name == "__init__.py" or module in UNTESTED:
            continue
        rel = path.relative_to(PACKAGE)
        expected = TESTS / rel.parent / f"test_{rel.stem.lstrip('_')}.py"
        if not expected.is_file():
            missing.append(str(expected.relative_to(ROOT)))
    assert missing == []


@pytest.mark.slow
def test_import_stays_light() -> None:
    code = ("import sys, piecewise_adaptive; heavy = ('matplotlib', 'meshcat', 'piecewise_adaptive.studies', "
            "'piecewise_adaptive.viz', 'piecewise_adaptive.plotting', 'piecewise_adaptive.cli'); "
            "print([m for m in heavy if m in sys.modules])")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)  # noqa: S603
    assert done.stdout.strip() == "[]"


@pytest.mark.slow
def test_cli_imports_no_study_until_its_command_runs() -> None:
    code = ("import sys; from piecewise_adaptive.cli import main; "
            "print([m for m in sys.modules if m.startswith(('piecewise_adaptive.studies', 'matplotlib', 'meshcat'))])")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)  # noqa: S603
    assert done.stdout.strip() == "[]"


#: the foundation every room may use: input checks, types, errors, atomic files
FOUNDATION = {"_checks", "_typing", "errors", "_files"}
#: what each room of layout v2 may import besides the foundation (a room's own modules aside): the model is the
#: bottom, the laws know no loop, identification uses the model (and its references) but never a controller, and the
#: viewer and the figures read a Result and its arm only
ALLOWED = {
    "model": set(),
    "reference": {"model", "modes"},
    "controllers": {"model", "estimators", "modes", "native"},
    "identification": {"model", "reference"},
    "viz": {"model", "result", "_interrupt"},
    "plotting": {"model", "result"},
}


def room(module: str) -> str:
    """The subpackage a module lives in, or its own name at the top level."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def room_violations(edges: dict[str, set[str]]) -> list[str]:
    """The imports that leave a room for one it may not use, as "module -> module"."""
    return [f"{m} -> {t}" for m, targets in sorted(edges.items()) if room(m) in ALLOWED for t in sorted(targets)
            if room(t) != room(m) and room(t) not in ALLOWED[room(m)] | FOUNDATION]


def test_each_room_imports_only_what_it_may() -> None:
    assert room_violations(graph()) == []
    assert set(ALLOWED) <= {room(m) for m in MODULES}  # every room named here exists


def test_the_room_rule_catches_a_law_that_imports_the_loop() -> None:
    law, loop, model = ("piecewise_adaptive.controllers.bank_law", "piecewise_adaptive.loop.realtime",
                        "piecewise_adaptive.model.robot")
    assert room_violations({law: {loop, model, "piecewise_adaptive.errors"}}) == [f"{law} -> {loop}"]
    assert room_violations({model: {law}, loop: {law}}) == [f"{model} -> {law}"]


def test_every_numerics_file_exists() -> None:
    # a file moved without its entry silently leaves the second BLAS kernel's run (six did, under tests/model/)
    tree = ast.parse((TESTS / "conftest.py").read_text())
    entry = next(node.value for node in ast.walk(tree) if isinstance(node, ast.Assign)
                 and any(isinstance(t, ast.Name) and t.id == "NUMERICS_FILES" for t in node.targets))
    names = [node.value for node in ast.walk(entry) if isinstance(node, ast.Constant) and isinstance(node.value, str)]
    assert len(names) > 10
    assert [name for name in names if not (TESTS / name).is_file()] == []
