"""Generated blocks of a docs page (issue 29: docs that regenerate), shared by the docs/make_*_tables.py
scripts.

A page's generated text sits between ``<!-- BEGIN TOOL: NAME -->`` and ``<!-- END TOOL: NAME -->``
markers, where TOOL is the script's name (``make_stability_tables``) and NAME one of its blocks;
the prose around them is hand-written. A script builds a ``BlockPage`` (its page, its tool name,
its blocks: name -> function returning the block's text, ending in a newline) and calls
``main(page, argv)``, which gives every script the same command line:

    python docs/TOOL.py                 # rewrite the page's blocks (atomically; unchanged: untouched)
    python docs/TOOL.py --check         # exit 1 naming the stale blocks; write nothing
    python docs/TOOL.py --only A B      # recompute these blocks only

Blocks are rounded by their functions so that round-off of another CPU or BLAS does not change
them; a stale block means that the code's answer changed. The slow tests of tests/repo/test_docs.py
call ``BlockPage.stale_blocks`` on the committed page.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
#: Any block marker pair of any tool (group 1: tool, 2: name, 3: the block's text).
ANY_BLOCK = re.compile(r"<!-- BEGIN (\w+): (\w+) -->\n(.*?)<!-- END \1: \2 -->", re.S)


@dataclass(frozen=True)
class BlockPage:
    """One page's generated blocks: ``path`` (the page), ``tool`` (the markers' and script's name)
    and ``blocks`` (name -> function giving the block's text)."""

    path: Path
    tool: str
    blocks: Mapping[str, Callable[[], str]]

    @property
    def command(self) -> str:
        return f"python docs/{self.tool}.py"

    @property
    def name(self) -> str:
        return self.path.relative_to(ROOT).as_posix()

    @property
    def pattern(self) -> re.Pattern[str]:
        t = re.escape(self.tool)
        return re.compile(rf"(<!-- BEGIN {t}: (\w+) -->\n)(.*?)(<!-- END {t}: \2 -->)", re.S)

    def marked(self, page: str) -> list[str]:
        """The names of the blocks marked in ``page``, in order."""
        return [m.group(2) for m in self.pattern.finditer(page)]

    def render(self, page: str, names: set[str] | None = None) -> str:
        """``page`` with each generated block (or those in ``names``) recomputed."""

        def sub(m: re.Match[str]) -> str:
            name = m.group(2)
            if name not in self.blocks:
                raise KeyError(f"{self.name}: unknown block {name!r} (known: {', '.join(self.blocks)})")
            if names is not None and name not in names:
                return m.group(0)
            return m.group(1) + self.blocks[name]() + m.group(4)

        return self.pattern.sub(sub, page)

    def stale_blocks(self, page: str, names: set[str] | None = None) -> list[str]:
        """The names of the page's blocks (or those in ``names``) whose committed text differs from
        what the code gives."""
        new = self.render(page, names)
        old_blocks = {m.group(2): m.group(3) for m in self.pattern.finditer(page)}
        new_blocks = {m.group(2): m.group(3) for m in self.pattern.finditer(new)}
        return [k for k in old_blocks if old_blocks[k] != new_blocks[k]]

    def write(self, new: str) -> None:
        """Replace the page by ``new`` atomically (a temporary file renamed over it)."""
        tmp = self.path.with_suffix(".md.tmp")
        tmp.write_text(new, encoding="utf-8")
        tmp.replace(self.path)


def parser(page: BlockPage, description: str) -> argparse.ArgumentParser:
    """The common command line (``--check``, ``--only``); a script may add its own options."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--check", action="store_true", help="exit 1 if a generated block is stale; write nothing")
    ap.add_argument("--only", nargs="*", choices=sorted(page.blocks), help="recompute these blocks only")
    return ap


def run(page: BlockPage, args: argparse.Namespace) -> int:
    """``--check`` (exit 1 naming the stale blocks) or rewrite the page's blocks."""
    text = page.path.read_text(encoding="utf-8")
    names = set(args.only) if args.only else None
    if args.check:
        stale = page.stale_blocks(text, names)
        if stale:
            print(f"{page.name}: stale blocks {', '.join(stale)}: run {page.command}", file=sys.stderr)
            return 1
        print(f"{page.name}: every generated block is current")
        return 0
    new = page.render(text, names)
    if new != text:
        page.write(new)
    print(f"{page.name}: {'rewritten' if new != text else 'unchanged'}")
    return 0


def main(page: BlockPage, argv: list[str] | None = None, description: str = "") -> int:
    return run(page, parser(page, description).parse_args(argv))
