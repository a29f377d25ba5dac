"""A directive whose body is Markdown the directive writes (parsed as the page around it is)."""

from __future__ import annotations

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective


class MarkdownDirective(SphinxDirective):
    """Subclasses give ``lines()``; the directive parses them in place."""

    def lines(self) -> list[str]:
        """The Markdown lines to put where the directive stands."""
        raise NotImplementedError

    def run(self) -> list[nodes.Node]:
        container = nodes.container()
        self.state.nested_parse(StringList(self.lines(), source=self.name), self.content_offset, container)
        return container.children
