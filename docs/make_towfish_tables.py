"""The numbers of docs/towfish_low_speed.md, from the current code (issue 29: docs that regenerate).

    python docs/make_towfish_tables.py            # rewrite the generated blocks of docs/towfish_low_speed.md
    python docs/make_towfish_tables.py --check    # exit 1 (and say which) if a block is stale

Each block sits between ``<!-- BEGIN make_towfish_tables: NAME -->`` and ``<!-- END ... -->``
markers in the page (``docs/doc_blocks.py``); the prose around them is hand-written. The blocks,
the linearised steady tow at 1, 1.5, 2 and 3 m/s, trimmed (planes held) and passive, as
``benchmarks/studies/towfish_low_speed.py`` measures it (``towfish_two_stage.diagnosis``):

- ``before``: without the pigtail's lumped normal drag (``pigtail.normal_drag = 0``, the model
  before issue 24's fix): the two least stable eigenvalues (an unstable one in bold), the chord
  to the depressor and the pull on the nose;
- ``after``: the default model (the lumped pigtail drag): the three least stable eigenvalues.

Not generated: the page's force shares, power and coefficient-sensitivity tables (the study's
full run, about 4 min). Numbers are rounded (eigenvalues to 1e-4 1/s, the chord to 0.1 m, the pull
to 0.1 N) so that round-off of another CPU or BLAS does not change them. The slow test
``tests/repo/test_docs.py::test_towfish_low_speed_page_is_current`` runs ``--check``'s comparison.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

import numpy as np  # noqa: E402

from towjax.systems.towfish_two_stage import build  # noqa: E402
from towjax.systems.towfish_two_stage import diagnosis as dg  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_blocks  # noqa: E402
from doc_blocks import BlockPage  # noqa: E402

PAGE = Path(__file__).resolve().parent / "towfish_low_speed.md"
SPEEDS = (1.0, 1.5, 2.0, 3.0)
TOWS = {"trimmed": "planes", "passive": "attitude"}  # the page's name -> diagnosis' free set


def _c(z: complex) -> str:
    """An eigenvalue (a pair once, upper half) to 1e-4 as the page writes it."""
    real, im = f"{round(z.real, 4):+.4f}", abs(round(z.imag, 4))
    return real if im == 0.0 else f"{real} +- {im:.4f}i"


def _table(pigtail: dict, n_modes: int) -> str:
    heads = ["least stable", "next", "third"][:n_modes]
    rows = ["| speed | tow | " + " | ".join(heads) + " | chord (x, z) | pull |", "|---" * (n_modes + 4) + "|"]
    for U in SPEEDS:
        for tow, free in TOWS.items():
            cfg = build.merged({"tow": {"speed_mps": U}, "controller": {"feedback": free == "planes"},
                                "pigtail": pigtail})  # fmt: skip
            system = build.parameters(cfg)
            lin = dg.linearise(system, free)
            ev = [complex(z) for z in lin.eigenvalues if z.imag >= -1e-12][:n_modes]
            cells = [_c(z) for z in ev]
            if ev[0].real > 0:
                cells[0] = f"**{cells[0]}**"
            y = lin.state
            d = np.asarray(y["depressor"]["position"]) - np.asarray(y["fish"]["position"])
            pull = float(system.outputs(0.0, y)["pigtail_tension"])
            rows.append(f"| {U:g} m/s | {tow} | " + " | ".join(cells) + f" | ({d[0]:.1f}, {d[2]:.1f}) | {pull:.1f} |")
    return "\n".join(rows) + "\n"


def block_before() -> str:
    return _table({"normal_drag": 0.0}, 2)


def block_after() -> str:
    return _table({}, 3)


BLOCKS: dict[str, Callable[[], str]] = {
    "before": block_before,
    "after": block_after,
}
PAGE_BLOCKS = BlockPage(PAGE, "make_towfish_tables", BLOCKS)


def main(argv: list[str] | None = None) -> int:
    return doc_blocks.main(PAGE_BLOCKS, argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
