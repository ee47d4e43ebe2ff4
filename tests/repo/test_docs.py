"""The docs are true to the code: the generated configuration reference is up to date, and every
relative link of README.md and docs/*.md reaches a file (and, where it names one, a heading or an
``<a id>`` anchor of a Markdown page). Fast: no system is built or compiled, except in the slow
checks that the generated tables of docs/stability.md, towed_barge_waves.md, towfish_low_speed.md,
towfish_two_stage.md and yoon_kim_2012.md are what their docs/make_*_tables.py scripts give
(``docs/doc_blocks.py``)."""

from __future__ import annotations

import re
from pathlib import Path
from urllib.parse import unquote

import pytest

from towjax.core.config_reference import COMMAND, render

ROOT = Path(__file__).resolve().parents[2]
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


def test_cli_option_tables_are_current():
    from towjax.cli_reference import COMMAND as CLI_COMMAND
    from towjax.cli_reference import replace_block

    page = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    assert page == replace_block(page), f"docs/cli.md's option tables differ from towjax --help: run {CLI_COMMAND}"


# The docs/make_*_tables.py scripts (docs/doc_blocks.py) and the page whose marked blocks each writes.
TABLE_SCRIPTS = {
    "make_environment_tables": "environment.md",
    "make_stability_tables": "stability.md",
    "make_towed_barge_tables": "towed_barge_waves.md",
    "make_towfish_tables": "towfish_low_speed.md",
    "make_towfish_two_stage_tables": "towfish_two_stage.md",
    "make_yoon_kim_tables": "yoon_kim_2012.md",
}


def _table_script(tool: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(tool, ROOT / "docs" / f"{tool}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _assert_page_current(tool: str) -> None:
    mod = _table_script(tool)
    page = (ROOT / "docs" / TABLE_SCRIPTS[tool]).read_text(encoding="utf-8")
    stale = mod.PAGE_BLOCKS.stale_blocks(page)
    assert stale == [], f"docs/{TABLE_SCRIPTS[tool]} has stale generated blocks {stale}: run {mod.PAGE_BLOCKS.command}"


def test_every_generated_block_is_known():
    """Every BEGIN/END marker pair in docs/*.md names a table script and one of its blocks, each
    block once, and every script's blocks are all marked in its page (importing the scripts
    computes nothing)."""
    mods = {tool: _table_script(tool) for tool in TABLE_SCRIPTS}
    any_block = next(iter(mods.values())).doc_blocks.ANY_BLOCK
    for path in sorted((ROOT / "docs").glob("*.md")):
        text = path.read_text(encoding="utf-8")
        pairs = [(m.group(1), m.group(2)) for m in any_block.finditer(text)]
        begins, ends = (len(re.findall(rf"<!-- {k} \w+: \w+ -->", text)) for k in ("BEGIN", "END"))
        assert len(pairs) == begins == ends, f"{path.name}: an unpaired block marker"
        for tool, name in pairs:
            assert TABLE_SCRIPTS.get(tool) == path.name, f"{path.name}: block {tool}: {name} of no script for it"
            assert name in mods[tool].BLOCKS, f"{path.name}: {tool} has no block {name!r}"
        assert len(set(pairs)) == len(pairs), f"{path.name}: a block is marked twice"
    for tool, page in TABLE_SCRIPTS.items():
        marked = mods[tool].PAGE_BLOCKS.marked((ROOT / "docs" / page).read_text(encoding="utf-8"))
        assert sorted(marked) == sorted(mods[tool].BLOCKS), f"docs/{page}: blocks of {tool} not marked"


def test_environment_page_is_current():
    """The databases' table of docs/environment.md equals what its script reads from the shipped
    databases' metadata (no computation; the table had said "three hulls" with six shipped)."""
    _assert_page_current("make_environment_tables")


@pytest.mark.slow
def test_stability_page_is_current():
    """Every generated block of docs/stability.md equals what its script computes from the current
    code (eigenvalues, derivatives, stable shares, the nonlinear rates; a few minutes)."""
    _assert_page_current("make_stability_tables")


@pytest.mark.slow
def test_towed_barge_page_is_current():
    """Every generated block of docs/towed_barge_waves.md equals what its script computes from the
    current code (the resistance curve's tensions and the CFD trends' model column through the
sweep engine: 167 cases, ~1.5 min)."""
    _assert_page_current("make_towed_barge_tables")


@pytest.mark.slow
def test_towfish_low_speed_page_is_current():
    """Every generated block of docs/towfish_low_speed.md equals what its script computes from the
    current code (the linearised tow's eigenvalues before and after the pigtail drag, 16
    linearisations, and the 1 m/s mode's energy flow and shares; ~1.5 min)."""
    _assert_page_current("make_towfish_tables")


@pytest.mark.slow
def test_towfish_two_stage_page_is_current():
    """Every generated block of docs/towfish_two_stage.md equals what its script computes from the
    current code (the Fig. 14 and pigtail-length sweeps through the sweep engine: 330 cases, ~3 min)."""
    _assert_page_current("make_towfish_two_stage_tables")


@pytest.mark.slow
def test_yoon_kim_page_is_current():
    """Every generated block of docs/yoon_kim_2012.md equals what its script computes from the
    current code (Table 3's scenarios on the 11-element defaults and the barge hull models' course
    changes: 17 runs in 12 compilations, ~2.5 min)."""
    _assert_page_current("make_yoon_kim_tables")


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


# ---- the command line the docs show exists ---------------------------------------------------------

CLI_PAGES = [ROOT / "README.md", ROOT / "docs" / "cli.md"]
_FENCED = re.compile(r"^```(\w*)\n(.*?)^```", re.M | re.S)
_FLAG = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*|-[a-z])\b")
_COMMAND = re.compile(r"(?:^|(?<=[\s(`&|;]))towjax ([a-z][a-z-]*|--[a-z-]+)")


def cli_options() -> dict[str, set[str]]:
    """Command name -> its options (every spelling, ``--help`` too); "" the group's. The
    stability diagram's own flags are each registered system's diagram options and variant."""
    import typer

    from towjax.cli import app
    from towjax.core import registry

    group = typer.main.get_command(app)
    out = {"": {o for p in group.params for o in (*p.opts, *p.secondary_opts)} | {"--help", "-h"}}
    for name, command in group.commands.items():  # type: ignore[attr-defined]
        out[name] = {o for p in command.params for o in (*p.opts, *p.secondary_opts)} | {"--help", "-h"}
    for name in registry.names():
        diagram = registry.get(name).diagram
        if diagram is not None:
            out["stability"] |= {f"--{o.name}" for o in diagram.options} | {f"--{diagram.variant_name}"}
    return out


def command_lines(page: Path) -> list[str]:
    """The shell text of a page: its shell blocks (a line not starting with ``towjax`` continues
    the one above) and its inline code spans; Python blocks are left out."""
    text = page.read_text(encoding="utf-8")
    lines: list[str] = []
    for lang, body in _FENCED.findall(text):
        if lang in ("", "bash", "sh", "console", "shell"):
            for line in body.splitlines():
                if lines and not line.lstrip().startswith(("towjax", "pip", "$", "#")) and line.strip():
                    lines[-1] += " " + line.strip()
                else:
                    lines.append(line)
    lines += [span.strip("`") for span in _CODE.findall(_FENCE.sub("", text))]
    return lines


def unknown_cli_names(page: Path, options: dict[str, set[str]]) -> list[str]:
    """Subcommands and options a page shows that the command line does not have: a flag after
    ``towjax CMD`` must be CMD's; a code span that starts with a flag (``--seed N``) some
    command's; other programs' lines (``python -m pytest -q``) are not read."""
    everything = set().union(*options.values())
    bad = []
    for line in command_lines(page):
        commands = list(_COMMAND.finditer(line))
        for k, m in enumerate(commands):
            name = m.group(1)
            if name.startswith("-"):
                if name not in options[""]:
                    bad.append(f"towjax {name}")
                continue
            if name not in options:
                bad.append(f"towjax {name} (no such command)")
                continue
            end = commands[k + 1].start() if k + 1 < len(commands) else len(line)
            bad += [f"towjax {name} {f}" for f in _FLAG.findall(line[m.end() : end]) if f not in options[name]]
        if not commands and line.startswith("--"):  # a flag on its own: `--seed N`
            bad += [f"{f} (no command has it)" for f in _FLAG.findall(line) if f not in everything]
    return bad


@pytest.mark.parametrize("page", CLI_PAGES, ids=[str(p.relative_to(ROOT)) for p in CLI_PAGES])
def test_the_commands_and_options_the_docs_show_exist(page):
    assert unknown_cli_names(page, cli_options()) == [], f"{page.relative_to(ROOT)} names options towjax lacks"


def test_cli_check_catches_an_unknown_option(tmp_path):
    page = tmp_path / "cli.md"
    page.write_text(
        "```\ntowjax simulate -o run.parquet --plot x.png --bogus\n  --json\n```\n"
        "Use `towjax frobnicate`, `--seed N`, `--nope` and `towjax sweep --plot p.png`.\n"
    )
    assert unknown_cli_names(page, cli_options()) == [
        "towjax simulate --bogus",
        "towjax frobnicate (no such command)",
        "--nope (no command has it)",
        "towjax sweep --plot",
    ]
