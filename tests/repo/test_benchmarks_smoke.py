"""Smoke checks of the benchmark suite (benchmarks/suite.py): it runs and writes its results, and
its independent NumPy baseline has the same right-hand side as towjax. Not a timing test."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from towjax.systems import tug_towline_barge as ttb
from towjax.systems.tug_towline_barge.propulsion import FIRST_READING
from towjax.systems.tug_towline_barge.scenario import build_case

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
REFERENCE_MODELS = Path(__file__).resolve().parents[1] / "reference_models"


def _baseline():
    spec = importlib.util.spec_from_file_location("baseline_numpy", REFERENCE_MODELS / "baseline_numpy.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _flat(state) -> np.ndarray:
    return np.concatenate([np.asarray(state.q), np.asarray(state.q_dot), np.asarray(state.rudder_angle)[None]])


def _bent_state(y0: np.ndarray, n_nodes: int) -> np.ndarray:
    """The initial state with a bent line, yawing and swaying ships and the rudder over."""
    rng = np.random.default_rng(7)
    n = n_nodes + 5
    y = y0.copy()
    y[3 : 4 + n_nodes] += np.cumsum(rng.normal(0.0, 0.05, n_nodes + 1))
    y[2], y[n - 1] = 0.05, 0.3  # psi1, psi2
    y[n : 2 * n] += rng.normal(0.0, 0.1, n)
    y[2 * n] = 0.1  # rudder angle
    return y


@pytest.mark.parametrize("state", ["initial", "bent"])
def test_numpy_baseline_rhs_matches_towjax_vector_field(state):
    """Accelerations of the NumPy baseline (written from the paper, its own numbers inline) equal
    towjax's vector field. Tolerance 1e-9 of the largest component: the same equations at the
    same state differ by rounding only (observed ~1e-17 at the initial state, ~1e-14 bent)."""
    bn = _baseline()
    case = build_case(overrides=list(FIRST_READING))  # the propulsion the NumPy baseline implements
    p = bn.make_params()
    y0 = bn.initial_state(p)
    np.testing.assert_allclose(y0, _flat(case.initial_state), rtol=1e-13, atol=1e-13)
    y = y0 if state == "initial" else _bent_state(y0, p["n_nodes"])
    n = p["n_nodes"] + 5
    tj_state = ttb.TowState(q=jnp.asarray(y[:n]), q_dot=jnp.asarray(y[n : 2 * n]), rudder_angle=jnp.asarray(y[2 * n]))
    expected = _flat(ttb.vector_field(0.0, tj_state, case.system))
    got = bn.rhs(0.0, y, p)
    scale = np.max(np.abs(expected[n:]))
    assert np.max(np.abs(got - expected)) <= 1e-9 * scale
    # the line tensions at both ends, against towjax's outputs
    ch = ttb.outputs(case.system, tj_state)
    T = bn.evaluate(y, p)["tension"]
    assert T[0] == pytest.approx(float(ch["tension_tug"]), rel=1e-9)
    assert T[-1] == pytest.approx(float(ch["tension_barge"]), rel=1e-9)


def _load_monitor():
    spec = importlib.util.spec_from_file_location("load_monitor", BENCHMARKS / "load_monitor.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_load_monitor_sees_other_work():
    """A process this one did not wait for, spinning a core for the whole measurement, counts as
    other work: at least half a core (it holds about one; the bar is loose because a busy machine
    shares that core with yet others), so the measurement is marked contended. Our own sleeping
    costs no CPU, so a broken subtraction of our own time would not hide it, and counting our
    own time as other work is checked by the spin's bound from above (about one core plus what
    the machine's other users add, at most the number of cores)."""
    import os
    import time

    lm = _load_monitor()
    spin = subprocess.Popen([sys.executable, "-c", "import time\nt = time.time()\nwhile time.time() - t < 3: pass"])
    try:
        time.sleep(0.3)  # the interpreter started
        mon = lm.Monitor()
        time.sleep(1.5)
        rec = mon.stop()
    finally:
        spin.wait()
    assert rec["contended"] is True and rec["other_cores"] >= 0.5, rec
    assert rec["other_cores"] <= os.cpu_count() + 0.1, rec
    assert rec["own_cpu_s"] < 0.5 * rec["wall_s"], rec  # sleeping: our own CPU time stays small


@pytest.mark.slow  # a few minutes of the benchmark suite; CI runs it with -m slow (and core.py --quick in .ci/run)
def test_suite_quick_runs_and_writes_results(tmp_path):
    """`python benchmarks/suite.py --quick --out DIR` exits 0 and writes suite.json and suite.md,
    with the same-core rows, every registered system's rows and the cold and warm compile."""
    from towjax.core import registry

    proc = subprocess.run(
        [sys.executable, str(BENCHMARKS / "suite.py"), "--quick", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads((tmp_path / "suite.json").read_text())
    assert (tmp_path / "suite.md").read_text().startswith("Measured with `python benchmarks/suite.py --quick")
    meta = result["meta"]
    assert meta["command"].startswith("python benchmarks/suite.py --quick")
    assert meta["machine"]["cpus"] >= 1 and meta["versions"]["jax"] and meta["versions"]["towjax"]
    assert result["agreement"]["all_ok"], [c for c in result["agreement"]["checks"] if not c["ok"]]
    paths = {r["path"] for r in result["throughput"]}
    assert any(p.startswith("solve_ivp") for p in paths) and any(p.startswith("JAX lax.scan") for p in paths)
    assert all(r["us_per_case_second"] > 0 and math_finite(r["us_per_case_second"]) for r in result["throughput"])
    assert result["arithmetic"]["rhs_counts_jaxpr"]["addmul"] > 0
    assert result["nodes"]["rows"] and result["summary"]["targets"]
    runs = result["devices"]["dtypes"]["float64"]["two-devices"]["runs"]
    assert any(r["config"].startswith("sharded over 2") for r in runs)
    # same cores: the pools, the one-core baselines and the engine, each with its load record
    sc = result["same_core"]
    assert len(sc["rows"]) == 6 and sc["cores"] >= 1
    for row in sc["rows"]:
        assert math_finite(row["us_per_case_second"]) and row["us_per_case_second"] > 0, row["path"]
        assert {"load_1min_start", "load_1min_end", "other_cores", "contended"} <= set(row["load"]), row["path"]
    assert all(math_finite(v) and v > 0 for v in sc["ratios"].values()), sc["ratios"]
    assert any(t["target"].startswith(">= 300 x the per-case SciPy process pool") for t in result["summary"]["targets"])
    # every registered system has its throughput rows and (the first) its gradient, none failed
    sy = result["systems"]
    # (the suite runs in its own process: the test systems other test files register here are not in it)
    builtins = {n for n in registry.names() if registry.get(n).system_type.__module__.startswith("towjax.")}
    assert {r["system"] for r in sy["throughput"]} == builtins
    assert all("error" not in r and r["statuses_ok"] == r["batch"] for r in sy["throughput"]), sy["throughput"]
    assert sy["gradient"] and all("error" not in r and r["ratio"] > 0 for r in sy["gradient"]), sy["gradient"]
    # cold then warm sweep: both ran, the warm one compiled less
    cc = result["compile_cache"]
    assert [r["returncode"] for r in cc["runs"]] == [0, 0], cc
    assert cc["warm_compile_s"] < cc["cold_compile_s"], cc


def math_finite(x: float) -> bool:
    return bool(np.isfinite(x))
