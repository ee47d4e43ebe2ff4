"""The towfish's static trims on the pigtail's laws (issue 24): the trimmed tow (level attitude,
planes solved for) on the 250 m catenary at 1, 2, 3 m/s for the 50, 75 and 100 m pigtail with the
linear law (the paper's spring, linearised at 115 N), the cable law (``pigtail.law = "cable"``)
and the elastic lumped-mass line (10 elements; 50 and 100 m): the chord nose - depressor [m],
its elevation above the horizontal [deg] and, for the elastic line, the last element's; a case
whose static solve does not converge (``build.STATIC_TOLERANCE``) reads "no trim" with its residual.

    python benchmarks/studies/pigtail_trims.py [--out DIR]    # about 30 s on 2 cores
    -> benchmarks/results/pigtail_trims.md (docs/towfish_two_stage.md, "The pigtail's cable law")
       and pigtail_trims.json (each row's cells), through benchmarks/report.py
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: report.py
import report  # noqa: E402

from towjax.physics.rigid_body_6dof import body_to_inertial  # noqa: E402
from towjax.systems.towfish_two_stage import build  # noqa: E402

SPEEDS = (1.0, 2.0, 3.0)
ROWS = ((50.0, "linear", "spring"), (50.0, "cable", "spring"), (50.0, "linear", "elastic"),
        (75.0, "linear", "spring"), (75.0, "cable", "spring"),
        (100.0, "linear", "spring"), (100.0, "cable", "spring"), (100.0, "linear", "elastic"))  # fmt: skip


def trim(length: float, law: str, model: str, speed: float) -> str:
    """One cell: "chord m (elevation deg[, last element deg])" or "no trim (residual)"."""
    cfg = build.merged({"pigtail": {"length_m": length, "law": law, "model": model, "elements": 10},
                        "tow": {"speed_mps": speed, "catenary_length_m": 250.0}})  # fmt: skip
    system = build.parameters(cfg, 0)
    y, res = build.static_equilibrium(system, "planes")
    if not res <= build.STATIC_TOLERANCE:
        return f"no trim ({res:.2g})"
    R = np.asarray(body_to_inertial(y["fish"]["euler"]))
    nose = np.asarray(y["fish"]["position"]) + R @ np.asarray(system.hull.tow_point)
    rel = nose - np.asarray(y["depressor"]["position"])
    text = f"{np.linalg.norm(rel):.1f} m ({math.degrees(math.atan2(-rel[2], -rel[0])):.1f} deg"
    if model == "elastic":
        last = nose - np.asarray(y["pigtail"]["position"])[-1]
        text += f", last element {math.degrees(math.atan2(-last[2], -last[0])):.1f} deg"
    return text + ")"


def main(argv: list[str] | None = None) -> int:
    root = Path(__file__).resolve().parents[2]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(root / "benchmarks" / "results"), help="folder of pigtail_trims.{md,json}")
    args = ap.parse_args(argv)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=root).stdout.strip()  # fmt: skip
    lines = ["# Towfish static trims on the pigtail's laws", "",
             f"`python benchmarks/studies/pigtail_trims.py` at {commit}: the trimmed tow on the 250 m catenary; "
             "chord nose - depressor (its elevation above the horizontal; the elastic line's last element).", "",
             "| pigtail | law | " + " | ".join(f"{U:g} m/s" for U in SPEEDS) + " |",
             "|---|---|" + "---|" * len(SPEEDS)]  # fmt: skip
    rows = []
    for length, law, model in ROWS:
        name = "elastic line, 10 elements" if model == "elastic" else law
        cells = [trim(length, law, model, U) for U in SPEEDS]
        rows.append({"pigtail_length_m": length, "law": law, "model": model,
                     "cells": {f"{U:g} m/s": c for U, c in zip(SPEEDS, cells, strict=True)}})  # fmt: skip
        lines.append(f"| {length:g} m | {name} | " + " | ".join(cells) + " |")
    record = {"commit": commit, "catenary_length_m": 250.0, "speeds_mps": list(SPEEDS), "rows": rows}
    report.write_report(args.out, "pigtail_trims", record, lines)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
