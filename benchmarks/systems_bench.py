"""Every registered system through the same code (issue 17): the benchmark suite's "systems" section.

For each name in ``towjax.core.registry.names()`` (a new system gets its rows by registering):

- the system's default configuration (``towjax.cli.build_scenario``, as ``towjax simulate``
  builds it) with ``simulation.t_end_s`` set short (``--systems-t-end``, default 20 s; a metrics
  window that would start after it is moved to 0), so the section stays affordable; results are
  case-seconds per wall second, which compare across windows;
- throughput against batch size: ``simulate_and_measure_batch`` (the engine's batched call: vmapped
  diffrax, or the fixed-step engine with the case axis last) over a batch of B cases: the cases of
  seeds 0..k-1 (k = min(B, 4); seeds only matter to systems with randomness) tiled to B;
  compile time, XLA's buffer sizes (``memory_analysis``) and the process's peak RSS;
- the cost of one gradient: ``jax.grad`` (reverse mode) of a scalar metric w.r.t. one parameter
  leaf, against one forward run of the same function, one case: the leaf is the first of the
  system's ``TuneSpec.parameters``, else the first floating-point scalar leaf of its parameter
  pytree; the system is the one the tuner differentiates (``TuneSpec.prepare`` applied where the
  system has one: e.g. the towfish's quantisers get straight-through gradients); the metric is
  the first of ``system.metrics`` (sorted by name) that is finite at the default case and moves
  with the leaf: a central difference of step 1e-4 max(1, |leaf|) is nonzero, or, where no metric
  moves at that step (a quantised loop is piecewise constant in its gains), of step 1e-2
  max(1, |leaf|). Indicator metrics such as exceedance flags have a zero gradient and would
  measure nothing. The gradient is checked against that central difference (reported, not
  gated; a straight-through gradient is a surrogate and need not match it).
  ``--quick`` measures the gradient of the first registered system only (its reverse-mode
  compiles take 20-60 s per system here).

Every measurement carries its load record (``load_monitor``).
"""

from __future__ import annotations

import math
import time
from typing import Any

import jax
import jax.numpy as jnp
import load_monitor as lm
import numpy as np


def _block(x: Any) -> Any:
    return jax.block_until_ready(x)


def _timed(fn, *args, repeats: int = 3, min_total: float = 0.5) -> float:
    best, total, k = math.inf, 0.0, 0
    while k < repeats and (k == 0 or total < min_total):
        t0 = time.perf_counter()
        _block(fn(*args))
        dt = time.perf_counter() - t0
        best, total, k = min(best, dt), total + dt, k + 1
    return best


def _mib(comp: Any) -> float | None:
    try:
        m = comp.memory_analysis()
        b = m.argument_size_in_bytes + m.output_size_in_bytes + m.temp_size_in_bytes
        return b / 2**20
    except Exception:  # noqa: BLE001 - not every backend reports it
        return None


def _rss_mib() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def default_case(name: str, t_end: float, seed: int = 0) -> tuple[Any, Any, list[str]]:
    """(registry entry, case, overrides) of system ``name``'s default configuration, ``t_end`` s."""
    from towjax.cli import build_scenario
    from towjax.core import registry

    entry = registry.get(name)
    overrides = [f"simulation.t_end_s={t_end}"]
    ws = entry.configuration.defaults.get("metrics", {}).get("window_start_s")
    if ws is not None and float(ws) >= t_end:
        overrides.append("metrics.window_start_s=0.0")
    _, case = build_scenario({"system": name}, overrides, seed)
    return entry, case, overrides


def float_leaf_paths(system: Any) -> list[str]:
    """Dotted attribute paths of the scalar floating-point leaves of a parameter pytree."""
    out = []
    for path, leaf in jax.tree_util.tree_flatten_with_path(system)[0]:
        if not all(isinstance(k, jax.tree_util.GetAttrKey) for k in path):
            continue
        a = np.asarray(leaf)
        if a.ndim == 0 and np.issubdtype(a.dtype, np.floating):
            out.append(".".join(k.name for k in path))
    return out


def throughput_rows(name: str, cfg: dict) -> list[dict[str, Any]]:
    from towjax.analysis.run import simulate_and_measure_batch

    t_end = cfg["systems_t_end"]
    k = min(max(cfg["systems_sizes"]), 4)
    t0 = time.perf_counter()
    cases = [default_case(name, t_end, seed)[1] for seed in range(k)]
    build_s = (time.perf_counter() - t0) / k
    c0 = cases[0]
    rows = []
    for B in cfg["systems_sizes"]:
        idx = [i % k for i in range(B)]
        S = jax.tree.map(lambda *xs, idx=idx: np.stack([np.asarray(xs[i]) for i in idx]), *[c.system for c in cases])
        Y = jax.tree.map(lambda *xs, idx=idx: np.stack([np.asarray(xs[i]) for i in idx]),
                         *[c.initial_state for c in cases])  # fmt: skip
        ws = np.asarray(c0.window_start, dtype=float)
        mon = lm.Monitor()
        t1 = time.perf_counter()
        comp = simulate_and_measure_batch.lower(S, Y, ws, c0.options).compile()
        compile_s = time.perf_counter() - t1
        run_s = _timed(comp, S, Y, ws)
        traj, metrics = _block(comp(S, Y, ws))
        load = mon.stop()
        status = np.asarray(traj.status)
        rows.append({
            "system": name, "batch": B, "solver": c0.options.solver, "t_end_s": t_end, "distinct_cases": min(B, k),
            "run_s": run_s, "compile_s": compile_s, "build_case_s": build_s,
            "case_seconds_per_wall_second": B * t_end / run_s, "us_per_case_second": 1e6 * run_s / (B * t_end),
            "xla_buffers_mib": _mib(comp), "peak_rss_mib": _rss_mib(),
            "statuses_ok": int(np.sum(status == 0)), "load": load,
        })  # fmt: skip
    return rows


def gradient_row(name: str, cfg: dict) -> dict[str, Any]:
    from towjax.analysis.run import simulate_and_measure
    from towjax.analysis.tune import get_leaf, with_leaves

    t_end = cfg["systems_t_end"]
    entry, case, _ = default_case(name, t_end)
    if entry.tune is not None and entry.tune.parameters:
        leaf, leaf_source = next(iter(entry.tune.parameters)), "TuneSpec.parameters[0]"
    else:
        leaf, leaf_source = float_leaf_paths(case.system)[0], "first float leaf of the parameter pytree"
    prepare = entry.tune.prepare if entry.tune is not None and entry.tune.prepare is not None else None
    system = prepare(case.system) if prepare is not None else case.system
    v0 = jnp.asarray(get_leaf(system, leaf), dtype=float)
    opts, y0, ws = case.options, case.initial_state, case.window_start

    def all_metrics(v):
        return simulate_and_measure(with_leaves(system, [leaf], [v]), y0, ws, opts)[1]

    am = jax.jit(all_metrics)
    m0 = am(v0)
    moving: list[str] = []
    for rel_step in (1e-4, 1e-2):  # the first metric (by name) that is finite and moves with the leaf
        h = rel_step * max(1.0, abs(float(v0)))
        mp, mm = am(v0 + h), am(v0 - h)
        moving = [k for k in sorted(m0) if np.ndim(m0[k]) == 0 and np.isfinite(float(m0[k]))
                  and np.isfinite(float(mp[k]) - float(mm[k])) and float(mp[k]) != float(mm[k])]  # fmt: skip
        if moving:
            break
    if not moving:
        return {"system": name, "leaf": leaf, "error": "no finite metric moves with the leaf at the default case"}
    metric = moving[0]

    def value(v):
        return all_metrics(v)[metric]

    mon = lm.Monitor()
    t0 = time.perf_counter()
    fwd = jax.jit(value).lower(v0).compile()
    tcf = time.perf_counter() - t0
    t0 = time.perf_counter()
    grd = jax.jit(jax.grad(value)).lower(v0).compile()
    tcg = time.perf_counter() - t0
    tf, tg = _timed(fwd, v0), _timed(grd, v0)
    g = float(grd(v0))
    fd = (float(fwd(v0 + h)) - float(fwd(v0 - h))) / (2 * h)
    load = mon.stop()
    return {"system": name, "metric": metric, "leaf": leaf, "leaf_source": leaf_source, "leaf_value": float(v0),
            "mode": "reverse (jax.grad)", "solver": opts.solver, "t_end_s": t_end, "forward_s": tf, "grad_s": tg,
            "ratio": tg / tf, "forward_compile_s": tcf, "grad_compile_s": tcg, "grad": g,
            "prepared": prepare is not None, "fd_step": h,
            "grad_central_difference": fd, "grad_rel_error_vs_fd": abs(g / fd - 1.0) if fd else abs(g - fd),
            "peak_rss_mib": _rss_mib(), "load": load}  # fmt: skip


def systems_section(cfg: dict, log=print) -> dict[str, Any]:
    """Rows of every registered system: ``throughput`` and ``gradient`` (see the module docstring)."""
    from towjax.core import registry

    out: dict[str, Any] = {"t_end_s": cfg["systems_t_end"], "sizes": cfg["systems_sizes"], "throughput": [],
                           "gradient": [], "systems": registry.names()}  # fmt: skip
    for name in registry.names():
        t0 = time.perf_counter()
        try:
            out["throughput"] += throughput_rows(name, cfg)
        except Exception as ex:  # noqa: BLE001 - one broken system must not hide the others' rows
            out["throughput"].append({"system": name, "error": f"{type(ex).__name__}: {ex}"[:2000]})
        only = cfg.get("systems_gradient_only")
        if cfg["systems_gradient"] and (only is None or registry.names().index(name) < only):
            try:
                out["gradient"].append(gradient_row(name, cfg))
            except Exception as ex:  # noqa: BLE001
                out["gradient"].append({"system": name, "error": f"{type(ex).__name__}: {ex}"[:2000]})
        log(f"  {name} done in {time.perf_counter() - t0:.1f} s")
    return out


def markdown(sec: dict[str, Any], fmt) -> list[str]:
    L = ["", f"Every registered system ({', '.join(sec['systems'])}; default configuration, "
         f"{sec['t_end_s']:g} s simulated per case; engine call simulate_and_measure_batch):", "",
         "| system | solver | batch | case-s per wall-s | us/case-s | compile [s] | XLA buffers [MiB] | "
         "peak RSS [MiB] | ok | load 1 min start/end | other cores |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in sec["throughput"]:
        if "error" in r:
            L.append(f"| {r['system']} | failed: {r['error'][:120]} | | | | | | | | | |")
            continue
        ld = r["load"]
        L.append(f"| {r['system']} | {r['solver']} | {r['batch']:,} | {fmt(r['case_seconds_per_wall_second'])} | "
                 f"{fmt(r['us_per_case_second'])} | {fmt(r['compile_s'])} | {fmt(r['xla_buffers_mib'])} | "
                 f"{fmt(r['peak_rss_mib'])} | {r['statuses_ok']}/{r['batch']} | "
                 f"{ld['load_1min_start']:.2f}/{ld['load_1min_end']:.2f} | {fmt(ld['other_cores'])}"
                 f"{' **contended**' if ld.get('contended') else ''} |")  # fmt: skip
    if sec["gradient"]:
        L += ["", "Cost of one gradient (jax.grad, reverse mode, one case) against one forward run:", "",
              "| system | metric | w.r.t. leaf | forward [s] | grad [s] | grad / forward | compile fwd / grad [s] | "
              "grad vs central difference | contended |", "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for r in sec["gradient"]:
            if "error" in r:
                L.append(f"| {r['system']} | failed: {r['error'][:120]} | | | | | | | |")
                continue
            leaf = r["leaf"] + (" (TuneSpec.prepare)" if r.get("prepared") else "")
            L.append(f"| {r['system']} | {r['metric']} | {leaf} | {fmt(r['forward_s'])} | {fmt(r['grad_s'])} | "
                     f"{fmt(r['ratio'])} | {fmt(r['forward_compile_s'])} / {fmt(r['grad_compile_s'])} | "
                     f"{fmt(r['grad_rel_error_vs_fd'])} | {fmt(r['load'].get('contended'))} |")  # fmt: skip
    return L
