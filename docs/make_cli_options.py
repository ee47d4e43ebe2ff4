"""Write docs/cli.md's option tables from the command line's declarations (run from anywhere):

    python docs/make_cli_options.py           # rewrite the block between the markers
    python docs/make_cli_options.py --check   # exit 1 if the committed block is stale

The block is ``towjax.cli_reference.render()``: every argument and option of ``towjax`` and of
each command, with the text its ``--help`` prints. ``tests/repo/test_docs.py`` fails while the
committed block differs from what this writes.
"""

from __future__ import annotations

import sys
from pathlib import Path

from towjax.cli_reference import replace_block

PAGE = Path(__file__).resolve().parent / "cli.md"


def main(argv: list[str]) -> int:
    page = PAGE.read_text(encoding="utf-8")
    text = replace_block(page)
    if "--check" in argv:
        if text != page:
            print(f"{PAGE}'s option tables are stale: run python docs/make_cli_options.py", file=sys.stderr)
            return 1
        return 0
    PAGE.write_text(text, encoding="utf-8")
    print(f"wrote the option tables of {PAGE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
