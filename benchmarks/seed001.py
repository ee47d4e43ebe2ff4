"""Benchmark of the seed 001 system (Yoon & Kim 2012): a batch of 45 deg port course changes in
waves over towline length x sea state x wave heading x seed (the design of
``sweeps/yoon_kim_beam_sea_design.toml``), run as one jitted, vmapped fixed-step program.

Reports the wall time of building the cases, of compiling, and of running (compile excluded,
measured on a second call of the compiled program), the simulated case-seconds per wall second,
and how many cases are flagged diverged or not ok. Writes ``benchmarks/results/seed001.json``.

Defaults are small for a shared 2-core machine (8 cases, 200 s, the change at 100 s, 11-element
line); the issue's benchmark is ``--cases 1000 --t-end 800 --start 300``:

    python benchmarks/seed001.py                      # smoke size
    python benchmarks/seed001.py --cases 1000 --t-end 800 --start 300 --chunk 100
"""

from __future__ import annotations

import argparse
import itertools
import json
import platform
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

import towjax.systems.tug_towline_barge.scenario as scenario  # noqa: E402
from towjax.analysis.run import simulate_and_measure_batch  # noqa: E402
from towjax.core import registry  # noqa: E402

LENGTHS = (90.0, 115.0, 140.0, 170.0, 200.0)
SEA_STATES = (2, 3)
HEADINGS = (0.0, 45.0, 90.0, 135.0, 180.0)


def design(n: int) -> list[dict]:
    """The first ``n`` cases of length x sea state x heading x seed (seed innermost)."""
    seeds = range(max(1, -(-n // (len(LENGTHS) * len(SEA_STATES) * len(HEADINGS)))))
    rows = [dict(length=L, sea_state=s, heading=h, seed=k)
            for L, s, h, k in itertools.product(LENGTHS, SEA_STATES, HEADINGS, seeds)]  # fmt: skip
    return rows[:n]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--t-end", type=float, default=200.0)
    ap.add_argument("--start", type=float, default=100.0)
    ap.add_argument("--elements", type=int, default=11)
    ap.add_argument("--chunk", type=int, default=0, help="cases per compiled call (0: all at once)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "seed001.json"))
    args = ap.parse_args()
    entry = registry.get("yoon_kim_2012")
    t0 = time.perf_counter()
    cases = []
    for row in design(args.cases):
        cfg = scenario.merge(dict(entry.configuration.defaults), {
            "manoeuvre": {"type": "course_change", "direction": "port", "start_s": args.start},
            "towline": {"length_m": row["length"], "elements": args.elements},
            "waves": {"spectrum": "ittc", "components": 10, "sea_state": row["sea_state"],
                      "heading_deg": row["heading"]},
            "simulation": {"t_end_s": args.t_end},
        })  # fmt: skip
        cases.append(entry.configuration.build_case(cfg, row["seed"]))
    build_s = time.perf_counter() - t0
    # one step for the whole batch: the smallest of the cases' (the engine's groups do the same per chunk)
    dt = min(c.options.dt0 for c in cases)
    import dataclasses

    options = dataclasses.replace(cases[0].options, dt0=dt)
    chunk = args.chunk or len(cases)

    def stack(part):
        s = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.system for c in part])
        y = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.initial_state for c in part])
        return s, y

    first = stack(cases[:chunk])
    t0 = time.perf_counter()
    jax.block_until_ready(simulate_and_measure_batch(first[0], first[1], 0.0, options))
    compile_and_first_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    statuses = []
    for i in range(0, len(cases), chunk):
        part = cases[i : i + chunk]
        s, y = stack(part)
        if len(part) < chunk:  # pad to the compiled shape
            pad = chunk - len(part)
            s, y = jax.tree.map(lambda x, n=pad: np.concatenate([x, np.repeat(x[-1:], n, 0)]), (s, y))
        traj, _ = jax.block_until_ready(simulate_and_measure_batch(s, y, 0.0, options))
        statuses += np.asarray(traj.status)[: len(part)].tolist()
    run_s = time.perf_counter() - t0
    steps = int(round(args.t_end / dt))
    result = {
        "benchmark": "seed001 course changes in waves (length x sea state x heading x seed)",
        "cases": len(cases), "t_end_s": args.t_end, "start_s": args.start, "elements": args.elements,
        "time_step_s": dt, "steps_per_case": steps, "chunk": chunk,
        "build_s": build_s, "compile_and_first_chunk_s": compile_and_first_s, "run_s": run_s,
        "simulated_case_seconds_per_wall_second": len(cases) * args.t_end / run_s,
        "not_ok_nan_or_diverged": int(sum(1 for s in statuses if s != 0)),
        "machine": platform.processor() or platform.machine(), "devices": [str(d) for d in jax.devices()],
        "command": "python benchmarks/seed001.py " + " ".join(
            f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items() if k != "out"),
    }  # fmt: skip
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
