"""Linearisation of any system about the equilibrium it declares, and its eigen-analysis.

For a system with ``equilibrium()`` (``towjax.core.System``), ``jacobian`` flattens the state
pytree (``jax.flatten_util.ravel_pytree``, the order of its leaves) and takes the Jacobian
A = d f / d y of ``vector_field`` at (t, y_eq) by forward-mode autodiff (exact, no finite
differences). ``linear_metrics`` returns the eigenvalues and the stability margin
max Re(lambda) [1/s] (negative: every small perturbation decays). A system whose equilibrium is
a steady motion (towing at constant speed) linearises in the frame it states: the Jacobian of
its own coordinates, rows and columns of cyclic coordinates (position along the track) included;
their zero eigenvalues are excluded from the margin with ``exclude_neutral`` (a tolerance on
|lambda|). A system with digital control linearises its continuous part only.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.flatten_util import ravel_pytree


def jacobian(system: Any, y_eq: Any | None = None, t: Array | float = 0.0) -> tuple[Array, Array]:
    """(A, y): the (n, n) Jacobian of ``system.vector_field`` at the flattened state y (n,),
    ``y_eq`` or ``system.equilibrium()``, time ``t`` [s]."""
    y_eq = system.equilibrium() if y_eq is None else y_eq
    flat, unravel = ravel_pytree(y_eq)

    def f(v: Array) -> Array:
        return ravel_pytree(system.vector_field(jnp.asarray(t, dtype=v.dtype), unravel(v)))[0]

    return jax.jacfwd(f)(flat), flat


def margin(eigenvalues: Array, exclude_neutral: float | None = None) -> Array:
    """max Re(lambda) [1/s]; with ``exclude_neutral`` the eigenvalues with |lambda| below it
    (neutral modes of cyclic coordinates) are left out."""
    re = eigenvalues.real
    if exclude_neutral is not None:
        re = jnp.where(jnp.abs(eigenvalues) < exclude_neutral, -jnp.inf, re)
    return jnp.max(re)


def linear_metrics(system: Any, exclude_neutral: float | None = 1e-9) -> dict[str, Array]:
    """Eigen-analysis of ``jacobian`` at the system's equilibrium: ``margin`` [1/s] (max real part,
    neutral modes below ``exclude_neutral`` excluded), ``stable`` (margin < 0), ``n_unstable``
    (eigenvalues with a positive real part) and ``eigenvalues`` (n,) complex. Vmappable."""
    A, _ = jacobian(system)
    lam = jnp.linalg.eigvals(A)
    m = margin(lam, exclude_neutral)
    return {"margin": m, "stable": m < 0, "n_unstable": jnp.sum(lam.real > 0), "eigenvalues": lam}


def envelope_rate(t: np.ndarray, x: np.ndarray) -> tuple[float, int]:
    """(s, n): the slope s [1/s] of log |x| through the local extrema of |x| (parabolic refinement
    between samples), and the number n of extrema it fits. ``t`` (k,) [s] equally spaced, ``x``
    (k,) a history of one oscillating mode. For x = C e^(s t) cos(w t + phi) the extrema are pi / w
    apart and lie on |C| e^(s t), so s is the mode's growth rate (the real part of its eigenvalue),
    to compare a nonlinear run with the linear margin. Plain numpy, not traceable."""
    a = np.abs(np.asarray(x, dtype=float))
    t = np.asarray(t, dtype=float)
    i = np.where((a[1:-1] >= a[:-2]) & (a[1:-1] > a[2:]))[0] + 1
    y0, y1, y2 = a[i - 1], a[i], a[i + 1]
    d = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    tk = t[i] + d * (t[1] - t[0])
    ak = y1 - 0.25 * (y0 - y2) * d
    return float(np.polyfit(tk, np.log(ak), 1)[0]), int(i.size)


GENERIC_COLUMNS: dict[str, tuple[str, str]] = {  # metric -> (column, unit)
    "margin": ("margin_per_s", "1/s"),
    "stable": ("stable", "bool"),
    "n_unstable": ("n_unstable", "-"),
}
