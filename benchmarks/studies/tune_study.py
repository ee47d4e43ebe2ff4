"""Gain tuning study on the default case (Fitriadhy & Yasukawa 2011, sections 4.3 and 5).

1. The paper's gain study: G1 = 1, 5, 10 with G2 = 2 G1 (section 4.3), objective and metrics.
2. The tuner (Adam through the 650 s simulation) from the paper's G1 = 5, G2 = 10.
3. A gradient-free baseline on the same objective: a dense G1 x G2 grid (vmapped).
4. The cost of one gradient of the objective against one forward run (same process).
Writes benchmarks/results/tune_study.json and tune_study.md.

    python benchmarks/studies/tune_study.py [--grid 20] [--iterations 40] [--quick]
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
import jax.numpy as jnp
import numpy as np

import towjax
from towjax.analysis import tune as T
from towjax.analysis.run import simulate_and_measure
from towjax.systems.tug_towline_barge import tune as towing
from towjax.systems.tug_towline_barge.scenario import build_case

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: report.py
import report  # noqa: E402


def timed(f, *a):
    t0 = time.perf_counter()
    out = jax.block_until_ready(f(*a))
    return out, time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grid", type=int, default=20, help="grid points per gain (default 20 x 20)")
    ap.add_argument("--iterations", type=int, default=40)
    ap.add_argument("--quick", action="store_true", help="smoke run: 10 nodes, 100 s, tiny grid; writes nothing")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "results"))
    args = ap.parse_args()
    over = ["towline.nodes=10", "simulation.t_end_s=100"] if args.quick else []
    n_grid = 3 if args.quick else args.grid
    iters = 3 if args.quick else args.iterations
    c = build_case(overrides=over)
    w = towing.ObjectiveWeights()
    res: dict = {
        "command": "python benchmarks/studies/" + Path(__file__).name + " " + " ".join(sys.argv[1:]),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "versions": {"towjax": towjax.__version__, "jax": jax.__version__},
        "weights": {k: float(getattr(w, k)) for k in w.__dataclass_fields__},
    }

    # 1. the paper's gain study
    J = jax.jit(lambda g1, g2: towing.objective(g1, g2, c.system, c.initial_state, c.window_start, c.options, w)[0])
    study = []
    for g1 in (1.0, 5.0, 10.0):
        s = towing.with_gains(c.system, g1, 2 * g1)
        _, m = simulate_and_measure(s, c.initial_state, c.window_start, c.options)
        study.append({"G1": g1, "G2_s": 2 * g1, "objective": float(J(g1, 2 * g1)),
                      "psi1_amplitude_deg": math.degrees(m["psi1_amplitude"]),
                      "psi2_amplitude_deg": math.degrees(m["psi2_amplitude"]),
                      "delta1_amplitude_deg": math.degrees(m["delta1_amplitude"]),
                      "u1_mean_mps": float(m["u1_mean"])})  # fmt: skip
    res["paper_gain_study"] = study

    # 4. gradient cost vs forward, after compilation
    gJ = jax.jit(jax.grad(lambda g1, g2: towing.objective(g1, g2, c.system, c.initial_state, c.window_start,
                                                      c.options, w)[0], argnums=(0, 1)))  # fmt: skip
    timed(J, 5.0, 10.0)
    timed(gJ, 5.0, 10.0)
    tf = min(timed(J, 5.0, 10.0)[1] for _ in range(3))
    tg = min(timed(gJ, 5.0, 10.0)[1] for _ in range(3))
    res["gradient_cost"] = {"forward_s": tf, "gradient_s": tg, "ratio": tg / tf}

    # 2. the tuner
    stack = jax.tree.map(lambda x: np.asarray(x)[None], c.system), jax.tree.map(lambda x: np.asarray(x)[None],
                                                                                 c.initial_state)  # fmt: skip
    opts = T.TuneOptions(max_iterations=iters, learning_rate=0.1, patience=8)
    t0 = time.perf_counter()
    r = jax.block_until_ready(towing.tune_per_case(*stack, c.window_start, c.options, np.array([5.0]), np.array([10.0]),
                                              weights=w, options=opts))  # fmt: skip
    t_tune = time.perf_counter() - t0
    G1, G2 = float(r.value("autopilot.G1")[0]), float(r.value("autopilot.G2")[0])
    res["tuner"] = {
        "G1": G1, "G2_s": G2, "objective_initial": float(r.objective_initial[0]),
        "objective_tuned": float(r.objective_best[0]), "objective_forward_check": float(J(G1, G2)),
        "simulations": int(r.n_simulations[0]), "wall_s_including_compile": t_tune,
        "history": [float(x) for x in np.asarray(r.history[0])],
    }  # fmt: skip

    # 3. dense grid
    g1s = np.linspace(0.5, 20.0, n_grid)
    g2s = np.linspace(0.0, 40.0, n_grid)
    G1g, G2g = (x.ravel() for x in np.meshgrid(g1s, g2s, indexing="ij"))
    Jgrid = jax.jit(jax.vmap(lambda a, b: towing.objective(a, b, c.system, c.initial_state, c.window_start, c.options,
                                                       w)[0]))  # fmt: skip
    t0 = time.perf_counter()
    Jg = np.asarray(jax.block_until_ready(Jgrid(jnp.asarray(G1g), jnp.asarray(G2g))))
    t_grid = time.perf_counter() - t0
    k = int(np.nanargmin(Jg))
    res["grid"] = {"points": int(Jg.size), "G1_range": [0.5, 20.0], "G2_range_s": [0.0, 40.0],
                   "best_G1": float(G1g[k]), "best_G2_s": float(G2g[k]), "best_objective": float(Jg[k]),
                   "wall_s_including_compile": t_grid,
                   "tuner_within_1pct_of_grid_best": bool(res["tuner"]["objective_tuned"] <= 1.01 * Jg[k])}  # fmt: skip
    summary = {k: v for k, v in res.items() if k != "tuner"}
    summary["tuner"] = {k: v for k, v in res["tuner"].items() if k != "history"}
    print(json.dumps(summary, indent=2))
    if args.quick:
        return 0
    report.write_report(args.out, "tune_study", res, markdown(res).splitlines(), echo=False)
    return 0


def markdown(r: dict) -> str:
    t, g, gc = r["tuner"], r["grid"], r["gradient_cost"]
    lines = [f"Measured with `{r['command'].strip()}` ({r['machine']['cpus']} cores, jax {r['versions']['jax']}).", "",
             "| gains | objective | psi1 amp [deg] | psi2 amp [deg] | delta1 amp [deg] | u1 mean [m/s] |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for s in r["paper_gain_study"]:
        lines.append(f"| paper G1 = {s['G1']:g}, G2 = {s['G2_s']:g} s | {s['objective']:.4g} | "
                     f"{s['psi1_amplitude_deg']:.3g} | {s['psi2_amplitude_deg']:.3g} | "
                     f"{s['delta1_amplitude_deg']:.3g} | {s['u1_mean_mps']:.3g} |")  # fmt: skip
    lines += [
        "",
        f"Tuner from G1 = 5, G2 = 10 s: G1 = {t['G1']:.3f}, G2 = {t['G2_s']:.3f} s, objective "
        f"{t['objective_initial']:.4g} -> {t['objective_tuned']:.4g} "
        f"(forward check {t['objective_forward_check']:.4g}), "
        f"{t['simulations']} simulations with gradient, {t['wall_s_including_compile']:.0f} s including compilation.",
        f"Grid baseline: {g['points']} simulations, best G1 = {g['best_G1']:.3g}, G2 = {g['best_G2_s']:.3g} s, "
        f"objective {g['best_objective']:.4g}, {g['wall_s_including_compile']:.0f} s; tuner within 1 % of the grid's "
        f"best: {g['tuner_within_1pct_of_grid_best']}.",
        f"One gradient of the objective costs {gc['ratio']:.2f} forward runs ({gc['gradient_s']:.2f} s against "
        f"{gc['forward_s']:.2f} s).",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
