"""The ``bundled-arms`` directive: the arms ``Robot.from_example`` loads, each loaded at build time for its joints and
tool frame, with the package's own note on it (grippers, prismatic joints, rotor data)."""

from __future__ import annotations

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective

import piecewise_adaptive as pa
from piecewise_adaptive.model import bundled


def rows() -> list[str]:
    """One Markdown table row per bundled arm: name, joints controlled (and their kinds), tool frame, note."""
    out = []
    for name in bundled.names():
        robot = pa.Robot.from_example(name)
        kinds = [robot.joint_unit(j) for j in range(robot.nv)]
        joints = f"{kinds.count('rad')} revolute" + (f", {kinds.count('m')} prismatic" if "m" in kinds else "")
        out.append(f"| `{name}` | {robot.nv} ({joints}) | `{robot.tool_frame}` | {bundled.NOTES.get(name) or '–'} |")
    return out


class BundledArms(SphinxDirective):
    """The table of bundled arms."""

    def run(self) -> list[nodes.Node]:
        lines = ["| name | joints controlled | tool frame | notes |", "| --- | --- | --- | --- |", *rows()]
        container = nodes.container()
        self.state.nested_parse(StringList(lines, source="bundled-arms"), self.content_offset, container)
        return container.children


def setup(app: Sphinx) -> dict[str, bool]:
    """Register the directive."""
    app.add_directive("bundled-arms", BundledArms)
    return {"parallel_read_safe": True}
