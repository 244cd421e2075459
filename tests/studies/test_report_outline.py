"""report_outline: the second-level headings and the image targets of a markdown text, in order."""

from __future__ import annotations

from pbsmc_apps.studies.report_outline import report_outline


def test_outline_keeps_second_level_headings_and_image_targets_in_order() -> None:
    lines = [
        "# Title, not a section",
        "## First",
        "text with a [link](not_a_figure.md) and ![a (caption)](a.png) inline",
        "### a subsection, not a section",
        "##not a heading (CommonMark needs the space)",
        "## Second  ",
        "![b](sub/b.png)",
        "",
        "## Third",
    ]
    outline = report_outline("\n".join(lines))
    expected_sections = [line[3:].strip() for i, line in enumerate(lines) if i in (1, 5, 8)]
    assert outline == {"sections": expected_sections, "figures": ["a.png", "sub/b.png"]}
    assert report_outline("") == {"sections": [], "figures": []}
