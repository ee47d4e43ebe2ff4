"""Metrics of a simulated tow of the tug-towline-barge system, with the definitions of Table 5
of Fitriadhy & Yasukawa (2011).

All metrics are computed over the analysis window ``t >= window_start``. The scenario default is
1 s, the paper's: "snapshots of towing motions trajectories were taken from t = 1 s until
t = 650 s" (section 5). Definitions, on the saved samples (uniform spacing):

- ``u1_mean`` [m/s]: mean of the tug's surge velocity u1.
- amplitudes ``psi1_amplitude``, ``psi2_amplitude``, ``delta1_amplitude`` [rad] and lateral
  excursions ``Y1_amplitude``, ``Y2_amplitude`` [m]: half the peak-to-peak range,
  (max - min) / 2, of the signal in the window.
- ``psi2_period`` [s]: from the crossings of psi2 through its window mean, with the crossing
  times interpolated linearly between samples: 2 (t_last - t_first) / (n_crossings - 1).
  NaN when fewer than three crossings fall in the window (less than one full period).
- ``tension_tug_peak``, ``tension_tug_mean``, ``tension_barge_peak``, ``tension_barge_mean`` [N]:
  maximum and mean of the line force magnitude at each tow point.
- ``leg_tension_peak`` [N]: the larger bridle leg's peak tension; ``bridle_slack_fraction`` [-]:
  the fraction of the window's samples with one leg slack (both 0 without a bridle, or when the
  saved channels lack the bridle's).

Everything is jit/vmap/grad-compatible (masks instead of slicing, fixed shapes).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import jax.numpy as jnp
from jax import Array

from towjax.analysis.metrics import half_range, masked_mean, mean_crossing_period, window_mask
from towjax.systems.tug_towline_barge.tables import METRIC_COLUMNS, METRIC_CONVERSIONS

METRIC_UNITS: dict[str, str] = {
    "u1_mean": "m/s",
    "psi1_amplitude": "rad",
    "psi2_amplitude": "rad",
    "delta1_amplitude": "rad",
    "Y1_amplitude": "m",
    "Y2_amplitude": "m",
    "psi2_period": "s",
    "tension_tug_peak": "N",
    "tension_tug_mean": "N",
    "tension_barge_peak": "N",
    "tension_barge_mean": "N",
    "leg_tension_peak": "N",
    "bridle_slack_fraction": "-",
}


def towing_metrics(ts: Array, channels: dict[str, Array], window_start: Array | float = 1.0) -> dict[str, Array]:
    """Table 5 metrics of one run (see module docstring); ``channels`` as saved by ``simulate``."""
    m = window_mask(ts, window_start)
    if "bridle_leg_slack" in channels:
        legs = jnp.maximum(channels["leg_tension_port"], channels["leg_tension_starboard"])
        leg_peak = jnp.max(jnp.where(m, legs, -jnp.inf))
        slack = masked_mean(channels["bridle_leg_slack"], m)
    else:
        leg_peak = slack = jnp.zeros_like(ts[0])
    return {
        "u1_mean": masked_mean(channels["u1"], m),
        "psi1_amplitude": half_range(channels["psi1"], m),
        "psi2_amplitude": half_range(channels["psi2"], m),
        "delta1_amplitude": half_range(channels["delta1"], m),
        "Y1_amplitude": half_range(channels["Y1"], m),
        "Y2_amplitude": half_range(channels["Y2"], m),
        "psi2_period": mean_crossing_period(ts, channels["psi2"], m),
        "tension_tug_peak": jnp.max(jnp.where(m, channels["tension_tug"], -jnp.inf)),
        "tension_tug_mean": masked_mean(channels["tension_tug"], m),
        "tension_barge_peak": jnp.max(jnp.where(m, channels["tension_barge"], -jnp.inf)),
        "tension_barge_mean": masked_mean(channels["tension_barge"], m),
        "leg_tension_peak": leg_peak,
        "bridle_slack_fraction": slack,
    }


# display column -> (unit, description) in table order: the columns of ``towjax simulate``'s
# metrics table and the sweep's case table (``tables.METRIC_COLUMNS``)
DISPLAY_METRICS: dict[str, tuple[str, str]] = {k: (c.unit, c.description) for k, c in METRIC_COLUMNS.items()}


def display_metrics(metrics: Mapping[str, Any], tug_length: float, barge_length: float) -> dict[str, float]:
    """Metrics of ``towing_metrics`` (SI, radians) in display units, keyed as ``DISPLAY_METRICS``
    (``tables.METRIC_CONVERSIONS``): angles [rad] -> [deg], tensions [N] -> [kN]; the lateral
    amplitudes Y1, Y2 [m] also divided by the tug length ``tug_length`` [m] and the towed-ship
    length ``barge_length`` [m]. Floats, NaN where a metric is undefined (no full psi2 period)."""
    lengths = {"L1": float(tug_length), "L2": float(barge_length)}
    out = {}
    for col, (_, key, factor, per) in METRIC_CONVERSIONS.items():
        v = float(metrics[key]) * factor
        out[col] = v / lengths[per] if per is not None else v
    return out
