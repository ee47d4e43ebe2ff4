"""Course-stability diagrams after Figs. 11 and 12 of Fitriadhy & Yasukawa (2011).

Matplotlib's object-oriented API, each figure on its own Agg canvas (importing or calling these
changes neither pyplot's state nor the global backend); the functions build and return figures and
never write files (saving belongs to ``towjax.cli``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import SymLogNorm
from matplotlib.figure import Figure


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A figure on its own Agg canvas (object-oriented API: no pyplot, no global backend)."""
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def figure_stability_maps(
    x: Any,
    y: Any,
    margins: Mapping[str, Any],
    *,
    x_label: str,
    y_label: str,
    title: str = "",
    hlines: Sequence[tuple[float, str]] = (),
) -> Figure:
    """One panel per entry of ``margins``: the stability margin over an (x, y) grid.

    ``x`` (nx,), ``y`` (ny,) the grid coordinates (ratios such as l' = l / L2); ``margins`` maps a
    panel title to an (ny, nx) array of the largest real part of the eigenvalues [1/s] (negative =
    stable). The colour is the margin on a symmetric-log scale (blue stable, red unstable); the
    stability boundary, margin = 0, is drawn as a thick black line and the stable region is
    hatched. ``hlines`` are (y value, label) reference lines, e.g. the bow (l'_B = 0.5) or
    l'_B = N'v / Y'v. Returns the figure (the caller saves or closes it).
    """
    xs, ys = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    panels = {k: np.asarray(v, dtype=float) for k, v in margins.items()}
    finite = np.concatenate([np.abs(v[np.isfinite(v)]).ravel() for v in panels.values()] + [np.array([1e-3])])
    vmax = float(np.quantile(finite, 0.98))
    norm = SymLogNorm(linthresh=max(vmax * 1e-2, 1e-5), vmin=-vmax, vmax=vmax, base=10)
    n = len(panels)
    fig = new_figure(figsize=(5.2 * n + 1.0, 4.6))
    axes = fig.subplots(1, n, squeeze=False)
    mesh = None
    for ax, (name, m) in zip(axes[0], panels.items(), strict=True):
        mesh = ax.pcolormesh(xs, ys, m, cmap="RdBu_r", norm=norm, shading="auto", rasterized=True)
        if np.nanmin(m) < 0 < np.nanmax(m):
            ax.contourf(xs, ys, m, levels=[-np.inf, 0.0], colors="none", hatches=["//"])
            ax.contour(xs, ys, m, levels=[0.0], colors="k", linewidths=2.0)
        for yv, label in hlines:
            if ys.min() <= yv <= ys.max():
                ax.axhline(yv, color="0.3", ls="--", lw=0.9)
                ax.annotate(label, (xs.max(), yv), xytext=(-3, 2), textcoords="offset points", ha="right",
                            va="bottom", fontsize="x-small", color="0.1",
                            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.7})  # fmt: skip
        stable = float(np.mean(m < 0))
        ax.set_title(f"{name}\nstable (hatched): {100 * stable:.0f} % of the plane", fontsize="medium")
        ax.set_xlabel(x_label)
        ax.set_ylabel(y_label)
    if mesh is not None:
        cb = fig.colorbar(mesh, ax=axes[0].tolist(), shrink=0.9)
        cb.set_label("stability margin: max Re(eigenvalue) [1/s]; black line = 0")
    if title:
        fig.suptitle(title, fontsize="medium")
    return fig


def close(fig: Figure) -> None:
    """Release a figure built here (its artists; the figures are not registered with pyplot)."""
    fig.clear()
