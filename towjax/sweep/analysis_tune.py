"""The "tune" analysis: per-case gradient tuning of the autopilot gains inside the sweep engine.

Selected in a sweep file by ``[analysis] kind = "tune"``; every case starts from its own
``autopilot.G1`` and ``autopilot.G2_s`` (so a sweep axis over them sets the starting points) and
gets its own best gains (``towjax.analysis.tune.tune_case``, vmapped over each chunk). Extra keys
of ``[analysis]`` (all optional):

    learning_rate = 0.1        max_iterations = 40        patience = 8        rtol = 1e-3
    checkpoints = 1000         # stored states of the recursive-checkpoint adjoint
    weights = {psi1 = 1, Y1 = 1, delta1 = 1, psi2 = 1, Y2 = 1, tension = 1}
    references = {psi1_deg = 1, psi2_deg = 10, delta1_deg = 10}
    bounds = {G1_min = 0.05, G1_max = 30, G2_min_s = 0, G2_max_s = 60}

Columns: G1_initial, G2_initial_s, G1_tuned, G2_tuned_s, objective_initial, objective_tuned,
simulations (gradient evaluations), nonfinite_iterations, and status (of the run at the tuned
gains). ``mode = "robust"`` (one gain pair for all cases) and the loss history are served by
``towjax tune`` (``towjax.sweep.tune_run``), which runs the whole design in one batch.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from towjax.sweep.analyses import Analysis, AnalysisOutput, register

_NUMBER = (int, float)
_MODES = ("per_case", "robust")
_SCALARS = {"learning_rate": "pos", "max_iterations": "int", "patience": "int", "rtol": "pos", "checkpoints": "int"}
_TABLES = {
    "weights": {"psi1", "Y1", "delta1", "psi2", "Y2", "tension"},
    "references": {"psi1_deg", "psi2_deg", "delta1_deg"},
    "bounds": {"G1_min", "G1_max", "G2_min_s", "G2_max_s"},
}

OUTPUTS: dict[str, str] = {
    "G1_initial": "-",
    "G2_initial_s": "s",
    "G1_tuned": "-",
    "G2_tuned_s": "s",
    "objective_initial": "-",
    "objective_tuned": "-",
    "simulations": "-",
    "nonfinite_iterations": "-",
}


def check_settings(settings: Mapping[str, Any]) -> list[tuple[str, str]]:
    errors: list[tuple[str, str]] = []
    for key, value in settings.items():
        if key == "mode":
            if value not in _MODES:
                errors.append((key, f"must be one of {list(_MODES)}, got {value!r}"))
        elif key in _SCALARS:
            ok = isinstance(value, _NUMBER) and not isinstance(value, bool) and math.isfinite(value) and value > 0
            if _SCALARS[key] == "int":
                ok = ok and isinstance(value, int)
            if not ok:
                kind = "an integer >= 1" if _SCALARS[key] == "int" else "a finite number > 0"
                errors.append((key, f"must be {kind}, got {value!r}"))
        elif key in _TABLES:
            if not isinstance(value, dict):
                errors.append((key, f"must be a table, got {value!r}"))
                continue
            for k, v in value.items():
                if k not in _TABLES[key]:
                    errors.append((f"{key}.{k}", f"unknown key; expected one of {sorted(_TABLES[key])}"))
                elif isinstance(v, bool) or not isinstance(v, _NUMBER) or not math.isfinite(v) or v < 0:
                    errors.append((f"{key}.{k}", f"must be a finite number >= 0, got {v!r}"))
            b = value if key == "bounds" else {}
            for lo, hi in (("G1_min", "G1_max"), ("G2_min_s", "G2_max_s")):
                if lo in b and hi in b and isinstance(b[lo], _NUMBER) and isinstance(b[hi], _NUMBER) and b[lo] >= b[hi]:
                    errors.append((f"bounds.{hi}", f"must be > {lo} = {b[lo]}, got {b[hi]}"))
        else:
            errors.append((key, f"unknown key; expected one of {sorted(['mode', *_SCALARS, *_TABLES])}"))
    return errors


def components(settings: Mapping[str, Any]) -> tuple[Any, Any, Any]:
    """(ObjectiveWeights, GainBounds, TuneOptions) from validated ``[analysis]`` settings."""
    from towjax.analysis import tune as T

    w = dict(settings.get("weights", {}))
    ref = settings.get("references", {})
    weights = T.ObjectiveWeights(
        **{k: float(v) for k, v in w.items()},
        psi1_ref=math.radians(ref.get("psi1_deg", 1.0)),
        psi2_ref=math.radians(ref.get("psi2_deg", 10.0)),
        delta_ref=math.radians(ref.get("delta1_deg", 10.0)),
    )
    b = settings.get("bounds", {})
    bounds = T.GainBounds(
        G1_min=float(b.get("G1_min", 0.05)), G1_max=float(b.get("G1_max", 30.0)),
        G2_min=float(b.get("G2_min_s", 0.0)), G2_max=float(b.get("G2_max_s", 60.0)),
    )  # fmt: skip
    options = T.TuneOptions(
        learning_rate=float(settings.get("learning_rate", 0.1)),
        max_iterations=int(settings.get("max_iterations", 40)),
        patience=int(settings.get("patience", 8)),
        rtol=float(settings.get("rtol", 1e-3)),
        checkpoints=int(settings.get("checkpoints", 1000)),
    )
    return weights, bounds, options


def _batched(options: Any, settings: Mapping[str, Any], timeseries: Any):
    import jax

    from towjax.analysis import tune as T

    weights, bounds, tune_options = components(settings)

    def one(system: Any, y0: Any, window_start: Any) -> dict[str, Any]:
        r = T.tune_case(
            system, y0, window_start, options, system.autopilot.G1, system.autopilot.G2, weights, bounds, tune_options
        )
        return {
            "status": r.status, "G1_initial": r.G1_initial, "G2_initial_s": r.G2_initial, "G1_tuned": r.G1,
            "G2_tuned_s": r.G2, "objective_initial": r.objective_initial, "objective_tuned": r.objective_best,
            "simulations": r.n_simulations, "nonfinite_iterations": r.n_nonfinite, "history": r.history,
        }  # fmt: skip

    return jax.vmap(one)


def _finish(raw: dict[str, np.ndarray], systems: Any) -> AnalysisOutput:
    from towjax.analysis.simulate import STATUS_NAMES

    codes = np.asarray(raw["status"])
    columns: dict[str, np.ndarray] = {
        "status": np.array([STATUS_NAMES.get(int(c), f"unknown_{int(c)}") for c in codes], dtype=object)
    }
    for col in OUTPUTS:
        dtype = np.int64 if col in ("simulations", "nonfinite_iterations") else float
        columns[col] = np.asarray(raw[col], dtype=dtype)
    return AnalysisOutput(columns, None)


def _bytes(config: Mapping[str, Any], timeseries: Any) -> int:
    """Reverse mode keeps the checkpointed states plus one simulation's saved trajectory."""
    sim = config["simulation"]
    n_save = int(round(float(sim["t_end_s"]) / float(sim["save_dt_s"]))) + 1
    n_nodes = int(config["towline"].get("nodes", 30))
    state = 2 * (n_nodes + 5) + 1
    return 8 * (1000 * state * 8 + n_save * 16 * 6)


register(
    Analysis(
        name="tune",
        description="per-case tuning of the autopilot gains G1, G2 by Adam through the simulation",
        outputs=OUTPUTS,
        batched=_batched,
        finish=_finish,
        bytes_per_case=_bytes,
        check_settings=check_settings,
    )
)
