"""The towfish paper's findings (seed 004, section VI) judged over an ensemble of fresh seas.

``towjax.systems.towfish_two_stage.ensemble``: the gradient tuner on one sea per (sea state 3, 5)
x speed (seed 2000), then every condition of the findings (passive and ZN PID at sea states 2-5,
the remedies at sea state 3: the 75 m and 100 m pigtail on the cable law with the 50 m one on it
as their base, the tuned gains, both; the gains tuned at sea state 5) at 1, 2, 3 m/s over 10
fresh seeds (1000-1009), 250 s runs judged from 50 s, in one vmapped batch per static structure
(the pigtail's law); each finding's verdict per speed with its rule, the numbers as mean (min-max)
over the seeds.

    python benchmarks/studies/towfish_ensemble.py [--seeds 10] [--no-tune]

Writes benchmarks/results/towfish_ensemble.md and .json.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: report.py
import report  # noqa: E402

from towjax.systems.towfish_two_stage import ensemble as E  # noqa: E402


def fmt(s: dict[str, float], digits: int = 3) -> str:
    g = f".{digits}g"
    if s["min"] == s["max"]:
        return f"{s['mean']:{g}}"
    return f"{s['mean']:{g}} ({s['min']:{g}} to {s['max']:{g}})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=len(E.FRESH_SEEDS), help="fresh seeds from 1000")
    ap.add_argument("--no-tune", action="store_true", help="skip the tuner (and the tuned conditions)")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "results" / "towfish_ensemble"))
    args = ap.parse_args(argv)
    seeds = tuple(range(1000, 1000 + args.seeds))

    t0 = time.perf_counter()
    tuned = None if args.no_tune else E.tune_gains()
    tune_s = time.perf_counter() - t0
    ens = E.run(E.standard_conditions(tuned=tuned), seeds)
    verdicts = E.judge(ens)
    here = Path(__file__).parent
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=here).stdout.strip()  # fmt: skip
    if subprocess.run(["git", "diff", "--quiet", "HEAD", "--", "towjax"], cwd=here).returncode:
        commit += "+dirty"  # the package differs from the commit

    cases = len(ens.conditions) * len(seeds)
    args_given = argv if argv is not None else sys.argv[1:]
    command = " ".join(["python", f"benchmarks/studies/{Path(__file__).name}", *args_given])
    md = [
        "# towfish_two_stage: the paper's findings over an ensemble of fresh seas",
        "",
        f"`{command}` at {commit} on {platform.platform()}, {os.cpu_count()} CPUs, jax {jax.__version__}.",
        "",
        f"{len(ens.conditions)} conditions x {len(seeds)} seeds ({seeds[0]}-{seeds[-1]}) = {cases} cases of "
        f"{ens.t_end:g} s, judged from {ens.window_start:g} s ({ens.t_end - ens.window_start:g} s windows), one "
        f"vmapped batch per static structure (the pigtail's law): {ens.wall_s:.0f} s wall (building, compiling, "
        f"running); the tuner "
        f"{'skipped' if tuned is None else f'{tune_s:.0f} s'} ({len(tuned or {})} tunings on seed {E.TUNING_SEED}, "
        f"{E.TUNE_T_END:g} s runs from {E.TUNE_WINDOW_START:g} s, {E.TUNE_ITERATIONS} Adam steps, pitch Kc, Ti, Td).",
        "",
        "Numbers: mean (min to max) over the seeds; angles in degrees, excursions (up-crossings of |pitch| = "
        "0.5 deg) per 100 s of the window.",
        "",
    ]
    if tuned is not None:
        md += ["Tuned gains (pitch; from ZN):", "", "| sea state | speed | Kc | Ti [s] | Td [s] | ZN Kc, Ti, Td |",
               "|---|---|---|---|---|---|"]  # fmt: skip
        for (ss, U), g in sorted(tuned.items()):
            zn = E.build.zn_gains(U)
            md.append(f"| {ss} | {U:g} | {g['pitch_Kc']:.3g} | {g['pitch_Ti_s']:.3g} | {g['pitch_Td_s']:.3g} | "
                      f"{zn['pitch_Kc']:.3g}, {zn['pitch_Ti_s']:.3g}, {zn['pitch_Td_s']:.3g} |")  # fmt: skip
        md.append("")
    for key, (statement, rule) in E.FINDINGS.items():
        rows = [v for v in verdicts if v.finding == key]
        if not rows:
            continue
        md += [f"## {key}", "", f"Paper: {statement}.", "", f"Rule: {rule}.", ""]
        labels = list(rows[0].measured)
        md += ["| speed | " + " | ".join(labels) + " | verdict |", "|---" * (len(labels) + 2) + "|"]
        for v in rows:
            cells = [fmt(v.measured[k]) for k in labels]
            verdict = "holds" if v.holds else "**misses**"
            md.append(f"| {v.speed:g} m/s | " + " | ".join(cells) + f" | {verdict}{'; ' + v.note if v.note else ''} |")
        md.append("")
    status = {f"{c.name}@{c.speed:g}": ens.status[i].tolist() for i, c in enumerate(ens.conditions)}
    md += ["Status codes per condition (0 ok; the passive runs are out of the working range by their roll bias):", "",
           "    " + ", ".join(f"{k}: {sorted(set(v))}" for k, v in status.items()), ""]  # fmt: skip
    out = Path(args.out)
    result = {
        "commit": commit, "seeds": list(seeds), "t_end_s": ens.t_end, "window_start_s": ens.window_start,
        "wall_s": ens.wall_s, "tune_s": None if tuned is None else tune_s, "cases": cases,
        "tuned": None if tuned is None else {f"ss{ss}@{U:g}": g for (ss, U), g in tuned.items()},
        "verdicts": [{"finding": v.finding, "speed": v.speed, "holds": v.holds, "measured": v.measured,
                      "note": v.note} for v in verdicts],
        "status": status,
    }  # fmt: skip
    report.write_report(out.parent, out.stem, result, md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
