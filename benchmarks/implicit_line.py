"""Explicit RK4 against the implicit line (issue 31), in one run: the line alone at batch 1 and
1,000, MoorDyn-C, and the seed 001 default case.

- The line alone: ``benchmarks/towline_elastic.py``'s case (the seed 001 towline with 20
  elements, one 0.040 m diameter, end b moved harmonically 0.25-0.75 m along (-1, 0.3, 0.5) with a
  6 s period). RK4 (``towline_elastic.simulate_prescribed_ends``) at its stable step divided to the
  0.01 s coupling step; the implicit step (``towline_implicit.simulate_prescribed_ends_implicit``,
  generalised-alpha rho_inf = 0.5, 2 Newton iterations) at ``--implicit-dt``; both broadcasting
  over a trailing case axis in chunks (``lax.map``); compile timed apart, the run the best of
  ``--repeats``. MoorDyn-C (RK4 at the same stable step, one case after another) when ``moordyn``
  imports. Agreement: the RMS difference of the fairlead tension of the 0.5 m case (every 0.1 s)
  between the implicit and the RK4 run.
- The seed 001 default case: the 45 deg port course change after 300 s straight running, 600 s,
  11 elements, through ``simulate_and_measure`` with ``simulation.integrator = "rk4"`` (0.5 s / 69
  = 7.25 ms) and ``"implicit"`` (``--seed001-dt``, default the system's 0.025 s); each metric's
  relative difference; the seed 001 runs also at twice that step.

- Seed 000's ships on the elastic line (``towline.model = "elastic"``, EA = 1e8 N, ``--seed000-nodes``
  nodes, Table 5's 650 s): a batch of ``--seed000-batch`` cases with towline lengths spread over
  l' = 1-3, RK4 at the shortest line's stable step against ``simulation.integrator = "implicit"``
  at 0.05 s (the default) and 0.1 s, through ``simulate_and_measure_batch``; compile timed apart,
  the run the best of the rounds; each Table 5 metric's largest relative difference over the cases.

Ratios are of times measured in this process. Writes benchmarks/results/implicit_line.json and .md.

    python benchmarks/implicit_line.py [--t-end 10] [--batch 1 1000] [--implicit-dt 0.05] [--quick]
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

from towjax.physics import towline_elastic as te
from towjax.physics import towline_implicit as ti

jax.config.update("jax_enable_x64", True)

sys.path.insert(0, str(Path(__file__).resolve().parent))
import towline_elastic as bench  # noqa: E402
from report import write_report  # noqa: E402

SAMPLE = 0.1  # s, the tension samples compared


def run_line(simulate, line, dt: float, n_steps: int, every: int, batch: int, repeats: int, chunk: int) -> dict:
    """``bench.run_towjax`` with the integrator ``simulate`` (a ``simulate_prescribed_ends`` call shape)."""
    x0 = jnp.asarray(te.static_nodes(line, bench.END_A, bench.END_B))
    chunk = min(chunk, batch) if batch % min(chunk, batch) == 0 else 1

    def cases(amplitude):
        c = amplitude.shape[0]
        lines = jax.tree.map(lambda leaf: jnp.broadcast_to(leaf, (c,)), line)
        x = jnp.broadcast_to(x0[..., None], x0.shape + (c,))

        def end_motion(t):
            s = amplitude * (1 - jnp.cos(bench.OMEGA * t))
            sd = amplitude * bench.OMEGA * jnp.sin(bench.OMEGA * t)
            e = jnp.asarray(bench.DIRECTION)[:, None]
            return jnp.asarray(bench.END_A), jnp.zeros(3), jnp.asarray(bench.END_B)[:, None] + s * e, sd * e

        return simulate(lines, x, jnp.zeros_like(x), end_motion, dt, n_steps, every=every)[1][:, -1].T

    def single(amplitude):
        tension = simulate(line, x0, jnp.zeros_like(x0), bench.motion(amplitude[0], jnp), dt, n_steps, every=every)[1]
        return tension[None, :, -1]

    def batched(a):
        return jax.lax.map(cases, a.reshape(-1, chunk)).reshape(batch, -1)

    fn = jax.jit(single) if batch == 1 else jax.jit(batched)
    amp = jnp.asarray(bench.amplitudes(batch))
    t0 = time.perf_counter()
    compiled = fn.lower(amp).compile()
    compile_s = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(amp))
        best = min(best, time.perf_counter() - t0)
    return {"compile_s": compile_s, "run_s": best, "fairlead_tension": np.asarray(out)}


def seed001(implicit_dts: list[float], t_end: float, start: float, repeats: int) -> dict:
    """RK4 and the implicit step at each of ``implicit_dts``: each compiled once, then run
    ``repeats`` rounds one after the other (the best of each kept), so that a change of the shared
    machine's load falls on all of them alike."""
    import towjax.systems.tug_towline_barge.scenario as scenario
    from towjax.analysis.run import simulate_and_measure
    from towjax.core import registry

    conf = registry.get("yoon_kim_2012").configuration
    runs = {}
    for name, integrator, h in [("rk4", "rk4", None)] + [(f"implicit_{h:g}", "implicit", h) for h in implicit_dts]:
        cfg = scenario.merge(dict(conf.defaults), {})
        cfg["manoeuvre"] = {**cfg["manoeuvre"], "type": "course_change", "start_s": start}
        sim = {"t_end_s": t_end, "integrator": integrator} | ({"implicit_dt_s": h} if h else {})
        cfg["simulation"] = {**cfg["simulation"], **sim}
        case = conf.build_case(cfg, 0)
        fn = jax.jit(lambda s, y, o=case.options: simulate_and_measure(s, y, 0.0, o))
        t0 = time.perf_counter()
        compiled = fn.lower(case.system, case.initial_state).compile()
        runs[name] = {"dt_s": case.options.dt0, "compile_s": time.perf_counter() - t0, "run_s": np.inf,
                      "fn": compiled, "args": (case.system, case.initial_state)}  # fmt: skip
    for r, (traj, metrics) in _best_of_rounds(runs, repeats):
        r["status"] = int(traj.status)
        r["metrics"] = {k: float(v) for k, v in metrics.items()}
    return {k: {kk: vv for kk, vv in r.items() if kk not in ("fn", "args")} for k, r in runs.items()}


def _best_of_rounds(runs: dict, repeats: int) -> list:
    """Run each compiled ``runs[name]["fn"](*runs[name]["args"])`` ``repeats`` rounds, one after
    the other, keeping each one's best time in ``run_s``; returns (run, its last output) pairs."""
    last = {}
    for _ in range(repeats):
        for name, r in runs.items():
            t0 = time.perf_counter()
            last[name] = jax.block_until_ready(r["fn"](*r["args"]))
            r["run_s"] = min(r["run_s"], time.perf_counter() - t0)
    return [(runs[name], out) for name, out in last.items()]


SEED000_METRICS = ("u1_mean_mps", "tension_tug_mean_kN", "tension_tug_peak_kN", "tension_barge_mean_kN",
                   "tension_barge_peak_kN", "psi2_amplitude_deg", "Y2_over_L2", "psi1_amplitude_deg",
                   "delta1_amplitude_deg")  # fmt: skip


def seed000(implicit_dts: list[float], t_end: float, nodes: int, batch: int, repeats: int) -> dict:
    """Seed 000's elastic-line tow, RK4 against the implicit steps (module docstring): each
    compiled once, then run ``repeats`` rounds one after the other (the best of each kept)."""
    from towjax.analysis.run import simulate_and_measure_batch
    from towjax.systems.tug_towline_barge.entry import build_case
    from towjax.systems.tug_towline_barge.metrics import display_metrics

    lengths = np.linspace(1.0, 3.0, batch)

    def config(lp: float, sim: dict) -> dict:
        return {"towline": {"length_over_L2": float(lp), "nodes": nodes, "model": "elastic", "axial_stiffness_N": 1e8},
                "simulation": {"t_end_s": t_end, **sim}}  # fmt: skip

    dt = min(build_case(config(lp, {})).options.dt0 for lp in lengths)
    variants = [("rk4", {"solver": "rk4", "adaptive": False, "dt0_s": dt})]
    variants += [(f"implicit_{h:g}", {"integrator": "implicit", "implicit_dt_s": h}) for h in implicit_dts]
    runs = {}
    for name, sim in variants:
        cases = [build_case(config(lp, sim)) for lp in lengths]
        systems = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.system for c in cases])
        y0s = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.initial_state for c in cases])
        fn = jax.jit(lambda s, y, o=cases[0].options, w=cases[0].window_start: simulate_and_measure_batch(s, y, w, o))
        t0 = time.perf_counter()
        compiled = fn.lower(systems, y0s).compile()
        runs[name] = {"dt_s": cases[0].options.dt0, "compile_s": time.perf_counter() - t0, "run_s": np.inf,
                      "fn": compiled, "args": (systems, y0s), "dims": (float(cases[0].system.tug.length),
                                                                      float(cases[0].system.barge.length))}  # fmt: skip
    for r, (traj, metrics) in _best_of_rounds(runs, repeats):
        r["status"] = [int(v) for v in np.asarray(traj.status)]
        r["metrics"] = [display_metrics({k: np.asarray(v)[i] for k, v in metrics.items()}, *r["dims"])
                        for i in range(batch)]  # fmt: skip
    ref = runs["rk4"]["metrics"]
    for r in runs.values():
        r["worst"] = {k: max(abs(m[k] / a[k] - 1.0) for m, a in zip(r["metrics"], ref, strict=True))
                      for k in SEED000_METRICS}  # fmt: skip
        r["metrics"] = [{k: float(m[k]) for k in SEED000_METRICS} for m in r["metrics"]]
    return {k: {kk: vv for kk, vv in r.items() if kk not in ("fn", "args", "dims")} for k, r in runs.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--elements", type=int, default=20)
    parser.add_argument("--t-end", type=float, default=10.0, help="simulated seconds per line case")
    parser.add_argument("--batch", type=int, nargs="+", default=[1, 1000])
    parser.add_argument("--implicit-dt", type=float, default=0.05)
    parser.add_argument("--moordyn-cases", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--chunk", type=int, default=50)
    parser.add_argument("--seed001-t-end", type=float, default=600.0)
    parser.add_argument("--seed001-dt", type=float, default=None, help="default: the system's implicit_dt_s")
    parser.add_argument("--seed000-nodes", type=int, default=30)
    parser.add_argument("--seed000-batch", type=int, default=8)
    parser.add_argument("--seed000-t-end", type=float, default=650.0)
    parser.add_argument("--quick", action="store_true",
                        help="t-end 2 s, batches 1 and 50, seed 001 for 100 s, seed 000 for 100 s at N = 6")
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "implicit_line"))
    args = parser.parse_args()
    if args.quick:
        args.t_end, args.batch, args.moordyn_cases, args.repeats, args.seed001_t_end = 2.0, [1, 50], 1, 1, 100.0
        args.seed000_nodes, args.seed000_batch, args.seed000_t_end = 6, 3, 100.0

    line = bench.the_line(args.elements)
    dt_stable = float(te.stable_time_step(line))
    per_sample = int(np.ceil(SAMPLE / dt_stable))
    dt_rk4 = SAMPLE / per_sample
    n_rk4 = per_sample * int(round(args.t_end / SAMPLE))
    h = args.implicit_dt
    per_sample_implicit = int(round(SAMPLE / h))
    n_implicit = per_sample_implicit * int(round(args.t_end / SAMPLE))

    try:
        md = bench.run_moordyn(line, dt_rk4, args.t_end, 0.01, args.moordyn_cases)
        md_line_s = args.t_end / md["run_s_per_case"]
    except ImportError:  # moordyn not installed
        md_line_s = None
    rows = []
    for batch in args.batch:
        r = run_line(te.simulate_prescribed_ends, line, dt_rk4, n_rk4, per_sample, batch, args.repeats, args.chunk)
        i = run_line(ti.simulate_prescribed_ends_implicit, line, h, n_implicit, per_sample_implicit, batch,
                     args.repeats, args.chunk)  # fmt: skip
        ref, imp = r["fairlead_tension"], i["fairlead_tension"]
        rms = np.sqrt(np.mean((imp - ref) ** 2, axis=1)) / np.sqrt(np.mean(ref**2, axis=1))
        rows.append({
            "batch": batch, "rk4_compile_s": r["compile_s"], "rk4_run_s": r["run_s"],
            "implicit_compile_s": i["compile_s"], "implicit_run_s": i["run_s"],
            "speedup": r["run_s"] / i["run_s"], "rms_max": float(np.max(rms)),
            "rk4_line_s_per_s": batch * args.t_end / r["run_s"],
            "implicit_line_s_per_s": batch * args.t_end / i["run_s"],
        })  # fmt: skip
    from towjax.systems.yoon_kim_2012.entry import IMPLICIT_DT

    dts = sorted({args.seed001_dt or IMPLICIT_DT, 2 * (args.seed001_dt or IMPLICIT_DT)})
    system = seed001(dts, args.seed001_t_end, min(300.0, args.seed001_t_end / 2), max(args.repeats, 3))
    from towjax.systems.tug_towline_barge.model_elastic import IMPLICIT_DT as SEED000_DT

    ships = seed000([SEED000_DT, 2 * SEED000_DT], args.seed000_t_end, args.seed000_nodes, args.seed000_batch,
                    max(args.repeats, 2))  # fmt: skip

    result = {
        "benchmark": "implicit_line",
        "command": "python benchmarks/implicit_line.py " + " ".join(sys.argv[1:]),
        "jax": jax.__version__,
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "load_average": os.getloadavg()},
        "elements": args.elements, "t_end_s": args.t_end, "rk4_dt_s": dt_rk4, "stable_dt_s": dt_stable,
        "implicit_dt_s": h, "step_ratio": h / dt_rk4, "moordyn_line_s_per_s": md_line_s, "rows": rows,
        "seed001": system, "seed000": ships,
    }  # fmt: skip
    out = Path(args.out)
    text = [
        "# Explicit RK4 against the implicit line (issue 31)",
        "",
        f"`{result['command']}` on {result['machine']['platform']}, {result['machine']['cpus']} CPUs, load average "
        f"{result['machine']['load_average'][0]:.1f} at the end. The line alone: {args.elements} elements, "
        f"{args.t_end:g} s per case; RK4 at {dt_rk4 * 1e3:.2f} ms (stable step {dt_stable * 1e3:.2f} ms), "
        f"implicit (generalised-alpha, rho_inf = 0.5, 2 Newton iterations) at {h * 1e3:.0f} ms "
        f"({h / dt_rk4:.0f} times the step).",
        "",
        "| batch | RK4 run [s] | implicit run [s] | speed-up | RK4 line-s/s | implicit line-s/s | implicit / MoorDyn "
        "| tension RMS difference (worst case) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        md_ratio = f"{r['implicit_line_s_per_s'] / md_line_s:.1f}" if md_line_s else "n/a"
        text.append(f"| {r['batch']} | {r['rk4_run_s']:.3f} | {r['implicit_run_s']:.3f} | {r['speedup']:.2f} | "
                    f"{r['rk4_line_s_per_s']:.1f} | {r['implicit_line_s_per_s']:.1f} | {md_ratio} | "
                    f"{100 * r['rms_max']:.2f} % |")  # fmt: skip
    text += ["", f"MoorDyn-C (RK4 at {dt_rk4 * 1e3:.2f} ms, cases one after another): "
             + (f"{md_line_s:.1f} line-s/s." if md_line_s else "not installed here.")]  # fmt: skip
    rk = system["rk4"]
    text += [
        "",
        f"Seed 001 default case (45 deg port course change at {min(300.0, args.seed001_t_end / 2):g} s, "
        f"{args.seed001_t_end:g} s, 11 elements), best of {max(args.repeats, 3)} rounds run one after the other: "
        f"RK4 at {rk['dt_s'] * 1e3:.2f} ms {rk['run_s']:.2f} s ({rk['compile_s']:.0f} s compile).",
        "",
        "| implicit step | run [s] | compile [s] | speed-up | largest metric difference (onset excepted) | onset [s] |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for name, im in system.items():
        if name == "rk4":
            continue
        diffs = {k: (im["metrics"][k] - a) / abs(a) for k, a in rk["metrics"].items()
                 if np.isfinite(a) and a != 0.0 and k != "tension_onset_time"}  # fmt: skip
        worst = max(diffs, key=lambda k: abs(diffs[k]))
        onset, onset_rk4 = im["metrics"]["tension_onset_time"], rk["metrics"]["tension_onset_time"]
        text.append(f"| {im['dt_s'] * 1e3:.0f} ms | {im['run_s']:.2f} | {im['compile_s']:.0f} | "
                    f"{rk['run_s'] / im['run_s']:.2f} | {100 * diffs[worst]:+.2f} % ({worst}) | "
                    f"{onset:g} (RK4 {onset_rk4:g}) |")  # fmt: skip
    im = system[f"implicit_{dts[0]:g}"]
    text += ["", f"Every metric at {im['dt_s'] * 1e3:.0f} ms:", "", "| metric | RK4 | implicit | difference |",
             "|---|---:|---:|---:|"]  # fmt: skip
    for k, a in rk["metrics"].items():
        b = im["metrics"][k]
        if np.isfinite(a) and a != 0.0:
            text.append(f"| {k} | {a:.5g} | {b:.5g} | {100 * (b - a) / abs(a):+.2f} % |")
    rk = ships["rk4"]
    text += [
        "",
        f"Seed 000's ships on the elastic line (EA = 1e8 N, {args.seed000_nodes} nodes, {args.seed000_t_end:g} s, "
        f"{args.seed000_batch} cases at l' = 1-3 in one batch), best of {max(args.repeats, 2)} rounds: RK4 at the "
        f"shortest line's stable step {rk['dt_s'] * 1e3:.2f} ms {rk['run_s']:.2f} s ({rk['compile_s']:.0f} s compile).",
        "",
        "| implicit step | run [s] | compile [s] | speed-up | largest Table 5 metric difference over the cases |",
        "|---:|---:|---:|---:|---:|",
    ]
    for name, im in ships.items():
        if name == "rk4":
            continue
        worst = max(im["worst"], key=im["worst"].get)
        text.append(f"| {im['dt_s'] * 1e3:.0f} ms | {im['run_s']:.2f} | {im['compile_s']:.0f} | "
                    f"{rk['run_s'] / im['run_s']:.2f} | {100 * im['worst'][worst]:.2f} % ({worst}) |")  # fmt: skip
    write_report(out.parent, out.stem, result, text)


if __name__ == "__main__":
    main()
