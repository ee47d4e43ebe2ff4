"""Speed of one registered system's default case against an earlier commit, in one run.

    python benchmarks/tools/commit_compare_system.py --system towfish_two_stage --old 0cdd952^ \
        [--batch 64] [--t-end 60] [--rounds 3] [--out DIR]

``commit_compare.py`` times the seed 000 engine rows; this script times any system through the
public API both trees share: the system's default configuration as ``towjax simulate`` builds it
(``towjax.cli.build_scenario``, ``simulation.t_end_s`` = ``--t-end``; a metrics window starting
after it moved to 0), the cases of seeds 0..3 tiled to ``--batch``, run by the engine's batched
call ``towjax.analysis.run.simulate_and_measure_batch`` (compile apart, best of three calls).
The old tree is checked out with ``git worktree add --detach`` in a temporary folder (removed
afterwards); each measurement runs in a fresh subprocess whose ``sys.path`` starts at its tree;
the trees alternate round after round so that load drifts fall on both alike; every measurement
carries its load record (``load_monitor``). The metrics of both trees are compared (max relative
difference): a refactor should change the speed, not the results.

Writes DIR/commit_compare_<system>.json and .md (default DIR = benchmarks/results).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
BENCH = HERE.parent  # benchmarks/: report.py, load_monitor.py, results/
sys.path.insert(0, str(BENCH))

import report  # noqa: E402

ROOT = BENCH.parent

WORKER = r"""
import json, sys, time
tree, bench, system, batch, t_end = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), float(sys.argv[5])
sys.path[:0] = [tree, bench]
import jax
jax.config.update("jax_enable_x64", True)
import numpy as np
import load_monitor as lm
from towjax.cli import build_scenario
from towjax.core import registry
from towjax.analysis.run import simulate_and_measure_batch
entry = registry.get(system)
over = [f"simulation.t_end_s={t_end}"]
defaults = entry.configuration.defaults if hasattr(entry, "configuration") else entry.default_config  # before issue 27
ws = defaults.get("metrics", {}).get("window_start_s")
if ws is not None and float(ws) >= t_end:
    over.append("metrics.window_start_s=0.0")
cases = [build_scenario({"system": system}, over, seed)[1] for seed in range(min(batch, 4))]
idx = [i % len(cases) for i in range(batch)]
stack = lambda *xs: np.stack([np.asarray(xs[i]) for i in idx])
S = jax.tree.map(stack, *[c.system for c in cases])
Y = jax.tree.map(stack, *[c.initial_state for c in cases])
w = np.asarray(cases[0].window_start, dtype=float)
mon = lm.Monitor()
t0 = time.perf_counter()
comp = simulate_and_measure_batch.lower(S, Y, w, cases[0].options).compile()
compile_s = time.perf_counter() - t0
best = float("inf")
for _ in range(3):
    t0 = time.perf_counter()
    traj, metrics = jax.block_until_ready(comp(S, Y, w))
    best = min(best, time.perf_counter() - t0)
load = mon.stop()
m = {k: np.asarray(v).tolist() for k, v in metrics.items()}
print("RESULT" + json.dumps({"run_s": best, "compile_s": compile_s, "us_per_case_second": 1e6 * best / (batch * t_end),
                             "ok": int(np.sum(np.asarray(traj.status) == 0)), "metrics": m, "load": load}))
"""


def _run(tree: str, args: argparse.Namespace) -> dict:
    cmd = [sys.executable, "-c", WORKER, tree, str(BENCH), args.system, str(args.batch), str(args.t_end)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    if p.returncode != 0:
        raise RuntimeError(f"worker failed in {tree}:\n{p.stderr[-3000:]}")
    return json.loads(next(ln for ln in p.stdout.splitlines() if ln.startswith("RESULT"))[len("RESULT") :])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--system", required=True)
    ap.add_argument("--old", required=True, help="the earlier commit (any git revision)")
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--t-end", type=float, default=60.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", default=str(BENCH / "results"))
    a = ap.parse_args(argv)
    old_rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", a.old], capture_output=True,
                             text=True, check=True).stdout.strip()  # fmt: skip
    new_rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, check=True).stdout.strip()  # fmt: skip
    dirty = bool(subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "towjax"], capture_output=True,
                                text=True).stdout.strip())  # fmt: skip
    runs: dict[str, list[dict]] = {"new": [], "old": []}
    with tempfile.TemporaryDirectory() as tmp:
        old_tree = str(Path(tmp) / "old")
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", old_tree, old_rev], check=True,
                       capture_output=True)  # fmt: skip
        try:
            for rnd in range(a.rounds):
                for label, tree in (("new", str(ROOT)), ("old", old_tree)):
                    r = _run(tree, a)
                    runs[label].append(r)
                    print(f"round {rnd} {label}: {r['us_per_case_second']:.1f} us/case-s", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", old_tree], capture_output=True)
    best = {k: min(r["us_per_case_second"] for r in v) for k, v in runs.items()}
    mn, mo = runs["new"][0]["metrics"], runs["old"][0]["metrics"]
    diff = 0.0
    for k in sorted(set(mn) & set(mo)):
        x, y = _finite(mn[k]), _finite(mo[k])
        if x and y and len(x) == len(y):
            scale = max(max(abs(v) for v in y), 1e-300)
            diff = max(diff, max(abs(p - q) for p, q in zip(x, y, strict=True)) / scale)
    contended = any(r["load"].get("contended") for v in runs.values() for r in v)
    res = {"system": a.system, "batch": a.batch, "t_end_s": a.t_end, "rounds": a.rounds, "new": new_rev,
           "new_tree_dirty": dirty, "old": old_rev, "best_us_per_case_second": best, "new_over_old_time":
           best["new"] / best["old"], "metrics_max_rel_difference": diff, "contended": contended,
           "runs": {k: [_without_metrics(r) for r in v] for k, v in runs.items()}}  # fmt: skip
    tag = f"{new_rev}{' + working tree' if dirty else ''}"
    md = [f"`python benchmarks/tools/commit_compare_system.py --system {a.system} --old {a.old} --batch {a.batch} "
          f"--t-end {a.t_end:g} --rounds {a.rounds}`:", "",
          "| tree | best us/case-s | compile [s] | ok |", "|---|---|---|---|",
          f"| {tag} | {best['new']:.1f} | {runs['new'][0]['compile_s']:.1f} | {runs['new'][0]['ok']}/{a.batch} |",
          f"| {old_rev} | {best['old']:.1f} | {runs['old'][0]['compile_s']:.1f} | {runs['old'][0]['ok']}/{a.batch} |",
          "", f"new / old time: {best['new'] / best['old']:.3f}; metrics max relative difference {diff:.2e}; "
          f"contended: {contended}"]  # fmt: skip
    report.write_report(a.out, f"commit_compare_{a.system}", res, md)
    return 0


def _without_metrics(r: dict) -> dict:
    return {k: v for k, v in r.items() if k != "metrics"}


def _finite(v) -> list[float]:
    vals = v if isinstance(v, list) else [v]
    return [float(x) for x in vals if x is not None and x == x and abs(x) != float("inf")]


if __name__ == "__main__":
    sys.exit(main())
