"""The results tables of docs/yoon_kim_2012.md, from the current code (issue 29: docs that regenerate).

    python docs/make_yoon_kim_tables.py            # rewrite the generated blocks of docs/yoon_kim_2012.md
    python docs/make_yoon_kim_tables.py --check    # exit 1 (and say which) if a block is stale

Each block sits between ``<!-- BEGIN make_yoon_kim_tables: NAME -->`` and ``<!-- END ... -->``
markers in the page (``docs/doc_blocks.py``); the prose around them is hand-written. The blocks:

- ``results``: the section "Results against the seed": Table 3's scenarios on the defaults
  (11-element line, seed 0 of the sea), each one run of the coupled model through
  ``towjax.analysis.run.simulate_and_measure`` on the case the registry's configuration builds
  (what ``towjax simulate`` runs): straight running (600 s), the 45 deg port course change (800 s;
  also without the tug's sway-roll added mass, for the remark on issue 26), the 10/10 zig-zag and
  the 35 deg starboard turn (1800 s, as ``sweeps/yoon_kim_zigzag.toml`` and
  ``yoon_kim_turning.toml``), the beam sea (sea state 2, ITTC, 10 components, from port) and the
  0.5 kn side current from port (800 s). The seed's column is the page's, written here;
- ``barge_hull_crossflow`` and ``barge_hull_captive``: the barge hull models' table
  (``towjax.systems.yoon_kim_2012.diagnosis.barge_hull_models``: Kijima, cross-flow at UFC's C_D
  and at C_D = 1, captive_2Bs, captive_2B; the course change to 800 s and the straight run each).

Cases of one structure share one compilation (``simulate_and_measure`` is jitted), so the page
costs 12 compilations: 2.5 min on 2 shared cores (the slow test), nearly 5 min under a heavy load.

Numbers are rounded as the page writes them (angles to 0.1 deg, or 1 deg where they are large,
the first roll peaks to 1 mdeg, tensions to 1 kN, distances to 1 m or 1 cm) so that round-off of
another CPU or BLAS does not change them; a stale block means that the code's answer changed. The
slow test ``tests/repo/test_docs.py::test_yoon_kim_page_is_current`` runs ``--check``'s comparison.
"""

from __future__ import annotations

import functools
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

import equinox as eqx  # noqa: E402
import numpy as np  # noqa: E402

from towjax.analysis.run import simulate_and_measure  # noqa: E402
from towjax.core import registry  # noqa: E402
from towjax.systems.yoon_kim_2012.entry import DEFAULT_BARGE_HULL_MODEL  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_blocks  # noqa: E402
from doc_blocks import BlockPage  # noqa: E402

PAGE = Path(__file__).resolve().parent / "yoon_kim_2012.md"
START = 300.0  # s of straight running before every manoeuvre (Table 3)
COURSE_CHANGE = {"type": "course_change", "start_s": START, "direction": "port"}
ZIGZAG = {"type": "zigzag", "start_s": START, "direction": "starboard", "heading_change_deg": 10.0, "rudder_deg": 10.0}
TURNING = {"type": "turning", "start_s": START, "direction": "starboard", "rudder_deg": 35.0}
BEAM_SEA = {"spectrum": "ittc", "sea_state": 2, "components": 10, "heading_deg": 90.0}  # from port
SIDE_CURRENT = {"speed_kn": 0.5, "direction_deg": 90.0}  # from port, flowing to the east
deg = math.degrees


def _case(**sections: dict[str, Any]) -> Any:
    """The ``Case`` (seed 0) of the system's defaults with ``sections`` merged in, as the registry's
    configuration builds it for ``towjax simulate``."""
    conf = registry.get("yoon_kim_2012").configuration
    cfg = {k: dict(v) if isinstance(v, dict) else v for k, v in conf.defaults.items()}
    for name, table in sections.items():
        cfg[name] = {**cfg.get(name, {}), **table}
    return conf.build_case(cfg, 0)


@functools.cache
def _run(key: str) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, float]]:
    """(ts, channels, metrics) of the scenario ``key`` (module docstring), run once per process."""
    man = {
        "straight": ({}, 600.0),
        "course_change": (COURSE_CHANGE, 800.0),
        "course_change_no_A42": (COURSE_CHANGE, 800.0),
        "beam_sea": (COURSE_CHANGE, 800.0),
        "side_current": (COURSE_CHANGE, 800.0),
        "zigzag": (ZIGZAG, 1800.0),
        "turning": (TURNING, 1800.0),
    }
    manoeuvre, t_end = man[key]
    extra: dict[str, dict[str, Any]] = {}
    if key == "beam_sea":
        extra["waves"] = BEAM_SEA
    if key == "side_current":
        extra["current"] = SIDE_CURRENT
    case = _case(manoeuvre=manoeuvre, simulation={"t_end_s": t_end}, **extra)
    system = case.system
    if key == "course_change_no_A42":
        system = eqx.tree_at(lambda s: s.tug.sway_roll_added_mass, system, np.asarray(0.0))
    traj, m = simulate_and_measure(system, case.initial_state, 0.0, case.options)
    ch = {k: np.asarray(v) for k, v in traj.channels.items()}
    return np.asarray(traj.ts), ch, {k: float(v) for k, v in m.items()}


def _straight() -> str:
    ts, ch, m = _run("straight")
    free = ch["u1"][ts <= m["tension_onset_time"]].max()
    return (
        f"tension onset {m['tension_onset_time']:.0f} s (barge-end force > 5 % of the breaking load); tow-point "
        f"distance {m['distance_steady']:.1f} m; tug speed {free:.2f} m/s free, {m['speed_steady']:.3f} m/s towing; "
        f"snatch when the line comes taut {m['tension_max_peak'] / 1e3:.0f} kN, steady "
        f"{m['tension_tug_steady'] / 1e3:.1f} kN"
    )


def _course_change() -> str:
    ts, ch, m = _run("course_change")
    m0 = _run("course_change_no_A42")[2]
    phi, delta = np.degrees(ch["phi1"]), np.degrees(ch["delta1"])
    psi2 = -np.degrees(ch["psi2"])  # to port positive
    after = ts >= START
    w60 = after & (ts <= START + 60.0)
    i_out = int(np.argmax(np.where(w60, phi, -np.inf)))  # starboard: outward in a port turn
    i_big = int(np.argmax(np.where(after, np.abs(phi), -np.inf)))
    side = "inward" if phi[i_big] < 0.0 else "outward"
    late = ts >= ts[-1] - 200.0
    before = (ts >= ts[-1] - 400.0) & ~late
    swing, swing_before = np.ptp(psi2[late]), np.ptp(psi2[before])
    heading_change = float(registry.get("yoon_kim_2012").configuration.defaults["manoeuvre"]["heading_change_deg"])
    if abs(psi2[-1] - heading_change) <= 5.0 and swing < swing_before:  # Figs. 6(a)/7(b)'s 40-50 deg
        barge = (f"comes onto the new course in a decaying swing ({swing:.0f} deg peak to peak over "
                 f"{ts[-1] - 200.0:.0f}-{ts[-1]:.0f} s, {swing_before:.0f} deg over the 200 s before; at "
                 f"{psi2[-1]:.0f} deg at {ts[-1]:.0f} s), as the seed's barge takes the new course")  # fmt: skip
    else:
        barge = (f"slews about the new course ({swing:.0f} deg peak to peak over {ts[-1] - 200.0:.0f}-{ts[-1]:.0f} s, "
                 f"at {psi2[-1]:.0f} deg at {ts[-1]:.0f} s), unlike the seed's barge")  # fmt: skip
    return (
        f"tug on the new course: overshoot {deg(m['overshoot1']):.1f} deg, settled within 1 deg after "
        f"{m['settling_time']:.0f} s; first roll peak {deg(m['roll_first_peak']):.3f} deg inward within 15 s of the "
        f"start (`roll1_first_peak_signed_deg`; {deg(m0['roll_first_peak']):.2f} before the sway-roll added mass, "
        f"issue 26), then outward {phi[i_out]:.3f} deg {ts[i_out] - START:.0f} s after the start while the rudder "
        f"is still over, largest roll {abs(phi[i_big]):.2f} deg {side} {ts[i_big] - START:.0f} s after the start "
        f"(the line's pull); rudder up to {np.abs(delta[after]).max():.0f} deg; the barge overshoots by "
        f"{deg(m['barge_overshoot1']):.0f} deg and {barge}"
    )


def _zigzag() -> str:
    ts, ch, m = _run("zigzag")
    swing = np.abs(np.degrees(ch["psi2"][ts >= START])).max()
    return (
        f"overshoots {deg(m['overshoot1']):.1f} and {deg(m['overshoot2']):.1f} deg, period "
        f"{m['zigzag_period']:.0f} s: the tug zig-zags nearly as a free tug; the barge swings to +-{swing:.0f} deg"
    )


def _turning() -> str:
    ts, ch, m = _run("turning")
    i = int(np.argmax(ch["tension_max"]))
    broke = m["breaking_exceeded"] > 0.5
    flag = f"breaking load exceeded at {m['breaking_time']:.0f} s, flagged" if broke else "below the breaking load"
    heel = deg(m["roll_steady"])
    return (
        f"the tug turns on its own circle ({deg(m['turning_rate1']):.1f} deg/s, radius {m['turning_radius1']:.0f} m, "
        f"tactical diameter {m['tactical_diameter1']:.0f} m, steady turning diameter "
        f"{m['steady_turning_diameter1']:.0f} m, advance {m['advance1']:.0f} m), the line goes slack and snatches: "
        f"{ch['tension_max'][i] / 1e3:.0f} kN at {ts[i]:.0f} s ({flag}) with a {deg(m['roll_peak']):.0f} deg roll; "
        f"steady heel {abs(heel):.2f} deg {'inward' if heel > 0 else 'outward'}: towjax's tug girts; the seed's "
        "does not (why: the diagnosis below)"
    )


def _beam_sea() -> str:
    _, _, m = _run("beam_sea")
    brk = "no break" if m["breaking_exceeded"] < 0.5 else f"the breaking load exceeded at {m['breaking_time']:.0f} s"
    return (
        f"overshoot {deg(m['overshoot1']):.1f} deg, settled after {m['settling_time']:.0f} s; the tug rolls up to "
        f"{deg(m['roll_peak']):.2f} deg in the waves (seed 0 of the sea); {brk}"
    )


def _side_current() -> str:
    ts, ch, m = _run("side_current")
    drift = ch["Y2"][-1] - _run("course_change")[1]["Y2"][-1]  # against calm water; earth Y east
    return (
        f"the tow drifts {'east' if drift > 0.0 else 'west'} ({abs(drift):.0f} m at {ts[-1]:.0f} s against calm "
        "water), "
        f"overshoot {deg(m['overshoot1']):.1f} deg, settled after {m['settling_time']:.0f} s; "
        "the initial negative swing is not reproduced"
    )


RESULT_ROWS: tuple[tuple[str, str, Callable[[], str]], ...] = (
    ("straight running", "tension reaches the barge after about 40 s; tug-barge distance about 115 m; tug first "
     "runs free then is decelerated by the line (Figs. 4-5)", _straight),
    ("45 deg port course change", "the tow changes course well; the tug rolls largely inward at the start, like "
     "the rudder angle (Figs. 6-7; roll about -0.6 deg, the rudder within 12 deg, the barge within 15 deg of the "
     "new course)", _course_change),
    ("10/10 zig-zag (stbd first)", "very small overshoot: the barge's tension resists the change (Figs. 8-10; tug "
     "and barge within 15 deg)", _zigzag),
    ("35 deg stbd turn", "the tow turns a circle of several hundred metres at 1.84-2.0 m/s, its parts at <= 0.4 "
     "deg/s (Figs. 11-12)", _turning),
    ("beam sea (SS 2, from port)", "as in calm water, with the first-order wave oscillation (Figs. 13-14)",
     _beam_sea),
    ("side current 0.5 kn from port", "drifts, turns negatively first, then changes course (Figs. 15-16)",
     _side_current),
)  # fmt: skip


def block_results() -> str:
    rows = ["| Table 3 scenario | seed (section, figure) | towjax |", "|---|---|---|"]
    rows += [f"| {name} | {seed} | {fn()} |" for name, seed, fn in RESULT_ROWS]
    return "\n".join(rows) + "\n"


@functools.cache
def _barge_hull_models() -> dict[str, dict[str, float]]:
    from towjax.systems.yoon_kim_2012.diagnosis import barge_hull_models

    return barge_hull_models()


def _role(model: str) -> str:
    """The row label's note: which model is the system's default, and which the paper's."""
    flags = (("the default", model == DEFAULT_BARGE_HULL_MODEL), ("the paper's", model == "kijima"))
    roles = [r for r, yes in flags if yes]
    return f"({', '.join(roles)})" if roles else ""


def _hull_cells(r: dict[str, float]) -> list[str]:
    return [
        f"{r['barge_overshoot_deg']:.1f}",
        f"{r['barge_heading_end_deg']:.1f}",
        f"{r['barge_swing_deg']:.1f}",
        f"{r['tug_heading_end_deg']:.1f}",
        f"{r['barge_r_prime_max']:.2f}, {r['barge_drift_max_deg']:.1f} deg",
        f"{r['tension_onset_s']:.0f}, {r['distance_steady_m']:.2f}",
    ]


def block_barge_hull_crossflow() -> str:
    res = _barge_hull_models()
    rows = [
        "| `barge.hull_model` | C_D | barge overshoot [deg] | barge heading at 800 s [deg] | swing 600-800 s [deg, "
        "peak to peak] | tug heading at 800 s [deg] | barge max |r'|, |beta| | straight: onset [s], distance [m] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for key, label, cd in (("kijima", f'"kijima" {_role("kijima")}', "-"),
                           ("crossflow (UFC C_D)", '"crossflow"', f"{res['crossflow (UFC C_D)']['cd']:.3f} (UFC)"),
                           ("crossflow, C_D = 1", '"crossflow", `crossflow_cd = 1.0` (sensitivity)',
                            f"{res['crossflow, C_D = 1']['cd']:.1f}")):  # fmt: skip
        rows.append(f"| {label} | {cd} | " + " | ".join(_hull_cells(res[key])) + " |")
    return "\n".join(rows) + "\n"


def block_barge_hull_captive() -> str:
    res = _barge_hull_models()
    rows = [
        "| `barge.hull_model` | barge overshoot [deg] | barge heading at 800 s [deg] | swing 600-800 s [deg, peak to "
        "peak] | tug heading at 800 s [deg] | barge max \\|r'\\|, \\|beta\\| | straight: onset [s], distance [m] | C |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for key, label in (("kijima", f'"kijima" {_role("kijima")}'),
                       ("crossflow (UFC C_D)", f'"crossflow" (C_D {res["crossflow (UFC C_D)"]["cd"]:.3f})'),
                       ("crossflow, C_D = 1", '"crossflow", C_D = 1'),
                       ("captive_2Bs", f'**"captive_2Bs"** {_role("captive_2Bs")}'),
                       ("captive_2B", '"captive_2B" (bare)')):  # fmt: skip
        cells = _hull_cells(res[key]) + [f"{res[key]['course_stability']:+.3f}"]
        if key == DEFAULT_BARGE_HULL_MODEL:  # the default: its overshoot, heading and swing in bold
            cells[:3] = [f"**{c}**" for c in cells[:3]]
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


BLOCKS: dict[str, Callable[[], str]] = {
    "results": block_results,
    "barge_hull_crossflow": block_barge_hull_crossflow,
    "barge_hull_captive": block_barge_hull_captive,
}
PAGE_BLOCKS = BlockPage(PAGE, "make_yoon_kim_tables", BLOCKS)


def main(argv: list[str] | None = None) -> int:
    return doc_blocks.main(PAGE_BLOCKS, argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
