"""Seed 000 (Fitriadhy & Yasukawa 2011) under each reading of section 4.1, and which assumptions matter.

``python benchmarks/studies/propulsion_study.py [OUT_DIR]`` (default ``benchmarks/results``) writes
``propulsion_study.json`` and ``propulsion_study.md``:

1. per reading of "1.8 m diameter, 300 rpm and a total engine power of 1050 kW ... for
   maintaining a constant speed of 7 knots" (``propeller.calibration`` x ``open_water``): the
   set pitch, the straight-towing speed, the tug-alone speed, J, K_T, K_Q and the power absorbed;
   the rudder's linear derivatives Y'delta, N'delta at straight towing (Table 2: -0.05, 0.025);
2. per reading, one batch of 650 s runs (fixed-step RK4 at 1/7 s): Table 5 (l' = 1, 2, 3), the
   section 4.3 cases (2Bs without and with autopilot, 2B without), the gain study (G1 = 1, 10)
   and the tug sizes SL = 0.5, 1.0 at l' = 2, with the checks of ``tests/systems/tug_towline_barge/test_paper.py``;
3. for the chosen default reading at l' = 2: d(metric)/d(assumption) by forward-mode autodiff
   (``jax.jacfwd``) through calibration, equilibrium start and the whole 650 s run, for the wake
   fraction w_p, the thrust deduction t1, the pitch (which sets the K_T slope), the K_T slope
   itself (MMG model only: kt1), the rudder lift slope f_alpha and the steering-machine lag,
   given as elasticities (d ln metric / d ln assumption).

About two minutes on two cores (most of it compiling).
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

from towjax.analysis.run import simulate_and_measure_batch  # noqa: E402
from towjax.analysis.simulate import simulate  # noqa: E402
from towjax.systems.tug_towline_barge import linear, propulsion  # noqa: E402
from towjax.systems.tug_towline_barge.model import initial_state, straight_towing_speed  # noqa: E402
from towjax.systems.tug_towline_barge.params import knots  # noqa: E402
from towjax.systems.tug_towline_barge.presets import propeller_fields  # noqa: E402
from towjax.systems.tug_towline_barge.scenario import build_case  # noqa: E402

RK4 = ["simulation.solver=rk4", "simulation.adaptive=false", f"simulation.dt0_s={1 / 7!r}"]
# Table 5 of the paper (copied from seed 000, also in tests/systems/tug_towline_barge/test_paper.py)
TABLE_5 = {
    1.0: dict(u1_mean=2.51, psi1=1.68, psi2=46.24, Y1=0.35, Y2=0.52, delta1=8.45, period=225.0),
    2.0: dict(u1_mean=2.60, psi1=0.95, psi2=47.86, Y1=0.035, Y2=0.65, delta1=4.35, period=239.0),
    3.0: dict(u1_mean=2.64, psi1=0.81, psi2=45.86, Y1=0.05, Y2=0.66, delta1=3.82, period=250.0),
}
TABLE_2_RUDDER = {"Ydelta_prime": -0.05, "Ndelta_prime": 0.025}

READINGS = {
    "tug_alone_7kn / MMG curve (towjax's first)": [
        'propeller.open_water="mmg_standard"', 'propeller.calibration="tug_alone_7kn"', "propeller.power_limit=false",
    ],
    "tug_alone_7kn / B4-43": [
        'propeller.open_water="wageningen_b"', 'propeller.calibration="tug_alone_7kn"', "propeller.power_limit=true",
    ],
    "tow_7kn / B4-43": [
        'propeller.open_water="wageningen_b"', 'propeller.calibration="tow_7kn"', "propeller.power_limit=true",
    ],
    "engine_power / B4-43": [
        'propeller.open_water="wageningen_b"', 'propeller.calibration="engine_power"', "propeller.power_limit=true",
    ],
    "tow_7kn / B4-43, rudder in hull wake": [
        'propeller.open_water="wageningen_b"', 'propeller.calibration="tow_7kn"', "propeller.power_limit=true",
        'rudder.inflow="hull_wake"',
    ],
}  # fmt: skip
DEFAULT_READING = "tow_7kn / B4-43"

CASES = [
    ("l'=1", ["towline.length_over_L2=1.0"]),
    ("l'=2", ["towline.length_over_L2=2.0"]),
    ("l'=3", ["towline.length_over_L2=3.0"]),
    ("2Bs, no autopilot", ['barge.preset="2Bs"', "autopilot.engaged=false"]),
    ("2Bs, autopilot", ['barge.preset="2Bs"']),
    ("2B, no autopilot", ["autopilot.engaged=false"]),
    ("G1=1", ["autopilot.G1=1.0", "autopilot.G2_s=2.0"]),
    ("G1=10", ["autopilot.G1=10.0", "autopilot.G2_s=20.0"]),
    ("SL=0.5", ['tug.preset="SL_0_5"']),
    ("SL=1.0", ['tug.preset="SL_1_0"']),
]

DEG = 180.0 / math.pi
LP2 = "l'=2"


def _stack(cases):
    systems = jax.tree.map(lambda *x: np.stack(x), *[c.system for c in cases])
    y0s = jax.tree.map(lambda *x: np.stack(x), *[c.initial_state for c in cases])
    return systems, y0s


def operating_points(overrides):
    out = {}
    for name, extra in (("SL=0.66", []), ("SL=0.5", ['tug.preset="SL_0_5"']), ("SL=1.0", ['tug.preset="SL_1_0"'])):
        c = build_case(overrides=[*overrides, *extra])
        op = {k: float(v) for k, v in jax.jit(propulsion.operating_point)(c.system).items()}
        rd = linear.rudder_linear_derivatives(c.system, op["straight_towing_speed"])
        op.update(Ydelta_prime=float(rd["Ydelta_prime"]), Ndelta_prime=float(rd["Ndelta_prime"]))
        out[name] = op
    return out


def checks(m, traj):
    """The checks of tests/systems/tug_towline_barge/test_paper.py (trends, section 4.3, gain study,
    wavelength) as booleans."""
    Y1 = traj.channels["Y1"]
    psi1, psi2 = np.degrees(traj.channels["psi1"]), np.degrees(traj.channels["psi2"])
    ts = traj.ts[0]
    last = ts >= ts[-1] - 150.0
    late = ts > 450
    early = (ts > 50) & (ts < 250)
    wl = [
        m["u1_mean"][i] * m["psi2_period"][i] / (TABLE_5[lp]["u1_mean"] * TABLE_5[lp]["period"])
        for i, lp in enumerate((1.0, 2.0, 3.0))
    ]
    return {
        "period rises with l'": bool(m["psi2_period"][0] < m["psi2_period"][1] < m["psi2_period"][2]),
        "psi1 falls with l'": bool(m["psi1_amplitude"][0] > m["psi1_amplitude"][1] > m["psi1_amplitude"][2]),
        "delta1 falls with l'": bool(m["delta1_amplitude"][0] > m["delta1_amplitude"][1] > m["delta1_amplitude"][2]),
        "u1 rises with l'": bool(m["u1_mean"][0] < m["u1_mean"][1] < m["u1_mean"][2]),
        "Y2 rises with l'": bool(m["Y2_amplitude"][0] < m["Y2_amplitude"][1] < m["Y2_amplitude"][2]),
        "Y1 falls from l'=1 to 3": bool(m["Y1_amplitude"][0] > m["Y1_amplitude"][2]),
        "psi2 in 35-70 deg": bool(np.all((m["psi2_amplitude"][:3] * DEG > 35) & (m["psi2_amplitude"][:3] * DEG < 70))),
        "wavelength within 10 %": bool(all(abs(r - 1) < 0.10 for r in wl)),
        "4.3 2Bs no AP settles ~10 deg": bool(
            all(np.ptp(x[3][last]) < 2.5 and abs(abs(np.mean(x[3][last])) - 10.0) < 5.0 for x in (psi1, psi2))
        ),
        "4.3 2Bs AP returns": bool(
            np.ptp(psi2[4][late]) < 0.6 * np.ptp(psi2[4][early])
            and np.max(np.abs(Y1[4])) < 5.0
            and np.max(np.abs(Y1[3])) > 100.0
        ),
        "4.3 2B slews with AP, veers without": bool(
            m["psi2_amplitude"][1] * DEG > 30.0 and np.max(np.abs(Y1[5])) > 100.0
        ),
        "4.3 gain study": bool(
            m["psi1_amplitude"][1] < 0.5 * m["psi1_amplitude"][6]
            and m["delta1_amplitude"][1] > m["delta1_amplitude"][6]
            and abs(m["u1_mean"][7] / m["u1_mean"][1] - 1) < 0.03
            and abs(m["psi2_amplitude"][7] / m["psi2_amplitude"][1] - 1) < 0.05
            and abs(m["delta1_amplitude"][7] / m["delta1_amplitude"][1] - 1) < 0.10
        ),
        "bigger tug tows faster (SL 0.5 < 0.66 < 1.0)": bool(m["u1_mean"][8] < m["u1_mean"][1] < m["u1_mean"][9]),
        "wavelength ratios": [round(float(r), 3) for r in wl],
    }


def run_reading(overrides):
    cases = [build_case(overrides=[*overrides, *extra, *RK4]) for _, extra in CASES]
    systems, y0s = _stack(cases)
    traj, metrics = simulate_and_measure_batch(systems, y0s, cases[0].window_start, cases[0].options)
    traj = jax.tree.map(np.asarray, traj)
    m = {k: np.asarray(v) for k, v in metrics.items()}
    power = traj.channels["propeller_power"]
    window = traj.ts[0] >= cases[0].window_start
    rows = {}
    for i, (name, _) in enumerate(CASES):
        L1, L2 = float(cases[i].system.tug.length), float(cases[i].system.barge.length)
        rows[name] = {
            "status": int(traj.status[i]),
            "u1_mean": float(m["u1_mean"][i]),
            "psi1": float(m["psi1_amplitude"][i] * DEG),
            "psi2": float(m["psi2_amplitude"][i] * DEG),
            "Y1/L1": float(m["Y1_amplitude"][i] / L1),
            "Y2/L2": float(m["Y2_amplitude"][i] / L2),
            "delta1": float(m["delta1_amplitude"][i] * DEG),
            "period": float(m["psi2_period"][i]),
            "tension_tug_mean_kN": float(m["tension_tug_mean"][i] / 1e3),
            "power_mean_kW": float(power[i][window].mean() / 1e3),
            "power_max_kW": float(power[i][window].max() / 1e3),
            "pitch_set": float(cases[i].system.propeller.pitch_factor),
            "speed0": float(cases[i].initial_state.q_dot[0]),
        }
    return rows, checks(m, traj)


# ---- sensitivities --------------------------------------------------------------------------

SENSITIVITY_LEAVES = {
    "w_p": lambda s: s.propeller.wake_fraction,
    "t1": lambda s: s.propeller.thrust_deduction,
    "pitch (set, not recalibrated)": lambda s: s.propeller.pitch_factor,
    "f_alpha (rudder lift slope)": lambda s: s.rudder.f_alpha,
    "steering lag T_delta": lambda s: s.rudder.time_constant,
}
MMG_ONLY = {"kt1 (K_T slope)": lambda s: s.propeller.kt1}
SENSITIVITY_METRICS = (
    "u1_mean",
    "psi1_amplitude",
    "psi2_amplitude",
    "Y1_amplitude",
    "Y2_amplitude",
    "delta1_amplitude",
    "psi2_period",
)


def sensitivities(overrides, calibration, wageningen):
    """Elasticities d ln(metric) / d ln(leaf) at l' = 2. The pitch is recalibrated (the reading
    holds) when w_p, t1 or kt1 change, except for the pitch row itself."""
    c = build_case(overrides=[*overrides, "towline.length_over_L2=2.0", *RK4])
    base = c.system
    leaves = dict(SENSITIVITY_LEAVES)
    if not wageningen:
        leaves.update(MMG_ONLY)
    names = list(leaves)
    x0 = jnp.array([float(leaves[k](base)) for k in names])
    V = knots(propeller_fields()["design_speed_knots"])
    opts = c.options

    def metrics_of(logx):
        x = x0 * jnp.exp(logx)
        s = base
        for k, v in zip(names, x, strict=True):
            s = eqx.tree_at(leaves[k], s, v)
        pitch_i = names.index("pitch (set, not recalibrated)")
        recal = propulsion.calibrated_pitch(s, calibration, V)
        # the reading holds for every leaf but the pitch itself: recalibrate, then add the pitch's own change
        s = propulsion.with_pitch(s, recal * jnp.exp(logx[pitch_i]))
        y0 = initial_state(s, straight_towing_speed(s), math.radians(10.0))
        traj = simulate(s, y0, **opts.kwargs())
        m = s.metrics(traj.ts, traj.channels, c.window_start)
        return jnp.log(jnp.stack([m[k] for k in SENSITIVITY_METRICS]))

    t0 = time.perf_counter()
    J = np.asarray(jax.jacfwd(metrics_of)(jnp.zeros(len(names))))
    base_m = np.exp(np.asarray(metrics_of(jnp.zeros(len(names)))))
    return {
        "leaves": names,
        "values": [float(v) for v in x0],
        "metrics": list(SENSITIVITY_METRICS),
        "metric_values": base_m.tolist(),
        "elasticity": J.T.tolist(),
        "seconds": time.perf_counter() - t0,
    }


def _md(results) -> str:
    lines = ["# Propulsion and rudder study (seed 000)", "", f"`{results['command']}`, {results['seconds']:.0f} s.", ""]
    lines += [
        "## Section 4.1 per reading (SL = 0.66, 2B, l' = 2; straight towing unless marked)",
        "",
        "| reading | pitch set | U straight [m/s] | tug alone [m/s] | rpm | J | K_T | K_Q | power [kW] | "
        "power, tug alone [kW] | Y'delta | N'delta |",
        "|---" * 12 + "|",
    ]
    for r, d in results["readings"].items():
        o = d["operating_point"]["SL=0.66"]
        lines.append(
            f"| {r} | {o['pitch_set']:.4f} | {o['straight_towing_speed']:.3f} | {o['tug_alone_speed']:.3f} | "
            f"{o['rpm']:.0f} | {o['J']:.4f} | {o['KT']:.4f} | {o['KQ']:.5f} | {o['power'] / 1e3:.0f} | "
            f"{o['tug_alone_power'] / 1e3:.0f} | {o['Ydelta_prime']:.3f} | {o['Ndelta_prime']:.3f} |"
        )
    lines += [
        "",
        "Power absorbed in straight towing by tug size [kW] (SL 0.5 / 0.66 / 1.0): "
        + "; ".join(
            f"{r}: "
            + " / ".join(f"{d['operating_point'][s]['power'] / 1e3:.0f}" for s in ("SL=0.5", "SL=0.66", "SL=1.0"))
            for r, d in results["readings"].items()
        ),
        "",
    ]
    lines += [
        "## Table 5, paper / towjax",
        "",
        "| reading | l' | u1 mean [m/s] | psi1 [deg] | psi2 [deg] | Y1/L1 | Y2/L2 | delta1 [deg] | period [s] | "
        "power mean / max [kW] |",
        "|---" * 10 + "|",
    ]
    for r, d in results["readings"].items():
        for lp in (1.0, 2.0, 3.0):
            x, p = d["runs"][f"l'={lp:g}"], TABLE_5[lp]
            lines.append(
                f"| {r} | {lp:g} | {p['u1_mean']} / {x['u1_mean']:.2f} | {p['psi1']} / {x['psi1']:.2f} | "
                f"{p['psi2']} / {x['psi2']:.1f} | {p['Y1']} / {x['Y1/L1']:.3f} | {p['Y2']} / {x['Y2/L2']:.2f} | "
                f"{p['delta1']} / {x['delta1']:.2f} | {p['period']:.0f} / {x['period']:.0f} | "
                f"{x['power_mean_kW']:.0f} / {x['power_max_kW']:.0f} |"
            )
    lines += [
        "",
        "## Checks (tests/systems/tug_towline_barge/test_paper.py, sections 4.3, 5.1) and tug size",
        "",
        "| reading | " + " | ".join(k for k in next(iter(results["readings"].values()))["checks"]) + " |",
        "|---" * (1 + len(next(iter(results["readings"].values()))["checks"])) + "|",
    ]
    for r, d in results["readings"].items():
        lines.append(f"| {r} | " + " | ".join(str(v) for v in d["checks"].values()) + " |")
    lines += [
        "",
        "u1 mean at l' = 2 by tug size (SL 0.5 / 0.66 / 1.0) [m/s]: "
        + "; ".join(
            f"{r}: {d['runs']['SL=0.5']['u1_mean']:.3f} / {d['runs'][LP2]['u1_mean']:.3f} / "
            f"{d['runs']['SL=1.0']['u1_mean']:.3f}"
            for r, d in results["readings"].items()
        ),
        "",
    ]
    for r, sens in results["sensitivities"].items():
        lines += [
            f"## Elasticities d ln(metric) / d ln(assumption), {r}, l' = 2",
            "",
            "| assumption (value) | " + " | ".join(sens["metrics"]) + " |",
            "|---" * (1 + len(sens["metrics"])) + "|",
        ]
        for name, v, row in zip(sens["leaves"], sens["values"], sens["elasticity"], strict=True):
            lines.append(f"| {name} ({v:.4g}) | " + " | ".join(f"{e:+.2f}" for e in row) + " |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    out_dir = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "results"
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = {"command": "python benchmarks/studies/propulsion_study.py", "readings": {}, "sensitivities": {},
               "table2_rudder": TABLE_2_RUDDER, "default_reading": DEFAULT_READING}  # fmt: skip
    for name, overrides in READINGS.items():
        rows, chk = run_reading(overrides)
        results["readings"][name] = {"overrides": overrides, "operating_point": operating_points(overrides),
                                     "runs": rows, "checks": chk}  # fmt: skip
        print(name, f"{time.perf_counter() - t0:.0f} s", flush=True)
    for name, cal, wag in (("tug_alone_7kn / MMG curve (towjax's first)", "tug_alone_7kn", False),
                           (DEFAULT_READING, "tow_7kn", True)):  # fmt: skip
        results["sensitivities"][name] = sensitivities(READINGS[name], cal, wag)
        print("sensitivities", name, f"{time.perf_counter() - t0:.0f} s", flush=True)
    results["seconds"] = time.perf_counter() - t0
    report.write_report(out_dir, "propulsion_study", results, _md(results).splitlines())


if __name__ == "__main__":
    main()
