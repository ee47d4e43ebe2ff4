"""Against Fitriadhy & Yasukawa (2011): Table 5, the trends of sections 4.3 and 5.1, and the
node-count convergence of section 4.4. Reference numbers copied from the paper's Table 5."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import case, run, run_batch

# Table 5 (2B, with autopilot, SL = 0.66, l'T = -0.44, l'B = 0.5):
# l', u1_mean [m/s], psi1 [deg], psi2 [deg], Y1/L1, Y2/L2, delta1 [deg], period of psi2 [s]
TABLE_5 = {
    1.0: dict(u1_mean=2.51, psi1=1.68, psi2=46.24, Y1=0.35, Y2=0.52, delta1=8.45, period=225.0),
    2.0: dict(u1_mean=2.60, psi1=0.95, psi2=47.86, Y1=0.035, Y2=0.65, delta1=4.35, period=239.0),
    3.0: dict(u1_mean=2.64, psi1=0.81, psi2=45.86, Y1=0.05, Y2=0.66, delta1=3.82, period=250.0),
}
LENGTHS = (1.0, 2.0, 3.0)
# tolerances of the issue, with their reason: the period and the mean speed are the most
# robust outputs of a slewing simulation (10 %); amplitudes depend on the limit cycle's shape
# (psi2 15 %); the barge's lateral excursion also on the start and the window (20 %).
TOL = {"period": 0.10, "psi2": 0.15, "u1_mean": 0.10, "Y2": 0.20}


@pytest.fixture(scope="module")
def paper_runs():
    """One vmapped batch: Table 5's three lengths (0-2), section 4.3's autopilot cases (3-5:
    2Bs without, 2Bs with, 2B without), the gain study G1 = 1 and 10 with G2 = 2 G1 (6, 7;
    G1 = 5 is case 1) and the tug sizes SL = 0.5 and 1.0 at l' = 2 (8, 9; SL = 0.66 is case 1)."""
    cases = [case(f"towline.length_over_L2={lp}") for lp in LENGTHS]
    cases += [
        case('barge.preset="2Bs"', "autopilot.engaged=false"),
        case('barge.preset="2Bs"'),
        case("autopilot.engaged=false"),
        case("autopilot.G1=1.0", "autopilot.G2_s=2.0"),
        case("autopilot.G1=10.0", "autopilot.G2_s=20.0"),
        case('tug.preset="SL_0_5"'),
        case('tug.preset="SL_1_0"'),
    ]
    traj, metrics = run_batch(cases)
    assert list(traj.status) == [0] * 10
    return cases, traj, metrics


def table5_value(metrics, i, key, cases):
    if key == "u1_mean":
        return metrics["u1_mean"][i]
    if key == "period":
        return metrics["psi2_period"][i]
    if key == "psi2":
        return math.degrees(metrics["psi2_amplitude"][i])
    if key == "Y2":
        return metrics["Y2_amplitude"][i] / float(cases[i].system.barge.length)
    raise KeyError(key)


MISSES = pytest.mark.xfail(
    strict=True,
    reason="known miss, analysed in docs/tug_towline_barge.md 'Table 5' and docs/barge_swing.md: the barge "
    "slews 20-27 % more than the paper's (psi2 57-59 deg against 46-48) and its lateral excursion Y2/L2 is 50-80 % "
    "larger; neither moves with w_p, t1, the K_T slope, the rudder or the steering lag, nor with the "
    "barge's nonlinear derivatives or the line's drag and inertia (|elasticity| <= 0.13), and a "
    "large-drift cross-flow hull model does not close it (psi2 61-64 deg)",
)
# with the tow_7kn reading of section 4.1 (the default since issue 15) the mean speed and the
# slewing period are within their tolerances; under towjax's first reading (tug alone at 7 kn)
# both missed (u1 15 % slow, period 25 % long)
PASSES = ("period", "u1_mean")


@pytest.mark.parametrize("key", [*PASSES, *(pytest.param(k, marks=MISSES) for k in ("psi2", "Y2"))])
@pytest.mark.parametrize("i", [0, 1, 2])
def test_table_5_within_tolerance(paper_runs, key, i):
    cases, _, metrics = paper_runs
    ref = TABLE_5[LENGTHS[i]][key]
    assert table5_value(metrics, i, key, cases) == pytest.approx(ref, rel=TOL[key])


@pytest.fixture(scope="module")
def crossflow_runs():
    """Table 5's three lengths with the barge's large-drift hull model (``barge.hull_model =
    "crossflow"``: Table 2's linear derivatives with UFC 4-159-03's cross-flow drag)."""
    cases = [case(f"towline.length_over_L2={lp}", 'barge.hull_model="crossflow"') for lp in LENGTHS]
    traj, metrics = run_batch(cases)
    assert list(traj.status) == [0] * 3
    return cases, traj, metrics


CROSSFLOW_MISSES = {
    "psi2": "the large-drift model slews the barge more, not less: psi2 61-64 deg against 46-48 "
    "(the polynomial's 57-59; barge_swing_study.md)",
    "Y2": "Y2/L2 0.66-0.94 against 0.52-0.66: closer than the polynomial's 0.79-1.19, still 26-43 % over",
    "period": "the cross-flow drag shortens the slewing period to 174-205 s against 225-250 s "
    "(the polynomial's periods are within 2 %)",
}


@pytest.mark.slow
@pytest.mark.parametrize(
    "key", ["u1_mean", *(pytest.param(k, marks=pytest.mark.xfail(strict=True, reason=r)) for k, r in
                         CROSSFLOW_MISSES.items())],
)  # fmt: skip
@pytest.mark.parametrize("i", [0, 1, 2])
def test_table_5_with_the_large_drift_hull_model(crossflow_runs, key, i):
    """Issue 28: Table 5 under the cross-flow hull model of the barge, each metric within the
    tolerance of ``TOL``; those it misses are strict expected failures with both numbers."""
    cases, _, metrics = crossflow_runs
    assert table5_value(metrics, i, key, cases) == pytest.approx(TABLE_5[LENGTHS[i]][key], rel=TOL[key])


def test_table_5_trends(paper_runs):
    """Period of psi2 rises with l'; psi1 and delta1 fall with l' (Table 5, section 5.1);
    the mean tug speed and Y2/L2 rise with l' as in the table too."""
    _, _, m = paper_runs
    assert m["psi2_period"][0] < m["psi2_period"][1] < m["psi2_period"][2]
    assert m["psi1_amplitude"][0] > m["psi1_amplitude"][1] > m["psi1_amplitude"][2]
    assert m["delta1_amplitude"][0] > m["delta1_amplitude"][1] > m["delta1_amplitude"][2]
    assert m["u1_mean"][0] < m["u1_mean"][1] < m["u1_mean"][2]
    assert m["Y2_amplitude"][0] < m["Y2_amplitude"][1] < m["Y2_amplitude"][2]
    # a slewing barge of ~40-60 deg, as in the table (not a damped or a capsized case)
    assert np.all(np.degrees(m["psi2_amplitude"][:3]) > 35) and np.all(np.degrees(m["psi2_amplitude"][:3]) < 70)


def test_slewing_wavelength_matches_table_5(paper_runs):
    """Distance towed per slewing cycle, lambda = u1_mean * period, within 10 % of the paper's
    (565, 621, 660 m). This is the number that does not depend on the tug's thrust curve, which
    the paper leaves open: slewing of a towed barge is close to a fixed wavelength in space."""
    _, _, m = paper_runs
    for i, lp in enumerate(LENGTHS):
        ref = TABLE_5[lp]["u1_mean"] * TABLE_5[lp]["period"]
        assert m["u1_mean"][i] * m["psi2_period"][i] == pytest.approx(ref, rel=0.10)


def tail(traj, i, key, seconds):
    ts = traj.ts[i]
    return np.degrees(traj.channels[key][i][ts >= ts[-1] - seconds])


def test_section_4_3_2Bs_without_autopilot_veers_and_settles(paper_runs):
    """Tug and 2Bs deviate, then settle at a steady heading, "about 10 deg" in the paper:
    accepted within 5 deg; settled = range below 2.5 deg over the last 150 s."""
    _, traj, _ = paper_runs
    for key in ("psi1", "psi2"):
        last = tail(traj, 3, key, 150.0)
        assert np.ptp(last) < 2.5, key
        assert abs(abs(np.mean(last)) - 10.0) < 5.0, key


def test_section_4_3_2Bs_with_autopilot_returns_to_straight_path(paper_runs):
    _, traj, _ = paper_runs
    ts = traj.ts[4]
    psi2 = np.degrees(traj.channels["psi2"][4])
    early = np.ptp(psi2[(ts > 50) & (ts < 250)])
    late = np.ptp(psi2[ts > 450])
    assert late < 0.6 * early  # the barge's yaw decays
    assert np.max(np.abs(tail(traj, 4, "psi1", 200.0))) < 1.0  # tug back on its heading
    assert np.max(np.abs(traj.channels["Y1"][4])) < 5.0  # and on its track (m)
    # without autopilot the same tow drifts off by more than 100 m
    assert np.max(np.abs(traj.channels["Y1"][3])) > 100.0


def test_section_4_3_2B_slews_with_autopilot_and_veers_without(paper_runs):
    _, traj, m = paper_runs
    assert math.degrees(m["psi2_amplitude"][1]) > 30.0  # 2B fishtails on both sides
    psi2 = tail(traj, 1, "psi2", 400.0)
    assert psi2.max() > 20.0 and psi2.min() < -20.0
    assert np.max(np.abs(traj.channels["Y1"][1])) < 0.25 * 40.0  # the tug keeps its path
    assert np.max(np.abs(traj.channels["Y1"][5])) > 100.0  # without autopilot it drifts away


@pytest.mark.slow  # three node counts, three compilations (about 40 s); CI runs it with -m slow
def test_section_4_4_tension_converges_in_node_count():
    """N = 20, 30, 40 (l' = 1, as Fig. 6): tension histories at the tug agree to 0.5 % rms of
    the mean tension and 2 % at worst (the paper: "already N = 20 gave rather good results")."""
    tension = {}
    for N in (20, 30, 40):
        traj, _ = run(case("towline.length_over_L2=1.0", f"towline.nodes={N}"))
        assert int(traj.status) == 0
        tension[N] = traj.channels["tension_tug"]
    ref = tension[40]
    for N in (20, 30):
        diff = tension[N] - ref
        assert np.sqrt(np.mean(diff**2)) < 0.005 * ref.mean(), N
        assert np.max(np.abs(diff)) < 0.02 * ref.mean(), N
    assert np.ptp(ref) > 0.2 * ref.mean()  # the tension really varies (the check is not vacuous)


def test_section_4_3_gain_study(paper_runs):
    """G1 = 1, 5, 10 with G2 : G1 = 2 : 1: raising G1 from 1 to 5 increases the rudder
    deflection and reduces the tug's heading fluctuation significantly (here: by more than
    half); from 5 to 10 u1, psi2 and delta1 stay essentially the same (within 3 %, 5 %, 10 %)."""
    _, _, m = paper_runs
    g1, g5, g10 = 6, 1, 7
    assert m["psi1_amplitude"][g5] < 0.5 * m["psi1_amplitude"][g1]
    assert m["delta1_amplitude"][g5] > m["delta1_amplitude"][g1]
    assert m["u1_mean"][g10] == pytest.approx(m["u1_mean"][g5], rel=0.03)
    assert m["psi2_amplitude"][g10] == pytest.approx(m["psi2_amplitude"][g5], rel=0.05)
    assert m["delta1_amplitude"][g10] == pytest.approx(m["delta1_amplitude"][g5], rel=0.10)


def test_bigger_tug_tows_faster_in_slewing(paper_runs):
    """Conclusion of the paper: a bigger tug raises the mean towing speed. With the tow_7kn
    reading all three tugs tow at 7 kn in straight running; in slewing SL = 0.5 < 0.66 < 1.0
    (the bigger tug is disturbed less and loses less speed: 2.66, 2.70, 2.77 m/s). Each stays
    within the 1050 kW of section 4.1."""
    _, traj, m = paper_runs
    assert m["u1_mean"][8] < m["u1_mean"][1] < m["u1_mean"][9]
    assert m["u1_mean"][9] > 1.02 * m["u1_mean"][8]
    for i in (1, 8, 9):
        assert np.max(traj.channels["propeller_power"][i]) <= 1050e3 * (1 + 1e-9)


def test_section_4_1_holds_in_the_default_case(paper_runs):
    """Section 4.1 in the simulated default case: 300 rpm, D = 1.8 m, the straight tow at 7 kn
    (its initial state), and the power absorbed in slewing within the 1050 kW (and above 60 %
    of it: the engines are used, not idling as in the tug-alone reading)."""
    cases, traj, _ = paper_runs
    s = cases[1].system
    assert float(s.propeller.rpm) == 300.0 and float(s.propeller.diameter) == 1.8
    assert float(cases[1].initial_state.q_dot[0]) == pytest.approx(7.0 * 1852.0 / 3600.0, rel=1e-6)
    power = traj.channels["propeller_power"][1]
    assert 0.6 * 1050e3 < np.mean(power) and np.max(power) <= 1050e3 * (1 + 1e-9)
