"""Speed of the engine rows against an earlier commit, measured in one run (issue 10).

    python benchmarks/tools/commit_compare.py [--old 503b553] [--rounds 3] [--window 30] [--out DIR]

The suite's engine rows are the sweep engine's fixed-step path (RK4 ``lax.scan``, case axis
last) at B = 1,000 in float64 and float32, on one device and split over two host devices with
``shard_map`` (as ``sweep.execute`` runs a chunk). This script times exactly those rows for two
source trees: the working tree and ``--old`` (checked out with ``git worktree add --detach`` in a
temporary folder, removed afterwards). Every measurement runs in a fresh subprocess whose
``sys.path`` starts at that tree (its ``towjax`` and its own ``benchmarks/suite.py`` and
``jax_paths.py``, so each commit runs its own engine with its own batch builder), and the two
trees alternate, round after round, so that load drifts on the machine fall on both alike. The
reported figure of a row is the best of its rounds (each round the best of three calls), in us
per simulated case-second, and the ratio new / old.

Writes DIR/commit_compare.json and DIR/commit_compare.md (default DIR = benchmarks/results).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
BENCH = HERE.parent  # benchmarks/: report.py
sys.path.insert(0, str(BENCH))
ROOT = BENCH.parent

import report  # noqa: E402

BATCH = 1000
DTYPES = ("float64", "float32")

WORKER = r"""
import json, os, sys, time
tree, mode, window, batch = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4])
sys.path[:0] = [tree, os.path.join(tree, "benchmarks")]
import numpy as np
import jax
import suite  # the tree's own suite: batch builder, dt, x64 on
import jax_paths as jp
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

import towjax
assert os.path.realpath(os.path.dirname(towjax.__file__)).startswith(os.path.realpath(tree)), towjax.__file__
dt = 1.0 / 7.0  # the suite's RK4 step (results/suite.md: dt = 0.1429 s)
base, S, Y = suite.towjax_batch(suite.lengths(batch), t_end=window)
out = []
for dname in ("float64", "float32"):
    dtype = np.dtype(dname).type
    with jax.enable_x64(dtype == np.float64):
        s, y = jp.cast_tree(S, dtype), jp.cast_tree(Y, dtype)
        ws = np.asarray(base.window_start, dtype=dtype)
        if mode == "two-devices":
            mesh = Mesh(np.array(jax.devices()), ("cases",))
            sh = NamedSharding(mesh, P("cases"))
            s, y = jax.device_put(s, sh), jax.device_put(y, sh)
            fn = jax.shard_map(lambda a, b: jp.rk4_batch(a, b, ws, t_end=window, dt=dt), mesh=mesh,
                               in_specs=(P("cases"), P("cases")), out_specs=P("cases"))
        else:
            fn = lambda a, b: jp.rk4_batch(a, b, ws, t_end=window, dt=dt)
        t0 = time.perf_counter()
        comp = jax.jit(fn).lower(s, y).compile()
        tc = time.perf_counter() - t0
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            res = jax.block_until_ready(comp(s, y))
            best = min(best, time.perf_counter() - t0)
        # channels only: a metric such as a period may be NaN in a short window
        finite = all(bool(np.all(np.isfinite(np.asarray(v)))) for v in jax.tree.leaves(res[0]))
        out.append({"dtype": dname, "run_s": best, "compile_s": tc, "finite": finite,
                    "us_per_case_second": 1e6 * best / (batch * window), "devices": len(jax.devices())})
print("RESULT" + json.dumps(out))
"""


def git(*args: str, cwd: Path = ROOT) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout.strip()


def measure(tree: Path, mode: str, window: float) -> list[dict]:
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    flags = env.get("XLA_FLAGS", "")
    if mode == "two-devices":
        flags = (flags + " --xla_force_host_platform_device_count=2").strip()
    env["XLA_FLAGS"] = flags
    cmd = [sys.executable, "-c", WORKER, str(tree), mode, str(window), str(BATCH)]
    p = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"worker failed in {tree} ({mode}):\n{p.stderr[-3000:]}")
    line = next(ln for ln in p.stdout.splitlines() if ln.startswith("RESULT"))
    return json.loads(line[len("RESULT"):])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", default="503b553", help="the commit to compare against (default: before issue 10)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--window", type=float, default=30.0, help="simulated seconds per case (exact per step)")
    ap.add_argument("--out", type=Path, default=BENCH / "results")
    args = ap.parse_args()
    new_rev = git("rev-parse", "--short", "HEAD") + ("+dirty" if git("status", "--porcelain", "--", "towjax") else "")
    old_rev = git("rev-parse", "--short", args.old)
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="towjax-old-") as tmp:
        old_tree = Path(tmp) / "tree"
        git("worktree", "add", "--detach", str(old_tree), args.old)
        try:
            trees = {"old": old_tree, "new": ROOT}
            runs: dict[tuple[str, str, str], list[float]] = {}
            for r in range(args.rounds):
                for mode in ("one-device", "two-devices"):
                    order = ("old", "new") if r % 2 == 0 else ("new", "old")
                    for which in order:
                        for row in measure(trees[which], mode, args.window):
                            if not row["finite"]:
                                raise AssertionError(f"{which} {mode} {row['dtype']}: non-finite outputs")
                            runs.setdefault((mode, row["dtype"], which), []).append(row["us_per_case_second"])
                        print(f"round {r + 1} {mode} {which}: done", file=sys.stderr, flush=True)
        finally:
            git("worktree", "remove", "--force", str(old_tree))
    rows = []
    for mode in ("one-device", "two-devices"):
        for d in DTYPES:
            old, new = min(runs[(mode, d, "old")]), min(runs[(mode, d, "new")])
            rows.append({"config": mode, "dtype": d, "batch": BATCH, "old_us_per_case_s": old,
                         "new_us_per_case_s": new, "ratio_new_over_old": new / old,
                         "within_5_percent": new / old <= 1.05,
                         "old_rounds": runs[(mode, d, "old")], "new_rounds": runs[(mode, d, "new")]})  # fmt: skip
    meta = {
        "command": "python benchmarks/" + " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "machine": f"{os.cpu_count()} CPU cores ({platform.processor() or platform.machine()})",
        "load_average_at_start": load0, "old": old_rev, "new": new_rev, "window_s": args.window,
        "rounds": args.rounds, "finished_at": time.time(),
    }  # fmt: skip
    lines = [
        f"Measured with `{meta['command']}` on {meta['machine']}, {meta['date']}, load average at start "
        f"{', '.join(f'{x:.1f}' for x in load0)}: {new_rev} against {old_rev}, B = {BATCH}, {args.window:g} s "
        f"simulated per case at dt = 1/7 s, best of {args.rounds} alternating rounds.",
        "",
        "| engine row | dtype | old [us/case-s] | new [us/case-s] | new / old | within 5 % |",
        "|---|---|---:|---:|---:|---|",
    ]
    for row in rows:
        lines.append(f"| fixed step, case axis last, {row['config']} | {row['dtype']} | "
                     f"{row['old_us_per_case_s']:.3g} | {row['new_us_per_case_s']:.3g} | "
                     f"{row['ratio_new_over_old']:.3f} | {'yes' if row['within_5_percent'] else 'NO'} |")  # fmt: skip
    report.write_report(args.out, "commit_compare", {"meta": meta, "rows": rows}, lines)
    return 0 if all(r["within_5_percent"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
