"""The "stability" analysis: linear course stability of every case (sections 3 and 6 of
Fitriadhy & Yasukawa 2011) inside the sweep engine.

Selected in a sweep file by ``[analysis] kind = "stability"``; optional keys
``rudder_derivatives = "model" | "table2"`` (see docs/stability.md) and ``autodiff = false``
(also the margins of the Jacobian of the nonlinear model; costly). Columns, units in the names:
speed_mps, margin_eq50_per_s, margin_eq50_steering_per_s, stable_eq50, D0..D4, D_hurwitz,
stable_towed_alone (and margin_autodiff_per_s, margin_autodiff_ships_per_s). ``status`` is
"ok" when the margins are finite, else "nan". No simulation runs, so no time series.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from towjax.sweep.analyses import Analysis, AnalysisOutput, register

_COLUMNS: dict[str, tuple[str, str]] = {  # metric -> (column, unit)
    "speed": ("speed_mps", "m/s"),
    "margin_eq50": ("margin_eq50_per_s", "1/s"),
    "margin_eq50_steering": ("margin_eq50_steering_per_s", "1/s"),
    "stable_eq50": ("stable_eq50", "bool"),
    "D0": ("D0", "-"),
    "D1": ("D1", "-"),
    "D2": ("D2", "-"),
    "D3": ("D3", "-"),
    "D4": ("D4", "-"),
    "D_hurwitz": ("D_hurwitz", "-"),
    "stable_towed_alone": ("stable_towed_alone", "bool"),
    "margin_autodiff": ("margin_autodiff_per_s", "1/s"),
    "margin_autodiff_ships": ("margin_autodiff_ships_per_s", "1/s"),
}


def _check(settings: Mapping[str, Any]) -> list[tuple[str, str]]:
    errors = []
    for key, value in settings.items():
        if key == "rudder_derivatives":
            if value not in ("model", "table2"):
                errors.append((key, f'must be "model" or "table2", got {value!r}'))
        elif key == "autodiff":
            if not isinstance(value, bool):
                errors.append((key, f"must be true or false, got {value!r}"))
        else:
            errors.append((key, "unknown key; expected one of ['autodiff', 'rudder_derivatives']"))
    return errors


def _batched(options: Any, settings: Mapping[str, Any], timeseries: Any):
    import jax

    from towjax.analysis.stability import stability_metrics

    rd = settings.get("rudder_derivatives", "model")
    autodiff = bool(settings.get("autodiff", False))

    def one(system: Any, y0: Any, window_start: Any) -> dict[str, Any]:
        return stability_metrics(system, rudder_derivatives=rd, autodiff=autodiff)

    return jax.vmap(one)


def _finish(raw: dict[str, np.ndarray], systems: Any) -> AnalysisOutput:
    finite = np.isfinite(np.asarray(raw["margin_eq50"], dtype=float))
    columns: dict[str, np.ndarray] = {"status": np.where(finite, "ok", "nan").astype(object)}
    for key, (col, unit) in _COLUMNS.items():
        if key in raw:
            columns[col] = np.asarray(raw[key], dtype=bool if unit == "bool" else float)
    return AnalysisOutput(columns, None)


register(
    Analysis(
        name="stability",
        description="linear course stability: Hurwitz D0-D4 of the towed ship and the eq. (50) margin",
        outputs={col: unit for key, (col, unit) in _COLUMNS.items() if not key.startswith("margin_autodiff")},
        batched=_batched,
        finish=_finish,
        bytes_per_case=lambda config, timeseries: 64 * 1024,
        check_settings=_check,
    )
)
