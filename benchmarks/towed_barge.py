"""Wall time of the towed barge in waves (``towed_barge_waves``) against the seeds' CFD, and a sweep.

Seeds 002 and 003 ran each case (one towing condition, a few tens of model-scale seconds) in 70 to
80 hours of FLOW-3D RANS on a 2 x 10-core workstation. Here:

1. one case as the seed ran it (seed 002 at 1:50, bridle, 0.509 m/s, lambda = L, 40 s model time,
   RK4 at 0.01 s): compile time, then the run time of the compiled program (best of --repeats),
   and the ratio 70 h / run time and 80 h / run time. CAVEAT: the model is low-order (linear
   potential flow from a BEM database plus MMG hull forces, a spring towline), not RANS: the
   ratio compares wall times, not fidelity (docs/towed_barge_waves.md lists what it leaves out);
2. a sweep through the sweep engine (``towjax sweep``, in-process, the machine's CPU devices) of
   --cases cases (default 1000) of a Sobol design over tow angle (5 - 35 deg), speed
   (0.509 - 0.728 m/s) and wavelength (0.6 - 2 L), barge 1B, bridle, 40 s each: the engine's
   wall, compile and run times and cases per second, read from its summary.json.

Writes benchmarks/results/towed_barge.json and .md.

    python benchmarks/towed_barge.py [--cases 1000] [--repeats 3] [--quick]   (--quick: 64 cases)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
from report import write_report

jax.config.update("jax_enable_x64", True)

CFD_HOURS = (70.0, 80.0)  # seeds 002 and 003, section 3: "about 70-80 hours" per simulation

SWEEP = """name = "towed_barge_benchmark"
system = "towed_barge_waves"
[base]
barge.initial_trim_deg = 0.0
[[axes]]
sample = "sobol"
n = {n}
seed = 0
ranges = [{{path = "bridle.tow_angle_deg", start = 5.0, stop = 35.0}},
          {{path = "tow.speed_mps", start = 0.509, stop = 0.728}},
          {{path = "waves.wavelength_over_L", start = 0.6, stop = 2.0}}]
[run]
chunk_size = {chunk}
"""


def one_case(repeats: int) -> dict:
    from towjax.analysis.simulate import simulate
    from towjax.core import registry

    case = registry.get("towed_barge_waves").configuration.build_case({})
    run = jax.jit(lambda s, y: simulate(s, y, **case.options.kwargs()))
    t0 = time.perf_counter()
    jax.block_until_ready(run(case.system, case.initial_state).ts)
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(run(case.system, case.initial_state).ts)
        times.append(time.perf_counter() - t0)
    best = min(times)
    steps = int(round(case.options.t_end / case.options.dt0))
    return {
        "model_time_s": case.options.t_end, "rk4_steps": steps, "compile_and_first_run_s": first, "run_s": best,
        "runs_s": times, "cfd_hours": list(CFD_HOURS),
        "speedup_vs_cfd": [h * 3600.0 / best for h in CFD_HOURS],
    }  # fmt: skip


def sweep(n: int, chunk: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "sweep.toml"
        spec.write_text(SWEEP.format(n=n, chunk=chunk))
        out = Path(tmp) / "out"
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "towjax.cli", "sweep", str(spec), "-o", str(out)], check=True,
                       env={**os.environ}, stdout=subprocess.DEVNULL)  # fmt: skip
        wall = time.perf_counter() - t0
        summary = json.loads((out / "summary.json").read_text())
    compile_s = sum(sum(v) for v in summary["compile_s"].values())
    return {
        "cases": n, "chunk_size": chunk, "process_wall_s": wall, "engine_wall_s": summary["wall_s"],
        "compile_s": compile_s, "run_s": summary["run_s"], "cases_per_s": summary["cases_per_s"],
        "run_s_per_case": summary["run_s"] / n, "status_counts": summary["status_counts"],
        "backend": summary["backend"],
    }  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=1000)
    parser.add_argument("--chunk", type=int, default=250)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="64 sweep cases")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    args = parser.parse_args(argv)
    n = 64 if args.quick else args.cases
    result = {
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "jax": jax.__version__,
                    "devices": [str(d) for d in jax.devices()]},  # fmt: skip
        "one_case": one_case(args.repeats),
        "sweep": sweep(n, min(args.chunk, n)),
    }
    c, s = result["one_case"], result["sweep"]
    md = [
        "# towed_barge_waves: wall time against the seeds' CFD (benchmarks/towed_barge.py)",
        "",
        f"Machine: {result['machine']['platform']}, {result['machine']['cpus']} CPUs, jax {result['machine']['jax']}.",
        "",
        f"One case (seed 002, 1:50, bridle, {c['model_time_s']:g} s model time, {c['rk4_steps']} RK4 steps): "
        f"compile + first run {c['compile_and_first_run_s']:.1f} s, run {c['run_s']:.3f} s (best of "
        f"{len(c['runs_s'])}); the CFD's 70-80 h are {c['speedup_vs_cfd'][0]:.2e} to {c['speedup_vs_cfd'][1]:.2e} "
        "times that run time. Caveat: a low-order model (linear potential flow + MMG + spring line), not RANS.",
        "",
        f"Sweep of {s['cases']} cases (Sobol over tow angle 5-35 deg, speed 0.509-0.728 m/s, wavelength 0.6-2 L; "
        f"chunks of {s['chunk_size']}; {s['backend']}): engine wall {s['engine_wall_s']:.1f} s, of which compile "
        f"{s['compile_s']:.1f} s and running {s['run_s']:.1f} s ({s['run_s_per_case'] * 1e3:.1f} ms a case); "
        f"{s['cases_per_s']:.2f} cases/s overall; status {s['status_counts']}.",
    ]  # fmt: skip
    write_report(args.out, "towed_barge", result, md)


if __name__ == "__main__":
    main()
