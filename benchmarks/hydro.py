"""Cost of the wave-load vector field per time step against the number of wave components.

One "evaluation" is what a fixed-step integrator asks of the hydrodynamics of one body at every
step of every case: the first-order wave excitation of all 6 DOFs from the barge 1B database
(``wave_excitation.wave_excitation_force``: N components, bilinear interpolation in encounter
frequency and heading, the body moving), the hydrostatic restoring ``-C eta`` and the radiation
memory of the fitted state-space model (all 6 DOFs and their couplings, ``radiation.fit_radiation``
order 6), i.e. d(x)/dt and mu = C_r x. B cases, each its own realisation (JONSWAP, short-crested,
deep water), in one compiled ``lax.fori_loop`` of --steps steps (compile time reported apart).
Ratios are to N = 1 and to the same field without waves (radiation + hydrostatics: N = 0),
both measured in the same process. Writes benchmarks/results/hydro.json and hydro.md.

    python benchmarks/hydro.py [--batch 1000] [--steps 100] [--quick]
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
from towjax.hydro import database
from towjax.physics import radiation
from towjax.physics.hydrostatics import restoring_force
from towjax.physics.wave_excitation import wave_excitation_force
from towjax.physics.wave_realisation import realise
from towjax.physics.wave_spectra import JONSWAP

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

COMPONENTS = (1, 2, 5, 10, 20, 50, 100, 200)


def seas(batch: int, n: int):
    """B realisations of n components (leaves (B, n)), peak periods inside the database's band."""
    keys = jax.vmap(lambda i: jax.random.key_data(jax.random.PRNGKey(i)))(jnp.arange(batch))
    hs = jnp.linspace(0.5, 3.0, batch)
    heading = jnp.linspace(0.0, np.pi, batch)

    def one(key, h, mu):
        return realise(JONSWAP(h, 8.0), key, n, heading=mu, spreading=5.0, band=(0.6, 2.5))

    return jax.jit(jax.vmap(one))(keys, hs, heading)


def load_loop(db, ss, steps: int, dt: float, waves: bool):
    """A compiled loop of ``steps`` evaluations over the batch (states advanced by a tiny Euler step
    so nothing is hoisted out of the loop)."""

    def evaluate(c, eta, x, t):
        pos_x, pos_y = 2.0 * t, 0.5 * t  # the body moves north-north-east at about 2 m/s
        f = restoring_force(db.hydrostatic_stiffness, eta) - jnp.zeros(6).at[jnp.asarray(ss.dofs)].set(
            radiation.memory_force(ss, x)
        )
        if waves:
            f = f + wave_excitation_force(db, c, t, pos_x, pos_y, 0.3, 2.0, 0.5)
        nu = 1e-3 * jnp.ones(6)
        return f, radiation.memory_derivative(ss, x, nu)

    def run(c, eta0, x0):
        def body(i, carry):
            eta, x = carry
            f, dx = jax.vmap(evaluate, in_axes=(0, 0, 0, None))(c, eta, x, i * dt)
            return eta + 1e-12 * f, x + 1e-6 * dx

        return jax.lax.fori_loop(0, steps, body, (eta0, x0))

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


def markdown(result: dict) -> str:
    lines = [
        f"Measured with `{result['command']}` on {result['machine']['cpus']} CPU cores ({result['device']}), "
        f"jax {result['versions']['jax']}, float64; B = {result['batch']} cases, {result['steps']} steps a loop.",
        "",
        "One evaluation: wave excitation of 6 DOFs from the barge 1B database at the encounter frequency of a "
        f"moving body, hydrostatics, and the radiation memory ({result['radiation_states']} states, 6 DOFs).",
        "",
        "| components N | time per step, batch [us] | per case [ns] | ratio to N = 1 | ratio to no waves |",
        "|---|---|---|---|---|",
    ]
    for row in result["rows"]:
        lines.append(
            f"| {row['components']} | {row['step_s'] * 1e6:.1f} | {row['step_s'] / result['batch'] * 1e9:.0f} | "
            f"{row['ratio_to_n1']:.2f} | {row['ratio_to_no_waves']:.2f} |"
        )
    lines += [
        "",
        f"Radiation + hydrostatics alone (N = 0) per step, same batch: {result['no_waves_step_s'] * 1e6:.1f} us.",
    ]
    lines += ["", "Compile + first run of the loop [s]: " + ", ".join(
        f"N = {r['components']}: {r['compile_s']:.2f}" for r in result["rows"])]  # fmt: skip
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--batch", type=int, default=1000, help="cases per batch (default 1000)")
    ap.add_argument("--steps", type=int, default=100, help="steps per timed loop (default 100)")
    ap.add_argument("--repeats", type=int, default=3, help="timed repeats, best taken (default 3)")
    ap.add_argument("--quick", action="store_true", help="smoke run: batch 16, 10 steps, N up to 10; writes nothing")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"), help="results folder")
    args = ap.parse_args()
    batch, steps = (16, 10) if args.quick else (args.batch, args.steps)
    components = [n for n in COMPONENTS if n <= 10] if args.quick else list(COMPONENTS)
    db = database.load("barge_1B")
    fit = radiation.fit_radiation(
        np.asarray(db.frequency), np.asarray(db.added_mass), np.asarray(db.damping), np.asarray(db.added_mass_inf),
        tuple(range(6)), order=6,
    )  # fmt: skip
    ss = fit.model
    result: dict = {
        "command": "python benchmarks/" + Path(__file__).name + " " + " ".join(sys.argv[1:]),
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
        "versions": {"towjax": towjax.__version__, "jax": jax.__version__, "python": platform.python_version()},
        "device": str(jax.devices()[0]),
        "dtype": "float64",
        "batch": batch,
        "steps": steps,
        "radiation_states": ss.order,
        "rows": [],
    }
    eta0, x0 = jnp.zeros((batch, 6)), jnp.zeros((batch, ss.order))
    with_waves, without = load_loop(db, ss, steps, 0.1, True), load_loop(db, ss, steps, 0.1, False)
    _, base_none = timed(without, seas(batch, 1), eta0, x0, repeats=args.repeats)
    result["no_waves_step_s"] = base_none / steps
    for n in components:
        c = seas(batch, n)
        compile_s, best = timed(with_waves, c, eta0, x0, repeats=args.repeats)
        result["rows"].append({"components": n, "compile_s": compile_s, "step_s": best / steps})
    base = result["rows"][0]["step_s"]
    for row in result["rows"]:
        row["ratio_to_n1"] = row["step_s"] / base
        row["ratio_to_no_waves"] = row["step_s"] / result["no_waves_step_s"]
    print(markdown(result))
    if args.quick:
        return 0
    write_report(args.out, "hydro", result, markdown(result).splitlines(), echo=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
