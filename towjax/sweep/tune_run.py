"""``towjax tune``: parameter tuning over the cases of a sweep file, results to a parquet directory.

The sweep file is an ordinary one with ``[analysis] kind = "tune"`` (settings in
``towjax.sweep.analysis_tune``). Every case starts from its own values of the system's default
tuned leaves (``TuneSpec.parameters``; for the tug-towline-barge system ``autopilot.G1`` /
``autopilot.G2_s``), or, with an ``[analysis] parameters`` table, the leaves it names start from
its ``initial`` values or each case's own.

- ``mode = "per_case"`` (default) gives every case its own gains and runs through the sweep
  engine (``towjax.sweep.execute.run_sweep`` with the tune analysis): chunks of
  ``[run] chunk_size`` cases, one parquet part per chunk, resume of an interrupted run, Dask
  (``scheduler`` / ``workers``), progress; OUT_DIR is the engine's results directory
  (``manifest.json``, ``sweep.toml``, ``cases/part-*.parquet`` with each case's loss history as
  the list column ``objective_history``, ``_chunks/``, ``summary.json``), and the files below are
  then written from its cases (read with ``pyarrow.dataset``);
- ``mode = "robust"`` finds one set of values minimising the mean objective over all cases. That
  optimisation couples every case in each step, so it cannot be split into chunks or resumed:
  its cases are built as the engine builds a chunk (``execute.prepare_chunk``, one structural
  group required) and tuned in one batch (``tune_leaves_robust``).

Written to OUT_DIR (each file atomically, ``towjax.io.atomic_write``):

- ``tuned.parquet``: one row per case (per_case) or one row (robust): inputs, the named leaves
  (``TuneSpec.names``: the tug's G1/G2) before and after (when tuned), with ``parameters`` (or
  for a default leaf without a name) also ``<path>_initial`` and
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
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from towjax import __version__
from towjax.sweep.analysis_tune import column_stem, value_columns
from towjax.sweep.cases import build_table
from towjax.sweep.spec import SweepSpec
from towjax.sweep.store import atomic_write


class TuneRunError(ValueError):
    """A sweep file that cannot be tuned as asked (named field and reason)."""


def _initial(systems: Any, paths: tuple[str, ...], initial: np.ndarray) -> np.ndarray:
    """(batch, P) starting values: ``initial`` where given, else each case's own leaf value."""
    from towjax.analysis import tune as T

    own = np.stack([np.asarray(T.get_leaf(systems, p), dtype=float) for p in paths], axis=-1)
    return np.where(np.isnan(initial), own, initial)


def _raise(errors: list[tuple[str, str]], generic: bool) -> None:
    if errors:
        where = "analysis.parameters." if generic else "analysis.bounds: "
        raise TuneRunError("; ".join(f"{where}{p}: {m}" for p, m in errors))


def _value_columns(r: Any, spec: Any, paths: tuple[str, ...], generic: bool) -> dict[str, Any]:
    """Columns of the initial and tuned values: the named leaves' (``TuneSpec.names``: G1/G2)
    where tuned, ``<path>_*`` per path (``analysis_tune.value_columns``)."""
    named, stems = value_columns(spec, paths, generic, always_named=False)
    cols: dict[str, Any] = {}
    for p, ini, tun, _ in named:
        cols.update({ini: r.initial_value(p), tun: r.value(p)})
    for p, ini, tun in stems:
        k = paths.index(p)
        cols[ini] = r.parameters_initial[..., k]
        cols[tun] = r.parameters[..., k]
    return cols


def _check_cases(spec: SweepSpec, table: Any, paths: tuple[str, ...], lower: np.ndarray, upper: np.ndarray,
                 initial: np.ndarray, generic: bool, robust: bool) -> None:  # fmt: skip
    """Before anything runs: every case's parameters build, the paths are scalar leaves of them
    and the starting values (``initial`` or each case's own) lie within the bounds."""
    from towjax.analysis import tune as T
    from towjax.core import registry
    from towjax.sweep.batch import parameters_batch

    entry = registry.get(spec.system)
    systems, errors = parameters_batch(entry.configuration, table.configs, table.frame["seed"].tolist())
    bad = [(i, e) for i, e in enumerate(errors) if e]
    if bad:
        raise TuneRunError("; ".join(f"case {i}: {e}" for i, e in bad[:8]))
    _raise(T.check_leaf_paths(systems, paths, batch_ndim=1), generic)
    x0 = _initial(systems, paths, initial)[: 1 if robust else None]
    _raise(T.check_leaf_bounds(paths, lower, upper, x0), generic)


def run_tune(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    resume: bool = False,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: Any = True,
) -> dict[str, Any]:
    """Tune the cases of ``spec`` and write the results directory; returns a summary dict
    (``mode``, ``cases``, ``wall_s``, ``tuned`` DataFrame, ``out``, ``value_pairs`` the
    (initial, tuned) columns to show: the named leaves', else the paths', and for per_case the
    engine's ``summary``). ``resume``, ``scheduler``, ``workers``, ``progress`` as for
    ``execute.run_sweep`` (per_case only; robust mode runs in this process in one batch).
    Raises ``TuneRunError`` (and writes nothing) for a file that cannot be tuned as asked."""
    from towjax.core import registry
    from towjax.sweep.analysis_tune import components, parameter_spec

    if spec.analysis != "tune":
        raise TuneRunError(f'analysis.kind: towjax tune needs kind = "tune", got {spec.analysis!r}')
    entry = registry.get(spec.system)
    if entry.tune is None:
        raise TuneRunError(f"system: system {entry.name!r} has no tuning objective (SystemEntry.tune)")
    tune_spec = entry.tune
    settings = spec.analysis_settings
    mode = settings.get("mode", "per_case")
    weights, bounds, options = components(settings, entry)
    paths, lower, upper, initial, generic = parameter_spec(settings, entry)
    table = build_table(spec)
    groups = list(dict.fromkeys(table.frame["group"]))
    robust = mode == "robust"
    if robust and len(groups) > 1:
        raise TuneRunError("analysis.mode: robust tuning needs one structural group (same node count and simulation)")
    _check_cases(spec, table, paths, lower, upper, initial, generic, robust)
    t0 = time.perf_counter()
    summary = None
    if robust:
        if scheduler or workers or resume:
            print("towjax tune: robust mode runs in this process in one batch (no Dask, nothing to resume)",
                  file=sys.stderr)  # fmt: skip
        tuned, history = _run_robust(spec, table, paths, lower, upper, initial, generic, weights, options, entry)
    else:
        from towjax.sweep.execute import run_sweep

        summary = run_sweep(spec, out_dir, resume=resume, scheduler=scheduler, workers=workers, progress=progress)
        tuned, history = _per_case_tables(out_dir, table, tune_spec, paths, generic)
    wall = time.perf_counter() - t0
    meta = {
        "towjax_version": __version__, "sweep_file": spec.text, "mode": mode, "wall_s": wall,
        "objective": tune_spec.description,
        "weights": _weights_dict(weights),
        "bounds": _bounds_meta(tune_spec, bounds),
        "parameters": {p: {"min": float(lo), "max": float(hi), "column": column_stem(p)}
                       for p, lo, hi in zip(paths, lower, upper, strict=True)},
        "history": "objective per iteration; NaN where the simulation failed and after the case stopped",
    }  # fmt: skip
    if generic:
        meta.pop("bounds")
    if summary is not None:
        meta["engine"] = {"results_dir": "this directory (cases/, manifest.json)", "n_chunks": summary.n_chunks,
                          "chunks_run": summary.chunks_run, "chunks_skipped": summary.chunks_skipped,
                          "backend": summary.backend}  # fmt: skip
    out = Path(out_dir)
    for name, df in (("tuned.parquet", tuned), ("history.parquet", history)):
        tbl = pa.Table.from_pandas(df, preserve_index=False)
        tbl = tbl.replace_schema_metadata({**(tbl.schema.metadata or {}), b"towjax": json.dumps(meta).encode()})
        atomic_write(out / name, lambda tmp, tbl=tbl: pq.write_table(tbl, tmp))
    png = _history_png(history)
    atomic_write(out / "history.png", lambda tmp: Path(tmp).write_bytes(png))
    named, stems = value_columns(tune_spec, paths, generic, always_named=False)
    pairs = [(ini, tun) for _, ini, tun, _ in named] or [(ini, tun) for _, ini, tun in stems]
    return {"mode": mode, "cases": len(table.frame), "wall_s": wall, "tuned": tuned, "out": str(out),
            "summary": summary, "value_pairs": pairs}  # fmt: skip


def _value_names(spec: Any, paths: tuple[str, ...], generic: bool) -> list[str]:
    """The value columns of tuned.parquet, in the order ``_value_columns`` makes them."""
    named, stems = value_columns(spec, paths, generic, always_named=False)
    return [c for _, ini, tun, _ in named for c in (ini, tun)] + [c for _, ini, tun in stems for c in (ini, tun)]


def _per_case_tables(out_dir: str | Path, table: Any, tune_spec: Any, paths: tuple[str, ...],
                     generic: bool) -> tuple[pd.DataFrame, pd.DataFrame]:  # fmt: skip
    """tuned and history tables of a per_case run from the engine's cases in ``out_dir``: rows by
    structural group (in order of first appearance), then design order, as one batch per
    group gave them; the case table's columns, then the values, objectives, counts, status."""
    from towjax.sweep.store import read_cases

    cases = read_cases(out_dir)
    rank = {g: k for k, g in enumerate(dict.fromkeys(table.frame["group"]))}
    order = np.argsort(cases["group"].map(rank).to_numpy(), kind="stable")
    cases = cases.iloc[order].reset_index(drop=True)
    tuned = cases[list(table.frame.columns)].copy()
    for col in _value_names(tune_spec, paths, generic):
        tuned[col] = cases[col].to_numpy(float)
    tuned["objective_initial"] = cases["objective_initial"].to_numpy(float)
    tuned["objective_tuned"] = cases["objective_tuned"].to_numpy(float)
    for col in ("simulations", "nonfinite_iterations"):
        tuned[col] = cases[col].to_numpy().astype(np.int64)
    tuned["status"] = cases["status"].to_numpy(object)
    hist = [np.asarray(h if h is not None else [], dtype=float) for h in cases["objective_history"]]
    n_it = np.array([len(h) for h in hist], dtype=np.int64)
    history = pd.DataFrame({
        "case_id": np.repeat(cases["case_id"].to_numpy(), n_it),
        "iteration": np.concatenate([np.arange(k) for k in n_it]) if len(n_it) else np.zeros(0, np.int64),
        "objective": np.concatenate(hist) if hist else np.zeros(0),
    })  # fmt: skip
    return tuned, history


def _run_robust(spec: SweepSpec, table: Any, paths: tuple[str, ...], lower: np.ndarray, upper: np.ndarray,
                initial: np.ndarray, generic: bool, weights: Any, options: Any,
                entry: Any) -> tuple[pd.DataFrame, pd.DataFrame]:  # fmt: skip
    """One gain set for all cases (one structural group): the cases built as the engine builds
    a chunk (``execute.prepare_chunk``), ``tune_leaves_robust`` on the whole batch."""
    import jax

    from towjax.analysis import tune as T
    from towjax.analysis.simulate import STATUS_NAMES
    from towjax.sweep.analysis_tune import prepare_for
    from towjax.sweep.cases import Chunk
    from towjax.sweep.execute import prepare_chunk, tasks_for

    n = len(table.frame)
    chunk = Chunk(0, str(table.frame["group"].iat[0]), tuple(range(n)), n)
    prep = prepare_chunk(tasks_for(spec, table, [chunk])[0])
    bad = [f"case {i}: {e}" for i, e in enumerate(prep.errors) if e]
    if bad:
        raise TuneRunError("; ".join(bad[:8]))
    if len(set(prep.window_starts.tolist())) > 1:
        raise TuneRunError("metrics.window_start_s: must be the same for all cases of a robust tuning run")
    systems, y0s = prep.systems, prep.y0s
    x0 = _initial(systems, paths, initial)[:1]
    args = (systems, y0s, float(prep.window_starts[0]), prep.options, paths)
    rest = (lower, upper, entry.tune.objective_terms, prepare_for(paths, entry), weights, options)
    r = jax.tree.map(np.asarray, T.tune_leaves_robust(*args, x0[0], *rest))
    row: dict[str, Any] = {"case_id": ["robust"], "cases": [n]}
    row.update({k: [float(v)] for k, v in _value_columns(r, entry.tune, paths, generic).items()})
    row.update({
        "objective_initial": [float(r.objective_initial)], "objective_tuned": [float(r.objective_best)],
        "simulations": [int(r.n_simulations)], "nonfinite_iterations": [int(r.n_nonfinite)],
        "status_counts": [json.dumps({STATUS_NAMES[int(s)]: int(np.sum(r.status == s))
                                      for s in np.unique(r.status)})],
    })  # fmt: skip
    history = pd.DataFrame({"case_id": "robust", "iteration": np.arange(r.history.shape[0]), "objective": r.history})
    return pd.DataFrame(row), history


def _bounds_meta(tune_spec: Any, bounds: dict[str, float]) -> dict[str, float]:
    """The default leaves' bounds for the metadata, ``<name>_min`` / ``<name>_max`` (no unit)."""
    from towjax.sweep.analysis_tune import _name_suffix, bound_keys

    out: dict[str, float] = {}
    for p in tune_spec.parameters:
        name = _name_suffix(tune_spec, p)[0]
        lo, hi = bound_keys(tune_spec, p)
        out[f"{name}_min"], out[f"{name}_max"] = float(bounds[lo]), float(bounds[hi])
    return out


def _weights_dict(weights: Any) -> dict[str, Any]:
    """The objective's weights for the metadata: the fields of a dataclass or ``equinox.Module``
    as floats (where scalar), else the leaves of the pytree by their paths."""
    import dataclasses

    import jax

    if dataclasses.is_dataclass(weights):
        out = {}
        for k in (f.name for f in dataclasses.fields(weights)):
            v = np.asarray(getattr(weights, k))
            out[k] = float(v) if v.size == 1 else v.tolist()
        return out
    if weights is None:
        return {}
    leaves = jax.tree_util.tree_leaves_with_path(weights)
    return {jax.tree_util.keystr(p): np.asarray(v).tolist() for p, v in leaves}


def _history_png(history: pd.DataFrame) -> bytes:
    """history.png: the objective against the iteration, one line per case (the first 50), drawn
    on a ``matplotlib.figure.Figure`` with the Agg canvas (no pyplot, no global backend change)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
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
    return buf.getvalue()
