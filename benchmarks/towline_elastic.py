"""The elastic line alone, towjax against MoorDyn, in one run: throughput per simulated line-second.

The line: the seed 001 towline (Yoon & Kim 2012: 115 m, 1.725 kg/m, EA = 1.569 MN, damping ratio 0.5)
with one diameter of 0.040 m (MoorDyn has a single volume-equivalent diameter), N = 20 elements,
ends 5 m deep and 100 m apart (a 25 m sag). The motion: end b moved harmonically in 3-D,
0.5 m amplitude, 6 s period, along (-1, 0.3, 0.5), from rest; end a fixed; in a batch every case has
its own amplitude (0.25 .. 0.75 m) so the cases differ. Both codes integrate the same lumped-mass
equations with classical RK4 at the same fixed step (towjax's ``stable_time_step``), from their
own initial shape (towjax: its exact static solution; MoorDyn: its catenary profile, no static
solve; neither is timed). One more MoorDyn case, started from its static solve, checks accuracy.

- towjax: ``simulate_prescribed_ends`` (one ``lax.scan``) broadcasting over a trailing case axis in
  chunks of ``--chunk`` cases (``lax.map`` over the chunks), jitted; compile time reported
  separately; the run time is the best of ``--repeats``.
- MoorDyn-C (Python wrapper, ``moordyn`` on PyPI): one system per case, stepped by the coupling
  step ``--coupling-dt`` with its own internal RK4 steps of the same dt; cases run one after the
  other (MoorDyn has no batch), so its throughput does not depend on the batch size: measured on
  ``--moordyn-cases`` cases and used for both batch sizes.

Throughput = cases x simulated seconds / wall seconds; ratio = towjax / MoorDyn, both measured in
this process. Also reported: the RMS difference of the two codes' fairlead tension for case 0.
Writes benchmarks/results/towline_elastic.json and .md.

    python benchmarks/towline_elastic.py [--t-end 10] [--batch 1 1000] [--moordyn-cases 3] [--quick]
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

import towjax
from towjax.physics import towline_elastic as te

jax.config.update("jax_enable_x64", True)

# the MoorDyn side lives with the tests that compare with it (tests/reference_models/moordyn_line.py)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "reference_models"))
import moordyn_line  # noqa: E402
from report import write_report  # noqa: E402

END_A = np.array([0.0, 0.0, 5.0])
END_B = np.array([-100.0, 0.0, 5.0])
DIRECTION = np.array([-1.0, 0.3, 0.5]) / np.linalg.norm([-1.0, 0.3, 0.5])
OMEGA = 2.0 * np.pi / 6.0


def the_line(n: int) -> te.ElasticLine:
    return te.yoon_kim_2012_line(n, diameter=0.04, volume_diameter=0.04)


def motion(amplitude, xp=np):
    def end_motion(t):
        s = amplitude * (1 - xp.cos(OMEGA * t))
        sd = amplitude * OMEGA * xp.sin(OMEGA * t)
        return xp.asarray(END_A), xp.zeros(3), END_B + s * DIRECTION, sd * DIRECTION

    return end_motion


def amplitudes(batch: int) -> np.ndarray:
    return np.linspace(0.25, 0.75, batch) if batch > 1 else np.array([0.5])


def run_towjax(line, dt: float, n_steps: int, every: int, batch: int, repeats: int, chunk: int) -> dict:
    """The batch by broadcasting over a trailing case axis (leaves (C,), nodes (N - 1, 3, C)) in
    chunks of C = ``chunk`` cases, one chunk after another (``lax.map``): a whole 1000-case batch's
    intermediates spill out of the cache (measured 2x slower), and the trailing layout vectorises
    over the cases where ``vmap``'s (C, N, 3) layout does not (measured ~1.5x)."""
    x0 = jnp.asarray(te.static_nodes(line, END_A, END_B))
    chunk = min(chunk, batch) if batch % min(chunk, batch) == 0 else 1

    def cases(amplitude):  # (C,) -> fairlead tension (C, S)
        c = amplitude.shape[0]
        lines = jax.tree.map(lambda leaf: jnp.broadcast_to(leaf, (c,)), line)
        x = jnp.broadcast_to(x0[..., None], x0.shape + (c,))

        def end_motion(t):
            s = amplitude * (1 - jnp.cos(OMEGA * t))
            sd = amplitude * OMEGA * jnp.sin(OMEGA * t)
            e = jnp.asarray(DIRECTION)[:, None]
            return jnp.asarray(END_A), jnp.zeros(3), jnp.asarray(END_B)[:, None] + s * e, sd * e

        tension = te.simulate_prescribed_ends(lines, x, jnp.zeros_like(x), end_motion, dt, n_steps, every=every)[1]
        return tension[:, -1].T

    def single(amplitude):  # one case, no case axis: (1,) -> (1, S)
        tension = te.simulate_prescribed_ends(
            line, x0, jnp.zeros_like(x0), motion(amplitude[0], jnp), dt, n_steps, every=every
        )[1]
        return tension[None, :, -1]

    if batch == 1:
        fn = jax.jit(single)
    else:
        fn = jax.jit(lambda a: jax.lax.map(cases, a.reshape(-1, chunk)).reshape(batch, -1))
    amp = jnp.asarray(amplitudes(batch))
    t0 = time.perf_counter()
    compiled = fn.lower(amp).compile()
    compile_s = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(amp))
        best = min(best, time.perf_counter() - t0)
    return {"compile_s": compile_s, "run_s": best, "fairlead_tension": np.asarray(out)}


def run_moordyn(line, dt: float, t_end: float, coupling_dt: float, cases: int, tmax_ic: float = 0.0) -> dict:
    walls, tensions = [], []
    for _ in range(cases):  # MoorDyn's cost does not depend on the amplitude: every case at 0.5 m
        end_motion = motion(0.5)
        md = moordyn_line.MoorDynLine(line, END_A, END_B, dtM=dt, tmax_ic=tmax_ic)
        n = int(round(t_end / coupling_dt))
        tension = []
        t0 = time.perf_counter()
        for k in range(n):
            xa, va, xb, vb = end_motion((k + 1) * coupling_dt)
            md.step(xa, va, xb, vb, k * coupling_dt, coupling_dt)
            tension.append(md.fairlead_tension())
        walls.append(time.perf_counter() - t0)
        md.close()
        tensions.append(np.array(tension))
    return {"run_s_per_case": float(np.mean(walls)), "fairlead_tension": tensions}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--elements", type=int, default=20)
    parser.add_argument("--t-end", type=float, default=10.0, help="simulated seconds per case")
    parser.add_argument("--batch", type=int, nargs="+", default=[1, 1000])
    parser.add_argument("--moordyn-cases", type=int, default=3)
    parser.add_argument("--coupling-dt", type=float, default=0.01)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--chunk", type=int, default=50, help="cases per broadcast chunk (lax.map over chunks)")
    parser.add_argument("--quick", action="store_true", help="t-end 2 s, batches 1 and 50, 1 MoorDyn case")
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "towline_elastic"))
    args = parser.parse_args()
    if args.quick:
        args.t_end, args.batch, args.moordyn_cases, args.repeats = 2.0, [1, 50], 1, 1

    line = the_line(args.elements)
    dt_stable = float(te.stable_time_step(line))
    every = int(np.ceil(args.coupling_dt / dt_stable))
    dt = args.coupling_dt / every  # a whole number of steps per coupling step, below the stable step
    n_steps = every * int(round(args.t_end / args.coupling_dt))

    md = run_moordyn(line, dt, args.t_end, args.coupling_dt, args.moordyn_cases)
    # one more MoorDyn case, started from its own static solve (at dtM = 1e-3 s, where that solve
    # converges; not timed), for the accuracy check against towjax's case of the same amplitude
    md_ref = run_moordyn(line, 1e-3, args.t_end, args.coupling_dt, 1, tmax_ic=200.0)
    md_throughput = args.t_end / md["run_s_per_case"]  # line-seconds per wall second
    rows = []
    jax_case0 = None
    for batch in args.batch:
        r = run_towjax(line, dt, n_steps, every, batch, args.repeats, args.chunk)
        throughput = batch * args.t_end / r["run_s"]
        rows.append(
            {
                "batch": batch,
                "towjax_compile_s": r["compile_s"],
                "towjax_run_s": r["run_s"],
                "towjax_line_s_per_s": throughput,
                "moordyn_line_s_per_s": md_throughput,
                "ratio": throughput / md_throughput,
            }
        )
        if batch == 1:
            jax_case0 = r["fairlead_tension"][0]
    agreement = None
    if jax_case0 is not None:  # towjax's batch-1 case is MoorDyn's case (amplitude 0.5 m)
        ref = md_ref["fairlead_tension"][0]
        agreement = float(np.sqrt(np.mean((jax_case0 - ref) ** 2)) / np.sqrt(np.mean(ref**2)))

    result = {
        "benchmark": "towline_elastic",
        "command": "python benchmarks/towline_elastic.py " + " ".join(sys.argv[1:]),
        "towjax_version": getattr(towjax, "__version__", None),
        "jax": jax.__version__,
        "moordyn": getattr(moordyn_line.moordyn, "__version__", "2.x"),
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "device": str(jax.devices()[0]),
            "load_average": os.getloadavg(),
        },
        "line": {"elements": args.elements, "length_m": 115.0, "EA_N": float(line.axial_stiffness)},
        "t_end_s": args.t_end,
        "dt_s": dt,
        "stable_dt_s": dt_stable,
        "steps": n_steps,
        "coupling_dt_s": args.coupling_dt,
        "moordyn_cases": args.moordyn_cases,
        "moordyn_run_s_per_case": md["run_s_per_case"],
        "fairlead_tension_rms_difference_case0": agreement,
        "rows": rows,
    }
    out = Path(args.out)
    lines = [
        "# Elastic towline alone: towjax vs MoorDyn",
        "",
        f"`{result['command']}` on {result['machine']['platform']}, {result['machine']['cpus']} CPUs, "
        f"load average {result['machine']['load_average'][0]:.1f} at the end; {args.elements} elements, "
        f"RK4 at dt = {dt:.5f} s (stable step {dt_stable:.5f} s) for both codes, {args.t_end:g} s simulated per case.",
        "",
        f"MoorDyn: {md['run_s_per_case']:.3f} s per case ({args.moordyn_cases} cases, run one after another).",
        "",
        "| batch | towjax compile [s] | towjax run [s] | towjax line-s/s | MoorDyn line-s/s | ratio |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['batch']} | {r['towjax_compile_s']:.2f} | {r['towjax_run_s']:.3f} | "
            f"{r['towjax_line_s_per_s']:.1f} | {r['moordyn_line_s_per_s']:.1f} | {r['ratio']:.1f} |"
        )
    if agreement is not None:
        lines += [
            "",
            f"Fairlead tension of the 0.5 m case against MoorDyn started from its static solve "
            f"(dtM = 1e-3 s): RMS difference {100 * agreement:.2f} % of MoorDyn's.",
        ]
    write_report(out.parent, out.stem, result, lines)


if __name__ == "__main__":
    main()
