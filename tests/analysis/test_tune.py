"""Gain tuning by gradients through the simulation (issue: tuning)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import case, runaway_case, stack

from towjax.analysis import tune as T
from towjax.analysis.run import simulate_and_measure
from towjax.analysis.simulate import STATUS_DIVERGED, STATUS_NAN, STATUS_OK
from towjax.systems.tug_towline_barge import tune as TT

# Shortened default case (10 nodes, 150 s, fixed 0.25 s steps): the tuning machinery is the
# subject here; the full 650 s case runs in the slow test and in sweeps/tune_gain_study.toml.
FAST = ("towline.nodes=10",)
OPTS = {"t_end": 150.0, "adaptive": False, "dt0": 0.25}
TUNE = T.TuneOptions(max_iterations=6)  # one setting for every test: one compilation per batch size


def gain1(r: T.TuneResult):
    """The tuned autopilot gain G1 [-] of each case (``TuneResult.value``)."""
    return r.value("autopilot.G1")


def gain2(r: T.TuneResult):
    """The tuned autopilot gain G2 [s] of each case."""
    return r.value("autopilot.G2")


def fast_case(*overrides):
    return case(*FAST, *overrides, **OPTS)


def fast_rk4_case(*overrides):
    """``fast_case`` on the fixed-step RK4 path, whose tuner takes forward-mode gradients (its
    compile is about half of reverse mode's through diffrax, which ``fast_case`` keeps testing)."""
    return case(*FAST, *overrides, **dict(OPTS, solver="rk4"))


_OPTIONS = fast_case().options  # the static simulation options shared by every fast case


@jax.jit
def _J(G1, G2, system, y0):
    return TT.objective(G1, G2, system, y0, 1.0, _OPTIONS)[0]


_GRAD = jax.jit(jax.grad(_J, argnums=(0, 1)))


@pytest.mark.slow  # a reverse-mode compile through diffrax (1.5 min); by default the towfish PID gains' and the
# elastic line's gradients are checked against finite differences
# (tests/systems/towfish_two_stage/test_towfish.py, tests/physics/test_towline_elastic.py)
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


@pytest.mark.slow  # a tuning loop, ~45 s (the generic tuner: test oscillator); the default run nears 10 min
def test_tuning_lowers_objective_confirmed_by_forward_run():
    c = fast_rk4_case()
    s, y = stack([c])
    r = TT.tune_per_case(s, y, c.window_start, c.options, np.array([5.0]), np.array([10.0]),
                        options=TUNE)  # fmt: skip
    J0, Jb = float(r.objective_initial[0]), float(r.objective_best[0])
    assert Jb < 0.99 * J0
    # independent forward run with the tuned gains, through the plain simulate-and-measure path
    tuned = TT.with_gains(c.system, gain1(r)[0], gain2(r)[0])
    traj, _ = simulate_and_measure(tuned, c.initial_state, c.window_start, c.options)
    assert int(traj.status) == STATUS_OK
    J_check = sum(float(v) for v in TT.objective_terms(c.system, traj, c.window_start, TT.ObjectiveWeights()).values())
    assert J_check == pytest.approx(Jb, rel=1e-9)
    baseline, _ = simulate_and_measure(c.system, c.initial_state, c.window_start, c.options)
    J_paper = sum(
        float(v) for v in TT.objective_terms(c.system, baseline, c.window_start, TT.ObjectiveWeights()).values()
    )
    assert J_paper == pytest.approx(J0, rel=1e-9)
    assert np.all(np.isfinite(np.asarray(r.history)))


@pytest.mark.slow  # three tuning runs; the honest-best and regression tests cover the per-case path by default
def test_per_case_batch_equals_tuning_each_alone():
    cases = [fast_rk4_case("towline.length_over_L2=1.5"), fast_rk4_case("tow_points.barge_over_L2=0.3")]
    s, y = stack(cases)
    opts = TUNE
    batch = TT.tune_per_case(s, y, cases[0].window_start, cases[0].options, np.array([5.0, 3.0]), np.array([10.0, 6.0]),
                            options=opts)  # fmt: skip
    for i, (c, g1, g2) in enumerate(zip(cases, (5.0, 3.0), (10.0, 6.0), strict=True)):
        si, yi = stack([c])
        alone = TT.tune_per_case(si, yi, c.window_start, c.options, np.array([g1]), np.array([g2]), options=opts)
        np.testing.assert_allclose(gain1(batch)[i], gain1(alone)[0], rtol=1e-9)
        np.testing.assert_allclose(gain2(batch)[i], gain2(alone)[0], rtol=1e-9)
        np.testing.assert_allclose(batch.history[i], alone.history[0], rtol=1e-9)
    assert abs(float(gain1(batch)[0] - gain1(batch)[1])) > 1e-3  # the two cases went their own ways


@pytest.mark.slow  # a batch-of-two tuner compilation (about 1 min); CI runs it with -m slow
def test_divergent_case_reported_and_others_unaffected():
    good = fast_rk4_case()
    bad = runaway_case(*FAST, **dict(OPTS, solver="rk4"))
    s, y = stack([good, bad])
    opts = TUNE
    r = TT.tune_per_case(s, y, good.window_start, good.options, np.array([5.0, 5.0]), np.array([10.0, 10.0]),
                        options=opts)  # fmt: skip
    # fixed steps blow up to NaN ("nan"); adaptive ones would exceed 50 m/s first ("diverged")
    assert int(r.status[0]) == STATUS_OK and int(r.status[1]) in (STATUS_NAN, STATUS_DIVERGED)
    assert int(r.n_nonfinite[1]) == TUNE.max_iterations and int(r.n_nonfinite[0]) == 0
    assert np.isnan(float(r.objective_best[1]))
    s1, y1 = stack([good])
    alone = TT.tune_per_case(s1, y1, good.window_start, good.options, np.array([5.0]), np.array([10.0]), options=opts)
    np.testing.assert_allclose(gain1(r)[0], gain1(alone)[0], rtol=1e-9)
    # the diverging case kept its initial gains instead of NaN ones
    assert float(gain1(r)[1]) == pytest.approx(5.0, rel=1e-6)


@pytest.mark.slow
def test_robust_tuning_improves_mean_over_lengths():
    cases = [fast_case(f"towline.length_over_L2={lp}") for lp in (1.5, 2.5)]
    s, y = stack(cases)
    r = TT.tune_robust(s, y, cases[0].window_start, cases[0].options, 5.0, 10.0, options=TUNE)
    assert float(r.objective_best) < float(r.objective_initial)
    assert r.status.shape == (2,)
    assert int(r.n_simulations) <= 2 * (TUNE.max_iterations + 1)


def test_gain_parametrisation_keeps_range():
    b = TT.GainBounds()
    for theta in (jnp.array([-50.0, 50.0]), jnp.array([50.0, -50.0]), jnp.array([0.3, -0.2])):
        G1, G2 = TT.gains_from_theta(theta, b)
        assert b.G1_min <= float(G1) <= b.G1_max and b.G2_min <= float(G2) <= b.G2_max
    np.testing.assert_allclose(TT.gains_from_theta(TT.theta_from_gains(5.0, 10.0, b), b), (5.0, 10.0), rtol=1e-9)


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


@pytest.mark.slow  # a CLI tuning run (1 min); tune_run through the engine runs by default (test_engine_commands)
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


# -- issue 10: an honest tuner (best = best evaluated, counts = simulations run) -------------------
EARLY = T.TuneOptions(max_iterations=6, patience=2, rtol=0.5)  # stops after 3 iterations: 50 % per step needed


def _assert_honest(r, i, options):
    """The reported best is the best point evaluated and the counts are the simulations run."""
    h = np.asarray(r.history[i])
    n = int(r.n_iterations[i])
    assert h.shape == (options.max_iterations,)
    assert np.all(np.isnan(h[n:]))  # NaN after the stop
    assert int(r.n_simulations[i]) == n  # one simulation (with its gradient) per iteration, nothing else
    finite = h[np.isfinite(h)]
    assert float(r.objective_best[i]) == float(np.min(finite))  # the best of the history, exactly
    assert float(r.objective_initial[i]) == float(h[0])


@pytest.mark.slow  # its own tuner compilation (about 2 min); the default honest-best checks cover the bookkeeping
def test_tuner_stops_early_and_reports_the_best_point_it_evaluated():
    """patience 2 with rtol 0.5: the tuner must stop after 3 iterations (the old scan kept
    simulating to max_iterations and counted only some), report the minimum of its history as
    the best, at gains whose fresh forward evaluation gives that objective to 1e-12."""
    cases = [fast_rk4_case(), fast_rk4_case("towline.length_over_L2=1.5")]
    s, y = stack(cases)
    c = cases[0]
    r = TT.tune_per_case(s, y, c.window_start, c.options, np.array([5.0, 3.0]), np.array([10.0, 6.0]), options=EARLY)
    for i, ci in enumerate(cases):
        assert int(r.n_iterations[i]) == 3
        _assert_honest(r, i, EARLY)
        J = float(TT.evaluate(gain1(r)[i], gain2(r)[i], ci.system, ci.initial_state, ci.window_start, ci.options))
        assert J == pytest.approx(float(r.objective_best[i]), rel=1e-12)
        np.testing.assert_allclose(r.parameters[i], [gain1(r)[i], gain2(r)[i]], rtol=0)
        np.testing.assert_allclose(r.parameters_initial[i], [(5.0, 10.0), (3.0, 6.0)][i], rtol=0)
    assert r.paths == TT.GAIN_PATHS


@pytest.mark.slow  # shares the batch-of-two tuner of the test above
def test_divergent_case_counts_every_simulation_it_ran():
    good = fast_rk4_case()
    bad = runaway_case(*FAST, **dict(OPTS, solver="rk4"))
    s, y = stack([good, bad])
    r = TT.tune_per_case(s, y, good.window_start, good.options, np.array([5.0, 5.0]), np.array([10.0, 10.0]),
                        options=TUNE)  # fmt: skip
    _assert_honest(r, 0, TUNE)
    # the diverging case: every iteration was tried (and failed), each one a simulation
    assert int(r.n_simulations[1]) == int(r.n_iterations[1]) == TUNE.max_iterations
    assert np.all(np.isnan(np.asarray(r.history[1])))
    # the good case's reported J is its evaluation at the reported gains
    J = float(TT.evaluate(gain1(r)[0], gain2(r)[0], good.system, good.initial_state, good.window_start, good.options))
    assert J == pytest.approx(float(r.objective_best[0]), rel=1e-12)


# -- issue 10: generic tuning of selected leaves with bounds and a pluggable objective -----------
def _heading_only(system, traj, window_start, weights):
    """A custom objective: the tug's heading mean square alone [rad^2 / (1 deg)^2]."""
    terms = TT.objective_terms(system, traj, window_start, weights)
    return {"psi1": terms["psi1"]}


@pytest.mark.slow  # about 2 min; the generic leaf tuner runs by default on the test system (test_system_interface)
def test_generic_leaf_tuning_with_custom_objective_and_prepare():
    c = fast_rk4_case()
    s, y = stack([c])
    paths = ("autopilot.G2",)
    lower, upper = np.array([1.0]), np.array([40.0])
    r = T.tune_leaves_per_case(s, y, c.window_start, c.options, paths, np.array([[10.0]]), lower, upper,
                               objective_terms=_heading_only, prepare=TT.engage_autopilot, options=EARLY)  # fmt: skip
    assert r.parameters.shape == (1, 1) and r.paths == paths
    assert np.isnan(float(gain1(r)[0])) and float(gain2(r)[0]) == float(r.parameters[0, 0])
    assert 1.0 <= float(r.parameters[0, 0]) <= 40.0 and float(r.parameters[0, 0]) != 10.0
    _assert_honest(r, 0, EARLY)
    J = float(T.evaluate_leaves(r.parameters[0], c.system, c.initial_state, c.window_start, c.options, paths,
                                _heading_only, TT.engage_autopilot))  # fmt: skip
    assert J == pytest.approx(float(r.objective_best[0]), rel=1e-12)
    # the custom objective is the psi1 term of the towing one at the same gains
    G1 = float(c.system.autopilot.G1)
    full = TT.objective_terms(c.system, simulate_and_measure(TT.with_gains(c.system, G1, float(r.parameters[0, 0])),
                             c.initial_state, c.window_start, c.options)[0], c.window_start)  # fmt: skip
    assert float(full["psi1"]) == pytest.approx(J, rel=1e-9)


def test_leaf_paths_and_values():
    c = fast_case()
    sys2 = T.with_leaves(c.system, ("autopilot.G1", "towline.length"), (7.0, 123.0))
    assert float(T.get_leaf(sys2, "autopilot.G1")) == 7.0 and float(sys2.towline.length) == 123.0
    assert float(sys2.autopilot.G2) == float(c.system.autopilot.G2)
    assert T.check_leaf_paths(c.system, ("autopilot.G1", "towline.length")) == []
    errors = dict(T.check_leaf_paths(c.system, ("autopilot.G9", "autopilot", "hydrodynamics", "autopilot.G1",
                                                "autopilot.G1", "1bad")))  # fmt: skip
    assert set(errors) == {"autopilot.G9", "autopilot", "hydrodynamics", "autopilot.G1", "1bad"}
    assert "G9" in errors["autopilot.G9"] and "twice" in errors["autopilot.G1"]
    s, _ = stack([c])
    assert T.check_leaf_paths(s, ("autopilot.G1",), batch_ndim=1) == []
    lo, hi = np.array([0.0, 1.0]), np.array([1.0, 2.0])
    assert T.params_from_theta(T.theta_from_params(np.array([0.25, 1.5]), lo, hi), lo, hi).tolist() == \
        pytest.approx([0.25, 1.5], rel=1e-12)  # fmt: skip


def test_leaf_bounds_rejected_before_compiling():
    paths = ("autopilot.G1", "autopilot.G2")
    assert T.check_leaf_bounds(paths, [0.05, 0.0], [30.0, 60.0], [[5.0, 10.0]]) == []
    assert dict(T.check_leaf_bounds(paths, [1.0, 0.0], [1.0, np.inf], [5.0, 10.0])).keys() == set(paths)
    assert "initial" in dict(T.check_leaf_bounds(paths, [0.05, 0.0], [30.0, 60.0], [50.0, 10.0]))["autopilot.G1"]
    c = fast_case()
    s, y = stack([c])
    with pytest.raises(ValueError, match="autopilot.G1"):
        T.tune_leaves_per_case(s, y, 1.0, c.options, paths, np.array([[5.0, 10.0]]), [30.0, 0.0], [0.05, 60.0])
    with pytest.raises(ValueError, match="autopilot.G2"):
        TT.tune_per_case(s, y, 1.0, c.options, np.array([5.0]), np.array([70.0]))
    with pytest.raises(ValueError, match="finite"):
        TT.tune_robust(s, y, 1.0, c.options, 5.0, 10.0, bounds=TT.GainBounds(G2_max=np.nan))


def test_tune_settings_checked_with_key_paths():
    from towjax.core import registry
    from towjax.sweep.analysis_tune import check_settings, parameter_spec

    tug = registry.get("tug_towline_barge")

    good = {"parameters": {"autopilot.G1": {"min": 0.05, "max": 30.0, "initial": 5.0},
                           "autopilot.G2": {"min": 0.0, "max": 60.0}}}  # fmt: skip
    assert check_settings(good, tug) == []
    paths, lo, hi, ini, generic = parameter_spec(good, tug)
    assert paths == ("autopilot.G1", "autopilot.G2") and generic and ini[0] == 5.0 and np.isnan(ini[1])
    bad = {
        "parameters": {
            "autopilot.G1": {"min": 30.0, "max": 0.05},
            "autopilot.G2": {"min": 0.0, "max": float("inf")},
            "autopilot.nothing": {"min": 0.0, "max": 1.0},
            "towline.length": {"min": 10.0, "max": 20.0, "initial": 25.0, "step": 1},
            "tug.length": {"max": 1.0},
        },
        "bounds": {"G1_max": 0.01},
        "references": {"psi1_deg": 0},
    }
    errors = dict(check_settings(bad, tug))
    for key in ("parameters.autopilot.G1.max", "parameters.autopilot.G2.max", "parameters.autopilot.nothing",
                "parameters.towline.length.initial", "parameters.towline.length.step", "parameters.tug.length.min",
                "bounds", "bounds.G1_max", "references.psi1_deg"):  # fmt: skip
        assert key in errors, key
    # the legacy keys keep working
    assert check_settings({"bounds": {"G1_min": 1.0, "G1_max": 20.0, "G2_max_s": 30.0}}, tug) == []
    assert parameter_spec({}, tug)[0] == TT.GAIN_PATHS


def test_sweep_file_with_bad_parameters_is_refused_naming_the_key():
    from towjax.sweep import spec as S

    text = TUNE_SPEC + 'parameters = {"autopilot.G1" = {min = 5.0, max = 1.0}, "autopilot.Gx" = {min = 0, max = 1}}\n'
    with pytest.raises(S.SweepError) as info:
        S.parse(text)
    keys = [p for p, _ in info.value.errors]
    assert "analysis.parameters.autopilot.G1.max" in keys and "analysis.parameters.autopilot.Gx" in keys


@pytest.mark.slow  # a second CLI tuning run (1.5 min); test_tune_cli_writes_gains_history_and_plot is default
def test_tune_cli_generic_parameters_columns(tmp_path):
    import pandas as pd

    from towjax.cli import main

    text = TUNE_SPEC.replace('mode = "robust"', 'mode = "per_case"') + (
        'parameters = {"autopilot.G1" = {min = 0.05, max = 30, initial = 4}}\n'
    )
    spec = tmp_path / "tune.toml"
    spec.write_text(text)
    out = tmp_path / "tuned"
    assert main(["tune", str(spec), "-o", str(out)]) == 0
    tuned = pd.read_parquet(out / "tuned.parquet")
    assert len(tuned) == 2
    for col in ("autopilot_G1_initial", "autopilot_G1_tuned", "G1_initial", "G1_tuned", "simulations"):
        assert col in tuned.columns, col
    assert "G2_tuned_s" not in tuned.columns
    np.testing.assert_array_equal(tuned["autopilot_G1_initial"], [4.0, 4.0])
    np.testing.assert_array_equal(tuned["autopilot_G1_tuned"], tuned["G1_tuned"])
    assert np.all(tuned["simulations"] <= 2) and np.all(tuned["objective_tuned"] <= tuned["objective_initial"])


TRIMMED_TUNE = (
    'system = "test_trimmed_oscillator"\n[[axes]]\npath = "oscillator.load_mps2"\nvalues = [1.0, 2.0]\n'
    '[analysis]\nkind = "tune"\nmax_iterations = 4\nlearning_rate = 0.3\n'
    "parameters = {gain = {min = 0.1, max = 5.0, initial = 2.0}, integral_time = {min = 0.5, max = 20.0}}\n"
)


def test_tuned_objective_is_a_plain_runs_where_the_initial_state_depends_on_a_tuned_leaf(tmp_path):
    """Issue 24: ``towjax tune`` (per case, through the engine) on a system whose initial state
    depends on the tuned leaves (the PI integrator holding the trim, I = F0 Ti / K; the cases
    built for K = 1, the tuner started at K = 2): the reported objective_initial and
    objective_tuned equal the objective of a plain run of a case built with those values, to
    1e-9 (the same arithmetic; only the order of float operations may differ). The stale start
    (the tuned leaves set on the case built for the old ones, the integrator left as built), what
    the tuner used to score, gives another J by more than 0.5 % (measured 1.3 %): the check can
    fail."""
    import copy

    import pandas as pd
    import trimmed_oscillator_system as trimmed

    from towjax.analysis.simulate import simulate
    from towjax.sweep import spec as S
    from towjax.sweep.tune_run import run_tune

    spec = S.parse(TRIMMED_TUNE, source="trimmed_tune.toml")
    out = tmp_path / "tuned"
    run_tune(spec, out, progress=False)
    tuned = pd.read_parquet(out / "tuned.parquet")
    assert (tuned["status"] == "ok").all() and len(tuned) == 2

    def J(case, system=None, y0=None):
        s = case.system if system is None else system
        traj = simulate(s, case.initial_state if y0 is None else y0, **case.options.kwargs())
        return float(sum(trimmed.objective_terms(s, traj, case.window_start, None).values()))

    def plain(load, gain, integral_time):
        config = copy.deepcopy(trimmed.DEFAULT_CONFIG)
        config["oscillator"]["load_mps2"] = float(load)
        config["controller"] = {"gain_per_s2": float(gain), "integral_time_s": float(integral_time)}
        return trimmed.build_case(config, 0)

    for _, row in tuned.iterrows():
        start = plain(row["oscillator_load_mps2"], row["gain_initial"], row["integral_time_initial"])
        end = plain(row["oscillator_load_mps2"], row["gain_tuned"], row["integral_time_tuned"])
        assert row["gain_initial"] == 2.0 and row["gain_tuned"] != 2.0
        assert J(start) == pytest.approx(row["objective_initial"], rel=1e-9, abs=1e-12)
        assert J(end) == pytest.approx(row["objective_tuned"], rel=1e-9, abs=1e-12)
        built = plain(row["oscillator_load_mps2"], 1.0, 3.0)  # the case as the sweep built it
        stale = T.with_leaves(built.system, ("gain", "integral_time"), [row["gain_tuned"], row["integral_time_tuned"]])
        assert abs(J(end, stale, built.initial_state) - J(end)) > 5e-3 * J(end)  # measured 1.3 %
