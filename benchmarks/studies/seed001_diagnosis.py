"""The tables of docs/yoon_kim_2012.md's diagnosis of seed 001's tight turn, slewing barge and
small roll (issue 26), printed from ``towjax.systems.yoon_kim_2012.diagnosis``'s measurements:

    python benchmarks/studies/seed001_diagnosis.py        # about 5 min on a 2-core CPU

Angles in degrees, rates in deg/s. Nothing here changes a default (the barge's cross-flow and
captive-test hull models are the options ``barge.hull_model = "crossflow"``, ``"captive_2Bs"``,
``"captive_2B"``).
"""

from __future__ import annotations

import math

import equinox as eqx
import numpy as np

from towjax.systems.yoon_kim_2012.diagnosis import (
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


def main() -> None:  # pragma: no cover - a report, run by hand
    """Print the tables of docs/yoon_kim_2012.md's diagnosis."""
    deg = math.degrees
    turn = _case(
        manoeuvre={"type": "turning", "start_s": 300.0, "direction": "starboard"}, simulation={"t_end_s": 1200.0}
    )
    s = turn.system
    print("== free tug, 35 deg rudder (no line) ==")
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
    for name, (sys_, h) in variants.items():
        r = free_tug_turn(sys_, hull=h)
        print(
            f"{name:36s} U0 {r['free_speed']:.2f} U {r['U']:.2f} m/s r {r['rate_degps']:.2f} deg/s "
            f"R {r['radius']:.1f} m beta {r['beta_deg']:.1f} r' {r['r_prime']:.2f} adv {r['advance_over_L']:.2f} L "
            f"TD {r['tactical_diameter_over_L']:.2f} L D {r['steady_diameter_over_L']:.2f} L"
        )
    print("== rudders vs line at 35 deg, 2 m/s ==")
    print({k: round(v, 3) for k, v in rudder_budget(s).items()})
    print("== yaw damping at zero drift (Kijima) ==")
    for name, h in (("tug", s.tug.hull), ("barge", s.barge.hull)):
        print(name, yaw_moment_curve(h))
    print("== coupled 35 deg turn, 11 elements, start 300 s, 1200 s ==")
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
        print(
            f"{name:22s} r1 {deg(m['turning_rate1']):.2f} deg/s R1 {m['turning_radius1']:.0f} m TD1 "
            f"{m['tactical_diameter1']:.0f} m D1 {m['steady_turning_diameter1']:.0f} m "
            f"r2 {deg(m['turning_rate2']):.2f} "
            f"TD2 {m['tactical_diameter2']:.0f} m, T_tug after 900 s mean {tt.mean() / 1e3:.2f} kN, "
            f"broke {m['breaking_exceeded']:.0f}, roll peak {deg(m['roll_peak']):.1f} deg"
        )
    print("== coupled 45 deg port course change, 11 elements, start 300 s, 800 s ==")
    cc = _case(
        manoeuvre={"type": "course_change", "start_s": 300.0, "direction": "port"}, simulation={"t_end_s": 800.0}
    )
    b = cc.system.barge.hull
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
        print(
            f"{name:40s} barge overshoot {deg(m['barge_overshoot1']):.1f} deg, psi2 at 800 s {psi2[-1]:.1f}, "
            f"swing 600-800 s {np.ptp(psi2[late]):.1f} deg, tug overshoot {deg(m['overshoot1']):.1f}, "
            f"max |rudder| {np.abs(d1[ts >= 300]).max():.1f}, roll first {deg(m['roll_first_peak']):.2f}"
        )
    print("barge Kijima:", {k: round(float(getattr(b, k)), 4) for k in ("Nb", "Nr", "Nbb", "Nrr", "Nbbr", "Nbrr")})
    traj, _ = coupled(cc)
    ts = np.asarray(traj.ts)
    u2, v2, r2 = (np.asarray(traj.channels[k]) for k in ("u2", "v2", "r2"))
    after = ts >= 300.0
    U2 = np.maximum(np.hypot(u2, v2), 1e-6)
    print(
        f"barge regime after the start: |beta| <= {np.degrees(np.abs(np.arctan2(-v2, u2)[after])).max():.1f} deg, "
        f"|r'| <= {np.abs(r2 * float(b.length) / U2)[after].max():.2f}"
    )
    print("== barge hull model (barge.hull_model), 45 deg port course change 300-800 s, straight run 600 s ==")
    for name, r in barge_hull_models().items():
        print(
            f"{name:22s} C_D {r['cd']:.3f} barge overshoot {r['barge_overshoot_deg']:.1f} deg, heading at 800 s "
            f"{r['barge_heading_end_deg']:.1f}, swing 600-800 s {r['barge_swing_deg']:.1f}, tug at 800 s "
            f"{r['tug_heading_end_deg']:.1f}, |r'| <= {r['barge_r_prime_max']:.2f}, |beta| <= "
            f"{r['barge_drift_max_deg']:.1f} deg; straight: onset {r['tension_onset_s']:.0f} s, distance "
            f"{r['distance_steady_m']:.2f} m; course-stability index C {r['course_stability']:+.3f}"
        )
    for name in ("kijima", "crossflow", "captive_2Bs", "captive_2B"):
        sys_ = _case(barge={"hull_model": name}).system
        print(f"barge N'(r') at zero drift, {name}:", {k: round(v, 4) for k, v in barge_yaw_moment(sys_).items()})
    print("== roll (same course change) ==")
    tug = cc.system.tug
    c44 = float(np.asarray(tug.vertical_stiffness)[1, 1])
    yr = rudder_budget(cc.system)["Y_R"]
    heel = -float(tug.rudder_depth) * yr
    print(
        f"C44 {c44 / 1e3:.0f} kN m/rad; rudder heel moment at 35 deg -z_R Y_R = {heel / 1e3:.2f} "
        f"kN m, its static heel {deg(heel / c44):.2f} deg; z_R {float(tug.rudder_depth):.2f} m, "
        f"z_H {float(tug.hull_force_depth):.2f} m; the line's pull at its steady tension, "
        f"athwartships, 1 m up: {deg(rudder_budget(cc.system)['line_pull'] * float(tug.tow_point_z) / c44):.2f} deg"
    )
    for name, r in roll_sources().items():
        print(
            f"{name:38s} first peak {r['first_peak_deg']:+.3f} deg (inward +), in 60 s inward "
            f"{r['inward_60_deg']:.3f} at {r['t_inward_60_s']:.0f} s, outward {r['outward_60_deg']:.3f} at "
            f"{r['t_outward_60_s']:.0f} s, outward max {r['outward_max_deg']:.3f}, steady {r['steady_deg']:+.3f}, "
            f"corr(roll, rudder) 60 s {r['corr_60']:+.2f}, 300 s {r['corr_300']:+.2f}, rudder {r['rudder_max_deg']:.1f}"
        )

if __name__ == "__main__":
    main()
