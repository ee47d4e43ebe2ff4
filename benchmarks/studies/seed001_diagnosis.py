"""The tables of docs/yoon_kim_2012.md's diagnosis of seed 001's tight turn, slewing barge and
small roll (issue 26), printed from ``towjax.systems.yoon_kim_2012.diagnosis``'s measurements:

    python benchmarks/studies/seed001_diagnosis.py [--out DIR]    # about 5 min on a 2-core CPU

``measure`` runs the diagnosis (its numbers, a JSON-able record), ``markdown`` writes the report's
lines from the record; both go, through ``benchmarks/report.py``, to
``benchmarks/results/seed001_diagnosis.{json,md}``. Angles in degrees, rates in deg/s. Nothing
here changes a default. The runs carry the paper's Kijima barge (``diagnosis.DIAGNOSIS_BARGE``,
the model the diagnosis was made on) unless a row names another ``barge.hull_model``; the
system's default barge is "captive_2Bs" since issue 26 (the hull models' rows compare them).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import equinox as eqx
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: report.py
import report  # noqa: E402

from towjax.systems.yoon_kim_2012.diagnosis import (  # noqa: E402
    _case,
    _scale,
    _set,
    _zero_nonlinear_barge_yaw,
    barge_hull_models,
    barge_yaw_moment,
    coupled,
    free_tug_turn,
    roll_sources,
    rudder_budget,
    yaw_moment_curve,
)


def measure() -> dict[str, Any]:  # pragma: no cover - the diagnosis' runs (minutes)
    """The numbers of docs/yoon_kim_2012.md's diagnosis, by section (what ``markdown`` writes)."""
    deg = math.degrees
    rec: dict[str, Any] = {}
    turn = _case(
        manoeuvre={"type": "turning", "start_s": 300.0, "direction": "starboard"}, simulation={"t_end_s": 1200.0}
    )
    s = turn.system
    hull = s.tug.hull
    linear = eqx.tree_at(
        lambda h: (h.Ybb, h.Yrr, h.Ybbr, h.Ybrr, h.Nbb, h.Nrr, h.Nbbr, h.Nbrr),
        hull,
        tuple(np.zeros(()) for _ in range(8)),
    )
    variants = {
        "as built": (s, None),
        "rudder area x 0.5": (_scale(lambda q: q.rudder.area, 0.5)(s), None),
        "rudder area x 0.25": (_scale(lambda q: q.rudder.area, 0.25)(s), None),
        "rudders in the wake only (no race)": (eqx.tree_at(lambda q: q.rudder.race_inflow, s, np.asarray(0.0)), None),
        "hull linear terms only": (s, linear),
    }
    rec["free_tug"] = {name: free_tug_turn(sys_, hull=h) for name, (sys_, h) in variants.items()}
    rec["rudder_budget"] = rudder_budget(s)
    rec["yaw_damping"] = {name: yaw_moment_curve(h) for name, h in (("tug", s.tug.hull), ("barge", s.barge.hull))}
    rec["turn"] = {}
    for name, change in (
        ("as built", None),
        ("rudder area x 0.5", _scale(lambda q: q.rudder.area, 0.5)),
        ("rudder area x 0.25", _scale(lambda q: q.rudder.area, 0.25)),
        ("rudder area x 0.1", _scale(lambda q: q.rudder.area, 0.1)),
        ("tow point at midship", _set(lambda t: t.tug.tow_point_x, 0.0)),
        ("tow point 2 m aft", _set(lambda t: t.tug.tow_point_x, -2.0)),
    ):
        traj, m = coupled(turn, change)
        ts = np.asarray(traj.ts)
        tail = ts >= 900.0
        tt = np.asarray(traj.channels["tension_tug"])[tail]
        rec["turn"][name] = {
            "rate1_degps": deg(m["turning_rate1"]), "radius1_m": m["turning_radius1"],
            "tactical_diameter1_m": m["tactical_diameter1"], "steady_diameter1_m": m["steady_turning_diameter1"],
            "rate2_degps": deg(m["turning_rate2"]), "tactical_diameter2_m": m["tactical_diameter2"],
            "tension_tug_after_900s_mean_kN": float(tt.mean() / 1e3), "breaking_exceeded": m["breaking_exceeded"],
            "roll_peak_deg": deg(m["roll_peak"]),
        }  # fmt: skip
    cc = _case(
        manoeuvre={"type": "course_change", "start_s": 300.0, "direction": "port"}, simulation={"t_end_s": 800.0}
    )
    b = cc.system.barge.hull
    rec["course_change"] = {}
    for name, change in (
        ("as built", None),
        ("barge N'rr -> -1/32 (cross-flow, C_D 1)", _set(lambda t: t.barge.hull.Nrr, -1 / 32)),
        ("barge nonlinear N' terms 0", _zero_nonlinear_barge_yaw),
        ("barge N'r x 2", _scale(lambda q: q.barge.hull.Nr, 2.0)),
        (
            "autopilot G1 0.5 (rudder <= ~12 deg)",
            lambda q: eqx.tree_at(lambda t: t.manoeuvre_params.G1, q, np.asarray(0.5)),
        ),
    ):
        traj, m = coupled(cc, change)
        ts = np.asarray(traj.ts)
        psi2 = np.degrees(np.asarray(traj.channels["psi2"]))
        late = ts >= 600.0
        d1 = np.degrees(np.asarray(traj.channels["delta1"]))
        rec["course_change"][name] = {
            "barge_overshoot_deg": deg(m["barge_overshoot1"]), "psi2_at_800s_deg": float(psi2[-1]),
            "psi2_swing_600_800s_deg": float(np.ptp(psi2[late])), "tug_overshoot_deg": deg(m["overshoot1"]),
            "rudder_max_deg": float(np.abs(d1[ts >= 300]).max()), "roll_first_peak_deg": deg(m["roll_first_peak"]),
        }  # fmt: skip
    rec["barge_kijima"] = {k: float(getattr(b, k)) for k in ("Nb", "Nr", "Nbb", "Nrr", "Nbbr", "Nbrr")}
    traj, _ = coupled(cc)
    ts = np.asarray(traj.ts)
    u2, v2, r2 = (np.asarray(traj.channels[k]) for k in ("u2", "v2", "r2"))
    after = ts >= 300.0
    U2 = np.maximum(np.hypot(u2, v2), 1e-6)
    rec["barge_regime"] = {
        "drift_max_deg": float(np.degrees(np.abs(np.arctan2(-v2, u2)[after])).max()),
        "r_prime_max": float(np.abs(r2 * float(b.length) / U2)[after].max()),
    }
    rec["hull_models"] = barge_hull_models()
    rec["barge_yaw_moment"] = {
        name: barge_yaw_moment(_case(barge={"hull_model": name}).system)
        for name in ("kijima", "crossflow", "captive_2Bs", "captive_2B")
    }
    tug = cc.system.tug
    c44 = float(np.asarray(tug.vertical_stiffness)[1, 1])
    budget = rudder_budget(cc.system)
    heel = -float(tug.rudder_depth) * budget["Y_R"]
    rec["roll"] = {
        "C44_Nm_per_rad": c44, "rudder_heel_moment_Nm": heel, "rudder_static_heel_deg": deg(heel / c44),
        "z_R_m": float(tug.rudder_depth), "z_H_m": float(tug.hull_force_depth),
        "line_pull_heel_deg": deg(budget["line_pull"] * float(tug.tow_point_z) / c44),
    }  # fmt: skip
    rec["roll_sources"] = roll_sources()
    return rec


def markdown(rec: dict[str, Any]) -> list[str]:
    """The report's lines from ``measure``'s record: the diagnosis as it prints (a code block)."""
    L = ["# Seed 001's diagnosis: tight turn, slewing barge, small roll", "",
         "`python benchmarks/studies/seed001_diagnosis.py` (docs/yoon_kim_2012.md); angles in degrees, "
         "rates in deg/s.", "", "```"]  # fmt: skip
    L.append("== free tug, 35 deg rudder (no line) ==")
    for name, r in rec["free_tug"].items():
        L.append(
            f"{name:36s} U0 {r['free_speed']:.2f} U {r['U']:.2f} m/s r {r['rate_degps']:.2f} deg/s "
            f"R {r['radius']:.1f} m beta {r['beta_deg']:.1f} r' {r['r_prime']:.2f} adv {r['advance_over_L']:.2f} L "
            f"TD {r['tactical_diameter_over_L']:.2f} L D {r['steady_diameter_over_L']:.2f} L"
        )
    L.append("== rudders vs line at 35 deg, 2 m/s ==")
    L.append(str({k: round(v, 3) for k, v in rec["rudder_budget"].items()}))
    L.append("== yaw damping at zero drift (Kijima) ==")
    L += [f"{name} {curve}" for name, curve in rec["yaw_damping"].items()]
    L.append("== coupled 35 deg turn, 11 elements, start 300 s, 1200 s ==")
    for name, t in rec["turn"].items():
        L.append(
            f"{name:22s} r1 {t['rate1_degps']:.2f} deg/s R1 {t['radius1_m']:.0f} m TD1 "
            f"{t['tactical_diameter1_m']:.0f} m D1 {t['steady_diameter1_m']:.0f} m "
            f"r2 {t['rate2_degps']:.2f} "
            f"TD2 {t['tactical_diameter2_m']:.0f} m, T_tug after 900 s mean "
            f"{t['tension_tug_after_900s_mean_kN']:.2f} kN, "
            f"broke {t['breaking_exceeded']:.0f}, roll peak {t['roll_peak_deg']:.1f} deg"
        )
    L.append("== coupled 45 deg port course change, 11 elements, start 300 s, 800 s ==")
    for name, c in rec["course_change"].items():
        L.append(
            f"{name:40s} barge overshoot {c['barge_overshoot_deg']:.1f} deg, "
            f"psi2 at 800 s {c['psi2_at_800s_deg']:.1f}, "
            f"swing 600-800 s {c['psi2_swing_600_800s_deg']:.1f} deg, tug overshoot {c['tug_overshoot_deg']:.1f}, "
            f"max |rudder| {c['rudder_max_deg']:.1f}, roll first {c['roll_first_peak_deg']:.2f}"
        )
    L.append("barge Kijima: " + str({k: round(v, 4) for k, v in rec["barge_kijima"].items()}))
    g = rec["barge_regime"]
    L.append(f"barge regime after the start: |beta| <= {g['drift_max_deg']:.1f} deg, |r'| <= {g['r_prime_max']:.2f}")
    L.append("== barge hull model (barge.hull_model), 45 deg port course change 300-800 s, straight run 600 s ==")
    for name, r in rec["hull_models"].items():
        L.append(
            f"{name:22s} C_D {r['cd']:.3f} barge overshoot {r['barge_overshoot_deg']:.1f} deg, heading at 800 s "
            f"{r['barge_heading_end_deg']:.1f}, swing 600-800 s {r['barge_swing_deg']:.1f}, tug at 800 s "
            f"{r['tug_heading_end_deg']:.1f}, |r'| <= {r['barge_r_prime_max']:.2f}, |beta| <= "
            f"{r['barge_drift_max_deg']:.1f} deg; straight: onset {r['tension_onset_s']:.0f} s, distance "
            f"{r['distance_steady_m']:.2f} m; course-stability index C {r['course_stability']:+.3f}"
        )
    for name, moments in rec["barge_yaw_moment"].items():
        L.append(f"barge N'(r') at zero drift, {name}: " + str({k: round(v, 4) for k, v in moments.items()}))
    L.append("== roll (same course change) ==")
    o = rec["roll"]
    L.append(
        f"C44 {o['C44_Nm_per_rad'] / 1e3:.0f} kN m/rad; rudder heel moment at 35 deg -z_R Y_R = "
        f"{o['rudder_heel_moment_Nm'] / 1e3:.2f} kN m, its static heel {o['rudder_static_heel_deg']:.2f} deg; "
        f"z_R {o['z_R_m']:.2f} m, z_H {o['z_H_m']:.2f} m; the line's pull at its steady tension, "
        f"athwartships, 1 m up: {o['line_pull_heel_deg']:.2f} deg"
    )
    for name, r in rec["roll_sources"].items():
        L.append(
            f"{name:38s} first peak {r['first_peak_deg']:+.3f} deg (inward +), in 60 s inward "
            f"{r['inward_60_deg']:.3f} at {r['t_inward_60_s']:.0f} s, outward {r['outward_60_deg']:.3f} at "
            f"{r['t_outward_60_s']:.0f} s, outward max {r['outward_max_deg']:.3f}, steady {r['steady_deg']:+.3f}, "
            f"corr(roll, rudder) 60 s {r['corr_60']:+.2f}, 300 s {r['corr_300']:+.2f}, rudder {r['rudder_max_deg']:.1f}"
        )
    return L + ["```"]


def main(argv: list[str] | None = None) -> int:  # pragma: no cover - a report, run by hand
    """Measure the diagnosis and write its report (printed at the end)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "results"),
                    help="folder of seed001_diagnosis.{json,md}")  # fmt: skip
    args = ap.parse_args(argv)
    rec = measure()
    report.write_report(args.out, "seed001_diagnosis", rec, markdown(rec))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
