"""``towjax tune``: gain tuning over the cases of a sweep file, results to a parquet directory.

The sweep file is an ordinary one with ``[analysis] kind = "tune"`` (settings in
``towjax.sweep.analysis_tune``); ``mode = "per_case"`` gives every case its own gains (one
vmapped optimisation per structural group), ``mode = "robust"`` one gain pair minimising the
mean objective over all cases (one structural group required). Every case starts from its own
``autopilot.G1`` / ``autopilot.G2_s``, or, with an ``[analysis] parameters`` table, the leaves
it names start from its ``initial`` values or each case's own. Written to OUT_DIR (each file
atomically):

- ``tuned.parquet``: one row per case (per_case) or one row (robust): inputs, G1/G2 before and
  after (when the gains are tuned), with ``parameters`` also ``<path>_initial`` and
  ``<path>_tuned`` per path in the leaf's SI unit (``autopilot_G1_tuned``), the objective
  before and after (J of the best point evaluated), simulations run (each with its gradient;
  a vmapped batch computes until its slowest case stops, the count is the case's own), status;
- ``history.parquet``: long format, ``case_id`` (or "robust"), ``iteration``, ``objective``;
- ``history.png``: the objective against the iteration.
The sweep text, package version and the objective's definition are in the parquet metadata.
"""

from __future__ import annotations

import io
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from towjax.sweep.analysis_tune import column_stem
from towjax.sweep.cases import build_table
from towjax.sweep.spec import SweepSpec
from towjax.sweep.store import atomic_write


class TuneRunError(ValueError):
    """A sweep file that cannot be tuned as asked (named field and reason)."""


def _stack(cases: list[Any]) -> tuple[Any, Any]:
    import jax

    systems = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.system for c in cases])
    y0s = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.initial_state for c in cases])
    return systems, y0s


def _initial(systems: Any, paths: tuple[str, ...], initial: np.ndarray) -> np.ndarray:
    """(batch, P) starting values: ``initial`` where given, else each case's own leaf value."""
    from towjax.analysis import tune as T

    own = np.stack([np.asarray(T.get_leaf(systems, p), dtype=float) for p in paths], axis=-1)
    return np.where(np.isnan(initial), own, initial)


def _raise(errors: list[tuple[str, str]], generic: bool) -> None:
    if errors:
        where = "analysis.parameters." if generic else "analysis.bounds: "
        raise TuneRunError("; ".join(f"{where}{p}: {m}" for p, m in errors))


def _value_columns(r: Any, paths: tuple[str, ...], generic: bool) -> dict[str, Any]:
    """Columns of the initial and tuned values: G1/G2 of the gains, ``<path>_*`` per path."""
    cols: dict[str, Any] = {}
    if not generic or "autopilot.G1" in paths:
        cols.update({"G1_initial": r.G1_initial, "G1_tuned": r.G1})
    if not generic or "autopilot.G2" in paths:
        cols.update({"G2_initial_s": r.G2_initial, "G2_tuned_s": r.G2})
    if generic:
        for k, p in enumerate(paths):
            stem = column_stem(p)
            cols[f"{stem}_initial"] = r.parameters_initial[..., k]
            cols[f"{stem}_tuned"] = r.parameters[..., k]
    return cols


def run_tune(spec: SweepSpec, out_dir: str | Path) -> dict[str, Any]:
    """Tune the cases of ``spec`` and write the results directory; returns a summary dict."""
    import jax

    from towjax import __version__, scenario
    from towjax.analysis import tune as T
    from towjax.analysis.simulate import STATUS_NAMES
    from towjax.sweep.analysis_tune import components, parameter_spec, prepare_for

    if spec.analysis != "tune":
        raise TuneRunError(f'analysis.kind: towjax tune needs kind = "tune", got {spec.analysis!r}')
    settings = spec.analysis_settings
    mode = settings.get("mode", "per_case")
    weights, bounds, options = components(settings)
    paths, lower, upper, initial, generic = parameter_spec(settings)
    prepare = prepare_for(paths)
    table = build_table(spec)
    frame = table.frame
    t0 = time.perf_counter()
    results: list[pd.DataFrame] = []
    history_rows: list[pd.DataFrame] = []
    groups = list(dict.fromkeys(frame["group"]))
    if mode == "robust" and len(groups) > 1:
        raise TuneRunError("analysis.mode: robust tuning needs one structural group (same node count and simulation)")
    for g in groups:
        idx = np.flatnonzero(frame["group"].to_numpy() == g)
        cases = [scenario.build_case(table.configs[i]) for i in idx]
        windows = {c.window_start for c in cases}
        if len(windows) > 1:
            raise TuneRunError("metrics.window_start_s: must be the same for all cases of a tuning run")
        systems, y0s = _stack(cases)
        _raise(T.check_leaf_paths(systems, paths, batch_ndim=1), generic)
        x0 = _initial(systems, paths, initial)[: 1 if mode == "robust" else None]
        _raise(T.check_leaf_bounds(paths, lower, upper, x0), generic)
        ws, opts = cases[0].window_start, cases[0].options
        args = (systems, y0s, ws, opts, paths)
        rest = (lower, upper, T.towing_objective_terms, prepare, weights, options)
        if mode == "robust":
            r = jax.tree.map(np.asarray, T.tune_leaves_robust(*args, x0[0], *rest))
            row = {"case_id": ["robust"], "cases": [len(idx)]}
            row.update({k: [float(v)] for k, v in _value_columns(r, paths, generic).items()})
            row.update({
                "objective_initial": [float(r.objective_initial)], "objective_tuned": [float(r.objective_best)],
                "simulations": [int(r.n_simulations)], "nonfinite_iterations": [int(r.n_nonfinite)],
                "status_counts": [json.dumps({STATUS_NAMES[int(s)]: int(np.sum(r.status == s))
                                              for s in np.unique(r.status)})],
            })  # fmt: skip
            results.append(pd.DataFrame(row))
            history_rows.append(pd.DataFrame({"case_id": "robust", "iteration": np.arange(r.history.shape[0]),
                                              "objective": r.history}))  # fmt: skip
        else:
            r = jax.tree.map(np.asarray, T.tune_leaves_per_case(*args, x0, *rest))
            part = frame.iloc[idx].reset_index(drop=True).copy()
            for k, v in _value_columns(r, paths, generic).items():
                part[k] = v
            part["objective_initial"] = r.objective_initial
            part["objective_tuned"] = r.objective_best
            part["simulations"] = r.n_simulations
            part["nonfinite_iterations"] = r.n_nonfinite
            part["status"] = [STATUS_NAMES[int(s)] for s in r.status]
            results.append(part)
            n_it = r.history.shape[1]
            history_rows.append(pd.DataFrame({
                "case_id": np.repeat(part["case_id"].to_numpy(), n_it), "iteration": np.tile(np.arange(n_it), len(idx)),
                "objective": r.history.reshape(-1),
            }))  # fmt: skip
    wall = time.perf_counter() - t0
    tuned = pd.concat(results, ignore_index=True)
    history = pd.concat(history_rows, ignore_index=True)
    meta = {
        "towjax_version": __version__, "sweep_file": spec.text, "mode": mode, "wall_s": wall,
        "objective": "see towjax.analysis.tune: weighted mean squares of psi1, Y1/L1, delta1, psi2, Y2/L2 and a "
        "soft peak of the tug-end tension over straight towing; gains G1 [-], G2 [s]",
        "weights": {k: float(getattr(weights, k)) for k in weights.__dataclass_fields__},
        "bounds": {k: float(getattr(bounds, k)) for k in bounds.__dataclass_fields__},
        "parameters": {p: {"min": float(lo), "max": float(hi), "column": column_stem(p)}
                       for p, lo, hi in zip(paths, lower, upper, strict=True)},
        "history": "objective per iteration; NaN where the simulation failed and after the case stopped",
    }  # fmt: skip
    if generic:
        meta.pop("bounds")
    out = Path(out_dir)
    for name, df in (("tuned.parquet", tuned), ("history.parquet", history)):
        tbl = pa.Table.from_pandas(df, preserve_index=False)
        tbl = tbl.replace_schema_metadata({**(tbl.schema.metadata or {}), b"towjax": json.dumps(meta).encode()})
        atomic_write(out / name, lambda tmp, tbl=tbl: pq.write_table(tbl, tmp))
    png = _history_png(history)
    atomic_write(out / "history.png", lambda tmp: Path(tmp).write_bytes(png))
    return {"mode": mode, "cases": len(frame), "wall_s": wall, "tuned": tuned, "out": str(out)}


def _history_png(history: pd.DataFrame) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    ids = list(dict.fromkeys(history["case_id"]))
    for cid in ids[:50]:
        h = history[history["case_id"] == cid]
        ax.plot(h["iteration"], h["objective"], lw=1, label=cid if len(ids) <= 8 else None)
    ax.set_xlabel("iteration")
    ax.set_ylabel("objective J [-]")
    ax.set_title(
        "gain tuning: objective per iteration" + (f" ({len(ids)} cases, first 50 shown)" if len(ids) > 50 else "")
    )
    if len(ids) <= 8:
        ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()
