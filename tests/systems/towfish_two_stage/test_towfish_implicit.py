"""The towfish's elastic pigtail with the implicit integrator (issue 31):
``simulation.integrator = "implicit"`` steps the pigtail by generalised-alpha (``physics.towline_implicit``)
and the towfish, depressor, planes and PID by RK4 at ``simulation.implicit_dt_s`` (default 0.02 s,
``model.IMPLICIT_DT``), against the explicit RK4 reference at the line's stable step (3.3 ms for the
default 5 elements).

The reference is the explicit run's own. The tolerance is on angles, not relative: the digital
controller's quantisers make the metrics move by small steps under any change of the integration
(halving RK4's step alone moves the largest roll by 0.006 deg), and the means are ~0.003 deg, where
a relative tolerance means nothing. 0.05 deg is a tenth of the paper's 0.5 deg excursion threshold.
Measured over 200 s at sea state 2, 1 m/s: every angle metric within 0.017 deg at 0.02 s, 0.046 deg at
0.05 s (``docs/towline_elastic.md``).
"""

from __future__ import annotations

import jax
import numpy as np
import pytest

from towjax.analysis.run import simulate_and_measure
from towjax.core.registry import ConfigError
from towjax.physics.towline_elastic import line_derivatives
from towjax.systems.towfish_two_stage.build import build_case, merged
from towjax.systems.towfish_two_stage.model import IMPLICIT_DT
from towjax.systems.towfish_two_stage.schema import check

ELASTIC = {"pigtail": {"model": "elastic"}}
ANGLES = ("roll_mean", "pitch_mean", "roll_std", "pitch_std", "rms_tilt", "roll_max_abs", "pitch_max_abs", "plane_rms")


def _config(simulation: dict | None = None, **sections: dict) -> dict:
    return merged({**ELASTIC, **sections, "simulation": {"t_end_s": 100.0, **(simulation or {})},
                   "metrics": {"window_start_s": 20.0}})  # fmt: skip


def test_implicit_case_is_built_with_its_step_and_start():
    """The implicit case carries the integrator (static), its step, the fixed-step solver and the
    pigtail's true starting acceleration; the RK4 case's state has no acceleration (its pytree is
    what it was)."""
    rk4 = build_case(_config())
    imp = build_case(_config({"integrator": "implicit"}))
    assert rk4.system.integrator == "rk4" and rk4.system.fixed_step_method is None
    assert "acceleration" not in rk4.initial_state["pigtail"]
    assert imp.system.integrator == "implicit" and imp.system.fixed_step_method is not None
    assert imp.options.dt0 == IMPLICIT_DT and imp.options.solver == "rk4"
    y = imp.initial_state
    nose, nose_vel = imp.system.nose(y)
    a0 = line_derivatives(imp.system.pigtail_line, y["pigtail"]["position"], y["pigtail"]["velocity"],
                          y["depressor"]["position"], y["depressor"]["velocity"], nose, nose_vel, 0.0)  # fmt: skip
    np.testing.assert_array_equal(np.asarray(y["pigtail"]["acceleration"]), np.asarray(a0.node_velocity_dot))


@pytest.mark.parametrize(
    ("config", "field"),
    [
        ({"simulation": {"integrator": "implicit"}}, "simulation.integrator"),  # the spring pigtail
        ({**ELASTIC, "simulation": {"implicit_dt_s": 0.02}}, "simulation.implicit_dt_s"),  # without "implicit"
        ({**ELASTIC, "simulation": {"integrator": "implicit", "implicit_dt_s": 0.03}},
         "simulation.implicit_dt_s"),  # does not divide the 0.1 s sample period
        ({**ELASTIC, "simulation": {"integrator": "implicit", "implicit_dt_s": 0.0}}, "simulation.implicit_dt_s"),
        ({**ELASTIC, "simulation": {"integrator": "euler"}}, "simulation.integrator"),
    ],
)
def test_bad_integrator_input_is_refused_naming_the_field(config, field):
    errors = check(merged(config))
    assert field in [p for p, _ in errors], errors
    with pytest.raises(ConfigError) as info:
        build_case(merged(config))
    assert field in [p for p, _ in info.value.errors]


@pytest.mark.slow  # three 100 s runs with their compilations (~40 s)
def test_implicit_reproduces_the_explicit_tilt_metrics():
    """Sea state 2, 1 m/s, the digital PID, the default 5-element pigtail, 100 s (window from 20 s):
    every angle metric within 0.05 deg of RK4's at the default 0.02 s and at 0.05 s (module
    docstring), and the runs finish."""
    metrics = {}
    for name, sim in (("rk4", {}), ("implicit", {"integrator": "implicit"}),
                      ("implicit_0.05", {"integrator": "implicit", "implicit_dt_s": 0.05})):  # fmt: skip
        case = build_case(_config(sim))
        traj, m = jax.jit(lambda s, y, o=case.options, w=case.window_start: simulate_and_measure(s, y, w, o))(
            case.system, case.initial_state)
        assert int(traj.status) == 0, name
        metrics[name] = {k: float(v) for k, v in m.items()}
    for name in ("implicit", "implicit_0.05"):
        for key in ANGLES:
            diff = np.degrees(metrics[name][key] - metrics["rk4"][key])
            assert abs(diff) < 0.05, (name, key, diff)
