"""Presets against the paper's tables, the propeller calibration, and rejection of bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

import towjax.systems.tug_towline_barge.presets as presets
from towjax.physics.hull_mmg import hull_forces
from towjax.physics.propeller import propeller_surge_force
from towjax.systems.tug_towline_barge.params import ParameterError, validate
from towjax.systems.tug_towline_barge.scenario import ScenarioError, build_case, resolve


@pytest.mark.parametrize(
    # Table 2 of Fitriadhy & Yasukawa (2011); printed to 3 decimals, so +-0.0015 (rounding + the
    # paper's own rounding of m').
    ("barge", "C_table"),
    [("2B", -0.251), ("2Bs", 0.023)],
)
def test_course_stability_index_matches_table_2(barge, C_table):
    hull = presets.make_hull(presets.hull_fields("barge", barge))
    assert float(hull.course_stability_index()) == pytest.approx(C_table, abs=1.5e-3)


def test_table_1_and_2_transcription_spot_checks():
    tug = presets.hull_fields("tug", "SL_0_66")
    assert (tug["length"], tug["volume"], tug["Yv"], tug["Nr"]) == (40.0, 494.7, -0.3579, -0.0435)
    b = presets.hull_fields("barge", "2Bs")
    assert (b["length"], b["Yvvv"], b["Nvvr"], b["Jz"]) == (60.96, -0.7265, -0.2486, 0.0124)
    assert presets.tug_names() == ["SL_1_0", "SL_0_66", "SL_0_5"]


@pytest.mark.parametrize("tug", ["SL_1_0", "SL_0_66", "SL_0_5"])
def test_propeller_calibrated_to_7_knots_at_300_rpm(tug):
    """Section 4.1 read as the tug alone (towjax's first reading, on both open-water models):
    each tug alone holds 7 kn at 300 rpm; thrust balances hull resistance."""
    for model in ("mmg_standard", "wageningen_b"):
        _tug_alone_at_7_knots(tug, model)


def _tug_alone_at_7_knots(tug, model):
    over = [f'tug.preset="{tug}"', 'propeller.calibration="tug_alone_7kn"', f'propeller.open_water="{model}"']
    c = build_case(overrides=over)
    s = c.system
    U = 7.0 * 1852 / 3600
    XH, _, _ = hull_forces(s.tug, s.rho, U, 0.0, 0.0)
    XP = propeller_surge_force(s.propeller, s.rho, U)
    assert float(s.propeller.rpm) == 300.0
    assert float(XP + XH) == pytest.approx(0.0, abs=1e-6 * float(XP))
    # more thrust below the design speed (a propeller at fixed rpm), none far above it
    assert float(propeller_surge_force(s.propeller, s.rho, 0.5 * U)) > float(XP)
    assert 0.0 < float(s.propeller.pitch_factor) < 2.0


@pytest.mark.parametrize("tug", ["SL_1_0", "SL_0_66", "SL_0_5"])
def test_default_reading_tows_at_7_knots_within_the_engine_power(tug):
    """The default reading of section 4.1: with each tug the whole tow holds 7 kn in straight
    running at 300 rpm within the 1050 kW. The SL = 1.0 tug would need 1067 kW (1.6 % more): the
    engine limit holds it at 1050 kW and 6.97 kn (tolerance 0.6 % on the speed)."""
    from towjax.systems.tug_towline_barge.propulsion import operating_point

    c = build_case(overrides=[f'tug.preset="{tug}"'])
    op = operating_point(c.system)
    assert float(op["straight_towing_speed"]) == pytest.approx(7.0 * 1852 / 3600, rel=1e-6 if tug != "SL_1_0" else 6e-3)
    assert float(op["rpm"]) == 300.0
    assert 0.5 * 1050e3 < float(op["power"]) <= 1050e3 * 1.001


BAD = [
    ("towline.length_over_L2=-1", "towline.length_over_L2", "-1"),
    ("towline.length_over_L2=0", "towline.length_over_L2", "0"),
    ("tug.length=nan", "tug.length", "nan"),
    ("barge.volume=-5", "barge.volume", "-5"),
    ("towline.mass_per_length=0", "towline.mass_per_length", "0"),
    ("towline.nodes=0", "towline.nodes", "0"),
    ("towline.nodes=2.5", "towline.nodes", "2.5"),
    ("autopilot.G1=inf", "autopilot.G1", "inf"),
    ('barge.preset="3X"', "barge.preset", "3X"),
    ("towline.colour=3", "towline.colour", "unknown key"),
    ("ropes.length=3", "ropes", "unknown section"),
    ("simulation.solver=rk99", "simulation.solver", "rk99"),
    ("simulation.save_dt_s=0.7", "simulation.save_dt_s", "0.7"),
]


@pytest.mark.parametrize(("assignment", "path", "shown"), BAD)
def test_bad_input_rejected_naming_field_and_value(assignment, path, shown, monkeypatch):
    import towjax.systems.tug_towline_barge.scenario as scenario

    def must_not_build(*args, **kwargs):
        raise AssertionError("a parameter pytree was built from an invalid scenario")

    monkeypatch.setattr(scenario, "build_system", must_not_build)
    with pytest.raises(ScenarioError) as info:
        build_case(overrides=[assignment])
    msg = str(info.value)
    assert path in msg and shown in msg


def test_all_errors_reported_at_once():
    with pytest.raises(ScenarioError) as info:
        resolve({"towline": {"length_over_L2": -2.0, "nodes": 0}, "tug": {"draft": math.nan}})
    paths = {p for p, _ in info.value.errors}
    assert paths == {"towline.length_over_L2", "towline.nodes", "tug.draft"}


def test_validate_rejects_non_finite_leaf_of_a_built_system(default_case):
    import equinox as eqx

    bad = eqx.tree_at(lambda s: s.barge.Yv, default_case.system, np.array(np.nan))
    with pytest.raises(ParameterError, match=r"barge\.Yv: must be finite, got nan"):
        validate(bad)
    bad = eqx.tree_at(lambda s: s.towline.length, default_case.system, np.array([100.0, -1.0]))
    with pytest.raises(ParameterError, match=r"towline\.length: must be > 0, got -1\.0"):
        validate(bad)


# ---- configuration by schema (issue 10 item 2) ------------------------------------------------

SCHEMA_BAD = [
    # (override, path, message substring)
    ({"towline": {"nodes": 8.9}}, "towline.nodes", "must be an integer >= 1, got 8.9"),
    ({"towline": {"nodes": 8.0}}, "towline.nodes", "must be an integer"),
    ({"towline": {"nodes": True}}, "towline.nodes", "must be an integer"),
    ({"autopilot": {"G1": True}}, "autopilot.G1", "must be a number, got True"),
    ({"autopilot": {"engaged": 1}}, "autopilot.engaged", "must be true or false, got 1"),
    ({"tug": {"Yv": math.inf}}, "tug.Yv", "must be finite, got inf"),
    ({"water": {"rho": math.nan}}, "water.rho", "must be finite, got nan"),
    ({"propeller": {"wake_fraction": 1.0}}, "propeller.wake_fraction", "must be in [0, 1), got 1.0"),
    ({"propeller": {"thrust_deduction": 1.2}}, "propeller.thrust_deduction", "must be in [0, 1), got 1.2"),
    ({"towline": {"CD": -0.5}}, "towline.CD", "must be >= 0, got -0.5"),
    ({"tug": {"preset": "SL_2"}}, "tug.preset", "unknown preset 'SL_2'; choose one of ['SL_1_0', 'SL_0_66', 'SL_0_5']"),
    ({"tug": {"preset": 2}}, "tug.preset", "got 2"),
    ({"simulation": {"solver": "rk99"}}, "simulation.solver", "unknown solver 'rk99'"),
    ({"simulation": {"save_dt_s": 0.7}}, "simulation.save_dt_s", "must divide t_end_s = 650.0, got 0.7"),
    ({"simulation": {"solver": "rk4", "dt0_s": 0.3}}, "simulation.dt0_s", "must divide save_dt_s = 1.0, got 0.3"),
    ({"metrics": {"window_start_s": 650.0}}, "metrics.window_start_s", "must be < simulation.t_end_s = 650.0"),
    ({"initial": {"speed_mps": "fast"}}, "initial.speed_mps", "must be a number or 'equilibrium', got 'fast'"),
    ({"initial": {"speed_mps": -1.0}}, "initial.speed_mps", "must be > 0 or 'equilibrium', got -1.0"),
    ({"towline": 3}, "towline", "must be a table, got 3"),
    ({"towline": {"colour": 3}}, "towline.colour", "unknown key; expected one of ['CD', 'CF', 'axial_stiffness_N'"),
    ({"ropes": {"length": 3}}, "ropes", "unknown section; expected one of ['autopilot'"),
    # physical ranges (issue 16), the reason of each bound beside it in towjax.systems.tug_towline_barge.schema
    ({"tow_points": {"barge_over_L2": 500.0}}, "tow_points.barge_over_L2", "must be in [-0.5, 2], got 500.0"),
    ({"tow_points": {"tug_over_L1": -0.6}}, "tow_points.tug_over_L1", "must be in [-0.5, 0.5], got -0.6"),
    ({"autopilot": {"G1": -500.0}}, "autopilot.G1", "must be in [0, 100], got -500.0"),
    ({"autopilot": {"G2_s": 5000.0}}, "autopilot.G2_s", "must be in [0, 1000], got 5000.0"),
    ({"propeller": {"rpm": 30000.0}}, "propeller.rpm", "must be in (0, 3000], got 30000.0"),
    ({"propeller": {"rpm": 900.0}}, "propeller.rpm", "blade tip speed pi diameter rpm / 60 = 84.82 m/s"),
    ({"water": {"rho": 10.0}}, "water.rho", "must be in [950, 1100], got 10.0"),
    ({"tug": {"kzz_over_L": 0.8}}, "tug.kzz_over_L", "must be in (0, 0.5], got 0.8"),
    ({"rudder": {"max_angle_deg": 120.0}}, "rudder.max_angle_deg", "must be in (0, 90], got 120.0"),
    ({"system": "towed_body"}, "system", "unknown system 'towed_body'; choose one of ["),  # the registry's names
]  # fmt: skip


@pytest.mark.parametrize(("override", "path", "shown"), SCHEMA_BAD)
def test_schema_rejects_with_path_and_message(override, path, shown):
    import towjax.systems.tug_towline_barge.scenario as scenario

    errors = scenario.check(scenario.merge(scenario.DEFAULT_SCENARIO, override))
    assert [p for p, _ in errors] == [path], errors
    assert shown in errors[0][1], errors


def test_schema_accepts_what_today_accepts():
    import towjax.systems.tug_towline_barge.scenario as scenario

    ok = {
        "towline": {"nodes": 8, "length_over_L2": 3},  # an int where a float is expected
        "initial": {"speed_mps": 2},
        "simulation": {"solver": "rk4", "dt0_s": 0.05, "save_dt_s": 0.5, "t_end_s": 10.0},
        "metrics": {"window_start_s": 0.0},
        "propeller": {"pitch_factor": 0.9, "wake_fraction": 0.0},
    }
    assert scenario.check(scenario.merge(scenario.DEFAULT_SCENARIO, ok)) == []
    assert scenario.check({"towline": {"nodes": 4}}) == []  # a partial scenario: the keys given


def test_cross_field_errors_reported_with_the_others():
    cfg = {
        "tug": {"length": -1.0},
        "simulation": {"solver": "rk4", "dt0_s": 0.3, "save_dt_s": 0.7},
        "metrics": {"window_start_s": 700.0},
    }
    with pytest.raises(ScenarioError) as info:
        resolve(cfg)
    paths = [p for p, _ in info.value.errors]
    assert sorted(paths) == ["metrics.window_start_s", "simulation.dt0_s", "simulation.save_dt_s", "tug.length"]


def test_system_key_optional_and_the_default_implied():
    import towjax.systems.tug_towline_barge.scenario as scenario
    from towjax.core import registry
    from towjax.systems.tug_towline_barge.schema import NAME, system_names

    assert NAME == registry.DEFAULT_SYSTEM == "tug_towline_barge" and system_names() == tuple(registry.names())
    assert NAME in system_names() and "yoon_kim_2012" in system_names()  # from the registry
    cfg = resolve({"system": "tug_towline_barge", "towline": {"nodes": 8}})
    assert "system" not in cfg and registry.system_of(cfg) == NAME
    assert resolve() == resolve({"system": NAME}) == scenario.without_default_system({**resolve(), "system": NAME})


def test_presets_literals_come_from_the_preset_data():
    import typing

    from towjax.systems.tug_towline_barge.schema import SOLVER_NAMES, Barge, Simulation, Tug

    assert list(typing.get_args(Tug.model_fields["preset"].annotation)) == presets.tug_names()
    assert list(typing.get_args(Barge.model_fields["preset"].annotation)) == presets.barge_names()
    assert "rk4" in SOLVER_NAMES and "tsit5" in SOLVER_NAMES
    assert list(typing.get_args(Simulation.model_fields["solver"].annotation)) == list(SOLVER_NAMES)


def test_parameter_checks_derive_from_the_schema(default_case):
    import equinox as eqx

    from towjax.systems.tug_towline_barge.schema import leaf_bounds

    b = leaf_bounds()
    assert b["towline.length"] == (0, False, None, False)  # from towline.length_over_L2 > 0
    # the physical ranges carry over with the unit's factor (issue 16): kg/m^3 as they are, deg -> rad
    assert b["rho"] == (950, True, 1100, True) and b["autopilot.G2"] == (0, True, 1000, True)
    assert b["rudder.max_angle"] == (0, False, math.pi / 2, True) and "tow_point_barge" not in b
    assert b["propeller.wake_fraction"] == (0, True, 1, False)
    assert "tug.Yv" not in b  # a derivative: finite only
    bad = eqx.tree_at(lambda s: s.propeller.wake_fraction, default_case.system, np.array([0.2, 1.5]))
    with pytest.raises(ParameterError, match=r"propeller\.wake_fraction: must be in \[0, 1\), got 1\.5"):
        validate(bad)
    bad = eqx.tree_at(lambda s: s.rudder.max_rate, default_case.system, np.array(-0.1))
    with pytest.raises(ParameterError, match=r"rudder\.max_rate: must be > 0, got -0\.1"):
        validate(bad)


def test_check_is_fast():
    """A sweep checks every case: the validator is built once, a check costs microseconds."""
    import timeit

    import towjax.systems.tug_towline_barge.scenario as scenario

    cfg = scenario.merge(scenario.DEFAULT_SCENARIO, {"towline": {"nodes": 20}, "autopilot": {"G1": 2.0}})
    per_case = min(timeit.repeat(lambda: scenario.check(cfg), number=200, repeat=3)) / 200
    assert per_case < 1e-3, per_case


def test_sweep_system_key_and_invalid_base_does_not_hide_axis_errors():
    from towjax.sweep.spec import SweepError, parse

    axis = '[[axes]]\npath = "towline.length_over_L2"\nvalues = [1.0, 2.0]\n'
    spec = parse('system = "tug_towline_barge"\n' + axis)
    assert "system" not in spec.base
    with pytest.raises(SweepError) as info:
        parse('system = "towed_body"\n' + axis)
    assert [p for p, _ in info.value.errors] == ["system"]
    assert "unknown system 'towed_body'" in info.value.errors[0][1]
    with pytest.raises(SweepError) as info:
        parse('system = "tug_towline_barge"\n[base]\nsystem = "other"\n' + axis)
    assert "system" in [p for p, _ in info.value.errors]
    # issue 16: an invalid [base] and an invalid axis value are both reported
    text = '[base]\ntowline.CD = -1.0\n[[axes]]\npath = "towline.nodes"\nvalues = [0, 8]\n'
    with pytest.raises(SweepError) as info:
        parse(text)
    paths = [p for p, _ in info.value.errors]
    assert "base.towline.CD" in paths and "axes[0].values[0]" in paths, info.value.errors


def test_built_parameters_are_checked_against_the_physical_ranges(default_case):
    """The leaves carry the schema's ranges (converted: 90 deg -> pi / 2 rad, kW -> W) and the tow
    points must lie on their hulls: a pytree changed after it was built is refused too."""
    import equinox as eqx

    s = default_case.system
    bad = eqx.tree_at(lambda x: x.tow_point_barge, s, np.asarray(10.0 * float(s.barge.length)))
    bad = eqx.tree_at(lambda x: x.rudder.max_angle, bad, np.asarray(2.0))
    from towjax.systems.tug_towline_barge.entry import validate as validate_towing

    with pytest.raises(ParameterError) as info:
        validate_towing(bad)
    paths = [p for p, _ in info.value.errors]
    assert paths == ["rudder.max_angle", "tow_point_barge"], info.value.errors
    # the shared leaf check knows no tow points: they are the tug's entry's (its validate_parameters)
    with pytest.raises(ParameterError) as shared:
        validate(bad)
    assert [p for p, _ in shared.value.errors] == ["rudder.max_angle"]
    assert "must be in (0, 1.5708]" in info.value.errors[0][1] and "[-0.5, 2] barge.length" in info.value.errors[1][1]
