"""Directives that write the reference pages from the code: the scenario keys, the command line, the bank file, the
errors. Fixing the code fixes the page; a page that no longer matches the code warns (a failed build under -W).

Register it in conf.py: ``"generated_reference"`` in ``extensions``, with this folder on ``sys.path``. The
directives are for MyST pages: their entries (``NAME: text``, continued on indented lines) are Markdown, so roles
such as ``{py:func}`` work in them.

``scenario-toml``      an annotated TOML block (its content), checked: a table or key the scenario parser does not
                       read warns; ``:loads:`` also warns unless the block (its commented lines left out) loads
``scenario-keys``      every scenario key (key, type, default), a table per TOML table; ``:annotated:`` also
                       warns for each key that no ``scenario-toml`` block above it on the page shows
``bundled-scenarios``  the scenarios the package ships, with each file's description
``cli-help``           ``format_help()`` of the ``piecewise-adaptive`` parser and of each subcommand, a section
                       each; entries ``COMMAND: sentence`` add a sentence to a subcommand
``bank-fields``        the fields ``ModeBank.save`` writes, with their JSON type; entries ``FIELD: what it holds``
``bank-versions``      the versions ``ModeBank.load`` reads; entries ``N: what version N added``
``bank-example``       the code of a small bank (``SAMPLE_BANK``) and its JSON, as ``ModeBank.to_json`` writes it
``exceptions``         the exceptions of ``pa.__all__``: a tree, root first, then a section each (bases, the
                       docstring's first paragraph); entries ``Name: what raises it``

A field, version or exception without an entry warns, and so does an entry that names nothing the code has. The
modules are found by what they define, not by their path (only ``piecewise_adaptive.cli`` is imported by name), so
moving a file does not break the build; each page depends on the source files it was made from, so an incremental
build reads it again when they change.
"""

from __future__ import annotations

import argparse
import ast
import collections.abc
import dataclasses
import importlib
import inspect
import json
import os
import re
import sys
import tomllib
import types
import typing
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.application import Sphinx
from sphinx.errors import ExtensionError
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

logger = logging.getLogger(__name__)

#: the module of the ``piecewise-adaptive`` command, and the function in it that builds its argparse parser
CLI_MODULE = "piecewise_adaptive.cli"
CLI_PARSER = "_parser"
#: [characters] the terminal width the help is formatted for (argparse reads COLUMNS)
HELP_COLUMNS = 90

# ---------------------------------------------------------------------------------------------- the scenario format
# What the code does not say about the scenario keys. Each entry must name a key the parser reads (else a warning),
# and every key needs a type, from its settings dataclass or from TYPES (else a warning).

#: The TOML table each key list of the scenario parser (a constant of its module, by name) describes.
TABLE_OF_KEYS = {
    "TOP": "", "ROBOT": "robot", "MODE": "modes", "LINK": "modes.links", "PAYLOAD": "modes.payloads",
    "SCHEDULE": "schedule", "INITIAL": "initial", "CONTROLLER": "controller",
    "ESTIMATE": "controller.initial_estimate", "MODE_GAINS": "controller.modes.NAME", "DETECTION": "detection",
    "SIMULATION": "simulation", "HEALTH": "simulation.health",
}
#: the parser's other key lists (not a table's keys)
NOT_TABLES = ("CONTROLLER_FIELDS",)
#: tables that are arrays of tables ([[modes]]); tables whose keys are free (joint, parameter, hint, mode names)
ARRAYS = ("modes", "modes.links", "modes.payloads", "reference.moves")
FREE = ("robot.locked_joints", "controller.bounds", "detection.hints", "controller.modes")
#: [controller] initial_estimate = {source, scale}: the ControllerSettings field each key sets
ESTIMATE_FIELDS = {"source": "estimate_source", "scale": "estimate_scale"}
#: the ControllerSettings fields that no [controller] key sets (they come from another table)
CONTROLLER_ELSEWHERE = ("detection",)

_MODES = "controller.modes.NAME"
_FORMS = "exactly one of example, urdf, mjcf"
#: (table, key) -> the TOML type, where no settings dataclass gives it (or gives ``Any``)
TYPES: dict[tuple[str, str], str] = {
    ("", "name"): "string", ("", "description"): "string",
    ("robot", "example"): "string: a name of `Robot.examples()`", ("robot", "urdf"): "string: a path",
    ("robot", "mjcf"): "string: a path", ("robot", "package_dirs"): "list of paths",
    ("robot", "gravity"): "list of 3 numbers [m/s²]", ("robot", "friction"): "boolean",
    ("robot", "locked_joints"): "table: joint = position [rad or m]", ("robot", "tool_frame"): "string: a frame",
    ("robot", "check"): "boolean",
    ("modes", "name"): "string", ("modes", "links"): "array of tables", ("modes", "payloads"): "array of tables",
    ("modes", "declared"): "boolean",
    ("modes.links", "link"): "string: a link", ("modes.links", "mass"): "number [kg]",
    ("modes.links", "com"): "list of 3 numbers [m]", ("modes.links", "inertia"): "3 numbers or 3×3 [kg·m²]",
    ("modes.payloads", "mass"): "number [kg]", ("modes.payloads", "com"): "list of 3 numbers [m]",
    ("modes.payloads", "inertia"): "3 numbers or 3×3 [kg·m²]", ("modes.payloads", "frame"): "string: a frame",
    ("schedule", "kind"): '`"periodic"` or `"table"`', ("schedule", "sequence"): "list of mode names",
    ("schedule", "period"): "number or list of numbers [s]", ("schedule", "switches"): "list of [time [s], mode]",
    ("initial", "q"): 'list of numbers [rad], or `"reference"`',
    ("initial", "v"): 'list of numbers [rad/s], or `"reference"`',
    ("controller", "K0"): "number or list [1/s²]", ("controller", "K1"): "number or list [1/s]",
    ("controller", "Q"): "number, list of 2n or 2n×2n", ("controller", "Lambda"): "number, list or n×n [1/s]",
    ("controller", "KD"): "number, list or n×n [N·m·s/rad]", ("controller", "KD_bandwidth"): "number [1/s]",
    ("controller", "gamma"): 'number, list (one per parameter), or `"relative"`',
    ("controller", "freeze"): 'list of `"armature"`, `"friction"` or parameter names',
    ("controller", "initial_estimate"): "table {source, scale}, or a number (the scale)",
    ("controller", "modes"): "table of [controller.modes.NAME] tables",
    ("controller", "bounds"): "table: parameter name = [lower, upper]",
    (_MODES, "K0"): "as [controller] K0", (_MODES, "K1"): "as [controller] K1",
    (_MODES, "Lambda"): "as [controller] Lambda", (_MODES, "KD"): "as [controller] KD",
    (_MODES, "KD_bandwidth"): "as [controller] KD_bandwidth", (_MODES, "gamma"): "as [controller] gamma",
    ("detection", "hints"): "table: hint = list of mode names",
    ("simulation", "torque_limit"): '`"urdf"`, `"none"`, or a number or list [N·m]',
    ("simulation", "health"): "table [simulation.health]",
    ("reference", "amplitude"): "number or list [rad]", ("reference", "frequency"): "number [Hz]",
    ("reference", "phase"): "number or list [rad]", ("reference", "offset"): "number or list [rad]",
    ("reference", "times"): "list of numbers [s]", ("reference", "positions"): "list of lists [rad]",
    ("reference", "spline"): '`"quintic"` or `"cubic"`', ("reference", "file"): "string: a .csv or .npz path",
    ("reference", "smoothing"): '`"auto"`, `"none"` or λ [s³]', ("reference", "base_frequency"): "number [Hz]",
    ("reference", "a"): "list of lists [rad/s]", ("reference", "b"): "list of lists [rad/s]",
    ("reference", "harmonics"): "integer", ("reference", "fraction"): "number", ("reference", "seed"): "integer",
    ("reference", "start"): "list of numbers [rad]", ("reference", "initial_mode"): "string: a mode",
    ("reference", "moves"): "array of tables", ("reference", "home"): "list of numbers [rad]",
    ("reference", "pick"): "list of numbers [rad]", ("reference", "place"): "list of numbers [rad]",
    ("reference", "move_time"): "number or list of 3 [s]", ("reference", "dwell"): "number [s]",
    ("reference", "home_dwell"): "number [s]", ("reference", "cycles"): "integer",
    ("reference", "empty_mode"): "string: a mode", ("reference", "carrying_mode"): "string: a mode",
    ("reference", "profile"): '`"minimum_jerk"` or `"quintic"`',
    ("reference.moves", "target"): "list of numbers [rad]", ("reference.moves", "duration"): "number [s]",
    ("reference.moves", "profile"): '`"minimum_jerk"` or `"quintic"`', ("reference.moves", "dwell"): "number [s]",
    ("reference.moves", "mode"): "string: a mode",
}
#: (table, key) -> the unit appended to the type a settings dataclass gives
UNITS: dict[tuple[str, str], str] = {
    ("controller", "gamma_floor"): "[-]", ("controller", "sigma"): "[1/s]", ("controller", "dead_zone"): "[rad]",
    ("controller", "filter_bandwidth"): "[1/s]", ("controller", "prediction_rate"): "[1/s]",
    ("controller", "stack_rate"): "[1/s]", ("controller", "stick_speed"): "[rad/s]",
    ("detection", "forgetting"): "[1/s]", ("detection", "hysteresis"): "[-]", ("detection", "dwell"): "[s]",
    ("detection", "bandwidth"): "[1/s]", ("detection", "margin"): "[noise floors]",
    ("detection", "learn_time"): "[s]", ("detection", "novelty"): "[noise floors]",
    ("detection", "novelty_dwell"): "[s]", ("detection", "settle"): "[s]",
    ("simulation", "duration"): "[s]", ("simulation", "dt"): "[s]", ("simulation", "max_speed"): "[rad/s]",
    ("simulation", "viscous"): "[N·m·s/rad]", ("simulation", "coulomb"): "[N·m]",
    ("simulation", "acceleration_noise"): "[rad/s²]", ("simulation", "control_rate"): "[Hz]",
    ("simulation", "position_noise"): "[rad]", ("simulation", "velocity_noise"): "[rad/s]",
    ("simulation", "delay"): "[samples]", ("simulation", "rtol"): "[-]", ("simulation", "atol"): "[rad, rad/s]",
    ("simulation", "max_step"): "[s]", ("simulation", "min_step"): "[s]", ("simulation", "plant_file"): "(a path)",
    ("simulation.health", "window"): "[s]", ("simulation.health", "error_bound"): "[rad or m]",
    ("simulation.health", "error_factor"): "[-]", ("simulation.health", "error_floor"): "[rad or m]",
    ("simulation.health", "reference_share"): "[-]", ("simulation.health", "clip_share"): "[-]",
    ("simulation.health", "drift"): "[-]", ("simulation.health", "range_margin"): "[rad or m]",
}
#: (table, key) -> the default, where the code holds none as a value (None, or a rule)
DEFAULTS: dict[tuple[str, str], str] = {
    ("", "name"): 'the file\'s name (`load_scenario`), else `"scenario"`',
    ("", "schedule"): "required, unless [reference] sets the switches",
    ("robot", "example"): _FORMS, ("robot", "urdf"): _FORMS, ("robot", "mjcf"): _FORMS,
    ("robot", "gravity"): "`[0.0, 0.0, -9.81]` (URDF), the file's (MJCF)",
    ("robot", "locked_joints"): "none (bundled grippers are locked)", ("robot", "tool_frame"): "the arm's tool frame",
    ("modes.payloads", "inertia"): "none: a point mass", ("modes.payloads", "frame"): "[robot] tool_frame",
    ("schedule", "sequence"): 'required with kind = `"periodic"`',
    ("schedule", "period"): 'required with kind = `"periodic"`',
    ("schedule", "switches"): 'required with kind = `"table"`',
    ("controller", "KD"): "none: KD_bandwidth sets K_D",
    ("controller", "learning"): '`"concurrent"` (adaptive kinds), `"gradient"` (nominal)',
    ("simulation", "plant_file"): "[robot]'s own file",
    ("simulation.health", "error_bound"): "none: the run's own bound",
    ("reference", "a"): "none: drawn at random (harmonics, fraction, seed)",
    ("reference", "b"): "none: drawn at random (harmonics, fraction, seed)",
    ("reference", "initial_mode"): "none (needed when a move names a mode)",
    ("reference.moves", "mode"): "none",
}
#: the order of the tables in the generated table (others follow, sorted)
TABLE_ORDER = ("", "robot", "modes", "modes.links", "modes.payloads", "schedule", "reference", "reference.moves",
               "initial", "controller", "controller.initial_estimate", _MODES, "detection", "simulation",
               "simulation.health")


# ---------------------------------------------------------------------------------------------- shared helpers


def _package() -> types.ModuleType:
    return importlib.import_module("piecewise_adaptive")


def _module_defining(function: str, *names: str) -> types.ModuleType:
    """The loaded module of piecewise_adaptive that defines ``function`` and holds ``names``."""
    _package()
    for name, module in sorted(sys.modules.items()):
        own = getattr(module, "__dict__", {}) if name.startswith("piecewise_adaptive") else {}
        candidate = own.get(function)
        if getattr(candidate, "__module__", None) == name and all(n in own for n in names):
            return module  # type: ignore[return-value]
    raise ExtensionError(f"generated_reference: no module of piecewise_adaptive defines {function}() and "
                         f"{', '.join(names)}: update docs/site/_ext/generated_reference.py to the code")


def _source_file(obj: object) -> str | None:
    try:
        return inspect.getsourcefile(obj)  # type: ignore[arg-type]
    except TypeError:
        return None


def _literal(value: object) -> str:
    """``value`` as TOML writes it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, float):
        return re.sub(r"e([+-])0(\d)", r"e\1\2", repr(value))
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_literal(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_literal(v)}" for k, v in value.items()) + "}"
    return repr(value)


def _code_or_text(text: str) -> nodes.Node:
    """``text`` with its backtick spans as literals (the type and default cells)."""
    parts = re.split(r"`([^`]+)`", text)
    out = nodes.inline()
    for i, part in enumerate(parts):
        if part:
            out += nodes.literal(part, part) if i % 2 else nodes.Text(part)
    return out


def _docstring_nodes(text: str) -> list[nodes.Node]:
    """A docstring's text with its ``literals`` as literal nodes (the rest plain text, not parsed)."""
    return [nodes.literal(part, part) if i % 2 else nodes.Text(part)
            for i, part in enumerate(re.split(r"``(.+?)``", text)) if part]


def _first_paragraph(obj: object) -> str:
    return " ".join((inspect.getdoc(obj) or "").split("\n\n")[0].split())


class ReferenceDirective(SphinxDirective):
    """What the directives share: warnings at a line, dependencies, entries, and nodes."""

    def content_line(self, offset: int) -> int:
        """The page's line (1-based) of the directive's content line ``offset``."""
        if type(self.state).__module__.startswith("myst_parser"):
            return self.lineno + self.content_offset + offset + 1  # MyST counts from the directive's line
        return self.content_offset + offset + 1  # docutils: the 0-based line where the content starts

    def warn(self, message: str, offset: int | None = None, *, line: int | None = None) -> None:
        """A warning at the page's ``line``, or at the content line ``offset``, or at the directive."""
        where = line if line is not None else self.lineno if offset is None else self.content_line(offset)
        logger.warning(f"{self.name}: {message}", location=(self.env.docname, where))

    def depend(self, *objects: object) -> None:
        """The page is read again when this extension, or the source file of any of ``objects``, changes."""
        self.env.note_dependency(__file__)
        for obj in objects:
            path = _source_file(obj)
            if path is not None:
                self.env.note_dependency(path)

    def entries(self, valid: Sequence[str], what: str) -> dict[str, tuple[str, int]]:
        """The content's entries ``NAME: text`` (continued on indented lines) -> (text, line); one that names none
        of ``valid`` warns."""
        out: dict[str, tuple[str, int]] = {}
        current = None
        for offset, line in enumerate(self.content):
            head = None if line[:1].isspace() else re.match(r"([^\s:][^:]*?):\s+(.*)$", line)
            if head:
                current = head.group(1)
                if current in out:
                    self.warn(f"entry {current!r} given twice", offset)
                out[current] = (head.group(2).strip(), self.content_line(offset))
            elif line.strip() and current is not None:
                text, where = out[current]
                out[current] = (f"{text} {line.strip()}", where)
            elif line.strip():
                self.warn(f"expected 'NAME: text', got {line!r}", offset)
        for name, (_, where) in out.items():
            if name not in valid:
                self.warn(f"entry {name!r} names no {what} ({', '.join(valid)})", line=where)
        return out

    def markdown(self, text: str, line: int | None = None) -> list[nodes.Node]:
        """Inline Markdown (roles, code, emphasis) as nodes."""
        parsed, messages = self.state.inline_text(text, line or self.lineno)
        return [*parsed, *messages]

    @staticmethod
    def paragraph(*parts: nodes.Node | str) -> nodes.paragraph:
        para = nodes.paragraph()
        for part in parts:
            para += nodes.Text(part) if isinstance(part, str) else part
        return para

    def section(self, title: nodes.Node, name: str) -> nodes.section:
        """A section titled ``title``, its id made from ``name``."""
        section = nodes.section(names=[nodes.fully_normalize_name(name)])
        section += nodes.title("", "", title)
        self.state.document.note_implicit_target(section, section)
        self.set_source_info(section)
        return section

    @staticmethod
    def literal_block(text: str, language: str) -> nodes.literal_block:
        block = nodes.literal_block(text, text)
        block["language"] = language
        return block

    @staticmethod
    def table(header: Sequence[str], rows: Sequence[Sequence[nodes.Node | str]], widths: Sequence[int]) -> nodes.table:
        table = nodes.table(classes=["generated-reference", "colwidths-given"], width="100%")
        group = nodes.tgroup(cols=len(header))
        table += group
        for width in widths:
            group += nodes.colspec(colwidth=width)
        head, body = nodes.thead(), nodes.tbody()
        for cells, parent in (([header], head), (rows, body)):
            for cells_of_row in cells:
                row = nodes.row()
                for cell in cells_of_row:
                    entry = nodes.entry()
                    entry += nodes.paragraph("", "", nodes.Text(cell) if isinstance(cell, str) else cell)
                    row += entry
                parent.append(row)
        group += head
        group += body
        return table


# ---------------------------------------------------------------------------------------------- scenario keys


@dataclass
class Key:
    """One key of a scenario table: its TOML type and default (or "required")."""

    table: str
    key: str
    type: str = ""
    default: str = ""


@dataclass
class ScenarioModel:
    """Every table and key the scenario parser reads, from its code."""

    keys: dict[str, list[Key]] = field(default_factory=dict)  # [reference]: the keys of every kind
    reference_kinds: dict[str, tuple[str, ...]] = field(default_factory=dict)
    reference_rows: dict[str, list[Key]] = field(default_factory=dict)  # kind -> its keys
    problems: list[str] = field(default_factory=list)
    sources: list[object] = field(default_factory=list)

    def names(self, table: str, kind: str | None = None) -> set[str]:
        if table == "reference" and kind in self.reference_kinds:
            return set(self.reference_kinds[kind])
        return {k.key for k in self.keys.get(table, [])}


def _table_call(node: ast.AST) -> ast.Call | None:
    """The ``table(data, where, KEYS, required)`` call, inside ``dict(...)``/``tuple(...)`` if so, or None."""
    while isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("dict", "tuple"):
        if not node.args:
            return None
        node = node.args[0]
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("table", "_table"):
        return node
    return None


def _const_name(node: ast.AST) -> str | None:
    """``KEYS`` of ``KEYS``, ``tuple(KEYS)`` or ``KEYS[kind]``."""
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "tuple" and node.args:
        node = node.args[0]
    if isinstance(node, ast.Subscript):
        node = node.value
    return node.id if isinstance(node, ast.Name) else None


def _strings(node: ast.AST | None) -> tuple[str, ...]:
    if isinstance(node, ast.Tuple | ast.List) and all(isinstance(e, ast.Constant) for e in node.elts):
        return tuple(str(e.value) for e in node.elts)  # type: ignore[attr-defined]
    return ()


class _Reads(ast.NodeVisitor):
    """What a parser module reads: which variable holds which key list (``r = table(data, "[robot]", ROBOT)``),
    the defaults read from it (``r.get("friction", False)``) and the keys it requires (``table(..., ROBOT,
    ("kind",))``, ``_required(t, ("file",), kind)``), each under the reference kind the code branches on there
    (``if kind == "waypoints":``, and the helpers such a branch hands the table to)."""

    def __init__(self, variables: Mapping[str, str], helper_kinds: Mapping[str, str] | None = None) -> None:
        self.variables: dict[str, str] = dict(variables)
        self.defaults: dict[tuple[str, str | None], dict[str, object]] = {}
        self.required: dict[tuple[str, str | None], set[str]] = {}
        self.kind: list[str | None] = [None]
        self.helper_kinds: dict[str, str] = dict(helper_kinds or {})

    def visit_FunctionDef(self, node: ast.FunctionDef) -> None:
        saved = dict(self.variables)
        self.kind.append(self.helper_kinds.get(node.name))
        self.generic_visit(node)
        self.kind.pop()
        self.variables = saved

    def visit_If(self, node: ast.If) -> None:
        test = node.test
        if not (isinstance(test, ast.Compare) and isinstance(test.left, ast.Name) and test.left.id == "kind"
                and len(test.comparators) == 1 and isinstance(test.comparators[0], ast.Constant)):
            self.generic_visit(node)
            return
        self.kind.append(str(test.comparators[0].value))
        for statement in node.body:
            self.visit(statement)
        self.kind.pop()
        for statement in node.orelse:
            self.visit(statement)

    def visit_Assign(self, node: ast.Assign) -> None:
        call = _table_call(node.value)
        target = node.targets[0] if len(node.targets) == 1 else None
        if call is not None and isinstance(target, ast.Name) and len(call.args) >= 3:
            const = _const_name(call.args[2])
            if const is not None:
                self.variables[target.id] = const
                if len(call.args) >= 4:
                    self.required.setdefault((const, self.kind[-1]), set()).update(_strings(call.args[3]))
        self.generic_visit(node)

    def visit_Call(self, node: ast.Call) -> None:
        func, args = node.func, node.args
        if (isinstance(func, ast.Attribute) and func.attr == "get" and isinstance(func.value, ast.Name)
                and func.value.id in self.variables and args and isinstance(args[0], ast.Constant)):
            default: object = None
            if len(args) > 1:
                try:
                    default = ast.literal_eval(args[1])
                except ValueError:
                    default = ast.unparse(args[1])
            const = self.variables[func.value.id]
            self.defaults.setdefault((const, self.kind[-1]), {})[str(args[0].value)] = default
        elif isinstance(func, ast.Name) and func.id == "_required" and len(args) >= 3:
            const = self.variables.get(args[0].id) if isinstance(args[0], ast.Name) else None
            kind = str(args[2].value) if isinstance(args[2], ast.Constant) else self.kind[-1]
            if const is not None:
                self.required.setdefault((const, kind), set()).update(_strings(args[1]))
        elif (isinstance(func, ast.Name) and self.kind[-1] is not None and args and isinstance(args[0], ast.Name)
              and args[0].id in self.variables):
            self.helper_kinds.setdefault(func.id, self.kind[-1])  # a helper handed the table of this kind
        self.generic_visit(node)


_SIMPLE = {bool: "boolean", int: "integer", float: "number", str: "string"}


def _type_text(hint: object) -> str:
    """A Python type as the TOML value it takes ("" for Any)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is typing.Literal:
        text = " or ".join(f"`{json.dumps(a)}`" for a in args)
    elif origin in (typing.Union, types.UnionType):
        text = " or ".join(t for t in (_type_text(a) for a in args if a is not type(None)) if t)
    elif origin in (tuple, list, collections.abc.Sequence):
        inner = _type_text(args[0]) if args else ""
        text = f"list of {inner}s" if inner in _SIMPLE.values() else "list"
    elif origin in (dict, collections.abc.Mapping) or dataclasses.is_dataclass(hint):
        text = "table"
    else:
        text = "" if hint is Any else _SIMPLE.get(hint, str(hint))  # type: ignore[call-overload]
    return text


def _default_text(value: object) -> str:
    if value is dataclasses.MISSING:
        return "required"
    if dataclasses.is_dataclass(value):
        return "its table's defaults"
    if value is None:
        return ""
    if isinstance(value, Mapping) and not value:
        return "none"
    return f"`{_literal(value)}`"


def _dataclass_keys(cls: type, table: str, names: Mapping[str, str], skip: Sequence[str] = ()) -> list[Key]:
    """The keys of a settings dataclass; ``names``: TOML key -> field where they differ."""
    hints = typing.get_type_hints(cls)
    toml_of = {f: k for k, f in names.items()}
    out = []
    for f in dataclasses.fields(cls):
        if f.name not in skip:
            value = f.default if f.default_factory is dataclasses.MISSING else f.default_factory()
            out.append(Key(table, toml_of.get(f.name, f.name), _type_text(hints[f.name]), _default_text(value)))
    return out


def _read_keys(table: str, keys: Sequence[str], defaults: Mapping[str, object], required: set[str]) -> list[Key]:
    return [Key(table, k, default="required" if k in required else _default_text(defaults.get(k))) for k in keys]


def scenario_model() -> ScenarioModel:
    """Every table and key of the scenario format: from the parser's key lists, the settings dataclasses and the
    defaults its code reads, completed by TYPES, UNITS and DEFAULTS."""
    pa = _package()
    fmt = _module_defining("parse", "TOP", "CONTROLLER_FIELDS", "MODE_GAINS", "ESTIMATE")
    ref = _module_defining("from_table", "KEYS", "MOVE_KEYS")
    model = ScenarioModel(sources=[fmt, ref, pa.SimulationSettings, pa.HealthSettings, pa.ControllerSettings,
                                   pa.ModeSettings, pa.Detection])
    lists = {name: value for name, value in vars(fmt).items() if name.isupper() and isinstance(value, (tuple, dict))
             and value and all(isinstance(k, str) for k in value)}
    model.problems += [f"the scenario parser's key list {name} has no table in TABLE_OF_KEYS" for name in lists
                       if name not in TABLE_OF_KEYS and name not in NOT_TABLES]
    reads = _Reads({})
    reads.visit(ast.parse(inspect.getsource(fmt)))
    tree = ast.parse(inspect.getsource(ref))
    first = _Reads({"t": "KEYS"})
    first.visit(tree)  # which helper each kind's branch hands its table to
    ref_reads = _Reads({"t": "KEYS"}, first.helper_kinds)
    ref_reads.visit(tree)

    fields = {f.name: f for f in dataclasses.fields(pa.ControllerSettings)}
    model.problems += [f"ControllerSettings has no field {name} for initial_estimate.{key}"
                       for key, name in ESTIMATE_FIELDS.items() if name not in fields]
    controller = {k.key: k for k in _dataclass_keys(pa.ControllerSettings, "controller", fmt.CONTROLLER_FIELDS,
                                                     skip=(*ESTIMATE_FIELDS.values(), *CONTROLLER_ELSEWHERE))}
    model.problems += [f"ControllerSettings field of [controller] {key} has no TOML key" for key in controller
                       if key not in fmt.CONTROLLER]
    from_dataclasses = {
        "simulation": _dataclass_keys(pa.SimulationSettings, "simulation", {}),
        "simulation.health": _dataclass_keys(pa.HealthSettings, "simulation.health", {}),
        "detection": _dataclass_keys(pa.Detection, "detection", {}),
        _MODES: _dataclass_keys(pa.ModeSettings, _MODES, fmt.MODE_GAINS),
        "controller": list(controller.values()),
        "controller.initial_estimate": [k for k in _dataclass_keys(pa.ControllerSettings,
                                                                   "controller.initial_estimate", ESTIMATE_FIELDS)
                                        if k.key in ESTIMATE_FIELDS],
    }
    for const, table in TABLE_OF_KEYS.items():
        if const not in lists:
            model.problems.append(f"the scenario parser has no key list {const} (table [{table}])")
        elif table in from_dataclasses:
            by_name = {k.key: k for k in from_dataclasses[table]}
            model.problems += [f"[{table}] {k}: in the parser's {const}, in no settings field" for k in lists[const]
                               if k not in by_name and (table, k) not in TYPES]
            model.keys[table] = [by_name.get(k, Key(table, k)) for k in lists[const]]
        else:
            defaults, required = reads.defaults.get((const, None), {}), reads.required.get((const, None), set())
            if not defaults and not required:
                model.problems.append(f"[{table}]: no default or required key of {const} found in the parser's code")
            model.keys[table] = _read_keys(table, lists[const], defaults, required)
    _reference_keys(model, ref, ref_reads)
    _complete(model, {name: f.default for name, f in fields.items()})
    return model


def _reference_keys(model: ScenarioModel, ref: types.ModuleType, reads: _Reads) -> None:
    """[reference], a table per kind, and [[reference.moves]]."""
    kinds = {str(kind): tuple(keys) for kind, keys in ref.KEYS.items()}
    model.reference_kinds = kinds
    branched = {kind for (const, kind) in [*reads.defaults, *reads.required] if const == "KEYS"}
    leftover = [k for k in kinds if k not in branched]
    for found in (reads.defaults, reads.required):
        if ("KEYS", None) in found:  # read after the branches on kind: the one kind without a branch of its own
            if len(leftover) == 1:
                found[("KEYS", leftover[0])] = found.pop(("KEYS", None))  # type: ignore[index]
            else:
                model.problems.append(f"[reference] keys read outside a kind's branch: {sorted(found[('KEYS', None)])}")
    for kind, keys in kinds.items():
        defaults, required = reads.defaults.get(("KEYS", kind), {}), reads.required.get(("KEYS", kind), set())
        if not defaults and not required:
            model.problems.append(f"[reference] kind {kind!r}: no default or required key found in the code")
        model.reference_rows[kind] = _read_keys("reference", keys, defaults, required | {"kind"})
    model.keys["reference"] = [Key("reference", k) for k in dict.fromkeys(k for keys in kinds.values() for k in keys)]
    defaults = {k: v for (const, _), found in reads.defaults.items() if const == "MOVE_KEYS" for k, v in found.items()}
    required = set().union(*(r for (const, _), r in reads.required.items() if const == "MOVE_KEYS"))
    model.keys["reference.moves"] = _read_keys("reference.moves", ref.MOVE_KEYS, defaults, required)


def _complete(model: ScenarioModel, controller_defaults: Mapping[str, object]) -> None:
    """Types, units and defaults from TYPES, UNITS and DEFAULTS and from the tables themselves."""
    for name, entries in (("TYPES", TYPES), ("DEFAULTS", DEFAULTS), ("UNITS", UNITS)):
        model.problems += [f"{name} names [{table}] {key}, which the parser does not read" for table, key in entries
                           if key not in model.names(table)]
    estimate = {k: controller_defaults.get(f) for k, f in ESTIMATE_FIELDS.items()}
    tables = [*model.keys.items(), *(("reference", rows) for rows in model.reference_rows.values())]
    for table, rows in tables:
        for row in rows:
            inner = f"{table}.{row.key}" if table else row.key
            if (table, row.key) in TYPES:
                row.type = TYPES[(table, row.key)]
            elif table == "reference" and row.key == "kind":
                row.type = "string: the kind"
            elif not row.type and inner in model.keys:
                row.type = "array of tables" if inner in ARRAYS else "table"
            row.type += f" {UNITS[(table, row.key)]}" if (table, row.key) in UNITS else ""
            if (table, row.key) in DEFAULTS:
                row.default = DEFAULTS[(table, row.key)]
            elif inner == "controller.initial_estimate":
                row.default = f"`{_literal(estimate)}`"
            elif inner in model.keys and row.default in ("none", "`{}`"):
                row.default = "optional"
            elif table == _MODES and not row.default:
                row.default = "the [controller] value"
            if not row.type:
                model.problems.append(f"[{table}] {row.key}: no type (add it to TYPES in generated_reference.py)")


def _display_table(table: str) -> str:
    if table == "":
        return "(top level)"
    return f"[[{table}]]" if table in ARRAYS else f"[{table}]"


_SEEN = "generated_reference_seen"  # env.temp_data: the (table, key) pairs the page's TOML blocks show


class ScenarioToml(ReferenceDirective):
    """An annotated TOML block: each table header and key line (commented out or not) must be one the scenario
    parser reads; a ``kind = "..."`` line in [reference] selects that kind's keys."""

    has_content = True
    option_spec: ClassVar[dict[str, Any]] = {"loads": directives.flag}
    HEADER: ClassVar[re.Pattern[str]] = re.compile(r"^\s{0,4}(?:#\s?)?\[\[?\s*([A-Za-z0-9_.\-]+)\s*\]\]?\s*(?:#.*)?$")
    KEY: ClassVar[re.Pattern[str]] = re.compile(r"^\s{0,4}(?:#\s?)?([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.*)$")

    def run(self) -> list[nodes.Node]:
        model = scenario_model()
        self.depend(*model.sources)
        seen = self.env.temp_data.setdefault(_SEEN, set())
        table, kind = "", None
        lines = list(self.content)
        for i, line in enumerate(lines):
            header = self.HEADER.match(line)
            if header:
                table, kind = header.group(1), None
                if table.startswith("controller.modes."):
                    table = _MODES
                if table not in model.keys:
                    self.warn(f"table [{table}] is not one the scenario parser reads", i)
                parent, _, last = table.rpartition(".")
                seen.add(("controller", "modes") if table == _MODES else (parent, last))
                continue
            key = self.KEY.match(line)
            if not key:
                continue
            name, value = key.group(1), self._value(key.group(2), lines[i + 1:])
            if table == "reference" and name == "kind" and isinstance(value, str):
                kind = value
                if kind not in model.reference_kinds:
                    self.warn(f"[reference] kind {kind!r} is not one the parser reads", i)
            if name not in model.names(table, kind):
                where = (f"[{table}]" + (f" (kind {kind!r})" if kind else "")) if table else "the top level"
                self.warn(f"key {name!r} in {where} is not one the scenario parser reads", i)
            seen.add((table, name))
            self._check_inline(model, f"{table}.{name}" if table else name, value, i)
        text = "\n".join(lines)
        if "loads" in self.options:
            self._load(text)
        block = self.literal_block(text, "toml")
        self.set_source_info(block)
        return [block]

    def _load(self, text: str) -> None:
        """Warn unless the block, its commented lines left out, is a scenario that loads."""
        pa = _package()
        try:
            pa.Scenario.from_dict(tomllib.loads(text), Path(self.env.srcdir))
        except (tomllib.TOMLDecodeError, pa.PiecewiseAdaptiveError) as error:
            self.warn(f"the block does not load as a scenario: {type(error).__name__}: {error}")

    @classmethod
    def _value(cls, rest: str, following: list[str]) -> object:
        """The TOML value after ``=``, gathering the next lines of one that spans several; None if none parses."""
        text = rest
        for extra in [None, *following[:40]]:
            if extra is not None:
                if cls.HEADER.match(extra) or cls.KEY.match(extra):
                    return None
                text += "\n" + extra
            try:
                return tomllib.loads(f"v = {text}")["v"]
            except tomllib.TOMLDecodeError:
                continue
        return None

    def _check_inline(self, model: ScenarioModel, inner: str, value: object, line: int) -> None:
        """The keys of an inline table whose keys are fixed: initial_estimate = {...}, moves = [{...}, ...]."""
        if inner in FREE or inner not in model.keys:
            return
        for item in value if isinstance(value, list) else [value]:
            for k in item if isinstance(item, dict) else ():
                if k not in model.names(inner):
                    self.warn(f"key {k!r} of {inner} is not one the scenario parser reads", line)
                self.env.temp_data.setdefault(_SEEN, set()).add((inner, k))


class ScenarioKeys(ReferenceDirective):
    """Every scenario key (key, type, default), a table per TOML table ([reference]: per kind); ``:annotated:``
    warns for each key that no scenario-toml block above it on the page shows."""

    option_spec: ClassVar[dict[str, Any]] = {"annotated": directives.flag}

    def run(self) -> list[nodes.Node]:
        model = scenario_model()
        self.depend(*model.sources)
        for problem in model.problems:
            self.warn(problem)
        seen = self.env.temp_data.get(_SEEN, set())
        out: list[nodes.Node] = []
        for table in [*TABLE_ORDER, *sorted(t for t in model.keys if t not in TABLE_ORDER)]:
            keys = model.keys.get(table, [])
            if "annotated" in self.options:
                for key in keys:
                    if (table, key.key) not in seen:
                        self.warn(f"[{table}] {key.key} is read by the parser but in no annotated TOML block above")
            if table != "reference":
                out += self._table(_display_table(table), keys)
                continue
            for kind, rows in model.reference_rows.items():
                named = [dataclasses.replace(k, type=f"`{json.dumps(kind)}`") if k.key == "kind" else k for k in rows]
                out += self._table(f"[reference] kind = {json.dumps(kind)}", named)
        return out

    def _table(self, title: str, keys: Sequence[Key]) -> list[nodes.Node]:
        rubric = nodes.rubric("", "", nodes.literal(title, title))
        rows: list[list[nodes.Node | str]] = [[nodes.literal(k.key, k.key), _code_or_text(k.type),
                                               _code_or_text(k.default or "—")] for k in keys]
        return [rubric, self.table(["key", "type", "default"], rows, [28, 40, 32])]


class BundledScenarios(ReferenceDirective):
    """The scenarios the package ships (``pa.bundled_scenarios()``), each with its file's description."""

    def run(self) -> list[nodes.Node]:
        pa = _package()
        folder = Path(_module_defining("load_scenario", "SCENARIO_DIR").SCENARIO_DIR)
        rows: list[list[nodes.Node | str]] = []
        for name in pa.bundled_scenarios():
            path = folder / f"{name}.toml"
            self.env.note_dependency(str(path))
            rows.append([nodes.literal(name, name),
                         str(tomllib.loads(path.read_text(encoding="utf-8")).get("description", ""))])
        return [self.table(["name", "description (the file's own)"], rows, [30, 70])]


# ---------------------------------------------------------------------------------------------- command line


@contextmanager
def _columns(width: int) -> Iterator[None]:
    """argparse formats for a terminal ``width`` characters wide (it reads COLUMNS)."""
    saved = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)
    try:
        yield
    finally:
        if saved is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = saved


def cli_parser() -> tuple[types.ModuleType, argparse.ArgumentParser]:
    """The command's module and the parser ``piecewise-adaptive`` builds."""
    module = importlib.import_module(CLI_MODULE)
    build = getattr(module, CLI_PARSER, None)
    parser = build() if callable(build) else None
    if not isinstance(parser, argparse.ArgumentParser):
        raise ExtensionError(f"generated_reference: {CLI_MODULE}.{CLI_PARSER}() no longer builds the command's parser: "
                             "update CLI_PARSER in docs/site/_ext/generated_reference.py")
    return module, parser


def subcommands(parser: argparse.ArgumentParser) -> list[tuple[str, str, argparse.ArgumentParser]]:
    """(name, one-line help, parser) of each subcommand, in the order the command lists them."""
    out = []
    for action in parser._actions:  # argparse keeps its subparsers there and nowhere public
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            out += [(name, helps.get(name, ""), sub) for name, sub in action.choices.items()]
    return out


class CliHelp(ReferenceDirective):
    """The help of the command and of each subcommand (a section each), as ``--help`` prints it."""

    has_content = True
    option_spec: ClassVar[dict[str, Any]] = {"width": directives.positive_int}

    def run(self) -> list[nodes.Node]:
        module, parser = cli_parser()
        self.depend(module)
        commands = subcommands(parser)
        notes = self.entries([name for name, _, _ in commands], f"subcommand of {parser.prog}")
        with _columns(self.options.get("width", HELP_COLUMNS)):
            out: list[nodes.Node] = [self.literal_block(parser.format_help().rstrip(), "text")]
            for name, help_, sub in commands:
                title = f"{parser.prog} {name}"
                section = self.section(nodes.literal(title, title), f"cli-{name}")
                para = self.paragraph(help_[:1].upper() + help_[1:] + ("" if help_.endswith(".") else "."))
                if name in notes:
                    para += nodes.Text(" ")
                    para.extend(self.markdown(*notes[name]))
                section += para
                section += self.literal_block(sub.format_help().rstrip(), "text")
                out.append(section)
        return out


# ---------------------------------------------------------------------------------------------- bank files


def _bank_module() -> types.ModuleType:
    module = sys.modules[_package().ModeBank.__module__]
    for name in ("FORMAT", "VERSION", "READABLE"):
        if not hasattr(module, name):
            raise ExtensionError(f"generated_reference: {module.__name__} (ModeBank's module) has no {name}")
    return module


#: the bank the bank-fields and bank-example directives are made from (the page shows it as it is run)
SAMPLE_BANK = """\
import piecewise_adaptive as pa

arm = pa.Robot.from_example("two_link")
bank = pa.ModeBank.per_mode({"empty": arm.parameters(),
                             "carrying": arm.with_payload(1.0, [0.0, 0.0, 0.0]).parameters()}, robot=arm)
w = arm.regressor([0.1, -0.2], [0.0, 0.5], [1.0, 0.0])  # two rows of the torque equation W θ = τ
bank.stacks[0] = pa.Stack(w, w @ arm.parameters())
text = bank.to_json()  # what bank.save(path) writes
"""


def sample_bank_json() -> str:
    """The JSON text of the bank SAMPLE_BANK makes."""
    namespace: dict[str, Any] = {}
    exec(compile(SAMPLE_BANK, "<generated_reference.SAMPLE_BANK>", "exec"), namespace)  # noqa: S102 (our own code)
    return str(namespace["text"])


def _bank_fields(data: Mapping[str, Any]) -> dict[str, object]:
    """Field name -> sample value: the top-level fields, ``robot.*`` and ``stacks[].*``."""
    out: dict[str, object] = {}
    for key, value in data.items():
        out[key] = value
        if isinstance(value, dict) and key == "robot":
            out.update({f"{key}.{k}": v for k, v in value.items()})
        if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            out.update({f"{key}[].{k}": v for k, v in value[0].items()})
    return out


def _json_type(value: object, plural: bool = False) -> str:
    """The JSON type of a sample value ("array of arrays of numbers")."""
    if isinstance(value, list):
        inner = {_json_type(v, plural=True) for v in value}
        name = f"array of {inner.pop()}" if len(inner) == 1 else "array"
        return name.replace("array", "arrays", 1) if plural else name
    name = ("boolean" if isinstance(value, bool) else "integer" if isinstance(value, int) else
            "number" if isinstance(value, float) else "string" if isinstance(value, str) else
            "object" if isinstance(value, dict) else "null")
    return name + "s" if plural and name != "null" else name


class BankFields(ReferenceDirective):
    """The fields ``ModeBank.save`` writes (``to_json`` of the sample bank), with the entries' descriptions."""

    has_content = True

    def run(self) -> list[nodes.Node]:
        module = _bank_module()
        self.depend(module)
        fields = _bank_fields(json.loads(sample_bank_json()))
        notes = self.entries(list(fields), "field ModeBank.to_json writes")
        rows: list[list[nodes.Node | str]] = []
        for name, value in fields.items():
            cell = nodes.inline()
            if name in notes:
                cell.extend(self.markdown(*notes[name]))
            else:
                self.warn(f"field {name!r} of the bank file has no entry")
            kind = _json_type(value) + (" or null" if name.startswith("robot.") else "")
            rows.append([nodes.literal(name, name), kind, cell])
        intro = self.paragraph(
            nodes.literal("ModeBank.save", "ModeBank.save"), " writes format ",
            nodes.literal(json.dumps(module.FORMAT), json.dumps(module.FORMAT)), f", version {module.VERSION}; ",
            nodes.literal("ModeBank.load", "ModeBank.load"), " reads versions ",
            ", ".join(str(v) for v in module.READABLE), ".")
        return [intro, self.table(["field", "JSON", "what it holds"], rows, [22, 18, 60])]


class BankVersions(ReferenceDirective):
    """The versions ``ModeBank.load`` reads, each with its entry (what it added)."""

    has_content = True

    def run(self) -> list[nodes.Node]:
        module = _bank_module()
        self.depend(module)
        readable = [str(v) for v in module.READABLE]
        notes = self.entries(readable, "version ModeBank.load reads")
        rows: list[list[nodes.Node | str]] = []
        for version in readable:
            if version not in notes:
                self.warn(f"bank format version {version} has no entry")
                continue
            cell = nodes.inline()
            cell.extend(self.markdown(*notes[version]))
            rows.append([version + (" (written)" if version == str(module.VERSION) else ""), cell])
        return [self.table(["version", "what it added; what loading such a file gives"], rows, [12, 88])]


def _compact_json(value: object, indent: int = 0) -> str:
    """JSON with objects indented and arrays of numbers or strings on one line."""
    pad = "  " * indent
    if isinstance(value, dict) and value:
        inner = ",\n".join(f"{pad}  {json.dumps(k)}: {_compact_json(v, indent + 1)}" for k, v in value.items())
        return "{\n" + inner + f"\n{pad}}}"
    if isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value):
        inner = ",\n".join(f"{pad}  {_compact_json(v, indent + 1)}" for v in value)
        return "[\n" + inner + f"\n{pad}]"
    return json.dumps(value, ensure_ascii=False)


class BankExample(ReferenceDirective):
    """The code of SAMPLE_BANK and the JSON its bank saves, indented."""

    def run(self) -> list[nodes.Node]:
        self.depend(_bank_module())
        saved = _compact_json(json.loads(sample_bank_json()))
        return [self.literal_block(SAMPLE_BANK.rstrip(), "python"), self.literal_block(saved, "json")]


# ---------------------------------------------------------------------------------------------- exceptions


def public_exceptions() -> list[type[BaseException]]:
    pa = _package()
    found = [getattr(pa, name) for name in pa.__all__]
    return [c for c in found if isinstance(c, type) and issubclass(c, BaseException)]


def _anchor(cls: type) -> str:
    return nodes.make_id(f"error-{cls.__name__}")


class Exceptions(ReferenceDirective):
    """The exceptions of ``pa.__all__``: a tree (root first, each with its other bases), then a section each with
    its bases, its docstring's first paragraph and its entry (what raises it)."""

    has_content = True

    def run(self) -> list[nodes.Node]:
        classes = public_exceptions()
        self.depend(*classes)
        notes = self.entries(sorted(c.__name__ for c in classes), "exception of pa.__all__")
        public = set(classes)
        children: dict[type | None, list[type]] = {}
        for cls in sorted(classes, key=lambda c: c.__name__):
            children.setdefault(next((b for b in cls.__bases__ if b in public), None), []).append(cls)
        order: list[type] = []

        def link(cls: type) -> nodes.reference:
            return nodes.reference("", "", nodes.literal(cls.__name__, cls.__name__), refid=_anchor(cls),
                                   internal=True)

        def tree(parent: type | None) -> nodes.bullet_list:
            items = nodes.bullet_list()
            for cls in children.get(parent, []):
                order.append(cls)
                para = self.paragraph(link(cls))
                others = [b for b in cls.__bases__ if b not in public]
                for i, base in enumerate(others):
                    para += nodes.Text(", " if i else " (also ")
                    para += nodes.literal(base.__qualname__, base.__qualname__)
                para += nodes.Text(")" if others else "")
                item = nodes.list_item("", para)
                if children.get(cls):
                    item += tree(cls)
                items += item
            return items

        out: list[nodes.Node] = [tree(None)]
        for cls in order:
            section = self.section(nodes.literal(cls.__name__, cls.__name__), f"error-{cls.__name__}")
            bases = self.paragraph("Bases: ")
            for i, base in enumerate(cls.__bases__):
                bases += nodes.Text(", " if i else "")
                bases += link(base) if base in public else nodes.literal(base.__qualname__, base.__qualname__)
            bases += nodes.Text(". In the API: ")
            bases.extend(self.markdown(f"{{py:exc}}`piecewise_adaptive.{cls.__name__}`"))
            bases += nodes.Text(".")
            section += bases
            section += self.paragraph(*_docstring_nodes(_first_paragraph(cls)))
            if cls.__name__ in notes:
                para = self.paragraph(nodes.strong("Raised by", "Raised by"), ": ")
                para.extend(self.markdown(*notes[cls.__name__]))
                section += para
            else:
                self.warn(f"exception {cls.__name__} has no entry (what raises it)")
            out.append(section)
        return out


# ---------------------------------------------------------------------------------------------- setup


def setup(app: Sphinx) -> dict[str, object]:
    """Register the directives."""
    for name, directive in (("scenario-toml", ScenarioToml), ("scenario-keys", ScenarioKeys),
                            ("bundled-scenarios", BundledScenarios), ("cli-help", CliHelp),
                            ("bank-fields", BankFields), ("bank-versions", BankVersions),
                            ("bank-example", BankExample), ("exceptions", Exceptions)):
        app.add_directive(name, directive)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
