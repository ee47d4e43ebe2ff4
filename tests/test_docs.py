"""The docs are true to the code: the generated configuration reference is up to date, and every
relative link of README.md and docs/*.md reaches a file (and, where it names one, a heading or an
``<a id>`` anchor of a Markdown page). Fast: no system is built or compiled."""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote

import pytest

from towjax.core.config_reference import COMMAND, render

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
# [text](target) and [text]: target, outside code; images too
_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_REF = re.compile(r"^\s*\[[^\]]+\]:\s*(\S+)", re.M)
_FENCE = re.compile(r"^(```|~~~).*?^\1", re.M | re.S)
_CODE = re.compile(r"`[^`\n]*`")


def test_config_reference_is_current():
    page = ROOT / "docs" / "config_reference.md"
    assert page.exists(), f"docs/config_reference.md is missing: run {COMMAND}"
    assert page.read_text(encoding="utf-8") == render(), (
        f"docs/config_reference.md differs from the schemas' declarations: run {COMMAND} and commit the page"
    )


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, markup and punctuation dropped (but - and _),
    spaces as hyphens."""
    text = re.sub(r"<[^>]+>", "", heading).strip().lower()
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link's text
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """The anchors of a Markdown page: its headings' slugs (repeats numbered -1, -2) and ids."""
    text = _FENCE.sub("", page.read_text(encoding="utf-8"))
    out: set[str] = set(re.findall(r"<a\s+(?:id|name)=\"([^\"]+)\"", text))
    seen: dict[str, int] = {}
    for heading in re.findall(r"^#{1,6}\s+(.+?)\s*#*\s*$", text, re.M):
        s = slug(heading)
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else f"{s}-{n}")
    return out


def links(page: Path) -> list[str]:
    """The link targets of a page, outside fenced and inline code."""
    text = _CODE.sub("", _FENCE.sub("", page.read_text(encoding="utf-8")))
    return _LINK.findall(text) + _REF.findall(text)


def broken_links(page: Path, root: Path = ROOT) -> list[str]:
    """The relative links of ``page`` that reach no file, or no anchor of the Markdown page they name
    (paths shown relative to ``root``)."""
    bad = []
    for target in links(page):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):  # http:, https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        dest = (page.parent / unquote(path)).resolve() if path else page
        if not dest.exists():
            bad.append(f"{target} (no file {dest.relative_to(root) if dest.is_relative_to(root) else dest})")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            bad.append(f"{target} (no heading or anchor #{anchor} in {dest.relative_to(root)})")
    return bad


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_relative_links_resolve(page):
    assert broken_links(page) == [], f"{page.relative_to(ROOT)}: broken relative links"


def test_link_checker_catches_a_broken_link(tmp_path):
    page = tmp_path / "page.md"
    (tmp_path / "other.md").write_text('# A heading, with punctuation\n\n<a id="here"></a>\n')
    page.write_text(
        "[ok](other.md#a-heading-with-punctuation) [ok](other.md#here) [web](https://x.org/y)\n"
        "`[in code](nowhere.md)` [gone](missing.md) [bad anchor](other.md#nope)\n"
    )
    assert [b.split(" ")[0] for b in broken_links(page, tmp_path)] == ["missing.md", "other.md#nope"]
