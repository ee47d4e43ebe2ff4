"""Write docs/config_reference.md from the systems' configuration schemas (run from anywhere):

    python docs/make_config_reference.py           # write the page
    python docs/make_config_reference.py --check   # exit 1 if the committed page is stale

The page is ``towjax.core.config_reference.render()``: every key of every section of every
registered system, with its type, default, unit, range or choices and description, read from the
pydantic declarations (a key's description is its docstring in the schema: improve it there, then
rerun this). ``tests/repo/test_docs.py`` fails while the committed page differs from what this writes.
"""

from __future__ import annotations

import sys
from pathlib import Path

from towjax.core.config_reference import render

PAGE = Path(__file__).resolve().parent / "config_reference.md"


def main(argv: list[str]) -> int:
    text = render()
    if "--check" in argv:
        if PAGE.read_text(encoding="utf-8") != text:
            print(f"{PAGE} is stale: run python docs/make_config_reference.py", file=sys.stderr)
            return 1
        return 0
    PAGE.write_text(text, encoding="utf-8")
    print(f"wrote {PAGE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
