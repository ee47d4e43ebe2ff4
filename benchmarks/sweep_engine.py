# ruff: noqa: E402, E501, F841  (a measurement script: imports after argument parsing set XLA flags)
"""Sweep-engine throughput and overhead against a bare jitted vmapped call on the same cases.

    python benchmarks/sweep_engine.py --n 1000 --t-end 650 [--workers 2] [--chunk 64] [--bare] --out r.json

Engine: run_sweep in-process (or on a local Dask cluster of --workers processes) from a cold
start (its compile time is reported separately by the engine). Bare (--bare, in-process only):
the same cases built with scenario.build_case, stacked and padded into the same chunks, and
simulate_and_measure_batch called once per chunk after a warm-up call (compile excluded).
"""

import argparse
import json
import os
import shutil
import tempfile
import time

ap = argparse.ArgumentParser()
ap.add_argument("--n", type=int, default=128)
ap.add_argument("--t-end", type=float, default=650.0)
ap.add_argument("--chunk", type=int, default=64)
ap.add_argument("--workers", type=int, default=0)
ap.add_argument("--bare", action="store_true")
ap.add_argument("--out", default=None)
args = ap.parse_args()

import jax
import numpy as np
from designs import headline_text

from towjax.analysis.run import simulate_and_measure_batch
from towjax.sweep import parse, run_sweep
from towjax.sweep.cases import build_table, plan_chunks
from towjax.systems.tug_towline_barge.scenario import build_case

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

# the headline sweep's Sobol design (sweeps/random_10000.toml) cut to --n cases of --t-end s in
# chunks of --chunk, on the system's default adaptive solver
TEXT = headline_text(n=args.n, chunk=args.chunk, t_end_s=args.t_end, solver="", name="bench")


def load():
    return os.getloadavg()


def main():
    out = {"n": args.n, "t_end_s": args.t_end, "chunk": args.chunk, "workers": args.workers, "cpus": os.cpu_count()}
    t = time.perf_counter()
    spec = parse(TEXT)
    out["validate_s"] = time.perf_counter() - t
    tmp = tempfile.mkdtemp()
    out["load_before"] = load()
    t = time.perf_counter()
    s = run_sweep(spec, os.path.join(tmp, "engine"), progress=False, workers=args.workers or None)
    wall = time.perf_counter() - t
    out["load_after_engine"] = load()
    compile_total = sum(sum(v) for v in s.compile_s.values())
    out["engine"] = {
        "wall_s": wall,
        "compile_s": s.compile_s,
        "build_s_sum": s.build_s,
        "run_s_sum": s.run_s,
        "write_s": s.write_s,
        "status_counts": s.status_counts,
        "cases_per_s_incl_compile": args.n / wall,
        "cases_per_s_excl_compile": args.n
        / (
            wall
            - (compile_total if not args.workers else max(sum(v) for v in s.compile_s.values()) if s.compile_s else 0)
        ),
    }
    shutil.rmtree(tmp, ignore_errors=True)
    if args.bare:
        table = build_table(spec)
        chunks = plan_chunks(table, spec.chunk_size)
        t = time.perf_counter()
        cases = [build_case(c) for c in table.configs]
        build = time.perf_counter() - t
        t = time.perf_counter()
        batches = []
        for ch in chunks:
            cs = [cases[i] for i in ch.case_indices]
            cs += [cs[-1]] * (ch.shape - len(cs))
            batches.append(
                (
                    jax.tree.map(lambda *x: np.stack(x), *[c.system for c in cs]),
                    jax.tree.map(lambda *x: np.stack(x), *[c.initial_state for c in cs]),
                )
            )
        stack = time.perf_counter() - t
        c0 = cases[0]
        t = time.perf_counter()
        jax.block_until_ready(simulate_and_measure_batch(*batches[0], c0.window_start, c0.options))
        first = time.perf_counter() - t
        t = time.perf_counter()
        for sy, yy in batches:
            jax.block_until_ready(simulate_and_measure_batch(sy, yy, c0.window_start, c0.options))
        run = time.perf_counter() - t
        out["load_after_bare"] = load()
        e = out["engine"]
        e_warm = wall - compile_total
        out["bare"] = {
            "build_s": build,
            "stack_s": stack,
            "first_call_s": first,
            "run_s": run,
            "cases_per_s": args.n / run,
        }
        out["overhead"] = {
            "engine_minus_compile_over_bare_run": e_warm / run - 1,
            "engine_minus_compile_over_bare_build_stack_run": e_warm / (run + build + stack) - 1,
        }
    print(json.dumps(out, indent=1, default=str))
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(json.dumps(out, indent=1, default=str))


if __name__ == "__main__":
    main()
