"""A string from a spec (a title, a name, a claim) as report text: shown, never interpreted.

:func:`md_text` and :func:`md_cell` make Markdown that renders as the same text (inline
HTML, autolinks, comments, links and images neutralised); :func:`html_text` escapes for
HTML. All three first replace control characters and bidirectional overrides
(:func:`tlharl.documents.printable`). ``report.md``, ``report.html`` and ``summary.md``
(:mod:`tlharl.report.document`, :mod:`tlharl.report.summary`) write spec strings through
them only.
"""

from __future__ import annotations

import html
import re

from tlharl.documents import printable

#: What could open inline HTML, an autolink or a comment in Markdown: "<" before a letter,
#: "/", "!" or "?" ("p < 0.01" is left as it is).
_MD_TAG = re.compile(r"<(?=[A-Za-z/!?])")
#: An "&" that would read as a character reference ("&lt;", "&#60;").
_MD_ENTITY = re.compile(r"&(?=#?\w+;)")
#: What could open an inline link or image ("](") or a link definition ("]:").
_MD_LINK = re.compile(r"\](?=[(:])")


def md_text(text: str) -> str:
    """``text`` as Markdown that renders as the same text: inline HTML, autolinks, links
    and images neutralised (a spec's ``<script>`` or ``<img onerror=...>`` shows as text,
    ``[x](javascript:...)`` is no link), line breaks kept inside the block."""
    text = _MD_TAG.sub("&lt;", _MD_ENTITY.sub("&amp;", printable(text)))
    return _MD_LINK.sub(r"]\\", text).replace("\n", " ")


def md_cell(text: str) -> str:
    """``text`` as the content of a Markdown table cell (:func:`md_text`, "|" escaped)."""
    return md_text(text.replace("\\", "\\\\").replace("|", "\\|"))


def html_text(text: str, quote: bool = True) -> str:
    """``text`` escaped for HTML (:func:`html.escape`), control characters replaced."""
    return html.escape(printable(text), quote=quote)
