"""``towjax stability`` and ``towjax tune`` through the sweep engine (issue 10): the same numbers
as the direct batch calls, resume of their results directories, and the engine's fast paths
(the case table without per-case JSON, parameters set leaf by leaf) against the slow ones."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import oscillator_system as osc  # noqa: F401  (registers the test system)
import pyarrow.parquet as pq
import pytest

import towjax.systems.tug_towline_barge.scenario as scenario
from towjax import cli
from towjax.analysis import tune as T
from towjax.core import registry
from towjax.sweep import cases as C
from towjax.sweep import spec as S
from towjax.sweep import stability_run
from towjax.sweep.batch import parameters_batch
from towjax.sweep.execute import run_sweep
from towjax.sweep.store import read_cases
from towjax.systems.tug_towline_barge import linear

N = 3  # grid points per axis: 2 x 9 cases


# -- stability ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def stability_run_dir(tmp_path_factory):
    """The lT-lB diagram (both autopilot settings, table2 derivatives) run by the engine in
    chunks of 4 (5 chunks, the last padded)."""
    diagram = registry.get("tug_towline_barge").diagram
    choices = {"barge": "2Bs", "rudder-derivatives": "table2"}
    text = stability_run.sweep_text("tug_towline_barge", diagram, choices, "both", "lT-lB", N, None, (0.2, 1.5))
    spec = S.parse(text, source="towjax stability", chunk_size=4)
    root = tmp_path_factory.mktemp("stab") / "res"
    summary = run_sweep(spec, root, progress=False)
    return spec, root, summary


def test_stability_through_the_engine_equals_stability_batch(stability_run_dir):
    spec, root, summary = stability_run_dir
    assert summary.n_chunks == 5 and summary.all_ok
    diagram = registry.get("tug_towline_barge").diagram
    df, maps = stability_run.diagram_table(root, diagram, {"barge": "2Bs"}, N)
    assert len(df) == 2 * N * N and list(maps) == [False, True]
    for k, engaged in enumerate([False, True]):
        case = scenario.build_case(overrides=["barge.preset=2Bs", f"autopilot.engaged={str(engaged).lower()}"])
        systems, coords = linear.plane_grid(case.system, "lT-lB", N, None, (0.2, 1.5))
        ref = {key: np.asarray(v) for key, v in linear.stability_batch(systems, rudder_derivatives="table2").items()}
        part = df.iloc[k * N * N : (k + 1) * N * N]
        for col, key in (("margin_eq50_per_s", "margin_eq50"), ("margin_eq50_steering_per_s", "margin_eq50_steering"),
                         ("speed_mps", "speed"), ("D0", "D0"), ("D4", "D4"), ("D_hurwitz", "D_hurwitz")):  # fmt: skip
            np.testing.assert_allclose(part[col].to_numpy(), ref[key], rtol=0, atol=1e-12, err_msg=col)
        np.testing.assert_array_equal(part["stable_eq50"], ref["stable_eq50"])
        np.testing.assert_allclose(part["tow_point_tug_over_L1"], coords["tow_point_tug_over_L1"], atol=1e-12)
        np.testing.assert_allclose(part["tow_point_barge_over_L2"], coords["tow_point_barge_over_L2"], atol=1e-12)
        np.testing.assert_array_equal(part["tow_point_tug_m"], np.asarray(systems.tow_point_tug))
        np.testing.assert_allclose(maps[engaged], ref["margin_eq50"].reshape(N, N), rtol=0, atol=1e-12)
        assert (part["autopilot_engaged"] == engaged).all()


def test_stability_cli_resumes_its_results_dir(tmp_path, capsys):
    res, out = tmp_path / "res", tmp_path / "s.parquet"
    args = ["stability", "--n", str(N), "--chunk-size", "4", "--results-dir", str(res), "-o", str(out), "--quiet"]
    assert cli.main(args) == 0
    assert "(5 run, 0 already complete" in capsys.readouterr().out
    first = pq.read_table(out)
    meta = json.loads(first.schema.metadata[b"towjax"])
    assert {"plane", "x", "y", "n", "scenario", "units", "compute_seconds", "conventions"} <= set(meta)
    (res / "_chunks" / "part-00002.json").unlink()  # as if killed before chunk 2 was marked done
    assert cli.main(args + ["--resume"]) == 0
    assert "(1 run, 4 already complete" in capsys.readouterr().out
    assert pq.read_table(out).equals(first)
    # another diagram into the same directory is refused, nothing written
    other = tmp_path / "other.parquet"
    assert cli.main(["stability", "--n", "4", "--results-dir", str(res), "-o", str(other), "--quiet"]) == 2
    assert "different sweep file" in capsys.readouterr().err and not other.exists()


def test_stability_bad_range_named_by_option_before_running(tmp_path, capsys):
    out = tmp_path / "s.parquet"
    assert cli.main(["stability", "--n", "3", "--x-range", "0", "1", "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--x-range MIN" in err and "towline.length_over_L2 = 0.0" in err
    assert cli.main(["stability", "--n", "3", "--workers", "0", "-o", str(out)]) == 2
    assert cli.main(["stability", "--n", "3", "--chunk-size", "0", "-o", str(out), "--quiet"]) == 2
    assert "--chunk-size" in capsys.readouterr().err
    assert cli.main(["stability", "--n", "3", "--resume", "-o", str(out), "--quiet"]) == 2
    assert "--results-dir" in capsys.readouterr().err
    assert not out.exists()


def test_stability_and_tune_check_their_output_paths_before_any_work(tmp_path, capsys):
    """An output under a file, or a results folder that is a file, is refused at once (exit 2),
    before any case is built or tuned (issue 16: it used to fail after the whole computation).
    Also a physical range through the options: a tow point 2.5 barge lengths ahead of the bow."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main(["stability", "--n", "3", "-o", str(blocker / "s.parquet"), "--quiet"]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert cli.main(["stability", "--n", "3", "--results-dir", str(blocker), "-o", str(tmp_path / "s.parquet")]) == 2
    assert "--results-dir" in capsys.readouterr().err
    spec = Path(__file__).resolve().parents[2] / "sweeps" / "tune_gain_study.toml"
    assert cli.main(["tune", str(spec), "-o", str(blocker)]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err
    assert cli.main(["stability", "--n", "3", "--y-range", "0.2", "3.0", "-o", str(tmp_path / "s.parquet")]) == 2
    assert "must be in [-0.5, 2]" in capsys.readouterr().err
    assert not (tmp_path / "s.parquet").exists()


def test_stability_grid_too_large_for_memory_is_refused_naming_n(tmp_path, capsys):
    """--n 100000 (2 x 10^10 cases) is refused by the case-table estimate before anything is built
    (issue 16: it used to die with a NumPy out-of-memory traceback)."""
    out = tmp_path / "s.parquet"
    assert cli.main(["stability", "--n", "100000", "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--n: the design has 20,000,000,000 cases" in err and "use a smaller --n" in err and not out.exists()


# -- tune --------------------------------------------------------------------------------------
OSC_TUNE = (
    'system = "test_oscillator"\n[base.controller]\nsample_period_s = 0.5\n[base.simulation]\nt_end_s = 10.0\n'
    '[[axes]]\npath = "oscillator.zeta"\nvalues = [0.1, 0.3]\n'
    '[analysis]\nkind = "tune"\nmax_iterations = 3\nlearning_rate = 0.3\n'
    "parameters = {gain = {min = 0.0, max = 2.0, initial = 0.2}}\n[run]\nchunk_size = 1\n"
)


@pytest.fixture(scope="module")
def tune_run_dir(tmp_path_factory):
    from towjax.sweep.tune_run import run_tune

    spec = S.parse(OSC_TUNE, source="osc_tune.toml")
    out = tmp_path_factory.mktemp("tune") / "out"
    return spec, out, run_tune(spec, out, progress=False)


def test_tune_per_case_through_the_engine_equals_tune_leaves_per_case(tune_run_dir):
    import pandas as pd

    from towjax.sweep.analysis_tune import components

    spec, out, result = tune_run_dir
    assert result["summary"].n_chunks == 2 and result["summary"].chunks_run == 2
    entry = registry.get("test_oscillator")
    cases = [entry.configuration.build_case(c, 0) for c in spec.case_configs]
    systems = osc_stack([c.system for c in cases])
    y0s = osc_stack([c.initial_state for c in cases])
    _, _, options = components(spec.analysis_settings, registry.get(spec.system))
    r = T.tune_leaves_per_case(systems, y0s, cases[0].window_start, cases[0].options, ("gain",), np.full((2, 1), 0.2),
                               np.array([0.0]), np.array([2.0]), entry.tune.objective_terms, T.no_prepare,
                               entry.tune.weights, options)  # fmt: skip
    tuned = pd.read_parquet(out / "tuned.parquet")
    np.testing.assert_allclose(tuned["gain_tuned"], np.asarray(r.parameters)[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tuned["objective_tuned"], np.asarray(r.objective_best), rtol=0, atol=1e-12)
    np.testing.assert_allclose(tuned["objective_initial"], np.asarray(r.objective_initial), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(tuned["simulations"], np.asarray(r.n_simulations))
    assert tuned["simulations"].dtype == np.int64 and (tuned["status"] == "ok").all()
    history = pd.read_parquet(out / "history.parquet")
    assert list(history.columns) == ["case_id", "iteration", "objective"] and len(history) == 2 * 3
    assert history["case_id"].tolist() == np.repeat(tuned["case_id"].to_numpy(), 3).tolist()
    assert history["iteration"].tolist() == [0, 1, 2, 0, 1, 2]
    np.testing.assert_allclose(history["objective"], np.asarray(r.history).reshape(-1), rtol=0, atol=1e-12)
    # the engine's own cases carry the generic columns and the history
    engine = read_cases(out)
    assert {"gain_initial", "gain_tuned", "objective_history"} <= set(engine.columns)
    assert (out / "manifest.json").exists() and (out / "history.png").read_bytes()[:4] == b"\x89PNG"


def test_tune_per_case_resumes(tune_run_dir):
    from towjax.sweep.tune_run import run_tune

    spec, out, first = tune_run_dir
    again = run_tune(spec, out, resume=True, progress=False)
    assert again["summary"].chunks_run == 0 and again["summary"].chunks_skipped == 2
    assert again["tuned"].equals(first["tuned"])


def test_tune_outputs_carry_the_parameter_columns_for_the_towing_system():
    from towjax.sweep.analysis_tune import outputs
    from towjax.systems.tug_towline_barge.model import TowingSystem

    cols = outputs(TowingSystem, {"parameters": {"autopilot.G1": {"min": 0.1, "max": 10}}})
    assert {"G1_tuned", "G2_tuned_s", "autopilot_G1_initial", "autopilot_G1_tuned"} <= set(cols)
    assert cols["objective_history"] == "list[-]"
    assert "autopilot_G1_tuned" not in outputs(TowingSystem, {})


def osc_stack(trees):
    import jax

    return jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *trees)


# -- the engine's fast paths --------------------------------------------------------------------
def test_case_table_fast_path_equals_the_per_case_one(monkeypatch):
    text = (
        'seeds = [0, 3]\n[base]\nsimulation.t_end_s = 40.0\n[[axes]]\npath = "towline.nodes"\nvalues = [8, 10]\n'
        '[[axes]]\nsample = "sobol"\nn = 4\nseed = 1\nranges = [{path = "towline.length_over_L2", start = 1.0, '
        'stop = 3.0}, {path = "autopilot.G1", start = 1.0, stop = 10.0}]\n'
        '[[axes]]\npath = "barge.preset"\nvalues = ["2B", "2Bs"]\n'
    )
    spec = S.parse(text)
    fast = C.build_table(spec)
    assert C._from_base(spec)
    monkeypatch.setattr(C, "_from_base", lambda s: False)
    slow = C.build_table(spec)
    assert fast.frame.equals(slow.frame) and fast.groups == slow.groups and len(fast.groups) == 2
    assert fast.units == slow.units and fast.paths == slow.paths


def test_leaf_paths_set_the_same_parameters_as_building_each_case():
    """``Configuration.leaf_paths`` of the towing system against ``build_parameters``, bitwise."""
    import jax

    entry = registry.get("tug_towline_barge")
    rng = np.random.default_rng(0)
    configs = []
    for k in range(6):
        cfg = scenario.resolve(overrides=[f"barge.preset={'2B' if k < 3 else '2Bs'}"])
        cfg["towline"]["length_over_L2"] = float(rng.uniform(0.5, 4.0))
        cfg["tow_points"]["tug_over_L1"] = float(rng.uniform(-0.5, 0.5))
        cfg["tow_points"]["barge_over_L2"] = float(rng.uniform(0.0, 2.0))
        cfg["autopilot"].update(G1=float(rng.uniform(1, 10)), G2_s=float(rng.uniform(1, 20)), engaged=bool(k % 2))
        configs.append(cfg)
    batch, errors = parameters_batch(entry.configuration, configs)
    assert errors == [""] * 6
    each = osc_stack([entry.configuration.build_parameters(c) for c in configs])
    for a, b in zip(jax.tree.leaves(batch), jax.tree.leaves(each), strict=True):
        np.testing.assert_array_equal(a, b)
    assert jax.tree.structure(batch) == jax.tree.structure(each)
    # an invalid value falls back to building each case, which names it
    configs[4]["tow_points"]["barge_over_L2"] = float("nan")
    _, errors = parameters_batch(entry.configuration, configs)
    assert [bool(e) for e in errors] == [False] * 4 + [True, False] and "tow_point_barge" in errors[4]
