"""The outline of a markdown report as a record: its sections and the figures it shows.

A command that writes ``report.md`` beside a JSON file puts :func:`report_outline` of the report's
text under the JSON's ``report`` key (``pbsmc reproduce-paper``'s ``metrics.json``, ``pbsmc tune``'s
``tuning.json``), so that what the report contains can be read without reading its prose.
"""

from __future__ import annotations

import re

_IMAGE = re.compile(r"!\[[^\]]*\]\(([^)\s]+)\)")
"""A markdown image ``![caption](target)``: the target (CommonMark's inline image, without a title)."""


def report_outline(markdown: str) -> dict[str, list[str]]:
    """The sections and the figures of a markdown report, in the order they appear.

    Args:
        markdown: The report's text.

    Returns:
        ``{"sections": [...], "figures": [...]}``: the title of every second-level ATX heading
        (a line ``## Title``; CommonMark, section 4.2), and the target of every inline image
        ``![caption](target)`` (CommonMark, section 6.4), the file it shows.
    """
    sections = [line[3:].strip() for line in markdown.splitlines() if line.startswith("## ")]
    return {"sections": sections, "figures": _IMAGE.findall(markdown)}
