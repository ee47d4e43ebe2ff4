"""The sweep tables of docs/towfish_two_stage.md, from the current code (issue 29: docs that regenerate).

    python docs/make_towfish_two_stage_tables.py            # rewrite the page's generated blocks
    python docs/make_towfish_two_stage_tables.py --check    # exit 1 (and say which) if a block is stale

Each block sits between ``<!-- BEGIN make_towfish_two_stage_tables: NAME -->`` and ``<!-- END ... -->``
markers in the page (``docs/doc_blocks.py``); the prose around them is hand-written. The blocks,
each run through the sweep engine from the sweep file the page names:

- ``fig14``: pitch excursions beyond 0.5 deg per 100 s by sea state and speed, mean (min-max) over
  20 seeds, then the largest |pitch| / |roll| over the seeds (``sweeps/towfish_fig14_excursions.toml``,
  240 cases);
- ``pigtail_length``: the cable law's pigtail 50-150 m at sea state 3 (``sweeps/towfish_pigtail_length.toml``,
  75 cases) and the default linear law's 50 m (the same sweep at ``pigtail.law = "linear"``,
  ``pigtail.length_m = 50``, 15 cases): mean pitch std / mean excursions per 100 s / the largest
  |pitch| over the 5 seeds.

- ``pigtail_trims``: the static trims on the pigtail's laws, the chord nose - depressor and its
  elevation (``benchmarks/studies/pigtail_trims.py``'s cells, loaded by path: the same function
  writes ``benchmarks/results/pigtail_trims.md``; 24 static solves, about 30 s).

Not generated: the towfish ensemble's tables (``benchmarks/studies/towfish_ensemble.py``, about
9 min with its tuning) and the benchmarks' timings. Numbers are rounded (2 significant digits for
rates below 10, angles to 0.01 or 0.001 deg) so that round-off of another CPU or BLAS does not
change them. The slow test ``tests/repo/test_docs.py::test_towfish_two_stage_page_is_current`` runs
``--check``'s comparison.
"""

from __future__ import annotations

import functools
import math
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from towjax.sweep import parse, read_cases, run_sweep  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_blocks  # noqa: E402
from doc_blocks import BlockPage  # noqa: E402

PAGE = Path(__file__).resolve().parent / "towfish_two_stage.md"
SWEEPS = doc_blocks.ROOT / "sweeps"
SPEEDS = (1.0, 2.0, 3.0)


@functools.cache
def _cases(sweep_file: str, *replace: tuple[str, str]) -> pd.DataFrame:
    """The cases table of ``sweeps/<sweep_file>`` (its text with each (old, new) of ``replace``
    substituted) run by the sweep engine into a temporary directory."""
    text = (SWEEPS / sweep_file).read_text(encoding="utf-8")
    for old, new in replace:
        if old not in text:
            raise RuntimeError(f"{sweep_file}: {old!r} not found")
        text = text.replace(old, new)
    with tempfile.TemporaryDirectory() as tmp:
        run_sweep(parse(text, source=sweep_file, base_dir=SWEEPS), tmp, progress=False)
        df = read_cases(tmp)
    bad = df[df["status"] != "ok"]
    if len(bad):
        raise RuntimeError(f"{sweep_file}: {len(bad)} cases failed ({', '.join(sorted(set(bad['status'])))})")
    return df


def _rate(x: float) -> str:
    """An excursion rate as the page writes it: 0, two significant digits below 10, else whole
    (a half up: a mean of whole counts over 20 seeds is often an exact half, 20.5 at sea state 5
    and 3 m/s, which Python's half-even rounding would write 20 and a round-off might flip)."""
    if x == 0.0:
        return "0"
    return f"{x:.2g}" if x < 1.0 else f"{x:.1f}" if x < 10.0 else f"{math.floor(x + 0.5 + 1e-9):d}"


def _at(df: pd.DataFrame, **where: float) -> pd.DataFrame:
    sel = np.ones(len(df), dtype=bool)
    for col, v in where.items():
        sel &= np.isclose(df[col].to_numpy(dtype=float), v)
    if not sel.any():
        raise RuntimeError(f"no case at {where}")
    return df[sel]


def block_fig14() -> str:
    df = _cases("towfish_fig14_excursions.toml")
    rows = ["| sea state | " + " | ".join(f"{u:g} m/s" for u in SPEEDS) + " |", "|---|---|---|---|"]
    for ss in sorted(set(df["waves_sea_state"])):
        cells = []
        for u in SPEEDS:
            c = _at(df, waves_sea_state=ss, tow_speed_mps=u)
            e = c["pitch_excursions_per_100s"].to_numpy(dtype=float)
            cells.append(f"{_rate(e.mean())} ({_rate(e.min())}-{_rate(e.max())}); "
                         f"{c['pitch_max_abs_deg'].max():.2f} / {c['roll_max_abs_deg'].max():.2f}")  # fmt: skip
        rows.append(f"| {ss:g} | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def block_pigtail_length() -> str:
    cable = _cases("towfish_pigtail_length.toml")
    linear = _cases("towfish_pigtail_length.toml", ('pigtail.law = "cable"', 'pigtail.law = "linear"'),
                    ("values = [50.0, 75.0, 100.0, 125.0, 150.0]", "values = [50.0]"))  # fmt: skip

    def cell(c: pd.DataFrame) -> str:
        e = c["pitch_excursions_per_100s"].mean()
        rate = "0" if e == 0.0 else f"{e:.1f}"
        return f"{c['pitch_std_deg'].mean():.3f} / {rate} / {c['pitch_max_abs_deg'].max():.2f}"

    rows = ["| pigtail (cable law) | " + " | ".join(f"{u:g} m/s" for u in SPEEDS) + " |", "|---|---|---|---|"]
    for length in sorted(set(cable["pigtail_length_m"])):
        cells = [cell(_at(cable, pigtail_length_m=length, tow_speed_mps=u)) for u in SPEEDS]
        rows.append(f"| {length:g} m | " + " | ".join(cells) + " |")
    cells = [cell(_at(linear, tow_speed_mps=u)) for u in SPEEDS]
    rows.append("| 50 m, linear law (the default; 3cb70c0) | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def block_pigtail_trims() -> str:
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "pigtail_trims", doc_blocks.ROOT / "benchmarks" / "studies" / "pigtail_trims.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    rows = ["| pigtail | law | " + " | ".join(f"{u:g} m/s" for u in study.SPEEDS) + " |",
            "|---|---|" + "---|" * len(study.SPEEDS)]  # fmt: skip
    for length, law, model in study.ROWS:
        name = "elastic line, 10 elements" if model == "elastic" else law
        # a failed solve's residual (in the study's cell) is not a converged number: another CPU may move it
        cells = [study.trim(length, law, model, u) for u in study.SPEEDS]
        cells = ["no trim" if c.startswith("no trim") else c for c in cells]
        rows.append(f"| {length:g} m | {name} | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


BLOCKS: dict[str, Callable[[], str]] = {
    "fig14": block_fig14,
    "pigtail_length": block_pigtail_length,
    "pigtail_trims": block_pigtail_trims,
}
PAGE_BLOCKS = BlockPage(PAGE, "make_towfish_two_stage_tables", BLOCKS)


def main(argv: list[str] | None = None) -> int:
    return doc_blocks.main(PAGE_BLOCKS, argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
