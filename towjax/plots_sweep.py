"""Figures of a sweep's ``cases`` table: a metric against one input, or over two inputs.

Matplotlib's object-oriented API, each figure on its own Agg canvas (importing or calling these
changes neither pyplot's state nor the global backend); the functions build and return figures and
never read or write files (``towjax.cli`` reads the results directory and saves the figure).
Rows whose ``status`` is not "ok" (or "out_of_range", whose metrics are kept) carry NaN metrics
and are left out of the lines; in a heat map a cell without any such case is grey. Where several
cases share a plotted point (other inputs vary too, or repeated seeds), the point is their mean
and the title says so.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

MAX_LEGEND_ENTRIES = 12
MAX_ANNOTATED_CELLS = 144


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A figure on its own Agg canvas (object-oriented API: no pyplot, no global backend)."""
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _label(col: str, units: Mapping[str, str] | None) -> str:
    unit = (units or {}).get(col, "")
    return f"{col} [{unit}]" if unit and unit not in ("-", "text", "bool", "count") else col


def _is_numeric(s: pd.Series) -> bool:
    return pd.api.types.is_numeric_dtype(s) and not pd.api.types.is_bool_dtype(s)


def _sorted_unique(s: pd.Series) -> list[Any]:
    vals = list(pd.unique(s))
    try:
        return sorted(vals)
    except TypeError:
        return vals


def _per_point_note(df: pd.DataFrame, keys: list[str]) -> str:
    n = df.groupby(keys, dropna=False).size()
    return f"; mean of {n.min()}-{n.max()} cases per point" if n.max() > 1 else ""


def figure_sweep_line(
    df: pd.DataFrame,
    x: str,
    y: str,
    color: str | None = None,
    units: Mapping[str, str] | None = None,
    title: str = "",
) -> Figure:
    """Metric ``y`` against input ``x``, one line per value of input ``color`` (a colour scale
    and markers when ``color`` takes more than 12 values or ``x`` is not a grid, as in random
    designs). ``df``: rows of the cases table; ``units``: column -> unit for the labels."""
    fig = new_figure(figsize=(7.5, 4.8))
    ax = fig.subplots()
    ok = df[np.isfinite(pd.to_numeric(df[y], errors="coerce"))]
    keys = [x] + ([color] if color else [])
    grid = ok.groupby(keys, dropna=False).size().max() > 1 if len(ok) else False
    many_x = ok[x].nunique() > 50 and not grid
    note = _per_point_note(ok, keys) if len(ok) else ""
    if color and ok[color].nunique() > MAX_LEGEND_ENTRIES and _is_numeric(ok[color]):
        sc = ax.scatter(ok[x], ok[y], c=ok[color], s=12, cmap="viridis")
        fig.colorbar(sc, ax=ax, label=_label(color, units))
        note = ""
    else:
        groups = [(None, ok)] if not color else [(v, ok[ok[color] == v]) for v in _sorted_unique(ok[color])]
        for value, part in groups:
            label = None
            if color is not None:
                label = f"{color} = {value:g}" if _is_numeric(ok[color]) else f"{color} = {value}"
            if many_x:
                ax.plot(part[x], part[y], "o", ms=3, label=label)
            else:
                mean = part.groupby(x, dropna=False)[y].mean()
                mean = mean.sort_index() if _is_numeric(part[x]) else mean
                ax.plot(
                    mean.index if _is_numeric(part[x]) else [str(i) for i in mean.index], mean.values, "o-", label=label
                )
        if color:
            ax.legend(loc="best", fontsize="small")
    ax.set_xlabel(_label(x, units))
    ax.set_ylabel(_label(y, units))
    n_bad = int(len(df) - len(ok))
    extra = f"; {n_bad} case(s) without a value left out" if n_bad else ""
    ax.set_title((title + "\n" if title else "") + f"{y} vs {x}{note}{extra}", fontsize="medium")
    ax.grid(True, alpha=0.3)
    return fig


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres: midpoints, ends extended by half a step."""
    v = np.asarray(values, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5]) if v[0] == 0 else np.array([v[0] * 0.95, v[0] * 1.05])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def figure_sweep_heatmap(
    df: pd.DataFrame,
    x: str,
    y: str,
    value: str,
    units: Mapping[str, str] | None = None,
    title: str = "",
) -> Figure:
    """Metric ``value`` over inputs ``x`` and ``y``: a heat map when the cases form a grid (cells
    centred on the values, annotated when there are at most 144), else a scatter coloured by
    the metric (random designs). Grey cells: no ok case there."""
    fig = new_figure(figsize=(7.5, 5.6))
    ax = fig.subplots()
    vals = pd.to_numeric(df[value], errors="coerce")
    data = df.assign(**{value: vals})
    xs, ys = _sorted_unique(data[x]), _sorted_unique(data[y])
    n_pairs = data.groupby([x, y], dropna=False).ngroups
    is_grid = len(xs) * len(ys) <= 4 * n_pairs and len(xs) * len(ys) <= 250_000
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.8")
    note = ""
    if is_grid:
        table = data.pivot_table(index=y, columns=x, values=value, aggfunc="mean", dropna=False)
        table = table.reindex(index=ys, columns=xs)
        counts = data.groupby([x, y], dropna=False).size()
        if counts.max() > 1:
            note = f"; mean of {counts.min()}-{counts.max()} cases per cell"
        z = np.ma.masked_invalid(table.to_numpy(dtype=float))
        numeric_x, numeric_y = _is_numeric(data[x]), _is_numeric(data[y])
        ex = _edges(np.asarray(xs, dtype=float)) if numeric_x else np.arange(len(xs) + 1) - 0.5
        ey = _edges(np.asarray(ys, dtype=float)) if numeric_y else np.arange(len(ys) + 1) - 0.5
        mesh = ax.pcolormesh(ex, ey, z, cmap=cmap, shading="flat")
        fig.colorbar(mesh, ax=ax, label=_label(value, units))
        cx = np.asarray(xs, dtype=float) if numeric_x else np.arange(len(xs))
        cy = np.asarray(ys, dtype=float) if numeric_y else np.arange(len(ys))
        if not numeric_x:
            ax.set_xticks(cx, [str(v) for v in xs])
        if not numeric_y:
            ax.set_yticks(cy, [str(v) for v in ys])
        if z.size <= MAX_ANNOTATED_CELLS:
            finite = z.compressed()
            mid = 0.5 * (finite.min() + finite.max()) if finite.size else 0.0
            for i, yv in enumerate(cy):
                for j, xv in enumerate(cx):
                    if not np.ma.is_masked(z[i, j]):
                        ax.text(xv, yv, f"{z[i, j]:.3g}", ha="center", va="center", fontsize="x-small",
                                color="white" if z[i, j] < mid else "black")  # fmt: skip
    else:
        finite = data[np.isfinite(data[value])]
        sc = ax.scatter(finite[x], finite[y], c=finite[value], s=14, cmap=cmap)
        fig.colorbar(sc, ax=ax, label=_label(value, units))
        bad = data[~np.isfinite(data[value])]
        if len(bad):
            ax.scatter(bad[x], bad[y], marker="x", s=14, color="0.5", label="no value (status not ok)")
            ax.legend(loc="best", fontsize="small")
    ax.set_xlabel(_label(x, units))
    ax.set_ylabel(_label(y, units))
    ax.set_title((title + "\n" if title else "") + f"{value} over {x} and {y}{note}", fontsize="medium")
    return fig


def close(fig: Figure) -> None:
    """Release a figure made here (its artists; the figures are not registered with pyplot)."""
    fig.clear()
