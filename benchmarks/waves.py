"""Cost of the wave forcing per time step against the number of wave components.

One "evaluation" is what a fixed-step integrator asks of the sea at every step of every case:
``wave_kinematics.kinematics``: the elevation, particle velocity, particle acceleration and
dynamic pressure at one point (the body's
position, 5 m deep, moving with time) of each of B cases, each case its own realisation (its own
key, Hs and heading; JONSWAP, short-crested, depth 50 m). The step loop runs inside one compiled
``lax.fori_loop`` of --steps steps, so the time per step excludes dispatch and compilation
(compile times are reported separately). Rows: N = 1 .. 200 components; ratios are to N = 1
measured in the same process, and, as a second yardstick, to one batched right-hand side of the
default tug-towline-barge system (``vector_field`` vmapped over the same B cases) timed in the
same process. Writes benchmarks/results/waves.json and waves.md.

    python benchmarks/waves.py [--batch 1000] [--steps 200] [--quick]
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
from report import write_report

import towjax
from towjax.physics import wave_kinematics as wk
from towjax.physics.wave_realisation import realise
from towjax.physics.wave_spectra import JONSWAP

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

COMPONENTS = (1, 2, 5, 10, 20, 50, 100, 200)


def seas(batch: int, n: int):
    """B realisations of n components (leaves (B, n))."""
    keys = jax.vmap(lambda i: jax.random.key_data(jax.random.PRNGKey(i)))(jnp.arange(batch))
    hs = jnp.linspace(0.3, 3.25, batch)
    heading = jnp.linspace(0.0, np.pi, batch)

    def one(key, h, mu):
        return realise(JONSWAP(h, 8.0), key, n, heading=mu, spreading=5.0, depth=50.0)

    return jax.jit(jax.vmap(one))(keys, hs, heading)


def forcing_loop(steps: int, dt: float, together: bool):
    """A compiled loop of ``steps`` evaluations over the batch (sum of outputs as the carry), with
    ``kinematics`` (``together``) or the four separate functions."""

    def evaluate(c, x, y, t):
        if together:
            k = wk.kinematics(c, x, y, 5.0, t)
            return k.elevation + k.velocity.sum(-1) + k.acceleration.sum(-1) + 1e-4 * k.pressure
        eta = wk.elevation(c, x, y, t)
        vel = wk.particle_velocity(c, x, y, 5.0, t)
        accel = wk.particle_acceleration(c, x, y, 5.0, t)
        return eta + vel.sum(-1) + accel.sum(-1) + 1e-4 * wk.dynamic_pressure(c, x, y, 5.0, t)

    def run(c):
        def body(i, acc):
            t = i * dt
            x, y = 2.0 * t, 0.5 * t  # the body moves
            return acc + jax.vmap(evaluate, in_axes=(0, None, None, None))(c, x, y, t)

        return jax.lax.fori_loop(0, steps, body, jnp.zeros(c.amplitude.shape[0]))

    return jax.jit(run)


def timed(fn, *args, repeats: int) -> tuple[float, float]:
    """(compile + first run [s], best of ``repeats`` runs [s])."""
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t0)
    return first, best


def towing_rhs_time(batch: int, steps: int, repeats: int) -> tuple[float, int]:
    """(seconds per step of the default tug-towline-barge vector field vmapped over ``batch``,
    its number of towline nodes)."""
    from towjax.systems.tug_towline_barge.model import vector_field
    from towjax.systems.tug_towline_barge.scenario import build_case

    case = build_case()
    systems = jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x), (batch, *jnp.shape(x))), case.system)
    y0 = jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x), (batch, *jnp.shape(x))), case.initial_state)

    @jax.jit
    def run(systems, y0):
        f = jax.vmap(lambda y, s: vector_field(0.0, y, s))

        def body(i, y):
            dy = f(y, systems)
            return jax.tree.map(lambda a, b: a + 1e-6 * b, y, dy)

        return jax.lax.fori_loop(0, steps, body, y0)

    _, best = timed(run, systems, y0, repeats=repeats)
    return best / steps, int(case.system.towline.n_nodes)


def markdown(result: dict) -> str:
    lines = [
        f"Measured with `{result['command']}` on {result['machine']['cpus']} CPU cores ({result['device']}), "
        f"jax {result['versions']['jax']}, float64; B = {result['batch']} cases, {result['steps']} steps a loop.",
        "",
        "One evaluation: `kinematics` (elevation, particle velocity and acceleration, dynamic pressure) at one "
        "moving point 5 m deep, every case its own realisation (JONSWAP, short-crested, 50 m deep).",
        "",
        "| components N | time per step, batch [us] | per case per component [ns] | ratio to N = 1 | "
        "ratio to one towing RHS | four separate calls / `kinematics` |",
        "|---|---|---|---|---|---|",
    ]
    for row in result["rows"]:
        rhs = f"{row['ratio_to_towing_rhs']:.2f}" if row["ratio_to_towing_rhs"] is not None else "-"
        lines.append(
            f"| {row['components']} | {row['step_s'] * 1e6:.1f} | {row['ns_per_case_component']:.2f} | "
            f"{row['ratio_to_n1']:.2f} | {rhs} | {row['separate_step_s'] / row['step_s']:.2f} |"
        )
    if result["towing_rhs_step_s"] is not None:
        lines += ["", f"Towing RHS (default case, {result['towing_nodes']} towline nodes) per step, same batch: "
                  f"{result['towing_rhs_step_s'] * 1e6:.1f} us."]  # fmt: skip
    lines += ["", "Compile + first run of the loop [s]: " + ", ".join(
        f"N = {r['components']}: {r['compile_s']:.2f}" for r in result["rows"])]  # fmt: skip
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=1000, help="cases per batch (default 1000)")
    ap.add_argument("--steps", type=int, default=200, help="steps per timed loop (default 200)")
    ap.add_argument("--repeats", type=int, default=3, help="timed repeats, best taken (default 3)")
    ap.add_argument("--quick", action="store_true", help="smoke run: batch 16, 10 steps, N up to 10; writes nothing")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"), help="results folder")
    args = ap.parse_args()
    batch, steps = (16, 10) if args.quick else (args.batch, args.steps)
    components = [n for n in COMPONENTS if n <= 10] if args.quick else list(COMPONENTS)
    result: dict = {
        "command": "python benchmarks/" + Path(__file__).name + " " + " ".join(sys.argv[1:]),
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
        "versions": {"towjax": towjax.__version__, "jax": jax.__version__, "python": platform.python_version()},
        "device": str(jax.devices()[0]),
        "dtype": "float64",
        "batch": batch,
        "steps": steps,
        "rows": [],
    }
    loop, separate = forcing_loop(steps, 0.1, True), forcing_loop(steps, 0.1, False)
    for n in components:
        c = seas(batch, n)
        compile_s, best = timed(loop, c, repeats=args.repeats)
        _, best_separate = timed(separate, c, repeats=args.repeats)
        result["rows"].append(
            {"components": n, "compile_s": compile_s, "step_s": best / steps, "separate_step_s": best_separate / steps}
        )
    rhs, nodes = towing_rhs_time(batch, steps, args.repeats)
    result["towing_rhs_step_s"], result["towing_nodes"] = rhs, nodes
    base = result["rows"][0]["step_s"]
    for row in result["rows"]:
        row["ratio_to_n1"] = row["step_s"] / base
        row["ns_per_case_component"] = row["step_s"] / (batch * row["components"]) * 1e9
        row["ratio_to_towing_rhs"] = row["step_s"] / rhs if rhs else None
    print(markdown(result))
    if args.quick:
        return 0
    write_report(args.out, "waves", result, markdown(result).splitlines(), echo=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
