"""MkDocs hook (mkdocs.yml ``hooks``): the docstrings' Sphinx roles as plain code.

The docstrings cross-reference with reStructuredText roles (``:func:`iterate_map```, with
``~`` for the last name only), which mkdocstrings renders as the role's text followed by the
code: ``:func:<code>iterate_map</code>``. This drops the role (and the path before the last
name where ``~`` asks for it), so the API page reads as the docstring means.
"""

from __future__ import annotations

import re

_ROLE = re.compile(r":(?:py:)?(?:mod|func|class|meth|attr|data|exc|obj|const):"
                   r"<code>(~?)([^<]*)</code>")


def _plain(match: re.Match[str]) -> str:
    tilde, target = match.groups()
    return f"<code>{target.rsplit('.', 1)[-1] if tilde else target}</code>"


def on_page_content(html: str, **kwargs: object) -> str:
    """The page's HTML with every role marker removed."""
    return _ROLE.sub(_plain, html)
