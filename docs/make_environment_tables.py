"""The hydrodynamic databases' table of docs/environment.md, from the shipped databases (issue 29:
docs that regenerate).

    python docs/make_environment_tables.py            # rewrite the page's generated blocks
    python docs/make_environment_tables.py --check    # exit 1 (and say which) if a block is stale

The block ``databases`` lists every hull of ``towjax.hydro.database.HULLS`` with its metadata: the
description ``make_db`` wrote, the frequency band and its number of frequencies, the panels on the
hull and on the lid, and whether it carries the Froude-Krylov table. It reads the packaged files
only (no computation, well under a second); ``tests/repo/test_docs.py`` checks it in the default run.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_blocks  # noqa: E402
from doc_blocks import BlockPage  # noqa: E402

from towjax.hydro import database  # noqa: E402

PAGE = Path(__file__).resolve().parent / "environment.md"


def block_databases() -> str:
    """One row per shipped hull: name, description, band [rad/s] (frequencies), panels (+ lid), and
    whether the database has the Froude-Krylov table."""
    rows = ["| hull | what | band [rad/s] | panels (+ lid) | Froude-Krylov table |", "|---|---|---|---|---|"]
    for name in database.HULLS:
        meta = database.metadata(name)
        db = database.load(name)
        w = np.asarray(db.frequency)
        mesh = meta["mesh"]
        fk = "yes" if db.froude_krylov_re is not None else "no"
        rows.append(f"| `{name}` | {meta['description']} | {w[0]:.3g}-{w[-1]:.3g} ({w.size}) | "
                    f"{mesh['panels_hull']} (+{mesh['panels_lid']}) | {fk} |")  # fmt: skip
    return "\n".join(rows) + "\n"


BLOCKS: dict[str, Callable[[], str]] = {"databases": block_databases}
PAGE_BLOCKS = BlockPage(PAGE, "make_environment_tables", BLOCKS)


def main(argv: list[str] | None = None) -> int:
    return doc_blocks.main(PAGE_BLOCKS, argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
