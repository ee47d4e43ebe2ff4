"""Figures of one run of any system (a system's own run figure lives in its folder, e.g.
``towjax.systems.tug_towline_barge.plots.figure_run``, after Fig. 7 of Fitriadhy & Yasukawa 2011).

Matplotlib's object-oriented API, each figure on its own Agg canvas (importing or calling these
changes neither pyplot's state nor the global backend); the functions here build and return figures
and never write files (saving belongs to ``towjax.cli``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A figure on its own Agg canvas (object-oriented API: no pyplot, no global backend)."""
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def figure_channels(ts: Any, channels: Mapping[str, Any], table: Mapping[str, Any], title: str = "") -> Figure:
    """Time histories of every saved channel of one run of any system, one panel each, in the
    display units of the system's channel table (``table``: channel -> ``towjax.core.Channel``,
    ``column`` and ``factor`` from SI). ``ts`` (n,) [s]; ``channels`` channel -> (n,) SI values.
    The fallback of ``towjax simulate --plot`` for a system without a "run" plot of its own."""
    names = [k for k in table if k in channels]
    fig = new_figure((8.0, 1.6 * max(len(names), 1) + 0.6))
    axes = fig.subplots(max(len(names), 1), 1, sharex=True, squeeze=False)[:, 0]
    t = np.asarray(ts, dtype=float)
    for ax, name in zip(axes, names, strict=False):
        ch = table[name]
        ax.plot(t, np.asarray(channels[name], dtype=float) * ch.factor, lw=1.0)
        ax.set_ylabel(ch.column, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
