"""A system defined only in the tests (``oscillator_system``) runs through the public interface:
simulate on both paths against its analytic solution, zero-order-hold updates exactly at the
sample instants, the generic linearisation, the sweep CLI with seeds, in process and on Dask
(issue 10)."""

from __future__ import annotations

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import oscillator_system as osc
import pytest

from towjax import cli
from towjax.analysis import linear
from towjax.analysis.run import simulate_and_measure, simulate_and_measure_batch
from towjax.analysis.simulate import STATUS_OK, simulate
from towjax.core import registry
from towjax.sweep import read_cases


def _case(seed=0, **changes):
    cfg = {k: dict(v) for k, v in osc.DEFAULT_CONFIG.items()}
    for path, value in changes.items():
        section, key = path.split("__")
        cfg[section][key] = value
    return osc.build_case(cfg, seed)


@pytest.mark.parametrize("solver", ["rk4", "tsit5"])
def test_forced_oscillator_matches_its_analytic_solution(solver):
    """Time-dependent forcing on both paths: RK4 at 0.01 s (error ~ (omega dt)^4 / 120 ~ 1e-10
    per unit time) and Tsit5 at rtol = atol = 1e-10; tolerance 1e-7 absolute on x of order 1."""
    c = _case(seed=3, simulation__solver=solver)
    traj = simulate(c.system, c.initial_state, **c.options.kwargs())
    assert int(traj.status) == STATUS_OK
    phase = float(c.system.phase())
    exact = osc.forced_response(np.asarray(traj.ts), 1.0, 0.1, 0.5, 0.7, phase, 1.0, 0.0)
    np.testing.assert_allclose(np.asarray(traj.channels["x"]), exact, atol=1e-7)


@pytest.mark.parametrize("solver", ["rk4", "tsit5"])
def test_zero_order_hold_updates_exactly_at_the_sample_instants(solver):
    """x'' = u with u = -K x(t_k) held: the exact discrete map x_{k+1} = x_k + v_k T + u_k T^2 / 2,
    v_{k+1} = v_k + u_k T (both solvers integrate a quadratic exactly, so to rounding, 1e-10). The
    held command changes only at t_k = k T = 0, 0.5, 1.0, ...; the saved u at t_k is after the update."""
    T, K = 0.5, 0.8
    c = _case(oscillator__omega_rad_per_s=0.0, oscillator__zeta=0.0, oscillator__force_mps2=0.0,
              controller__gain_per_s2=K, controller__sample_period_s=T, simulation__solver=solver,
              simulation__save_dt_s=0.25)  # fmt: skip
    traj = simulate(c.system, c.initial_state, **c.options.kwargs())
    x, v = 1.0, 0.0
    expect_x, expect_u = [], []
    for _ in range(int(20.0 / T)):
        u = -K * x
        expect_x += [x, x + v * T / 2 + u * (T / 2) ** 2 / 2]
        expect_u += [u, u]
        x, v = x + v * T + u * T * T / 2, v + u * T
    expect_x.append(x)
    expect_u.append(-K * x)
    np.testing.assert_allclose(np.asarray(traj.channels["x"]), expect_x, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(np.asarray(traj.channels["u"]), expect_u, rtol=1e-10, atol=1e-10)


def test_batch_paths_agree_with_single_cases_and_seeds_draw_different_phases():
    """The fixed-step batch path vmaps a system that does not broadcast; each case equals its
    single run bitwise; seeds 1 and 2 draw different phases, the same seed the same run."""
    cases = [_case(seed=s) for s in (1, 2, 1)]
    systems = jax.tree.map(lambda *x: np.stack(x), *[c.system for c in cases])
    y0s = jax.tree.map(lambda *x: np.stack(x), *[c.initial_state for c in cases])
    traj, metrics = simulate_and_measure_batch(systems, y0s, 0.0, cases[0].options)
    for i, c in enumerate(cases):
        single, m = simulate_and_measure(c.system, c.initial_state, 0.0, c.options)
        np.testing.assert_array_equal(np.asarray(traj.channels["x"])[i], np.asarray(single.channels["x"]))
    x = np.asarray(traj.channels["x"])
    assert np.array_equal(x[0], x[2]) and not np.allclose(x[0], x[1])


def test_generic_linearisation_gives_the_oscillator_eigenvalues():
    """Jacobian at the declared equilibrium: eigenvalues -zeta omega +- i omega sqrt(1 - zeta^2)
    and the neutral held command (0, excluded); margin = -zeta omega (to 1e-12)."""
    c = _case(oscillator__omega_rad_per_s=2.0, oscillator__zeta=0.25)
    out = linear.linear_metrics(c.system)
    assert float(out["margin"]) == pytest.approx(-0.5, abs=1e-12)
    lam = np.sort_complex(np.asarray(out["eigenvalues"]))
    wd = 2.0 * math.sqrt(1 - 0.25**2)
    np.testing.assert_allclose(sorted(lam.imag), [-wd, 0.0, wd], atol=1e-12)


def test_sweep_cli_runs_the_test_system_with_seeds(tmp_path):
    """``towjax sweep`` on a sweep file naming the test system: columns from its tables, the
    seeds reach the physics (different phases, different amplitudes), and a rerun into a new
    directory gives bitwise the same table."""
    assert "test_oscillator" in registry.names()
    sweep = tmp_path / "osc.toml"
    sweep.write_text('system = "test_oscillator"\nseeds = [1, 2]\n[[axes]]\npath = "oscillator.zeta"\n'
                     'values = [0.05, 0.2]\n[analysis]\nkind = "simulate"\n')  # fmt: skip
    for out in ("a", "b"):
        assert cli.main(["sweep", str(sweep), "-o", str(tmp_path / out), "--quiet"]) == 0
    a, b = read_cases(tmp_path / "a"), read_cases(tmp_path / "b")
    assert len(a) == 4 and (a["status"] == "ok").all()
    assert {"x_amplitude_m", "x_mean_square_m2", "phase_rad", "oscillator_zeta"} <= set(a.columns)
    assert a.groupby("seed")["phase_rad"].nunique().eq(1).all() and a["phase_rad"].nunique() == 2
    assert a.equals(b)


# behind slow (37 s, a local cluster's start): the default run keeps test_sweep.py's cluster test
@pytest.mark.slow
def test_seeds_on_dask_workers_give_bitwise_the_in_process_results(tmp_path):
    """The same seeds on a local Dask cluster (other processes, which learn the test system from
    the module each chunk names): bitwise the in-process table; two seeds, two phases."""
    pytest.importorskip("dask.distributed")
    sweep = tmp_path / "osc.toml"
    sweep.write_text('system = "test_oscillator"\nseeds = [3, 4]\n[[axes]]\npath = "oscillator.zeta"\n'
                     'values = [0.05, 0.2]\n[analysis]\nkind = "simulate"\n[run]\nchunk_size = 2\n')  # fmt: skip
    assert cli.main(["sweep", str(sweep), "-o", str(tmp_path / "local"), "--quiet"]) == 0
    assert cli.main(["sweep", str(sweep), "-o", str(tmp_path / "dask"), "--workers", "2", "--quiet"]) == 0
    a, b = read_cases(tmp_path / "local"), read_cases(tmp_path / "dask")
    assert len(a) == 4 and (b["status"] == "ok").all() and b["phase_rad"].nunique() == 2
    assert a.equals(b)


def test_simulate_cli_runs_the_test_system_with_its_own_columns(tmp_path, capsys):
    """``towjax simulate`` on a scenario naming the test system: its channels as columns, its
    metrics table, a plot by the generic fallback, the seed into the physics; a bad key of its
    own schema is an error naming the path, with nothing written."""
    import pyarrow.parquet as pq

    scen = tmp_path / "osc.toml"
    scen.write_text('system = "test_oscillator"\n[simulation]\nt_end_s = 4.0\n')
    out, png = tmp_path / "run.parquet", tmp_path / "run.png"
    assert cli.main(["simulate", str(scen), "--seed", "5", "-o", str(out), "--plot", str(png), "--json"]) == 0
    table = pq.read_table(out)
    assert table.column_names == ["t_s", "x_m", "v_mps", "u_mps2"] and png.read_bytes()[:4] == b"\x89PNG"
    printed = json.loads(capsys.readouterr().out)
    case = _case(seed=5, simulation__t_end_s=4.0)
    traj, metrics = simulate_and_measure(case.system, case.initial_state, case.window_start, case.options)
    assert printed["x_amplitude_m"] == float(metrics["x_amplitude"])
    np.testing.assert_array_equal(table.column("x_m").to_numpy(), np.asarray(traj.channels["x"]))
    bad = tmp_path / "bad.toml"
    bad.write_text('system = "test_oscillator"\n[oscillator]\nzeta = "high"\n')
    assert cli.main(["simulate", str(bad), "-o", str(tmp_path / "bad.parquet")]) == cli.EXIT_USAGE
    assert "oscillator.zeta" in capsys.readouterr().err and not (tmp_path / "bad.parquet").exists()


def test_stability_sweep_of_the_test_system(tmp_path):
    sweep = tmp_path / "osc_st.toml"
    sweep.write_text('system = "test_oscillator"\n[[axes]]\npath = "oscillator.zeta"\nvalues = [0.1, 0.3]\n'
                     '[analysis]\nkind = "stability"\n')  # fmt: skip
    assert cli.main(["sweep", str(sweep), "-o", str(tmp_path / "st"), "--quiet"]) == 0
    df = read_cases(tmp_path / "st")
    np.testing.assert_allclose(df["margin_per_s"], [-0.1, -0.3], atol=1e-12)
    assert df["stable"].all()


def test_tune_sweep_of_the_test_system(tmp_path):
    """The generic tuner through the sweep CLI on a leaf of the test system (the sampled gain,
    objective: the system's registry entry): the tuned objective is the minimum of the run's
    history and below the initial one."""
    sweep = tmp_path / "osc_tune.toml"
    sweep.write_text('system = "test_oscillator"\n[base.controller]\nsample_period_s = 0.5\n'
                     '[base.simulation]\nt_end_s = 10.0\n'
                     '[analysis]\nkind = "tune"\nmax_iterations = 5\nlearning_rate = 0.3\n'
                     'parameters = {gain = {min = 0.0, max = 2.0, initial = 0.2}}\n')  # fmt: skip
    assert cli.main(["sweep", str(sweep), "-o", str(tmp_path / "tu"), "--quiet"]) == 0
    df = read_cases(tmp_path / "tu")
    assert (df["status"] == "ok").all()
    assert float(df["objective_tuned"].iloc[0]) < float(df["objective_initial"].iloc[0])
    assert float(df["gain_initial"].iloc[0]) == pytest.approx(0.2)
    assert 0.0 < float(df["gain_tuned"].iloc[0]) < 2.0


def test_a_non_finite_objective_is_not_reported_as_ok():
    """An objective that is NaN at a run that ended ok gives status "nan" (issue 16: references
    of 0 used to tune to an infinite objective reported ok)."""
    from towjax.analysis.simulate import STATUS_NAN
    from towjax.analysis.tune import leaf_objective

    c = _case()

    def nan_terms(system, traj, window_start, weights):
        return {"x": jnp.nan * traj.channels["x"][0]}

    J, status = leaf_objective(jnp.array([1.0]), c.system, c.initial_state, c.window_start, c.options, ("gain",),
                               nan_terms)  # fmt: skip
    assert np.isnan(float(J)) and int(status) == STATUS_NAN


def test_a_run_beyond_the_working_range_is_flagged_in_its_own_row_with_its_metrics(tmp_path):
    """Issue 24: a system's ``out_of_range`` test (the test system: |x| beyond 5 m) flags a finite
    run with the status ``out_of_range`` in its own row of the sweep, its metrics kept, while the
    case beside it stays ok; ``towjax sweep`` warns and exits 0 (the integration itself is fine)."""
    import trimmed_oscillator_system  # noqa: F401  (registers the test system)

    spec = tmp_path / "range.toml"
    spec.write_text('system = "test_trimmed_oscillator"\n[[axes]]\npath = "oscillator.force_mps2"\n'
                    'values = [0.3, 30.0]\n')  # fmt: skip
    assert cli.main(["sweep", str(spec), "-o", str(tmp_path / "out")]) == 0
    cases = read_cases(tmp_path / "out").sort_values("oscillator_force_mps2")
    assert cases["status"].tolist() == ["ok", "out_of_range"]
    x = cases["x_max_abs_m"].to_numpy()
    assert np.all(np.isfinite(x)) and x[0] < 5.0 < x[1]
