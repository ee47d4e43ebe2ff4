"""Propulsion and rudder against section 4.1 and Tables 2-3 of Fitriadhy & Yasukawa (2011).

Numbers copied from seed 000: D = 1.8 m, 300 rpm, total engine power 1050 kW, 7 kn (section
4.1); Table 2's tug rudder derivatives Y'delta = -0.05, N'delta = 0.025. No simulation here:
calibrations, straight-towing points and linear derivatives only (a few seconds).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import case

from towjax.physics import wageningen_b
from towjax.physics.propeller import propeller_power, propeller_surge_force
from towjax.systems.tug_towline_barge import linear, propulsion
from towjax.systems.tug_towline_barge.model import outputs
from towjax.systems.tug_towline_barge.scenario import ScenarioError

SEVEN_KNOTS = 7.0 * 1852.0 / 3600.0  # m/s
RPM = 300.0
ENGINE_POWER = 1050e3  # W, both engines
TABLE_2 = {"Ydelta_prime": -0.05, "Ndelta_prime": 0.025}

READINGS = {
    "tug_alone_mmg": ['propeller.open_water="mmg_standard"', 'propeller.calibration="tug_alone_7kn"'],
    "tug_alone_b": ['propeller.open_water="wageningen_b"', 'propeller.calibration="tug_alone_7kn"'],
    "tow_7kn": ['propeller.open_water="wageningen_b"', 'propeller.calibration="tow_7kn"', "propeller.power_limit=true"],
    "engine_power": [
        'propeller.open_water="wageningen_b"', 'propeller.calibration="engine_power"', "propeller.power_limit=true",
    ],
}  # fmt: skip


@pytest.fixture(scope="module")
def points():
    op = jax.jit(propulsion.operating_point)
    out = {}
    for name, overrides in READINGS.items():
        c = case(*overrides)
        out[name] = (c, {k: float(v) for k, v in op(c.system).items()})
    return out


def test_bseries_coefficients_transcribed():
    """39 K_T and 47 K_Q terms (Oosterveld & van Oossanen 1975, Table 1); checksums of the
    transcription, and the B4-43 at P/D = 0.721 (the KVLCC2 screw) against the MMG standard
    K_T curve of Yasukawa & Yoshimura (2015), 0.2931 - 0.2753 J - 0.1359 J^2, within 0.014 for
    J <= 0.4 (the standard curve is a quadratic fit to that propeller's test)."""
    assert len(wageningen_b.KT_TERMS) == 39 and len(wageningen_b.KQ_TERMS) == 47
    assert sum(c for c, *_ in wageningen_b.KT_TERMS) == pytest.approx(-0.0337732, abs=1e-7)
    assert sum(c for c, *_ in wageningen_b.KQ_TERMS) == pytest.approx(0.0098694, abs=1e-7)
    J = np.linspace(0.0, 0.4, 9)
    kt = np.asarray(wageningen_b.thrust_coefficient(J, 0.721, 0.431, 4.0))
    assert np.max(np.abs(kt - (0.2931 - 0.2753 * J - 0.1359 * J**2))) < 0.014
    # open-water efficiency of B4-70, P/D = 1.0: a peak of about 0.69 near J = 0.84 (series charts)
    Jf = np.linspace(0.3, 1.0, 71)
    eta = (
        Jf
        * wageningen_b.thrust_coefficient(Jf, 1.0, 0.7, 4.0)
        / (2 * np.pi * wageningen_b.torque_coefficient(Jf, 1.0, 0.7, 4.0))
    )
    assert 0.6 < np.max(eta) < 0.72 and 0.7 < Jf[np.argmax(eta)] < 0.9


def test_tug_alone_readings_hold_seven_knots(points):
    for name in ("tug_alone_mmg", "tug_alone_b"):
        _, p = points[name]
        assert p["tug_alone_speed"] == pytest.approx(SEVEN_KNOTS, rel=1e-6), name
        assert p["rpm"] == RPM
        # the tug alone needs a small fraction of the stated power (why the reading is doubtful)
        assert p["tug_alone_power"] < 0.4 * ENGINE_POWER, name


def test_tow_7kn_reading_holds_every_number_of_section_4_1(points):
    """The chosen reading: D = 1.8 m, 300 rpm, the tow at 7 kn in straight running, the power it
    absorbs within the engines' 1050 kW (tolerance: between 60 % and 100 %, the range of a
    continuous service rating with the relative rotative and shaft efficiencies taken as 1)."""
    c, p = points["tow_7kn"]
    assert float(c.system.propeller.diameter) == 1.8 and p["rpm"] == RPM
    assert p["straight_towing_speed"] == pytest.approx(SEVEN_KNOTS, rel=1e-6)
    assert 0.6 * ENGINE_POWER < p["power"] <= ENGINE_POWER
    assert p["pitch_run"] == pytest.approx(p["pitch_set"])  # the limit does not bind there
    assert 0.5 <= p["pitch_set"] <= 1.4  # inside the B-series' fitted range
    assert float(c.initial_state.q_dot[0]) == pytest.approx(SEVEN_KNOTS, rel=1e-6)  # starts there


def test_engine_power_reading_absorbs_the_stated_power(points):
    _, p = points["engine_power"]
    assert p["power"] == pytest.approx(ENGINE_POWER, rel=1e-3)
    assert p["rpm"] == RPM
    assert p["straight_towing_speed"] > SEVEN_KNOTS  # all the power makes the tow faster than 7 kn


def test_power_limit_takes_the_pitch_back(points):
    """At low speed (bollard pull) the set pitch of the engine-power reading would absorb more
    than 1050 kW; with the limit it absorbs exactly that and gives less thrust."""
    c, _ = points["engine_power"]
    prop, rho = c.system.propeller, c.system.rho
    free = propulsion.without_power_limit(c.system).propeller
    u = jnp.asarray(0.5)
    assert float(propeller_power(free, rho, u)) > 1.05 * ENGINE_POWER
    assert float(propeller_power(prop, rho, u)) == pytest.approx(ENGINE_POWER, rel=1e-6)
    assert float(propeller_surge_force(prop, rho, u)) < float(propeller_surge_force(free, rho, u))
    g = jax.grad(lambda uu: propeller_surge_force(prop, rho, uu))(u)
    assert np.isfinite(float(g))


def test_power_channel(points):
    c, p = points["tow_7kn"]
    ch = outputs(c.system, c.initial_state)
    assert float(ch["propeller_power"]) == pytest.approx(p["power"], rel=1e-9)


def test_rudder_linearisation_against_table_2(points):
    """Y'delta of eqs. (19)-(24) linearised at straight towing is
    -(1 + a_H) n_R A_R f_alpha (u_R / U)^2 / (L1 d1); the ratio N'delta / Y'delta is
    (x'_R + a_H x'_H) / (1 + a_H) = -0.49 with x'_R = -0.5, as Table 2's -0.5. The magnitude is
    several times Table 2's (docs/tug_towline_barge.md, "Propulsion and rudder"); without the
    propeller race it is still 3.6x."""
    for name in ("tug_alone_mmg", "tow_7kn"):
        c, p = points[name]
        rd = linear.rudder_linear_derivatives(c.system, p["straight_towing_speed"])
        ratio = float(rd["Ndelta_prime"] / rd["Ydelta_prime"])
        assert ratio == pytest.approx(TABLE_2["Ndelta_prime"] / TABLE_2["Ydelta_prime"], rel=0.03)
        assert float(rd["Ydelta_prime"]) < 4.0 * TABLE_2["Ydelta_prime"], name
    c = case(*READINGS["tow_7kn"], 'rudder.inflow="hull_wake"')
    s = c.system
    rd = linear.rudder_linear_derivatives(s, SEVEN_KNOTS)
    r, t = s.rudder, s.tug
    closed = (
        -(1 + r.aH)
        * r.count
        * r.area
        * r.f_alpha
        * (r.epsilon * (1 - s.propeller.wake_fraction)) ** 2
        / (t.length * t.draft)
    )
    assert float(rd["Ydelta_prime"]) == pytest.approx(float(closed), rel=1e-9)
    assert float(rd["Ydelta_prime"]) / TABLE_2["Ydelta_prime"] == pytest.approx(3.6, rel=0.03)


def test_new_keys_validated_all_at_once():
    with pytest.raises(ScenarioError) as err:
        case('propeller.calibration="tug_at_7kn"', "propeller.blade_count=0", 'rudder.inflow="none"',
             "propeller.max_power_kW=-1", "propeller.power_limit=1")  # fmt: skip
    paths = {p for p, _ in err.value.errors}
    assert {"propeller.calibration", "propeller.blade_count", "rudder.inflow", "propeller.max_power_kW",
            "propeller.power_limit"} <= paths  # fmt: skip


def test_fixed_pitch_overrides_the_calibration():
    c = case(
        'propeller.open_water="wageningen_b"', 'propeller.calibration="engine_power"', "propeller.pitch_factor=0.8"
    )
    assert float(c.system.propeller.pitch_factor) == 0.8
    assert math.isfinite(float(c.initial_state.q_dot[0]))


def _term_by_term(terms, J, PD, AE, Z):
    """The regression summed term by term, C J^s (P/D)^t (A_E/A_0)^u Z^v (no collapsing)."""
    return sum(c * J**s * PD**t * AE**u * Z**v for c, s, t, u, v in terms)


@pytest.mark.parametrize("terms", ["KT", "KQ"])
def test_collapsed_tables_equal_the_regression(terms):
    """The 4 x 5 tables c_st collapsed over (A_E/A_0, Z) (issue 32) and their polynomial in P/D at
    a fixed J reproduce the 39- and 47-term sums across the series' range (Z 2-7, A_E/A_0
    0.3-1.05, P/D 0.5-1.4, J 0-1.2). Tolerance 1e-14 absolute: K_T, K_Q < 1, summation order only."""
    table_terms = getattr(wageningen_b, f"{terms}_TERMS")
    rng = np.random.default_rng(32)
    J, PD = rng.uniform(0.0, 1.2, 50), rng.uniform(0.5, 1.4, 50)
    AE, Z = rng.uniform(0.3, 1.05, 50), rng.integers(2, 8, 50).astype(float)
    direct = _term_by_term(table_terms, J, PD, AE, Z)
    table = wageningen_b.collapsed_table(table_terms, AE, Z)
    np.testing.assert_allclose(wageningen_b.evaluate(table, J, PD), direct, rtol=0, atol=1e-14)
    in_pitch = wageningen_b.pitch_polynomial(table, J)
    np.testing.assert_allclose(sum(d * PD**t for t, d in in_pitch.items()), direct, rtol=0, atol=1e-14)


def test_a_case_compiles_only_its_own_propeller_model():
    """The open-water model and the engine limit are static (issue 32): the first reading's
    right-hand side has no B-series table or limiter in it, the default's no MMG curve, and a
    B-series case without the limit none of the limiter's Newton steps. Counted on the jaxpr of
    the tug's forces at one state (the B-series' 47 K_Q terms alone are over 90 multiplications)."""
    from towjax.systems.tug_towline_barge.model import tug_hydrodynamic_forces

    def size(*overrides):
        s = case(*overrides).system
        w = jnp.array([3.0, 0.1, 0.01, 3.0, 0.0, 0.0])
        return len(jax.make_jaxpr(lambda s: tug_hydrodynamic_forces(s, w, 0.05))(s).eqns)

    first = size(*propulsion.FIRST_READING)
    b_free = size('propeller.calibration="tow_7kn"', "propeller.power_limit=false")
    default = size()
    assert first < b_free < default, (first, b_free, default)
    assert default - first > 90


def test_limiter_slope_is_the_derivative_of_the_torque(points):
    """The limiter's analytic dK_Q/dp (the table's polynomial in P/D at J) equals forward-mode
    AD of K_Q(J, p) (relative 1e-12: the same polynomial, another summation order)."""
    from towjax.physics.propeller import _torque_in_pitch, torque_coefficient

    prop = points["engine_power"][0].system.propeller
    J = jnp.linspace(0.0, 0.8, 9)
    p = jnp.full_like(J, 0.9)
    value, slope = _torque_in_pitch(prop, J)(p)
    kq, dkq = jax.jvp(lambda q: torque_coefficient(prop, J, q), (p,), (jnp.ones_like(p),))
    np.testing.assert_allclose(value, kq, rtol=1e-12)
    np.testing.assert_allclose(slope, dkq, rtol=1e-12)


def test_batched_case_building_equals_one_by_one():
    """``scenario.build_cases`` (calibrations, straight-towing speeds and initial states of a chunk
    as vmapped calls, issue 32) gives every case that ``build_case`` gives alone: readings, node
    counts, a bridle and a fixed pitch mixed in one list, an invalid case in the middle reported
    with its own errors and the others unaffected. Tolerance: 4 ulp relative (a vmapped closed-form
    calibration may round its last bit differently; observed 1 ulp)."""
    import jax.tree_util as jtu

    from towjax.systems.tug_towline_barge.scenario import build_case, build_cases, resolve

    variants = [
        [],
        list(propulsion.FIRST_READING),
        ['propeller.calibration="engine_power"'],
        ["towline.nodes=8", "towline.length_over_L2=1.5"],
        ["bridle.legs=2", "bridle.tow_angle_deg=10.0", "initial.speed_mps=3.0"],
        ["propeller.pitch_factor=0.7", 'propeller.open_water="mmg_standard"'],
    ]
    configs = [resolve(None, v) for v in variants]
    bad = dict(configs[0], towline={**configs[0]["towline"], "length_over_L2": -1.0})
    built = build_cases([*configs[:3], bad, *configs[3:]])
    assert isinstance(built[3], ScenarioError) and any(p == "towline.length_over_L2" for p, _ in built[3].errors)
    built = built[:3] + built[4:]
    for overrides, got in zip(variants, built, strict=True):
        want = build_case(overrides=overrides)
        assert jtu.tree_structure(got.system) == jtu.tree_structure(want.system)
        assert got.options == want.options and got.window_start == want.window_start
        for a, b in zip(jax.tree.leaves((got.system, got.initial_state)),
                        jax.tree.leaves((want.system, want.initial_state)), strict=True):  # fmt: skip
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=4 * np.finfo(float).eps, atol=0)


@pytest.mark.slow  # two compilations and a gradient, ~30 s: the default run is near its 10-minute limit
def test_precomputed_tables_change_nothing_but_the_program_size(points):
    """``System.precomputed`` (issue 32: the B-series tables collapsed once per run, not in every
    right-hand side) gives the same right-hand side and channels bit for bit (the same
    arithmetic), makes the right-hand side's jaxpr smaller by at least the 86 terms' products, and
    leaves the gradient in the screw's blade-area ratio flowing (the tables are computed from
    the leaves inside the run; checked against a central difference, relative 1e-6)."""
    from towjax.physics.propeller import precompute_open_water
    from towjax.systems.tug_towline_barge.model import vector_field

    c = points["tow_7kn"][0]
    s, y = c.system, c.initial_state
    ready = s.precomputed()
    assert ready.propeller.open_water_tables is not None and s.propeller.open_water_tables is None
    for a, b in zip(jax.tree.leaves(vector_field(0.0, y, s)), jax.tree.leaves(vector_field(0.0, y, ready)),
                    strict=True):  # fmt: skip
        np.testing.assert_array_equal(a, b)
    for k, v in outputs(s, y).items():
        np.testing.assert_array_equal(v, outputs(ready, y)[k], err_msg=k)

    def size(system):
        return len(jax.make_jaxpr(lambda q: vector_field(0.0, y, q))(system).eqns)

    assert size(s) - size(ready) > 2 * 86, (size(s), size(ready))
    mmg = points["tug_alone_mmg"][0].system.propeller
    assert precompute_open_water(mmg) is mmg  # the MMG model's tables are trace-time constants

    def thrust(area):
        prop = precompute_open_water(eqx.tree_at(lambda p: p.blade_area_ratio, s.propeller, area))
        return propeller_surge_force(prop, s.rho, jnp.asarray(3.0))

    a0 = jnp.asarray(s.propeller.blade_area_ratio)
    g = jax.grad(thrust)(a0)
    h = 1e-5
    fd = (thrust(a0 + h) - thrust(a0 - h)) / (2 * h)
    assert abs(float(g)) > 0.0
    np.testing.assert_allclose(g, fd, rtol=1e-6)
