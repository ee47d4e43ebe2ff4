"""The arithmetic bound of the elastic line's right-hand side against issue 12's target of 100 times
MoorDyn's throughput at batch 1,000.

    python benchmarks/archive/towline_bound.py [--elements 20]

Counts the operations of one ``physics.towline_elastic.line_derivatives`` call on the line of
``benchmarks/towline_elastic.py`` (``jax_paths.count_ops``: the jaxpr after CSE, by class) and
prices them at this machine's float64 rates as the benchmark suite's arithmetic section measured
them on both cores (``benchmarks/results/suite.json``, ``arithmetic.dtypes.float64.rates_per_s``;
rerun ``python benchmarks/suite.py`` to refresh them). The result, ns per node and right-hand
side at the bound, is set against what the target needs: MoorDyn's measured cost per node and
right-hand side (``benchmarks/results/towline_elastic.json``: its wall time per RK4 step over
4 right-hand sides and N + 1 nodes) divided by 100. Writes ``benchmarks/results/towline_bound.{json,md}``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402

HERE = Path(__file__).resolve().parent
BENCH = HERE.parent  # benchmarks/: the suite, its tools, results/
sys.path[:0] = [str(HERE), str(BENCH)]

import jax_paths as jp  # noqa: E402
import report  # noqa: E402
import towline_elastic as tb  # noqa: E402

from towjax.physics import towline_elastic as te  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--elements", type=int, default=20)
    ap.add_argument("--out", default=str(BENCH / "results"))
    a = ap.parse_args()
    line = tb.the_line(a.elements)
    x0 = jnp.asarray(te.static_nodes(line, tb.END_A, tb.END_B))
    end_a, end_b, zero = jnp.asarray(tb.END_A), jnp.asarray(tb.END_B), jnp.zeros(3)
    def rhs(x, v):
        return te.line_derivatives(line, x, v, end_a, zero, end_b, zero)

    counts = jp.count_ops(rhs, x0, jnp.zeros_like(x0))
    rates = json.loads((BENCH / "results" / "suite.json").read_text())["arithmetic"]["dtypes"]["float64"]["rates_per_s"]
    nodes = a.elements + 1
    bound = {k: 1e9 * v / nodes for k, v in jp.bound_seconds(counts, rates).items()}
    md = json.loads((BENCH / "results" / "towline_elastic.json").read_text())
    per_node = None
    if md.get("line", {}).get("elements") == a.elements:  # MoorDyn's RK4: 4 right-hand sides per step
        per_node = 1e9 * md["moordyn_run_s_per_case"] / (md["steps"] * 4 * nodes)
    rec = {"elements": a.elements, "nodes": nodes,
           "counts": {k: v for k, v in counts.items() if k not in ("loops", "unknown")},
           "counts_per_node": {k: v / nodes for k, v in counts.items() if isinstance(v, int | float)},
           "rates_per_s": rates, "bound_ns_per_node_rhs": bound, "moordyn_ns_per_node_rhs": per_node,
           "target_ns_per_node_rhs": None if per_node is None else per_node / 100.0}  # fmt: skip
    L = [f"`python benchmarks/archive/towline_bound.py --elements {a.elements}`: one `line_derivatives` call, "
         f"{nodes} nodes, "
         "priced at the suite's float64 rates on both cores (`results/suite.json`):", "",
         "| class | operations | per node | ns per node at the bound |", "|---|---|---|---|"]  # fmt: skip
    for k in ("addmul", "compare", "div", "sqrt"):
        L.append(f"| {k} | {counts.get(k, 0)} | {counts.get(k, 0) / nodes:.1f} | {bound.get(k, 0.0):.2f} |")
    L.append(f"| total | | | {bound['total']:.2f} |")
    one_div = bound["total"] - bound["div"] + bound["div"] * nodes / max(counts["div"], 1)
    if per_node is not None:
        L += ["", f"MoorDyn: {per_node:.0f} ns per node and right-hand side (measured, `towline_elastic.json`); "
              f"100 x its throughput needs {per_node / 100:.2f} ns, "
              f"{bound['total'] / (per_node / 100):.1f} x below the bound: at most "
              f"{per_node / bound['total']:.0f} x MoorDyn with these operation counts even for a kernel at peak rates. "
              f"A formulation with one division per node (reciprocals of the segment lengths and masses reused) "
              f"would be priced at {one_div:.2f} ns,"
              + (" still above the target" if one_div > per_node / 100 else " within the target")
              + ", and that for a kernel running every operation at the machine's peak "
              "(the seed 000 engine reaches 19 % of its bound)."]  # fmt: skip
    rec["bound_one_division_per_node_ns"] = one_div
    report.write_report(a.out, "towline_bound", rec, L)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
