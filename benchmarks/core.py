"""Core benchmark of the default case (Fitriadhy & Yasukawa 2011, section 5) and Table 5.

Measures, in one process on this machine:
  - compile time and run time of the default 650 s case (single case, adaptive Tsit5);
  - run time of one vmapped batch of --batch cases with l' spread over [1, 3], after
    compilation, as cases per second (and the same batch's compile time);
  - the Table 5 comparison (paper vs towjax) for l' = 1, 2, 3;
  - the calibrated propeller numbers.
Writes benchmarks/results/core.json and core.md (docs/tug_towline_barge.md quotes core.md).

    python benchmarks/core.py [--batch 1000] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import jax
import numpy as np
from report import write_report

import towjax
from towjax.analysis.run import simulate_and_measure, simulate_and_measure_batch
from towjax.physics.propeller import advance_ratio, thrust_coefficient, zero_thrust_advance_ratio
from towjax.systems import tug_towline_barge as ttb
from towjax.systems.tug_towline_barge.scenario import build_case

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

# Table 5 of the paper (2B, autopilot, SL = 0.66, l'T = -0.44, l'B = 0.5)
TABLE_5 = {
    1.0: dict(u1_mean=2.51, psi1=1.68, psi2=46.24, Y1_L1=0.35, Y2_L2=0.52, delta1=8.45, period=225.0),
    2.0: dict(u1_mean=2.60, psi1=0.95, psi2=47.86, Y1_L1=0.035, Y2_L2=0.65, delta1=4.35, period=239.0),
    3.0: dict(u1_mean=2.64, psi1=0.81, psi2=45.86, Y1_L1=0.05, Y2_L2=0.66, delta1=3.82, period=250.0),
}


def block(x):
    return jax.block_until_ready(x)


def table5_row(m: dict, L1: float, L2: float) -> dict:
    d = math.degrees
    return dict(
        u1_mean=float(m["u1_mean"]), psi1=d(m["psi1_amplitude"]), psi2=d(m["psi2_amplitude"]),
        Y1_L1=float(m["Y1_amplitude"]) / L1, Y2_L2=float(m["Y2_amplitude"]) / L2,
        delta1=d(m["delta1_amplitude"]), period=float(m["psi2_period"]),
    )  # fmt: skip


def stack(cases):
    systems = jax.tree.map(lambda *x: np.stack(x), *[c.system for c in cases])
    y0s = jax.tree.map(lambda *x: np.stack(x), *[c.initial_state for c in cases])
    return systems, y0s


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=1000, help="cases in the l' batch (default 1000)")
    ap.add_argument("--quick", action="store_true", help="smoke run: batch of 8, 100 s cases; writes nothing")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"), help="results folder")
    args = ap.parse_args()
    t_end = ["simulation.t_end_s=100"] if args.quick else []
    batch = 8 if args.quick else args.batch
    result: dict = {
        "command": "python benchmarks/" + Path(__file__).name + " " + " ".join(sys.argv[1:]),
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
        "versions": {"towjax": towjax.__version__, "jax": jax.__version__, "python": platform.python_version()},
        "device": str(jax.devices()[0]),
        "dtype": "float64",
    }

    # 1. default case: compile vs run
    c = build_case(overrides=t_end)
    t0 = time.perf_counter()
    lowered = simulate_and_measure.lower(c.system, c.initial_state, c.window_start, c.options)
    compiled = lowered.compile()
    t_compile = time.perf_counter() - t0
    block(compiled(c.system, c.initial_state, c.window_start))
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        traj, _ = block(compiled(c.system, c.initial_state, c.window_start))
        runs.append(time.perf_counter() - t0)
    result["default_case"] = {
        "compile_s": t_compile, "run_s_best_of_3": min(runs), "solver_steps": int(traj.num_steps),
        "simulated_s": c.options.t_end,
    }  # fmt: skip

    # 2. a batch of different l' after compilation
    lengths = np.linspace(1.0, 3.0, batch)
    cases = [build_case(overrides=[f"towline.length_over_L2={lp}", *t_end]) for lp in lengths]
    systems, y0s = stack(cases)
    t0 = time.perf_counter()
    compiled_b = simulate_and_measure_batch.lower(systems, y0s, c.window_start, c.options).compile()
    t_compile_b = time.perf_counter() - t0
    t0 = time.perf_counter()
    traj_b, metrics_b = block(compiled_b(systems, y0s, c.window_start))
    t_run_b = time.perf_counter() - t0
    result["batch"] = {
        "cases": batch, "length_over_L2": [1.0, 3.0], "compile_s": t_compile_b, "run_s": t_run_b,
        "cases_per_s": batch / t_run_b, "max_solver_steps": int(np.max(traj_b.num_steps)),
        "statuses_ok": int(np.sum(np.asarray(traj_b.status) == 0)),
    }  # fmt: skip

    # 3. Table 5
    rows = {}
    if not args.quick:
        t5 = [build_case(overrides=[f"towline.length_over_L2={lp}"]) for lp in TABLE_5]
        s5, y5 = stack(t5)
        _, m5 = block(simulate_and_measure_batch(s5, y5, t5[0].window_start, t5[0].options))
        for i, lp in enumerate(TABLE_5):
            rows[lp] = table5_row({k: np.asarray(v)[i] for k, v in m5.items()}, 40.0, 60.96)
    result["table5"] = {str(k): {"paper": TABLE_5[k], "towjax": v} for k, v in rows.items()}

    # 4. propeller
    s = c.system
    p = s.propeller
    U7 = 7.0 * 1852 / 3600
    U_eq = float(ttb.straight_towing_speed(s))
    result["propeller"] = {
        "pitch_factor": float(p.pitch_factor), "J0_zero_thrust": float(zero_thrust_advance_ratio(p)),
        "wake_fraction": float(p.wake_fraction), "thrust_deduction": float(p.thrust_deduction),
        "J_at_7kn": float(advance_ratio(p, U7)), "KT_at_7kn": float(thrust_coefficient(p, advance_ratio(p, U7))),
        "straight_towing_speed_mps": U_eq, "KT_at_towing_speed": float(thrust_coefficient(p, advance_ratio(p, U_eq))),
    }  # fmt: skip

    print(json.dumps(result, indent=2))
    if args.quick:
        return 0
    write_report(args.out, "core", result, markdown(result).splitlines(), echo=False)
    return 0


def markdown(r: dict) -> str:
    d, b, p = r["default_case"], r["batch"], r["propeller"]
    lines = [
        f"Measured with `{r['command'].strip()}` on {r['machine']['cpus']} CPU cores ({r['device']}), "
        f"jax {r['versions']['jax']}, {r['dtype']}.",
        "",
        "| measurement | value |",
        "|---|---|",
        f"| default case (650 s): compile | {d['compile_s']:.1f} s |",
        f"| default case (650 s): run after compile | {d['run_s_best_of_3']:.2f} s ({d['solver_steps']} steps) |",
        f"| batch of {b['cases']} cases, l' from 1 to 3: compile | {b['compile_s']:.1f} s |",
        f"| batch of {b['cases']} cases: run after compile | {b['run_s']:.1f} s = "
        f"**{b['cases_per_s']:.1f} cases/s** ({b['statuses_ok']} ok) |",
        "",
        "Table 5 of Fitriadhy & Yasukawa (2011), paper / towjax:",
        "",
        "| l' | u1 mean [m/s] | psi1 [deg] | psi2 [deg] | Y1/L1 | Y2/L2 | delta1 [deg] | period psi2 [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for lp, row in r["table5"].items():
        pp, tj = row["paper"], row["towjax"]
        cells = [f"{pp[k]:g} / {tj[k]:.3g}" for k in ("u1_mean", "psi1", "psi2", "Y1_L1", "Y2_L2", "delta1", "period")]
        lines.append(f"| {float(lp):g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Propeller (calibrated): pitch factor p = {p['pitch_factor']:.4f}, J0 = {p['J0_zero_thrust']:.4f}, "
        f"w_p = {p['wake_fraction']}, t1 = {p['thrust_deduction']}; at 7 kn J = {p['J_at_7kn']:.4f}, "
        f"K_T = {p['KT_at_7kn']:.4f}; straight towing of 2B at {p['straight_towing_speed_mps']:.3f} m/s "
        f"(K_T = {p['KT_at_towing_speed']:.4f}).",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
