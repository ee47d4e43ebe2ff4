"""The ``towjax`` command line: outputs of a short run, rejection of invalid scenarios."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from towjax import __version__
from towjax.cli import _columns, main
from towjax.systems.tug_towline_barge.metrics import DISPLAY_METRICS, display_metrics

SHORT = ["--set", "simulation.t_end_s=20", "--set", "metrics.window_start_s=0"]
EXPECTED_COLUMNS = [
    "t_s", "X1_m", "Y1_m", "psi1_deg", "u1_mps", "v1_mps", "r1_degps", "delta1_deg", "X2_m", "Y2_m",
    "psi2_deg", "u2_mps", "v2_mps", "r2_degps", "tension_tug_kN", "tension_barge_kN", "propeller_power_kW",
    "leg_tension_port_kN", "leg_tension_starboard_kN", "bridle_leg_slack", "bridle_angle_deg",
]  # fmt: skip
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """One successful 20 s run (the only compilation of the ok path), into a directory that
    does not exist yet; stdout captured by hand since capsys is function-scoped."""
    out = tmp_path_factory.mktemp("run") / "sub" / "dir"
    parquet, png = out / "run.parquet", out / "run.png"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["simulate", *SHORT, "-o", str(parquet), "--plot", str(png), "--json"])
    return {"code": code, "parquet": parquet, "png": png, "stdout": stdout.getvalue(), "dir": out}


def test_simulate_exit_code_and_files(short_run):
    assert short_run["code"] == 0
    assert sorted(p.name for p in short_run["dir"].iterdir()) == ["run.parquet", "run.png"]  # no temp files left
    assert short_run["parquet"].stat().st_mode & 0o044  # readable by others (as umask allows), not mkstemp's 0600


def test_parquet_columns_rows_and_units(short_run):
    df = pq.read_table(short_run["parquet"]).to_pandas()
    assert list(df.columns) == EXPECTED_COLUMNS
    assert len(df) == 21
    assert df["t_s"].iloc[0] == 0.0 and df["t_s"].iloc[-1] == pytest.approx(20.0)
    assert df.notna().all().all()
    # the default case starts at the equilibrium towing speed (~2.7 m/s), line at 10 deg, tension tens of kN
    assert 1.0 < df["u1_mps"].iloc[0] < 5.0
    assert df["X1_m"].iloc[-1] > df["X1_m"].iloc[0] + 20.0
    assert 1.0 < df["tension_tug_kN"].median() < 1000.0  # kN, not N
    assert (df["X2_m"] < df["X1_m"]).all()  # the towed ship is behind the tug
    assert df["psi1_deg"].abs().max() < 45.0


def test_parquet_metadata(short_run):
    meta = json.loads(pq.read_schema(short_run["parquet"]).metadata[b"towjax"])
    assert meta["towjax_version"] == __version__
    assert meta["scenario"]["simulation"]["t_end_s"] == 20
    assert meta["scenario"]["metrics"]["window_start_s"] == 0
    assert meta["scenario"]["tug"]["preset"] == "SL_0_66"
    assert meta["status"] == "ok"
    assert set(DISPLAY_METRICS) <= set(meta["metrics"])
    assert meta["conventions"]["subscripts"] == "1 tug, 2 towed ship"
    assert "Y east" in meta["conventions"]["axes"]
    assert set(meta["columns"]) == set(EXPECTED_COLUMNS)


def test_png(short_run):
    data = short_run["png"].read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 10_000


def test_stdout_is_one_json_object(short_run):
    obj = json.loads(short_run["stdout"])  # fails on anything else printed to stdout
    assert isinstance(obj, dict)
    assert obj["status"] == "ok"
    for key in ("u1_mean_mps", "psi2_amplitude_deg", "Y2_over_L2", "psi2_period_s", "tension_tug_peak_kN"):
        assert key in obj
    assert obj["psi2_period_s"] is None  # no full period in 20 s: strict-JSON null, not NaN
    assert 1.0 < obj["u1_mean_mps"] < 5.0
    assert obj["num_steps"] > 0
    df = pq.read_table(short_run["parquet"]).to_pandas()
    assert obj["tension_tug_peak_kN"] == pytest.approx(df["tension_tug_kN"].max())
    assert obj["psi2_amplitude_deg"] == pytest.approx((df["psi2_deg"].max() - df["psi2_deg"].min()) / 2)


def test_display_metrics_units():
    si = {
        "u1_mean": 2.5, "psi1_amplitude": math.pi / 180, "psi2_amplitude": math.pi / 18,
        "delta1_amplitude": math.pi / 6, "Y1_amplitude": 8.0, "Y2_amplitude": 30.0, "psi2_period": 60.0,
        "tension_tug_peak": 5.0e4, "tension_tug_mean": 4.0e4, "tension_barge_peak": 4.5e4,
        "tension_barge_mean": 3.5e4, "leg_tension_peak": 2.0e4, "bridle_slack_fraction": 0.25,
    }  # fmt: skip
    d = display_metrics(si, tug_length=40.0, barge_length=60.0)
    assert set(d) == set(DISPLAY_METRICS)
    assert d["u1_mean_mps"] == 2.5
    assert d["psi1_amplitude_deg"] == pytest.approx(1.0)
    assert d["psi2_amplitude_deg"] == pytest.approx(10.0)
    assert d["delta1_amplitude_deg"] == pytest.approx(30.0)
    assert d["Y1_over_L1"] == pytest.approx(0.2)
    assert d["Y2_over_L2"] == pytest.approx(0.5)
    assert d["psi2_period_s"] == 60.0
    assert d["tension_tug_peak_kN"] == pytest.approx(50.0)
    assert d["tension_barge_mean_kN"] == pytest.approx(35.0)
    assert d["leg_tension_peak_kN"] == pytest.approx(20.0) and d["bridle_slack_fraction"] == 0.25
    assert math.isnan(display_metrics({**si, "psi2_period": float("nan")}, 40.0, 60.0)["psi2_period_s"])


def test_columns_cover_all_channels():
    from towjax.systems.tug_towline_barge.metrics import METRIC_UNITS
    from towjax.systems.tug_towline_barge.model import TowingSystem

    assert ["t_s", *_columns(TowingSystem)] == EXPECTED_COLUMNS
    assert set(METRIC_UNITS) == {
        "u1_mean", "psi1_amplitude", "psi2_amplitude", "delta1_amplitude", "Y1_amplitude", "Y2_amplitude",
        "psi2_period", "tension_tug_peak", "tension_tug_mean", "tension_barge_peak", "tension_barge_mean",
        "leg_tension_peak", "bridle_slack_fraction",
    }  # fmt: skip


@pytest.mark.parametrize(
    "assignment, path, value",
    [
        ("towline.colour=3", "towline.colour", "unknown key"),
        ("towline.length_over_L2=-1", "towline.length_over_L2", "-1"),
        ("tug.length=nan", "tug.length", "nan"),
        ("towline.nodes=0", "towline.nodes", "0"),
        ('barge.preset="3X"', "barge.preset", "3X"),
        ("barge.preset=3X", "barge.preset", "3X"),  # as the shell passes it, quotes removed
        ("simulation.t_end_s", "simulation.t_end_s", "PATH=VALUE"),
    ],
)
def test_invalid_override_rejected_before_writing(tmp_path, capsys, assignment, path, value):
    parquet, png = tmp_path / "out" / "run.parquet", tmp_path / "out" / "run.png"
    code = main(["simulate", *SHORT, "--set", assignment, "-o", str(parquet), "--plot", str(png), "--json"])
    captured = capsys.readouterr()
    assert code == 2
    assert path in captured.err and value in captured.err
    assert captured.out == ""
    assert not (tmp_path / "out").exists()  # neither files nor their directory


def test_all_errors_reported_together(tmp_path, capsys):
    code = main(["simulate", "--set", "tug.length=-3", "--set", "towline.nodes=0", "-o", str(tmp_path / "r.parquet")])
    err = capsys.readouterr().err
    assert code == 2
    assert "tug.length" in err and "-3" in err and "towline.nodes" in err
    assert list(tmp_path.iterdir()) == []


def test_scenario_file_unknown_section(tmp_path, capsys):
    path = tmp_path / "case.toml"
    path.write_text('[towline]\nlength_over_L2 = 3.0\n\n[hulls]\npreset = "2B"\n')
    out = tmp_path / "run.parquet"
    code = main(["simulate", str(path), "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert "hulls" in err and "unknown section" in err
    assert not out.exists()


def test_scenario_file_bad_toml_and_missing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[towline\nnodes = 3\n")
    out = tmp_path / "run.parquet"
    assert main(["simulate", str(bad), "-o", str(out)]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    missing = tmp_path / "nope.toml"
    assert main(["simulate", str(missing), "-o", str(out)]) == 2
    assert "nope.toml" in capsys.readouterr().err
    assert not out.exists()


def test_existing_output_untouched_when_rejected(tmp_path):
    parquet, png = tmp_path / "run.parquet", tmp_path / "run.png"
    parquet.write_bytes(b"previous parquet bytes")
    png.write_bytes(b"previous png bytes")
    code = main(["simulate", "--set", "towline.length_over_L2=-1", "-o", str(parquet), "--plot", str(png)])
    assert code == 2
    assert parquet.read_bytes() == b"previous parquet bytes"
    assert png.read_bytes() == b"previous png bytes"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.parquet", "run.png"]


def test_output_is_a_directory(tmp_path, capsys):
    assert main(["simulate", *SHORT, "-o", str(tmp_path)]) == 2
    assert "directory" in capsys.readouterr().err


def test_help_and_presets(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "simulate" in out and "presets" in out
    assert main(["simulate", "--help"]) == 0
    out = capsys.readouterr().out
    for word in ("--set", "PATH=VALUE", "--plot", "--json", "Exit codes", "towline"):
        assert word in out
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    for name in ("SL_0_66", "SL_1_0", "SL_0_5", "2B", "2Bs"):
        assert name in out
    assert main([]) == 2
    assert main(["simulate"]) == 2  # -o is required
    capsys.readouterr()


def test_failed_integration_still_writes_and_exits_3(tmp_path, capsys):
    """max_steps too small for 20 s: status max_steps, outputs written, warning, exit code 3."""
    parquet = tmp_path / "run.parquet"
    code = main(["simulate", *SHORT, "--set", "simulation.max_steps=5", "-o", str(parquet)])
    captured = capsys.readouterr()
    assert code == 3
    assert "max_steps" in captured.err and "warning" in captured.err
    assert "status" in captured.out and "max_steps" in captured.out  # the table is still printed
    assert json.loads(pq.read_schema(parquet).metadata[b"towjax"])["status"] == "max_steps"
    assert len(pq.read_table(parquet)) == 21


def test_progress_prints_its_last_line_once():
    """Off a terminal: a line at the start, then (chunks faster than 10 s) only the final one,
    exactly once; on a terminal the final state is drawn once too, then a newline."""
    from collections import Counter

    from towjax.sweep.execute import Progress

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    for stream in (io.StringIO(), Terminal()):
        bar = Progress(10, 2, stream=stream)
        for n, statuses in ((3, Counter(ok=3)), (3, Counter(ok=2, nan=1)), (2, Counter(ok=2))):
            bar.update(n, statuses)
        bar.close()
        text = stream.getvalue()
        assert text.count("10/10") == 1, text
        assert text.endswith("\n") and "nan 1, ok 7" in text.splitlines()[-1].split("\r")[-1]
        if not isinstance(stream, Terminal):
            lines = text.splitlines()
            assert len(lines) == 2 and "2/10" in lines[0] and "10/10" in lines[1]
            assert "cases/s" in lines[1] and "\r" not in text


def test_atomic_write_mode_and_failure(tmp_path):
    import os

    from towjax.io import atomic_write, write_bytes

    path = tmp_path / "new" / "f.bin"
    atomic_write(path, write_bytes(b"one"))
    mask = os.umask(0o022)
    os.umask(mask)
    assert path.read_bytes() == b"one" and path.stat().st_mode & 0o777 == 0o666 & ~mask

    def fail(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            fh.write(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(path, fail)
    assert path.read_bytes() == b"one" and [p.name for p in path.parent.iterdir()] == ["f.bin"]


def test_read_parts_dataset_equals_concatenated_parts(tmp_path):
    import numpy as np
    import pandas as pd
    import pyarrow as pa

    from towjax.sweep import store

    rng = np.random.default_rng(1)
    for sub in ("cases", "timeseries"):
        (tmp_path / sub).mkdir()
    order = [[4, 0], [3, 1], [2]]  # parts not in case order
    for i, idx in enumerate(order):
        cases = pd.DataFrame({"case_index": idx, "case_id": [f"id{j}" for j in idx], "status": "ok",
                              "x_m": rng.normal(size=len(idx))})  # fmt: skip
        pq.write_table(pa.Table.from_pandas(cases, preserve_index=False), tmp_path / "cases" / f"part-{i:05d}.parquet")
        ts = pd.DataFrame({"case_index": [j for j in idx for _ in range(3)], "t_s": [2.0, 0.0, 1.0] * len(idx),
                           "X1_m": rng.normal(size=3 * len(idx))})  # fmt: skip
        pq.write_table(
            pa.Table.from_pandas(ts, preserve_index=False), tmp_path / "timeseries" / f"part-{i:05d}.parquet"
        )
    (tmp_path / "cases" / ".part-00003.parquet.x.tmp").write_bytes(b"partial")  # a killed write: skipped

    def concat(sub: str) -> pd.DataFrame:
        parts = sorted((tmp_path / sub).glob("part-*.parquet"))
        return pa.concat_tables([pq.read_table(p) for p in parts]).to_pandas()

    expected = concat("cases").sort_values("case_index", kind="stable").reset_index(drop=True)
    pd.testing.assert_frame_equal(store.read_cases(tmp_path), expected)
    assert store.read_cases(tmp_path)["case_index"].tolist() == [0, 1, 2, 3, 4]
    expected = concat("timeseries").sort_values(["case_index", "t_s"], kind="stable").reset_index(drop=True)
    pd.testing.assert_frame_equal(store.read_timeseries(tmp_path), expected)
    with pytest.raises(FileNotFoundError):
        store.read_cases(tmp_path / "nothing")


def test_help_starts_without_jax_and_import_changes_no_settings():
    """``towjax --help`` imports neither JAX nor pandas; importing towjax and its plot modules
    leaves JAX's x64 flag and Matplotlib's backend as they were."""
    import os
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from towjax.cli import main\n"
        "assert main(['--help']) == 0 and main(['sweep', '--help']) == 0\n"
        "assert 'jax' not in sys.modules and 'pandas' not in sys.modules, 'heavy import'\n"
        "import jax, matplotlib\n"
        "before = dict.__getitem__(matplotlib.rcParams, 'backend')\n"
        "import towjax, towjax.plots, towjax.plots_stability, towjax.plots_sweep, towjax.api\n"
        "import towjax.systems.tug_towline_barge.scenario\n"
        "assert not jax.config.jax_enable_x64, 'x64 changed at import'\n"
        "assert dict.__getitem__(matplotlib.rcParams, 'backend') == before, 'backend changed'\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "towjax.enable_x64()\n"
        "assert jax.config.jax_enable_x64\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("JAX_ENABLE_X64", "MPLBACKEND")}
    repo = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = repo + os.pathsep + env.get("PYTHONPATH", "")
    code = f"import towjax; assert towjax.__file__.startswith({repo!r}), towjax.__file__\n" + code
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr


def test_sweep_usage_errors(tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["sweep", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1", "-o", str(out)]) == 2
    assert "--workers" in capsys.readouterr().err
    assert main(["sweep", "--chunk-size", "many", "-o", str(out)]) == 2
    assert main(["sweep", "--workers", "0", "-o", str(out)]) == 2
    assert main(["stability", "--barge", "3X", "-o", str(tmp_path / "s.parquet")]) == 2
    assert main(["--version"]) == 0 and capsys.readouterr().out.strip() == f"towjax {__version__}"
    assert not out.exists() and not (tmp_path / "s.parquet").exists()


def test_a_bad_plot_path_is_refused_before_the_run_and_nothing_is_written(tmp_path, capsys):
    """Output paths are checked before anything runs, so a bad --plot path does not leave the
    parquet file written (no partial multi-file outputs; issue 16)."""
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("x")
    out = tmp_path / "run.parquet"
    rc = main(["simulate", "--set", "simulation.t_end_s=2", "-o", str(out), "--plot", str(blocker / "run.png")])
    assert rc == 2 and not out.exists()
    assert "not a directory" in capsys.readouterr().err


def test_a_run_too_big_for_memory_is_refused_before_compiling(tmp_path, capsys):
    """t_end = 1e8 s would need ~24 GB of saved samples: refused with the fields named, nothing
    compiled or written (issue 16; it used to die with an out-of-memory traceback)."""
    out = tmp_path / "run.parquet"
    assert main(["simulate", "--set", "simulation.t_end_s=1e8", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "simulation.t_end_s" in err and "GB" in err and not out.exists()


def test_a_run_above_the_work_limit_is_refused_and_the_option_lifts_it(tmp_path, capsys):
    """towline.nodes = 100000 (2 x 10^5 state elements x 100,000 adaptive steps) is refused before
    anything is compiled, naming the limit and --work-limit (issue 16; it used to run for hours).
    The limit is the option's: at 10^5 the default tow with a fixed step (71 elements x 13,000 steps) is refused."""
    out = tmp_path / "run.parquet"
    assert main(["simulate", "--set", "towline.nodes=100000", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "work limit of 1e+09" in err and "--work-limit" in err and "simulation.max_steps" in err
    assert main(["simulate", "--work-limit", "1e5", "--set", "simulation.solver=\"rk4\"", "--set",
                 "simulation.adaptive=false", "-o", str(out)]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "13,000 steps (simulation.t_end_s / the fixed step of 0.05 s)" in err and not out.exists()


# -- issue 30's edge cases that got through ---------------------------------------------------
OSC_SWEEP = 'system = "test_oscillator"\n[[axes]]\npath = "oscillator.zeta"\nvalues = [0.1, 0.2]\n'


def test_a_sweep_refused_for_a_non_empty_folder_leaves_the_folder_as_it_was(tmp_path, capsys):
    """A folder of the user's that holds no results: refused (exit 2), and no lock file (or
    anything else) left in it."""
    import oscillator_system  # noqa: F401  (registers the test system)

    sweep = tmp_path / "s.toml"
    sweep.write_text(OSC_SWEEP)
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep me")
    assert main(["sweep", str(sweep), "-o", str(folder), "--quiet"]) == 2
    assert "is not empty" in capsys.readouterr().err
    assert sorted(p.name for p in folder.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize("seed", ["-1", str(2**70), str(2**63)])
def test_simulate_refuses_a_seed_outside_the_case_tables_range_before_running(tmp_path, capsys, seed):
    """Seeds are integers in [0, 2^63) (the case table's int64; each its own PRNG key): another
    one is refused at once, naming the seed, with nothing written."""
    out = tmp_path / "r.parquet"
    assert main(["simulate", "--seed", seed, "--set", "simulation.t_end_s=1", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "seed" in err and seed in err
    assert not out.exists()


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs Linux's /proc, where nothing can be created")
def test_simulate_refuses_an_output_folder_that_cannot_be_created_before_running(capsys):
    """A path under /proc passes the permission bits (for root) but nothing can be made there:
    refused at once with exit 2, as sweep and tune refuse it, not after the run."""
    assert main(["simulate", "--set", "simulation.t_end_s=1", "-o", "/proc/towjax-none/run.parquet"]) == 2
    assert "cannot" in capsys.readouterr().err
