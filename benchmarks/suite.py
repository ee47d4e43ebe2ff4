"""Benchmark suite of towjax (issue 6): throughput, scaling, baselines, arithmetic bound, gradient
cost and two host devices, measured in one run on this machine, reported as ratios.

    python benchmarks/suite.py [--quick] [--sizes 1,10,100,1000,10000] [--out DIR]

Writes DIR/suite.json and DIR/suite.md (default DIR = benchmarks/results), every result stamped
with the machine, the versions and the command. Sections, in this order:

1. agreement (before any timing): the NumPy baseline (``tests/reference_models/baseline_numpy.py``, written from the
   paper independently of towjax) integrated by SciPy's solve_ivp against towjax's diffrax run of
   the default case; the NumPy RK4 batch against solve_ivp; the hand-written JAX RK4 scan against
   diffrax (l' = 1, 2, 3); float32 against float64 (towjax under ``jax.enable_x64(False)``);
   the RK4 step against the line's fastest mode (eigenvalues along the stiffest case).
2. throughput for each batch size: wall time per simulated case-second, case-seconds per wall
   second and wall time per 650 s case, for per-case solve_ivp, the vectorised NumPy RK4 batch,
   towjax's vmapped adaptive diffrax (simulate_and_measure_batch), a loop of single diffrax runs,
   and the vmapped lax.scan RK4 over towjax's vector field; float64 and float32; compile time
   apart; peak memory (XLA buffers, ru_maxrss, tracemalloc for NumPy).
3. cost against the towline node count N.
4. the arithmetic bound: operations of one right-hand side and one RK4 step, this machine's rate
   for each class, the achieved fraction.
5. the gradient's cost: jax.grad of the mean tug-end tension w.r.t. the autopilot gain G1,
   against one forward run.
6. two host devices (a subprocess with --xla_force_host_platform_device_count=2), the batch
   sharded over them, and one pinned core, against the default single device.
7. same cores (``same_core.py``, issue 17): per-case solve_ivp over a process pool of all usable
   cores, the NumPy RK4 batch split over the same cores (processes), and the engine split over
   as many CPU devices, in the same run; the one-core baselines beside them, labelled. The
   headline targets are the same-core ratios.
8. every registered system (``systems_bench.py``): throughput against batch size, compile time,
   memory and the cost of one gradient, through the same code (a new system gets its rows by
   registering).
9. compile time cold and warm (``compile_cache.py``): ``towjax sweep sweeps/quick.toml`` twice in
   fresh processes sharing an empty persistent compilation cache.

Every measurement of sections 7-9 (and the whole run, ``meta.load``) carries a load record
(``load_monitor.py``): the 1-min load average at its start and end and the CPU time that other
processes took over it (``/proc/stat`` minus our own); a measurement during which other work
held half a core or more is marked ``contended: true`` (and **contended** in suite.md).

Cases: a batch of B cases is the default scenario (2B, SL 0.66, N 30, 650 s) with l' spread
evenly over [1, 3]; B = 1 is the default case (l' = 2). Where a measurement would exceed
--budget-s it is shortened (fixed-step paths: a shorter simulated window, exact per step) or
extrapolated from a smaller batch (adaptive paths); the result says so in ``extrapolated``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
# the independent NumPy model lives with the tests that check it (tests/reference_models/)
sys.path[:0] = [str(HERE), str(HERE.parent / "tests" / "reference_models")]
from report import write_report  # noqa: E402

WORKER_ENV = "TOWJAX_SUITE_WORKER"
SHARD_MAP_CONFIG = "sharded over {n} devices (shard_map, as the sweep engine runs a chunk)"
if __name__ == "__main__" and os.environ.get(WORKER_ENV) == "one-core":
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # before jax starts its threads

import baseline_numpy as bn  # noqa: E402
import compile_cache  # noqa: E402
import equinox as eqx  # noqa: E402
import jax  # noqa: E402
import jax_paths as jp  # noqa: E402
import load_monitor as lm  # noqa: E402
import numpy as np  # noqa: E402
import same_core  # noqa: E402
import systems_bench  # noqa: E402

import towjax  # noqa: E402
from towjax.analysis.run import simulate_and_measure, simulate_and_measure_batch  # noqa: E402
from towjax.systems import tug_towline_barge as ttb  # noqa: E402
from towjax.systems.tug_towline_barge.propulsion import FIRST_READING  # noqa: E402
from towjax.systems.tug_towline_barge.scenario import build_case as _build_case  # noqa: E402


def build_case(config=None, overrides=None):
    """``towjax.systems.tug_towline_barge.scenario.build_case`` with towjax's first propulsion (``FIRST_READING``): the
    NumPy baseline implements that model, and the suite's published numbers were measured with it."""
    return _build_case(config, [*FIRST_READING, *(overrides or [])])


jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

L2 = 60.96  # barge length [m] (Table 1); l = l' L2


def VF(y: Any, system: Any) -> Any:
    """towjax's vector field at t = 0 (it does not depend on t)."""
    return ttb.vector_field(0.0, y, system)


PAPER_T_END = 650.0
DT_CANDIDATES = tuple(1.0 / k for k in range(1, 201))  # steps that divide the 1 s save interval

# Tolerances of the agreement checks, each with its reason (also written into the results).
TOL = {
    "ivp_vs_towjax_trace": (
        1e-4,
        "both integrate the same ODE with 5th-order adaptive RK at rtol = atol = 1e-6; "
        "max |difference| over the first 100 s of psi1, psi2, Y2, delta1, u1 relative to the "
        "signal's max |value| (observed ~1e-6)",
    ),
    "ivp_vs_towjax_tension": (
        1e-3,
        "the tension carries the line's fast (~1.4 Hz) mode, resolved only to the "
        "integrators' tolerance (observed ~1e-4)",
    ),
    "ivp_vs_towjax_metrics": (
        1e-3,
        "650 s Table 5 metrics, relative; the slewing limit cycle is sensitive to "
        "phase, so errors grow along the run (observed <= 2e-5)",
    ),
    "rk4_vs_adaptive_metrics": (
        2e-3,
        "fixed-step RK4 at the chosen dt against rtol 1e-6 adaptive: the slow "
        "slewing dynamics are resolved to ~1e-5; the tension peak carries the "
        "fast line mode",
    ),
    "float32_slewing": (
        5e-2,
        "float32 (eps 1.2e-7) through ~4,500 steps of a phase-sensitive limit cycle: the barge's "
        "slewing metrics (u1 mean, psi2 and Y2 amplitude, psi2 period, mean tensions); observed up to "
        "2.5 % (Y2, l' = 1, RK4) at 650 s. A broken float32 path would be off by O(1)",
    ),
    "float32_tug": (
        2e-1,
        "float32: the tug's small excursions (psi1, Y1, delta1 amplitudes) are impulses from the "
        "slewing barge and move most with roundoff; observed up to 9 % (psi1, l' = 1, RK4) at 650 s",
    ),
    "rhs_initial_state": (1e-9, "same equations, same state: rounding only"),
}
TUG_METRICS = ("psi1_amplitude", "delta1_amplitude", "Y1_amplitude")
TOL_METRICS = ("u1_mean", "psi1_amplitude", "psi2_amplitude", "delta1_amplitude", "Y1_amplitude",
               "Y2_amplitude", "psi2_period", "tension_tug_mean", "tension_barge_mean")  # fmt: skip


# ------------------------------------------------------------------------------------------
# Small helpers
# ------------------------------------------------------------------------------------------


def log(*a: Any) -> None:
    print(*a, file=sys.stderr, flush=True)


def block(x: Any) -> Any:
    return jax.block_until_ready(x)


_COMPILED: dict[tuple, tuple[Any, float]] = {}


def compiled(key: tuple, lower) -> tuple[Any, float]:
    """(executable, seconds to trace + compile it), compiled once per key in this process.

    XLA compiles take seconds each here, so the agreement checks and the measurements share the
    executables of identical shapes (the compile time reported is that of the first compile).
    """
    if key not in _COMPILED:
        t0 = time.perf_counter()
        exe = lower().compile()
        _COMPILED[key] = (exe, time.perf_counter() - t0)
    return _COMPILED[key]


def diffrax_single(t_end: float, dtype=np.float64, n_nodes: int = 30):
    """(case, executable of simulate_and_measure, compile s) for one case, reused across l'."""
    with jax.enable_x64(True):  # towjax builds its cases in float64 (called under enable_x64(False) for float32)
        c = build_case(overrides=[f"towline.nodes={n_nodes}", f"simulation.t_end_s={t_end}"])
    s, y = jp.cast_tree(c.system, dtype), jp.cast_tree(c.initial_state, dtype)
    ws = np.asarray(c.window_start, dtype=dtype)
    exe, tc = compiled(("diffrax_single", np.dtype(dtype).name, n_nodes, t_end),
                       lambda: simulate_and_measure.lower(s, y, ws, c.options))  # fmt: skip
    return c, exe, tc


def scan_batch_exe(S, Y, ws, t_end: float, dt: float, dtype, chunk: int | None = None,
                   legacy: bool = False) -> tuple[Any, float]:  # fmt: skip
    B = int(np.shape(jax.tree.leaves(Y)[0])[0])
    N = int(np.shape(Y.q)[1]) - 5
    if chunk:
        return compiled(("scan_chunked", np.dtype(dtype).name, B, N, t_end, dt, chunk, legacy),
                        lambda: jp.rk4_batch_chunked.lower(S, Y, ws, t_end=t_end, dt=dt, chunk=chunk,
                                                           legacy=legacy))  # fmt: skip
    return compiled(("scan", np.dtype(dtype).name, B, N, t_end, dt),
                    lambda: jp.rk4_batch.lower(S, Y, ws, t_end=t_end, dt=dt))  # fmt: skip


def rss_mb() -> float:
    """Peak resident memory of this process so far [MiB] (ru_maxrss is in KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def lengths(batch: int) -> np.ndarray:
    """l' of the cases of a batch: the default 2.0 alone, else spread evenly over [1, 3]."""
    return np.array([2.0]) if batch == 1 else np.linspace(1.0, 3.0, batch)


def timed(fn, *args, min_total: float = 1.0, max_repeats: int = 3) -> tuple[float, Any]:
    """Best wall time [s] of fn(*args) (blocked); repeated while the total stays under min_total."""
    best, out, total, k = math.inf, None, 0.0, 0
    while k < max_repeats and (k == 0 or total < min_total):
        t0 = time.perf_counter()
        out = block(fn(*args))
        dt = time.perf_counter() - t0
        best, total, k = min(best, dt), total + dt, k + 1
    return best, out


def rel_metric_errors(a: dict, b: dict, keys=TOL_METRICS) -> dict[str, float]:
    """|a / b - 1| for each metric (b the reference); 0 where both are NaN (e.g. no period in a
    short run), inf where only one is."""
    out = {}
    for k in keys:
        x, y = float(a[k]), float(b[k])
        out[k] = 0.0 if (math.isnan(x) and math.isnan(y)) else (abs(x / y - 1.0) if y else abs(x - y))
        if math.isnan(out[k]):
            out[k] = math.inf
    return out


def trace_errors(a: dict, b: dict, n: int, keys) -> dict[str, float]:
    """max |a - b| / max |b| over the first n samples of each channel."""
    return {k: float(np.max(np.abs(np.asarray(a[k])[:n] - np.asarray(b[k])[:n])) /
                     max(np.max(np.abs(np.asarray(b[k])[:n])), 1e-300)) for k in keys}  # fmt: skip


def check(name: str, errors: dict[str, float], tol_key: str, gate: bool = True) -> dict[str, Any]:
    """One agreement check: the worst error against the tolerance ``TOL[tol_key]``. Checks with
    ``gate`` (the float64 physics) decide the suite's exit code; float32 ones are reported."""
    tol, why = TOL[tol_key]
    worst = max(errors.values()) if errors else 0.0
    return {"check": name, "ok": bool(worst <= tol), "worst": worst, "tolerance": tol, "reason": why,
            "errors": errors, "gates_exit_code": gate}  # fmt: skip


def float32_checks(name: str, a: dict, b: dict) -> list[dict[str, Any]]:
    """float32 metrics ``a`` against float64 ``b``: the barge's slewing and the tug's excursions."""
    err = rel_metric_errors(a, b)
    tug = {k: v for k, v in err.items() if k in TUG_METRICS}
    slew = {k: v for k, v in err.items() if k not in TUG_METRICS}
    return [check(f"{name}, slewing metrics", slew, "float32_slewing", gate=False),
            check(f"{name}, tug excursions", tug, "float32_tug", gate=False)]  # fmt: skip


def stamp(args: argparse.Namespace) -> dict[str, Any]:
    import diffrax
    import jaxlib
    import scipy

    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "command": "python benchmarks/suite.py " + " ".join(args.argv),
        "date_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "machine": {
            "platform": platform.platform(), "cpu": model or platform.processor(), "cpus": os.cpu_count(),
            "cpus_usable": len(os.sched_getaffinity(0)), "load_average_start": list(os.getloadavg()),
            "devices": [str(d) for d in jax.devices()], "XLA_FLAGS": os.environ.get("XLA_FLAGS", ""),
        },
        "versions": {
            "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
            "jax": jax.__version__, "jaxlib": jaxlib.__version__, "diffrax": diffrax.__version__,
            "equinox": eqx.__version__, "towjax": towjax.__version__,
        },
    }  # fmt: skip


# ------------------------------------------------------------------------------------------
# Cases
# ------------------------------------------------------------------------------------------


def towjax_batch(lps: np.ndarray, n_nodes: int = 30, t_end: float = PAPER_T_END):
    """(base case, stacked systems, stacked initial states) for the l' values ``lps``.

    Built once from the default case with the towline length leaf replaced, and the initial
    states (straight-towing speed, line at 10 deg) computed vmapped, because build_case costs
    ~20 ms per case; checked equal to build_case at both ends of the batch.
    """
    base = build_case(overrides=[f"towline.nodes={n_nodes}", f"simulation.t_end_s={t_end}"])
    B = len(lps)
    systems = jax.tree.map(lambda x: np.repeat(np.asarray(x)[None], B, axis=0), base.system)
    systems = eqx.tree_at(lambda s: s.towline.length, systems, np.asarray(lps, dtype=float) * L2)
    angle = math.radians(float(base.config["initial"]["line_angle_deg"]))
    y0s = _initial_states(systems, angle)
    y0s = jax.tree.map(np.asarray, y0s)
    for i in sorted({0, B - 1}):
        ref = build_case(overrides=[f"towline.nodes={n_nodes}", f"towline.length_over_L2={lps[i]}"])
        for a, b in zip(jax.tree.leaves((ref.system, ref.initial_state)),
                        jax.tree.leaves(jax.tree.map(lambda x, i=i: x[i], (systems, y0s))), strict=True):  # fmt: skip
            if not np.allclose(np.asarray(a), np.asarray(b), rtol=1e-12, atol=1e-12):
                raise AssertionError(f"batched case {i} differs from build_case")
    return base, systems, y0s


@jax.jit
def _initial_states(systems: Any, angle: float) -> Any:
    """Straight-towing speed and initial state of every case of a stacked batch."""
    speeds = jax.vmap(ttb.straight_towing_speed)(systems)
    return jax.vmap(lambda s, U: ttb.initial_state(s, U, angle))(systems, speeds)


def numpy_batch(lps: np.ndarray, n_nodes: int = 30) -> tuple[dict, np.ndarray]:
    """(parameter batch, initial states (B, 2n+1)) of the NumPy baseline for the l' values."""
    pb = bn.stack_params([bn.make_params(length_over_L2=float(lp), n_nodes=n_nodes) for lp in lps])
    return pb, bn.initial_state_batch(pb)


def take(tree: Any, i: int) -> Any:
    return jax.tree.map(lambda x: np.asarray(x)[i], tree)


# ------------------------------------------------------------------------------------------
# 1. Agreement
# ------------------------------------------------------------------------------------------


def jacobian_fd(y: np.ndarray, p: dict) -> np.ndarray:
    """Central-difference Jacobian of the NumPy right-hand side (for the step-size analysis)."""
    n = y.size
    J = np.empty((n, n))
    for k in range(n):
        h = 1e-6 * max(1.0, abs(y[k]))
        e = np.zeros(n)
        e[k] = h
        J[:, k] = (bn.rhs(0.0, y + e, p) - bn.rhs(0.0, y - e, p)) / (2 * h)
    return J


def step_limit(states: np.ndarray, p: dict, every: int) -> dict[str, Any]:
    """Classical RK4's stable step [s] at states (2n+1, n_save) sampled every ``every`` samples."""
    limits, lam_max = [], 0.0
    for k in range(0, states.shape[1], every):
        ev = np.linalg.eigvals(jacobian_fd(states[:, k], p))
        lam_max = max(lam_max, float(np.max(np.abs(ev))))
        limits.append(jp.rk4_stability_limit(ev))
    return {"dt_stable_s": float(min(limits)), "max_abs_eigenvalue_per_s": lam_max,
            "dt_stable_at_start_s": float(limits[0]), "states_sampled": len(limits)}  # fmt: skip


def choose_dt(dt_stable: float, safety: float) -> float:
    """Largest candidate step (a divisor of the 1 s save interval) <= safety * dt_stable."""
    for dt in DT_CANDIDATES:
        if dt <= safety * dt_stable:
            return dt
    return DT_CANDIDATES[-1]


def agreement(cfg: dict, R: dict) -> dict[str, Any]:
    t_end = cfg["t_end"]
    T0 = time.perf_counter()
    out: dict[str, Any] = {"checks": []}
    n_trace = int(min(100.0, t_end)) + 1

    # (a) NumPy right-hand side against towjax's vector field at the initial state
    base = build_case(overrides=[f"simulation.t_end_s={t_end}"])
    p = bn.make_params()
    y0_np = bn.initial_state(p)
    y0_tj = jp.flatten_state(base.initial_state)
    d_np = bn.rhs(0.0, y0_np, p)
    vf_exe, _ = compiled(("vf_single", 30), lambda: jax.jit(VF).lower(base.initial_state, base.system))
    d_tj = jp.flatten_state(vf_exe(base.initial_state, base.system))
    scale = np.max(np.abs(d_tj))
    out["checks"].append(check("NumPy rhs vs towjax vector_field at the initial state (max |diff| / max |f|)",
                               {"initial_state": float(np.max(np.abs(y0_np - y0_tj))),
                                "rhs": float(np.max(np.abs(d_np - d_tj)) / scale)}, "rhs_initial_state"))  # fmt: skip

    log(f"    (a) rhs check  {time.perf_counter() - T0:.1f} s")
    # (b) solve_ivp (NumPy, RK45) against towjax (diffrax Tsit5), default case
    t0 = time.perf_counter()
    ivp = bn.simulate_solve_ivp(p, t_end, 1.0)
    t_ivp = time.perf_counter() - t0
    _, single, t_tj_compile = diffrax_single(t_end)
    t0 = time.perf_counter()
    traj, m_tj = block(single(base.system, base.initial_state, base.window_start))
    t_tj_run = time.perf_counter() - t0
    ch_tj = {k: np.asarray(v) for k, v in traj.channels.items()}
    m_tj = {k: float(v) for k, v in m_tj.items()}
    m_ivp = bn.metrics(ivp["t"], ivp["channels"])
    R["single"] = {"ivp_wall_s": t_ivp, "ivp_nfev": ivp["nfev"], "towjax_compile_s": t_tj_compile,
                   "towjax_run_s": t_tj_run, "towjax_steps": int(traj.num_steps)}  # fmt: skip
    keys = ("psi1", "psi2", "Y2", "delta1", "u1")
    out["checks"].append(
        check(
            f"solve_ivp vs towjax, first {n_trace - 1} s traces",
            trace_errors(ivp["channels"], ch_tj, n_trace, keys),
            "ivp_vs_towjax_trace",
        )
    )
    out["checks"].append(check(f"solve_ivp vs towjax, first {n_trace - 1} s tension",
                               trace_errors(ivp["channels"], ch_tj, n_trace, ("tension_tug", "tension_barge")),
                               "ivp_vs_towjax_tension"))  # fmt: skip
    out["checks"].append(
        check(f"solve_ivp vs towjax, {t_end:g} s metrics", rel_metric_errors(m_ivp, m_tj), "ivp_vs_towjax_metrics")
    )
    out["default_case_metrics"] = {"towjax": m_tj, "solve_ivp": m_ivp}

    log(f"    (b) solve_ivp vs towjax  {time.perf_counter() - T0:.1f} s")
    # (c) step size of the fixed-step paths: eigenvalues along the stiffest case (l' = 1)
    p1 = bn.make_params(length_over_L2=1.0)
    t0 = time.perf_counter()
    ivp1 = bn.simulate_solve_ivp(p1, t_end, 1.0)
    R["ivp_sample"] = [(2.0, t_ivp, ivp["nfev"]), (1.0, time.perf_counter() - t0, ivp1["nfev"])]
    lim = step_limit(ivp1["states"], p1, every=max(1, int(t_end // cfg["eig_samples"])))
    dt = choose_dt(lim["dt_stable_s"], cfg["dt_safety"])
    lim.update({"case": "l' = 1 (stiffest), N = 30, along its solve_ivp trajectory", "safety": cfg["dt_safety"],
                "dt_chosen_s": dt})  # fmt: skip
    out["step_size"] = lim
    R["dt"] = dt
    R["dt_ratio_traj_to_start"] = lim["dt_stable_s"] / lim["dt_stable_at_start_s"]

    log(f"    (c) step size  {time.perf_counter() - T0:.1f} s")
    # (d) NumPy RK4 batch (float64 and float32) against solve_ivp, default case
    rk = bn.simulate_rk4_batch(bn.stack_params([p]), y0_np[None], t_end, dt, 1.0)
    m_rk = bn.metrics(rk["t"], {k: v[:, 0] for k, v in rk["channels"].items()})
    out["checks"].append(check(f"NumPy RK4 (dt {dt:.4g} s, float64) vs solve_ivp, metrics",
                               rel_metric_errors(m_rk, m_ivp), "rk4_vs_adaptive_metrics"))  # fmt: skip
    rk32 = bn.simulate_rk4_batch(bn.stack_params([p]), y0_np[None], t_end, dt, 1.0, dtype=np.float32)
    m_rk32 = bn.metrics(rk32["t"], {k: v[:, 0].astype(float) for k, v in rk32["channels"].items()})
    out["checks"] += float32_checks("NumPy RK4 float32 vs float64", m_rk32, m_rk)

    log(f"    (d) NumPy RK4  {time.perf_counter() - T0:.1f} s")
    # (e) JAX scan RK4 (one vmapped batch) against single diffrax runs, l' = 1, 2, 3; float32
    # (towjax traced under jax.enable_x64(False)) against float64 for both
    lps = np.array([1.0, 2.0, 3.0])
    b3, S3, Y3 = towjax_batch(lps, t_end=t_end)
    md = [block(single(take(S3, i), take(Y3, i), b3.window_start))[1] for i in range(len(lps))]
    log(f"    (e) diffrax single runs  {time.perf_counter() - T0:.1f} s")
    exe, _ = scan_batch_exe(S3, Y3, b3.window_start, t_end, dt, np.float64)
    _, ms = block(exe(S3, Y3, b3.window_start))
    log(f"    (e) scan float64  {time.perf_counter() - T0:.1f} s")
    for i, lp in enumerate(lps):
        out["checks"].append(
            check(
                f"JAX scan RK4 (dt {dt:.4g} s) vs diffrax, l' = {lp:g}, metrics",
                rel_metric_errors(take(ms, i), md[i]),
                "rk4_vs_adaptive_metrics",
            )
        )
    if cfg["jax_f32"]:
        with jax.enable_x64(False):
            S32, Y32 = jp.cast_tree(S3, np.float32), jp.cast_tree(Y3, np.float32)
            ws32 = np.float32(b3.window_start)
            exe32, _ = scan_batch_exe(S32, Y32, ws32, t_end, dt, np.float32)
            ch32, ms32 = block(exe32(S32, Y32, ws32))
            out["float32_channel_dtypes"] = sorted({str(v.dtype) for v in jax.tree.leaves(ch32)})
            for i, lp in enumerate(lps):
                out["checks"] += float32_checks(
                    f"JAX scan RK4 float32 vs float64, l' = {lp:g}", take(ms32, i), take(ms, i)
                )
            if cfg["diffrax_f32"]:
                _, single32, _ = diffrax_single(t_end, np.float32)
                statuses = []
                for i, lp in enumerate(lps):
                    tr32, md32 = block(single32(take(S32, i), take(Y32, i), ws32))
                    statuses.append(int(tr32.status))
                    out["checks"] += float32_checks(f"towjax diffrax float32 vs float64, l' = {lp:g}", md32, md[i])
                out["float32_diffrax_statuses"] = statuses
    out["all_ok"] = all(c["ok"] for c in out["checks"] if c["gates_exit_code"])
    out["float32_ok"] = all(c["ok"] for c in out["checks"] if not c["gates_exit_code"])
    return out


# ------------------------------------------------------------------------------------------
# 2. Throughput
# ------------------------------------------------------------------------------------------


def result(path: str, dtype: str, batch: int, run_s: float, sim_s: float, t_end: float, **extra) -> dict[str, Any]:
    """One throughput row: run_s wall seconds for ``batch`` cases of ``sim_s`` simulated seconds."""
    case_seconds = batch * sim_s
    row = {
        "path": path, "dtype": dtype, "batch": batch, "run_s": run_s, "simulated_s_per_case": sim_s,
        "us_per_case_second": 1e6 * run_s / case_seconds,
        "case_seconds_per_wall_second": case_seconds / run_s,
        "wall_per_case_s": run_s / batch * (t_end / sim_s),
        "batch_wall_s": run_s * (t_end / sim_s),
        "peak_rss_mib": rss_mb(),
    }  # fmt: skip
    row.update(extra)
    return row


def measure_solve_ivp(cfg: dict, R: dict) -> list[dict]:
    """Per-case solve_ivp: the cases timed in the agreement section (l' = 2 and 1) plus l' = 3."""
    t_end = cfg["t_end"]
    samples = list(R["ivp_sample"])
    if not cfg["quick"]:
        p3 = bn.make_params(length_over_L2=3.0)
        t0 = time.perf_counter()
        r = bn.simulate_solve_ivp(p3, t_end, 1.0)
        samples.append((3.0, time.perf_counter() - t0, r["nfev"]))
    per_case = float(np.mean([s[1] for s in samples]))
    tracemalloc.start()
    bn.simulate_solve_ivp(bn.make_params(), min(t_end, 5.0), 1.0)
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    rows = []
    for B in cfg["sizes"]:
        rows.append(result("solve_ivp (NumPy, RK45, per case)", "float64", B, per_case * B, t_end, t_end,
                           compile_s=0.0, tracemalloc_peak_mib=peak,
                           extrapolated=f"mean of {len(samples)} timed cases (l' = "
                           f"{', '.join(f'{s[0]:g}' for s in samples)}) times {B}",
                           nfev=[s[2] for s in samples]))  # fmt: skip
    return rows


def measure_numpy_rk4(cfg: dict, R: dict, B: int, dtype) -> dict:
    t_end, dt, budget = cfg["t_end"], R["dt"], cfg["budget_s"]
    pb, y0 = numpy_batch(lengths(B))
    probe = 2.0
    t0 = time.perf_counter()
    bn.simulate_rk4_batch(pb, y0, probe, dt, 1.0, dtype=dtype)
    est = (time.perf_counter() - t0) / probe  # wall per simulated second
    window = float(min(t_end, max(probe, math.floor(min(budget, cfg["numpy_window_s"] * est) / est))))
    t0 = time.perf_counter()
    out = bn.simulate_rk4_batch(pb, y0, window, dt, 1.0, dtype=dtype)
    run = time.perf_counter() - t0
    tracemalloc.start()
    bn.simulate_rk4_batch(pb, y0, 1.0, dt, 1.0, dtype=dtype)
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    finite = bool(all(np.all(np.isfinite(v)) for v in out["channels"].values()))
    return result(
        "NumPy RK4 batch (vectorised)",
        np.dtype(dtype).name,
        B,
        run,
        window,
        t_end,
        compile_s=0.0,
        dt_s=dt,
        tracemalloc_peak_mib=peak,
        all_finite=finite,
        extrapolated=None if window >= t_end else f"fixed step: {window:g} s of {t_end:g} s simulated",
    )


def estimate(rows: list[dict], path: str, dtype: str) -> float | None:
    """Wall per case of the largest batch already measured for this path and dtype."""
    done = [r for r in rows if r["path"] == path and r["dtype"] == dtype and not r.get("extrapolated")]
    return max(done, key=lambda r: r["batch"])["wall_per_case_s"] if done else None


def measure_diffrax(cfg: dict, B: int, dtype, rows: list[dict]) -> dict:
    """towjax's vmapped adaptive Tsit5 (simulate_and_measure_batch), full t_end."""
    t_end, name = cfg["t_end"], "towjax diffrax Tsit5 adaptive (vmapped)"
    dname = np.dtype(dtype).name
    prev = estimate(rows, name, dname)
    if prev is not None and prev * B > cfg["budget_s"]:
        src = max((r for r in rows if r["path"] == name and r["dtype"] == dname and not r.get("extrapolated")),
                  key=lambda r: r["batch"])  # fmt: skip
        row = dict(src)
        row.update(batch=B, run_s=src["wall_per_case_s"] * B, batch_wall_s=src["wall_per_case_s"] * B,
                   extrapolated=f"per-case cost of batch {src['batch']} times {B} (over the {cfg['budget_s']:g} s "
                   "budget)")  # fmt: skip
        return row
    base, S, Y = towjax_batch(lengths(B), t_end=t_end)
    with jax.enable_x64(dtype == np.float64):
        S, Y = jp.cast_tree(S, dtype), jp.cast_tree(Y, dtype)
        ws = np.asarray(base.window_start, dtype=dtype)
        comp, tc = compiled(("diffrax_batch", dname, B, t_end),
                            lambda: simulate_and_measure_batch.lower(S, Y, ws, base.options))  # fmt: skip
        run, (traj, _) = timed(comp, S, Y, ws)
    return result(name, dname, B, run, t_end, t_end, compile_s=tc, xla_buffers_mib=_mib(jp.memory_bytes(comp)),
                  max_steps=int(np.max(traj.num_steps)), statuses_ok=int(np.sum(np.asarray(traj.status) == 0)),
                  extrapolated=None)  # fmt: skip


def _mib(b: int | None) -> float | None:
    return None if b is None else b / 2**20


def measure_diffrax_loop(cfg: dict, R: dict) -> list[dict]:
    """A Python loop of single jitted diffrax runs (no vmap), timed on l' = 1, 2, 3."""
    t_end, rows = cfg["t_end"], []
    _, comp, tc = diffrax_single(t_end)
    times, steps = [], []
    for lp in (1.0, 2.0, 3.0):
        c = build_case(overrides=[f"simulation.t_end_s={t_end}", f"towline.length_over_L2={lp}"])
        t, (traj, _) = timed(comp, c.system, c.initial_state, c.window_start)
        times.append(t)
        steps.append(int(traj.num_steps))
    per_case = float(np.mean(times))
    for B in cfg["sizes"]:
        rows.append(result("towjax diffrax Tsit5 adaptive (loop of single cases)", "float64", B, per_case * B, t_end,
                           t_end, compile_s=tc, steps=steps,
                           extrapolated=f"mean of 3 timed cases (l' = 1, 2, 3) times {B}"))  # fmt: skip
    return rows


ENGINE_PATH = "JAX lax.scan RK4: towjax engine (fixed_step, case axis last)"
VMAPPED_PATH = "JAX lax.scan RK4 vmapped, lax.map over chunks of {chunk}"
LEGACY_SUFFIX = " (before: pre-issue-6 right-hand side)"


def measure_scan(cfg: dict, R: dict, B: int, dtype, n_nodes: int = 30, dt: float | None = None,
                 window: float | None = None, chunk: int | None = None, legacy: bool = False) -> dict:  # fmt: skip
    """The engine's fixed-step RK4 (``chunk`` None) or the per-case RK4 vmapped within chunks of
    ``chunk`` cases (``legacy``: with the pre-issue-6 right-hand side); a shorter simulated window
    if over budget."""
    t_end, dt = cfg["t_end"], dt or R["dt"]
    dname = np.dtype(dtype).name
    base, S, Y = towjax_batch(lengths(B), n_nodes=n_nodes, t_end=t_end)
    key = f"{dname}/N{n_nodes}/{chunk}/{legacy}"
    per = R.setdefault("scan_rate", {}).get(key)  # wall per case-second of an earlier measurement
    with jax.enable_x64(dtype == np.float64):
        S, Y = jp.cast_tree(S, dtype), jp.cast_tree(Y, dtype)
        ws = np.asarray(base.window_start, dtype=dtype)
        unknown = per is None and B >= 100
        grows = per is not None and B >= 1000 and per * B * t_end > 0.1 * cfg["budget_s"]
        if window is None and (unknown or grows):
            probe_exe, _ = scan_batch_exe(S, Y, ws, 2.0, dt, dtype, chunk, legacy)  # per-case cost grows with B
            probe, _ = timed(probe_exe, S, Y, ws)
            per = probe / (2.0 * B)
        if window is None:
            window = t_end
            if per is not None and per * B * t_end > cfg["budget_s"]:
                window = max(1.0, float(math.floor(cfg["budget_s"] / (per * B))))
        comp, tc = scan_batch_exe(S, Y, ws, window, dt, dtype, chunk, legacy)
        run, (ch, _) = timed(comp, S, Y, ws)
    R["scan_rate"][key] = run / (B * window)
    finite = bool(all(np.all(np.isfinite(np.asarray(v))) for v in ch.values()))
    name = VMAPPED_PATH.format(chunk=chunk) + (LEGACY_SUFFIX if legacy else "") if chunk else ENGINE_PATH
    return result(
        name,
        dname,
        B,
        run,
        window,
        t_end,
        compile_s=tc,
        dt_s=dt,
        xla_buffers_mib=_mib(jp.memory_bytes(comp)),
        all_finite=finite,
        steps=int(round(window / dt)),
        chunk=chunk,
        n_nodes=n_nodes,
        extrapolated=None if window >= t_end else f"fixed step: {window:g} s of {t_end:g} s simulated",
    )


def chunk_sizes(B: int, targets) -> list[int]:
    """For each target chunk size, the largest divisor of B not above it (2 <= chunk < B), so
    that lax.map needs no remainder pass (which would compile the body twice)."""
    out = set()
    for t in targets:
        d = max(k for k in range(1, min(t, B) + 1) if B % k == 0)
        if 2 <= d < B:
            out.add(d)
    return sorted(out)


def throughput(cfg: dict, R: dict) -> list[dict]:
    rows = measure_solve_ivp(cfg, R)
    log("  solve_ivp done")
    rows += measure_diffrax_loop(cfg, R)
    log("  diffrax loop done")
    for B in cfg["sizes"]:
        for dtype in (np.float64, np.float32):
            rows.append(measure_numpy_rk4(cfg, R, B, dtype))
            if dtype == np.float64 or cfg["jax_f32"]:
                rows.append(measure_scan(cfg, R, B, dtype))
            if dtype == np.float64:  # before / after the right-hand side's rewrite, same layout
                for chunk in chunk_sizes(B, cfg["chunk_targets"]) if B >= 100 else []:
                    rows.append(measure_scan(cfg, R, B, dtype, chunk=chunk, legacy=True))
                    rows.append(measure_scan(cfg, R, B, dtype, chunk=chunk))
            if cfg["diffrax_vmapped"] and (dtype == np.float64 or cfg["diffrax_f32"]):
                rows.append(measure_diffrax(cfg, B, dtype, rows))
            log(f"  batch {B} {np.dtype(dtype).name} done")
    return rows


# ------------------------------------------------------------------------------------------
# 3. Node count
# ------------------------------------------------------------------------------------------


def nodes_section(cfg: dict, R: dict) -> dict[str, Any]:
    rows = []
    B = cfg["nodes_batch"]
    for N in cfg["nodes"]:
        log(f"  N = {N}")
        # fastest mode at the initial state of l' = 1 (NumPy Jacobian), scaled by the trajectory's ratio at N = 30
        p1 = bn.make_params(length_over_L2=1.0, n_nodes=N)
        ev = np.linalg.eigvals(jacobian_fd(bn.initial_state(p1), p1))
        dt_start = jp.rk4_stability_limit(ev)
        dt_stable = dt_start * R["dt_ratio_traj_to_start"]
        dt = choose_dt(dt_stable, cfg["dt_safety"])
        row: dict[str, Any] = {"n_nodes": N, "max_abs_eigenvalue_start_per_s": float(np.max(np.abs(ev))),
                               "dt_stable_s": dt_stable, "dt_s": dt}  # fmt: skip
        # one right-hand side: counted and timed vmapped over the batch
        base, S, Y = towjax_batch(lengths(B), n_nodes=N, t_end=cfg["t_end"])
        c0 = build_case(overrides=[f"towline.nodes={N}"])
        counts = jp.count_ops(VF, c0.initial_state, c0.system)
        row["rhs_ops"] = {k: counts.get(k, 0) for k in ("addmul", "div", "sqrt", "transcendental", "compare")}
        vf = jax.jit(jax.vmap(VF))
        single, _ = compiled(("vf_single", N), lambda c0=c0: jax.jit(VF).lower(c0.initial_state, c0.system))
        row["rhs_xla_cost"] = jp.xla_cost(single)
        block(vf(Y, S))
        t, _ = timed(vf, Y, S, min_total=0.5, max_repeats=20)
        row["rhs_us_per_case"] = 1e6 * t / B
        # the scan RK4 batch over a window, and a single diffrax run of the default case (l' = 2)
        sc = measure_scan(cfg, R, B, np.float64, n_nodes=N, dt=dt, window=cfg["nodes_window_s"])
        row["scan_us_per_case_second"] = sc["us_per_case_second"]
        row["scan_all_finite"] = sc["all_finite"]
        row["scan_compile_s"] = sc["compile_s"]
        if cfg["nodes_diffrax"]:
            c, comp, row["diffrax_compile_s"] = diffrax_single(cfg["t_end"], n_nodes=N)
            t, (traj, m) = timed(comp, c.system, c.initial_state, c.window_start)
            row["diffrax_single_us_per_case_second"] = 1e6 * t / cfg["t_end"]
            row["diffrax_single_steps"] = int(traj.num_steps)
            row["diffrax_status"] = int(traj.status)
            _, ms = block(jp.rk4_batch(jax.tree.map(lambda x: np.asarray(x)[None], c.system),
                                       jax.tree.map(lambda x: np.asarray(x)[None], c.initial_state),
                                       c.window_start, t_end=cfg["t_end"], dt=dt))  # fmt: skip
            row["scan_vs_diffrax_metrics_worst"] = max(rel_metric_errors(take(ms, 0), m).values())
        rows.append(row)
    out: dict[str, Any] = {"batch": B, "window_s": cfg["nodes_window_s"], "rows": rows}
    Ns = np.array([r["n_nodes"] for r in rows], dtype=float)
    for key in ("rhs_us_per_case", "scan_us_per_case_second", "diffrax_single_us_per_case_second"):
        vals = [r.get(key) for r in rows]
        if len(Ns) >= 2 and all(v is not None and v > 0 for v in vals):
            out[f"growth_exponent_{key}"] = float(np.polyfit(np.log(Ns), np.log(vals), 1)[0])
    return out


# ------------------------------------------------------------------------------------------
# 4. Arithmetic bound
# ------------------------------------------------------------------------------------------


def rhs_layouts(cfg: dict) -> dict[str, Any]:
    """One right-hand side over a batch, float64, three ways: towjax's vector field vmapped (case
    axis first), the NumPy baseline's formulation in jax.numpy with the case axis last (Thomas'
    sweep unrolled over the rows), and the NumPy baseline itself. Microseconds per case."""
    import jax.numpy as jnp

    B = max(2, min(1000, max(cfg["sizes"])))
    _, S, Y = towjax_batch(lengths(B))
    vf = jax.jit(jax.vmap(VF))
    block(vf(Y, S))  # compile
    t_vf, d_vf = timed(vf, Y, S, min_total=0.5, max_repeats=20)
    pb, y0 = numpy_batch(lengths(B))
    N = pb["n_nodes"]
    P = {k: jnp.asarray(v) for k, v in pb.items() if k != "n_nodes"}
    batch_last = jax.jit(lambda Yt, P: bn.evaluate(Yt, dict(P, n_nodes=N), xp=jnp)["dy"])
    Yt = np.ascontiguousarray(y0.T)
    block(batch_last(jnp.asarray(Yt), P))  # compile
    t_bl, d_bl = timed(batch_last, jnp.asarray(Yt), P, min_total=0.5, max_repeats=20)
    t_np, d_np = timed(lambda: bn.rhs_batch(0.0, Yt, pb), min_total=0.5, max_repeats=20)
    d_vf = np.concatenate([np.asarray(d_vf.q), np.asarray(d_vf.q_dot), np.asarray(d_vf.rudder_angle)[:, None]], 1)
    scale = float(np.max(np.abs(d_np)))
    return {"batch": B, "towjax_vmapped_case_axis_first_us_per_case": 1e6 * t_vf / B,
            "baseline_in_jax_case_axis_last_us_per_case": 1e6 * t_bl / B,
            "baseline_numpy_us_per_case": 1e6 * t_np / B,
            "max_rel_difference_vs_numpy": {
                "towjax": float(np.max(np.abs(d_vf - d_np.T))) / scale,
                "baseline_in_jax": float(np.max(np.abs(np.asarray(d_bl) - d_np))) / scale}}  # fmt: skip


def arithmetic(cfg: dict, R: dict, rows: list[dict]) -> dict[str, Any]:
    c = build_case()
    dt = R["dt"]
    vf_counts = jp.count_ops(VF, c.initial_state, c.system)
    step_counts = jp.count_ops(lambda y, s: jp.rk4_step(s, y, dt), c.initial_state, c.system)
    vf_c, _ = compiled(("vf_single", 30), lambda: jax.jit(VF).lower(c.initial_state, c.system))
    st_cost = None
    if not cfg["quick"]:
        st_c = jax.jit(lambda y, s: jp.rk4_step(s, y, dt)).lower(c.initial_state, c.system).compile()
        st_cost = jp.xla_cost(st_c)
    out: dict[str, Any] = {
        "rhs_counts_jaxpr": vf_counts, "rk4_step_counts_jaxpr": step_counts,
        "rhs_xla_cost": jp.xla_cost(vf_c), "rk4_step_xla_cost": st_cost,
        "rates_note": "tight jitted loops: a chain of dependent ops on each element of an array of "
                      f"{cfg['rate_elements']} numbers, fused into one loop (default device, default threading)",
        "dtypes": {},
    }  # fmt: skip
    out["rhs_layouts"] = rhs_layouts(cfg)
    for dtype in (np.float64, np.float32):
        dname = np.dtype(dtype).name
        with jax.enable_x64(dtype == np.float64):
            rates = jp.machine_rates(dtype, n_elements=cfg["rate_elements"], repeats=cfg["rate_repeats"])
        bound = jp.bound_seconds(step_counts, rates)
        scan = [r for r in rows if r["path"] == ENGINE_PATH and r["dtype"] == dname]
        best = min(scan, key=lambda r: r["us_per_case_second"]) if scan else None
        entry: dict[str, Any] = {"rates_per_s": rates, "bound_s_per_rk4_step": bound,
                                 "bound_us_per_case_second": 1e6 * bound["total"] / dt}  # fmt: skip
        if best is not None:
            achieved = best["us_per_case_second"] * 1e-6 * dt  # s per RK4 step per case
            entry.update({"achieved_s_per_rk4_step": achieved, "achieved_at_batch": best["batch"],
                          "fraction_of_bound": bound["total"] / achieved})  # fmt: skip
        out["dtypes"][dname] = entry
    return out


# ------------------------------------------------------------------------------------------
# 5. Gradient
# ------------------------------------------------------------------------------------------


def gradient(cfg: dict, R: dict) -> dict[str, Any]:
    """Cost of the tuning objective's gradient (``towjax.analysis.tune``: J of (G1, G2), the
    logistic gain parameters theta), as the tuner computes it, against one run of the objective
    with the same solver; checked against a central difference."""
    from towjax.analysis import tune
    from towjax.systems.tug_towline_barge import tune as towing

    t_end = cfg["t_end"]
    bounds, weights = towing.GainBounds(), towing.ObjectiveWeights()
    theta = towing.theta_from_gains(5.0, 10.0, bounds)
    B = cfg["gradient_batch"]
    out: dict[str, Any] = {"objective": "towjax.analysis.tune objective J(G1, G2) at G1 = 5, G2 = 10 s, "
                           "gradient w.r.t. the tuner's theta (2,)", "t_end_s": t_end}  # fmt: skip
    solvers = {"diffrax Tsit5": [], "fixed-step RK4": ["simulation.solver=rk4", f"simulation.dt0_s={R['dt']}"]}
    paths = [("diffrax Tsit5", "reverse", 1), ("fixed-step RK4", "forward", 1), ("fixed-step RK4", "reverse", 1),
             ("fixed-step RK4", "forward", B)]  # fmt: skip
    for solver, mode, batch in paths:
        c = build_case(overrides=[f"simulation.t_end_s={t_end}"] + solvers[solver])

        def loss(t, system, y0, c=c):
            return towing._loss_theta(t, system, y0, c.window_start, c.options, weights, bounds)

        def value(t, system, y0, loss=loss):
            return loss(t, system, y0)[0]

        def grad(t, system, y0, loss=loss, mode=mode):
            return tune.value_and_gradient(lambda u: loss(u, system, y0), t, mode)

        args = (theta, c.system, c.initial_state)
        if batch > 1:  # per-case tuning: one theta per case, vmapped as tune_per_case does
            _, S, Y = towjax_batch(lengths(batch), t_end=t_end)
            c_batch = build_case(overrides=[f"simulation.t_end_s={t_end}"] + solvers[solver])
            assert c_batch.options == c.options
            args = (np.repeat(np.asarray(theta)[None], batch, axis=0), S, Y)
            value, grad = jax.vmap(value), jax.vmap(grad)
        t0 = time.perf_counter()
        fwd = jax.jit(value).lower(*args).compile()
        tcf = time.perf_counter() - t0
        t0 = time.perf_counter()
        grd = jax.jit(grad).lower(*args).compile()
        tcg = time.perf_counter() - t0
        tf, val = timed(fwd, *args)
        tg, ((J, _), g) = timed(grd, *args)
        name = f"{solver}, {mode} mode" + (f", batch of {batch} (vmapped)" if batch > 1 else ", one case")
        row = {"forward_s": tf, "grad_s": tg, "ratio": tg / tf, "forward_compile_s": tcf, "grad_compile_s": tcg,
               "batch": batch, "peak_rss_mib": rss_mb()}  # fmt: skip
        if batch == 1:
            h = 1e-4
            e0 = np.array([h, 0.0])
            fd = (float(fwd(theta + e0, *args[1:])) - float(fwd(theta - e0, *args[1:]))) / (2 * h)
            row.update({"value": float(val), "grad": [float(x) for x in np.asarray(g)],
                        "grad_theta1_central_difference": fd,
                        "grad_rel_error_vs_fd": abs(float(np.asarray(g)[0]) / fd - 1.0) if fd else None})  # fmt: skip
        out[name] = row
        log(f"  {name}: ratio {tg / tf:.2f}")
    return out


# ------------------------------------------------------------------------------------------
# 6. Two host devices (subprocess workers)
# ------------------------------------------------------------------------------------------


def worker_main(args: argparse.Namespace) -> int:
    """Run inside a subprocess: the scan batch (and optionally diffrax) on this process's devices."""
    from jax.sharding import NamedSharding
    from jax.sharding import PartitionSpec as P

    mode = os.environ.get(WORKER_ENV, "")
    B, t_end, dt, window = args.batch, args.t_end, args.dt, args.window
    dtype = np.dtype(args.dtype).type
    base, S, Y = towjax_batch(lengths(B), t_end=t_end)
    devices = jax.devices()
    out: dict[str, Any] = {"mode": mode, "devices": [str(d) for d in devices], "batch": B, "dtype": args.dtype,
                           "cpus_usable": len(os.sched_getaffinity(0)), "runs": []}  # fmt: skip
    c = args.chunk or None
    configs: list[tuple[str, Any, int | None]] = []
    if not (args.sharded_only or args.engine_only):
        configs.append(("one device", None, None))
        if c:
            configs.append((f"one device, lax.map over chunks of {c}", None, c))
    mesh = None
    if len(devices) > 1:
        mesh = jax.sharding.Mesh(np.array(devices), ("cases",))
        sh = NamedSharding(mesh, P("cases"))
        if not args.engine_only:
            configs.append((f"sharded over {len(devices)} devices (XLA partitions the jit, GSPMD)", sh, None))
        configs.append((SHARD_MAP_CONFIG.format(n=len(devices)), sh, "shard_map"))
        if c and not args.sharded_only and (B // len(devices)) % c == 0:
            configs.append((f"sharded over {len(devices)} devices (shard_map), lax.map over chunks of {c}", sh, c))
    with jax.enable_x64(dtype == np.float64):
        S, Y = jp.cast_tree(S, dtype), jp.cast_tree(Y, dtype)
        ws = np.asarray(base.window_start, dtype=dtype)
        for label, sh, chunk in configs:
            Sd, Yd = (S, Y) if sh is None else (jax.device_put(S, sh), jax.device_put(Y, sh))
            if chunk is None:
                paths = [("scan", lambda s, y: jp.rk4_batch(s, y, ws, t_end=window, dt=dt), window)]
            elif chunk == "shard_map":  # what the sweep engine does (sweep.execute._compiled)

                def engine(s, y):
                    return jp.rk4_batch(s, y, ws, t_end=window, dt=dt)

                fn = jax.shard_map(engine, mesh=mesh, in_specs=(P("cases"), P("cases")), out_specs=P("cases"))
                paths = [("scan", fn, window)]
            else:

                def local(s, y, chunk=chunk):
                    return jp.rk4_batch_chunked(s, y, ws, t_end=window, dt=dt, chunk=chunk)

                fn = local if sh is None else jax.shard_map(local, mesh=mesh, in_specs=(P("cases"), P("cases")),
                                                            out_specs=P("cases"))  # fmt: skip
                paths = [("scan", fn, window)]
            if args.with_diffrax and chunk is None:
                paths.append(("diffrax", lambda s, y: simulate_and_measure_batch(s, y, ws, base.options), t_end))
            for pname, fn, sim in paths:
                t0 = time.perf_counter()
                comp = jax.jit(fn).lower(Sd, Yd).compile()
                tc = time.perf_counter() - t0
                run, res = timed(comp, Sd, Yd)
                out["runs"].append({"path": pname, "config": label, "compile_s": tc, "run_s": run,
                                    "us_per_case_second": 1e6 * run / (B * sim), "simulated_s": sim,
                                    "output_sharding": str(jax.tree.leaves(res)[0].sharding)})  # fmt: skip
        rate_sh = configs[-1][1]
        if args.engine_only:
            print(json.dumps(out))
            return 0
        out["rates_per_s"] = jp.machine_rates(dtype, n_elements=args.rate_elements, repeats=args.rate_repeats,
                                              sharding=rate_sh, classes=("addmul", "sin", "div"))  # fmt: skip
    print(json.dumps(out))
    return 0


def run_worker(mode: str, cfg: dict, R: dict, B: int, dtype: str, window: float, chunk: int | None) -> dict[str, Any]:
    env = dict(os.environ)
    env[WORKER_ENV] = mode
    if mode in ("two-devices", "all-cores"):
        n = 2 if mode == "two-devices" else same_core.cores()
        env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={n}").strip()
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--batch", str(B), "--t-end", str(cfg["t_end"]),
           "--dt", str(R["dt"]), "--window", str(window), "--dtype", dtype,
           "--rate-elements", str(cfg["rate_elements"]), "--rate-repeats", str(cfg["rate_repeats"])]  # fmt: skip
    if cfg["workers_diffrax"]:
        cmd.append("--with-diffrax")
    if mode == "all-cores":
        cmd.append("--engine-only")
    elif cfg["quick"]:
        cmd.append("--sharded-only")
    if chunk:
        cmd += ["--chunk", str(chunk)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=cfg["worker_timeout_s"])
    if proc.returncode != 0:
        return {"mode": mode, "error": proc.stderr[-2000:]}
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    res["wall_s"] = time.perf_counter() - t0
    return res


def devices_section(cfg: dict, R: dict) -> dict[str, Any]:
    B = cfg["devices_batch"]
    out: dict[str, Any] = {"batch": B, "dtypes": {}}
    for dtype in ("float64", "float32") if cfg["jax_f32"] else ("float64",):
        window = cfg["devices_window_s"]
        if cfg["quick"]:  # smoke run: the main process's throughput row stands in (no extra compile)
            main = next(r for r in R["throughput"] if r["path"] == ENGINE_PATH and r["dtype"] == dtype)
        else:
            main = measure_scan(cfg, R, B, np.dtype(dtype).type, window=window)
        chunk = None  # the engine's path runs whole chunks (chunked vmapped variants were slower)
        entry: dict[str, Any] = {
            "main_process_default_device_us_per_case_second": main["us_per_case_second"],
            "main_process_batch": main["batch"],
            "chunk": chunk,
        }
        for mode in ("two-devices",) if cfg["quick"] else ("two-devices", "one-core"):
            res = run_worker(mode, cfg, R, B, dtype, window, chunk)
            entry[mode] = res
            for run in res.get("runs", []):
                if run["path"] == "scan":
                    run["speedup_vs_main_default"] = main["us_per_case_second"] / run["us_per_case_second"]
        out["dtypes"][dtype] = entry
    return out


def same_core_section(cfg: dict, R: dict) -> dict[str, Any]:
    """Baselines and engine on the same cores, one after the other (``same_core.py``)."""

    def engine_all(B: int, window: float) -> tuple[float | None, dict[str, Any]]:
        res = run_worker("all-cores", cfg, R, B, "float64", window, None)
        runs = [r for r in res.get("runs", []) if r["path"] == "scan"]
        return (runs[0]["us_per_case_second"] if runs else None), res

    def engine_one(B: int, window: float) -> float:
        return measure_scan(cfg, R, B, np.float64, window=window)["us_per_case_second"]

    return same_core.measure(cfg, R["dt"], engine_all, engine_one)


# ------------------------------------------------------------------------------------------
# Report
# ------------------------------------------------------------------------------------------


def engine_changes(R: dict) -> list[dict[str, Any]]:
    """What each change of the engine gained, float64, from rows of this run at the largest batch
    that has the "before" rows: the sweep engine's path before (vmapped adaptive diffrax), the
    fastest JAX path before (per-case RK4 vmapped in chunks, pre-issue-6 right-hand side), the
    same with the rewritten right-hand side, the case axis last (the engine's fixed_step), and
    the batch split over two CPU devices (section "devices", its worker process)."""
    rows = [r for r in R.get("throughput", []) if r["dtype"] == "float64"]
    legacy = [r for r in rows if LEGACY_SUFFIX in r["path"]]
    if not legacy:
        return []
    dev_B = R.get("devices", {}).get("batch")
    B = dev_B if any(r["batch"] == dev_B for r in legacy) else max(r["batch"] for r in legacy)

    def at(pred):
        c = [r for r in rows if r["batch"] == B and pred(r["path"])]
        return c[0]["us_per_case_second"] if c else None

    steps = [
        ("engine before: diffrax Tsit5 adaptive, vmapped",
         at(lambda p: p.startswith("towjax diffrax Tsit5 adaptive (vmapped"))),
        ("fastest JAX path before: RK4 vmapped in chunks, old right-hand side", at(lambda p: LEGACY_SUFFIX in p)),
        ("right-hand side rewritten (scan recurrences, trig once, reciprocals), same layout",
         at(lambda p: p.startswith("JAX lax.scan RK4 vmapped") and LEGACY_SUFFIX not in p)),
        ("case axis last: the engine's fixed_step path", at(lambda p: p == ENGINE_PATH)),
    ]  # fmt: skip
    dev = R.get("devices", {}).get("dtypes", {}).get("float64", {}).get("two-devices", {})
    for run in dev.get("runs", []):
        if run["path"] == "scan" and run["config"] == SHARD_MAP_CONFIG.format(n=2) and dev_B == B:
            steps.append((f"chunk split over 2 CPU devices with shard_map ({run['simulated_s']:g} s simulated)",
                          run["us_per_case_second"]))  # fmt: skip
    out, prev, first = [], None, None
    for name, v in steps:
        if v is None:
            continue
        out.append({"step": name, "batch": B, "us_per_case_second": v,
                    "speedup_vs_previous": prev / v if prev else None,
                    "speedup_vs_first": first / v if first else None})  # fmt: skip
        prev, first = v, first or v
    return out


def same_core_targets(R: dict, targets: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The issue-17 targets first (same-core ratios, warm compile), then ``targets`` (the one-core
    baselines' targets, relabelled as such where the same-core section ran)."""
    sc = R.get("same_core")
    if sc and "ratios" in sc:
        r, tag = sc["ratios"], f"float64, {sc['cores']} cores each, batch {sc['batch']}"
        mark = ", CONTENDED" if sc.get("contended") else ""
        targets = [
            {
                "target": f">= 300 x the per-case SciPy process pool, same cores ({tag}{mark})",
                "value": r["same_cores_vs_solve_ivp_pool"],
                "met": r["same_cores_vs_solve_ivp_pool"] >= 300,
            },
            {
                "target": f">= 8 x the NumPy batch split over processes, same cores ({tag}{mark})",
                "value": r["same_cores_vs_numpy_split"],
                "met": r["same_cores_vs_numpy_split"] >= 8,
            },
        ] + [dict(t, target="one-core baselines (earlier headline): " + t["target"]) for t in targets]
    cc = R.get("compile_cache")
    if cc and "runs" in cc:
        mark = ", CONTENDED" if any(x["load"].get("contended") for x in cc["runs"]) else ""
        targets.append(
            {
                "target": f"warm `towjax sweep {cc['sweep_file']}` compiles in < 1 s{mark}",
                "value": cc.get("warm_compile_s"),
                "met": bool(cc.get("warm_under_1s")),
            }
        )
    return targets


def summary(R: dict) -> dict[str, Any]:
    """Ratios and the issue's targets, from the throughput rows of this run."""
    rows = R["throughput"]
    sizes = sorted({r["batch"] for r in rows})
    Bt = 1000 if 1000 in sizes else sizes[-1]

    def best(pred, B):
        c = [r for r in rows if pred(r) and r["batch"] == B]
        return min(c, key=lambda r: r["us_per_case_second"]) if c else None

    towjax_paths = lambda r: r["path"].startswith(("JAX", "towjax"))  # noqa: E731
    fastest = best(towjax_paths, Bt)
    ivp = best(lambda r: r["path"].startswith("solve_ivp"), Bt)
    npb = best(lambda r: r["path"].startswith("NumPy") and r["dtype"] == fastest["dtype"], Bt)
    out: dict[str, Any] = {"at_batch": Bt, "fastest_towjax_path": f"{fastest['path']}, {fastest['dtype']}",
                           "fastest_us_per_case_second": fastest["us_per_case_second"]}  # fmt: skip
    out["speedup_vs_solve_ivp"] = ivp["us_per_case_second"] / fastest["us_per_case_second"]
    out["speedup_vs_numpy_batch"] = npb["us_per_case_second"] / fastest["us_per_case_second"]
    Bmax = max(sizes)
    f10k = best(towjax_paths, Bmax)
    out["largest_batch"] = {"batch": Bmax, "path": f"{f10k['path']}, {f10k['dtype']}",
                            "wall_s_for_10000_cases_of_650_s": f10k["wall_per_case_s"] * 10000 * PAPER_T_END /
                            R["config"]["t_end"], "extrapolated": f10k.get("extrapolated") or
                            (None if Bmax == 10000 else f"per-case cost at batch {Bmax} times 10000")}  # fmt: skip
    # the same from the best device configuration of section 6 (two devices, one pinned core)
    dev_best = None
    for d, e in R.get("devices", {}).get("dtypes", {}).items():
        for mode in ("two-devices", "one-core"):
            for run in e.get(mode, {}).get("runs", []):
                if run["path"] == "scan" and (dev_best is None or run["us_per_case_second"] < dev_best[0]):
                    dev_best = (run["us_per_case_second"], f"{mode}: {run['config']}, {d}")
    t10k = out["largest_batch"]["wall_s_for_10000_cases_of_650_s"]
    if dev_best is not None:
        out["devices_best"] = {"config": dev_best[1], "us_per_case_second": dev_best[0],
                               "wall_s_for_10000_cases_of_650_s": dev_best[0] * 1e-6 * 10000 * PAPER_T_END,
                               "batch": R["devices"]["batch"]}  # fmt: skip
        t10k = min(t10k, out["devices_best"]["wall_s_for_10000_cases_of_650_s"])
    out["engine_changes"] = engine_changes(R)
    grads = {k: v for k, v in R.get("gradient", {}).items() if isinstance(v, dict) and v.get("ratio")}
    grad_path = min(grads, key=lambda k: grads[k]["ratio"]) if grads else None
    grad = grads.get(grad_path, {})
    # per dtype: the engine path in this process and, when the devices section ran at the same
    # batch, the engine's two-device configuration (the sweep engine's own: shard_map)
    per_dtype: list[dict[str, Any]] = []
    for dtype in ("float64", "float32"):
        eng = best(lambda r, d=dtype: r["path"] == ENGINE_PATH and r["dtype"] == d, Bt)
        npd = best(lambda r, d=dtype: r["path"].startswith("NumPy") and r["dtype"] == d, Bt)
        if eng is None or npd is None:
            continue
        cands = [(eng["us_per_case_second"], "one device")]
        dev = R.get("devices", {})
        if dev.get("batch") == Bt:
            for run in dev.get("dtypes", {}).get(dtype, {}).get("two-devices", {}).get("runs", []):
                if run["path"] == "scan" and run["config"] == SHARD_MAP_CONFIG.format(n=2):
                    cands.append((run["us_per_case_second"], "2 CPU devices (shard_map)"))
        us, where = min(cands)
        per_dtype.append({"dtype": dtype, "us_per_case_second": us, "config": where,
                          "speedup_vs_solve_ivp": ivp["us_per_case_second"] / us,
                          "speedup_vs_numpy_batch": npd["us_per_case_second"] / us,
                          "fraction_of_bound": R.get("arithmetic", {}).get("dtypes", {}).get(dtype, {})
                          .get("bound_us_per_case_second", math.nan) / us})  # fmt: skip
    out["engine_by_dtype"] = per_dtype
    targets = []
    for e in per_dtype:
        tag = f"{e['dtype']}, {e['config']}, batch {Bt}"
        targets += [
            {"target": f">= 500 x per-case SciPy throughput ({tag})", "value": e["speedup_vs_solve_ivp"],
             "met": e["speedup_vs_solve_ivp"] >= 500},
            {"target": f">= 5 x the vectorised NumPy batch of the same dtype ({tag})",
             "value": e["speedup_vs_numpy_batch"], "met": e["speedup_vs_numpy_batch"] >= 5},
            {"target": f">= 40 % of the arithmetic bound ({tag}; bound at both cores' rates)",
             "value": e["fraction_of_bound"], "met": e["fraction_of_bound"] >= 0.4},
        ]  # fmt: skip
    targets = same_core_targets(R, targets)
    out["targets"] = targets + [
        {"target": "10,000 default cases (650 s) in < 300 s (best of main process and device configs)",
         "value": t10k, "met": t10k < 300},
        {"target": f"gradient <= 4 forward runs ({grad_path or 'not measured'})", "value": grad.get("ratio"),
         "met": (grad.get("ratio") or math.inf) <= 4},
    ]  # fmt: skip
    return out


def fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return f"{x:,}"
    if isinstance(x, float):
        if not math.isfinite(x):
            return str(x)
        if abs(x) >= 1000:
            return f"{x:,.0f}"
        return f"{x:.{digits}g}"
    return str(x)


def markdown(R: dict) -> str:
    m = R["meta"]
    L = [f"Measured with `{m['command'].strip()}` on {m['machine']['cpus']} CPU cores ({m['machine']['cpu']}), "
         f"{m['date_utc']}, load average at start {', '.join(f'{x:.1f}' for x in m['machine']['load_average_start'])}; "
         f"jax {m['versions']['jax']}, numpy {m['versions']['numpy']}, scipy {m['versions']['scipy']}, "
         f"diffrax {m['versions']['diffrax']}, towjax {m['versions']['towjax']}. Simulated time per case "
         f"{R['config']['t_end']:g} s; fixed-step paths at dt = {R['dt']:.4g} s.", ""]  # fmt: skip
    for rr in m.get("reruns", []):
        L[-1:-1] = [f"Sections {', '.join(rr['sections'])} measured again with `{rr['command'].strip()}`, "
                    f"{rr['date_utc']} (load average at start "
                    f"{', '.join(f'{x:.1f}' for x in rr['machine']['load_average_start'])}).", ""]  # fmt: skip
    s = R.get("summary")
    if s:
        L += ["| target (ratios measured in this run) | value | met |", "|---|---|---|"]
        for t in s["targets"]:
            L.append(f"| {t['target']} | {fmt(t['value'])} | {fmt(t['met'])} |")
        L.append("")
    if s and "at_batch" in s:
        L += [
            f"Fastest towjax path at batch {s['at_batch']}: {s['fastest_towjax_path']}. "
            f"10,000 cases: {s['largest_batch']['path']}, "
            f"{fmt(s['largest_batch']['wall_s_for_10000_cases_of_650_s'])} s"
            + (f" ({s['largest_batch']['extrapolated']})" if s["largest_batch"]["extrapolated"] else "")
            + (
                f"; best device configuration ({s['devices_best']['config']}, batch {s['devices_best']['batch']:,}): "
                f"{fmt(s['devices_best']['wall_s_for_10000_cases_of_650_s'])} s"
                if s.get("devices_best")
                else ""
            )
            + ".",
            "",
        ]
    if s and s.get("engine_changes"):
        L += ["What each engine change gained (float64, same run; us per simulated case-second):", "",
              "| step | batch | us/case-s | speed-up vs previous | vs first |", "|---|---|---|---|---|"]  # fmt: skip
        for c in s["engine_changes"]:
            L.append(f"| {c['step']} | {c['batch']:,} | {fmt(c['us_per_case_second'])} | "
                     f"{fmt(c['speedup_vs_previous'])} | {fmt(c['speedup_vs_first'])} |")  # fmt: skip
        L.append("")
    rows = R.get("throughput", [])
    if rows:
        sizes = sorted({r["batch"] for r in rows})
        L += ["Wall time per simulated case-second [us] (lower is better); * = extrapolated (see suite.json):", "",
              "| path | dtype | " + " | ".join(f"B = {b:,}" for b in sizes) + " |",
              "|---|---|" + "---|" * len(sizes)]  # fmt: skip
        seen = []
        for r in rows:
            if (r["path"], r["dtype"]) not in seen:
                seen.append((r["path"], r["dtype"]))
        for path, dtype in seen:
            cells = []
            for b in sizes:
                r = next((x for x in rows if x["path"] == path and x["dtype"] == dtype and x["batch"] == b), None)
                cells.append(
                    "-" if r is None else fmt(r["us_per_case_second"]) + ("*" if r.get("extrapolated") else "")
                )
            L.append(f"| {path} | {dtype} | " + " | ".join(cells) + " |")
        L += ["", "Wall time per 650 s case [s] and compile time [s], at the largest batch:", "",
              "| path | dtype | batch | wall per case | case-s per wall-s | compile | XLA buffers [MiB] "
              "| peak RSS [MiB] |",
              "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for path, dtype in seen:
            r = max((x for x in rows if x["path"] == path and x["dtype"] == dtype), key=lambda x: x["batch"])
            wall = r["wall_per_case_s"] * PAPER_T_END / R["config"]["t_end"]
            L.append(f"| {path} | {dtype} | {r['batch']:,} | {fmt(wall)}"
                     f" | {fmt(r['case_seconds_per_wall_second'])} | {fmt(r.get('compile_s'))} | "
                     f"{fmt(r.get('xla_buffers_mib'))} | {fmt(r['peak_rss_mib'])} |")  # fmt: skip
    ag = R.get("agreement")
    if ag:
        L += ["", "Agreement (checked before timing; float32 rows are reported, the others decide the exit code):",
              "", "| check | worst | tolerance | ok |", "|---|---|---|---|"]  # fmt: skip
        for c in ag["checks"]:
            L.append(f"| {c['check']} | {c['worst']:.2e} | {c['tolerance']:.0e} | {fmt(c['ok'])} |")
        st = ag["step_size"]
        L += ["", f"RK4 step: fastest mode |lambda| up to {st['max_abs_eigenvalue_per_s']:.3g} 1/s along the l' = 1 "
              f"trajectory, stable step {st['dt_stable_s']:.3g} s, chosen {st['dt_chosen_s']:.4g} s "
              f"(safety {st['safety']})."]  # fmt: skip
    nd = R.get("nodes")
    if nd:
        L += ["", f"Cost against node count (batch {nd['batch']} for the vmapped paths):", "",
              "| N | RK4 dt [s] | RHS ops add/mul, div, sqrt, transc. | RHS [us/case] | scan RK4 [us/case-s] | "
              "diffrax single [us/case-s] | diffrax steps | scan vs diffrax |",
              "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for r in nd["rows"]:
            o = r["rhs_ops"]
            ops = f"{o['addmul']}, {o['div']}, {o['sqrt']}, {o['transcendental']}"
            L.append(f"| {r['n_nodes']} | {r['dt_s']:.4g} | {ops} | "
                     f"{fmt(r['rhs_us_per_case'])} | {fmt(r['scan_us_per_case_second'])} | "
                     f"{fmt(r.get('diffrax_single_us_per_case_second'))} | {fmt(r.get('diffrax_single_steps'))} | "
                     f"{fmt(r.get('scan_vs_diffrax_metrics_worst'))} |")  # fmt: skip
        g = {k: v for k, v in nd.items() if k.startswith("growth")}
        if g:
            parts = [f"{k.removeprefix('growth_exponent_')} k = {v:.2f}" for k, v in g.items()]
            L += ["", "Growth exponents (cost ~ N^k): " + ", ".join(parts)]
    ar = R.get("arithmetic")
    if ar:
        c, x = ar["rk4_step_counts_jaxpr"], ar["rk4_step_xla_cost"]
        cv = ar["rhs_counts_jaxpr"]
        L += ["", f"Arithmetic of one right-hand side (N = 30, jaxpr after CSE): {cv.get('addmul', 0):,} add/mul, "
              f"{cv.get('div', 0):,} div, {cv.get('sqrt', 0)} sqrt, {cv.get('transcendental', 0)} transcendental "
              f"(sin {cv.get('sin', 0)}, cos {cv.get('cos', 0)}, atan2 {cv.get('atan2', 0)}), {cv.get('compare', 0)} "
              f"compare/select; XLA cost analysis: {fmt(ar['rhs_xla_cost']['flops'])} flops, "
              f"{fmt(ar['rhs_xla_cost']['transcendentals'])} transcendentals. One RK4 step: {c.get('addmul', 0):,} "
              f"add/mul, {c.get('div', 0):,} div, {c.get('transcendental', 0)} transcendental "
              f"(XLA: {fmt(x['flops']) if x else '-'} flops).", "",
              "| dtype | add/mul [G/s] | div | sqrt | sin | cos | atan2 | bound [us/case-s] | achieved | fraction |",
              "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for d, e in ar["dtypes"].items():
            r = e["rates_per_s"]
            ach = e.get("achieved_s_per_rk4_step")
            L.append(f"| {d} | " + " | ".join(fmt(r[k] / 1e9) for k in ("addmul", "div", "sqrt", "sin", "cos", "atan2"))
                     + f" | {fmt(e['bound_us_per_case_second'])} | "
                     + (f"{fmt(ach * 1e6 / R['dt'])} (B = {e['achieved_at_batch']:,})" if ach else "-")
                     + f" | {fmt(e.get('fraction_of_bound'))} |")  # fmt: skip
    lay = (ar or {}).get("rhs_layouts")
    if lay:
        t_first = fmt(lay["towjax_vmapped_case_axis_first_us_per_case"])
        t_last = fmt(lay["baseline_in_jax_case_axis_last_us_per_case"])
        L += ["", f"One right-hand side over a batch of {lay['batch']:,} (float64, us per case): towjax vector_field "
              f"vmapped (case axis first) {t_first}; the NumPy baseline's formulation in jax.numpy, case axis "
              f"last, {t_last}; the NumPy baseline {fmt(lay['baseline_numpy_us_per_case'])}."]  # fmt: skip
    gr = R.get("gradient")
    if gr and "skipped" not in gr:
        L += [
            "",
            f"Gradient of {gr['objective']} ({gr['t_end_s']:g} s):",
            "",
            "| path | forward [s] | grad [s] | grad / forward | grad vs central difference |",
            "|---|---|---|---|---|",
        ]
        for k, v in gr.items():
            if isinstance(v, dict):
                L.append(
                    f"| {k} | {fmt(v['forward_s'])} | {fmt(v['grad_s'])} | {fmt(v['ratio'])} | "
                    f"{fmt(v.get('grad_rel_error_vs_fd'))} |"
                )
    dv = R.get("devices")
    if dv:
        L += ["", f"Devices (scan RK4 batch of {dv['batch']}, us per case-second; speed-up against the main "
              "process's default single device):", "",
              "| dtype | main, default | worker | config | us/case-s | speed-up |",
              "|---|---|---|---|---|---|"]  # fmt: skip
        for d, e in dv["dtypes"].items():
            for mode in ("two-devices", "one-core"):
                if mode not in e:
                    continue
                for run in e[mode].get("runs", []):
                    if run["path"] == "scan":
                        L.append(
                            f"| {d} | {fmt(e['main_process_default_device_us_per_case_second'])} | {mode} | "
                            f"{run['config']} | {fmt(run['us_per_case_second'])} | "
                            f"{fmt(run.get('speedup_vs_main_default'))} |"
                        )
                if "error" in e[mode]:
                    L.append(f"| {d} | - | {mode} | failed | - | - |")
    if R.get("same_core") and "rows" in R["same_core"]:
        L += same_core.markdown(R["same_core"], fmt)
    if R.get("systems"):
        L += systems_bench.markdown(R["systems"], fmt)
    if R.get("compile_cache") and "runs" in R["compile_cache"]:
        L += compile_cache.markdown(R["compile_cache"], fmt)
    return "\n".join(L) + "\n"


# ------------------------------------------------------------------------------------------
# Main
# ------------------------------------------------------------------------------------------


def config(args: argparse.Namespace) -> dict[str, Any]:
    quick = args.quick
    # --quick checks that every section runs, not how fast: batches of 3 (the shapes of the
    # agreement checks, so their executables are reused), 10 s cases, and it leaves out what
    # only adds compiles (float32 JAX runs, vmapped diffrax, other node counts, the gradient, extra
    # workers).
    sizes = [int(s) for s in args.sizes.split(",")] if args.sizes else ([3] if quick else [1, 10, 100])
    t_end = args.t_end or (10.0 if quick else PAPER_T_END)
    return {
        "quick": quick, "sizes": sizes, "t_end": t_end, "budget_s": args.budget_s, "dt_safety": 0.7,
        "eig_samples": 4 if quick else 40, "numpy_window_s": 30.0, "diffrax_f32": not quick, "jax_f32": not quick,
        "diffrax_vmapped": not quick, "gradient": not quick, "gradient_batch": 64,
        "nodes": [30] if quick else [10, 20, 30, 40, 80], "nodes_batch": 3 if quick else 100,
        "nodes_window_s": t_end if quick else 50.0, "nodes_diffrax": not quick,
        "rate_elements": 1 << (12 if quick else 16), "rate_repeats": 20 if quick else 200,
        "devices_batch": 4 if quick else max(2, min(1000, max(sizes))), "devices_window_s": 2.0 if quick else 50.0,
        "chunk_targets": [] if quick else [16], "workers_diffrax": False, "worker_timeout_s": 900,
        "same_core_batch": args.same_core_batch or (4 if quick else 1000), "same_core_ivp_per_core": 1 if quick else 2,
        "same_core_numpy_window_s": 2.0 if quick else 20.0, "same_core_engine_window_s": t_end if quick else 50.0,
        "systems_sizes": [int(x) for x in args.systems_sizes.split(",")] if args.systems_sizes else
        ([1] if quick else [1, 16]),
        "systems_t_end": args.systems_t_end or (5.0 if quick else 20.0), "systems_gradient": True,
        "systems_gradient_only": 1 if quick else None, "compile_cache_sweep": "sweeps/quick.toml",
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smoke run: tiny batches and 10 s cases (< 1 min)")
    ap.add_argument("--sizes", default=None, help="batch sizes, comma-separated (default 1,10,100)")
    ap.add_argument("--out", default=str(HERE / "results"), help="folder for suite.json and suite.md")
    ap.add_argument("--t-end", type=float, default=None, help="simulated seconds per case (default 650)")
    ap.add_argument(
        "--budget-s",
        type=float,
        default=300.0,
        help="longest single measurement [s]; longer ones are shortened or extrapolated (default 300)",
    )
    ap.add_argument("--rerun", default=None,
                    help="comma-separated sections to measure again into an existing DIR/suite.json (its config "
                         "kept), e.g. --rerun devices; the others are left as they were")  # fmt: skip
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--batch", type=int, default=2, help=argparse.SUPPRESS)
    ap.add_argument("--dt", type=float, default=0.1, help=argparse.SUPPRESS)
    ap.add_argument("--window", type=float, default=10.0, help=argparse.SUPPRESS)
    ap.add_argument("--dtype", default="float64", help=argparse.SUPPRESS)
    ap.add_argument("--rate-elements", type=int, default=1 << 16, help=argparse.SUPPRESS)
    ap.add_argument("--rate-repeats", type=int, default=200, help=argparse.SUPPRESS)
    ap.add_argument("--with-diffrax", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--sharded-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--chunk", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--engine-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument(
        "--same-core-batch", type=int, default=None, help="batch of the same-core section (default 1000; --quick 4)"
    )
    ap.add_argument(
        "--systems-sizes",
        default=None,
        help="batch sizes of the every-system section, comma-separated (default 1,16; --quick 1)",
    )
    ap.add_argument(
        "--systems-t-end",
        type=float,
        default=None,
        help="simulated seconds per case of the every-system section (default 20; --quick 5)",
    )
    ap.add_argument(
        "--sections",
        default=None,
        help="comma-separated sections to run (default all): agreement (always), throughput, nodes, "
        "arithmetic, gradient, devices, same_core, systems, compile_cache",
    )
    args = ap.parse_args(argv)
    args.argv = argv
    if args.worker:
        if args.t_end is None:
            args.t_end = PAPER_T_END
        return worker_main(args)
    cfg = config(args)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    R: dict[str, Any] = {"meta": stamp(args), "config": cfg}
    rerun = [x.strip() for x in args.rerun.split(",")] if args.rerun else None
    if rerun:
        R = json.loads((out_dir / "suite.json").read_text())
        cfg = R["config"]
        R["meta"].setdefault("reruns", []).append({"sections": rerun, **stamp(args)})
    t_start = time.perf_counter()
    run_load = lm.Monitor()
    partial = out_dir / "suite.partial.json"

    def save():
        partial.write_text(json.dumps(R, indent=1, default=str) + "\n")

    sections = [("agreement", lambda: agreement(cfg, R)), ("throughput", lambda: throughput(cfg, R)),
                ("nodes", lambda: nodes_section(cfg, R)),
                ("arithmetic", lambda: arithmetic(cfg, R, R["throughput"])),
                ("gradient", lambda: gradient(cfg, R) if cfg["gradient"] else
                 {"skipped": "--quick: the reverse-mode compile alone takes ~40 s here"}),
                ("devices", lambda: devices_section(cfg, R)),
                ("same_core", lambda: same_core_section(cfg, R)),
                ("systems", lambda: systems_bench.systems_section(cfg, log)),
                ("compile_cache",
                 lambda: compile_cache.sweep_twice(HERE.parent / cfg["compile_cache_sweep"]))]  # fmt: skip
    only = {x.strip() for x in args.sections.split(",")} | {"agreement"} if args.sections else None
    for name, fn in sections:
        if (rerun and name not in rerun) or (only and name not in only):
            continue
        t0 = time.perf_counter()
        log(f"[suite] {name} ...")
        R[name] = fn()
        R.setdefault("section_wall_s", {})[name] = time.perf_counter() - t0
        log(f"[suite] {name} done in {time.perf_counter() - t0:.1f} s")
        save()
    R["summary"] = summary(R) if R.get("throughput") else {"targets": same_core_targets(R, [])}
    if not rerun:
        R["meta"]["wall_s"] = time.perf_counter() - t_start
        R["meta"]["load_average_end"] = list(os.getloadavg())
        R["meta"]["load"] = run_load.stop()
        R["meta"]["peak_rss_mib"] = rss_mb()
    R.pop("scan_rate", None)
    R.pop("ivp_sample", None)
    write_report(out_dir, "suite", R, markdown(R).rstrip("\n").splitlines())
    partial.unlink(missing_ok=True)
    return 0 if R["agreement"]["all_ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
