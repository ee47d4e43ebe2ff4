"""Gain tuning by gradients through the simulation (issue: tuning)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import case, stack

from towjax.analysis import tune as T
from towjax.analysis.run import simulate_and_measure
from towjax.analysis.simulate import STATUS_DIVERGED, STATUS_NAN, STATUS_OK

# Shortened default case (10 nodes, 150 s, fixed 0.25 s steps): the tuning machinery is the
# subject here; the full 650 s case runs in the slow test and in sweeps/tune_gain_study.toml.
FAST = ("towline.nodes=10",)
OPTS = {"t_end": 150.0, "adaptive": False, "dt0": 0.25}
TUNE = T.TuneOptions(max_iterations=6)  # one setting for every test: one compilation per batch size


def fast_case(*overrides):
    return case(*FAST, *overrides, **OPTS)


def fast_rk4_case(*overrides):
    """``fast_case`` on the fixed-step RK4 path, whose tuner takes forward-mode gradients (its
    compile is about half of reverse mode's through diffrax, which ``fast_case`` keeps testing)."""
    return case(*FAST, *overrides, **dict(OPTS, solver="rk4"))


_OPTIONS = fast_case().options  # the static simulation options shared by every fast case


@jax.jit
def _J(G1, G2, system, y0):
    return T.objective(G1, G2, system, y0, 1.0, _OPTIONS)[0]


_GRAD = jax.jit(jax.grad(_J, argnums=(0, 1)))


@pytest.mark.parametrize(("G1", "G2", "lp"), [(5.0, 10.0, 2.0), (2.0, 8.0, 3.0)])
def test_objective_gradient_matches_central_differences(G1, G2, lp):
    """dJ/dG1 and dJ/dG2 through diffrax (fixed steps, so both differentiate one discrete
    map) against central differences with h = 1e-4 relative; tolerance 1e-4 relative."""
    c = fast_case(f"towline.length_over_L2={lp}")
    g = _GRAD(jnp.asarray(G1), jnp.asarray(G2), c.system, c.initial_state)
    for k, (x, h) in enumerate(((G1, 1e-4 * G1), (G2, 1e-4 * G2))):
        args_p = [G1, G2]
        args_m = [G1, G2]
        args_p[k] = x + h
        args_m[k] = x - h
        fd = (float(_J(*args_p, c.system, c.initial_state)) - float(_J(*args_m, c.system, c.initial_state))) / (2 * h)
        assert abs(fd) > 1e-6
        assert float(g[k]) == pytest.approx(fd, rel=1e-4), k


def test_tuning_lowers_objective_confirmed_by_forward_run():
    c = fast_rk4_case()
    s, y = stack([c])
    r = T.tune_per_case(s, y, c.window_start, c.options, np.array([5.0]), np.array([10.0]),
                        options=TUNE)  # fmt: skip
    J0, Jb = float(r.objective_initial[0]), float(r.objective_best[0])
    assert Jb < 0.99 * J0
    # independent forward run with the tuned gains, through the plain simulate-and-measure path
    tuned = T.with_gains(c.system, r.G1[0], r.G2[0])
    traj, _ = simulate_and_measure(tuned, c.initial_state, c.window_start, c.options)
    assert int(traj.status) == STATUS_OK
    J_check = sum(float(v) for v in T.objective_terms(c.system, traj, c.window_start, T.ObjectiveWeights()).values())
    assert J_check == pytest.approx(Jb, rel=1e-9)
    baseline, _ = simulate_and_measure(c.system, c.initial_state, c.window_start, c.options)
    J_paper = sum(
        float(v) for v in T.objective_terms(c.system, baseline, c.window_start, T.ObjectiveWeights()).values()
    )
    assert J_paper == pytest.approx(J0, rel=1e-9)
    assert np.all(np.isfinite(np.asarray(r.history)))


def test_per_case_batch_equals_tuning_each_alone():
    cases = [fast_rk4_case("towline.length_over_L2=1.5"), fast_rk4_case("tow_points.barge_over_L2=0.3")]
    s, y = stack(cases)
    opts = TUNE
    batch = T.tune_per_case(s, y, cases[0].window_start, cases[0].options, np.array([5.0, 3.0]), np.array([10.0, 6.0]),
                            options=opts)  # fmt: skip
    for i, (c, g1, g2) in enumerate(zip(cases, (5.0, 3.0), (10.0, 6.0), strict=True)):
        si, yi = stack([c])
        alone = T.tune_per_case(si, yi, c.window_start, c.options, np.array([g1]), np.array([g2]), options=opts)
        np.testing.assert_allclose(batch.G1[i], alone.G1[0], rtol=1e-9)
        np.testing.assert_allclose(batch.G2[i], alone.G2[0], rtol=1e-9)
        np.testing.assert_allclose(batch.history[i], alone.history[0], rtol=1e-9)
    assert abs(float(batch.G1[0] - batch.G1[1])) > 1e-3  # the two cases went their own ways


def test_divergent_case_reported_and_others_unaffected():
    good = fast_rk4_case()
    bad = fast_rk4_case("propeller.rpm=30000", "propeller.pitch_factor=0.45")
    s, y = stack([good, bad])
    opts = TUNE
    r = T.tune_per_case(s, y, good.window_start, good.options, np.array([5.0, 5.0]), np.array([10.0, 10.0]),
                        options=opts)  # fmt: skip
    # fixed steps blow up to NaN ("nan"); adaptive ones would exceed 50 m/s first ("diverged")
    assert int(r.status[0]) == STATUS_OK and int(r.status[1]) in (STATUS_NAN, STATUS_DIVERGED)
    assert int(r.n_nonfinite[1]) == TUNE.max_iterations and int(r.n_nonfinite[0]) == 0
    assert np.isnan(float(r.objective_best[1]))
    s1, y1 = stack([good])
    alone = T.tune_per_case(s1, y1, good.window_start, good.options, np.array([5.0]), np.array([10.0]), options=opts)
    np.testing.assert_allclose(r.G1[0], alone.G1[0], rtol=1e-9)
    # the diverging case kept its initial gains instead of NaN ones
    assert float(r.G1[1]) == pytest.approx(5.0, rel=1e-6)


@pytest.mark.slow
def test_robust_tuning_improves_mean_over_lengths():
    cases = [fast_case(f"towline.length_over_L2={lp}") for lp in (1.5, 2.5)]
    s, y = stack(cases)
    r = T.tune_robust(s, y, cases[0].window_start, cases[0].options, 5.0, 10.0, options=TUNE)
    assert float(r.objective_best) < float(r.objective_initial)
    assert r.status.shape == (2,)
    assert int(r.n_simulations) <= 2 * (TUNE.max_iterations + 1)


def test_gain_parametrisation_keeps_range():
    b = T.GainBounds()
    for theta in (jnp.array([-50.0, 50.0]), jnp.array([50.0, -50.0]), jnp.array([0.3, -0.2])):
        G1, G2 = T.gains_from_theta(theta, b)
        assert b.G1_min <= float(G1) <= b.G1_max and b.G2_min <= float(G2) <= b.G2_max
    np.testing.assert_allclose(T.gains_from_theta(T.theta_from_gains(5.0, 10.0, b), b), (5.0, 10.0), rtol=1e-9)


TUNE_SPEC = """
name = "tune_cli"
[base]
towline.nodes = 6
simulation.t_end_s = 30.0
simulation.solver = "rk4"
simulation.dt0_s = 0.1
[[axes]]
path = "towline.length_over_L2"
values = [1.5, 2.5]
[analysis]
kind = "tune"
mode = "robust"
max_iterations = 2
"""


def test_tune_cli_writes_gains_history_and_plot(tmp_path, capsys):
    import pandas as pd

    from towjax.cli import main

    spec = tmp_path / "tune.toml"
    spec.write_text(TUNE_SPEC)
    out = tmp_path / "tuned"
    assert main(["tune", str(spec), "-o", str(out)]) == 0
    tuned = pd.read_parquet(out / "tuned.parquet")  # robust: one gain pair for both cases
    assert len(tuned) == 1 and int(tuned["cases"][0]) == 2 and '"ok": 2' in tuned["status_counts"][0]
    assert float(tuned["objective_tuned"][0]) <= float(tuned["objective_initial"][0])
    history = pd.read_parquet(out / "history.parquet")
    assert list(history.columns) == ["case_id", "iteration", "objective"] and len(history) == 2
    assert (out / "history.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a sweep file whose analysis is not "tune" is refused, and nothing is written
    bad = tmp_path / "bad.toml"
    bad.write_text(TUNE_SPEC.replace('kind = "tune"\nmode = "robust"\nmax_iterations = 2', 'kind = "simulate"'))
    assert main(["tune", str(bad), "-o", str(tmp_path / "nothing")]) == 2
    assert not (tmp_path / "nothing").exists()
    assert "analysis.kind" in capsys.readouterr().err
