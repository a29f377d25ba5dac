"""The ``bundled-arms`` directive: the arms ``Robot.from_example`` loads, each loaded at build time for its joints and
tool frame, with the package's own note on it (grippers, prismatic joints, rotor data)."""

from __future__ import annotations

from markdown_directive import MarkdownDirective
from sphinx.application import Sphinx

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


class BundledArms(MarkdownDirective):
    """The table of bundled arms."""

    def lines(self) -> list[str]:
        return ["| name | joints controlled | tool frame | notes |", "| --- | --- | --- | --- |", *rows()]


def setup(app: Sphinx) -> dict[str, bool]:
    """Register the directive; its page is read again at every build (the code may change, the page not)."""
    app.connect("env-get-outdated", lambda app, env, added, changed, removed: ["reference/arms"])
    app.add_directive("bundled-arms", BundledArms)
    return {"parallel_read_safe": True}
