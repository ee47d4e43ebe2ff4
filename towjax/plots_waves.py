"""Figures of a sea state: the spectrum against its realisation's periodogram, and an elevation record.

Matplotlib's object-oriented API, each figure on its own Agg canvas (importing or calling these
changes neither pyplot's state nor the global backend); the functions build and return figures
and never write files.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from towjax.analysis.spectral import periodogram

__all__ = ["figure_elevation", "figure_spectrum"]


def new_figure(figsize: tuple[float, float]) -> Figure:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _band_averaged(omega: np.ndarray, power: np.ndarray, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """Average a periodogram over consecutive blocks of ``bins`` frequencies (a smoother estimate)."""
    m = (len(omega) - 1) // bins
    w = omega[1 : 1 + m * bins].reshape(m, bins).mean(axis=1)
    p = power[1 : 1 + m * bins].reshape(m, bins).mean(axis=1)
    return w, p


def figure_spectrum(
    omega: Any,
    density: Any,
    t: Any,
    eta: Any,
    *,
    spectra: Sequence[tuple[Any, Any, str]] = (),
    smoothing_bins: int = 16,
    title: str = "",
) -> Figure:
    """The spectrum S(omega) [m^2 s/rad] on the grid ``omega`` [rad/s] with the periodogram of a
    realisation's elevation record ``eta`` [m] sampled at times ``t`` [s] (uniform), averaged over
    ``smoothing_bins`` neighbouring frequencies; ``spectra`` adds (omega, density, label) curves
    (other sea states). Hs from m0 of both is in the legend. Returns the figure."""
    omega, density = np.asarray(omega, dtype=float), np.asarray(density, dtype=float)
    t, eta = np.asarray(t, dtype=float), np.asarray(eta, dtype=float)
    w_p, p = (np.asarray(a) for a in periodogram(eta, float(t[1] - t[0])))
    w_s, p_s = _band_averaged(w_p, p, smoothing_bins)
    fig = new_figure((7.2, 4.0))
    ax = fig.subplots()
    hs = 4.0 * np.sqrt(np.trapezoid(density, omega))
    ax.plot(omega, density, "k-", lw=2, label=f"spectrum (Hs = {hs:.2f} m)")
    for w, s, label in spectra:
        ax.plot(np.asarray(w), np.asarray(s), "-", lw=1, label=label)
    hs_rec = 4.0 * np.sqrt(np.mean(eta**2))
    ax.step(w_s, p_s, where="mid", color="C3", lw=1, label=f"periodogram of the record (4 rms = {hs_rec:.2f} m)")
    ax.set_xlim(0.0, float(omega.max()))
    ax.set_xlabel("circular frequency omega [rad/s]")
    ax.set_ylabel("S(omega) [m^2 s/rad]")
    ax.set_title(title)
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return fig


def figure_elevation(t: Any, eta: Any, *, labels: Sequence[str] | None = None, title: str = "") -> Figure:
    """Wave elevation records ``eta`` [m] (one (n,) record or (k, n) records) against time ``t`` [s]."""
    t = np.asarray(t, dtype=float)
    records = np.atleast_2d(np.asarray(eta, dtype=float))
    fig = new_figure((7.2, 3.0))
    ax = fig.subplots()
    for i, record in enumerate(records):
        ax.plot(t, record, lw=1, label=None if labels is None else labels[i])
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("elevation eta [m]")
    ax.set_title(title)
    if labels is not None:
        ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return fig
