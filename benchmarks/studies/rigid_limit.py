"""The rigid-line limit: Table 5 of Fitriadhy & Yasukawa (2011) with the rigid chain and with the
elastic line (``towline.model = "elastic"``) at several axial stiffnesses, through the public
configuration path (``build_case``), one vmapped batch of the three towline lengths per model.

    PYTHONPATH=$PWD python benchmarks/studies/rigid_limit.py                  # N = 30, 650 s, EA = 1e7, 1e8, 1e9
    PYTHONPATH=$PWD python benchmarks/studies/rigid_limit.py --nodes 10 --t-end 300 --stiffness 1e7 1e9

Writes ``benchmarks/results/rigid_limit.json``: per model and length the Table 5 metrics (display
units), the relative difference of each to the rigid chain's, the fixed step and the run time;
and ``rigid_limit.md``, the same as tables, through ``benchmarks/report.py`` (``--out`` names the
folder and stem, e.g. ``--out /tmp/rl/rigid_limit``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: report.py
import report  # noqa: E402

from towjax.analysis.run import simulate_and_measure_batch  # noqa: E402
from towjax.systems.tug_towline_barge.entry import build_case  # noqa: E402
from towjax.systems.tug_towline_barge.metrics import display_metrics  # noqa: E402

LENGTHS = (1.0, 2.0, 3.0)
# the Table 5 metrics compared (display columns of tables.METRIC_CONVERSIONS)
METRICS = ("u1_mean_mps", "psi1_amplitude_deg", "psi2_amplitude_deg", "Y1_over_L1", "Y2_over_L2",
           "delta1_amplitude_deg", "psi2_period_s", "tension_tug_peak_kN", "tension_tug_mean_kN")  # fmt: skip


def config(length: float, nodes: int, t_end: float, stiffness: float | None) -> dict:
    """Table 5's case at ``length`` = l'; the rigid chain (``stiffness`` None, with the fixed-step
    rk4 at 0.05 s) or the elastic line of EA = ``stiffness`` [N] (automatic step)."""
    towline = {"length_over_L2": length, "nodes": nodes}
    sim = {"t_end_s": t_end}  # the rigid chain: the default adaptive tsit5
    if stiffness is not None:
        towline |= {"model": "elastic", "axial_stiffness_N": stiffness}
        sim = {"t_end_s": t_end}  # the automatic step (line_model)
    return {"towline": towline, "simulation": sim}


def run_table5(nodes: int, t_end: float, stiffness: float | None) -> tuple[list[dict], float, float]:
    """(display metrics per length, fixed step [s], wall time [s] incl. compilation)."""
    cases = [build_case(config(lp, nodes, t_end, stiffness)) for lp in LENGTHS]
    dts = {c.options.dt0 for c in cases}
    if len(dts) > 1:  # one batch needs one step: the smallest (each is a divisor of save_dt)
        import dataclasses

        dt = min(dts)
        cases = [dataclasses.replace(c, options=dataclasses.replace(c.options, dt0=dt)) for c in cases]
    systems = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.system for c in cases])
    y0s = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.initial_state for c in cases])
    t0 = time.perf_counter()
    traj, metrics = simulate_and_measure_batch(systems, y0s, cases[0].window_start, cases[0].options)
    metrics = jax.tree.map(np.asarray, metrics)
    wall = time.perf_counter() - t0
    assert np.all(np.asarray(traj.status) == 0), traj.status
    out = []
    for i, c in enumerate(cases):
        m = display_metrics({k: v[i] for k, v in metrics.items()}, float(c.system.tug.length),
                            float(c.system.barge.length))  # fmt: skip
        out.append({k: m[k] for k in METRICS})
    return out, cases[0].options.dt0, wall


def markdown(result: dict, command: str) -> list[str]:
    """The report's lines: per model, Table 5's metrics at each length (the elastic lines with
    each metric's relative difference to the rigid chain's, in %)."""
    lines = ["# The rigid-line limit: Table 5 with the rigid chain and the elastic line", "",
             f"`{command}`: N = {result['nodes']}, {result['t_end_s']:g} s, l' = "
             + ", ".join(f"{lp:g}" for lp in result["lengths_over_L2"]) + ".", ""]  # fmt: skip
    for name, model in result["models"].items():
        lines += [f"## {name}: step {model['dt_s']:g} s, {model['wall_s']:.1f} s wall", "",
                  "| l' | " + " | ".join(METRICS) + " |", "|---|" + "---|" * len(METRICS)]  # fmt: skip
        diffs = model.get("relative_difference")
        for i, (lp, m) in enumerate(zip(result["lengths_over_L2"], model["metrics"], strict=True)):
            cells = [f"{m[k]:.4g}" + (f" ({100 * diffs[i][k]:+.3f} %)" if diffs else "") for k in METRICS]
            lines.append(f"| {lp:g} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--nodes", type=int, default=30)
    ap.add_argument("--t-end", type=float, default=650.0)
    ap.add_argument("--stiffness", type=float, nargs="+", default=[1e7, 1e8, 1e9])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "results" / "rigid_limit"),
                    help="folder and stem of the .json and .md (a .json suffix is dropped)")  # fmt: skip
    args = ap.parse_args(argv)
    result = {"nodes": args.nodes, "t_end_s": args.t_end, "lengths_over_L2": list(LENGTHS), "models": {}}
    rigid, dt, wall = run_table5(args.nodes, args.t_end, None)
    result["models"]["rigid"] = {"metrics": rigid, "dt_s": dt, "wall_s": wall}
    print(f"rigid: dt {dt:g} s, {wall:.1f} s", flush=True)
    for ea in args.stiffness:
        m, dt, wall = run_table5(args.nodes, args.t_end, ea)
        diff = [{k: (e[k] - r[k]) / abs(r[k]) for k in METRICS} for e, r in zip(m, rigid, strict=True)]
        result["models"][f"elastic_{ea:g}"] = {"axial_stiffness_N": ea, "metrics": m, "relative_difference": diff,
                                               "dt_s": dt, "wall_s": wall}  # fmt: skip
        worst = max(abs(v) for d in diff for v in d.values())
        print(f"elastic EA = {ea:g} N: dt {dt:g} s, {wall:.1f} s, largest |difference| {worst:.3%}", flush=True)
    out = Path(args.out)
    out = out.with_suffix("") if out.suffix == ".json" else out
    args_given = argv if argv is not None else sys.argv[1:]
    command = " ".join(["python", "benchmarks/studies/rigid_limit.py", *args_given])
    report.write_report(out.parent, out.name, result, markdown(result, command), echo=False)
    print(f"wrote {out}.json and {out}.md")


if __name__ == "__main__":
    main()
