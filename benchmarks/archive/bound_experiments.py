"""Closer to the arithmetic bound (issue 17): restructurings of the seed 000 right-hand side that
were tried against the engine, measured in one run, and where the time of one right-hand side goes.

    python benchmarks/archive/bound_experiments.py [--rounds 2] [--batch 1000] [--window 10]

Part 1, variants of the engine. Each runs in its own subprocess (a patched module global must be
traced fresh): the suite's engine path (``jax_paths.rk4_batch``, fixed-step RK4, float64, case
axis last, l' over [1, 3], dt = 1/7 s, one device), compile apart, best of up to 5 runs of 3 s in
all, interleaved rounds (A, B, C, A, B, C) so that a change of the machine's load hits all alike;
each run carries its load record (``load_monitor``). Outputs (metrics) are compared with the
engine's own; a variant is only worth keeping if it agrees to round-off and is faster.

- ``engine``: towjax as it is (``physics.numerics``: the recurrences as ``lax.scan`` loops over
  the rows, the segment angles' sines and cosines stored once behind a one-trip while loop);
- ``trig behind optimization_barrier``: ``sincos_stored`` with ``lax.optimization_barrier``
  instead of the while loop (a cheaper-looking fusion barrier);
- ``recurrences unrolled``: the prefix sums and the Thomas solve unrolled in Python (no while
  loops; each row a few (B,) operations);
- ``tridiagonal by cyclic reduction``: ``solve_cyclic_reduction`` below (log2 n levels of
  strided, fusible operations on whole (n, B) arrays instead of n loop trips; Gaussian
  elimination in odd-even order, stable for the chain's definite matrix as Thomas is);
- ``prefix sums as a matmul``: cumulative sums as one dot with a lower-triangular matrix of ones;
- ``engine in chunks of K``: the batch as a ``lax.map`` over chunks of K cases (smaller arrays,
  closer to the L1/L2 caches, K-fold more kernel launches).

Part 2, where the time goes: parts of one right-hand side (B cases, case axis last) jitted apart,
best of 5 x 200 calls: the whole ``vector_field``; the two ships' MMG forces; the stored sines and
cosines of the N + 1 segment angles against the plain polynomial ``sincos`` and ``jnp.sin/cos``;
the prefix sums; the Thomas solve on prebuilt inputs; one elementwise multiply-add of an (N+1, B)
array (the cost of a single memory pass) and an empty call (dispatch).

Writes benchmarks/results/bound_experiments.{json,md}.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
BENCH = HERE.parent  # benchmarks/: the suite, its tools, results/
sys.path[:0] = [str(HERE), str(BENCH)]

import report  # noqa: E402
import variant_rounds  # noqa: E402

VARIANTS = {
    "engine": {},
    "trig behind optimization_barrier": {"barrier": True},
    "recurrences unrolled": {"unroll": True},
    "tridiagonal by cyclic reduction": {"cr": True},
    "prefix sums as a matmul": {"matmul": True},
    "engine in chunks of 250": {"chunk": 250},
    "engine in chunks of 125": {"chunk": 125},
}


def solve_cyclic_reduction(off, diag, rhs):
    """x with A x = rhs, A symmetric tridiagonal (``numerics.solve_symmetric_tridiagonal``'s
    arguments), by cyclic reduction: the system is padded with identity rows to 2^k - 1 rows; each
    level eliminates the even rows' unknowns from the odd rows (halving the system), then the even
    rows are solved from the odd rows' solution. O(n) work in 2 log2 n levels."""
    import jax.numpy as jnp

    n = diag.shape[0]
    m = 1
    while m < n:
        m = 2 * m + 1
    dtype = jnp.result_type(off, diag, rhs)

    def pad(x, value):
        return x if m == n else jnp.concatenate([x, jnp.full((m - n,) + x.shape[1:], value, dtype)])

    d, r = pad(jnp.broadcast_to(diag, rhs.shape).astype(dtype), 1.0), pad(rhs.astype(dtype), 0.0)
    o = pad(jnp.broadcast_to(off, (n - 1,) + rhs.shape[1:]).astype(dtype), 0.0)
    zero = jnp.zeros_like(d[:1])
    return _reduce(jnp.concatenate([zero, o]), d, jnp.concatenate([o, zero]), r)[:n]


def _reduce(a, d, c, r):
    import jax.numpy as jnp

    m = d.shape[0]
    if m == 1:
        return r / d
    ae, de, ce, re = a[0::2], d[0::2], c[0::2], r[0::2]
    ao, do, co, ro = a[1::2], d[1::2], c[1::2], r[1::2]
    inv = 1.0 / de
    al, ga = -ao * inv[:-1], -co * inv[1:]
    x_odd = _reduce(al * ae[:-1], do + al * ce[:-1] + ga * ae[1:], ga * ce[1:], ro + al * re[:-1] + ga * re[1:])
    zero = jnp.zeros_like(x_odd[:1])
    x_e = (re - ae * jnp.concatenate([zero, x_odd]) - ce * jnp.concatenate([x_odd, zero])) * inv
    inter = jnp.stack([x_e[:-1], x_odd], axis=1).reshape((m - 1,) + x_e.shape[1:])
    return jnp.concatenate([inter, x_e[-1:]])


def _unrolled_prefix_sum(x):
    import jax
    import jax.numpy as jnp

    n = jax.tree.leaves(x)[0].shape[0]
    acc = jax.tree.map(lambda a: a[0], x)
    rows = [acc]
    for i in range(1, n):
        acc = jax.tree.map(lambda s, a, i=i: s + a[i], acc, x)
        rows.append(acc)
    return jax.tree.map(lambda *r: jnp.stack(r), *rows)


def _unrolled_thomas(off, diag, rhs):
    import jax.numpy as jnp

    n = diag.shape[0]
    cps, dps, cp, dp = [], [], 0.0, 0.0
    for k in range(n):
        lo = off[k - 1] if k > 0 else 0.0
        inv = 1.0 / (diag[k] - lo * cp)
        cp, dp = (off[k] if k < n - 1 else 0.0) * inv, (rhs[k] - lo * dp) * inv
        cps.append(cp)
        dps.append(dp)
    x = [None] * n
    x[-1] = dps[-1]
    for k in range(n - 2, -1, -1):
        x[k] = dps[k] - cps[k] * x[k + 1]
    return jnp.stack(x)


def _matmul_prefix_sum(x):
    import jax
    import jax.numpy as jnp

    def one(a):
        lower = jnp.tril(jnp.ones((a.shape[0], a.shape[0]), a.dtype))
        return jnp.tensordot(lower, a, axes=1, precision="highest")

    return jax.tree.map(one, x)


def _patch(spec: dict) -> None:
    import jax

    import towjax.physics.numerics as nu
    import towjax.systems.tug_towline_barge.model as mo

    if spec.get("barrier"):

        @jax.custom_jvp
        def stored(*angles):
            return jax.lax.optimization_barrier(tuple(nu.sincos(x) for x in angles))

        @stored.defjvp
        def _jvp(primals, tangents):
            out = stored(*primals)
            return out, tuple((c * da, -s * da) for (s, c), da in zip(out, tangents, strict=True))

        mo.sincos_stored = stored
    if spec.get("unroll"):
        mo.prefix_sum, mo.solve_symmetric_tridiagonal = _unrolled_prefix_sum, _unrolled_thomas
    if spec.get("cr"):
        mo.solve_symmetric_tridiagonal = solve_cyclic_reduction
    if spec.get("matmul"):
        mo.prefix_sum = _matmul_prefix_sum


def worker(name: str, batch: int, window: float, out_npz: str) -> None:
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax_paths
    import load_monitor as lm
    import numpy as np
    import suite

    spec = VARIANTS[name]
    _patch(spec)
    if "chunk" in spec:
        jax_paths.ENGINE_CHUNK = spec["chunk"]
    base, S, Y = suite.towjax_batch(suite.lengths(batch), t_end=window)
    t0 = time.perf_counter()
    exe = jax.jit(lambda s, y, ws: jax_paths.rk4_batch.__wrapped__(s, y, ws, t_end=window, dt=1.0 / 7.0))
    exe = exe.lower(S, Y, base.window_start).compile()
    compile_s = time.perf_counter() - t0
    hlo = exe.as_text()
    mon = lm.Monitor()
    run, (_, metrics) = suite.timed(exe, S, Y, base.window_start, min_total=3.0, max_repeats=5)
    load = mon.stop()
    np.savez(out_npz, **{k: np.asarray(v) for k, v in metrics.items()})
    print("RESULT" + json.dumps({"compile_s": compile_s, "us_per_case_second": 1e6 * run / (batch * window),
                                 "fusions": hlo.count(" fusion("), "while_loops": hlo.count(" while("),
                                 "load": load}))  # fmt: skip


def parts(batch: int) -> list[dict]:
    """Part 2 (in this process): best us per call of pieces of one right-hand side."""
    import jax
    import jax.numpy as jnp
    import load_monitor as lm
    import suite

    import towjax.systems.tug_towline_barge.model as mo
    from towjax.analysis import fixed_step
    from towjax.physics.numerics import prefix_sum, sincos, sincos_stored, solve_symmetric_tridiagonal

    _, S, Y = suite.towjax_batch(suite.lengths(batch), t_end=10.0)
    s, y = fixed_step.cases_last(S), fixed_step.cases_last(Y)
    N = int(s.towline.n_nodes)
    th, rates = y.q[3 : 4 + N], y.q_dot[3 : 4 + N]
    off, diag = 0.3 * jnp.cos(th[1:]), -2.0 - th * th  # prebuilt inputs of a definite chain-like matrix
    u, v, r = y.q_dot[0], y.q_dot[1], y.q_dot[2]
    def ships(s, y):
        w2 = jnp.stack([u, v, r, 0.9 * u, 0.5 * v, r])
        return mo.tug_hydrodynamic_forces(s, w2[:3], y.rudder_angle), mo.barge_hydrodynamic_forces(s, w2)

    pieces = {
        "whole right-hand side (vector_field)": (lambda s, y: mo.vector_field(0.0, y, s), (s, y)),
        "both ships' MMG forces (hull, propeller, rudder)": (ships, (s, y)),
        "sin, cos of N + 1 angles, stored (sincos_stored)": (lambda t: sincos_stored(t), (th,)),
        "sin, cos of N + 1 angles, polynomial (sincos)": (lambda t: sincos(t), (th,)),
        "sin, cos of N + 1 angles, jnp.sin / jnp.cos": (lambda t: (jnp.sin(t), jnp.cos(t)), (th,)),
        "prefix sums of two (N + 1, B) arrays (scan)": (lambda a, b: prefix_sum((a, b)), (th, rates)),
        "Thomas solve, prebuilt inputs (scan)": (solve_symmetric_tridiagonal, (off, diag, rates)),
        "cyclic reduction, prebuilt inputs": (solve_cyclic_reduction, (off, diag, rates)),
        "one multiply-add of an (N + 1, B) array": (lambda a, b: a * b + a, (th, rates)),
        "empty call (dispatch)": (lambda a: a[0] + 1.0, (th,)),
    }
    rows = []
    for name, (fn, args) in pieces.items():
        exe = jax.jit(fn).lower(*args).compile()
        jax.block_until_ready(exe(*args))
        mon = lm.Monitor()
        best = float("inf")
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(200):
                out = exe(*args)
            jax.block_until_ready(out)
            best = min(best, (time.perf_counter() - t0) / 200)
        rows.append({"part": name, "us_per_call": 1e6 * best, "fusions": exe.as_text().count(" fusion("),
                     "load": mon.stop()})  # fmt: skip
        print(f"{name}: {1e6 * best:.1f} us", flush=True)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    variant_rounds.add_arguments(ap, BENCH / "results")
    ap.add_argument("--worker", nargs=2, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        worker(a.worker[0], a.batch, a.window, a.worker[1])
        return 0
    out_dir = Path(a.out)
    out_dir.mkdir(parents=True, exist_ok=True)

    def command(name: str, npz: Path) -> list[str]:
        return [sys.executable, __file__, "--worker", name, str(npz), "--batch", str(a.batch), "--window",
                str(a.window)]  # fmt: skip

    res = variant_rounds.run_rounds(list(VARIANTS), a.rounds, out_dir, "bound_experiments", command)
    rows = parts(a.batch)
    e = res["engine"].get("best_us_per_case_second")
    L = [f"`python benchmarks/archive/bound_experiments.py --rounds {a.rounds} --batch {a.batch} "
         f"--window {a.window:g}` "
         f"(float64, batch {a.batch}, one device, dt 1/7 s, N = 30; best of {a.rounds} rounds):", "",
         "| variant | best us/case-s | engine / variant | metrics vs engine (max rel.) | fusions | while loops"
         " | compile [s] | contended |",
         "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, r in res.items():
        if not r["runs"]:
            L.append(f"| {name} | failed: {r.get('error', '').strip().splitlines()[-1:]} | | | | | | |")
            continue
        b, x = r["best_us_per_case_second"], r["runs"][-1]
        L.append(f"| {name} | {b:.1f} | {e / b:.2f} x | {r.get('max_rel_difference', float('nan')):.1e} | "
                 f"{x['fusions']} | {x['while_loops']} | {x['compile_s']:.1f} | {r['contended']} |")  # fmt: skip
    L += ["", f"Where one right-hand side's time goes (batch {a.batch}, case axis last, each part jitted alone, "
          "best of 5 x 200 calls; the dispatch of a call is in every row):", "",
          "| part | us per call | fusions | contended |", "|---|---|---|---|"]  # fmt: skip
    L += [f"| {r['part']} | {r['us_per_call']:.1f} | {r['fusions']} | {r['load'].get('contended')} |" for r in rows]
    report.write_report(out_dir, "bound_experiments", {"variants": res, "parts": rows}, L)
    return 0


if __name__ == "__main__":
    sys.exit(main())
