"""The "stability" analysis: linear stability of every case inside the sweep engine.

Selected in a sweep file by ``[analysis] kind = "stability"``. A system whose registry entry
brings its own linear theory (``SystemEntry.stability``, a ``Stability``; the tug-towline-barge system: eq. (50)
and the Hurwitz coefficients of Fitriadhy & Yasukawa 2011, sections 3 and 6, settings
``rudder_derivatives`` and ``autodiff``) gets its columns (``Stability.columns``);
any other system gets the generic eigen-analysis of the Jacobian at its declared equilibrium
(``towjax.analysis.linear.linear_metrics``: ``margin_per_s``, ``stable``, ``n_unstable``).
``status`` is "ok" when the margin is finite, else "nan". No simulation runs, so no time series;
the analysis needs only the parameters (``Analysis.parameters_only``), which the engine builds
for a whole chunk at once where the system allows (``towjax.sweep.batch.parameters_batch``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from towjax.sweep.analyses import Analysis, AnalysisOutput, register


def _entry_of(system_type: type) -> Any:
    from towjax.sweep.analyses import entry_of_type

    return entry_of_type(system_type)


def _own(entry: Any) -> Any:
    """The system's own ``Stability`` analysis, or None for the generic one."""
    own = entry.stability if entry is not None else None
    return own if own is not None and own.analysis is not None else None


def _columns(entry: Any) -> dict[str, tuple[str, str]]:
    from towjax.analysis.linear import GENERIC_COLUMNS

    own = _own(entry)
    return dict(own.columns) if own is not None else GENERIC_COLUMNS


def _check(entry: Any, settings: Mapping[str, Any]) -> list[tuple[str, str]]:
    own = _own(entry)
    if own is not None and own.check_settings is not None:
        return own.check_settings(settings)
    from towjax.core.system import System

    if own is None and entry.system_type.equilibrium is System.equilibrium:
        return [("kind", f"system {entry.name!r} declares no equilibrium to linearise about")]
    return [(k, "unknown key; the generic stability analysis takes only kind") for k in settings]


def _batched(options: Any, settings: Mapping[str, Any], timeseries: Any):
    import jax

    from towjax.analysis.linear import linear_metrics

    def batch(systems: Any, y0s: Any, window_starts: Any) -> dict[str, Any]:
        own = _own(_entry_of(type(systems)))
        if own is not None:
            return jax.vmap(lambda s: own.analysis(s, settings))(systems)
        out = jax.vmap(linear_metrics)(systems)
        out.pop("eigenvalues")
        return out

    return batch


def _finish(raw: dict[str, np.ndarray], systems: Any) -> AnalysisOutput:
    cols = _columns(_entry_of(type(systems)))
    margin_key = next(k for k, (c, _) in cols.items() if c.startswith("margin"))
    finite = np.isfinite(np.asarray(raw[margin_key], dtype=float))
    columns: dict[str, np.ndarray] = {"status": np.where(finite, "ok", "nan").astype(object)}
    for key, (col, unit) in cols.items():
        if key in raw:
            columns[col] = np.asarray(raw[key], dtype=bool if unit == "bool" else float)
    return AnalysisOutput(columns, None)


def _outputs(system_type: type, settings: Mapping[str, Any]) -> dict[str, str]:
    cols = _columns(_entry_of(system_type))
    autodiff = bool(settings.get("autodiff", False))
    return {col: unit for key, (col, unit) in cols.items() if autodiff or not key.startswith("margin_autodiff")}


register(
    Analysis(
        name="stability",
        description="linear stability about the system's equilibrium (for the tug-towline-barge system: "
        "Hurwitz D0-D4 of the towed ship and the eq. (50) margin)",
        outputs=_outputs,
        batched=_batched,
        finish=_finish,
        bytes_per_case=lambda case, settings, timeseries: 64 * 1024,
        check_settings=_check,
        parameters_only=True,  # linearised about the equilibrium: no initial state, no simulation
        # one device: split over 2 CPU devices (shard_map or GSPMD alike) the program hung in its
        # run from about 100 cases per device on (jax 0.10.2, 2 cores); on one device a 10,000-case
        # chunk takes ~0.25 s, so splitting it would gain little
        split_over_devices=False,
    )
)
