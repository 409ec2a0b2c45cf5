"""User text inside the designer's markdown: shown as the characters typed, never as markup.

viser renders a markdown handle's raw HTML without sanitising it (its client says so: "markdown must
come from a trusted server"), so a group named ``<img src=x onerror=...>`` would run in every
browser showing it. Every piece of user text (group and scenario names, file names, error messages
that quote input, paths) goes through ``md_escape`` before it is put into markdown.
"""

from __future__ import annotations

import string

_ENTITIES = {"&": "&amp;", "<": "&lt;", ">": "&gt;"}
_PUNCTUATION = frozenset(string.punctuation) - set(_ENTITIES)


def md_escape(text: object) -> str:
    """``text`` as literal markdown: HTML's ``& < >`` as entities, other ASCII punctuation backslash-escaped
    (CommonMark allows it before any of them: no emphasis, link, table cell or heading can start),
    line breaks and other control characters as spaces (no new block can start)."""
    out = []
    for c in str(text):
        if c in _ENTITIES:
            out.append(_ENTITIES[c])
        elif c in _PUNCTUATION:
            out.append("\\" + c)
        elif c < " " or c == "\x7f":
            out.append(" ")
        else:
            out.append(c)
    return "".join(out)
