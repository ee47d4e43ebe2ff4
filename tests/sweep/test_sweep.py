"""The sweep engine: case tables, chunked batched runs, the parquet store, resume, verify, locks,
Dask, and the CLI's ``sweep`` and ``plot`` (sweep-file validation, designs and divergent cases:
``test_sweep_files.py``).

The engine's chunk-size and ordering properties on the test oscillator (cheap to compile); the
tug system's sweeps in short cases (40 s, 8 towline nodes) except the Table 5 comparison, which
runs the paper's three 650 s cases once. Tolerances, where results are compared across differently
compiled programs, are stated next to each comparison with the reason.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import oscillator_system as osc
import pandas as pd
import pyarrow.parquet as pq
import pytest
from conftest import assert_frames_equal, write_sweep

from towjax import cli
from towjax.sweep import parse, read_cases, read_metadata, read_timeseries, run_sweep
from towjax.sweep.analyses import channel_columns
from towjax.sweep.cases import build_table, case_id, plan_chunks
from towjax.systems.tug_towline_barge import TowingSystem
from towjax.systems.tug_towline_barge import metrics as tug_metrics

CHANNEL_COLUMNS = channel_columns(TowingSystem)
METRIC_COLUMNS = TowingSystem.metric_columns

REPO = Path(__file__).resolve().parents[2]

# 20 short cases: l' (5 values) x G1 (4 values), decimated time series every 10 s
QUICK = """
name = "quick-test"
[base]
towline.nodes = 8
simulation.t_end_s = 40.0

[[axes]]
path = "towline.length_over_L2"
values = [1.0, 1.5, 2.0, 2.5, 3.0]

[[axes]]
path = "autopilot.G1"
values = [2.0, 5.0, 8.0, 11.0]

[output]
timeseries = { every_s = 10.0 }

[run]
chunk_size = 7
"""
N_QUICK = 20

# Different chunk sizes compile different programs (a batch of 1, 7 or 20 cases): XLA vectorises
# them differently, so the last bits of the roundoff differ, and that can flip an adaptive
# step's accept/reject decision; the solutions then agree to the integrator's tolerance
# (rtol = atol = 1e-6 in the scenario), not bitwise. Observed here: up to 6e-13 relative on
# these 40 s cases and 2e-7 on the 650 s l' = 1 case (whose step count changed by 16 of 5292).
# Runs of the same program (same chunk size: resume, Dask, reordering) are compared bitwise.
RTOL_ACROSS_PROGRAMS = 1e-5
ATOL_ACROSS_PROGRAMS = 1e-8

FLOAT_OUTPUTS = list(METRIC_COLUMNS)
INT_OUTPUTS = ["num_steps", "num_accepted_steps", "num_rejected_steps"]




@pytest.fixture(scope="module")
def quick_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    """The QUICK sweep of the tug system run in-process with chunk sizes 1 and 7: results
    directories (the engine's chunk-size and ordering properties are checked on the test
    oscillator, ``osc_runs``; these runs are for what users read of the tug's sweeps and for
    the kill -9, resume, verify and cache checks)."""
    root = tmp_path_factory.mktemp("quick")
    out = {}
    for chunk in (1, 7):
        spec = parse(QUICK, source="quick.toml", chunk_size=chunk)
        summary = run_sweep(spec, root / f"chunk{chunk}", progress=False)
        assert summary.status_counts == {"ok": N_QUICK}
        # every group compiles once, however many chunks it has
        assert [len(v) for v in summary.compile_s.values()] == [1]
        out[chunk] = root / f"chunk{chunk}"
    return out


# 20 cases of the test oscillator (tests/oscillator_system.py): zeta (5) x gain (4), seed 0 (its
# forcing phase), adaptive Tsit5 (so a chunk size's program can change the step sequence), time series
# every 1 s
QUICK_OSC = """
name = "quick-oscillator"
system = "test_oscillator"
[base]
simulation = { solver = "tsit5", adaptive = true, rtol = 1e-8, atol = 1e-8, t_end_s = 20.0 }

[[axes]]
path = "oscillator.zeta"
values = [0.02, 0.05, 0.1, 0.2, 0.4]

[[axes]]
path = "controller.gain_per_s2"
values = [0.0, 0.5, 1.0, 2.0]

[output]
timeseries = { every_s = 1.0 }

[run]
chunk_size = 7
"""
OSC_FLOAT_OUTPUTS = list(osc.Oscillator.metric_columns)


@pytest.fixture(scope="module")
def osc_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    """QUICK_OSC run in-process with chunk sizes 1, 7 and 64: results directories."""
    root = tmp_path_factory.mktemp("quick_osc")
    out = {}
    for chunk in (1, 7, 64):
        spec = parse(QUICK_OSC, source="quick_osc.toml", chunk_size=chunk)
        summary = run_sweep(spec, root / f"chunk{chunk}", progress=False)
        assert summary.status_counts == {"ok": N_QUICK}
        assert [len(v) for v in summary.compile_s.values()] == [1]
        out[chunk] = root / f"chunk{chunk}"
    return out


# ---------------------------------------------------------------------------------------------
# the paper's Table 5 through the sweep engine
# ---------------------------------------------------------------------------------------------


def test_table5_sweep_matches_single_runs(tmp_path: Path) -> None:
    """sweeps/table5.toml (l' = 1, 2, 3, 650 s) gives the metrics of three `towjax simulate` runs
    (simulate_and_measure of the same resolved scenarios, display units as the CLI prints)."""
    from towjax.analysis.run import simulate_and_measure
    from towjax.systems.tug_towline_barge.scenario import build_case

    spec = parse((REPO / "sweeps" / "table5.toml").read_text(), source="table5.toml")
    assert spec.n_cases == 3
    summary = run_sweep(spec, tmp_path / "t5", progress=False)
    assert summary.status_counts == {"ok": 3}
    df = read_cases(tmp_path / "t5")
    assert df["towline_length_over_L2"].tolist() == [1.0, 2.0, 3.0]
    for i, cfg in enumerate(spec.case_configs):
        c = build_case(cfg)
        traj, metrics = simulate_and_measure(c.system, c.initial_state, c.window_start, c.options)
        assert int(traj.status) == 0
        single = tug_metrics.display_metrics(metrics, float(c.system.tug.length), float(c.system.barge.length))
        assert set(single) == set(METRIC_COLUMNS)
        row = df.iloc[i]
        for key, value in single.items():
            # batched vs single program: see RTOL_ACROSS_PROGRAMS
            np.testing.assert_allclose(row[key], value, rtol=RTOL_ACROSS_PROGRAMS, atol=ATOL_ACROSS_PROGRAMS,
                                       err_msg=f"l' = {cfg['towline']['length_over_L2']}: {key}")  # fmt: skip
        assert row["L1_m"] == pytest.approx(float(c.system.tug.length))
    # the trend of Table 5: a longer line calms the tug (Y1/L1 and delta1 fall from l' = 1 to 3)
    assert df["Y1_over_L1"].iloc[2] < df["Y1_over_L1"].iloc[0]
    assert df["delta1_amplitude_deg"].iloc[2] < df["delta1_amplitude_deg"].iloc[0]


# ---------------------------------------------------------------------------------------------
# chunking, ordering, the table and its metadata
# ---------------------------------------------------------------------------------------------


def test_chunk_sizes_give_the_same_cases_table(osc_runs: dict[int, Path]) -> None:
    """Chunks of 1, 7 and 64 cases (three programs): the same case ids, order, statuses and
    inputs bitwise; outputs to the integrator's tolerance (see RTOL_ACROSS_PROGRAMS)."""
    tables = {k: read_cases(d) for k, d in osc_runs.items()}
    ref = tables[7]
    assert len(ref) == N_QUICK and ref["case_id"].is_unique
    for k, df in tables.items():
        assert df["case_id"].tolist() == ref["case_id"].tolist(), k
        assert df["status"].tolist() == ref["status"].tolist(), k
        inputs = [c for c in df.columns if c not in OSC_FLOAT_OUTPUTS + INT_OUTPUTS]
        assert_frames_equal(df[inputs], ref[inputs])
        # different programs per chunk size: see RTOL_ACROSS_PROGRAMS
        np.testing.assert_allclose(
            df[OSC_FLOAT_OUTPUTS].to_numpy(float),
            ref[OSC_FLOAT_OUTPUTS].to_numpy(float),
            rtol=RTOL_ACROSS_PROGRAMS,
            atol=ATOL_ACROSS_PROGRAMS,
            err_msg=f"chunk {k}",
        )
        np.testing.assert_allclose(df[INT_OUTPUTS].to_numpy(float), ref[INT_OUTPUTS].to_numpy(float), rtol=0.02)
    ts = {k: read_timeseries(d) for k, d in osc_runs.items()}
    for t in ts.values():
        assert t["case_id"].tolist() == ts[7]["case_id"].tolist()
        cols = [c for c, _, _ in channel_columns(osc.Oscillator).values()]
        np.testing.assert_allclose(t[cols].to_numpy(), ts[7][cols].to_numpy(), rtol=RTOL_ACROSS_PROGRAMS, atol=1e-6)


def test_case_order_does_not_change_results(osc_runs: dict[int, Path], tmp_path: Path) -> None:
    """The same cases listed in reverse order (same chunk size, so the same program): same ids,
    bitwise the same values."""
    reversed_text = QUICK_OSC.replace("[0.02, 0.05, 0.1, 0.2, 0.4]", "[0.4, 0.2, 0.1, 0.05, 0.02]").replace(
        "[0.0, 0.5, 1.0, 2.0]", "[2.0, 1.0, 0.5, 0.0]"
    )
    spec = parse(reversed_text, source="reversed.toml")
    run_sweep(spec, tmp_path / "rev", progress=False)
    rev = read_cases(tmp_path / "rev").set_index("case_id")
    ref = read_cases(osc_runs[7]).set_index("case_id")
    assert rev["case_index"].tolist() == list(range(N_QUICK))
    rev = rev.loc[ref.index]
    cols = OSC_FLOAT_OUTPUTS + INT_OUTPUTS + ["status"]
    assert_frames_equal(rev[cols], ref[cols])


def test_cases_table_columns_and_metadata(quick_runs: dict[int, Path]) -> None:
    from towjax import __version__

    d = quick_runs[7]
    df = read_cases(d)
    for col in ["case_index", "case_id", "group", "seed", "towline_length_over_L2", "autopilot_G1",
                "towline_nodes", "tug_preset", "simulation_t_end_s", "status", "psi2_amplitude_deg",
                "tension_tug_peak_kN", "Y2_over_L2", "num_steps", "L1_m", "towline_length_m"]:  # fmt: skip
        assert col in df.columns, col
    assert df["seed"].eq(0).all() and df["group"].nunique() == 1
    # the ids are the hash of the resolved inputs
    spec = parse(QUICK, source="quick.toml")
    assert df["case_id"].tolist() == [case_id(c, 0) for c in spec.case_configs]
    # towline length [m] = l' * L2
    np.testing.assert_allclose(df["towline_length_m"], df["towline_length_over_L2"] * df["L2_m"], rtol=1e-12)
    meta = read_metadata(d)
    assert meta["towjax_version"] == __version__
    assert meta["sweep"]["text"] == QUICK
    assert "wave_direction" in meta["conventions"] and "axes" in meta["conventions"]
    assert meta["columns"]["psi2_amplitude_deg"] == "deg"
    assert meta["columns"]["tension_tug_peak_kN"] == "kN"
    assert meta["input_paths"]["towline_length_over_L2"] == "towline.length_over_L2"
    assert meta["axis_columns"] == ["towline_length_over_L2", "autopilot_G1"]
    ts_meta = read_metadata(d, "timeseries")
    assert ts_meta["columns"]["psi2_deg"] == "deg"
    ts = read_timeseries(d)
    assert sorted(ts["t_s"].unique().tolist()) == [0.0, 10.0, 20.0, 30.0, 40.0]
    assert len(ts) == N_QUICK * 5
    # the CLI's time-series columns and these are the same
    from towjax.systems.tug_towline_barge.model import TowingSystem

    assert {c: (ch, f, u) for ch, (c, f, u) in CHANNEL_COLUMNS.items()} == cli._columns(TowingSystem)


# ---------------------------------------------------------------------------------------------
# kill and resume
# ---------------------------------------------------------------------------------------------


def _all_parquet_readable(root: Path) -> int:
    n = 0
    for p in root.rglob("*.parquet"):
        pq.read_table(p)  # raises on a truncated or partial file
        n += 1
    return n


@pytest.mark.slow  # one of the default run's slowest (issue 29's --durations pass); CI runs it
def test_sigkill_then_resume_equals_uninterrupted_run(quick_runs: dict[int, Path], tmp_path: Path) -> None:
    sweep = write_sweep(tmp_path, QUICK)
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "towjax.cli", "sweep", str(sweep), "-o", str(out), "--chunk-size", "1", "--quiet"]
    # one CPU device, like this process, which resumes the run: results are bitwise equal for
    # the same chunk shape on the same device count (over two devices they agree to ~1e-13)
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "TOWJAX_CPU_DEVICES": "1"}  # fmt: skip
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    looks = 0
    try:
        deadline = time.monotonic() + 900  # generous: a loaded machine compiles slowly (it waited 120 s, too short)
        while time.monotonic() < deadline:
            if out.exists():
                _all_parquet_readable(out)
                looks += 1
            markers = list((out / "_chunks").glob("part-*.json")) if out.exists() else []
            if len(markers) >= 3:
                break
            if proc.poll() is not None:
                pytest.fail(f"sweep ended before it could be killed: {proc.stderr.read().decode()[-2000:]}")
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    assert looks > 0
    done = len(list((out / "_chunks").glob("part-*.json")))
    assert done >= 3, f"no 3 chunks within the deadline ({done} done): the sweep is too slow on this machine"
    assert done < N_QUICK, "the kill came too late to test resuming"
    assert _all_parquet_readable(out) >= done
    assert not (out / "summary.json").exists()

    # rerunning the same command resumes (in this process, so the compiled program is reused)
    rc = cli.main(["sweep", str(sweep), "-o", str(out), "--chunk-size", "1", "--quiet"])
    assert rc == cli.EXIT_OK
    summary = json.loads((out / "summary.json").read_text())
    assert summary["chunks_skipped"] == done and summary["chunks_run"] == N_QUICK - done
    assert summary["complete"] and summary["status_counts"] == {"ok": N_QUICK}
    assert not list(out.rglob(".*.tmp"))
    # same chunk size as the uninterrupted run: the same program, so bitwise the same dataset
    assert_frames_equal(read_cases(out), read_cases(quick_runs[1]))
    assert_frames_equal(read_timeseries(out), read_timeseries(quick_runs[1]))
    # same file names, one per chunk
    names = sorted(p.name for p in (out / "cases").iterdir())
    assert names == sorted(p.name for p in (quick_runs[1] / "cases").iterdir())


def test_resume_refuses_another_sweep_file(quick_runs: dict[int, Path], tmp_path: Path, capsys) -> None:
    other = write_sweep(tmp_path, QUICK.replace('name = "quick-test"', 'name = "other"'))
    target = quick_runs[7]
    before = sorted((p.relative_to(target), p.stat().st_mtime_ns) for p in target.rglob("*"))
    rc = cli.main(["sweep", str(other), "-o", str(target), "--quiet"])
    assert rc == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert "different sweep file" in err
    assert sorted((p.relative_to(target), p.stat().st_mtime_ns) for p in target.rglob("*")) == before
    # a chunk size other than the one the directory was started with is refused too
    same = write_sweep(tmp_path, QUICK, "same.toml")
    assert cli.main(["sweep", str(same), "-o", str(target), "--chunk-size", "5", "--quiet"]) == cli.EXIT_USAGE
    assert "chunk size 7" in capsys.readouterr().err
    # --resume with nothing to resume
    assert cli.main(["sweep", str(same), "-o", str(tmp_path / "none"), "--resume"]) == cli.EXIT_USAGE
    assert not (tmp_path / "none").exists()


def test_case_failing_its_checks_when_built_is_flagged_invalid(quick_runs: dict[int, Path]) -> None:
    """A case whose parameters fail the checks only when built (validation missed a combination)
    becomes a row with status "invalid"; the rest of its chunk runs normally."""
    from towjax.sweep.execute import ChunkTask, run_chunk
    from towjax.systems.tug_towline_barge.scenario import set_path

    spec = parse(QUICK, source="quick.toml")
    configs = list(spec.case_configs[:7])
    configs[3] = set_path(configs[3], "propeller.wake_fraction", 1.5)
    ts = spec.timeseries
    task = ChunkTask(0, "g", 7, tuple(configs), "simulate", {}, ts.every_s, ts.channels, system=spec.system)
    res = run_chunk(task)  # the chunk-7 program of the fixture: no compilation
    assert res.compile_s == 0.0
    status = res.output.columns["status"].tolist()
    assert status == ["ok", "ok", "ok", "invalid", "ok", "ok", "ok"]
    assert np.isnan(res.output.columns["psi2_amplitude_deg"][3]) and res.output.columns["num_steps"][3] == -1
    ref = read_cases(quick_runs[7]).iloc[:7]
    keep = [0, 1, 2, 4, 5, 6]
    np.testing.assert_array_equal(res.output.columns["psi2_amplitude_deg"][keep], ref["psi2_amplitude_deg"].iloc[keep])


# ---------------------------------------------------------------------------------------------
# Dask
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow  # a Dask cluster of the tug system; test_system_interface checks Dask determinism by default
def test_local_dask_cluster_gives_the_in_process_result(quick_runs: dict[int, Path], tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    sweep = write_sweep(tmp_path, QUICK)
    out = tmp_path / "dask"
    rc = cli.main(["sweep", str(sweep), "-o", str(out), "--workers", "2", "--quiet", "--json"])
    assert rc == cli.EXIT_OK
    summary = json.loads((out / "summary.json").read_text())
    assert summary["backend"].startswith("dask") and summary["chunks_run"] == 3
    # the same program (chunk size 7) on other processes: bitwise the same
    assert_frames_equal(read_cases(out), read_cases(quick_runs[7]))
    assert_frames_equal(read_timeseries(out), read_timeseries(quick_runs[7]))


# ---------------------------------------------------------------------------------------------
# plots
# ---------------------------------------------------------------------------------------------

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_plot_writes_a_line_plot_and_a_heat_map(quick_runs: dict[int, Path], tmp_path: Path, capsys) -> None:
    d = str(quick_runs[7])
    line, heat = tmp_path / "line.png", tmp_path / "heat.png"
    assert cli.main(["plot", d, "--x", "towline.length_over_L2", "--y", "psi2_amplitude_deg", "--color",
                     "autopilot_G1", "-o", str(line)]) == cli.EXIT_OK  # fmt: skip
    assert cli.main(["plot", d, "--x", "towline_length_over_L2", "--y", "autopilot_G1", "--color",
                     "delta1_amplitude_deg", "-o", str(heat)]) == cli.EXIT_OK  # fmt: skip
    for p in (line, heat):
        data = p.read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000
    assert "heat map of delta1_amplitude_deg" in capsys.readouterr().out
    bad = tmp_path / "bad.png"
    assert cli.main(["plot", d, "--x", "no_such_column", "-o", str(bad)]) == cli.EXIT_USAGE
    assert cli.main(["plot", d, "--x", "towline_length_over_L2", "--y", "autopilot_G1", "-o", str(bad)]) == 2
    assert not bad.exists()
    # no metric named: the system's plot_metric (the tug's psi2_amplitude_deg), read from the results' system
    default = tmp_path / "default.png"
    capsys.readouterr()
    assert cli.main(["plot", d, "--x", "towline_length_over_L2", "-o", str(default)]) == cli.EXIT_OK
    assert default.read_bytes().startswith(PNG_MAGIC) and "psi2_amplitude_deg" in capsys.readouterr().out


def test_figure_functions_return_figures_for_random_designs() -> None:
    from towjax.plots_sweep import close, figure_sweep_heatmap, figure_sweep_line

    rng = np.random.default_rng(0)
    df = pd.DataFrame({"a": rng.uniform(1, 3, 200), "b": rng.uniform(0, 1, 200), "m": rng.normal(size=200)})
    df.loc[::17, "m"] = math.nan
    for fig in (figure_sweep_line(df, "a", "m", color="b"), figure_sweep_heatmap(df, "a", "b", "m")):
        assert fig.axes and fig.axes[0].get_xlabel() == "a"
        close(fig)


# ---------------------------------------------------------------------------------------------
# integrity: checksums, verify, the lock (issue 16)
# ---------------------------------------------------------------------------------------------


def _damage(part: Path, how: str) -> None:
    data = bytearray(part.read_bytes())
    if how == "flipped_bit":  # one bit inside the data pages (between the header and the footer)
        data[len(data) // 3] ^= 0x10
        part.write_bytes(bytes(data))
    elif how == "same_size_garbage":  # unreadable, of the recorded size
        part.write_bytes(b"\0" * len(data))
    else:  # a readable part whose status column was changed
        table = pq.read_table(part)
        status = table.column("status").to_pylist()
        import pyarrow as pa

        table = table.set_column(table.column_names.index("status"), "status", pa.array(["0k"] * len(status)))
        pq.write_table(table, part)


@pytest.mark.parametrize("how", ["flipped_bit", "same_size_garbage", "status_column"])
def test_a_damaged_part_is_named_by_verify_and_recomputed_by_resume(quick_runs, tmp_path, capsys, how) -> None:
    import shutil

    target = tmp_path / "copy"
    shutil.copytree(quick_runs[7], target)
    assert cli.main(["verify", str(target)]) == cli.EXIT_OK
    capsys.readouterr()
    _damage(target / "cases" / "part-00001.parquet", how)
    assert cli.main(["verify", str(target)]) == cli.EXIT_NOT_OK
    out = capsys.readouterr().out
    assert "cases/part-00001.parquet" in out and "2 of 3 chunks intact" in out
    assert cli.main(["sweep", str(write_sweep(tmp_path, QUICK)), "-o", str(target), "--quiet"]) == cli.EXIT_OK
    err = capsys.readouterr().err
    assert "cases/part-00001.parquet" in err and "recomputing" in err
    assert_frames_equal(read_cases(target), read_cases(quick_runs[7]))  # the same program: bitwise
    assert cli.main(["verify", str(target)]) == cli.EXIT_OK


def test_verify_refuses_a_directory_that_holds_no_results(tmp_path, capsys) -> None:
    assert cli.main(["verify", str(tmp_path)]) == cli.EXIT_USAGE
    assert "no manifest.json" in capsys.readouterr().err


def test_a_second_run_into_a_directory_in_use_is_refused_every_time(tmp_path, capsys) -> None:
    from towjax.sweep.store import Store

    spec = parse(QUICK, source="quick.toml")
    table = build_table(spec)
    busy = tmp_path / "busy"
    first, _ = Store.open(busy, spec, table, plan_chunks(table, spec.chunk_size), resume=False)
    first.create()  # a run in progress: it holds the directory's lock until it ends
    try:
        sweep = write_sweep(tmp_path, QUICK)
        for _ in range(20):
            assert cli.main(["sweep", str(sweep), "-o", str(busy), "--quiet"]) == cli.EXIT_USAGE
            assert "in use by another towjax run" in capsys.readouterr().err
        assert not (busy / "cases").exists()  # nothing written by the refused runs
    finally:
        first.close()
    # a refused run into a new directory leaves nothing behind
    assert cli.main(["sweep", str(sweep), "-o", str(tmp_path / "new"), "--resume", "--quiet"]) == cli.EXIT_USAGE
    assert not (tmp_path / "new").exists()


@pytest.mark.slow
def test_a_repeated_sweep_loads_its_programs_from_the_compilation_cache(quick_runs, tmp_path) -> None:
    """Two ``towjax sweep`` processes of the same structure with one cache folder: the second
    loads the exported program and its executable instead of tracing and compiling (issue 17:
    no recompiles for users; measured here 11 s cold, 0.4 s warm for the default sweep), and
    both give bitwise the in-process result of the same chunk size."""
    sweep = write_sweep(tmp_path, QUICK)
    env = {**os.environ, "TOWJAX_COMPILATION_CACHE": str(tmp_path / "cache"), "TOWJAX_CPU_DEVICES": "1"}
    env.pop("EQX_ON_ERROR", None)
    compile_s = []
    for run in ("cold", "warm"):
        subprocess.run([sys.executable, "-m", "towjax.cli", "sweep", str(sweep), "-o", str(tmp_path / run), "--quiet"],
                       check=True, env=env, capture_output=True)  # fmt: skip
        summary = json.loads((tmp_path / run / "summary.json").read_text())
        compile_s.append(sum(sum(v) for v in summary["compile_s"].values()))
    assert any((tmp_path / "cache" / "programs").glob("*.jaxexport"))
    assert compile_s[1] < 0.25 * compile_s[0] and compile_s[1] < 2.0, compile_s
    assert_frames_equal(read_cases(tmp_path / "cold"), read_cases(tmp_path / "warm"))
    assert_frames_equal(read_cases(tmp_path / "warm"), read_cases(quick_runs[7]))
