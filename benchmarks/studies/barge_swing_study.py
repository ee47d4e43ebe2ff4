"""Seed 000's slewing barge: what the large-drift hull model does, and what sets the barge's swing.

``python benchmarks/studies/barge_swing_study.py [OUT_DIR]`` (default ``benchmarks/results``) writes
``barge_swing_study.json`` and ``barge_swing_study.md``:

1. Table 5 (l' = 1, 2, 3) and section 4.3's autopilot cases under each hull model of the barge
   (``barge.hull_model``: "mmg", Table 2's polynomial; "crossflow", ``physics.hull_crossflow``
   with UFC 4-159-03's C_D from the hull's dimensions), 650 s fixed-step RK4 at 1/7 s as
   ``propulsion_study.py``, the metrics against Table 5 with the tests' tolerances;
2. at l' = 2, elasticities d ln(metric) / d ln(assumption) by forward-mode autodiff
   (``jax.jacfwd``) through the equilibrium start and the whole run: the barge's eight nonlinear
   MMG derivatives (Table 2), its added masses and yaw radius of gyration, the towline's drag
   coefficients, added-mass coefficient and weight (section 4.4 leaves some open), the tug's
   linear sway and yaw derivatives and its tow point (what lets the tug sway: Y1), and, for the
   cross-flow model, its C_D;
3. the tug's sway at l' = 1 against its tow point: l'_T from the paper's -0.44 towards the CG
   (-0.40, -0.30, -0.20, 0), the autopilot holding the heading: how much of the line's lateral
   pull the rudder cancels (the rudder's lateral force acts at (x_R + a_H x_H) / (1 + a_H) =
   -0.49 L1 with Table 3's coefficients, the line's at l_T) sets Y1.

Nothing is tuned: the study measures. About four minutes on two cores.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: report.py
import report  # noqa: E402

# the runs, Table 5 and the section 4.3 cases are propulsion_study.py's (650 s, RK4 at 1/7 s)
from propulsion_study import CASES as _ALL_CASES  # noqa: E402
from propulsion_study import DEG, RK4, TABLE_5, _stack  # noqa: E402

from towjax.analysis.run import simulate_and_measure_batch  # noqa: E402
from towjax.analysis.simulate import simulate  # noqa: E402
from towjax.systems.tug_towline_barge.model import initial_state, straight_towing_speed  # noqa: E402
from towjax.systems.tug_towline_barge.scenario import build_case  # noqa: E402

# the tests' tolerances (tests/systems/tug_towline_barge/test_paper.py TOL: period and mean speed 10 %,
# psi2 15 %, Y2/L2 20 %)
TOL = {"period": 0.10, "psi2": 0.15, "u1_mean": 0.10, "Y2": 0.20}
HULL_MODELS = {"mmg": [], "crossflow": ['barge.hull_model="crossflow"']}
CASES = _ALL_CASES[:6]  # Table 5's three lengths and section 4.3's autopilot cases
METRICS = ("u1_mean", "psi1_amplitude", "psi2_amplitude", "Y1_amplitude", "Y2_amplitude", "delta1_amplitude",
           "psi2_period")  # fmt: skip
NONLINEAR = ("Yvvv", "Yvvr", "Yvrr", "Yrrr", "Nvvv", "Nvvr", "Nvrr", "Nrrr")


def _leaf(*path: str):
    def get(s):
        for p in path:
            s = getattr(s, p)
        return s

    return get


LEAVES_MMG = {
    **{f"barge {k} (Table 2)": _leaf("barge", k) for k in NONLINEAR},
    "barge m'x (Table 2)": _leaf("barge", "mx"),
    "barge m'y (Table 2)": _leaf("barge", "my"),
    "barge J'z (Table 2)": _leaf("barge", "Jz"),
    "barge kzz/L (Table 1)": _leaf("barge", "kzz_over_L"),
    "line C_D normal (section 4.4)": _leaf("towline", "CD"),
    "line C_F axial (section 4.4)": _leaf("towline", "CF"),
    "line added mass k_F (section 4.4)": _leaf("towline", "kF"),
    "line mass per length w (section 4.4)": _leaf("towline", "mass_per_length"),
    **{f"tug {k} (Table 2)": _leaf("tug", k) for k in ("Yv", "Yr", "Nv", "Nr", "Yvvv", "my")},
    "tow point l_T (-0.44 L1)": _leaf("tow_point_tug"),
}
LEAVES_CROSSFLOW = {
    "barge C_D (UFC 4-159-03)": _leaf("barge_crossflow", "cd"),
    "barge m'y (Table 2)": _leaf("barge", "my"),
    "barge kzz/L (Table 1)": _leaf("barge", "kzz_over_L"),
    "line C_D normal (section 4.4)": _leaf("towline", "CD"),
}


def _row(m: dict[str, float], length1: float, length2: float) -> dict[str, float]:
    return {"u1_mean": m["u1_mean"], "psi1": m["psi1_amplitude"] * DEG, "psi2": m["psi2_amplitude"] * DEG,
            "Y1": m["Y1_amplitude"] / length1, "Y2": m["Y2_amplitude"] / length2,
            "delta1": m["delta1_amplitude"] * DEG, "period": m["psi2_period"]}  # fmt: skip


def run_model(extra: list[str]) -> dict[str, dict[str, float]]:
    """The six cases under one hull model, one batch."""
    cases = [build_case(overrides=[*ov, *extra, *RK4]) for _, ov in CASES]
    systems, y0s = _stack(cases)
    traj, metrics = simulate_and_measure_batch(systems, y0s, cases[0].window_start, cases[0].options)
    status = np.asarray(traj.status)
    out = {}
    for i, (name, _) in enumerate(CASES):
        m = {k: float(np.asarray(v)[i]) for k, v in metrics.items()}
        row = _row(m, float(cases[i].system.tug.length), float(cases[i].system.barge.length))
        row["status"] = int(status[i])
        row["final_psi2_deg"] = float(np.asarray(traj.channels["psi2"])[i, -1]) * DEG  # channels: (case, time)
        row["final_Y2_over_L2"] = float(np.asarray(traj.channels["Y2"])[i, -1]) / float(cases[i].system.barge.length)
        if cases[i].system.barge_crossflow is not None:
            row["barge_cd"] = float(cases[i].system.barge_crossflow.cd)
        out[name] = row
    return out


def elasticities(extra: list[str], leaves: dict) -> dict:
    """d ln(metric) / d ln(leaf) at l' = 2 (forward mode through start and run)."""
    c = build_case(overrides=["towline.length_over_L2=2.0", *extra, *RK4])
    base = c.system
    names = list(leaves)
    x0 = jnp.array([float(leaves[k](base)) for k in names])

    def metrics_of(logx):
        x = x0 * jnp.exp(logx)
        s = base
        for k, v in zip(names, x, strict=True):
            s = eqx.tree_at(leaves[k], s, v)
        y0 = initial_state(s, straight_towing_speed(s), math.radians(10.0))
        traj = simulate(s, y0, **c.options.kwargs())
        m = s.metrics(traj.ts, traj.channels, c.window_start)
        return jnp.log(jnp.stack([m[k] for k in METRICS]))

    t0 = time.perf_counter()
    J = np.asarray(jax.jacfwd(metrics_of)(jnp.zeros(len(names))))
    return {"leaves": names, "values": [float(v) for v in x0], "metrics": list(METRICS),
            "elasticity": J.T.tolist(), "seconds": time.perf_counter() - t0}  # fmt: skip


TOW_POINTS = (-0.44, -0.40, -0.30, -0.20, 0.0)


def tow_point_scan() -> dict[str, dict[str, float]]:
    """l' = 1 with the tug's tow point l'_T of ``TOW_POINTS`` (one batch)."""
    cases = [build_case(overrides=["towline.length_over_L2=1.0", f"tow_points.tug_over_L1={lt!r}", *RK4])
             for lt in TOW_POINTS]  # fmt: skip
    systems, y0s = _stack(cases)
    traj, metrics = simulate_and_measure_batch(systems, y0s, cases[0].window_start, cases[0].options)
    out = {}
    for i, lt in enumerate(TOW_POINTS):
        m = {k: float(np.asarray(v)[i]) for k, v in metrics.items()}
        out[f"{lt:+.2f}"] = {**_row(m, float(cases[i].system.tug.length), float(cases[i].system.barge.length)),
                             "status": int(np.asarray(traj.status)[i])}  # fmt: skip
    return out


def _verdicts(runs: dict[str, dict[str, float]]) -> list[str]:
    """Table 5 within tolerance, per metric the tests check."""
    out = []
    for lp in (1.0, 2.0, 3.0):
        row = runs[f"l'={lp:g}"]
        for k, tol in TOL.items():
            ref = TABLE_5[lp][k]
            out.append(f"l'={lp:g} {k}: {row[k]:.3g} vs {ref:g} ({100 * (row[k] / ref - 1):+.0f} %, "
                       f"{'within' if abs(row[k] / ref - 1) <= tol else 'outside'} {100 * tol:.0f} %)")  # fmt: skip
    return out


def _md(results: dict) -> str:
    keys = ("u1_mean", "psi1", "psi2", "Y1", "Y2", "delta1", "period")
    lines = ["# The barge's swing (seed 000)", "", f"`{results['command']}`, {results['seconds']:.0f} s.", ""]
    for model, runs in results["runs"].items():
        cd = next((r["barge_cd"] for r in runs.values() if "barge_cd" in r), None)
        lines += [f"## barge.hull_model = \"{model}\"" + (f" (C_D = {cd:.4f})" if cd else ""), "",
                  "| case | " + " | ".join(keys) + " | psi2 at 650 s [deg] | status |",
                  "|---" * (len(keys) + 3) + "|"]  # fmt: skip
        for name, row in runs.items():
            lines.append(f"| {name} | " + " | ".join(f"{row[k]:.3g}" for k in keys)
                         + f" | {row['final_psi2_deg']:.1f} | {row['status']} |")  # fmt: skip
        for lp in (1.0, 2.0, 3.0):
            lines.append(f"| Table 5, l'={lp:g} | " + " | ".join(f"{TABLE_5[lp][k]:g}" for k in keys) + " | | |")
        lines += ["", *[f"- {v}" for v in results["verdicts"][model]], ""]
    keys7 = ("u1_mean", "psi1", "psi2", "Y1", "Y2", "delta1", "period")
    lines += ["## The tug's tow point at l' = 1 (Table 5: Y1/L1 0.35, psi1 1.68, delta1 8.45, psi2 46.24, "
              "Y2/L2 0.52)", "", "| l'_T | " + " | ".join(keys7) + " |", "|---" * (len(keys7) + 1) + "|"]  # fmt: skip
    for lt, row in results["tow_point_scan"].items():
        lines.append(f"| {lt} | " + " | ".join(f"{row[k]:.3g}" for k in keys7) + " |")
    lines.append("")
    for model, sens in results["elasticities"].items():
        lines += [f"## Elasticities d ln(metric) / d ln(assumption), {model}, l' = 2", "",
                  "| assumption (value) | " + " | ".join(sens["metrics"]) + " |",
                  "|---" * (1 + len(sens["metrics"])) + "|"]  # fmt: skip
        for name, v, row in zip(sens["leaves"], sens["values"], sens["elasticity"], strict=True):
            lines.append(f"| {name} ({v:.4g}) | " + " | ".join(f"{e:+.2f}" for e in row) + " |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    out_dir = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "results"
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results: dict = {"command": "python benchmarks/studies/barge_swing_study.py", "table5": TABLE_5, "tolerances": TOL,
                     "runs": {}, "verdicts": {}, "elasticities": {}}  # fmt: skip
    for model, extra in HULL_MODELS.items():
        results["runs"][model] = run_model(extra)
        results["verdicts"][model] = _verdicts(results["runs"][model])
        print(model, f"{time.perf_counter() - t0:.0f} s", flush=True)
    results["tow_point_scan"] = tow_point_scan()
    print("tow points", f"{time.perf_counter() - t0:.0f} s", flush=True)
    results["elasticities"]["mmg"] = elasticities([], LEAVES_MMG)
    print("elasticities mmg", f"{time.perf_counter() - t0:.0f} s", flush=True)
    results["elasticities"]["crossflow"] = elasticities(HULL_MODELS["crossflow"], LEAVES_CROSSFLOW)
    results["seconds"] = time.perf_counter() - t0
    report.write_report(out_dir, "barge_swing_study", results, _md(results).splitlines())


if __name__ == "__main__":
    main()
