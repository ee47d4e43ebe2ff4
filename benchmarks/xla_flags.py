"""XLA:CPU options against the engine's fixed-step RK4 (issue 17, "closer to the bound"): an
investigation, not a change of the engine.

    python benchmarks/xla_flags.py [--batch 1000] [--window 10] [--rounds 2]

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
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
FLAG_SETS = {
    "default": "",
    "no thunk runtime (legacy XLA:CPU runtime)": "--xla_cpu_use_thunk_runtime=false",
    "fast math": "--xla_cpu_enable_fast_math=true",
}


def worker(batch: int, window: float, out_npz: str) -> None:
    sys.path.insert(0, str(HERE))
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
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--window", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out", default=str(HERE / "results"))
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        worker(a.batch, a.window, a.worker)
        return 0
    import numpy as np

    out_dir = Path(a.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict] = {name: {"flags": f, "runs": []} for name, f in FLAG_SETS.items()}
    for rnd in range(a.rounds):
        for name, flags in FLAG_SETS.items():
            env = dict(os.environ, XLA_FLAGS=(os.environ.get("XLA_FLAGS", "") + " " + flags).strip())
            npz = out_dir / f".xla_flags_{abs(hash(name))}.npz"
            cmd = [sys.executable, __file__, "--worker", str(npz), "--batch", str(a.batch), "--window", str(a.window)]
            p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
            if p.returncode != 0:
                results[name]["error"] = p.stderr[-1500:]
                continue
            line = next(ln for ln in p.stdout.splitlines() if ln.startswith("RESULT"))
            results[name]["runs"].append(json.loads(line[len("RESULT") :]))
            results[name]["npz"] = str(npz)
            print(f"round {rnd} {name}: {results[name]['runs'][-1]['us_per_case_second']:.1f} us/case-s", flush=True)
    ref = np.load(results["default"]["npz"]) if "npz" in results["default"] else None
    for r in results.values():
        if r["runs"]:
            r["best_us_per_case_second"] = min(x["us_per_case_second"] for x in r["runs"])
            r["contended"] = any(x["load"].get("contended") for x in r["runs"])
        if ref is not None and "npz" in r:
            got = np.load(r["npz"])
            r["bitwise_equal"] = all(np.array_equal(got[k], ref[k], equal_nan=True) for k in ref.files)
            r["max_rel_difference"] = max(
                float(np.nanmax(np.abs(got[k] - ref[k])) / max(np.nanmax(np.abs(ref[k])), 1e-300)) for k in ref.files
            )
        Path(r.pop("npz", "/nonexistent")).unlink(missing_ok=True)
    d = results["default"].get("best_us_per_case_second")
    L = [f"`python benchmarks/xla_flags.py --batch {a.batch} --window {a.window:g} --rounds {a.rounds}` "
         f"(engine fixed-step RK4, float64, one device, dt 1/7 s):", "",
         "| flags | XLA_FLAGS | best us/case-s | vs default | bitwise equal | max rel. difference | contended |",
         "|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, r in results.items():
        if "error" in r and not r["runs"]:
            L.append(f"| {name} | `{r['flags']}` | failed: {r['error'].strip().splitlines()[-1][:100]} | | | | |")
            continue
        b = r.get("best_us_per_case_second")
        diff = r.get("max_rel_difference", float("nan"))
        L.append(f"| {name} | `{r['flags']}` | {b:.1f} | {d / b if d else float('nan'):.3f} x | "
                 f"{r.get('bitwise_equal')} | {diff:.2e} | {r.get('contended')} |")  # fmt: skip
    (out_dir / "xla_flags.json").write_text(json.dumps(results, indent=1) + "\n")
    (out_dir / "xla_flags.md").write_text("\n".join(L) + "\n")
    print("\n".join(L))
    return 0


if __name__ == "__main__":
    sys.exit(main())
