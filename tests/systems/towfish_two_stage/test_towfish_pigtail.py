"""The towfish's elastic pigtail option (issue 13: "as an option, the elastic towline component of
the seed 001 issue for the pigtail, to show what the spring-damper simplification costs"):
``pigtail.model = "elastic"`` puts ``towjax.physics.towline_elastic`` (the lumped-mass line)
between the depressor and the towfish's nose in place of the paper's linear spring-damper.

What is checked: the static trim with the elastic pigtail against the spring-damper's (the same
steady tow force and attitude: the towfish's own six equilibrium equations fix its attitude and
the pull at its nose, whatever carries the pull), the step chosen from the line's stable step,
bad input; behind ``slow``, the elastic tow settling dynamically to the trim from a level start,
the comparison of the two models at sea states 2 and 3 (what the simplification costs, the
numbers of docs/towfish_two_stage.md), the convergence in the element count and the
longer-pigtail study.
The paper's statements (seed 004, section V.D, copied here; the tests never read ../shared):
"the pigtail section will include cable floats ... neutrally buoyant (on average)"; "the pigtail
may be treated as a linear spring-damper ... The towing force is assumed to act along a line from
the towfish nose (the towing point) to the depressor weight".
"""

from __future__ import annotations

import math

import jax
import numpy as np
import pytest

from towjax.analysis.run import simulate_and_measure_batch
from towjax.analysis.simulate import STATUS_OUT_OF_RANGE, measured
from towjax.core import ConfigError
from towjax.physics import towline_elastic
from towjax.physics.rigid_body_6dof import body_to_inertial
from towjax.systems.towfish_two_stage import build

DEG = 180.0 / math.pi


def _config(**sections):
    return build.merged({k: dict(v) for k, v in sections.items()})


def _stack(trees):
    return jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *trees)


def _nose_pull(system, y):
    """The pigtail's force on the towfish's nose (3,) NED [N]."""
    fish = y["fish"]
    R = np.asarray(body_to_inertial(fish["euler"]))
    nose = np.asarray(fish["position"]) + R @ np.asarray(system.hull.tow_point)
    nose_vel = R @ np.asarray(fish["velocity"])
    return np.asarray(system.pigtail_forces(y, nose, nose_vel)[0])


@pytest.mark.slow  # one of the default run's slowest (issue 29's --durations pass); CI runs it
@pytest.mark.parametrize("free", ["attitude", "planes"])
def test_elastic_pigtail_static_trim_is_the_spring_damper_trim(free):
    """Calm water, 2 m/s: the static solve with the elastic pigtail (4 elements, 9 + 9 unknowns)
    converges (largest residual acceleration < 1e-8) and gives the spring-damper model's trim: the
    same attitude (passive: roll -22.6 deg, pitch -1.82 deg; trimmed: the same plane angles) to
    1e-6 deg and the same pull on the nose to 1e-6 relative (the towfish's six equations fix both,
    the pigtail only moves the towfish). Both lines stream behind the depressor: the elastic
    line by its drag, the spring's chord by the cable's normal drag lumped at its ends (issue 24;
    without it the chord stood at the pull's own 67 deg): at 2 m/s the towfish sits 4.4 m (elastic)
    and 5.3 m (spring) above the depressor, 36-50 m behind it. Fails if the line's end forces
    reach the towfish or the depressor with a wrong sign, frame or end, or if the nodes are not
    at rest in the steady tow."""
    cfg = {"controller": {"feedback": free == "planes"}}
    spring = build.parameters(_config(**cfg))
    elastic = build.parameters(_config(pigtail={"model": "elastic", "elements": 4}, **cfg))
    y_s, res_s = build.static_equilibrium(spring, free)
    y_e, res_e = build.static_equilibrium(elastic, free)
    assert res_s < 1e-8 and res_e < 1e-8
    assert np.asarray(y_e["pigtail"]["position"]).shape == (3, 3)
    np.testing.assert_allclose(np.asarray(y_e["fish"]["euler"])[:2] * DEG, np.asarray(y_s["fish"]["euler"])[:2] * DEG,
                               atol=1e-6)  # fmt: skip
    np.testing.assert_allclose(np.asarray(y_e["planes"]) * DEG, np.asarray(y_s["planes"]) * DEG, atol=1e-6)
    pull_s, pull_e = _nose_pull(spring, y_s), _nose_pull(elastic, y_e)
    np.testing.assert_allclose(pull_e, pull_s, rtol=1e-6, atol=1e-6 * np.linalg.norm(pull_s))
    assert 20.0 < np.linalg.norm(pull_s) < 200.0
    # both stream behind the depressor: the chord within 17 deg of level (tan 17 deg = 0.3)
    d_s = np.asarray(y_s["depressor"]["position"]) - np.asarray(y_s["fish"]["position"])
    d_e = np.asarray(y_e["depressor"]["position"]) - np.asarray(y_e["fish"]["position"])
    assert 0.0 < d_e[2] < 0.3 * d_e[0] and 0.0 < d_s[2] < 0.3 * d_s[0]


@pytest.mark.slow  # about a minute each: the 15-, 7- and 5-element solves and the line-searched rounds compile
@pytest.mark.parametrize("speed", [1.0, 2.0])
def test_fifteen_element_pigtail_trims(speed):
    """The elastic pigtail's static solve with 15 elements, which refused both speeds: at 1 m/s the
    plain Newton rounds from the 7-element trim ended at a residual of 8e5 (the rounds with the
    line search converge); at 2 m/s the 7-element trim itself fails (residual 24), and the
    15-element solve converges from the 5-element trim. The trim is the spring-damper's (attitude to
    1e-6 deg, as at 2 m/s with 4 elements above). Still without a trim: 7 and 14 elements at 2 m/s,
    25 and 30 at 1 m/s (residuals 24-69)."""
    cfg = {"tow": {"speed_mps": speed}}
    spring = build.parameters(_config(**cfg))
    elastic = build.parameters(_config(pigtail={"model": "elastic", "elements": 15}, **cfg))
    y_s, res_s = build.static_equilibrium(spring, "attitude")
    y_e, res_e = build.static_equilibrium(elastic, "attitude")
    assert res_s < 1e-8 and res_e < 1e-8
    np.testing.assert_allclose(np.asarray(y_e["fish"]["euler"])[:2] * DEG, np.asarray(y_s["fish"]["euler"])[:2] * DEG,
                               atol=1e-6)  # fmt: skip


def test_elastic_pigtail_time_step_is_the_lines_stable_step():
    """The RK4 step with the elastic pigtail is dt0 / n, the largest such step under the line's
    stable step (towline_elastic.stable_time_step): 0.01 / 3 s for 5 elements of 10 m, 0.01 / 2 s
    for 4 (stable steps 4.4 ms and 5.7 ms), smaller for a finer or stiffer line; the spring keeps
    dt0_s."""
    steps = {}
    for n, ea in ((4, 1e6), (5, 1e6), (10, 1e6), (5, 1e7)):
        s = build.parameters(_config(pigtail={"model": "elastic", "elements": n, "axial_stiffness_N": ea}))
        dt = build.elastic_time_step(s, 0.01)
        stable = float(towline_elastic.stable_time_step(s.pigtail_line, relative_speed=build.ELASTIC_RELATIVE_SPEED))
        assert dt <= stable and 0.01 / dt == pytest.approx(round(0.01 / dt))
        assert round(0.01 / dt) == 1 or 0.01 / (round(0.01 / dt) - 1) > stable  # the largest such step
        steps[(n, ea)] = dt
    assert steps[(5, 1e6)] == pytest.approx(0.01 / 3) and steps[(4, 1e6)] == pytest.approx(0.01 / 2)
    assert steps[(10, 1e6)] < steps[(5, 1e6)] and steps[(5, 1e7)] < steps[(5, 1e6)]
    assert build.elastic_time_step(build.parameters(_config()), 0.01) == 0.01


def test_bad_elastic_pigtail_input_is_an_error_naming_the_field():
    """Non-positive elements, diameter, stiffness, mass per length, a negative drag coefficient, a
    submerged weight at or above the weight in air (no displaced water) and an unknown model: each
    an error at its path with the value, all at once, before anything is compiled."""
    bad = {"model": "elastic", "elements": 0, "diameter_m": -0.017, "axial_stiffness_N": 0.0,
           "mass_per_length_kg_per_m": 0.0, "normal_drag": -1.2}  # fmt: skip
    errors = dict(build.check(_config(pigtail=bad)))
    assert set(errors) == {"pigtail.elements", "pigtail.diameter_m", "pigtail.axial_stiffness_N",
                           "pigtail.mass_per_length_kg_per_m", "pigtail.normal_drag"}  # fmt: skip
    assert "0" in errors["pigtail.elements"] and "-0.017" in errors["pigtail.diameter_m"]
    assert {p for p, _ in build.check(_config(pigtail={"elements": 1}))} == {"pigtail.elements"}
    assert {p for p, _ in build.check(_config(pigtail={"elements": 4.5}))} == {"pigtail.elements"}
    assert {p for p, _ in build.check(_config(pigtail={"model": "rope"}))} == {"pigtail.model"}
    heavy = build.check(_config(pigtail={"mass_per_length_kg_per_m": 0.4, "submerged_weight_N_per_m": 4.0}))
    assert [p for p, _ in heavy] == ["pigtail.submerged_weight_N_per_m"] and "3.923" in heavy[0][1]
    with pytest.raises(ConfigError) as info:
        build.build_case(_config(pigtail=bad), 0)
    assert "pigtail.diameter_m" in str(info.value)
    assert build.check(_config(pigtail={"model": "elastic"})) == []


@pytest.fixture(scope="module")
def settling():
    """One batch of two elastic-pigtail runs (4 elements, 2 m/s, feedback off, 100 s): calm water
    from a level start (the static-trim check) and sea state 2 from the static trim."""
    cfg = {"pigtail": {"model": "elastic", "elements": 4}, "controller": {"feedback": False},
           "simulation": {"t_end_s": 100.0}}  # fmt: skip
    calm = build.build_case(_config(initial={"start": "level"}, **cfg), 1)
    calm_system = build.calm(calm.system)
    sea = build.build_case(_config(waves={"sea_state": 2}, **cfg), 1)
    assert calm.options == sea.options and calm.options.dt0 == pytest.approx(0.005)
    systems, y0s = _stack([calm_system, sea.system]), _stack([calm.initial_state, sea.initial_state])
    traj, metrics = simulate_and_measure_batch(systems, y0s, 40.0, calm.options)
    return {"system": calm_system, "traj": traj, "metrics": {k: np.asarray(v) for k, v in metrics.items()}}


@pytest.mark.slow  # the settling fixture: two 100 s elastic-pigtail runs (the default run's budget)
def test_elastic_pigtail_settles_to_the_spring_damper_static_trim(settling):
    """Feedback off, no waves, started at the elastic static trim's positions with level roll and
    pitch (the line's nodes at rest in the steady tow): after 100 s the towfish on the elastic pigtail rests at the
    spring-damper model's static attitude (roll -22.6 deg, pitch -1.82 deg) to 0.05 deg, and it did
    move there (it started level); the pull on the nose settles to the spring's steady pull to 1 %."""
    traj = settling["traj"]
    # finite, and flagged: the passive roll bias (-22.6 deg) is beyond the instrument's 15 deg working range
    assert (np.asarray(traj.status) == STATUS_OUT_OF_RANGE).all()
    spring = build.parameters(_config(controller={"feedback": False}))
    y_s, _ = build.static_equilibrium(spring, "attitude")
    roll, pitch = np.asarray(traj.channels["roll"])[0], np.asarray(traj.channels["pitch"])[0]
    assert abs(roll[0]) < 1e-12 and abs(pitch[0]) < 1e-12
    assert abs(roll[-1] - float(y_s["fish"]["euler"][0])) * DEG < 0.05
    assert abs(pitch[-1] - float(y_s["fish"]["euler"][1])) * DEG < 0.05
    pull = np.linalg.norm(_nose_pull(spring, y_s))
    assert float(np.asarray(traj.channels["pigtail_tension"])[0, -1]) == pytest.approx(pull, rel=0.01)


@pytest.mark.slow  # the settling fixture: two 100 s elastic-pigtail runs (the default run's budget)
def test_elastic_pigtail_transmits_more_of_the_depressor_motion_than_the_spring(settling):
    """Passive, sea state 2, 2 m/s: the spring-damper pigtail (k = 9.1 N/m) isolates the towfish
    (pitch std 0.042 deg, seed 1, 150 s, with its lumped drag of issue 24; 0.009 without), while the elastic,
    neutrally buoyant pigtail, streaming almost straight behind the depressor, transmits the
    depressor's surge (pull fluctuating from ~15 to ~110 N about its 46 N mean): pitch std above
    0.1 deg (measured 0.37 deg with 5 elements over 150 s; this run: 4 elements, 100 s) -- what the
    spring-damper simplification costs (docs/towfish_two_stage.md). The static biases are the same."""
    m = settling["metrics"]
    assert m["pitch_std"][1] * DEG > 0.1
    assert m["pitch_mean"][1] * DEG == pytest.approx(-1.82, abs=0.1)
    assert m["roll_mean"][1] * DEG == pytest.approx(-22.6, abs=0.1)
    tension = np.asarray(settling["traj"].channels["pigtail_tension"])[1]
    assert tension.min() > 0 and tension.max() > 1.5 * tension.mean()


def _batch(model, combos, t_end=150.0, seed=1, **pigtail):
    """One batch run of (sea state, feedback, speed) cases with the given pigtail model."""
    cases = [build.build_case(_config(tow={"speed_mps": U}, controller={"feedback": fb}, waves={"sea_state": ss},
                                      pigtail={"model": model, **pigtail}, simulation={"t_end_s": t_end}), seed)
             for ss, fb, U in combos]  # fmt: skip
    systems, y0s = _stack([c.system for c in cases]), _stack([c.initial_state for c in cases])
    traj, metrics = simulate_and_measure_batch(systems, y0s, 50.0, cases[0].options)
    assert np.asarray(measured(traj.status)).all()  # ok, or out_of_range (a passive run's -22.6 deg roll)
    m = {k: np.asarray(v) for k, v in metrics.items()}
    return {combo: {k: v[i] for k, v in m.items()} for i, combo in enumerate(combos)}


COMBOS = [(ss, fb, U) for ss, fb in ((2, False), (2, True), (3, True)) for U in (1.0, 2.0, 3.0)]


@pytest.fixture(scope="module")
def spring_and_elastic():
    """The COMBOS batch with each pigtail model (seed 1, 150 s), shared by the slow tests below."""
    return _batch("spring", COMBOS), _batch("elastic", COMBOS)


@pytest.mark.slow
def test_spring_pigtail_meets_the_pitch_spec_at_sea_state_3_and_1_mps(spring_and_elastic):
    """The paper (section VI, the sea state 3 runs): with the PID the pitch stays within the +-1 deg
    spec at sea state 3. Seed 1, 150 s, from 50 s, 1 m/s: max pitch 0.25 deg, no excursion beyond
    0.5 deg (was a strict xfail at 1.19 deg: the 1 m/s dead-zone limit cycle of the open-loop
    unstable swing, which the pigtail's lumped drag removed, issue 24, docs/towfish_low_speed.md)."""
    spring, _ = spring_and_elastic
    assert spring[(3, True, 1.0)]["spec_met"]


@pytest.mark.slow
def test_what_the_spring_damper_simplification_costs_at_sea_states_2_and_3(spring_and_elastic):
    """Seed 1, 150 s, metrics from 50 s, the paper's 50 m pigtail (the table of
    docs/towfish_two_stage.md, "The elastic pigtail"). The static biases are the model's own (the
    same with either pigtail: passive roll -22.6 deg, pitch -7.07 / -1.82 / -0.81 deg, to 0.05 deg
    in the mean), but the elastic line, streaming almost straight behind the depressor, is stiff
    along its length (EA / l = 20 kN/m against the spring's 9.1 N/m) and makes the towfish follow
    the depressor's surge: passive pitch std at 2 and 3 m/s, sea state 2, 0.37 and 0.33 deg
    against 0.042 and 0.029 (more than 5 times; 0.009 and 0.014 before the spring's lumped drag,
    issue 24); with the PID, the spring model meets the spec at 1-3 m/s in sea states 2 and 3 (max
    pitch 0.09-0.12 and 0.25-0.34 deg) while with the elastic pigtail the pitch std is more than
    5 times the spring's at 2 and 3 m/s (the spec miss that follows: the strict xfail below). At
    1 m/s both hold +-1 deg in sea state 2. Roll stays within 1 deg with both at sea states 2 and 3."""
    spring, elastic = spring_and_elastic
    for U in (1.0, 2.0, 3.0):
        s, e = spring[(2, False, U)], elastic[(2, False, U)]
        assert abs(s["roll_mean"] - e["roll_mean"]) * DEG < 0.05 and abs(s["pitch_mean"] - e["pitch_mean"]) * DEG < 0.05
        for ss in (2, 3):
            assert spring[(ss, True, U)]["spec_met"]
            assert spring[(ss, True, U)]["roll_max_abs"] * DEG < 1.0
            assert elastic[(ss, True, U)]["roll_max_abs"] * DEG < 1.0
    for U in (2.0, 3.0):
        assert elastic[(2, False, U)]["pitch_std"] > 5.0 * spring[(2, False, U)]["pitch_std"]
        for ss in (2, 3):
            assert elastic[(ss, True, U)]["pitch_std"] > 5.0 * spring[(ss, True, U)]["pitch_std"]
    assert elastic[(2, True, 1.0)]["spec_met"]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "paper (section VI, Figs. 11-12 and the sea state 3 runs): with the PID the tilt stays within +-1 deg at sea "
    "states 2 and 3 at 1-3 m/s; model with the elastic pigtail (seed 1, 150 s, from 50 s): max pitch 1.12 / 1.11 "
    "deg at 2 / 3 m/s in sea state 2, 2.52 / 3.63 deg in sea state 3 (the stiff line passes the depressor's "
    "surge to the towfish; the spring-damper meets the spec)"))  # fmt: skip
def test_elastic_pigtail_pid_meets_the_pitch_spec_at_2_and_3_mps(spring_and_elastic):
    _, elastic = spring_and_elastic
    got = {(ss, U): float(elastic[(ss, True, U)]["pitch_max_abs"] * DEG) for ss in (2, 3) for U in (2.0, 3.0)}
    assert all(elastic[(ss, True, U)]["spec_met"] for ss in (2, 3) for U in (2.0, 3.0)), got


@pytest.mark.slow
def test_elastic_pigtail_converges_in_the_element_count():
    """Sea state 2, 2 m/s, passive and PID, 150 s: 5 (the default, 10 m elements) against 10
    elements (dt 3.3 and 2.0 ms): the pitch std within 30 % (measured 0.37 / 0.46 deg passive,
    0.53 / 0.58 deg PID; the statics are the same for any count), the finding (pitch beyond 1 deg
    with the PID, more than 10 times the spring's passive std) the same with both."""
    combos = [(2, False, 2.0), (2, True, 2.0)]
    five, ten = _batch("elastic", combos), _batch("elastic", combos, elements=10)
    for c in combos:
        assert ten[c]["pitch_std"] == pytest.approx(five[c]["pitch_std"], rel=0.3)
        assert abs(ten[c]["pitch_mean"] - five[c]["pitch_mean"]) * DEG < 0.05
    for r in (five, ten):
        assert r[(2, True, 2.0)]["pitch_max_abs"] * DEG > 1.0 and r[(2, False, 2.0)]["pitch_std"] * DEG > 0.1


@pytest.mark.slow
def test_pigtail_model_sweep_file_is_valid():
    """sweeps/towfish_pigtail_model.toml parses and validates (every case checked, a case of each
    group built): 72 cases, the pigtail model an axis."""
    from pathlib import Path

    from towjax.sweep.spec import load

    spec = load(Path(__file__).resolve().parents[3] / "sweeps" / "towfish_pigtail_model.toml")
    assert spec.n_cases == 72 and "pigtail.model" in spec.axis_paths


@pytest.mark.slow
def test_the_trimmed_tow_is_open_loop_stable_at_every_speed():
    """The 1 m/s departures (docs/towfish_two_stage.md, docs/towfish_low_speed.md): inside the
    +-0.5 deg dead zone no PID term acts, so the planes stay at the trim; linearised about the
    trimmed tow (calm, spring pigtail, planes held: feedback off at the "planes" static solve),
    every mode decays at 1, 2 and 3 m/s (measured: least stable -0.0202, -0.0212, -0.0305 1/s,
    real: the depressor's pendulum surge). Before issue 24's pigtail drag the 1 m/s tow had a
    growing swing, +0.028 +- 0.072i 1/s (tests/systems/towfish_two_stage/test_towfish_low_speed.py keeps
    it, with the drag off). Eigenvalues of the Jacobian of the vector field by forward autodiff on the flattened
    state (the controller's held states and the along-track positions have zero eigenvalues)."""
    import equinox as eqx
    import jax.numpy as jnp
    from jax.flatten_util import ravel_pytree

    def least_stable(speed):
        system = build.calm(build.parameters(_config(tow={"speed_mps": speed})))
        y, res = build.static_equilibrium(system, "planes")
        assert res < 1e-8
        held = eqx.tree_at(lambda s: s.controller.feedback, system, jnp.zeros(()))
        x0, unravel = ravel_pytree(jax.tree.map(jnp.asarray, y))
        J = jax.jacfwd(lambda x: ravel_pytree(held.vector_field(0.0, unravel(x)))[0])(x0)
        ev = np.linalg.eigvals(np.asarray(J))
        ev = ev[np.abs(ev) > 1e-9]  # the held controller's and the position's neutral directions
        return ev[np.argmax(ev.real)]

    for speed in (1.0, 2.0, 3.0):
        assert least_stable(speed).real < -0.01, speed


def test_cross_field_rules_are_reported_with_the_single_field_errors():
    """A pigtail heavier than the water it displaces and a sample period that does not fit the
    save interval (rules across keys and sections) come in the same report as a bad sea state
    and a negative length: every problem at once (``towfish_two_stage.schema``)."""
    cfg = _config(pigtail={"length_m": -5.0, "mass_per_length_kg_per_m": 0.4, "submerged_weight_N_per_m": 4.0},
                  controller={"sample_period_s": 0.07}, waves={"sea_state": 9})  # fmt: skip
    assert {p for p, _ in build.check(cfg)} == {"pigtail.length_m", "pigtail.submerged_weight_N_per_m",
                                                "controller.sample_period_s", "waves.sea_state"}  # fmt: skip
