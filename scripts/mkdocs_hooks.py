"""MkDocs hooks of the documentation site (mkdocs.yml's ``hooks``).

The pages bind their numbers to results files by HTML comments inside paragraphs
(``<!-- value: tick#rows[?x][*].y@min | .2f -->0.92<!-- /value -->``, scripts/render_docs.py).
Python-Markdown stashes an inline comment only after its link patterns have run, so a
``[...][*]`` inside one is read as a cross-reference by mkdocs-autorefs (a warning, fatal under
``--strict``) and the comment is broken into visible text. This hook stashes every inline
comment as raw HTML before the link patterns see it (but after code spans, so a comment quoted
in backticks stays visible code): the comments reach the built page unchanged and invisible.
"""

from __future__ import annotations

import re
from typing import Any

from markdown import Markdown
from markdown.extensions import Extension
from markdown.inlinepatterns import InlineProcessor

# One comment, not reaching across another's opening (scripts/render_docs.py's rule too).
COMMENT = r"<!--(?:(?!<!--|-->).)*?-->"
# After ``backtick`` (190), before ``escape`` (180), ``reference`` (170) and autorefs (168).
PRIORITY = 185


class _CommentProcessor(InlineProcessor):
    """An inline HTML comment, stored whole in the raw-HTML stash."""

    def handleMatch(  # noqa: N802 (Python-Markdown's name)
        self, m: re.Match[str], data: str
    ) -> tuple[str, int, int]:
        return self.md.htmlStash.store(m.group(0)), m.start(0), m.end(0)


class InlineComments(Extension):
    """Register :class:`_CommentProcessor` on a Markdown instance."""

    def extendMarkdown(self, md: Markdown) -> None:  # noqa: N802 (Python-Markdown's name)
        md.inlinePatterns.register(_CommentProcessor(COMMENT, md), "inline_comment", PRIORITY)


def on_config(config: Any) -> Any:
    """Add :class:`InlineComments` to the pages' Markdown extensions."""
    config.markdown_extensions.append(InlineComments())
    return config
