"""The seed 001 tow (yoon_kim_2012) with ``simulation.integrator = "implicit"`` (issue 31): the
line by generalised-alpha with a block-tridiagonal Newton solve at 0.025 s, the bodies by RK4 at
that step (``model.implicit_step``), against the explicit RK4 reference at the line's stable step
(7.25 ms); and the schema's errors for bad values."""

from __future__ import annotations

import math

import jax
import pytest

import towjax.systems.tug_towline_barge.scenario as scenario
from towjax.analysis.run import simulate_and_measure
from towjax.core import registry
from towjax.core.registry import ConfigError


def entry():
    return registry.get("yoon_kim_2012").configuration


def config(**sections):
    cfg = scenario.merge(dict(entry().defaults), {})
    for section, table in sections.items():
        cfg[section] = {**cfg.get(section, {}), **table}
    return cfg


@pytest.mark.parametrize(
    "simulation,path",
    [
        ({"integrator": "euler"}, "simulation.integrator"),
        ({"implicit_dt_s": 0.3}, "simulation.implicit_dt_s"),
        ({"implicit_dt_s": -0.05}, "simulation.implicit_dt_s"),
    ],  # fmt: skip
)
def test_bad_integrator_settings_name_the_field(simulation, path):
    with pytest.raises(ConfigError) as err:
        entry().build_case(config(simulation=simulation), 0)
    assert path in str(err.value)


@pytest.mark.slow  # ~20 s: the first build of the system (hydrodynamic databases, radiation fit)
def test_the_default_stays_rk4_at_the_stable_step():
    """No integrator given: RK4 at 0.5 s / 69 (the line's stable step), no generalised-alpha state
    (the RK4 path is bitwise that of before issue 31: checked on a 60 s course change, all 57
    channels and metrics equal); "implicit" runs at implicit_dt_s with the line's acceleration."""
    rk4 = entry().build_case(config(simulation={"t_end_s": 10.0}), 0)
    assert rk4.options.dt0 == pytest.approx(0.5 / 69) and rk4.system.fixed_step_method is None
    assert rk4.initial_state.node_acceleration is None
    imp = entry().build_case(config(simulation={"t_end_s": 10.0, "integrator": "implicit", "implicit_dt_s": 0.1}), 0)
    assert imp.options.dt0 == pytest.approx(0.1) and imp.system.fixed_step_method is not None
    assert imp.initial_state.node_acceleration.shape == imp.initial_state.node_position.shape


@pytest.fixture(scope="module")
def default_case_metrics():
    """The seed 001 default case (45 deg port course change after 300 s straight running, 600 s,
    11 elements) by RK4, by the implicit step at its default 0.025 s and at 0.05 s."""
    out = {}
    for integrator, h in (("rk4", None), ("implicit", None), ("implicit_0.05", 0.05)):
        sim = {"t_end_s": 600.0, "integrator": integrator.split("_")[0]} | ({"implicit_dt_s": h} if h else {})
        c = entry().build_case(config(manoeuvre={"type": "course_change"}, simulation=sim), 0)
        traj, m = jax.jit(lambda s, y, o=c.options: simulate_and_measure(s, y, 0.0, o))(c.system, c.initial_state)
        assert int(traj.status) == 0
        out[integrator] = {k: float(v) for k, v in m.items()}
    return out


METRICS_1PCT = ("tension_tug_peak", "tension_barge_peak", "tension_max_peak", "tension_tug_steady",
                "tension_barge_steady", "overshoot1", "barge_overshoot1", "roll_peak", "roll_first_peak",
                "roll_steady", "speed_steady", "distance_steady")  # fmt: skip


@pytest.mark.slow  # ~3 min: both 600 s runs compile and run
def test_default_case_metrics_within_one_percent_of_rk4(default_case_metrics):
    """Peak and steady (mean) tension at both ends, the overshoots, roll, speed and distance within
    1 % (the issue's tolerance) of RK4's at 0.025 s (observed <= 0.44 %) and at 0.05 s (observed
    <= 0.43 %: peaks 0.3-0.4 %, overshoot 0.38 %, roll <= 0.22 %); the breaking flag the same (not
    reached); at 0.025 s the tension onset (the slack line taken up) at RK4's 40 s."""
    rk4 = default_case_metrics["rk4"]
    for imp in (default_case_metrics["implicit"], default_case_metrics["implicit_0.05"]):
        for k in METRICS_1PCT:
            assert imp[k] == pytest.approx(rk4[k], rel=0.01), k
        assert imp["breaking_exceeded"] == rk4["breaking_exceeded"]
    assert default_case_metrics["implicit"]["tension_onset_time"] == rk4["tension_onset_time"]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="slack phase at 0.05 s: RK4's line takes up tension at 40 s, the "
                   "implicit line at 34 s (2 Newton iterations; 4 give 41 s but spurious end-segment spikes "
                   "up to 33 kN while the line hangs slack): a fixed Newton count does not converge across "
                   "the end segment's slack/taut switch at 0.05 s (at the default 0.025 s it does)")  # fmt: skip
def test_tension_onset_time_at_0_05_s_within_a_sample_of_rk4(default_case_metrics):
    rk4, imp = default_case_metrics["rk4"], default_case_metrics["implicit_0.05"]
    assert math.isclose(imp["tension_onset_time"], rk4["tension_onset_time"], abs_tol=1.0)
