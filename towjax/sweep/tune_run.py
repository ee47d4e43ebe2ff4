"""``towjax tune``: gain tuning over the cases of a sweep file, results to a parquet directory.

The sweep file is an ordinary one with ``[analysis] kind = "tune"`` (settings in
``towjax.sweep.analysis_tune``); ``mode = "per_case"`` gives every case its own gains (one
vmapped optimisation per structural group), ``mode = "robust"`` one gain pair minimising the
mean objective over all cases (one structural group required). Every case starts from its own
``autopilot.G1`` / ``autopilot.G2_s``. Written to OUT_DIR (each file atomically):

- ``tuned.parquet``: one row per case (per_case) or one row (robust): inputs, G1/G2 before and
  after, the objective before and after, simulations used, status;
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


def run_tune(spec: SweepSpec, out_dir: str | Path) -> dict[str, Any]:
    """Tune the cases of ``spec`` and write the results directory; returns a summary dict."""
    import jax

    from towjax import __version__, scenario
    from towjax.analysis import tune as T
    from towjax.analysis.simulate import STATUS_NAMES
    from towjax.sweep.analysis_tune import components

    if spec.analysis != "tune":
        raise TuneRunError(f'analysis.kind: towjax tune needs kind = "tune", got {spec.analysis!r}')
    settings = spec.analysis_settings
    mode = settings.get("mode", "per_case")
    weights, bounds, options = components(settings)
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
        G1_0 = np.asarray(systems.autopilot.G1, dtype=float)
        G2_0 = np.asarray(systems.autopilot.G2, dtype=float)
        ws, opts = cases[0].window_start, cases[0].options
        if mode == "robust":
            r = T.tune_robust(systems, y0s, ws, opts, float(G1_0[0]), float(G2_0[0]), weights, bounds, options)
            r = jax.tree.map(np.asarray, r)
            results.append(pd.DataFrame({
                "case_id": ["robust"], "cases": [len(idx)], "G1_initial": [float(r.G1_initial)],
                "G2_initial_s": [float(r.G2_initial)], "G1_tuned": [float(r.G1)], "G2_tuned_s": [float(r.G2)],
                "objective_initial": [float(r.objective_initial)], "objective_tuned": [float(r.objective_best)],
                "simulations": [int(r.n_simulations)], "nonfinite_iterations": [int(r.n_nonfinite)],
                "status_counts": [json.dumps({STATUS_NAMES[int(s)]: int(np.sum(r.status == s))
                                              for s in np.unique(r.status)})],
            }))  # fmt: skip
            history_rows.append(pd.DataFrame({"case_id": "robust", "iteration": np.arange(r.history.shape[0]),
                                              "objective": r.history}))  # fmt: skip
        else:
            r = jax.tree.map(np.asarray, T.tune_per_case(systems, y0s, ws, opts, G1_0, G2_0, weights, bounds, options))
            part = frame.iloc[idx].reset_index(drop=True).copy()
            part["G1_initial"] = r.G1_initial
            part["G2_initial_s"] = r.G2_initial
            part["G1_tuned"] = r.G1
            part["G2_tuned_s"] = r.G2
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
    }  # fmt: skip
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
