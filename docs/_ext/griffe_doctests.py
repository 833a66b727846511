"""A griffe extension for the docs site: the docstrings' doctest examples as code blocks.

The package's docstrings hold doctests (``>>>`` lines and their output) as plain paragraphs;
Markdown would read ``x[0]["lr"]`` in them as a link. This wraps every run of doctest lines
that starts at the docstring's margin in a ``pycon`` fence (indented examples already are
Markdown code blocks and are left alone). Loaded by mkdocstrings (``extensions`` in mkdocs.yml).
"""

from __future__ import annotations

from typing import Any

import griffe


def fence_doctests(text: str) -> str:
    """``text`` with each block of margin-level doctest lines (``>>>`` up to the next blank line)
    inside a fenced ``pycon`` code block."""
    out: list[str] = []
    lines = text.split("\n")
    i = 0
    while i < len(lines):
        if lines[i].startswith(">>>"):
            block = []
            while i < len(lines) and lines[i].strip():
                block.append(lines[i])
                i += 1
            out += ["```pycon", *block, "```"]
        else:
            out.append(lines[i])
            i += 1
    return "\n".join(out)


class FenceDoctests(griffe.Extension):
    """Fences the doctest examples of every docstring griffe loads."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None and ">>>" in obj.docstring.value:
            obj.docstring.value = fence_doctests(obj.docstring.value)
