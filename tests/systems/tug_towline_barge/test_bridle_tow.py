"""The bridle of the seed 000 system (issue 14): two inextensible legs from the barge's bow to an
apex on the rigid-segment towline (``physics.bridle.ChainBridle``,
``systems.tug_towline_barge.model``).

What is checked: the O(N) Newton-Euler accelerations against the Lagrangian form built by
autodiff of the kinetic energy (both taut, one slack, symmetric and asymmetric bridles); the
kinetic energy in an ideal fluid through a leg going slack (which fails by order one with the
plain segment angle as the coordinate, see ``chain_angle_map``); the legs' tensions balancing the
line; eq. (50) and the Jacobian of the nonlinear model with a bridle against the same system towed
from a point at the apex; seed 000 section 6's recommendation (a bridle far enough forward stops
the slewing); bad input.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import run_batch

import towjax.systems.tug_towline_barge.scenario as scenario
from towjax.analysis.simulate import STATUS_OK, simulate
from towjax.physics import bridle as br
from towjax.systems import tug_towline_barge as ttb
from towjax.systems.tug_towline_barge import model as M
from towjax.systems.tug_towline_barge.entry import stability as entry_stability
from towjax.systems.tug_towline_barge.linear import stability_metrics

BREADTH, LENGTH = 21.34, 60.96  # barge 2B (presets), for the apex's x in barge lengths


def _case(*overrides: str) -> scenario.Case:
    return scenario.build_case(overrides=["towline.nodes=4", *overrides])


@pytest.mark.slow  # one of the default run's slowest (issue 29's --durations pass); CI runs it
@pytest.mark.parametrize(("tow_angle", "line_angle"), [(0.0, 5.0), (0.0, 30.0), (20.0, 5.0), (20.0, -30.0)])
def test_newton_euler_equals_lagrange_with_a_bridle(tow_angle, line_angle):
    """The O(N) accelerations with the bridle's piecewise geometry and the chi coordinate equal the
    dense Lagrangian form (autodiff of T(q, q_dot) through ``segment_angles``) to round-off, in the
    rigid range and with either leg slack. Tolerance 1e-12 of the largest acceleration (observed
    ~1e-13): both are exact, only the float64 operations differ."""
    c = _case("bridle.legs=2", f"bridle.tow_angle_deg={tow_angle}", f"initial.line_angle_deg={line_angle}",
              "initial.speed_mps=3.0")  # fmt: skip
    y = c.initial_state
    bump = 0.01 * np.arange(len(y.q_dot) - 3)
    y = M.TowState(q=y.q, q_dot=np.concatenate([y.q_dot[:3], y.q_dot[3:] + bump]), rudder_angle=y.rudder_angle)
    a, _ = M.accelerations(c.system, y)
    b, _, _ = M.accelerations_lagrange(c.system, y)
    assert np.max(np.abs(np.asarray(a) - np.asarray(b))) < 1e-12 * np.max(np.abs(np.asarray(b)))


@pytest.mark.slow  # one of the default run's slowest (issue 29's --durations pass); CI runs it
def test_energy_is_conserved_as_a_leg_goes_slack():
    """Ideal fluid (every hull, propeller, rudder and drag force off), a whipping line: the kinetic
    energy stays constant while the line swings out of the bridle's cone (a leg goes slack at
    gamma = 26.6 deg here). Tolerance 2e-6 relative over 40 s: the integrator's error at
    rtol = atol = 1e-9 (observed 4e-7, the same before and after the switch); with the segment angle
    itself as the coordinate (a kinked map) the same run gains 160 % of its energy at the switch."""
    c = _case("towline.nodes=6", "bridle.legs=2")
    s = dataclasses.replace(c.system, hydrodynamics=False)
    y0 = ttb.initial_state(s, 2.5, math.radians(10.0))
    rng = np.random.default_rng(0)
    y0 = ttb.TowState(q=y0.q, q_dot=y0.q_dot + jnp.asarray(rng.normal(0, 0.01, y0.q.shape)),
                      rudder_angle=y0.rudder_angle)  # fmt: skip

    def out(sys, y):
        return {"E": M.kinetic_energy(sys, y.q, y.q_dot), "slack": M.outputs(sys, y)["bridle_leg_slack"]}

    traj = jax.jit(lambda s, y: simulate(s, y, t_end=40.0, save_dt=1.0, rtol=1e-9, atol=1e-9, output_fn=out,
                                         max_steps=400_000))(s, y0)  # fmt: skip
    assert int(traj.status) == STATUS_OK
    E, slack = np.asarray(traj.channels["E"]), np.asarray(traj.channels["slack"])
    assert slack[0] == 0.0 and slack[-1] == 1.0  # the run does cross the switch
    assert np.max(np.abs(E / E[0] - 1.0)) < 2e-6


def test_leg_tensions_balance_the_line():
    """T e = t_p u_p + t_s u_s with t >= 0 for a line inside the legs' cone; outside it the taut
    leg carries T (collinear) and the other nothing. Exact decompositions (tolerance 1e-9 N)."""
    b = br.ChainBridle(**{k: jnp.asarray(v) for k, v in br.chain_bridle_for_tow_angle(20.0, 0.2, 15.0).items()})
    lp, ls = br.chain_leg_lengths(b)
    up = jnp.array([b.apex_dx, b.apex_y - b.bow_y_port]) / lp
    us = jnp.array([b.apex_dx, b.apex_y - b.bow_y_starboard]) / ls
    beta_p, beta_s = math.atan2(float(up[1]), float(up[0])), math.atan2(float(us[1]), float(us[0]))
    for gamma in np.linspace(beta_s + 1e-3, beta_p - 1e-3, 7):
        tp, ts = br.chain_leg_tensions(b, 1e5, jnp.cos(gamma), jnp.sin(gamma))
        assert float(tp) >= 0 and float(ts) >= 0
        np.testing.assert_allclose(tp * up + ts * us, 1e5 * np.array([math.cos(gamma), math.sin(gamma)]), atol=1e-9)
        assert float(br.chain_attachment(b, 0.0, jnp.cos(gamma), jnp.sin(gamma))[2]) == 0.0
    for gamma, taut in ((beta_p + 0.1, 0), (beta_s - 0.1, 1)):
        t = br.chain_leg_tensions(b, 1e5, jnp.cos(gamma), jnp.sin(gamma))
        assert float(t[taut]) == 1e5 and float(t[1 - taut]) == 0.0
        extra = br.chain_attachment(b, 0.0, jnp.cos(gamma), jnp.sin(gamma))[2]
        assert float(extra) == pytest.approx(float((lp, ls)[taut]))
    # the coordinate map and its inverse
    chi = jnp.linspace(-1.2, 1.2, 25)
    gamma, _ = br.chain_angle_map(b, 10.0, chi)
    np.testing.assert_allclose(br.chain_angle_inverse(b, 10.0, gamma), chi, atol=1e-12)


def test_a_line_pulling_from_abaft_the_beam_is_flagged():
    """The saved ``bridle_angle`` is gamma = theta_{N+1} - psi2 (here the initial line angle: the
    line starts straight, at 30 deg to the barge, exact to 1e-12 rad), and a run in which
    |gamma| passes 90 deg anywhere is flagged diverged (outside the chain bridle's model), one
    that stays inside is not; without a bridle the channel is 0."""
    c = _case("bridle.legs=2", "initial.line_angle_deg=30.0")
    out = M.outputs(c.system, c.initial_state)
    assert float(out["bridle_angle"]) == pytest.approx(math.radians(30.0), abs=1e-12)
    plain = _case("initial.line_angle_deg=30.0")
    assert float(M.outputs(plain.system, plain.initial_state)["bridle_angle"]) == 0.0
    saved = {k: jnp.zeros((3, 2)) for k in ("u1", "v1", "u2", "v2")}
    saved["bridle_angle"] = jnp.array([[0.1, -0.2], [1.2, -1.6], [1.5, 0.3]])  # case 1 passes -90 deg
    np.testing.assert_array_equal(np.asarray(c.system.diverged(saved)), [False, True])


@pytest.mark.parametrize("autodiff", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_stability_of_a_bridle_is_that_of_its_apex(autodiff):
    """A symmetric bridle is, to first order about straight towing, a tow point at its apex (both
    legs taut): eq. (50), the towed ship's Hurwitz coefficients and the eigenvalues of the Jacobian
    of the nonlinear model (which knows nothing of the linear theory's l_B) equal those of the
    bridle-less system towed from l'_B = 0.5 + 2 B2 / L2. Tolerance 1e-9 relative (observed round-off)."""
    with_bridle = _case("bridle.legs=2", "bridle.apex_distance_over_B=2.0").system
    at_apex = _case(f"tow_points.barge_over_L2={0.5 + 2.0 * BREADTH / LENGTH}").system
    a = stability_metrics(with_bridle, autodiff=autodiff)
    b = stability_metrics(at_apex, autodiff=autodiff)
    keys = ("margin_eq50", "margin_eq50_steering", "D1", "D2", "D3", "D4", "D_hurwitz")
    for k in keys + (("margin_autodiff",) if autodiff else ()):
        assert float(a[k]) == pytest.approx(float(b[k]), rel=1e-9, abs=1e-15), k
    # and the apex is what matters: the bridle moves the tow point forward, which helps (section 6)
    bow = stability_metrics(_case().system, autodiff=False)
    assert float(a["margin_eq50"]) < float(bow["margin_eq50"])


def test_an_asymmetric_bridle_has_no_linear_analysis():
    system = _case("bridle.legs=2", "bridle.tow_angle_deg=15").system
    with pytest.raises(scenario.ScenarioError) as err:
        entry_stability(system, {})
    assert err.value.errors[0][0] == "bridle.tow_angle_deg"


@pytest.mark.parametrize(
    ("override", "path"),
    [
        ("bridle.legs=3", "bridle.legs"),
        ("bridle.tow_angle_deg=90", "bridle.tow_angle_deg"),
        ("bridle.bow_spread_over_B=1.5", "bridle.bow_spread_over_B"),
        ("bridle.apex_distance_over_B=0", "bridle.apex_distance_over_B"),
        ("bridle.wobble=1", "bridle.wobble"),
    ],
)
def test_bad_bridle_input_names_the_field(override, path):
    with pytest.raises(scenario.ScenarioError) as err:
        scenario.resolve({"bridle": {"legs": 2}}, [override])
    assert path in [p for p, _ in err.value.errors]


def test_bow_points_must_be_on_the_barge():
    """With a bridle, tow_points.barge_over_L2 is the bow points' x: ahead of the bow is an error
    (without one it is the tow point, which may sit at an apex up to 2 L2 ahead)."""
    with pytest.raises(scenario.ScenarioError) as err:
        scenario.resolve({"bridle": {"legs": 2}, "tow_points": {"barge_over_L2": 1.0}})
    assert err.value.errors[0][0] == "tow_points.barge_over_L2"
    scenario.resolve({"tow_points": {"barge_over_L2": 1.0}})  # no bridle: fine


@pytest.mark.slow
def test_a_bridle_far_forward_stops_the_slewing():
    """Seed 000 section 6: moving the tow point forward stabilises the barge. Eq. (50) has the
    default tow (l' = 2, autopilot on) unstable from the bow (l'_B = 0.5: margin +0.020 1/s) and
    stable with a bridle whose apex is 4 B2 ahead (effective l'_B = 1.90: -0.005 1/s, a decay by
    e^-0.5 = 0.61 per 100 s). The nonlinear runs agree, 400 s from the line at 10 deg: from the bow
    the barge slews (psi2 amplitude in the last 200 s above 20 deg); on the bridle the slewing
    decays (the last 100 s's amplitude below 0.8 of the 100 s before, and below 5 deg), the legs
    taut at the end and sharing the tension."""
    opts = ["towline.nodes=6", "simulation.t_end_s=400", "simulation.solver=rk4", "simulation.adaptive=false",
            "simulation.dt0_s=0.1", "metrics.window_start_s=200"]  # fmt: skip
    bow = scenario.build_case(overrides=opts)
    bridle = scenario.build_case(overrides=[*opts, "bridle.legs=2", "bridle.apex_distance_over_B=4.0"])
    _, m_bow = run_batch([bow])
    traj, m_bridle = run_batch([bridle])
    assert math.degrees(m_bow["psi2_amplitude"][0]) > 20.0
    psi2 = np.degrees(traj.channels["psi2"][0])
    ts = np.asarray(traj.ts[0] if np.ndim(traj.ts) > 1 else traj.ts)
    late, before = psi2[ts >= 300], psi2[(ts >= 200) & (ts < 300)]
    half = lambda x: 0.5 * (x.max() - x.min())  # noqa: E731
    assert half(late) < 0.8 * half(before)
    assert math.degrees(m_bridle["psi2_amplitude"][0]) < 5.0
    assert traj.channels["bridle_leg_slack"][0, -1] == 0.0
    legs = traj.channels["leg_tension_port"][0, -1], traj.channels["leg_tension_starboard"][0, -1]
    assert min(legs) > 0.3 * max(legs)


# ---- the elastic bridle on seed 001's elastic line (yoon_kim_2012) ---------------------------------------


@pytest.fixture(scope="module")
def yk_entry():
    import towjax.systems  # noqa: F401  (registers the built-in systems)
    from towjax.core import registry

    return registry.get("yoon_kim_2012")


def _yk_case(entry, bridle: dict, **changes):
    cfg = scenario.merge(entry.configuration.defaults, {"bridle": bridle, "towline": {"elements": 4}, **changes})
    return entry.configuration.build_case(cfg)


def _mirror(y):
    """The port-starboard mirror image of a seed 001 state (y, roll, yaw and their rates flip)."""
    from towjax.systems.yoon_kim_2012.model import YKState

    flip6 = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # X, Y, Z, phi, theta, psi and u, v, w, p, q, r
    flip_b = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])  # X2, Y2, psi2, u2, v2, r2
    flip_n = np.array([1.0, -1.0, 1.0])
    return YKState(tug_position=y.tug_position * flip6, tug_velocity=y.tug_velocity * flip6,
                   tug_memory=np.zeros_like(y.tug_memory), barge=y.barge * flip_b,
                   node_position=y.node_position * flip_n, node_velocity=y.node_velocity * flip_n,
                   rudder_angle=-y.rudder_angle, zigzag_sign=-y.zigzag_sign)  # fmt: skip


@pytest.mark.slow  # seed 001's right-hand side evaluated eagerly twice (~16 s)
def test_seed001_bridle_mirror_symmetry(yk_entry):
    """The elastic bridle's apex solve is mirror-symmetric: the right-hand side at a perturbed
    state (line nodes displaced in 3-D, the barge yawed and swaying, calm water) with a bridle at
    +20 deg is the mirror image of that at the mirrored state with the bridle at -20 deg.
    Tolerance 1e-9 of each block's scale (the Newton solve is the same computation mirrored)."""
    from towjax.systems.yoon_kim_2012.model import vector_field

    a = _yk_case(yk_entry, {"legs": 2, "tow_angle_deg": 20.0})
    b = _yk_case(yk_entry, {"legs": 2, "tow_angle_deg": -20.0})
    rng = np.random.default_rng(3)
    y = a.initial_state
    y = dataclasses.replace(
        y, tug_memory=np.zeros_like(y.tug_memory),
        node_position=y.node_position + rng.normal(0, 0.5, y.node_position.shape),
        node_velocity=rng.normal(0, 0.2, y.node_velocity.shape),
        barge=y.barge + np.array([0.0, 1.5, 0.1, 1.0, 0.2, 0.01]), tug_velocity=np.array([1.5, 0.1, 0, 0, 0, 0.01]),
    )  # fmt: skip
    fa = vector_field(a.system, 0.0, y)
    fb = vector_field(b.system, 0.0, _mirror(y))
    fm = _mirror(fa)
    for name in ("tug_position", "tug_velocity", "barge", "node_position", "node_velocity"):
        x, ref = np.asarray(getattr(fb, name)), np.asarray(getattr(fm, name))
        assert np.max(np.abs(x - ref)) <= 1e-9 * max(1.0, np.max(np.abs(ref))), name


@pytest.mark.slow  # an 80 s run of seed 001's tow (20 s); the mirror test above covers the apex solve by default
def test_seed001_straight_tow_on_an_asymmetric_bridle(yk_entry):
    """Straight running on a bridle whose apex lies 20 deg to starboard (seed 001's line, 4
    elements, 80 s). The legs' pulls balance the line's at the apex (|t_p u_p + t_s u_s| = T within
    2 %: the balance leaves out the last element's damping, small once steady; the legs are stiff,
    so u_i are the rigid apex's), the starboard leg (nearer the apex) carries more, and the barge
    yaws to port: the pull forward at a point to starboard of its CG turns its bow to port
    (moment -y_apex T < 0), until the hull's yaw moment balances it."""
    c = _yk_case(yk_entry, {"legs": 2, "tow_angle_deg": 20.0},
                 simulation={"t_end_s": 80.0, "save_dt_s": 1.0, "step_fraction": 1.0})  # fmt: skip
    o = c.options
    traj = jax.jit(lambda s, y: simulate(s, y, t_end=o.t_end, save_dt=o.save_dt, solver=o.solver, adaptive=False,
                                         dt0=o.dt0, max_steps=o.max_steps))(c.system, c.initial_state)  # fmt: skip
    assert int(traj.status) == STATUS_OK
    ch = {k: np.asarray(v) for k, v in traj.channels.items()}
    tp, ts, T = ch["leg_tension_port"][-1], ch["leg_tension_starboard"][-1], ch["tension_barge"][-1]
    assert T > 1e3 and ts > tp > 0
    b = c.system.bridle
    apex = np.asarray(br.rigid_apex(b))
    u = [(apex - np.asarray(b.bow_points[i])) / np.linalg.norm(apex - np.asarray(b.bow_points[i])) for i in (0, 1)]
    assert np.linalg.norm(tp * u[0] + ts * u[1]) == pytest.approx(T, rel=0.02)
    assert ch["psi2"][-1] < -math.radians(0.5)


def test_the_chain_coordinate_round_trips_far_outside_the_cone():
    """With 30 nodes a 24 m leg is 6 segment lengths, so chi runs 7 times faster than gamma past a
    leg's angle: a line at 60 deg to the barge has chi = 26.6 + 33.4 x 7 = 260 deg. The coordinate
    must not be wrapped (an arctan2 wrap at 180 deg once flipped such a line to -48 deg mid-run, a
    jump in every velocity): ``initial_state`` then ``segment_angles`` gives the angle back."""
    c = scenario.build_case(overrides=["bridle.legs=2", "towline.nodes=30"])
    for angle in (-70.0, -30.0, 10.0, 60.0, 80.0):
        y = M.initial_state(c.system, 3.0, math.radians(angle))
        q, _, _ = M.segment_angles(c.system, y.q)
        assert float(q[-2]) == pytest.approx(math.radians(angle), abs=1e-12)
    assert float(y.q[-2]) > math.pi  # chi itself is past 180 deg at 80 deg


@pytest.mark.parametrize(
    ("bridle", "path"),
    [
        ({"legs": 2, "apex_distance_over_B": 10.0}, "bridle.apex_distance_over_B"),  # 10 B = 90 m: past the tug
        ({"legs": 2, "tow_angle_deg": 90.0}, "bridle.tow_angle_deg"),
        ({"legs": 2, "bow_spread_over_B": 1.5}, "bridle.bow_spread_over_B"),
        ({"legs": 1}, "bridle.legs"),
        ({"legs": 2, "leg_axial_stiffness_N": 0.0}, "bridle.leg_axial_stiffness_N"),
    ],
)
def test_seed001_bad_bridle_input_names_the_field(yk_entry, bridle, path):
    cfg = scenario.merge(yk_entry.configuration.defaults, {"bridle": bridle})
    assert path in [p for p, _ in yk_entry.configuration.check(cfg)]
