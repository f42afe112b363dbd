"""MkDocs hook: the configuration tables are generated from the schemas, never written by hand.

A line ``{{ config-reference NAME }}`` in a page (NAME: a config group such as ``algo``, or a primary config,
``config`` or ``eval``) becomes the generated reference of NAME
(:func:`sim2real.experiment.config.reference.reference_markdown`).
"""

from __future__ import annotations

import re
from typing import Any

from mkdocs.exceptions import PluginError

from sim2real.experiment.config.reference import reference_markdown

MARKER = re.compile(r"^\{\{ config-reference (\S+) \}\}$", re.MULTILINE)


def on_page_markdown(markdown: str, page: Any, **_: Any) -> str:
    """Replace every marker line with its generated table (an unknown NAME fails the build)."""

    def table(match: re.Match[str]) -> str:
        try:
            return reference_markdown(match.group(1))
        except KeyError as err:
            raise PluginError(f"{page.file.src_path}: {err}") from err

    return MARKER.sub(table, markdown)
