"""The issue 12 benchmark at full size: 1,000 course changes in waves (seed 001), run by the sweep
engine as a user runs it, then summarised.

    towjax sweep sweeps/yoon_kim_beam_sea_design.toml -o results/yk_design --json > summary.json
    python benchmarks/studies/seed001_design.py results/yk_design --summary summary.json [--wall-s SECONDS]

The sweep (5 towline lengths x sea states 2, 3 x 5 wave headings x 20 seeds, a 45 deg port course
change at 300 s, 800 s per case; the fixed RK4 step of each length from its line's fastest mode,
so one compiled program per length) is the benchmark; this script reads its results directory
(the cases parquet parts) and the sweep's ``--json`` summary (wall and compile time) and writes a
markdown table per towline length and sea state: cases, status, the step, the peak line tension
(mean and largest over headings and seeds), the breaking-load exceedances, the tug's first
overshoot and peak roll. Writes ``benchmarks/results/seed001_design.{json,md}``.
"""

from __future__ import annotations

import argparse
import glob
import json
import sys
from pathlib import Path

import pandas as pd

BENCH = Path(__file__).resolve().parents[1]  # benchmarks/: report.py, results/
sys.path.insert(0, str(BENCH))

import report  # noqa: E402


def summarise(results_dir: str) -> tuple[pd.DataFrame, float]:
    """(one row per (towline length, sea state) of the sweep's cases table, the simulated
    case-seconds of all its cases)."""
    parts = sorted(glob.glob(str(Path(results_dir) / "cases" / "part-*.parquet")))
    if not parts:
        raise SystemExit(f"no cases/part-*.parquet under {results_dir}")
    df = pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True)
    g = df.groupby(["towline_length_m", "waves_sea_state"])
    return pd.DataFrame({
        "cases": g.size(),
        "ok": g["status"].apply(lambda s: int((s == "ok").sum())),
        "time_step_ms": g["time_step_s"].first() * 1e3,
        "tension_peak_mean_kN": g["tension_max_peak_kN"].mean(),
        "tension_peak_max_kN": g["tension_max_peak_kN"].max(),
        "breaking_load_exceeded": g["breaking_load_exceeded"].apply(lambda s: int(s.astype(bool).sum())),
        "overshoot1_mean_deg": g["overshoot1_deg"].mean(),
        "roll1_peak_max_deg": g["roll1_peak_deg"].max(),
    }).reset_index(), float(df["simulation_t_end_s"].sum())  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results_dir")
    ap.add_argument("--summary", default=None, help="the sweep's --json output (wall and compile time)")
    ap.add_argument("--wall-s", type=float, default=None, help="the sweep process's wall time [s], if measured")
    ap.add_argument("--out", default=str(BENCH / "results"))
    a = ap.parse_args()
    table, simulated = summarise(a.results_dir)
    summary = json.loads(Path(a.summary).read_text()) if a.summary else {}
    n = int(table["cases"].sum())
    lines = [f"`towjax sweep sweeps/yoon_kim_beam_sea_design.toml` ({n} cases, {simulated / n:g} s each), "
             "summarised by "
             "`python benchmarks/studies/seed001_design.py`:", ""]  # fmt: skip
    if summary:
        compiles = [t for v in summary.get("compile_s", {}).values() for t in v]
        wall = float(summary["wall_s"])
        lines += [f"Sweep wall {wall:,.0f} s" + (f" (the process {a.wall_s:,.0f} s)" if a.wall_s else "")
                  + f"; {len(compiles)} compiled programs, {min(compiles):.1f}-{max(compiles):.1f} s each "
                  f"({sum(compiles):.0f} s); run {summary['run_s']:,.0f} s; case building {summary['build_s']:,.0f} s "
                  f"(overlapping the runs); status {summary['status_counts']}; "
                  f"{simulated / wall:,.0f} simulated case-seconds per wall second; backend: {summary['backend']}.",
                  ""]  # fmt: skip
    cols = list(table.columns)
    lines += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, row in table.iterrows():
        lines.append("| " + " | ".join(f"{row[c]:.3g}" if isinstance(row[c], float) else str(row[c]) for c in cols)
                     + " |")  # fmt: skip
    record = {"summary": summary, "process_wall_s": a.wall_s, "table": table.to_dict(orient="records")}
    report.write_report(a.out, "seed001_design", record, lines)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
