"""XLA:CPU options against the engine's fixed-step RK4 (issue 17, "closer to the bound"): an
investigation, not a change of the engine.

    python benchmarks/archive/xla_flags.py [--batch 1000] [--window 10] [--rounds 2]

Each flag set runs in its own subprocess (XLA reads ``XLA_FLAGS`` once, at start-up): the suite's
engine path (``jax_paths.rk4_batch``: towjax's ``simulate_fixed_and_measure_batch``, float64, the
default scenario with l' spread over [1, 3], dt = 1/7 s) on one device, compile apart, best of 3
runs. The flag sets are run in interleaved rounds (A, B, C, A, B, C, ...) so that a change of the
machine's load hits all of them alike; every run carries its load record (``load_monitor``).
Outputs are compared with the default flags' (max |difference| over channels and metrics, relative
to the largest |value|): a flag is only worth keeping if it is bitwise equal or within round-off
AND faster in the same run. A flag XLA does not know makes the subprocess fail; that is reported.
Writes benchmarks/results/xla_flags.json and .md.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
BENCH = HERE.parent  # benchmarks/: the suite, its tools, results/
sys.path[:0] = [str(HERE), str(BENCH)]

import report  # noqa: E402
import variant_rounds  # noqa: E402

FLAG_SETS = {
    "default": "",
    "fast math": "--xla_cpu_enable_fast_math=true",
    "512-bit vectors preferred": "--xla_cpu_prefer_vector_width=512",
    "legacy fusion emitters": "--xla_cpu_use_fusion_emitters=false",
}
# ``--xla_cpu_use_thunk_runtime=false`` (the legacy runtime, which compiled a while loop into one
# function) was in this table; jax 0.10's XLA ignores it ("no longer supported", printed at start),
# so its row measured the default twice and was taken out. A flag XLA warns about is reported.


def worker(batch: int, window: float, out_npz: str) -> None:
    import jax
    import load_monitor as lm
    import numpy as np

    jax.config.update("jax_enable_x64", True)
    import suite

    base, S, Y = suite.towjax_batch(suite.lengths(batch), t_end=window)
    dt = 1.0 / 7.0
    t0 = time.perf_counter()
    exe = suite.jp.rk4_batch.lower(S, Y, base.window_start, t_end=window, dt=dt).compile()
    tc = time.perf_counter() - t0
    mon = lm.Monitor()
    run, (ch, m) = suite.timed(exe, S, Y, base.window_start, min_total=1.0, max_repeats=3)
    load = mon.stop()
    flat = {f"ch_{k}": np.asarray(v) for k, v in ch.items()} | {f"m_{k}": np.asarray(v) for k, v in m.items()}
    np.savez(out_npz, **flat)
    print("RESULT" + json.dumps({"compile_s": tc, "run_s": run, "us_per_case_second": 1e6 * run / (batch * window),
                                 "load": load}))  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    variant_rounds.add_arguments(ap, BENCH / "results")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        worker(a.batch, a.window, a.worker)
        return 0
    out_dir = Path(a.out)
    out_dir.mkdir(parents=True, exist_ok=True)

    def command(name: str, npz: Path) -> list[str]:
        return [sys.executable, __file__, "--worker", str(npz), "--batch", str(a.batch), "--window", str(a.window)]

    def env(name: str) -> dict[str, str]:
        return dict(os.environ, XLA_FLAGS=(os.environ.get("XLA_FLAGS", "") + " " + FLAG_SETS[name]).strip())

    def inspect(name: str, stderr: str, result: dict) -> None:
        if "no longer supported" in stderr:
            result["ignored_by_xla"] = True

    results = variant_rounds.run_rounds(list(FLAG_SETS), a.rounds, out_dir, "xla_flags", command, env, 900.0, inspect)
    for name, r in results.items():
        r["flags"] = FLAG_SETS[name]
    d = results["default"].get("best_us_per_case_second")
    L = [f"`python benchmarks/archive/xla_flags.py --batch {a.batch} --window {a.window:g} --rounds {a.rounds}` "
         f"(engine fixed-step RK4, float64, one device, dt 1/7 s):", "",
         "| flags | XLA_FLAGS | best us/case-s | vs default | bitwise equal | max rel. difference | contended |",
         "|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, r in results.items():
        if "error" in r and not r["runs"]:
            L.append(f"| {name} | `{r['flags']}` | failed: {r['error'].strip().splitlines()[-1][:100]} | | | | |")
            continue
        b = r.get("best_us_per_case_second")
        diff = r.get("max_rel_difference", float("nan"))
        name = name + (" (ignored by XLA)" if r.get("ignored_by_xla") else "")
        L.append(f"| {name} | `{r['flags']}` | {b:.1f} | {d / b if d else float('nan'):.3f} x | "
                 f"{r.get('bitwise_equal')} | {diff:.2e} | {r.get('contended')} |")  # fmt: skip
    report.write_report(out_dir, "xla_flags", results, L)
    return 0


if __name__ == "__main__":
    sys.exit(main())
