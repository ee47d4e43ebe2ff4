"""Throughput of the two-stage towfish system (seed 004) and the cost of one PID-tuning gradient.

Three measurements in one process, on the default case (PID, sea state 2, 2 m/s, 10 Hz digital
controller, RK4 at 0.01 s), each after its compilation (reported separately):

1. towjax at batch 1 and at batch B (``simulate_and_measure_batch``: one vmapped program over B
   sea realisations), in simulated seconds per wall second (case-seconds per second);
2. the same model per case in SciPy: ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6) on the
   flattened state, restarted at every sample instant with the controller update in between (the
   usual way a digital controller is simulated with an ODE solver); its right-hand side is the
   model's own vector field, compiled once with ``jax.jit`` and called per step from Python, so
   the ratio measures the one-case-at-a-time driver against the batched array program (not a
   NumPy rewrite of the physics); a few cases, timed and scaled;
3. one tuning gradient (forward mode, 6 tangents: Kc, Ti, Td of both channels,
   ``towjax.analysis.tune.value_and_gradient``) against one forward run of the objective;
4. the same default case with the elastic pigtail (``pigtail.model = "elastic"``, 5 elements,
   the RK4 step cut to the line's stable step, 0.01 / 3 s) at batch 1 and at batch
   ``--elastic-batch`` (0: skipped), against the spring-damper rows of item 1.

    python benchmarks/towfish.py [--batch 1000] [--t-end 60] [--scipy-cases 2] [--elastic-batch 100]

Writes benchmarks/results/towfish.json and towfish.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

from report import write_report  # noqa: E402

from towjax.analysis import tune  # noqa: E402
from towjax.analysis.run import simulate_and_measure, simulate_and_measure_batch  # noqa: E402
from towjax.systems.towfish_two_stage import build, tuning  # noqa: E402


def cases(n: int, t_end: float, pigtail: str = "spring"):
    cfg = {"simulation": {"t_end_s": t_end}, "metrics": {"window_start_s": 10.0}, "pigtail": {"model": pigtail}}
    return [build.build_case(build.merged(cfg), seed) for seed in range(n)]


def throughput(all_cases, batch: int) -> dict[str, float]:
    """Compile and run times of one case and of a batch of ``batch`` (module docstring, item 1)."""
    c0 = all_cases[0]
    opts, window = c0.options, c0.window_start
    single = jax.jit(lambda s, y: simulate_and_measure(s, y, window, opts)[1])
    t = time.perf_counter()
    jax.block_until_ready(single(c0.system, c0.initial_state))
    compile_1 = time.perf_counter() - t
    run_1 = timed(lambda: single(c0.system, c0.initial_state))
    S, Y = stack([c.system for c in all_cases[:batch]]), stack([c.initial_state for c in all_cases[:batch]])
    t = time.perf_counter()
    jax.block_until_ready(simulate_and_measure_batch(S, Y, window, opts)[1])
    compile_b = time.perf_counter() - t  # includes the first run
    run_b = timed(lambda: simulate_and_measure_batch(S, Y, window, opts)[1], repeat=2)
    return {"compile_1": compile_1, "run_1": run_1, "compile_b": compile_b, "run_b": run_b, "dt": opts.dt0}


def stack(trees):
    return jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *trees)


def timed(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        best = min(best, time.perf_counter() - t)
    return best


def scipy_case(case) -> tuple[float, float]:
    """(wall seconds, final pitch) of one case with solve_ivp restarted at each sample instant."""
    from jax.flatten_util import ravel_pytree
    from scipy.integrate import solve_ivp

    system, y0 = case.system, jax.tree.map(jnp.asarray, case.initial_state)
    flat0, unravel = ravel_pytree(y0)
    f = jax.jit(lambda t, x: ravel_pytree(system.vector_field(t, unravel(x)))[0])
    update = jax.jit(lambda t, x: ravel_pytree(system.discrete_update(t, unravel(x)))[0])
    f(0.0, flat0).block_until_ready()
    update(0.0, flat0).block_until_ready()
    period, t_end = float(system.sample_period), case.options.t_end
    start = time.perf_counter()
    x = np.asarray(update(0.0, flat0))
    n = int(round(t_end / period))
    for k in range(n):
        sol = solve_ivp(lambda t, x: np.asarray(f(t, x)), (k * period, (k + 1) * period), x, rtol=1e-6, atol=1e-8)
        x = np.asarray(update((k + 1) * period, sol.y[:, -1]))
    return time.perf_counter() - start, float(unravel(jnp.asarray(x))["fish"]["euler"][1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--t-end", type=float, default=60.0)
    ap.add_argument("--scipy-cases", type=int, default=2)
    ap.add_argument("--elastic-batch", type=int, default=100, help="batch of the elastic-pigtail rows (0: skip them)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "towfish"))
    args = ap.parse_args(argv)

    all_cases = cases(max(args.batch, args.scipy_cases), args.t_end)
    c0 = all_cases[0]
    opts, window = c0.options, c0.window_start
    spring = throughput(all_cases, args.batch)
    compile_1, run_1, compile_b, run_b = (spring[k] for k in ("compile_1", "run_1", "compile_b", "run_b"))
    elastic = None
    if args.elastic_batch:
        elastic = throughput(cases(args.elastic_batch, args.t_end, "elastic"), args.elastic_batch)

    scipy_times = [scipy_case(c)[0] for c in all_cases[: args.scipy_cases]]
    run_scipy = float(np.mean(scipy_times))

    paths = tuning.GAIN_PATHS
    x0 = jnp.array([float(tune.get_leaf(c0.system, p)) for p in paths])

    def loss(x):
        return tune.leaf_objective(x, c0.system, c0.initial_state, window, opts, paths, tuning.objective_terms,
                                   tuning.prepare, tuning.Weights())  # fmt: skip

    forward = jax.jit(lambda x: loss(x)[0])
    gradient = jax.jit(lambda x: tune.value_and_gradient(loss, x, "forward"))
    jax.block_until_ready(forward(x0))
    jax.block_until_ready(gradient(x0))
    run_fwd = timed(lambda: forward(x0))
    run_grad = timed(lambda: gradient(x0))

    T = args.t_end
    result = {
        "machine": {"platform": platform.platform(), "python": sys.version.split()[0], "jax": jax.__version__,
                    "devices": [str(d) for d in jax.devices()], "cpu_count": os.cpu_count()},
        "t_end_s": T, "batch": args.batch, "dt_s": opts.dt0, "sample_period_s": float(c0.system.sample_period),
        "batch1": {"compile_s": compile_1, "run_s": run_1, "case_seconds_per_s": T / run_1},
        "batchB": {"compile_and_first_run_s": compile_b, "run_s": run_b, "case_seconds_per_s": args.batch * T / run_b},
        "scipy_per_case": {"cases": args.scipy_cases, "run_s_per_case": run_scipy, "case_seconds_per_s": T / run_scipy},
        "speedup_batchB_over_scipy": (args.batch * T / run_b) / (T / run_scipy),
        "speedup_batch1_over_scipy": run_scipy / run_1,
        "tuning": {"forward_s": run_fwd, "gradient_s": run_grad, "gradient_over_forward": run_grad / run_fwd,
                   "tangents": len(paths)},
        "elastic_pigtail": None if elastic is None else {
            "batch": args.elastic_batch, "elements": 5, "dt_s": elastic["dt"],
            "batch1": {"compile_s": elastic["compile_1"], "run_s": elastic["run_1"],
                       "case_seconds_per_s": T / elastic["run_1"]},
            "batchB": {"compile_and_first_run_s": elastic["compile_b"], "run_s": elastic["run_b"],
                       "case_seconds_per_s": args.elastic_batch * T / elastic["run_b"]}},
    }  # fmt: skip
    out = Path(args.out)
    md = [
        f"# towfish_two_stage benchmark ({T:g} s runs, RK4 dt = {opts.dt0} s, T_s = {result['sample_period_s']} s)",
        "",
        f"`python benchmarks/towfish.py --batch {args.batch} --t-end {T:g} --scipy-cases {args.scipy_cases} "
        f"--elastic-batch {args.elastic_batch}`",
        f"on {result['machine']['platform']}, {result['machine']['cpu_count']} CPUs, jax {jax.__version__}",
        "",
        "| path | run [s] | case-seconds / s | compile [s] |",
        "|---|---|---|---|",
        f"| towjax batch 1 | {run_1:.3g} | {T / run_1:.4g} | {compile_1:.3g} |",
        f"| towjax batch {args.batch} | {run_b:.3g} | {args.batch * T / run_b:.4g} | {compile_b:.3g} (with 1st run) |",
        f"| SciPy solve_ivp per case (mean of {args.scipy_cases}) | {run_scipy:.3g} | {T / run_scipy:.4g} | - |",
    ]
    if elastic is not None:
        e, B = elastic, args.elastic_batch
        md += [
            f"| towjax batch 1, elastic pigtail (5 elements, dt = {e['dt']:.3g} s) | {e['run_1']:.3g} | "
            f"{T / e['run_1']:.4g} | {e['compile_1']:.3g} |",
            f"| towjax batch {B}, elastic pigtail | {e['run_b']:.3g} | {B * T / e['run_b']:.4g} | "
            f"{e['compile_b']:.3g} (with 1st run) |",
        ]
    md += [
        "",
        f"Batch {args.batch} over SciPy per case: {result['speedup_batchB_over_scipy']:.3g}x; batch 1 over SciPy: "
        f"{result['speedup_batch1_over_scipy']:.3g}x.",
        "",
        f"One tuning gradient ({len(paths)} tangents, forward mode) {run_grad:.3g} s against one forward run "
        f"{run_fwd:.3g} s: {run_grad / run_fwd:.3g}x.",
    ]  # fmt: skip
    write_report(out.parent, out.stem, result, md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
