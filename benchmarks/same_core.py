"""Same-core baselines (issue 17): the baselines and the engine on the same cores, in one run.

A user with C cores would run the per-case SciPy cases in a process pool and split a NumPy batch
over processes; the engine splits its batch over C CPU devices (shard_map, as the sweep engine
runs a chunk). This module times, one after the other in the same run, each with its load record
(``load_monitor``):

- ``solve_ivp pool``: per-case ``solve_ivp`` (``baseline_numpy``, RK45, rtol = atol = 1e-6) over
  a ``ProcessPoolExecutor`` of C = ``len(os.sched_getaffinity(0))`` spawned workers (started and
  warmed before the clock starts), ``per_core`` cases per core, l' spread over [1, 3];
- ``solve_ivp serial``: the same cases one after the other in this process (one core);
- ``NumPy RK4 split``: the vectorised NumPy RK4 batch of B cases split into C contiguous parts,
  one per worker process, the same fixed step and simulated window;
- ``NumPy RK4 one process``: the whole batch in this process (one core);
- the engine: the suite's fixed-step engine path on C devices (a worker subprocess with
  ``--xla_force_host_platform_device_count=C``, shard_map over the case axis) and on the default
  single device in this process (the suite passes both in as callables).

Ratios are engine-on-C-cores against baseline-on-C-cores ("same cores", the headline) and, labelled
apart, against the one-core baselines (the suite's earlier headline).
"""

from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

# the independent NumPy model lives with the tests that check it (spawned workers inherit sys.path)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "reference_models"))
import baseline_numpy as bn  # noqa: E402
import load_monitor as lm  # noqa: E402
import numpy as np  # noqa: E402


def _timed_map(pool: Any, fn: Any, args: list[Any]) -> tuple[list[Any], float, dict[str, Any]]:
    """``pool.map(fn, args)`` timed, with its load record. The pool is still alive (its CPU time
    not reaped yet), so the tasks' own CPU time (each result's third item) is subtracted from
    what the record counts as other work."""
    mon = lm.Monitor()
    t0 = time.perf_counter()
    res = list(pool.map(fn, args))
    wall = time.perf_counter() - t0
    load = mon.stop()
    if load.get("other_cpu_s") is not None:
        load["other_cpu_s"] = max(0.0, load["other_cpu_s"] - sum(r[2] for r in res))
        load["other_cores"] = load["other_cpu_s"] / load["wall_s"]
        load["contended"] = bool(load["other_cores"] >= lm.CONTENDED_CORES)
    return res, wall, load


def _warm(_: int) -> int:
    import scipy.integrate  # noqa: F401 - import cost paid before the clock starts

    return os.getpid()


def _ivp_case(args: tuple[float, float]) -> tuple[float, int, float]:
    """(wall s, nfev, CPU s of this worker) of one solve_ivp case."""
    lp, t_end = args
    p = bn.make_params(length_over_L2=float(lp))
    c0, t0 = time.process_time(), time.perf_counter()
    r = bn.simulate_solve_ivp(p, t_end, 1.0)
    return time.perf_counter() - t0, int(r["nfev"]), time.process_time() - c0


def _rk4_part(args: tuple[np.ndarray, float, float]) -> tuple[float, bool, float]:
    """(wall s, all finite, CPU s of this worker, set-up included) of one part of the NumPy batch."""
    lps, window, dt = args
    c0 = time.process_time()
    pb = bn.stack_params([bn.make_params(length_over_L2=float(lp)) for lp in lps])
    y0 = bn.initial_state_batch(pb)
    t0 = time.perf_counter()
    out = bn.simulate_rk4_batch(pb, y0, window, dt, 1.0)
    finite = bool(all(np.all(np.isfinite(v)) for v in out["channels"].values()))
    return time.perf_counter() - t0, finite, time.process_time() - c0


def cores() -> int:
    return len(os.sched_getaffinity(0))


def row(path: str, cores_used: int, cases: int, sim_s: float, wall: float, load: dict, **extra) -> dict[str, Any]:
    return {"path": path, "cores": cores_used, "cases": cases, "simulated_s_per_case": sim_s, "wall_s": wall,
            "us_per_case_second": 1e6 * wall / (cases * sim_s),
            "case_seconds_per_wall_second": cases * sim_s / wall, "load": load, **extra}  # fmt: skip


def measure(cfg: dict, dt: float, engine_all_cores, engine_one_device) -> dict[str, Any]:
    """The same-core section. ``engine_all_cores(B, window) -> (us per case-second, record)`` and
    ``engine_one_device(B, window) -> us per case-second``."""
    C = cores()
    t_end = cfg["t_end"]
    B = max(C, cfg["same_core_batch"] // C * C)  # shard_map splits the batch evenly over the C devices
    n_ivp = C * cfg["same_core_ivp_per_core"]
    lps_ivp = np.linspace(1.0, 3.0, n_ivp) if n_ivp > 1 else np.array([2.0])
    lps_rk = np.linspace(1.0, 3.0, B) if B > 1 else np.array([2.0])
    window = float(min(t_end, cfg["same_core_numpy_window_s"]))
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # the workers' NumPy: one thread each, C processes
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=C, mp_context=get_context("spawn")) as pool:
        pids = set(pool.map(_warm, range(4 * C)))
        res, wall, load = _timed_map(pool, _ivp_case, [(lp, t_end) for lp in lps_ivp])
        rows.append(row("solve_ivp (NumPy, RK45, per case), process pool", C, n_ivp, t_end, wall, load,
                        workers=len(pids), nfev=[r[1] for r in res]))  # fmt: skip
        parts = [p for p in np.array_split(lps_rk, C) if len(p)]
        res, wall, load = _timed_map(pool, _rk4_part, [(p, window, dt) for p in parts])
        rows.append(row("NumPy RK4 batch, split over processes", len(parts), B, window, wall, load, dt_s=dt,
                        all_finite=all(r[1] for r in res)))  # fmt: skip
    # one core: the same work in this process
    (res, load) = lm.measured(lambda: [_ivp_case((lp, t_end)) for lp in lps_ivp])
    rows.append(row("solve_ivp (NumPy, RK45, per case), serial", 1, n_ivp, t_end, sum(r[0] for r in res), load))
    (res, load) = lm.measured(_rk4_part, (lps_rk, window, dt))
    rows.append(row("NumPy RK4 batch, one process", 1, B, window, res[0], load, dt_s=dt, all_finite=res[1]))
    eng_window = float(min(t_end, cfg["same_core_engine_window_s"]))
    mon = lm.Monitor()
    us_all, rec = engine_all_cores(B, eng_window)
    load = mon.stop()
    wall_all = (us_all or float("nan")) * 1e-6 * B * eng_window
    rows.append(row(f"towjax engine (fixed-step RK4), {C} CPU devices (shard_map)", C, B, eng_window, wall_all, load,
                    dt_s=dt, worker=rec))  # fmt: skip
    mon = lm.Monitor()
    us_one = engine_one_device(B, eng_window)
    load = mon.stop()
    rows.append(row("towjax engine (fixed-step RK4), default single device", 1, B, eng_window,
                    us_one * 1e-6 * B * eng_window, load, dt_s=dt))  # fmt: skip
    by = {r["path"]: r["us_per_case_second"] for r in rows}
    eng = rows[-2]["us_per_case_second"]
    out: dict[str, Any] = {"cores": C, "batch": B, "t_end_s": t_end, "numpy_window_s": window,
                           "engine_window_s": eng_window, "rows": rows}  # fmt: skip
    out["ratios"] = {
        "same_cores_vs_solve_ivp_pool": by["solve_ivp (NumPy, RK45, per case), process pool"] / eng,
        "same_cores_vs_numpy_split": by["NumPy RK4 batch, split over processes"] / eng,
        "engine_all_cores_vs_one_core_solve_ivp": by["solve_ivp (NumPy, RK45, per case), serial"] / eng,
        "engine_all_cores_vs_one_core_numpy": by["NumPy RK4 batch, one process"] / eng,
        "one_core_each_vs_solve_ivp": by["solve_ivp (NumPy, RK45, per case), serial"] / rows[-1]["us_per_case_second"],
        "one_core_each_vs_numpy": by["NumPy RK4 batch, one process"] / rows[-1]["us_per_case_second"],
    }  # fmt: skip
    out["contended"] = any(bool(r["load"].get("contended")) for r in rows)
    return out


def markdown(sec: dict[str, Any], fmt) -> list[str]:
    r = sec["ratios"]
    busy = " -- CONTENDED: other work held a core" if sec["contended"] else ""
    L = ["", f"Same cores ({sec['cores']} cores, batch {sec['batch']:,} for the batched paths; solve_ivp "
         f"{sec['t_end_s']:g} s per case, NumPy RK4 {sec['numpy_window_s']:g} s, engine "
         f"{sec['engine_window_s']:g} s simulated){busy}:", "",
         "| path | cores | cases | us/case-s | case-s per wall-s | load 1 min start/end | other cores | contended |",
         "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for x in sec["rows"]:
        ld = x["load"]
        L.append(f"| {x['path']} | {x['cores']} | {x['cases']:,} | {fmt(x['us_per_case_second'])} | "
                 f"{fmt(x['case_seconds_per_wall_second'])} | {ld['load_1min_start']:.2f}/{ld['load_1min_end']:.2f} | "
                 f"{fmt(ld.get('other_cores'))} | {'**yes**' if ld.get('contended') else 'no'} |")  # fmt: skip
    L += ["", f"Engine on all {sec['cores']} cores against the baselines on the same cores (headline): "
          f"{fmt(r['same_cores_vs_solve_ivp_pool'])} x the solve_ivp pool, {fmt(r['same_cores_vs_numpy_split'])} x "
          f"the split NumPy batch. Labelled apart: against the one-core baselines "
          f"{fmt(r['engine_all_cores_vs_one_core_solve_ivp'])} x solve_ivp and "
          f"{fmt(r['engine_all_cores_vs_one_core_numpy'])} x NumPy; one core each (engine on its default single "
          f"device) {fmt(r['one_core_each_vs_solve_ivp'])} x and {fmt(r['one_core_each_vs_numpy'])} x."]  # fmt: skip
    return L
