"""The seed 001 system (Yoon & Kim 2012): Kijima's derivatives, bad input, the seed's trends in
straight running and the 45 deg course change, mirror symmetry, the step-size rule, a gradient
against finite differences, and the CLI. Reference numbers are copied here with their source.

Runs share compiled programs: one vmapped batch (straight running, port and starboard course
changes: the same static structure, the manoeuvre's start and side are leaves) on a 4-element
line; the seed's 11-element runs and the other manoeuvres are behind ``slow``.
"""

from __future__ import annotations

import dataclasses
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from equinox import tree_at as eqx_tree_at

import towjax.systems.tug_towline_barge.scenario as scenario
from towjax.analysis.run import simulate_and_measure, simulate_and_measure_batch
from towjax.core import registry
from towjax.core.registry import ConfigError
from towjax.physics.hull_kijima import hull_forces, kijima_hull

NAME = "yoon_kim_2012"
RHO = 1025.0


def entry():
    """The system's configuration (``SystemEntry.configuration``: ``check``, ``build_case``)."""
    return registry.get(NAME).configuration


def config(**sections):
    cfg = scenario.merge(dict(entry().defaults), {})
    for section, table in sections.items():
        cfg[section] = {**cfg.get(section, {}), **table}
    return cfg


def stacked(cases):
    systems = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.system for c in cases])
    y0s = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.initial_state for c in cases])
    return systems, y0s


# ---- Kijima et al. (1990) -------------------------------------------------------------------------


def _kijima_reference(L, B, d, volume, mx_prime):
    """A second, independent transcription of Kijima et al. (1990) in the drift-angle form (the
    MANSIM collection's listing, written out here again), returned as v-form derivatives: beta ~
    -v', so Y'_v = -Y'_beta, N'_v = -N'_beta, Y'_vv|v| = -Y'_bb, Y'_vvr = Y'_bbr, Y'_vrr = -Y'_brr."""
    cb = volume / (L * B * d)
    k = 2 * d / L
    m_prime = volume / (0.5 * L * L * d)
    return {
        "Yv": -(math.pi * d / L + 1.4 * cb * B / L), "Yr": m_prime + mx_prime - 1.5 * cb * B / L,
        "Nv": -k, "Nr": -0.54 * k + k**2,
        "Yvv": -(2.5 * d * (1 - cb) / B + 0.5), "Yrr": 0.343 * d * cb / B - 0.07,
        "Yvvr": 1.5 * d * cb / B - 0.65, "Yvrr": -5.95 * d * (1 - cb) / B,
        "Nvv": -(-0.96 * d * (1 - cb) / B + 0.066), "Nrr": 0.5 * cb * B / L - 0.09,
        "Nvvr": -(57.5 * (cb * B / L) ** 2 - 18.4 * cb * B / L + 1.6), "Nvrr": (0.5 * d * cb / B - 0.05),
    }  # fmt: skip


def test_kijima_derivatives_match_an_independent_transcription_and_the_force_function():
    """The tug and barge of Table 1 (L, B, d, displacement): every derivative equals the second
    transcription to rounding, and the force function's Taylor coefficients at (U, 0, 0) are the
    derivatives (finite-difference-free: by jax.jacfwd / jax.hessian)."""
    for L, B, d, disp_t in ((20.0, 4.30, 1.02, 41.7), (48.0, 15.0, 1.0, 626.4)):
        V = 1e3 * disp_t / RHO
        hull = kijima_hull(L, B, d, V, -0.02, 0.01)
        ref = _kijima_reference(L, B, d, V, 0.01)
        assert float(hull.Yr) == pytest.approx(ref["Yr"], rel=1e-12)
        assert float(-hull.Yb) == pytest.approx(ref["Yv"], rel=1e-12)
        assert float(-hull.Nb) == pytest.approx(ref["Nv"], rel=1e-12)
        assert float(hull.Nr) == pytest.approx(ref["Nr"], rel=1e-12)
        assert float(-hull.Ybb) == pytest.approx(ref["Yvv"], rel=1e-12)
        assert float(-hull.Nbb) == pytest.approx(ref["Nvv"], rel=1e-12)
        assert float(-hull.Ybrr) == pytest.approx(ref["Yvrr"], rel=1e-12)
        assert float(hull.Nbbr) == pytest.approx(ref["Nvvr"], rel=1e-12)
        U = 2.0
        q = 0.5 * RHO * L * d * U * U
        jac = jax.jacfwd(lambda vr, h=hull, u=U: jnp.stack(hull_forces(h, RHO, u, vr[0], vr[1])))(jnp.zeros(2))
        # Y = q (Y'v v' + Y'r r'), v' = v / U, r' = r L / U
        assert float(jac[1, 0]) == pytest.approx(q * ref["Yv"] / U, rel=1e-6)
        assert float(jac[1, 1]) == pytest.approx(q * ref["Yr"] * L / U, rel=1e-6)
        assert float(jac[2, 0]) == pytest.approx(q * L * ref["Nv"] / U, rel=1e-6)
        assert float(jac[2, 1]) == pytest.approx(q * L * ref["Nr"] * L / U, rel=1e-6)
        # mirror: (u, -v, -r) gives (X, -Y, -N)
        f = np.array(hull_forces(hull, RHO, U, 0.3, 0.02))
        g = np.array(hull_forces(hull, RHO, U, -0.3, -0.02))
        np.testing.assert_allclose(g, f * np.array([1, -1, -1]), rtol=1e-13)


def test_kijima_against_published_captive_derivatives_of_kvlcc2():
    """No published worked example of Kijima's formulae was found; the check is against captive
    model tests of a conventional hull inside the formulae's range: KVLCC2 (L 320 m, B 58 m,
    d 20.8 m, volume 312 600 m^3, m'_x 0.022), Yasukawa & Yoshimura (2015), J. Mar. Sci. Technol.
    20, Table 3: Y'v = -0.315, Y'r = 0.083, N'v = -0.137, N'r = -0.049. Tolerances: an empirical
    regression over a database of other ships, 35 % on the sway derivatives, 15 % on the yaw ones
    (the yaw derivatives depend on k = 2d/L alone and are the formulae's best part)."""
    hull = kijima_hull(320.0, 58.0, 20.8, 312_600.0, -0.022, 0.022)
    assert float(-hull.Yb) == pytest.approx(-0.315, rel=0.35)
    assert float(hull.Yr) == pytest.approx(0.083, rel=0.35)
    assert float(-hull.Nb) == pytest.approx(-0.137, rel=0.15)
    assert float(hull.Nr) == pytest.approx(-0.049, rel=0.15)


# ---- bad input ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("sections", "path"),
    [
        ({"towline": {"axial_stiffness_N": 0.0}}, "towline.axial_stiffness_N"),
        ({"towline": {"axial_stiffness_N": -5.0}}, "towline.axial_stiffness_N"),
        ({"towline": {"diameter_m": 0.0}}, "towline.diameter_m"),
        ({"towline": {"length_m": 20.0}}, "towline.length_m"),
        ({"manoeuvre": {"type": "figure_eight"}}, "manoeuvre.type"),
        ({"manoeuvre": {"direction": "up"}}, "manoeuvre.direction"),
        ({"simulation": {"save_dt_s": 0.3}}, "simulation.save_dt_s"),
        ({"waves": {"sea_state": 2, "Hs_m": -1.0}}, "waves.Hs_m"),
        ({"barge": {"hull_model": "skeg"}}, "barge.hull_model"),
        ({"barge": {"crossflow_cd": 1.0}}, "barge.crossflow_cd"),
        ({"barge": {"hull_model": "crossflow", "crossflow_cd": -1.0}}, "barge.crossflow_cd"),
    ],
)
def test_bad_input_is_an_error_naming_the_field(sections, path):
    cfg = config(**sections)
    errors = entry().check(cfg)
    assert any(p == path for p, _ in errors), errors
    with pytest.raises(ConfigError) as info:
        entry().build_case(cfg, 0)
    assert any(p == path for p, _ in info.value.errors)


@pytest.mark.parametrize(("barge", "value"), [({"hull_model": "skeg"}, "skeg"),
                                              ({"hull_model": "crossflow", "crossflow_cd": 9.5}, "9.5"),
                                              ({"hull_model": "kijima", "crossflow_cd": 0.7}, "0.7")])  # fmt: skip
def test_a_bad_barge_hull_model_is_refused_naming_the_field_and_the_value(barge, value):
    [(path, message)] = entry().check(config(barge=barge))
    assert path.startswith("barge.") and value in message, (path, message)


def test_a_line_shorter_than_the_start_distance_names_the_distance():
    errors = entry().check(config(initial={"tow_point_distance_m": 130.0}))
    [(path, message)] = errors
    assert path == "towline.length_m" and "130" in message


# ---- the barge's cross-flow hull model (issue 26, barge.hull_model = "crossflow") -----------------------


@pytest.fixture(scope="module")
def barge_models():
    """{"kijima": system, "crossflow": system} (3-element line, 10 s: only the systems are used)."""
    short = {"towline": {"elements": 3}, "simulation": {"t_end_s": 10.0}}
    return {m: entry().build_case(config(barge={"hull_model": m}, **short), 0).system for m in ("kijima", "crossflow")}


def test_the_crossflow_option_builds_the_ufc_drag_and_keeps_kijimas_linear_derivatives(barge_models):
    """``barge.hull_model = "crossflow"`` gives the barge a ``CrossflowDrag`` of UFC 4-159-03's
    deep-water C_D = 0.22 sqrt(L C_m / (B C_b)) of Table 1's barge (L 48 m, B 15 m, d 1 m, 626.4 t:
    C_b 0.849, C_m 0.996 by Kerlen's relation, C_D 0.426), "kijima" none; at straight running the
    cross-flow model's derivatives dY/dv, dY/dr, dN/dv, dN/dr are Kijima's (the drag is of second
    order) and its surge force is Kijima's."""
    from towjax.systems.yoon_kim_2012.model import barge_hull_forces

    k, c = barge_models["kijima"].barge, barge_models["crossflow"].barge
    assert k.crossflow is None
    cb = 626.4e3 / RHO / (48.0 * 15.0 * 1.0)
    cm = 1.006 - 0.0056 * cb**-3.56
    assert float(c.crossflow.cd) == pytest.approx(0.22 * math.sqrt(48.0 * cm / (15.0 * cb)), rel=1e-12)
    assert float(c.crossflow.cd) == pytest.approx(0.426, abs=5e-4)
    jac = {name: np.asarray(jax.jacfwd(lambda vr, b=b: jnp.stack(barge_hull_forces(b, RHO, 2.0, vr[0], vr[1])))(
        jnp.zeros(2))) for name, b in (("kijima", k), ("crossflow", c))}  # fmt: skip
    # to 1e-6: Kijima's U carries a 1e-3 m/s floor (hull_kijima._SPEED_FLOOR: 1.25e-7 at 2 m/s), |u| none
    np.testing.assert_allclose(jac["crossflow"], jac["kijima"], rtol=1e-6, atol=1e-6 * np.abs(jac["kijima"]).max())
    fk, fc = (np.asarray(barge_hull_forces(b, RHO, 1.8, -0.6, 0.05)) for b in (k, c))
    assert fc[0] == pytest.approx(fk[0], rel=1e-12)
    assert abs(fc[2] - fk[2]) > 0.1 * abs(fk[2])  # the nonlinear yaw moment differs at large drift


@pytest.mark.parametrize("beta_deg", [0.0, 10.0, 18.0, -18.0])
def test_the_crossflow_barges_yaw_moment_damps_the_yaw_rate_at_large_drift(barge_models, beta_deg):
    """The course change drives the barge to |r'| = 0.69 at drifts up to 18 deg (docs: diagnosis).
    With the cross-flow model the yaw moment's part due to the rate, N'(r') - N'(0), opposes r' for
    r' = +-0.2 ... +-1.0 at each drift; Kijima's formulae (N'_rr = +0.043 outside their range) give
    at zero drift a moment WITH the rate beyond r' = 0.49 (anti-damping; asserted as the reason)."""
    from towjax.systems.yoon_kim_2012.diagnosis import barge_yaw_moment

    rps = (-1.0, -0.69, -0.5, -0.2, 0.2, 0.5, 0.69, 1.0)
    n = barge_yaw_moment(barge_models["crossflow"], (0.0, *rps), beta_deg)
    for rp in rps:
        assert (n[rp] - n[0.0]) * rp < 0.0, (rp, n)
    if beta_deg == 0.0:
        nk = barge_yaw_moment(barge_models["kijima"], (0.69, -0.69))
        assert nk[0.69] > 0.0 and nk[-0.69] < 0.0


def test_the_barge_hull_model_reaches_the_coupled_vector_field(barge_models):
    """The coupled field reads the option: a yawing barge (2 m/s, r' = 0.69) accelerates in yaw
    the other way with the cross-flow model than with Kijima's; the tug's rates are identical."""
    from dataclasses import replace

    from towjax.systems.yoon_kim_2012.model import initial_state, vector_field

    out = {}
    for name, system in barge_models.items():
        y = initial_state(system, 30.0)
        y = replace(y, barge=jnp.asarray(y.barge).at[3].set(2.0).at[5].set(0.69 * 2.0 / 48.0))
        out[name] = vector_field(system, jnp.asarray(0.0), y)
    rk, rc = float(out["kijima"].barge[5]), float(out["crossflow"].barge[5])
    assert rk > 0.0 > rc  # Kijima's moment drives the rate further, the cross-flow drag brakes it
    np.testing.assert_array_equal(np.asarray(out["kijima"].tug_velocity), np.asarray(out["crossflow"].tug_velocity))


def test_the_sway_roll_added_mass_couples_the_tugs_sway_and_roll(barge_models):
    """Issue 26: the tug's roll carries -A_42 v_dot, the roll moment of the water's reaction to the
    sway acceleration, with the database's lowest-frequency A_42 (2.11e4 kg m; -A_42 / m_y = 0.82 m:
    the Wigley hull's sway pressure has the roll moment about the waterline of a force 0.82 m above
    it, capytaine); one way, the sway unchanged. At 2 m/s with the rudder 20 deg to port (its
    force pushes the stern to starboard: v_dot > 0), the coupling heels the tug further inward (roll
    acceleration more negative, to port) than the rudder's moment alone, and the starboard rudder
    mirrors it exactly."""
    from dataclasses import replace

    from towjax.hydro.database import load
    from towjax.systems.yoon_kim_2012.model import initial_state, vector_field

    system = barge_models["kijima"]
    a0 = np.asarray(load("tug_yoon_kim").added_mass)[0]
    assert float(system.tug.sway_roll_added_mass) == pytest.approx(float(a0[3, 1]), rel=1e-6)
    assert float(system.tug.sway_roll_added_mass) == pytest.approx(2.11e4, rel=0.01)
    uncoupled = eqx_tree_at(lambda s: s.tug.sway_roll_added_mass, system, np.asarray(0.0))

    def rates(s, delta_deg):
        y = initial_state(s, 30.0)
        y = replace(y, tug_velocity=jnp.asarray(y.tug_velocity).at[0].set(2.0),
                    rudder_angle=jnp.asarray(math.radians(delta_deg)))  # fmt: skip
        d = vector_field(s, jnp.asarray(0.0), y).tug_velocity
        return float(d[1]), float(d[3])

    (v_c, p_c), (v_u, p_u) = rates(system, -20.0), rates(uncoupled, -20.0)
    assert v_c == v_u > 0.0
    assert p_c < p_u < 0.0
    assert rates(system, 20.0) == pytest.approx((-v_c, -p_c), rel=1e-9)


@pytest.fixture(scope="module")
def barge_hull_course_change():
    """``diagnosis.barge_hull_models`` for Kijima's barge, the cross-flow barge and the captive-test
    derivatives of seed 000's barges 2Bs and 2B (issue 26; 11 elements, the 45 deg port course
    change from 300 s to 800 s, and the default straight run; about 2 min here):
    {"kijima", "crossflow", "captive_2Bs", "captive_2B": ...}."""
    from towjax.systems.yoon_kim_2012.diagnosis import BARGE_HULL_VARIANTS, barge_hull_models

    names = {"kijima": "kijima", "crossflow (UFC C_D)": "crossflow", "captive_2Bs": "captive_2Bs",
             "captive_2B": "captive_2B"}  # fmt: skip
    res = barge_hull_models(variants=tuple(v for v in BARGE_HULL_VARIANTS if v[0] in names))
    return {names[k]: v for k, v in res.items()}


@pytest.mark.slow
def test_the_crossflow_barge_overshoots_less_and_leaves_the_straight_run_unchanged(barge_hull_course_change):
    """docs/yoon_kim_2012.md's table, model against model: with the cross-flow model the barge
    overshoots less than with Kijima's (measured 23.6 against 30.8 deg) and swings less over
    600-800 s (42.2 against 62.0 deg, below three quarters), the tug ends on its course either way
    (within 2 deg), and the straight run's onset (40 s) and steady distance are Kijima's exactly
    (no yaw, no drift: the models agree there). The paper's 15 deg is the strict xfail below."""
    k, c = barge_hull_course_change["kijima"], barge_hull_course_change["crossflow"]
    assert c["barge_overshoot_deg"] < k["barge_overshoot_deg"]
    assert c["barge_swing_deg"] < 0.75 * k["barge_swing_deg"]
    for r in (k, c):
        assert r["tug_heading_end_deg"] == pytest.approx(45.0, abs=2.0)
    assert c["tension_onset_s"] == k["tension_onset_s"] == 40.0
    assert c["distance_steady_m"] == pytest.approx(k["distance_steady_m"], rel=1e-9)


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Fig. 7(b): barge overshoot within 15 deg; model with barge.hull_model = 'crossflow' "
    "(UFC C_D 0.426): 23.6 deg (Kijima's 30.8): the cross-flow drag is second order and leaves Kijima's weak "
    "linear N'r = -0.021",
)
def test_paper_course_change_barge_overshoot_with_the_crossflow_barge(barge_hull_course_change):
    overshoot = barge_hull_course_change["crossflow"]["barge_overshoot_deg"]
    assert _within(overshoot, "course_change_barge_overshoot"), overshoot


@pytest.mark.slow
def test_2bs_captive_derivatives_damp_the_barges_swing_more_than_kijimas(barge_hull_course_change):
    """docs/yoon_kim_2012.md's table, model against model: with 2Bs's captive derivatives (N'r
    -0.0742 against Kijima's -0.021) the barge overshoots less and swings less over 600-800 s than
    with Kijima's formulae; the tug ends on its course; the straight run's onset and distance are
    Kijima's exactly (X'_uu unchanged, no drift or yaw). Model-against-model bounds only."""
    runs = barge_hull_course_change
    k, s = runs["kijima"], runs["captive_2Bs"]
    assert s["barge_overshoot_deg"] < k["barge_overshoot_deg"]
    assert s["barge_swing_deg"] < 0.5 * k["barge_swing_deg"]
    assert s["barge_r_prime_max"] < k["barge_r_prime_max"]
    for r in runs.values():
        assert r["tug_heading_end_deg"] == pytest.approx(45.0, abs=2.0)
        assert r["tension_onset_s"] == k["tension_onset_s"]
        assert r["distance_steady_m"] == pytest.approx(k["distance_steady_m"], rel=1e-9)
    assert runs["captive_2Bs"]["course_stability"] > 0.0 > runs["captive_2B"]["course_stability"]
    assert not math.isnan(s["barge_heading_end_deg"])


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Fig. 7(b): barge overshoot within 15 deg; model with the paper's barge.hull_model = 'kijima': "
    "30.8 deg: the box barge's Kijima yaw damping vanishes at r' = 0.49 (N'rr = +0.043, L/B 3.2 outside the "
    "formulae's 4-8); the default captive_2Bs barge's 15.6 is the strict xfail on the paper's fixture",
)
def test_paper_course_change_barge_overshoot_with_the_kijima_barge(barge_hull_course_change):
    overshoot = barge_hull_course_change["kijima"]["barge_overshoot_deg"]
    assert _within(overshoot, "course_change_barge_overshoot"), overshoot


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Figs. 6(a), 7(b): barge on the 45 deg course at 800 s (40-50 deg); model with the paper's "
    "barge.hull_model = 'kijima': 68.9 deg, slewing 62 deg peak to peak over 600-800 s (Kijima's weak linear "
    "N'r = -0.021, docs: diagnosis); the default captive_2Bs barge passes (49.0 deg)",
)
def test_paper_course_change_barge_heading_at_800_s_with_the_kijima_barge(barge_hull_course_change):
    heading = barge_hull_course_change["kijima"]["barge_heading_end_deg"]
    assert _within(heading, "course_change_barge_heading_at_800_s"), heading


# ---- step size ---------------------------------------------------------------------------------------


def test_the_step_follows_the_lines_fastest_mode():
    """The fixed step is at most the line's stable RK4 step (towline_elastic.stable_time_step),
    divides the sample period, and falls as the line gets stiffer or finer."""
    from types import SimpleNamespace

    from towjax.physics import towline_elastic
    from towjax.systems.yoon_kim_2012.entry import time_step

    c = entry().build_case(config(simulation={"t_end_s": 10.0}, towline={"elements": 4}), 0)
    steps = []
    for changes in ({}, {"axial_stiffness": 4 * float(c.system.line.axial_stiffness)}):
        for n in (4, 8):
            line = towline_elastic.yoon_kim_2012_line(n, **changes)
            dt = time_step(SimpleNamespace(line=line), 1.0, 1.0)
            assert dt <= float(towline_elastic.stable_time_step(line, relative_speed=5.0)) * (1 + 1e-12)
            assert abs(0.5 / dt - round(0.5 / dt)) < 1e-9
            steps.append(dt)
    assert c.options.dt0 == pytest.approx(steps[0])
    assert steps[1] < 0.7 * steps[0] and steps[2] < 0.7 * steps[0]


def test_diverged_flags_a_runaway_case_in_its_own_row():
    c = entry().build_case(config(simulation={"t_end_s": 10.0}), 0)
    n = 5
    ch = {k: np.zeros((n, 2)) for k in c.system.channels}
    ch["tow_point_distance"][:] = 100.0
    ch["u1"][3, 1] = 80.0  # case 1 runs away
    flags = np.asarray(c.system.diverged({k: jnp.asarray(v) for k, v in ch.items()}))
    assert flags.tolist() == [False, True]


# ---- the seed's trends: straight running and the 45 deg course change (one compiled batch) -------------

T_END = 130.0
START = 70.0
ELEMENTS = 4


@pytest.fixture(scope="module")
def course_batch():
    """Five cases of one static structure (course_change, 4 elements, 10 wave components): straight
    running (the course change never starts), the 45 deg course change to port and to starboard,
    and the same two in a sea state 2 and a 0.5 kn current, mirrored (port: waves travelling to and
    current flowing to 90 deg, i.e. from port; starboard: 270 deg, from starboard)."""
    base = {"towline": {"elements": ELEMENTS}, "simulation": {"t_end_s": T_END}}

    def disturbed(direction, to_deg):
        return entry().build_case(config(
            manoeuvre={"type": "course_change", "start_s": START, "direction": direction},
            waves={"spectrum": "ittc", "sea_state": 2, "components": 10, "heading_deg": to_deg},
            current={"speed_kn": 0.5, "direction_deg": to_deg}, **base), 3)  # fmt: skip

    cases = [
        entry().build_case(config(manoeuvre={"type": "course_change", "start_s": 1e6}, **base), 0),
        entry().build_case(config(manoeuvre={"type": "course_change", "start_s": START, "direction": "port"},
                                  **base), 0),
        entry().build_case(config(manoeuvre={"type": "course_change", "start_s": START, "direction": "starboard"},
                                  **base), 0),
        disturbed("port", 90.0),
        disturbed("starboard", 270.0),
    ]  # fmt: skip
    systems, y0s = stacked(cases)
    traj, metrics = simulate_and_measure_batch(systems, y0s, 0.0, cases[0].options)
    traj = jax.tree.map(np.asarray, traj)
    flags = np.asarray(jax.vmap(lambda s, ch: s.diverged({k: v[:, None] for k, v in ch.items()})[0])(
        systems, traj.channels))  # fmt: skip
    return cases, traj, {k: np.asarray(v) for k, v in metrics.items()}, flags


def test_straight_running_reaches_the_barge_after_about_40_s_and_settles_near_the_line_length(course_batch):
    """Seed section 3.2: "after about 40 seconds, the tension starts to act on the barge" and "the
    distance between the tugboat and the towed barge keeps well about 115 m". Tolerances: the onset
    within 30-55 s (the start distance of the tow points is not in the paper: towjax starts them
    30 m apart, docs/yoon_kim_2012.md, so the onset time checks the tug's acceleration over the
    85 m of slack, not an independent prediction); the tow-point distance over the last 60 s within
    3 % of 115 m (the line's stretch at the steady tension is below 1 %, its sag the rest)."""
    _, traj, m, flags = course_batch
    assert not flags.any()
    assert (np.asarray(traj.status) == 0).all()
    assert 30.0 <= m["tension_onset_time"][0] <= 55.0
    assert m["distance_steady"][0] == pytest.approx(115.0, rel=0.03)
    # the line is taut and carries the barge's resistance; it never reaches the breaking load
    assert m["tension_barge_steady"][0] > 1e3
    assert m["breaking_exceeded"][0] == 0.0
    # the tug runs free first (faster than the tow), then the line decelerates it (Fig. 4(b))
    u1 = traj.channels["u1"][0]
    assert u1[:35].max() > 1.05 * u1[-20:].mean()


def test_the_tow_changes_course_as_commanded_and_the_tug_rolls_inward(course_batch):
    """Seed section 3.3: "the towing system changes the preselected course well" and "roll of the
    tugboat occurs largely inward when it starts to change its course". The tug's heading within
    2 deg of 45 deg at the end (an autopilot with no integral action, a steady line pull);
    the barge follows to the same side (more than 5 deg 60 s after the start: it lags the tug by a
    minute, as the seed's Fig. 7(b) shows for the line's elements);
    the tug is heeled to the inside of the turn when its rudder is furthest over after the start."""
    _, traj, m, _ = course_batch
    for i, sign in ((1, -1.0), (2, 1.0)):
        psi1 = traj.channels["psi1"][i]
        assert sign * psi1[-1] == pytest.approx(math.radians(45.0), abs=math.radians(2.0))
        assert sign * traj.channels["psi2"][i][-1] > math.radians(5.0)
        assert m["roll_first_peak"][i] > math.radians(0.05)
        assert m["overshoot1"][i] < math.radians(10.0)
        assert np.isfinite(m["settling_time"][i])


@pytest.mark.parametrize(("port", "starboard"), [(1, 2), (3, 4)], ids=["calm", "waves_and_current"])
def test_a_starboard_course_change_mirrors_the_port_one(course_batch, port, starboard):
    """Mirror symmetry, in calm water and with mirrored waves and current (the same sea, travelling
    to 90 deg and to 270 deg): Y, headings, rates, roll and rudder change sign, X, speeds, heave,
    pitch and tensions stay; to 1e-6 of each signal's range (float64 round-off in 8000 RK4 steps)."""
    _, traj, _, flags = course_batch
    assert not flags[[port, starboard]].any()
    odd = ("Y1", "psi1", "phi1", "r1", "v1", "delta1", "Y2", "psi2", "r2", "v2", "line_mid_Y")
    even = ("X1", "u1", "X2", "u2", "tension_tug", "tension_barge", "tow_point_distance", "line_mid_Z", "Z1", "theta1")
    for k in odd + even:
        a, b = traj.channels[k][port], traj.channels[k][starboard]
        scale = max(np.ptp(a), 1e-9)
        np.testing.assert_allclose(b, -a if k in odd else a, atol=1e-6 * scale, err_msg=k)
    if port == 3:  # the disturbances do act: the disturbed run differs from the calm one
        assert np.ptp(traj.channels["phi1"][3]) > 2 * np.ptp(traj.channels["phi1"][1])


# ---- gradient -------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_gradient_of_the_steady_distance_wrt_line_length_matches_finite_differences():
    """d(distance_steady)/d(towline length) by forward-mode autodiff through the fixed-step run
    against a central difference (h = 1e-3 m); 3 elements, 40 s, the tow points 114.9 m apart at
    the start so that the line is taut from its first sag on (a segment going slack switches its
    damping force on and off, a jump whose timing autodiff does not see: from the default slack
    start, 30 m apart, the two differ by 0.3 %). Agreement to 1e-4 relative (float64; the
    difference's truncation error is O(h^2))."""
    import equinox as eqx

    c = entry().build_case(config(towline={"elements": 3}, simulation={"t_end_s": 40.0},
                                  initial={"tow_point_distance_m": 114.9},
                                  manoeuvre={"type": "course_change", "start_s": 1e6}), 0)  # fmt: skip

    def metric(length):
        s = eqx.tree_at(lambda s: s.line.unstretched_length, c.system, length)
        _, m = simulate_and_measure(s, c.initial_state, 0.0, c.options)
        return m["distance_steady"]

    L0 = jnp.asarray(115.0)
    _, slope = jax.jit(lambda L: jax.jvp(metric, (L,), (jnp.ones(()),)))(L0)
    h = 1e-3
    values = jax.jit(jax.vmap(metric))(jnp.stack([L0 + h, L0 - h]))
    fd = (values[0] - values[1]) / (2 * h)
    assert float(slope) == pytest.approx(float(fd), rel=1e-4)
    assert 0.2 < float(slope) < 1.5  # a longer line holds the barge further back


@pytest.mark.slow
def test_gradient_of_the_course_change_overshoot_wrt_the_autopilot_gain_matches_finite_differences():
    """d(overshoot1)/d(G2) of a 45 deg port course change (3 elements, near-taut start, the change at
    20 s, 100 s) by forward-mode autodiff against a central difference (h = 1e-4 s). The overshoot
    is a maximum over the saved samples: its derivative is that of the sample where it is reached,
    and h is small enough that this sample does not change. Agreement to 1e-3 relative; a stiffer
    derivative action (larger G2) reduces the overshoot."""
    import equinox as eqx

    c = entry().build_case(config(towline={"elements": 3}, simulation={"t_end_s": 100.0},
                                  initial={"tow_point_distance_m": 114.9},
                                  manoeuvre={"type": "course_change", "start_s": 20.0}), 0)  # fmt: skip

    def metric(g2):
        s = eqx.tree_at(lambda s: s.manoeuvre_params.G2, c.system, g2)
        _, m = simulate_and_measure(s, c.initial_state, 0.0, c.options)
        return m["overshoot1"]

    g0 = jnp.asarray(10.0)
    _, slope = jax.jit(lambda g: jax.jvp(metric, (g,), (jnp.ones(()),)))(g0)
    h = 1e-4
    values = jax.jit(jax.vmap(metric))(jnp.stack([g0 + h, g0 - h]))
    fd = (values[0] - values[1]) / (2 * h)
    assert float(slope) == pytest.approx(float(fd), rel=1e-3)
    assert float(slope) < 0.0


# ---- CLI ---------------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_simulate_cli_runs_the_system(tmp_path, capsys):
    from towjax.cli import main

    path = tmp_path / "s.toml"
    path.write_text('system = "yoon_kim_2012"\n[towline]\nelements = 3\n[simulation]\nt_end_s = 20.0\n')
    out = tmp_path / "run.parquet"
    code = main(["simulate", str(path), "-o", str(out), "--json"])
    assert code == 0
    shown = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert shown["status"] == "ok"
    import pyarrow.parquet as pq

    table = pq.read_table(out)
    assert "tension_tug_kN" in table.column_names and table.num_rows == 21


@pytest.mark.slow
def test_sweep_cli_runs_the_quick_sweep(tmp_path):
    """``towjax sweep sweeps/yoon_kim_quick.toml``: 4 cases, every one ok and not diverged."""
    from pathlib import Path

    import pandas as pd

    from towjax.cli import main

    sweep = Path(__file__).resolve().parents[3] / "sweeps" / "yoon_kim_quick.toml"
    assert main(["sweep", str(sweep), "-o", str(tmp_path / "out")]) == 0
    cases = pd.read_parquet(tmp_path / "out" / "cases")
    assert len(cases) == 4 and (cases["status"] == "ok").all()
    assert np.isfinite(cases["overshoot1_deg"]).all()


# ---- the seed's 11-element line and the other manoeuvres (slow) ------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["zigzag", "turning"])
def test_zigzag_and_turning_give_their_metrics(kind):
    """10/10 zig-zag and 35 deg turning circle after straight running, 11 elements: the metrics are
    finite and physical. (The seed shows a small zig-zag overshoot, "the tension due to barge
    prevents changing course", and a turning tow at 1.85-2.0 m/s; towjax's tug zig-zags with
    overshoots of about 7 deg and a 42 s period and girts in the turn, docs/yoon_kim_2012.md, so
    these bounds check the metrics' definitions and the run, not the seed's figures.)"""
    man = {"type": kind, "start_s": 100.0, "direction": "starboard"}
    if kind == "zigzag":
        man |= {"heading_change_deg": 10.0, "rudder_deg": 10.0}
    c = entry().build_case(config(manoeuvre=man, simulation={"t_end_s": 700.0 if kind == "turning" else 600.0}), 0)
    traj, m = simulate_and_measure(c.system, c.initial_state, 0.0, c.options)
    m = {k: float(v) for k, v in m.items()}
    assert int(traj.status) == 0
    if kind == "zigzag":
        assert 0.0 < m["overshoot1"] < math.radians(15.0)
        assert 0.0 < m["overshoot2"] < math.radians(15.0)
        assert 20.0 < m["zigzag_period"] < 600.0
    else:
        assert m["tactical_diameter1"] > 0 and m["advance1"] > 0 and m["transfer1"] > 0
        assert m["turning_radius1"] > 20.0


# ---- the metrics' definitions on synthetic runs (no simulation) -------------------------------------------


def _synthetic_run(kind, sign, radius=50.0, speed=2.0, start=100.0, t_end=700.0, roll=None):
    """(system stand-in, ts, channels) of a tug and a barge that run straight north at ``speed``
    [m/s] and from ``start`` [s] turn to the ``sign`` side (+1 starboard) on a circle of ``radius``
    [m] (the barge on one of 2 x radius, from the same execute point), sampled every 0.5 s; the
    roll channel is ``roll(t - start)`` [rad] for a starboard turn, mirrored for a port one."""
    from types import SimpleNamespace

    ts = np.arange(0.0, t_end + 0.25, 0.5)
    ch = {k: np.zeros_like(ts) for k in ("tension_barge", "tension_tug", "tension_max", "tow_point_distance",
                                          "u1", "v1", "u2", "v2", "delta1", "zigzag_sign")}  # fmt: skip
    for n, R in (("1", radius), ("2", 2.0 * radius)):
        tau = np.clip(ts - start, 0.0, None)
        ang = speed * tau / R  # heading change [rad]
        straight = np.minimum(ts, start) * speed
        ch["X" + n] = straight + R * np.sin(ang)
        ch["Y" + n] = sign * R * (1.0 - np.cos(ang))
        ch["psi" + n] = sign * ang
        ch["r" + n] = np.where(ts >= start, sign * speed / R, 0.0)
        ch["u" + n] = np.full_like(ts, speed)
    ch["phi1"] = np.zeros_like(ts) if roll is None else sign * roll(ts - start)
    params = SimpleNamespace(start_time=jnp.asarray(start), sign=jnp.asarray(float(sign)),
                             heading_change=jnp.asarray(math.radians(45.0)))  # fmt: skip
    system = SimpleNamespace(manoeuvre_params=params, manoeuvre=kind, line=SimpleNamespace(breaking_load=1e5))
    return system, jnp.asarray(ts), {k: jnp.asarray(v) for k, v in ch.items()}


@pytest.mark.parametrize("sign", [1, -1], ids=["starboard", "port"])
def test_turning_metrics_on_a_circle_of_known_radius(sign):
    """A turn that starts on its steady circle at once (radius R = 50 m for the tug, 100 m for the
    barge, 2 m/s): ITTC 7.5-04-02-01's advance (at 90 deg) = R, transfer = R, tactical diameter (at
    180 deg) = 2 R, steady turning diameter = 2 R, rate = U / R, radius = R, for tug and barge;
    a port turn gives the same numbers (the metrics are measured to the turn's side). Tolerances:
    the 0.5 s samples' linear interpolation (an arc of 1 m chord, error < 0.1 %)."""
    from towjax.systems.yoon_kim_2012.metrics import manoeuvre_metrics

    system, ts, ch = _synthetic_run("turning", sign)
    m = {k: float(v) for k, v in manoeuvre_metrics(system, ts, ch).items()}
    for n, R in (("1", 50.0), ("2", 100.0)):
        assert m["advance" + n] == pytest.approx(R, rel=2e-3)
        assert m["transfer" + n] == pytest.approx(R, rel=2e-3)
        assert m["tactical_diameter" + n] == pytest.approx(2 * R, rel=2e-3)
        assert m["steady_turning_diameter" + n] == pytest.approx(2 * R, rel=1e-6)
        assert m["turning_radius" + n] == pytest.approx(R, rel=1e-9)
        assert m["turning_rate" + n] == pytest.approx(2.0 / R, rel=1e-9)


def test_steady_turning_diameter_needs_a_quarter_circle_past_180_deg():
    """A run that ends 45 deg past the tactical-diameter point has no steady diameter (NaN):
    the fit needs 90 deg of arc; with a little more than 90 deg it has one."""
    from towjax.systems.yoon_kim_2012.metrics import manoeuvre_metrics

    R, U = 50.0, 2.0
    short = 100.0 + (math.pi * 1.25) * R / U
    m = manoeuvre_metrics(*_synthetic_run("turning", 1, t_end=round(short)))
    assert np.isnan(float(m["steady_turning_diameter1"]))
    assert np.isfinite(float(m["tactical_diameter1"]))
    longer = 100.0 + (math.pi * 1.55) * R / U
    m = manoeuvre_metrics(*_synthetic_run("turning", 1, t_end=round(longer)))
    assert float(m["steady_turning_diameter1"]) == pytest.approx(100.0, rel=1e-6)


@pytest.mark.parametrize("sign", [1, -1], ids=["starboard", "port"])
def test_roll_first_peak_is_the_first_extremum_and_the_steady_heel_the_late_mean(sign):
    """A roll that heels 0.6 deg inward 8 s after the start and then settles at 0.3 deg outward (the
    shape of a turn: the rudder force below the centre of gravity heels the tug inward first, the
    hull's and the centrifugal force outward later), with a 0.001 deg ripple: the first peak is
    +0.6 deg (inward, positive for either side), the steady heel -0.3 deg, the largest |roll|
    0.6 deg. The rudder (hard over from 8 s on) plays no part, unlike the old sampling of the roll
    at the rudder's furthest angle, which read the outward heel."""
    from towjax.systems.yoon_kim_2012.metrics import manoeuvre_metrics

    a, b = math.radians(0.6), math.radians(0.3)

    def roll(tau):
        tau = np.clip(tau, 0.0, None)
        inward = a * np.sin(np.pi * np.clip(tau, 0.0, 16.0) / 16.0)
        outward = -b * (1.0 - np.exp(-np.clip(tau - 16.0, 0.0, None) / 10.0))
        return inward + outward + math.radians(0.001) * np.sin(2.0 * tau)

    system, ts, ch = _synthetic_run("turning", sign, roll=roll)
    ch["delta1"] = jnp.asarray(np.where(np.asarray(ts) >= 108.0, sign * math.radians(35.0), 0.0))
    m = {k: float(v) for k, v in manoeuvre_metrics(system, ts, ch).items()}
    assert math.degrees(m["roll_first_peak"]) == pytest.approx(0.6, abs=0.005)
    assert math.degrees(m["roll_steady"]) == pytest.approx(-0.3, abs=0.005)
    assert math.degrees(m["roll_peak"]) == pytest.approx(0.6, abs=0.005)


# ---- the paper's Figs. 6-8 and 11-14 as numbers (issue 26) ---------------------------------------------------
#
# Yoon & Kim (2012), J. Navigation and Port Research 36(9), 707-714: the text of sections 3.3-3.6
# and what the figures' axes bound (the figures are plots without tabulated values; a curve drawn
# inside an axis is bounded by it, and an axis one tick wider than needed is not drawn, which is
# the reading's uncertainty: one tick). Angles in degrees, speeds in m/s, lengths in m, times in s;
# (low, high) is the range the reading allows. The scenarios are Table 3's: 300 s of straight
# running from rest, then the manoeuvre, 11-element line.
PAPER = {
    # 3.3 / Fig. 6(c), 45 deg port course change: "Roll of the tugboat occurs largely inward when it
    # starts to change its course"; the roll axis runs 0.2 to -0.6 deg in 0.2 deg ticks, so the
    # first (inward, port) peak lies beyond -0.4 deg (else the -0.6 tick is not drawn) and within
    # -0.6 deg; the outward roll stays below the top tick, 0.2 deg
    "course_change_roll_first_peak_inward": (0.4, 0.6),  # Fig. 6(c)
    "course_change_roll_outward_max": (0.0, 0.2),  # Fig. 6(c)
    # 3.3: roll's "time series are very similar to the ones of rudder angle" (Fig. 6(b)-(c)), read as
    # a correlation of at least 0.7 over the figure's 300 s after the start (starboard rudder and
    # starboard roll both positive in the paper's and towjax's conventions)
    "course_change_roll_rudder_correlation": (0.7, 1.0),  # Fig. 6(b)-(c), section 3.3
    # Fig. 6(b): the autopilot's rudder axis runs 4 to -12 deg: its largest angle is within 12 deg
    # (the gains are not in the paper: towjax's G1 = 2, G2 = 10 s are an assumption)
    "course_change_rudder_max": (0.0, 12.0),  # Fig. 6(b)
    # 3.3 / Fig. 7(b): "the towing system changes the preselected course well"; the elements' yaw
    # (element 10 at the barge) on an axis of 0-60 deg from 250 to 800 s: the barge's overshoot
    # of the 45 deg course is within 15 deg, and at 800 s (500 s after the start) the barge is on
    # the new course, read within 5 deg (half a 10 deg tick)
    "course_change_barge_overshoot": (0.0, 15.0),  # Fig. 7(b)
    "course_change_barge_heading_at_800_s": (40.0, 50.0),  # Figs. 6(a), 7(b)
    # 3.6 / Fig. 13(b), the same course change in a sea state 2 beam sea from port: "XY trajectories
    # and yaw angle are similar to the case of changing course in calm sea"; tug's and barge's yaw
    # on an axis of 0-50 deg (250-800 s): neither heading passes 50 deg (overshoot within 5 deg)
    "beam_sea_heading_max": (0.0, 50.0),  # Fig. 13(b); Fig. 14 (elements) the same axis
    # 3.4 / Fig. 8(b), 10/10 zig-zag: "the overshoot yaw angle is very small because the tension due
    # to barge prevents changing course"; the tug's and barge's yaw axis runs -15 to 15 deg: the
    # overshoots are within 5 deg of the 10 deg check heading
    "zigzag_overshoot": (0.0, 5.0),  # Fig. 8(b), section 3.4
    "zigzag_heading_max": (0.0, 15.0),  # Fig. 8(b): tug and barge
    # Fig. 10(c): the line's elements' yaw rate (element 0 at the tug) within +-0.3 deg/s; one zig-zag
    # period (first to third execute) turns through at least 30 deg of heading (0 to beyond +10 and
    # back to -10), hence at least 100 s (a bound derived from that axis, not a value read)
    "zigzag_period": (100.0, math.inf),  # Fig. 10(c)
    # 3.5 / Fig. 11(a), 35 deg starboard turn: "the element near the tugboat has large turning
    # diameter"; the track fits axes of 0-1000 m (X) and 0 to -1000 m (Y): a tactical diameter of
    # several hundred metres, read as 300-1000 m, for tug and barge
    "turn_tactical_diameter": (300.0, 1000.0),  # Fig. 11(a), section 3.5
    # Fig. 12(b): the elements' yaw rate axis -0.4 to 0.1 deg/s; in a steady turn every part of the
    # tow turns at one rate, so the steady rate of tug and barge is within 0.4 deg/s, and with the
    # speed of Fig. 11(c) (>= 1.84 m/s) the steady turning diameter is at least 2 x 1.84 / 0.4 deg/s
    # = 527 m and (the axes) at most 1000 m
    "turn_steady_rate": (0.0, 0.4),  # Fig. 12(b)
    "turn_steady_diameter": (527.0, 1000.0),  # Figs. 11(a), 11(c), 12(b)
    # Fig. 11(b): the tug's yaw rate axis -1.5 to 0.5 deg/s: |r1| within 1.5 deg/s throughout
    "turn_tug_rate_max": (0.0, 1.5),  # Fig. 11(b)
    # 3.5 / Fig. 11(c): "The surge velocities are oscillated within 0.1 knots", on an axis of
    # 1.84-2.00 m/s: the tug's surge speed stays in that band and varies by at most 0.1 kn
    # (0.0514 m/s) over the turn's second half (the transient of the first half excluded)
    "turn_speed_band": (1.84, 2.00),  # Fig. 11(c)
    "turn_speed_variation": (0.0, 0.1 * 1852.0 / 3600.0),  # section 3.5
}


def _within(value, key):
    low, high = PAPER[key]
    return low <= value <= high


@pytest.fixture(scope="module")
def paper_course_change():
    """The 45 deg port course change of Table 3 (11 elements, 300 s straight, to 800 s), in calm
    water and in a sea state 2 beam sea from port (ITTC, 10 components, travelling to 90 deg), and
    in calm water without the tug's sway-roll added mass (A_42 = 0, the model before issue 26's
    roll work): one vmapped batch (calm water is 10 components of zero amplitude, the same
    structure)."""
    import equinox as eqx

    man = {"type": "course_change", "start_s": 300.0, "direction": "port"}
    base = {"manoeuvre": man, "simulation": {"t_end_s": 800.0}}
    cases = [entry().build_case(config(**base), 0),
             entry().build_case(config(waves={"spectrum": "ittc", "sea_state": 2, "components": 10,
                                              "heading_deg": 90.0}, **base), 0)]  # fmt: skip
    uncoupled = eqx.tree_at(lambda s: s.tug.sway_roll_added_mass, cases[0].system, np.asarray(0.0))
    cases.append(dataclasses.replace(cases[0], system=uncoupled))
    systems, y0s = stacked(cases)
    traj, metrics = simulate_and_measure_batch(systems, y0s, 0.0, cases[0].options)
    channels = jax.tree.map(np.asarray, traj.channels)
    return np.asarray(traj.ts)[0], channels, {k: np.asarray(v) for k, v in metrics.items()}


@pytest.fixture(scope="module")
def paper_run():
    """Table 3's 10/10 zig-zag (starboard first) and 35 deg starboard turn, 11 elements, 300 s
    straight, to 1800 s (the figures' time axes): {kind: (ts, channels, metrics)}."""
    out = {}
    for kind, man in (("zigzag", {"heading_change_deg": 10.0, "rudder_deg": 10.0}), ("turning", {"rudder_deg": 35.0})):
        c = entry().build_case(config(manoeuvre={"type": kind, "start_s": 300.0, "direction": "starboard", **man},
                                      simulation={"t_end_s": 1800.0}), 0)  # fmt: skip
        traj, m = simulate_and_measure(c.system, c.initial_state, 0.0, c.options)
        out[kind] = (np.asarray(traj.ts), {k: np.asarray(v) for k, v in traj.channels.items()},
                     {k: float(v) for k, v in m.items()})  # fmt: skip
    return out


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Fig. 6(c): outward roll within 0.2 deg; model 0.225 deg 25 s after the start (0.175 "
    "without the sway-roll added mass A_42): the hull's lateral force at half draught heels the tug "
    "outward in the turn its 29 deg rudder drives (the paper's is within 12 deg; the autopilot gains "
    "are an assumption), and -A_42 v_dot adds to it as the sway acceleration reverses (docs: Roll)",
)
def test_paper_course_change_outward_roll_stays_within_fig6(paper_course_change):
    """Fig. 6(c): the tug's outward roll (starboard, in a port course change) within 0.2 deg."""
    ts, ch, _ = paper_course_change
    after = ts >= 300.0
    assert _within(max(0.0, float(np.degrees(ch["phi1"][0][after]).max())), "course_change_roll_outward_max")


@pytest.mark.slow
def test_paper_beam_sea_tug_heading_stays_within_fig13(paper_course_change):
    """Fig. 13(b): the tug's heading in the beam-sea course change stays within 50 deg (to port)."""
    _, ch, _ = paper_course_change
    assert _within(float(np.degrees(-ch["psi1"][1]).max()), "beam_sea_heading_max")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Fig. 6(c): first roll peak 0.4-0.6 deg inward; model 0.136 deg (0.053 without the "
    "sway-roll added mass): the rudder's heel moment (Y_R 0.6 m below the waterline) is nearly "
    "cancelled by the hull's lateral force at half draught once the tug yaws, and the line's pull at "
    "1 m up heels it outward early and inward only 55 s later (docs: Roll)",
)
def test_paper_course_change_first_roll_peak(paper_course_change):
    _, _, m = paper_course_change
    assert _within(math.degrees(float(m["roll_first_peak"][0])), "course_change_roll_first_peak_inward")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper section 3.3: roll 'very similar' to the rudder (correlation >= 0.7); "
    "model -0.01 over 300 s (-0.05 over the first 60 s; -0.10 and -0.27 without the sway-roll added "
    "mass): the hull's roll moment cancels the rudder's, and the roll follows the line's pull; with "
    "the hull's roll moment removed it would be 0.66 (docs: Roll)",
)
def test_paper_course_change_roll_follows_the_rudder(paper_course_change):
    ts, ch, _ = paper_course_change
    w = (ts >= 300.0) & (ts <= 600.0)
    corr = float(np.corrcoef(ch["phi1"][0][w], ch["delta1"][0][w])[0, 1])
    assert _within(corr, "course_change_roll_rudder_correlation")


@pytest.mark.slow
def test_the_sway_roll_added_mass_heels_the_tug_inward_with_the_rudder(paper_course_change):
    """Issue 26's roll (docs/yoon_kim_2012.md, "Roll"): with the tug's sway-roll added mass A_42
    (the database's, 2.11e4 kg m) the water's reaction to the rudder's sway kick heels the tug
    inward with the rudder: the first roll peak is inward (port), within the rudder's first 15 s,
    above 0.10 deg (measured 0.136 deg at 6 s) and more than twice the uncoupled model's (measured
    0.053 deg); the roll over the first 60 s correlates with the rudder better than without it
    (measured -0.05 against -0.27). No upper bound: the paper's 0.4-0.6 deg and 0.7 are the strict
    xfails above, and a pass must not assert the model's departure from them."""
    ts, ch, m = paper_course_change
    first, first_uncoupled = (math.degrees(float(m["roll_first_peak"][i])) for i in (0, 2))
    assert first > 0.10
    assert first > 2.0 * first_uncoupled > 0.0
    early = (ts >= 300.0) & (ts <= 315.0)
    # port: inward < 0; the metric's peak is the first extremum, the window's largest a ripple at most 0.005 deg more
    assert float(np.degrees(-ch["phi1"][0][early]).max()) == pytest.approx(first, abs=0.005)
    w = (ts >= 300.0) & (ts <= 360.0)
    corr, corr_uncoupled = (float(np.corrcoef(ch["phi1"][i][w], ch["delta1"][i][w])[0, 1]) for i in (0, 2))
    assert corr > corr_uncoupled + 0.1


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Fig. 6(b): rudder within 12 deg; model 29 deg: the autopilot gains "
    "(G1 = 2, G2 = 10 s) are an assumption, the paper gives none",
)
def test_paper_course_change_rudder_stays_within_fig6(paper_course_change):
    ts, ch, _ = paper_course_change
    assert _within(float(np.degrees(np.abs(ch["delta1"][0][ts >= 300.0])).max()), "course_change_rudder_max")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Fig. 7(b): barge overshoot within 15 deg; model 15.6 deg with the default barge "
    "(barge.hull_model = 'captive_2Bs', seed 000's captive-test derivatives of the barge with skegs; the "
    "paper's Kijima barge 30.8): the derivatives are another barge's (B/d 7.8 against 15), not fitted to this one",
)
def test_paper_course_change_barge_overshoot(paper_course_change):
    _, _, m = paper_course_change
    assert _within(math.degrees(float(m["barge_overshoot1"][0])), "course_change_barge_overshoot")


@pytest.mark.slow
def test_paper_course_change_barge_settles(paper_course_change):
    """Figs. 6(a), 7(b): the barge on the 45 deg course at 800 s (+-5 deg). With the default barge
    (captive_2Bs, issue 26) 49.0 deg, a point on a swing still 12 deg peak to peak over 600-800 s
    that decays (within 1.5 deg by 1300-1500 s, docs); the paper's Kijima barge slews to 68.9 deg
    (the strict xfail ``test_paper_course_change_barge_heading_at_800_s_with_the_kijima_barge``)."""
    _, ch, _ = paper_course_change
    assert _within(float(np.degrees(-ch["psi2"][0][-1])), "course_change_barge_heading_at_800_s")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Fig. 13(b): the barge's heading within 50 deg in the beam-sea course "
    "change; model 60.6 deg with the default barge (captive_2Bs): its overshoot peak, as in calm water (15.6 deg "
    "past the 45 deg course)",
)
def test_paper_beam_sea_barge_heading_stays_within_fig13(paper_course_change):
    _, ch, _ = paper_course_change
    assert _within(float(np.degrees(-ch["psi2"][1]).max()), "beam_sea_heading_max")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Fig. 8(b): zig-zag overshoots within 5 deg; model about 7 deg: the "
    "tug's rudder moment (42 kN m at 35 deg) is 4.5 times the line's largest moment at the tow point",
)
def test_paper_zigzag_overshoots(paper_run):
    _, _, m = paper_run["zigzag"]
    assert _within(math.degrees(m["overshoot1"]), "zigzag_overshoot")
    assert _within(math.degrees(m["overshoot2"]), "zigzag_overshoot")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Fig. 10(c): period at least 100 s; model about 42 s: the tug zig-zags nearly as a free tug",
)
def test_paper_zigzag_period(paper_run):
    _, _, m = paper_run["zigzag"]
    assert _within(m["zigzag_period"], "zigzag_period")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Fig. 11(a): tactical diameter 300-1000 m; model 70 m (tug): the free "
    "tug's own tactical diameter is 3.6 L = 71 m, below the line's 115 m, so the tug turns inside the "
    "line's reach, the line goes slack and the tug girts (docs: diagnosis)",
)
def test_paper_turn_tactical_diameter(paper_run):
    _, _, m = paper_run["turning"]
    assert _within(m["tactical_diameter1"], "turn_tactical_diameter")
    assert _within(m["tactical_diameter2"], "turn_tactical_diameter")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Figs. 11-12: steady rate within 0.4 deg/s, steady diameter 527-1000 m; "
    "model 3.4 deg/s, the tug circling on its own 35 m radius",
)
def test_paper_turn_steady_rate_and_diameter(paper_run):
    _, _, m = paper_run["turning"]
    assert _within(math.degrees(m["turning_rate1"]), "turn_steady_rate")
    assert _within(math.degrees(m["turning_rate2"]), "turn_steady_rate")
    assert _within(m["steady_turning_diameter1"], "turn_steady_diameter")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True, raises=AssertionError, reason="paper Fig. 11(b): |r1| within 1.5 deg/s; model 3.4 deg/s steady"
)
def test_paper_turn_tug_rate(paper_run):
    ts, ch, _ = paper_run["turning"]
    assert _within(float(np.degrees(np.abs(ch["r1"][ts >= 300.0])).max()), "turn_tug_rate_max")


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="paper Fig. 11(c), section 3.5: surge 1.84-2.00 m/s varying within 0.1 kn; "
    "model 2.031-2.035 m/s over 1050-1800 s, above the band: the tug circles on its own with the line slack "
    "(with the paper's Kijima barge the line also snatches, the tug to 4.7 m/s)",
)
def test_paper_turn_speed(paper_run):
    ts, ch, _ = paper_run["turning"]
    late = ts >= 1050.0
    u = ch["u1"][late]
    assert _within(float(u.min()), "turn_speed_band") and _within(float(u.max()), "turn_speed_band")
    assert _within(float(np.ptp(u)), "turn_speed_variation")


@pytest.mark.slow
def test_paper_zigzag_barge_heading(paper_run):
    """Fig. 8(b): the barge's heading within 15 deg in the zig-zag. With the default barge
    (captive_2Bs, issue 26) about 2 deg (the paper's Kijima barge swings to 31.6 deg)."""
    ts, ch, _ = paper_run["zigzag"]
    assert _within(float(np.degrees(np.abs(ch["psi2"][ts >= 300.0])).max()), "zigzag_heading_max")


def test_the_free_tug_meets_imos_turning_criteria_and_its_rudder_sets_the_turn():
    """The diagnosis's free tug (``diagnosis.free_tug_turn``: no line, the model's hull, propeller
    and rudders, 35 deg to starboard): IMO MSC.137(76)'s criteria, advance < 4.5 L and tactical
    diameter < 5 L, hold (measured 2.99 L and 3.56 L); the steady diameter equals 2 U / r to the
    fit's accuracy; half the rudder area widens the turn (measured 4.57 L). The turn stays in
    Kijima's regime: drift below 20 deg, r' below 0.7."""
    from towjax.systems.yoon_kim_2012.diagnosis import free_tug_turn

    s = entry().build_case(config(towline={"elements": 3}, simulation={"t_end_s": 10.0}), 0).system
    r = free_tug_turn(s, t_turn=300.0)
    assert r["advance_over_L"] < 4.5 and r["tactical_diameter_over_L"] < 5.0
    assert r["tactical_diameter_over_L"] == pytest.approx(3.56, abs=0.05)
    assert r["steady_diameter"] == pytest.approx(2.0 * r["radius"], rel=0.01)
    assert 0.0 < r["beta_deg"] < 20.0 and 0.0 < r["r_prime"] < 0.7
    import equinox as eqx

    half = eqx.tree_at(lambda q: q.rudder.area, s, np.asarray(s.rudder.area) * 0.5)
    assert free_tug_turn(half, t_turn=300.0)["tactical_diameter_over_L"] > 1.2 * r["tactical_diameter_over_L"]
