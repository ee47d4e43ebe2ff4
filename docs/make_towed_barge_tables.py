"""The numbers of docs/towed_barge_waves.md, from the current code (issue 29: docs that regenerate).

    python docs/make_towed_barge_tables.py            # rewrite the generated blocks of docs/towed_barge_waves.md
    python docs/make_towed_barge_tables.py --check    # exit 1 (and say which) if a block is stale

Each block sits between ``<!-- BEGIN make_towed_barge_tables: NAME -->`` and ``<!-- END ... -->``
markers in the page (``docs/doc_blocks.py``); the prose around them is hand-written. The blocks:

- ``resistance``: seed 002's and seed 003's mean and max tension at 0.509-0.728 m/s under both
  calm-water resistances (constant X'uu, ITTC-1957), run through the sweep engine from the sweep
  files the page names (``sweeps/seed002_speed_resistance.toml``, 8 cases;
  ``sweeps/seed003_speed_resistance_ensemble.toml``, 96 cases: seed 003's 12 starts, mean [min,
  max] over them; about 2.5 min on 2 cores together).

Numbers are rounded (tensions to 1 mN, changes to 0.1 %, yaw to 0.1 deg) so that round-off of
another CPU or BLAS does not change them; a stale block means that the code's answer changed. The
slow test ``tests/repo/test_docs.py::test_towed_barge_page_is_current`` runs ``--check``'s comparison.
"""

from __future__ import annotations

import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from towjax.sweep import load, read_cases, run_sweep  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_blocks  # noqa: E402
from doc_blocks import BlockPage  # noqa: E402

PAGE = Path(__file__).resolve().parent / "towed_barge_waves.md"
SWEEPS = doc_blocks.ROOT / "sweeps"
SPEEDS = (0.509, 0.582, 0.655, 0.728)
RESISTANCES = ("constant", "ittc1957")


def _cases(sweep_file: str) -> pd.DataFrame:
    """The cases table of ``sweeps/<sweep_file>`` run by the sweep engine into a temporary directory."""
    with tempfile.TemporaryDirectory() as tmp:
        run_sweep(load(SWEEPS / sweep_file), tmp, progress=False)
        df = read_cases(tmp)
    bad = df[df["status"] != "ok"]
    if len(bad):
        raise RuntimeError(f"{sweep_file}: {len(bad)} cases failed ({', '.join(sorted(set(bad['status'])))})")
    return df


def _values(df: pd.DataFrame, resistance: str, speed: float, column: str) -> np.ndarray:
    sel = (df["barge_resistance"] == resistance) & np.isclose(df["tow_speed_mps"], speed)
    v = df.loc[sel, column].to_numpy(dtype=float)
    if v.size == 0:
        raise RuntimeError(f"no case at barge.resistance = {resistance!r}, tow.speed_mps = {speed}")
    return v


def _spread(v: np.ndarray) -> str:
    """Mean [min, max] to 1 mN, or the mean alone where the range rounds to one number."""
    lo, hi = f"{v.min():.3f}", f"{v.max():.3f}"
    return f"{v.mean():.3f}" if lo == hi else f"{v.mean():.3f} [{lo}, {hi}]"


def _change(means: list[float], i: int, bold: bool) -> str:
    text = f"{100 * (means[i] / means[0] - 1):+.1f} %"
    return f"**{text}** (CFD {'+24 %' if i == 3 else '+19.54 %'})" if bold else text


def block_resistance() -> str:
    s002 = _cases("seed002_speed_resistance.toml")
    s003 = _cases("seed003_speed_resistance_ensemble.toml")
    rows = [
        "| case, resistance | " + " | ".join(f"{u:.3f} m/s" for u in SPEEDS) + " | 0.509 -> 0.582 | 0.509 -> 0.728 |",
        "|---|---|---|---|---|---|---|",
    ]

    def row(label: str, df: pd.DataFrame, res: str, column: str, bold: int | None) -> str:
        vals = [_values(df, res, u, column) for u in SPEEDS]
        means = [float(v.mean()) for v in vals]
        cells = [f"{_spread(v)} N" for v in vals] + [_change(means, i, bold == i) for i in (1, 3)]
        return f"| {label}, {res} | " + " | ".join(cells) + " |"

    for res in RESISTANCES:
        rows.append(row("002 (1B), mean tension", s002, res, "tension_mean_N", None))
        rows.append(row("002 (1B), max tension", s002, res, "tension_max_N", 3))
    for res in RESISTANCES:
        rows.append(row("003 (2B, 25 deg), mean tension", s003, res, "tension_mean_N", 1))
    for res in RESISTANCES:
        rows.append(row("003 (2B, 25 deg), max tension", s003, res, "tension_max_N", None))
    yaw = [
        " / ".join(f"{_values(s003, res, u, 'yaw_amplitude_deg').mean():.1f}" for res in RESISTANCES) + " deg"
        for u in SPEEDS
    ]
    rows.append("| 003 (2B, 25 deg), yaw amplitude, constant / ittc1957 | " + " | ".join(yaw) + " | | |")
    return "\n".join(rows) + "\n"


BLOCKS: dict[str, Callable[[], str]] = {
    "resistance": block_resistance,
}
PAGE_BLOCKS = BlockPage(PAGE, "make_towed_barge_tables", BLOCKS)


def main(argv: list[str] | None = None) -> int:
    return doc_blocks.main(PAGE_BLOCKS, argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
