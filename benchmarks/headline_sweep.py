"""The sweep users run, timed against earlier commits in one run (issue 32's guard).

    python benchmarks/headline_sweep.py [--old 503b553] [--also REV ...] [--cases 1000]
                                        [--rounds 2] [--out DIR] [--quick]

The README's headline sweep is ``towjax sweep sweeps/random_10000.toml`` (10,000 default cases of
650 s, fixed-step RK4). This script runs a cut of it (its first ``--cases`` Sobol points, the same
file with ``n`` changed) exactly as a user does, ``towjax sweep FILE -o DIR --quiet --json`` in a
fresh process, for the working tree and for each named commit (``--old``, default 503b553, the
commit before the propulsion readings; ``--also``, e.g. the commit before a change), each checked
out with ``git worktree add --detach`` in a temporary folder. Every process's ``sys.path`` starts
at its own tree. The trees alternate, round after round, so that load drifts on the machine fall
on all of them alike; a row's figure is the best of its rounds.

Per tree three runs a round:

- **cold**: compilation cache off (``TOWJAX_COMPILATION_CACHE=off``, as issue 32 measured): case
  building, compiling the group's program and running it;
- **first**: an empty cache, a new user's first run (towjax also exports its programs there);
- **warm**: the same command again with the cache the first run filled (towjax's own program
  cache and JAX's persistent cache; a commit without towjax's cache gets JAX's through
  ``JAX_COMPILATION_CACHE_DIR``).

The working tree runs two physics: its default reading (tow_7kn, B4-43, engine limit) and the
first reading (``propulsion.FIRST_READING``), the physics 503b553 has; the ratio that guards the
engine is first reading against 503b553 at the same physics, and the metrics of the two are
compared (max relative difference over the cases and metric columns). Each sweep's
``build_s``, ``compile_s``, ``run_s`` and ``wall_s`` come from its own ``--json`` summary.

Writes DIR/headline_sweep.json and DIR/headline_sweep.md (default DIR = benchmarks/results).
``--quick``: 100 cases, one round (a smoke run; its figures are not the headline's).
"""

from __future__ import annotations

import argparse
import datetime
import glob
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from designs import headline_text
from load_monitor import Monitor
from report import write_report

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
# towjax's first propulsion as [base] keys of a sweep file (tug_towline_barge.propulsion.FIRST_READING)
FIRST_READING_BASE = 'propeller.open_water = "mmg_standard"\npropeller.calibration = "tug_alone_7kn"\n' + (
    "propeller.power_limit = false\n"
)

MODES = ("cold", "first", "warm")
CLI = "import sys; tree = sys.argv.pop(1); sys.path.insert(0, tree); import towjax.cli; towjax.cli.main()"


def git(*args: str, cwd: Path = ROOT) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout.strip()


def cut_file(folder: Path, cases: int, first_reading: bool) -> Path:
    """The headline sweep file with ``n = cases`` (and the first reading in [base] if asked)."""
    text = headline_text(n=cases, base=FIRST_READING_BASE if first_reading else "")
    path = folder / f"cut_{cases}{'_first' if first_reading else ''}.toml"
    path.write_text(text)
    return path


def run_sweep(tree: Path, sweep: Path, out: Path, cache: Path | None) -> dict:
    """One ``towjax sweep`` in a fresh process on ``tree``; its JSON summary plus process wall."""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    if cache is None:
        env["TOWJAX_COMPILATION_CACHE"] = "off"
        env.pop("JAX_COMPILATION_CACHE_DIR", None)
    else:
        env["TOWJAX_COMPILATION_CACHE"] = str(cache)
        env["JAX_COMPILATION_CACHE_DIR"] = str(cache / "jax")
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, "-c", CLI, str(tree), "sweep", str(sweep), "-o", str(out), "--quiet", "--json"]
    monitor = Monitor()  # the sweep's process is our child: its CPU is ours, not "other"
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    load = monitor.stop()
    if p.returncode != 0:
        raise RuntimeError(f"sweep failed in {tree} ({sweep.name}), exit {p.returncode}:\n{p.stderr[-3000:]}")
    summary = json.loads(p.stdout)
    if summary["status_counts"] != {"ok": summary["cases_run"]}:
        raise AssertionError(f"{tree} {sweep.name}: not every case ok: {summary['status_counts']}")
    return {
        "build_s": summary["build_s"],
        "compile_s": sum(sum(v) for v in summary["compile_s"].values()),
        "run_s": summary["run_s"],
        "wall_s": summary["wall_s"],
        "process_s": wall,
        "load": load,
    }


def metrics(folder: Path) -> pd.DataFrame:
    parts = sorted(glob.glob(str(folder / "cases" / "*.parquet")))
    return pd.concat([pd.read_parquet(p) for p in parts]).sort_values("case_index").reset_index(drop=True)


def max_relative_difference(a: pd.DataFrame, b: pd.DataFrame) -> dict:
    """Max |a - b| / |a| per float metric column both have (inputs excluded), and the share of
    cases equal bit for bit in every such column."""
    inputs = {"towline_length_over_L2", "tow_points_barge_over_L2", "tow_points_tug_over_L1", "autopilot_G1"}
    cols = [c for c in a.columns if c in b.columns and a[c].dtype.kind == "f" and c not in inputs]
    out, equal = {}, np.ones(len(a), bool)
    for c in cols:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        same = (x == y) | (np.isnan(x) & np.isnan(y))
        equal &= same
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(same, 0.0, np.abs(x - y) / np.abs(x))
        out[c] = float(np.nanmax(rel))
    return {"columns": out, "max": max(out.values()) if out else 0.0, "bitwise_equal_cases": float(equal.mean())}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", default="503b553", help="the commit the ratios are against (default: before issue 15)")
    ap.add_argument("--also", action="append", default=[], help="another commit to time in the same rounds")
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out", type=Path, default=HERE / "results")
    ap.add_argument("--quick", action="store_true", help="100 cases, one round (smoke)")
    args = ap.parse_args()
    if args.quick:
        args.cases, args.rounds = 100, 1
    dirty = "+dirty" if git("status", "--porcelain", "--", "towjax") else ""
    new_rev = git("rev-parse", "--short", "HEAD") + dirty
    load0 = os.getloadavg()
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="towjax-headline-") as tmp_name:
        tmp = Path(tmp_name)
        commits = {f"old {args.old}": args.old, **{f"commit {rev}": rev for rev in args.also}}
        trees: dict[str, Path] = {}
        for label, rev in commits.items():
            trees[label] = tmp / label.replace(" ", "_")
            git("worktree", "add", "--detach", str(trees[label]), rev)
        try:
            files = {False: cut_file(tmp, args.cases, False), True: cut_file(tmp, args.cases, True)}
            # (label, tree, first reading?)
            variants = [(label, tree, False) for label, tree in trees.items()]
            variants += [(f"new {new_rev}, default reading", ROOT, False),
                         (f"new {new_rev}, first reading", ROOT, True)]  # fmt: skip
            runs: dict[tuple[str, str], list[dict]] = {}
            for r in range(args.rounds):
                order = variants if r % 2 == 0 else variants[::-1]
                for label, tree, first in order:
                    cache = tmp / f"cache_{r}_{abs(hash(label))}"
                    out = tmp / "out" / label.replace(" ", "_").replace(",", "")
                    for mode in MODES:
                        rec = run_sweep(tree, files[first], out / mode, None if mode == "cold" else cache)
                        runs.setdefault((label, mode), []).append(rec)
                        print(f"round {r + 1} {label} {mode}: {rec}", file=sys.stderr, flush=True)
                    shutil.rmtree(cache, ignore_errors=True)
            old_label = f"old {args.old}"
            same_physics = max_relative_difference(
                metrics(tmp / "out" / old_label.replace(" ", "_") / "warm"),
                metrics(tmp / "out" / f"new {new_rev} first reading".replace(" ", "_") / "warm"),
            )
            against_also = {
                rev: max_relative_difference(
                    metrics(tmp / "out" / f"commit_{rev}" / "warm"),
                    metrics(tmp / "out" / f"new {new_rev} default reading".replace(" ", "_") / "warm"),
                )
                for rev in args.also
            }
        finally:
            for tree in trees.values():
                git("worktree", "remove", "--force", str(tree))
    timed = ("build_s", "compile_s", "run_s", "wall_s", "process_s")
    best = {k: {f: min(r[f] for r in v) for f in timed} for k, v in runs.items()}
    contended = {k: any(r["load"].get("contended") for r in v) for k, v in runs.items()}
    rows = []
    for label, _, _ in variants:
        for mode in MODES:
            b = best[(label, mode)]
            o = best[(f"old {args.old}", mode)]
            rows.append({"tree": label, "mode": mode, **b, "contended": contended[(label, mode)],
                         "run_ratio_to_old": b["run_s"] / o["run_s"],
                         "compile_ratio_to_old": b["compile_s"] / o["compile_s"] if o["compile_s"] > 0 else None,
                         "wall_ratio_to_old": b["wall_s"] / o["wall_s"]})  # fmt: skip
    record = {
        "command": "python benchmarks/" + " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "machine": f"{os.cpu_count()} CPU cores ({platform.processor() or platform.machine()})",
        "load_average_at_start": load0,
        "load_average_at_end": os.getloadavg(),
        "cases": args.cases,
        "rounds": args.rounds,
        "seconds": time.perf_counter() - t_start,
        "rows": rows,
        "rounds_raw": {f"{k[0]} / {k[1]}": v for k, v in runs.items()},
        "same_physics_vs_old": same_physics,
        "default_reading_vs_also": against_also,
    }
    lines = [
        f"# The headline sweep, {args.cases:,}-case cut of sweeps/random_10000.toml",
        "",
        f"`{record['command']}` ({record['date']}, {record['machine']}, load {load0[0]:.2f} at start, "
        f"{record['load_average_at_end'][0]:.2f} at end; best of {args.rounds} alternating rounds).",
        "",
        "| tree | cache | build [s] | compile [s] | run [s] | sweep wall [s] | run / old | compile / old | "
        "wall / old |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        cr = row["compile_ratio_to_old"]
        lines.append(
            f"| {row['tree']} | {row['mode']} | {row['build_s']:.1f} | {row['compile_s']:.1f} | {row['run_s']:.1f} | "
            f"{row['wall_s']:.1f} | {row['run_ratio_to_old']:.3f} | {'-' if cr is None else f'{cr:.3f}'} | "
            f"{row['wall_ratio_to_old']:.3f} |{' contended' if row['contended'] else ''}"
        )
    lines += [
        "",
        f"Same physics (first reading) against {args.old}: max relative metric difference "
        f"{same_physics['max']:.2e}, {100 * same_physics['bitwise_equal_cases']:.1f} % of cases equal bit for bit.",
    ]
    for rev, d in against_also.items():
        lines.append(
            f"Default reading against {rev}: max relative metric difference {d['max']:.2e}, "
            f"{100 * d['bitwise_equal_cases']:.1f} % of cases equal bit for bit."
        )
    write_report(args.out, "headline_sweep" + ("_quick" if args.quick else ""), record, lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
