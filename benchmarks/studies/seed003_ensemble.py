"""Seed 003's slewing barge judged over an ensemble of starts (issue 25): each condition of the
tow-angle study (single line; asymmetrical bridle at 5, 15, 25, 35 deg) and of the 25 deg speed
study (0.509 ... 0.728 m/s) run from 12 starts, the starting yaw 1, 2, 3 deg (bow to starboard)
times the wave's phase at t = 0 of 0, 90, 180, 270 deg, 80 s judged from 40 s (the tests' window).
Reports per condition the mean and the range over the starts of the sway, yaw, heave and pitch
amplitudes and the mean tension, and each CFD trend judged on the ensemble means (direction; a
change within 1 % counts as flat) and by how many of the 12 starts show it.

    python benchmarks/studies/seed003_ensemble.py [--out DIR]    # about 2 min on 2 cores
    -> benchmarks/results/seed003_ensemble.md and .json (every start's metrics), through
       benchmarks/report.py

The cases are the tests' (tests/systems/towed_barge_waves/test_towed_barge.py: SEED003_BASE,
run_batch), so the report and the ensemble tests measure the same runs.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)
ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT / "benchmarks"), str(ROOT / "tests"), str(ROOT / "tests" / "systems" / "towed_barge_waves")]

import report  # noqa: E402  (benchmarks/report.py)
from test_towed_barge import SEED003_ENSEMBLE_STARTS, seed003_ensemble  # noqa: E402

METRICS = ("sway_amplitude", "yaw_amplitude", "heave_amplitude", "pitch_amplitude", "tension_mean")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"), help="folder of seed003_ensemble.{md,json}")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    ens = seed003_ensemble()
    wall = time.perf_counter() - t0
    lines = ["# Seed 003 over an ensemble of starts (issue 25)", "",
             f"`python benchmarks/studies/seed003_ensemble.py` ({wall:.0f} s wall, 2 shared cores): "
             "each condition from "
             f"{len(SEED003_ENSEMBLE_STARTS)} starts (starting yaw 1, 2, 3 deg x wave phase 0, 90, 180, 270 deg), "
             "80 s from 40 s. Mean [min, max] over the starts.", "",
             "| condition | " + " | ".join(METRICS) + " |", "|---|" + "---|" * len(METRICS)]  # fmt: skip
    for name, runs in ens.items():
        cells = []
        for m in METRICS:
            v = np.array([r[m] for r in runs])
            cells.append(f"{v.mean():.4g} [{v.min():.4g}, {v.max():.4g}]")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    trends = []
    lines += ["", "## Trends on the ensemble", "",
              "| trend | CFD | ensemble mean change | starts showing the CFD's direction |", "|---|---|---|---|"]
    for label, cfd, a, b, m, sign in TRENDS:
        va, vb = np.array([r[m] for r in ens[a]]), np.array([r[m] for r in ens[b]])
        change = vb.mean() / va.mean() - 1.0
        agree = int(np.sum(np.sign(vb / va - 1.0) == sign))
        lines.append(f"| {label} | {cfd} | {100 * change:+.1f} % | {agree} of {len(va)} |")
        trends.append({"trend": label, "cfd": cfd, "from": a, "to": b, "metric": m, "cfd_sign": sign,
                       "mean_change": float(change), "starts_agreeing": agree, "starts": len(va)})  # fmt: skip
    record = {
        "wall_s": wall,
        "starts": [{"initial_yaw_deg": yaw, "wave_phase_deg": phase} for yaw, phase in SEED003_ENSEMBLE_STARTS],
        "conditions": {name: [{m: float(r[m]) for m in METRICS} for r in runs] for name, runs in ens.items()},
        "trends": trends,
    }
    report.write_report(args.out, "seed003_ensemble", record, lines)


# (label, CFD figure, condition a, condition b, metric, the CFD's sign of b/a - 1)
TRENDS = [
    ("sway, tow angle 5 -> 35 deg", "falls", "bridle 5 deg", "bridle 35 deg", "sway_amplitude", -1),
    ("sway, 25 deg bridle vs single line", "far less", "single line", "bridle 25 deg", "sway_amplitude", -1),
    ("pitch, 25 -> 35 deg", "+12.1 %", "bridle 25 deg", "bridle 35 deg", "pitch_amplitude", 1),
    ("heave, 0.655 -> 0.728 m/s", "-2.26 %", "25 deg, 0.655 m/s", "25 deg, 0.728 m/s", "heave_amplitude", -1),
    ("pitch, 0.655 -> 0.728 m/s", "-10.2 %", "25 deg, 0.655 m/s", "25 deg, 0.728 m/s", "pitch_amplitude", -1),
    ("mean tension, 0.509 -> 0.582 m/s", "+19.54 %", "bridle 25 deg", "25 deg, 0.582 m/s", "tension_mean", 1),
]

if __name__ == "__main__":
    main()
