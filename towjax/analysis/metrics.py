"""Reductions of a saved run that any system's metrics use (window, mean, half range, period).

All functions work on one run (time axis first) and are jit/vmap/grad-compatible (masks
instead of slicing, fixed shapes). A system's own metrics (e.g. Table 5's for the
tug-towline-barge system, ``towjax.systems.tug_towline_barge.metrics``) are built from these.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array


def window_mask(ts: Array, window_start: Array | float) -> Array:
    """Boolean mask (n,) of the samples with t >= window_start [s]."""
    return ts >= window_start


def masked_mean(x: Array, mask: Array) -> Array:
    """Mean of ``x`` over ``mask`` (0 for an empty mask)."""
    return jnp.sum(jnp.where(mask, x, 0.0)) / jnp.maximum(jnp.sum(mask), 1)


def masked_max(x: Array, mask: Array) -> Array:
    """Maximum of ``x`` over ``mask`` (-inf for an empty mask)."""
    return jnp.max(jnp.where(mask, x, -jnp.inf))


def half_range(x: Array, mask: Array) -> Array:
    """(max - min) / 2 of ``x`` over ``mask``."""
    return 0.5 * (jnp.max(jnp.where(mask, x, -jnp.inf)) - jnp.min(jnp.where(mask, x, jnp.inf)))


def mean_crossing_period(ts: Array, x: Array, mask: Array) -> Array:
    """Period [s] from the crossings of ``x`` through its window mean, crossing times
    interpolated linearly between samples: 2 (t_last - t_first) / (n_crossings - 1); NaN when
    fewer than three crossings fall in the window (less than one full period)."""
    xm = x - masked_mean(x, mask)
    a, b = xm[:-1], xm[1:]
    pair = mask[:-1] & mask[1:]
    crossing = pair & (a * b < 0.0)
    frac = a / jnp.where(crossing, a - b, 1.0)
    t_cross = ts[:-1] + frac * (ts[1:] - ts[:-1])
    n = jnp.sum(crossing)
    t_first = jnp.min(jnp.where(crossing, t_cross, jnp.inf))
    t_last = jnp.max(jnp.where(crossing, t_cross, -jnp.inf))
    period = 2.0 * (t_last - t_first) / jnp.maximum(n - 1, 1)
    return jnp.where(n >= 3, period, jnp.nan)
