"""simulate under vmap and grad, failure statuses, and compile caching.

The engine's own behaviour (no retrace for new values, the max-steps status) is checked on the
test oscillator (``tests/oscillator_system.py``: cheap to compile, exact); the checks that are
about the tug system's batched kernels, gradients and step choice stay on the tug, the long ones
behind the slow marker (``test_system_interface`` checks batch against single runs on the
oscillator by default)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import oscillator_system as osc
import pytest
from conftest import case, run, run_batch, runaway_case

from towjax.analysis.run import simulate_and_measure
from towjax.analysis.simulate import STATUS_DIVERGED, STATUS_MAX_STEPS, STATUS_OK, simulate
from towjax.systems.tug_towline_barge.metrics import towing_metrics

SHORT = {"t_end": 100.0, "save_dt": 2.0}
COARSE = "towline.nodes=10"  # these tests are about the machinery, not the line's resolution


def eight_cases():
    variants = [
        ("towline.length_over_L2=1.0",),
        ("towline.length_over_L2=2.5",),
        ('barge.preset="2Bs"',),
        ("tow_points.barge_over_L2=0.3",),
        ("tow_points.tug_over_L1=-0.2",),
        ("autopilot.G1=2.0", "autopilot.G2_s=4.0"),
        ("initial.line_angle_deg=-5.0",),
        ('tug.preset="SL_1_0"',),
    ]
    return [case(COARSE, *v, **SHORT) for v in variants]


@pytest.mark.slow  # about the tug's batched kernels; the engine's batch = single runs by default on the oscillator
def test_vmap_equals_single_runs():
    """Batched and single runs agree to 1e-7 relative: XLA's batched kernels sum in another
    order (1e-16 differences), which the adaptive step controller carries forward."""
    cases = eight_cases()
    batch_traj, batch_metrics = run_batch(cases)
    for i, c in enumerate(cases):
        traj, metrics = run(c)
        for k, v in traj.channels.items():
            np.testing.assert_allclose(batch_traj.channels[k][i], v, rtol=1e-7, atol=1e-9, err_msg=k)
        for k, v in metrics.items():
            np.testing.assert_allclose(batch_metrics[k][i], v, rtol=1e-7, atol=1e-12, err_msg=k)
    # the cases really differ
    assert np.ptp(batch_metrics["tension_tug_mean"]) > 1e3


def oscillator_case(seed: int = 0, **sections):
    """The test oscillator's default case with ``sections`` merged in (section -> {key: value})."""
    from towjax.core.tables import merge

    return osc.build_case(merge(osc.DEFAULT_CONFIG, sections), seed)


def test_no_retrace_on_second_call():
    """New values of the same structure (parameters, initial state, seed) reuse the compiled run."""
    run(oscillator_case())
    before = simulate_and_measure._cache_size()
    traj, _ = run(oscillator_case(3, oscillator={"zeta": 0.3, "omega_rad_per_s": 1.7}, initial={"x_m": -0.5}))
    assert simulate_and_measure._cache_size() == before
    assert int(traj.status) == STATUS_OK and traj.channels["x"][0] == -0.5


@pytest.mark.parametrize(
    ("metric", "lp"),
    [pytest.param("tension_tug_mean", 2.0, marks=pytest.mark.slow),
     pytest.param("psi1_amplitude", 3.0, marks=pytest.mark.slow)],
)  # a minute or more each: CI runs them with -m slow; test_tune's gradient check (through diffrax) is default
def test_grad_wrt_G1_matches_finite_differences(metric, lp):
    """d(metric)/dG1 by reverse mode through diffrax against central differences.

    Fixed-step Tsit5 (dt = 0.25 s), so both differentiate the same discrete map; h = 1e-4 G1,
    tolerance 1e-4 relative (truncation error of the central difference ~ h^2)."""
    c = case(COARSE, f"towline.length_over_L2={lp}")

    def f(G1):
        system = eqx.tree_at(lambda s: s.autopilot.G1, c.system, G1)
        traj = simulate(system, c.initial_state, t_end=80.0, save_dt=1.0, adaptive=False, dt0=0.25)
        return towing_metrics(traj.ts, traj.channels, 1.0)[metric]

    g = jax.jit(jax.grad(f))(jnp.asarray(5.0))
    h = 5e-4
    fj = jax.jit(f)
    fd = (fj(5.0 + h) - fj(5.0 - h)) / (2 * h)
    assert abs(float(fd)) > 0
    assert float(g) == pytest.approx(float(fd), rel=1e-4)


@pytest.mark.slow  # the fixed-step (test_fixed_step) and sweep-level (test_sweep) divergence checks run by default
def test_divergent_case_flagged_without_poisoning_the_batch():
    """An absurd propeller speed (30,000 rpm) drives the tow past 50 m/s: that case alone gets
    status 'diverged'; its neighbours equal runs made without it."""
    normal = [case(COARSE, **SHORT), case(COARSE, "towline.length_over_L2=1.0", **SHORT)]
    absurd = runaway_case(COARSE, **SHORT)
    traj, metrics = run_batch([normal[0], absurd, normal[1]])
    assert list(traj.status) == [STATUS_OK, STATUS_DIVERGED, STATUS_OK]
    alone, alone_metrics = run_batch(normal)
    for j, i in ((0, 0), (1, 2)):
        for k in metrics:
            np.testing.assert_allclose(metrics[k][i], alone_metrics[k][j], rtol=1e-7, err_msg=k)


def test_max_steps_reported_as_status():
    """An adaptive run that needs more steps than ``max_steps`` ends with that status, not an
    exception (adaptive Tsit5 at rtol 1e-10 over 20 s needs hundreds of steps; 10 are allowed)."""
    adaptive = {"solver": "tsit5", "adaptive": True}
    traj, _ = run(oscillator_case(simulation={**adaptive, "max_steps": 10}))
    assert int(traj.status) == STATUS_MAX_STEPS
    assert int(run(oscillator_case(simulation=adaptive))[0].status) == STATUS_OK  # with the default limit


@pytest.mark.slow
def test_fixed_and_adaptive_steps_agree():
    """Tsit5 at a constant 0.25 s against the adaptive default (rtol 1e-6): the 650 s default
    case's metrics agree to 1 % (the slewing limit cycle is reached by both)."""
    _, adaptive = run(case())
    _, fixed = run(case(adaptive=False, dt0=0.25))
    for k in ("u1_mean", "psi2_amplitude", "psi2_period", "tension_tug_mean"):
        assert fixed[k] == pytest.approx(adaptive[k], rel=0.01), k
