"""Seed 000's ships on the elastic line with the implicit integrator (issue 31):
``simulation.integrator = "implicit"`` steps the line by generalised-alpha with a block-tridiagonal
Newton solve (``physics.towline_implicit``) and the ships by RK4 at ``simulation.implicit_dt_s``
(``model_elastic.implicit_step``), against the explicit RK4 reference at the line's stable step.

The reference numbers are the explicit run's own; the tolerance is the issue's 1 % on the Table 5
metrics. Measured: at N = 6 over 80 s (this file's comparison) the worst metric differs by 0.03 % at
0.05 s and 0.08 % at 0.1 s; at N = 30 over 650 s, 8 lines at l' = 1-3, by 0.35 % and 1.07 % (the
tug's peak tension; ``python benchmarks/implicit_line.py``, benchmarks/results/implicit_line.md).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import towjax.systems.tug_towline_barge.scenario as scenario
from towjax.analysis.fixed_step import simulate_fixed
from towjax.analysis.run import simulate_and_measure_batch
from towjax.core.registry import ConfigError
from towjax.systems.tug_towline_barge import model_elastic as me
from towjax.systems.tug_towline_barge.entry import build_case, check
from towjax.systems.tug_towline_barge.metrics import display_metrics

LENGTHS = (1.0, 2.0, 3.0)
ELASTIC = {"model": "elastic", "axial_stiffness_N": 1e8, "nodes": 6}
TABLE_5 = ("u1_mean_mps", "tension_tug_mean_kN", "tension_tug_peak_kN", "tension_barge_mean_kN",
           "tension_barge_peak_kN", "psi2_amplitude_deg", "Y2_over_L2", "psi1_amplitude_deg",
           "delta1_amplitude_deg")  # fmt: skip


def _config(length: float, simulation: dict | None = None) -> dict:
    return {"towline": {"length_over_L2": length, **ELASTIC}, "simulation": {"t_end_s": 80.0, **(simulation or {})}}


def _metrics(cases: list) -> list[dict[str, float]]:
    systems = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.system for c in cases])
    y0s = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.initial_state for c in cases])
    traj, metrics = simulate_and_measure_batch(systems, y0s, cases[0].window_start, cases[0].options)
    assert list(np.asarray(traj.status)) == [0] * len(cases)
    s = cases[0].system
    return [display_metrics({k: np.asarray(v)[i] for k, v in metrics.items()}, float(s.tug.length),
                            float(s.barge.length)) for i in range(len(cases))]  # fmt: skip


def test_implicit_case_is_built_with_its_step_and_start():
    """The implicit case carries the integrator (static), its step (0.05 s by default, 0.1 s when
    given) and generalised-alpha's starting acceleration, the line's true one; the RK4 case has
    none (no leaf: its pytree is what it was)."""
    rk4 = build_case(_config(2.0))
    imp = build_case(_config(2.0, {"integrator": "implicit"}))
    assert rk4.system.elastic.integrator == "rk4" and rk4.initial_state.node_acceleration is None
    assert rk4.system.fixed_step_method is None
    assert imp.system.elastic.integrator == "implicit" and imp.system.fixed_step_method is not None
    assert imp.options.dt0 == me.IMPLICIT_DT and imp.options.solver == "rk4"
    a0 = me.line_rates(imp.system, imp.initial_state).node_velocity_dot
    np.testing.assert_array_equal(np.asarray(imp.initial_state.node_acceleration), np.asarray(a0))
    assert build_case(_config(2.0, {"integrator": "implicit", "implicit_dt_s": 0.1})).options.dt0 == 0.1
    assert jax.tree.structure(rk4.initial_state) != jax.tree.structure(imp.initial_state)


@pytest.mark.parametrize(
    ("config", "field"),
    [
        ({"simulation": {"integrator": "implicit"}}, "simulation.integrator"),  # the rigid chain
        ({"towline": ELASTIC, "simulation": {"implicit_dt_s": 0.05}}, "simulation.implicit_dt_s"),  # no implicit
        ({"towline": ELASTIC, "simulation": {"integrator": "implicit", "implicit_dt_s": 0.3}},
         "simulation.implicit_dt_s"),  # does not divide save_dt_s = 1
        ({"towline": ELASTIC, "simulation": {"integrator": "implicit", "implicit_dt_s": -0.1}},
         "simulation.implicit_dt_s"),
        ({"towline": ELASTIC, "simulation": {"integrator": "gauss"}}, "simulation.integrator"),
    ],
)
def test_bad_integrator_input_is_refused_naming_the_field(config, field):
    errors = check(scenario.merge(scenario.DEFAULT_SCENARIO, config))
    assert field in [p for p, _ in errors], errors
    with pytest.raises(ConfigError) as info:
        build_case(config)
    assert field in [p for p, _ in info.value.errors]


@pytest.mark.slow  # two batches of three 80 s runs at N = 6 (~25 s with the compilations)
def test_implicit_reproduces_the_explicit_table_5_metrics():
    """Table 5's metrics (l' = 1, 2, 3; N = 6, EA = 1e8 N, 80 s) with the implicit line at 0.1 s,
    twice the default step, against explicit RK4 at the stable step (9.4 ms): each within 1 %
    (the issue's agreement; observed <= 0.08 %)."""
    explicit = _metrics([build_case(_config(lp)) for lp in LENGTHS])
    implicit = _metrics([build_case(_config(lp, {"integrator": "implicit", "implicit_dt_s": 0.1})) for lp in LENGTHS])
    for lp, e, i in zip(LENGTHS, explicit, implicit, strict=True):
        for key in TABLE_5:
            assert i[key] == pytest.approx(e[key], rel=0.01), (lp, key, i[key], e[key])


@pytest.mark.slow  # reverse mode through 200 implicit steps (~20 s with the compilation)
def test_gradient_through_the_implicit_steps_matches_finite_differences():
    """d(mean tug-end tension over 10 s)/d(autopilot gain G1) by reverse mode through the implicit
    steps (the unrolled Newton iterations and block solves) against a central difference of step
    1e-3 G1: within 1e-4 relative (observed ~1e-7; the difference's truncation error is O(h^2))."""
    case = build_case(_config(2.0, {"integrator": "implicit", "t_end_s": 10.0}))
    system, y0 = case.system, case.initial_state

    def mean_tension(g1: jax.Array) -> jax.Array:
        s = dataclasses.replace(system, autopilot=dataclasses.replace(system.autopilot, G1=g1))
        traj = simulate_fixed(s, y0, t_end=10.0, save_dt=1.0, dt=case.options.dt0)
        return jnp.mean(traj.channels["tension_tug"])

    g1 = jnp.asarray(float(system.autopilot.G1))
    grad = float(jax.jit(jax.grad(mean_tension))(g1))
    f = jax.jit(mean_tension)
    h = 1e-3 * float(g1)
    fd = (float(f(g1 + h)) - float(f(g1 - h))) / (2 * h)
    assert grad == pytest.approx(fd, rel=1e-4), (grad, fd)
    assert abs(grad) > 0.0
