"""float32 sweeps (issue 31): ``[run] precision = "float32"`` runs a sample of the sweep's own
cases in float64 and float32 before the rest, refuses the run (nothing written, every
disagreement named) where a metric differs by more than ``run.float32_rtol``, and otherwise runs
the cases in float32 and records it. On the test oscillator (tests/oscillator_system.py: about a
second per compile), 20 s runs of 6 cases, so each test takes a few seconds; the compiled
programs are shared by every test of this process (``execute._COMPILED``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import oscillator_system  # noqa: F401  (registers the test system)
import pytest

from towjax.sweep import SweepError, parse, read_cases, run_sweep
from towjax.sweep.execute import PrecisionError, check_sample, compute_chunk, prepare_chunk, tasks_for
from towjax.sweep.store import read_metadata

# force 0: the free decay of x0 = 1 m, no forcing phase. With a forcing, the oscillator draws its
# phase from the case's key inside the vector field (jax.random.uniform), and a float32 draw of the
# same key is another number than a float64 one: a different run, which the check refuses
# (``test_a_random_draw_inside_the_program_is_refused``)
SWEEP = """
system = "test_oscillator"
[base]
simulation.t_end_s = 20.0
oscillator.force_mps2 = FORCE
[[axes]]
path = "oscillator.omega_rad_per_s"
values = [1.0, 1.2, 1.4, 1.6, 1.8, 2.0]
[run]
chunk_size = 3
RUN
"""
FLOAT32 = 'precision = "float32"\nfloat32_check_cases = 2'
METRICS = ["x_amplitude_m", "x_mean_square_m2"]


def sweep(run: str = FLOAT32, force: float = 0.0, source: str = "f32.toml"):
    return parse(SWEEP.replace("FORCE", repr(force)).replace("RUN", run), source=source)


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """The sweep in float64 and in float32 (with its check), once for the module."""
    root = tmp_path_factory.mktemp("f32")
    s64 = run_sweep(sweep(run=""), root / "f64", progress=False)
    s32 = run_sweep(sweep(), root / "f32", progress=False)
    return {"root": root, "s64": s64, "s32": s32}


def test_agreeing_sample_then_the_sweep_runs_in_float32(runs) -> None:
    """The check passes on the benign case (worst relative difference far below 1e-3), the
    whole sweep runs, the precision is in the summary and the parquet metadata, and every metric
    agrees with the float64 run to float32 rounding, not bitwise (so float32 really ran)."""
    s32, s64, root = runs["s32"], runs["s64"], runs["root"]
    assert s32.status_counts == {"ok": 6} and s32.precision == "float32" and s64.precision == "float64"
    check = s32.float32_check
    assert check["cases"] == [0, 5] and check["rtol"] == 1e-3
    assert set(METRICS) <= set(check["max_relative_difference"])
    assert max(check["max_relative_difference"].values()) < 1e-4
    assert read_metadata(root / "f32")["precision"] == "float32"
    assert read_metadata(root / "f64")["precision"] == "float64"
    a, b = read_cases(root / "f64"), read_cases(root / "f32")
    for m in METRICS:
        np.testing.assert_allclose(b[m], a[m], rtol=1e-4)
        assert not np.array_equal(b[m], a[m]), f"{m}: the float32 run equals the float64 run bitwise"


def test_the_programs_outputs_are_float32() -> None:
    """The compiled program of a float32 chunk returns float32 arrays (no float64 constant of the
    system or of diffrax promoted it), a float64 chunk float64: the dtypes the program returned."""
    from towjax.sweep.cases import build_table, plan_chunks

    for precision, dtype in (("float32", "float32"), ("float64", "float64")):
        spec = sweep(run=FLOAT32 if precision == "float32" else "")
        table = build_table(spec)
        (task, _) = tasks_for(spec, table, plan_chunks(table, spec.chunk_size))
        assert task.precision == precision
        res = compute_chunk(prepare_chunk(task))
        floats = {k: v for k, v in res.output_dtypes.items() if v.startswith("float")}
        assert floats and set(floats.values()) == {dtype}, floats
        assert "metric/x_amplitude" in floats and "metric/x_mean_square" in floats


def test_a_too_tight_tolerance_is_refused_naming_the_metric(tmp_path: Path) -> None:
    """float32_rtol = 1e-9 (below float32's rounding): refused before anything is written, naming
    the metric, the case and both values; the results directory is not left behind, and a folder
    the user made keeps nothing of the run."""
    tight = FLOAT32 + "\nfloat32_rtol = 1e-9"
    with pytest.raises(PrecisionError) as exc:
        run_sweep(sweep(run=tight), tmp_path / "new", progress=False)
    msg = str(exc.value)
    assert "float32_rtol = 1e-09" in msg and "nothing was written" in msg
    assert any(m in msg for m in METRICS)
    assert "of case 0 (case_id" in msg and "oscillator.omega_rad_per_s = 1.0" in msg
    assert "float64 " in msg and "float32 " in msg
    assert not (tmp_path / "new").exists()
    (tmp_path / "mine").mkdir()
    with pytest.raises(PrecisionError):
        run_sweep(sweep(run=tight), tmp_path / "mine", progress=False)
    assert list((tmp_path / "mine").iterdir()) == []


def test_a_random_draw_inside_the_program_is_refused(tmp_path: Path) -> None:
    """With a forcing, the oscillator's phase is drawn inside the program; float32 draws another
    phase from the same key, the responses differ by tens of percent and the check says so."""
    with pytest.raises(PrecisionError, match=r"x_amplitude_m of case \d+ .*relative difference"):
        run_sweep(sweep(force=0.5), tmp_path / "forced", progress=False)
    assert not (tmp_path / "forced").exists()


@pytest.mark.parametrize(
    ("run", "path", "text"),
    [
        ('precision = "float16"', "run.precision", "'float16'"),
        ("precision = 32", "run.precision", "32"),
        ('precision = "float32"\nfloat32_check_cases = 0', "run.float32_check_cases", "0"),
        ('precision = "float32"\nfloat32_check_cases = 2.5', "run.float32_check_cases", "2.5"),
        ('precision = "float32"\nfloat32_rtol = -1e-3', "run.float32_rtol", "-0.001"),
        ('precision = "float32"\nfloat32_rtol = 1.5', "run.float32_rtol", "1.5"),
        ('precision = "float32"\nfloat32_rtol = nan', "run.float32_rtol", "nan"),
        ('precision = "float32"\nfloat32_rtol = "1e-3"', "run.float32_rtol", "'1e-3'"),
        ("float32_rtol = 1e-3", "run.float32_rtol", 'run.precision = "float32"'),
        ("float32_check_cases = 3", "run.float32_check_cases", 'run.precision = "float32"'),
    ],
)
def test_bad_option_values_are_refused_with_field_and_value(run: str, path: str, text: str) -> None:
    with pytest.raises(SweepError) as exc:
        sweep(run=run)
    (where, msg), *_ = [e for e in exc.value.errors if e[0] == path]
    assert text in msg, msg


def test_float32_is_refused_for_an_analysis_other_than_simulate() -> None:
    text = SWEEP.replace("FORCE", "0.0").replace("RUN", FLOAT32) + '\n[analysis]\nkind = "stability"\n'
    with pytest.raises(SweepError) as exc:
        parse(text)
    assert any(p == "run.precision" and "simulate" in m for p, m in exc.value.errors)


def test_the_sample_spreads_over_the_design_and_covers_every_group() -> None:
    assert check_sample(6, 2, ["a"] * 6) == [0, 5]
    assert check_sample(100, 4, ["a"] * 100) == [0, 33, 66, 99]
    assert check_sample(3, 10, ["a"] * 3) == [0, 1, 2]
    assert check_sample(6, 2, ["a", "a", "b", "b", "c", "c"]) == [0, 2, 5]


def test_the_cli_refuses_with_exit_2_and_names_the_metric(tmp_path: Path, capsys) -> None:
    from towjax.cli import main

    path = tmp_path / "tight.toml"
    path.write_text(SWEEP.replace("FORCE", "0.0").replace("RUN", FLOAT32 + "\nfloat32_rtol = 1e-9"))
    assert main(["sweep", str(path), "-o", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert 'run.precision = "float32" refused' in err and "x_amplitude_m of case" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
@pytest.mark.parametrize("system", ["towed_barge_waves", "towfish_two_stage", "tug_towline_barge", "yoon_kim_2012"])
def test_every_shipped_system_runs_in_float32(system: str) -> None:
    """Each shipped system's default case (20 s) traces and runs in float32: the program's floating
    outputs are float32, its status ok and its metrics numbers (its agreement with float64 is
    ``benchmarks/float32_sweep.py --systems``'s table; about 20 s of compile each)."""
    from towjax.sweep.cases import build_table, plan_chunks

    spec = parse(f'system = "{system}"\n[base]\nsimulation.t_end_s = 20.0\nmetrics.window_start_s = 1.0\n'
                 '[run]\nprecision = "float32"\n', source=f"{system}.toml")  # fmt: skip
    table = build_table(spec)
    (task,) = tasks_for(spec, table, plan_chunks(table, spec.chunk_size))
    res = compute_chunk(prepare_chunk(task))
    floats = {k: v for k, v in res.output_dtypes.items() if v.startswith("float")}
    assert floats and set(floats.values()) == {"float32"}, floats
    assert res.output.columns["status"].tolist() == ["ok"]
    metrics = [c for c, v in res.output.columns.items() if np.asarray(v).dtype.kind == "f"]
    assert sum(np.isfinite(res.output.columns[c]).all() for c in metrics) >= 3  # (a period may be NaN in 20 s)
