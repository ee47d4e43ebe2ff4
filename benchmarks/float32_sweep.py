# ruff: noqa: E402  (a measurement script: the CPU devices are set before JAX is imported)
"""float32 against float64 through the sweep engine (issue 31's float32 sweeps), in one process.

    python benchmarks/float32_sweep.py [--n 64] [--t-end 60] [--chunk 32] [--rounds 2] [--out benchmarks/results]

For each sweep below, the same cases run with ``[run] precision = "float64"`` and ``"float32"``
(rounds alternate f64, f32, f64, f32, ...; each program is compiled once per process, in the first
round), each into its own temporary results directory, as ``towjax sweep`` runs them (one CPU
device per core, every chunk split over them). Reported per sweep and precision: the best
round's run time (the engine's ``run_s``, summed over the chunks: compile, build and write
excluded) in us per case and simulated second; float32's ratio to float64; the first round's
compile time; the float32 agreement check's time (its own float64 and float32 runs of the sample,
compiles included) and its worst relative difference over the metrics; and the machine's load
(``load_monitor``), and the mean solver steps per case. Writes ``<out>/<stem>.json`` and ``.md``.

Sweeps (the tug-towline-barge system, the headline sweep's Sobol design, ``designs.headline_text``):

- ``rk4``: the fixed-step RK4 path (``simulation.solver = "rk4"``, dt 0.1 s, 30 nodes), the
  sweeps' fastest path;
- ``tsit5``: the default adaptive solver (rtol = atol = 1e-6, the scenario default).

The float32 runs use ``float32_rtol = --rtol`` (0.1), loose on purpose: this script measures the
speed whatever the agreement, and reports the check's worst relative difference and whether the
default tolerance (1e-3) would have refused the sweep.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--n", type=int, default=64, help="cases per sweep")
ap.add_argument("--t-end", type=float, default=60.0, help="simulated seconds per case")
ap.add_argument("--chunk", type=int, default=32, help="cases per chunk")
ap.add_argument("--rounds", type=int, default=2, help="alternating rounds of f64 and f32")
ap.add_argument("--solvers", default="rk4,tsit5", help="which sweeps (rk4, tsit5)")
ap.add_argument("--rtol", type=float, default=0.1,
                help="run.float32_rtol of the float32 runs: loose, so that the speed is measured whatever the "
                     "agreement; the table says whether the default (1e-3) would have refused")
ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
ap.add_argument("--stem", default="float32_sweep", help="name of the result files")
ap.add_argument("--systems", action="store_true",
                help="instead: the agreement check alone on each registered system's default case (20 s, one case)")
args = ap.parse_args()

sys.path.insert(0, str(Path(__file__).resolve().parent))
from towjax.devices import use_cpu_devices

n_devices = use_cpu_devices()

import towjax

towjax.enable_x64()
from designs import headline_text
from load_monitor import Monitor
from report import write_report

from towjax.sweep import parse, read_cases, run_sweep
from towjax.sweep.spec import DEFAULT_FLOAT32_RTOL

SOLVER = {
    "rk4": 'simulation.solver = "rk4"\nsimulation.dt0_s = 0.1',
    "tsit5": 'simulation.solver = "tsit5"',
}


def text(solver: str, precision: str) -> str:
    """The headline sweep's design (``designs.headline_text``) cut to --n cases of --t-end seconds
    in chunks of --chunk, with the solver and the precision set."""
    run = f'precision = "{precision}"' + (f"\nfloat32_check_cases = 4\nfloat32_rtol = {args.rtol!r}"
                                          if precision == "float32" else "")  # fmt: skip
    return headline_text(n=args.n, chunk=args.chunk, t_end_s=args.t_end, solver=SOLVER[solver],
                         name=f"float32-bench-{solver}", run=run)  # fmt: skip


def systems() -> None:
    """``--systems``: ``execute.float32_check`` on one 20 s default case of every registered system
    (does it trace and run in float32, and how far are its metrics from float64)."""
    from towjax.core import registry
    from towjax.sweep.cases import build_table, plan_chunks
    from towjax.sweep.execute import float32_check

    record: dict = {"t_end_s": 20.0, "cpu_devices": n_devices, "systems": {}}
    lines = ["The float32 agreement check on each registered system's default case (20 s, window from 1 s, one "
             "case; `python benchmarks/float32_sweep.py --systems`)", "",
             "| system | worst relative metric difference | check [s] (2 compiles) |", "|---|---|---|"]  # fmt: skip
    for name in registry.names():
        text = (f'system = "{name}"\n[base]\nsimulation.t_end_s = 20.0\nmetrics.window_start_s = 1.0\n[run]\n'
                'precision = "float32"\nfloat32_check_cases = 1\nfloat32_rtol = 0.5\n')  # fmt: skip
        spec = parse(text, source=f"{name}.toml")
        table = build_table(spec)
        rec = float32_check(spec, table, plan_chunks(table, spec.chunk_size))
        worst = max(rec["max_relative_difference"].items(), key=lambda kv: kv[1])
        record["systems"][name] = rec
        lines.append(f"| {name} | {worst[1]:.2g} ({worst[0]}) | {rec['check_s']:.0f} |")
        print(lines[-1], flush=True)
    write_report(args.out, args.stem, record, lines)


def main() -> None:
    record: dict = {"n": args.n, "float32_rtol": args.rtol, "t_end_s": args.t_end, "chunk": args.chunk,
                    "rounds": args.rounds,
                    "cpu_devices": n_devices, "cpus": os.cpu_count(), "sweeps": {}}  # fmt: skip
    tmp = Path(tempfile.mkdtemp(prefix="towjax-f32-"))
    try:
        for solver in args.solvers.split(","):
            rows: dict = {p: {"run_s": [], "compile_s": None, "status_counts": None} for p in ("float64", "float32")}
            monitor = Monitor()
            for r in range(args.rounds):
                for precision in ("float64", "float32"):
                    spec = parse(text(solver, precision), source=f"{solver}-{precision}.toml")
                    t = time.perf_counter()
                    s = run_sweep(spec, tmp / f"{solver}-{precision}-{r}", progress=False)
                    row = rows[precision]
                    row["run_s"].append(s.run_s)
                    row.setdefault("wall_s", []).append(time.perf_counter() - t)
                    row["status_counts"] = s.status_counts
                    row["mean_num_steps"] = float(read_cases(tmp / f"{solver}-{precision}-{r}")["num_steps"].mean())
                    if r == 0:
                        row["compile_s"] = sum(sum(v) for v in s.compile_s.values())
                        if s.float32_check is not None:  # the float32 programs compile in the check
                            row["compile_s"] += s.float32_check["compile_s"]["float32"]
                        if s.float32_check is not None:
                            row["check"] = s.float32_check
            rows["load"] = monitor.stop()
            for p in ("float64", "float32"):
                rows[p]["us_per_case_s"] = min(rows[p]["run_s"]) / (args.n * args.t_end) * 1e6
            rows["float32_over_float64_run"] = min(rows["float32"]["run_s"]) / min(rows["float64"]["run_s"])
            record["sweeps"][solver] = rows
            print(solver, rows, flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    lines = [
        f"float32 against float64 through the sweep engine: {args.n} cases x {args.t_end:g} s, chunk {args.chunk}, "
        f"{n_devices} CPU devices, best of {args.rounds} alternating rounds "
        f"(`python benchmarks/float32_sweep.py --n {args.n} --t-end {args.t_end:g} --chunk {args.chunk} "
        f"--rounds {args.rounds} --solvers {args.solvers} --stem {args.stem}`)",
        "",
        "| sweep | float64 us/case-s | float32 us/case-s | f32 / f64 run time | compile f64 / f32 [s] "
        "| f32 check [s] | check's worst relative metric difference | refused at the default 1e-3 | other cores |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for solver, rows in record["sweeps"].items():
        worst = rows["float32"].get("check", {}).get("max_relative_difference", {})
        w = max(worst.items(), key=lambda kv: kv[1]) if worst else ("-", 0.0)
        check_s = rows["float32"].get("check", {}).get("check_s", float("nan"))
        lines.append(
            f"| {solver} | {rows['float64']['us_per_case_s']:.3g} | {rows['float32']['us_per_case_s']:.3g} | "
            f"{rows['float32_over_float64_run']:.2f} | {rows['float64']['compile_s']:.1f} / "
            f"{rows['float32']['compile_s']:.1f} | {check_s:.1f} | {w[1]:.2g} ({w[0]}) | "
            f"{'yes' if w[1] > DEFAULT_FLOAT32_RTOL else 'no'} | "
            f"{rows['load'].get('other_cores', float('nan')):.2f} |"
        )
    lines += ["", "Mean solver steps per case: " + "; ".join(
        f"{solver} float64 {rows['float64']['mean_num_steps']:.0f}, float32 {rows['float32']['mean_num_steps']:.0f}"
        for solver, rows in record["sweeps"].items()) + "."]  # fmt: skip
    write_report(args.out, args.stem, record, lines)


if __name__ == "__main__":
    systems() if args.systems else main()
