"""Presets against the paper's tables, the propeller calibration, and rejection of bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from towjax import presets
from towjax.params import ParameterError, validate
from towjax.physics.hull_mmg import hull_forces
from towjax.physics.propeller import propeller_surge_force
from towjax.scenario import ScenarioError, build_case, resolve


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
    """Section 4.1: each tug alone holds 7 kn at 300 rpm; thrust balances hull resistance."""
    c = build_case(overrides=[f'tug.preset="{tug}"'])
    s = c.system
    U = 7.0 * 1852 / 3600
    XH, _, _ = hull_forces(s.tug, s.rho, U, 0.0, 0.0)
    XP = propeller_surge_force(s.propeller, s.rho, U)
    assert float(s.propeller.rpm) == 300.0
    assert float(XP + XH) == pytest.approx(0.0, abs=1e-6 * float(XP))
    # more thrust below the design speed (a propeller at fixed rpm), none far above it
    assert float(propeller_surge_force(s.propeller, s.rho, 0.5 * U)) > float(XP)
    assert 0.0 < float(s.propeller.pitch_factor) < 2.0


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
    import towjax.scenario as scenario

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
