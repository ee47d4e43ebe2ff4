"""Every shipped sweep file's metrics, before and after a refactor, compared bit for bit (issue 27).

    python benchmarks/tools/sweep_files_compare.py OLD_REV [NEW_REV] [--cases 2] [--t-end 120] [--out DIR]

For each ``sweeps/*.toml`` this builds the sweep's case table (``towjax.sweep.cases.build_table``)
in both source trees (``git worktree add --detach`` of each revision; NEW_REV default HEAD), takes
``--cases`` cases of the design's first structural group (its first and last cases, spread), caps
their run at ``--t-end`` seconds (the metric window start at half of that, so each metric sees
samples; the same cap on both sides), builds them with the system's own batch builder
(``Configuration.build_many``) and runs them as one batch (``analysis.run.simulate_and_measure_batch``,
the engine's path). Each tree runs in its own subprocess with its own ``towjax``; the metrics are
written with ``float.hex`` and compared exactly. The sweep's analysis (stability, tune) is not
run: the simulation and its metrics are.

Writes DIR/sweep_files_compare.json (default DIR = benchmarks/results) and prints one line per
file and a verdict; exits 1 on any difference.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
BENCH = HERE.parent
ROOT = BENCH.parent

WORKER = r"""
import json, os, sys, copy
tree, n_cases, t_end = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
sys.path[:0] = [tree]
import jax
jax.config.update("jax_enable_x64", True)
import numpy as np
import towjax
assert os.path.realpath(os.path.dirname(towjax.__file__)).startswith(os.path.realpath(tree)), towjax.__file__
from towjax.core import registry
from towjax.sweep import spec as sweep_spec
from towjax.sweep.cases import build_table
from towjax.analysis.run import simulate_and_measure_batch

out = {}
for path in sorted(sys.argv[4:]):
    name = os.path.basename(path)
    try:
        spec = sweep_spec.load(path)
        table = build_table(spec)
        first = table.frame["group"].iloc[0]
        idx = np.flatnonzero(table.frame["group"].to_numpy() == first)
        pick = sorted(set(int(i) for i in np.linspace(0, len(idx) - 1, min(n_cases, len(idx))).round()))
        configs, seeds = [], []
        for k in pick:
            cfg = copy.deepcopy(table.configs[idx[k]])
            sim = cfg["simulation"]
            end = min(float(sim["t_end_s"]), t_end)
            save = float(sim["save_dt_s"])
            end = max(save, round(end / save) * save)
            sim["t_end_s"] = end
            if "metrics" in cfg and "window_start_s" in cfg["metrics"]:
                cfg["metrics"]["window_start_s"] = min(float(cfg["metrics"]["window_start_s"]), 0.5 * end)
            configs.append(cfg)
            seeds.append(int(table.frame["seed"].iloc[idx[k]]))
        entry = registry.get(spec.system)
        # SystemEntry.configuration from issue 27's split on; the entry itself before it (older trees)
        built = getattr(entry, "configuration", entry).build_many(configs, seeds)
        bad = [str(b) for b in built if isinstance(b, Exception)]
        if bad:
            out[name] = {"error": bad[0][:300]}
            continue
        stack = lambda *x: np.stack([np.asarray(v) for v in x])
        systems = jax.tree.map(stack, *[c.system for c in built])
        y0s = jax.tree.map(stack, *[c.initial_state for c in built])
        trajs, metrics = simulate_and_measure_batch(systems, y0s, built[0].window_start, built[0].options)
        rec = {"cases": [int(idx[k]) for k in pick], "status": np.asarray(trajs.status).tolist()}
        for key, val in sorted(metrics.items()):
            rec[key] = [float(v).hex() for v in np.asarray(val, dtype=float).ravel()]
        out[name] = rec
    except Exception as exc:  # reported per file, compared like any other record
        out[name] = {"error": f"{type(exc).__name__}: {str(exc)[:300]}"}
print("RESULT" + json.dumps(out))
"""


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True, text=True).stdout.strip()


def run_tree(tree: Path, files: list[str], n_cases: int, t_end: float) -> dict:
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    env["TOWJAX_COMPILATION_CACHE"] = "off"
    paths = [str(tree / "sweeps" / f) for f in files]
    p = subprocess.run([sys.executable, "-c", WORKER, str(tree), str(n_cases), str(t_end), *paths], cwd=tree,
                       env=env, capture_output=True, text=True)  # fmt: skip
    line = next((ln for ln in p.stdout.splitlines() if ln.startswith("RESULT")), None)
    if line is None:
        raise SystemExit(f"worker failed in {tree}:\n{p.stderr[-3000:]}")
    return json.loads(line[len("RESULT") :])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new", nargs="?", default="HEAD")
    ap.add_argument("--cases", type=int, default=2)
    ap.add_argument("--t-end", type=float, default=120.0)
    ap.add_argument("--out", default=str(BENCH / "results"))
    ap.add_argument("--only", nargs="*", default=None, help="sweep file names (default: every sweeps/*.toml)")
    args = ap.parse_args()
    files = args.only or sorted(p.name for p in (ROOT / "sweeps").glob("*.toml"))
    tmp = Path(tempfile.mkdtemp(prefix="towjax-sweepcmp-"))
    trees = {}
    try:
        for label, rev in (("old", args.old), ("new", args.new)):
            trees[label] = tmp / label
            git("worktree", "add", "--detach", str(trees[label]), rev)
        results = {label: run_tree(tree, files, args.cases, args.t_end) for label, tree in trees.items()}
    finally:
        for tree in trees.values():
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, capture_output=True)
    differ = []
    for f in files:
        a, b = results["old"].get(f), results["new"].get(f)
        same = a == b
        n_metrics = len([k for k in (a or {}) if k not in ("cases", "status")])
        note = a.get("error", "") if isinstance(a, dict) else ""
        print(f"{f:45s} {'equal' if same else 'DIFFERENT'}  ({n_metrics} metrics{'; ' + note if note else ''})")
        if not same:
            differ.append(f)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep_files_compare.json").write_text(json.dumps(
        {"old": args.old, "new": git("rev-parse", "--short", args.new), "cases": args.cases, "t_end_s": args.t_end,
         "differ": differ, "results": results}, indent=1))  # fmt: skip
    print(f"sweep files: {len(files) - len(differ)} of {len(files)} bitwise equal ({args.old} vs {args.new})")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
