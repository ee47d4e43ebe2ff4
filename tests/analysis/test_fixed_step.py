"""The sweep engine's fast path: fixed-step RK4 over a batch with the case axis last, the
broadcasting right-hand side, its array helpers, and the engine's use of several CPU devices."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
import pytest
from conftest import case, run, run_batch, runaway_case, stack

from towjax.analysis.fixed_step import cases_last, simulate_fixed
from towjax.analysis.simulate import STATUS_DIVERGED, STATUS_NAN, STATUS_OK
from towjax.physics.numerics import prefix_sum, sincos, sincos_stored, solve_symmetric_tridiagonal
from towjax.sweep import read_cases
from towjax.systems import tug_towline_barge as ttb
from towjax.systems.tug_towline_barge.scenario import ScenarioError, build_case

RK4 = dict(solver="rk4", adaptive=False, dt0=0.1)
COARSE = "towline.nodes=8"


def perturbed(c, seed: int) -> ttb.TowState:
    """A generic state near the case's initial one (every angle and rate nonzero)."""
    rng = np.random.default_rng(seed)
    y = c.initial_state
    n = np.asarray(y.q).size
    return ttb.TowState(
        q=np.asarray(y.q) + 0.1 * rng.standard_normal(n),
        q_dot=np.asarray(y.q_dot) + 0.05 * rng.standard_normal(n),
        rudder_angle=np.asarray(0.1 * rng.standard_normal()),
    )


# ----------------------------------------------------------------------------------------
# array helpers
# ----------------------------------------------------------------------------------------


def test_prefix_sum_equals_cumsum_for_one_case_and_a_batch():
    x = np.random.default_rng(0).standard_normal((31, 5))
    np.testing.assert_allclose(prefix_sum(jnp.asarray(x)), np.cumsum(x, axis=0), rtol=1e-13, atol=1e-13)
    a, b = prefix_sum((jnp.asarray(x), jnp.asarray(2 * x)))  # a pytree, one loop
    np.testing.assert_allclose(b, 2 * np.cumsum(x, axis=0), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(prefix_sum(jnp.asarray(x[:, 0])), np.cumsum(x[:, 0]), rtol=1e-13, atol=1e-13)


def test_sincos_matches_numpy_to_one_ulp_with_exact_derivatives():
    """Against numpy's sin and cos: within 2.3e-16 absolute (one ulp of 1) over [-20, 20] rad and
    random angles up to 1e6 rad (the range-reduction's stated limit is 1.6e6)."""
    rng = np.random.default_rng(2)
    x = np.concatenate([np.linspace(-20.0, 20.0, 20001), rng.uniform(-1e6, 1e6, 20000), [0.0, np.pi / 4, -np.pi]])
    s, c = jax.jit(sincos)(x)
    assert np.max(np.abs(np.asarray(s) - np.sin(x))) <= 2.3e-16
    assert np.max(np.abs(np.asarray(c) - np.cos(x))) <= 2.3e-16
    np.testing.assert_allclose(jax.vmap(jax.grad(lambda a: sincos(a)[0]))(x[:50]), np.cos(x[:50]), rtol=1e-15)
    np.testing.assert_allclose(jax.vmap(jax.grad(lambda a: sincos(a)[1]))(x[:50]), -np.sin(x[:50]), atol=1e-15)


def test_tridiagonal_solver_against_a_dense_solve():
    rng = np.random.default_rng(1)
    n, B = 12, 4
    off = rng.standard_normal((n - 1, B))
    diag = 4.0 + rng.random((n, B))  # diagonally dominant, as the towline's matrix
    rhs = rng.standard_normal((n, B))
    x = np.asarray(solve_symmetric_tridiagonal(jnp.asarray(off), jnp.asarray(diag), jnp.asarray(rhs)))
    for b in range(B):
        A = np.diag(diag[:, b]) + np.diag(off[:, b], 1) + np.diag(off[:, b], -1)
        np.testing.assert_allclose(x[:, b], np.linalg.solve(A, rhs[:, b]), rtol=1e-12, atol=1e-12)


def test_stored_sincos_keeps_value_and_derivative():
    """The fusion barrier changes nothing but where XLA computes: values equal sincos, gradients
    (reverse mode through the custom JVP) equal the analytic ones, and it works under vmap."""
    a, b = jnp.linspace(0.1, 1.0, 7), jnp.full((7,), 2.0)
    ((s, c), (s2, c2)) = sincos_stored(a, b)
    for u, v in zip((s, c, s2, c2), (*sincos(a), *sincos(b)), strict=True):
        np.testing.assert_allclose(u, v, rtol=1e-15)

    def loss(f):
        return lambda a: jnp.sum(f(a)[0] ** 2 + f(a)[1])

    np.testing.assert_allclose(jax.grad(loss(lambda a: sincos_stored(a)[0]))(a), jax.grad(loss(sincos))(a), rtol=1e-13)
    vm = jax.vmap(lambda x: sincos_stored(x)[0][0])(a)  # under vmap too
    np.testing.assert_allclose(vm, np.sin(a), rtol=1e-15)


def test_accelerations_broadcast_over_a_case_last_batch():
    """Three different cases at three generic states, evaluated as one (n, 3) batch, equal the
    three single-case evaluations to rounding."""
    cases = [
        case("towline.length_over_L2=1.3"),
        case("towline.length_over_L2=2.1"),
        case("tow_points.barge_over_L2=0.4"),
    ]
    states = [perturbed(c, i) for i, c in enumerate(cases)]
    systems, _ = stack(cases)
    ys = jax.tree.map(lambda *x: np.stack(x), *states)
    qdd_b, T_b = ttb.accelerations(cases_last(systems), cases_last(ys))
    for i, (c, y) in enumerate(zip(cases, states, strict=True)):
        qdd, T = ttb.accelerations(c.system, y)
        np.testing.assert_allclose(np.asarray(qdd_b)[:, i], qdd, rtol=1e-11, atol=1e-11 * float(np.max(np.abs(qdd))))
        np.testing.assert_allclose(np.asarray(T_b)[:, i], T, rtol=1e-11, atol=1e-6)


# ----------------------------------------------------------------------------------------
# the integrator
# ----------------------------------------------------------------------------------------


def oscillator_case(**sections):
    """The test oscillator's default case (``tests/oscillator_system.py``) with ``sections`` merged
    in: an engine check with an exact answer, no ship compiled."""
    import oscillator_system as osc

    from towjax.core.tables import merge

    return osc.build_case(merge(osc.DEFAULT_CONFIG, sections), 0)


def test_rk4_converges_at_fourth_order():
    """The engine's fixed-step RK4 against the forced, damped oscillator's closed form (no
    controller): halving the step divides the error at t = 20 s by 2^4 = 16. Observed orders
    3.91, 3.96, 3.98; accepted 3.7 to 4.3 (dt = 0.2, 0.1, 0.05, 0.025 s with omega = 1 rad/s: asymptotic)."""
    import oscillator_system as osc

    c = oscillator_case()
    s = c.system
    phase = float(s.phase())
    exact = osc.forced_response(np.array([20.0]), 1.0, 0.1, 0.5, 0.7, phase, 1.0, 0.0)[0]

    def error(dt):
        traj = simulate_fixed(s, c.initial_state, t_end=20.0, save_dt=1.0, dt=dt)
        return abs(float(traj.channels["x"][-1]) - exact)

    errors = np.array([error(dt) for dt in (0.2, 0.1, 0.05, 0.025)])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all((orders > 3.7) & (orders < 4.3)), orders
    assert errors[-1] < 1e-7  # and the answer is the closed form


def test_rk4_stage_loop_is_the_textbook_step_with_one_traced_field():
    """``rk4_step`` runs its four stages as a scan (issue 32: one copy of the right-hand side in
    the program, not four): on a nonlinear pytree field with time dependence it equals the
    textbook unrolled step to round-off (relative 1e-14: the same stages, the weighted sum in
    another order), and the field is traced exactly once per step."""
    from towjax.analysis.fixed_step import rk4_step

    calls = []

    def field(t, y, p):
        calls.append(1)
        return {"a": -p * y["a"] * y["b"] + jnp.sin(t), "b": y["a"] ** 2 - 0.3 * y["b"]}

    def textbook(t, y, dt, p):
        def f(tau, z):
            return field(tau, z, p)

        def ax(z, k, h):
            return jax.tree.map(lambda u, v: u + h * v, z, k)

        k1 = f(t, y)
        k2 = f(t + dt / 2, ax(y, k1, dt / 2))
        k3 = f(t + dt / 2, ax(y, k2, dt / 2))
        k4 = f(t + dt, ax(y, k3, dt))
        return jax.tree.map(lambda u, a, b, c, d: u + dt / 6 * (a + 2 * b + 2 * c + d), y, k1, k2, k3, k4)

    y = {"a": jnp.array([0.7, -1.2]), "b": jnp.array([0.4, 2.0])}
    for dt in (0.01, 0.3):
        got = jax.jit(lambda y, dt=dt: rk4_step(field, 1.3, 0.4, y, dt))(y)
        want = textbook(0.4, y, dt, 1.3)
        for k in y:
            np.testing.assert_allclose(got[k], want[k], rtol=1e-14, atol=1e-15)
    calls.clear()
    jax.make_jaxpr(lambda y: rk4_step(field, 1.3, 0.4, y, 0.1))(y)
    assert len(calls) == 1


@pytest.mark.slow  # two 650 s solves (about 25 s); the fourth-order convergence test covers RK4 by default
def test_rk4_metrics_agree_with_adaptive_tsit5():
    """RK4 at 0.1 s against the adaptive default (rtol = atol = 1e-6) over 100 s of the default
    case: the metrics agree to 1e-4 relative (observed ~1e-5 at 650 s; the tension peak carries
    the line's fast mode, sampled at the saves)."""
    _, adaptive = run(case(t_end=100.0))
    _, fixed = run(case(t_end=100.0, **RK4))
    for k, v in adaptive.items():
        if np.isfinite(v):
            assert fixed[k] == pytest.approx(v, rel=1e-4, abs=1e-9), k


def test_case_last_batch_equals_single_runs_and_flags_a_divergent_case():
    """The batch path (case axis last) against single runs of the same solver; an absurd
    propeller speed (30,000 rpm) makes one case run away and only that case is flagged
    ('diverged' past 50 m/s, or 'nan' if the fixed step goes unstable first)."""
    opts = dict(t_end=30.0, **RK4)
    normal = [case(COARSE, **opts), case(COARSE, "towline.length_over_L2=1.0", **opts)]
    absurd = runaway_case(COARSE, **opts)
    traj, metrics = run_batch([normal[0], absurd, normal[1]])
    assert traj.status[0] == STATUS_OK and traj.status[2] == STATUS_OK
    assert traj.status[1] in (STATUS_DIVERGED, STATUS_NAN)
    for i, c in ((0, normal[0]), (2, normal[1])):
        single_traj, single = run(c)
        assert int(single_traj.status) == STATUS_OK
        for k, v in single.items():
            np.testing.assert_allclose(metrics[k][i], v, rtol=1e-10, err_msg=k)
        np.testing.assert_allclose(traj.channels["psi2"][i], single_traj.channels["psi2"], rtol=1e-10, atol=1e-12)


def test_a_step_above_the_stability_limit_is_flagged():
    """RK4's stability limit on an oscillator is dt omega < 2.785: at omega = 10 rad/s, dt = 0.5 s
    (dt omega = 5) the run blows up and the status says so instead of returning numbers; at
    dt = 0.25 s (2.5, inside the limit) it stays ok."""
    blown = oscillator_case(oscillator={"omega_rad_per_s": 10.0}, simulation={"t_end_s": 200.0, "dt0_s": 0.5,
                                                                               "adaptive": False})  # fmt: skip
    traj, _ = run(blown)
    assert int(traj.status) in (STATUS_NAN, STATUS_DIVERGED)
    fine = oscillator_case(oscillator={"omega_rad_per_s": 10.0}, simulation={"t_end_s": 200.0, "dt0_s": 0.25,
                                                                              "adaptive": False})  # fmt: skip
    traj, _ = run(fine)
    assert int(traj.status) == STATUS_OK


def test_fixed_step_must_divide_the_save_interval():
    with pytest.raises(ScenarioError) as err:
        build_case(overrides=["simulation.solver=rk4", "simulation.dt0_s=0.3"])
    assert any(path == "simulation.dt0_s" and "0.3" in msg for path, msg in err.value.errors)
    with pytest.raises(ScenarioError) as err:
        build_case(overrides=["simulation.solver=rk5"])
    assert any(path == "simulation.solver" and "rk4" in msg for path, msg in err.value.errors)


# ----------------------------------------------------------------------------------------
# the engine on several CPU devices
# ----------------------------------------------------------------------------------------

SWEEP = """
name = "devices"
[base]
towline.nodes = 8
simulation.t_end_s = 30.0
simulation.dt0_s = 0.1
[[axes]]
path = "towline.length_over_L2"
values = [1.0, 2.0, 3.0]
[[axes]]
path = "simulation.solver"
values = ["rk4", "tsit5"]
[run]
chunk_size = 3
"""


@pytest.mark.slow  # two CLI sweeps in subprocesses (about 2.5 min on 2 cores); CI runs it with -m slow
def test_sweep_split_over_two_cpu_devices_equals_one_device(tmp_path: Path):
    """The CLI gives XLA one device per core and the engine splits each chunk over them (a chunk
    of 3 is padded to 4), for the fixed-step and the vmapped diffrax paths; the results equal a
    one-device run of the same sweep (this process has one device) to rounding."""
    from towjax.sweep import parse, run_sweep

    spec = tmp_path / "devices.toml"
    spec.write_text(SWEEP)
    run_sweep(parse(SWEEP), tmp_path / "out1", progress=False)
    env = dict(os.environ, TOWJAX_CPU_DEVICES="2")
    env.pop("XLA_FLAGS", None)
    proc = subprocess.run([sys.executable, "-m", "towjax.cli", "sweep", str(spec), "-o", str(tmp_path / "out2"),
                           "--quiet"], env=env, capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((tmp_path / "out2" / "summary.json").read_text())
    assert summary["backend"] == "in-process (each chunk split over 2 CPU devices)"  # it really split
    frames = {n: read_cases(tmp_path / f"out{n}").sort_values("case_id").reset_index(drop=True) for n in (1, 2)}
    assert (frames[2]["status"] == "ok").all() and len(frames[2]) == 6
    for col in ("psi2_amplitude_deg", "u1_mean_mps", "tension_tug_peak_kN", "Y2_amplitude_m"):
        np.testing.assert_allclose(frames[2][col], frames[1][col], rtol=1e-10, err_msg=col)


def test_cpu_devices_left_alone_once_jax_has_started(monkeypatch: pytest.MonkeyPatch):
    from towjax.devices import use_cpu_devices

    jnp.zeros(1).block_until_ready()  # the backend is running in this process
    monkeypatch.setenv("TOWJAX_CPU_DEVICES", "2")
    assert use_cpu_devices() == 1
    assert len(jax.devices()) == 1


def _tuner_loss():
    from towjax.analysis import tune
    from towjax.systems.tug_towline_barge import tune as towing

    c = case(COARSE, t_end=30.0, **RK4)
    bounds, weights = towing.GainBounds(), towing.ObjectiveWeights()
    assert tune.gradient_mode(tune.TuneOptions(), c.options) == "forward"

    def loss(t):
        return towing._loss_theta(t, c.system, c.initial_state, c.window_start, c.options, weights, bounds)

    return loss, towing.theta_from_gains(4.0, 8.0, bounds)


@pytest.mark.slow  # finite differences of the tuner's loss; the forward/reverse agreement is checked too (slow)
def test_tuner_forward_mode_gradient_matches_finite_differences():
    """The tuner differentiates fixed-step runs in forward mode (two tangents): against a
    central difference in theta_1 (h = 1e-4, truncation ~1e-8 relative) to 1e-5."""
    from towjax.analysis import tune

    loss, theta = _tuner_loss()
    (J, status), g = tune.value_and_gradient(loss, theta, "forward")
    assert int(status) == STATUS_OK and np.isfinite(float(J))
    h = jnp.array([1e-4, 0.0])
    fd = (loss(theta + h)[0] - loss(theta - h)[0]) / 2e-4
    assert float(g[0]) == pytest.approx(float(fd), rel=1e-5)
    with pytest.raises(ValueError, match="tune.gradient"):
        tune.gradient_mode(tune.TuneOptions(gradient="sideways"), case(COARSE, **RK4).options)


@pytest.mark.slow
def test_tuner_forward_mode_gradient_equals_reverse_mode():
    """Reverse mode through the fixed-step loop (jax.checkpoint per save interval) gives the
    forward-mode gradient to rounding (the same program, 1e-9 relative)."""
    from towjax.analysis import tune

    loss, theta = _tuner_loss()
    (J_f, _), g_f = tune.value_and_gradient(loss, theta, "forward")
    (J_r, _), g_r = tune.value_and_gradient(loss, theta, "reverse")
    assert float(J_f) == pytest.approx(float(J_r), rel=1e-12)
    np.testing.assert_allclose(g_f, g_r, rtol=1e-9)


def _blow_up_sweep(name: str, t_end: float) -> str:
    """A sweep file of two cases whose fixed step (1 s, far above the 30-node line's limit) blows up."""
    return f"""
name = "{name}"
[base]
simulation.t_end_s = {t_end}
simulation.solver = "rk4"
simulation.dt0_s = 1.0
[[axes]]
path = "towline.length_over_L2"
values = [1.5, 2.5]
[run]
chunk_size = 2
"""


@pytest.mark.slow  # a fixed-step and an adaptive compile of the sweep path (about 1 min); CI runs it
def test_sweep_reruns_blown_up_fixed_step_cases_adaptively(tmp_path: Path):
    """A fixed step far above the line's stability limit (1 s at N = 30) blows every case up; the
    engine runs each again with the adaptive solver (tsit5), flags it in ``adaptive_rerun``, and
    its metrics are those of a tsit5 run of the same case."""
    from towjax.sweep import parse, run_sweep

    summary = run_sweep(parse(_blow_up_sweep("rerun", 30.0)), tmp_path / "out", progress=False)
    assert summary.status_counts == {"ok": 2}
    df = read_cases(tmp_path / "out").sort_values("towline_length_over_L2")
    assert df["adaptive_rerun"].tolist() == [True, True]
    _, ref = run(case("towline.length_over_L2=2.5", t_end=30.0))
    assert df["psi2_amplitude_deg"].iloc[1] == pytest.approx(np.degrees(ref["psi2_amplitude"]), rel=1e-12)


@pytest.mark.slow  # two sweeps in fresh processes, an adaptive compile exported then loaded (about 1 min)
def test_rerun_program_comes_from_the_compilation_cache(tmp_path: Path):
    """With the command's compilation cache on, the adaptive rerun's program is exported there
    (issue 32: a later sweep neither traces nor lowers diffrax's loop again) and the second
    ``towjax sweep``, a fresh process that loads it, gives the same results bit for bit."""
    sweep = tmp_path / "rerun.toml"
    sweep.write_text(_blow_up_sweep("rerun_cached", 20.0))
    env = {**os.environ, "TOWJAX_COMPILATION_CACHE": str(tmp_path / "cache")}
    env.pop("EQX_ON_ERROR", None)
    frames = []
    for k in range(2):
        cmd = [sys.executable, "-m", "towjax.cli", "sweep", str(sweep), "-o", str(tmp_path / f"out{k}"), "--quiet"]
        subprocess.run(cmd, check=True, env=env, capture_output=True)
        frames.append(read_cases(tmp_path / f"out{k}").sort_values("towline_length_over_L2").reset_index(drop=True))
        programs = Path(env["TOWJAX_COMPILATION_CACHE"]) / "programs"
        assert len(sorted(programs.glob("*.jaxexport"))) == 2  # the chunk's fixed-step program and the rerun's
    assert frames[0]["adaptive_rerun"].tolist() == [True, True]
    metric_columns = [c for c in frames[0].columns if c.endswith(("_deg", "_m", "_kN", "_s", "_mps"))]
    pd.testing.assert_frame_equal(frames[0][metric_columns], frames[1][metric_columns], check_exact=True)
