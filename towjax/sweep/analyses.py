"""Analyses the sweep engine can run on a batch of cases, and the registry that names them.

An analysis is a function of the stacked batch (parameter pytrees and initial states with a
leading case axis, the per-case metric window, the static ``SimulationOptions``) that returns
per-case arrays; the engine jit-compiles it once per structural group and chunk shape, runs it
chunk by chunk, and stores what ``finish`` turns into table columns. To add one (the stability
and tuning analyses of later issues), build an ``Analysis`` and ``register`` it; a sweep file
selects it with ``[analysis] kind = "NAME"`` (other keys of ``[analysis]`` go to
``check_settings`` and then to ``batched`` as ``settings``).

Units: the functions of ``batched`` work in SI and radians; ``finish`` returns display units,
each column's unit in ``outputs`` and at the end of its name (``psi2_amplitude_deg``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

# saved channel (SI, radians) -> (column, factor from SI, unit); as ``towjax.cli.COLUMNS``
CHANNEL_COLUMNS: dict[str, tuple[str, float, str]] = {
    "X1": ("X1_m", 1.0, "m"),
    "Y1": ("Y1_m", 1.0, "m"),
    "psi1": ("psi1_deg", 180.0 / math.pi, "deg"),
    "u1": ("u1_mps", 1.0, "m/s"),
    "v1": ("v1_mps", 1.0, "m/s"),
    "r1": ("r1_degps", 180.0 / math.pi, "deg/s"),
    "delta1": ("delta1_deg", 180.0 / math.pi, "deg"),
    "X2": ("X2_m", 1.0, "m"),
    "Y2": ("Y2_m", 1.0, "m"),
    "psi2": ("psi2_deg", 180.0 / math.pi, "deg"),
    "u2": ("u2_mps", 1.0, "m/s"),
    "v2": ("v2_mps", 1.0, "m/s"),
    "r2": ("r2_degps", 180.0 / math.pi, "deg/s"),
    "tension_tug": ("tension_tug_kN", 1e-3, "kN"),
    "tension_barge": ("tension_barge_kN", 1e-3, "kN"),
}

_DEG = 180.0 / math.pi

# display column -> (unit, SI metric of towing_metrics, factor, divide by "L1" | "L2" | None);
# the same conversions as ``towjax.cli.display_metrics``
METRIC_COLUMNS: dict[str, tuple[str, str, float, str | None]] = {
    "u1_mean_mps": ("m/s", "u1_mean", 1.0, None),
    "psi1_amplitude_deg": ("deg", "psi1_amplitude", _DEG, None),
    "psi2_amplitude_deg": ("deg", "psi2_amplitude", _DEG, None),
    "delta1_amplitude_deg": ("deg", "delta1_amplitude", _DEG, None),
    "Y1_amplitude_m": ("m", "Y1_amplitude", 1.0, None),
    "Y1_over_L1": ("-", "Y1_amplitude", 1.0, "L1"),
    "Y2_amplitude_m": ("m", "Y2_amplitude", 1.0, None),
    "Y2_over_L2": ("-", "Y2_amplitude", 1.0, "L2"),
    "psi2_period_s": ("s", "psi2_period", 1.0, None),
    "tension_tug_peak_kN": ("kN", "tension_tug_peak", 1e-3, None),
    "tension_tug_mean_kN": ("kN", "tension_tug_mean", 1e-3, None),
    "tension_barge_peak_kN": ("kN", "tension_barge_peak", 1e-3, None),
    "tension_barge_mean_kN": ("kN", "tension_barge_mean", 1e-3, None),
}

SOLVER_COLUMNS: dict[str, str] = {"num_steps": "-", "num_accepted_steps": "-", "num_rejected_steps": "-"}
# True where a fixed-step case blew up and was run again adaptively (``_simulate_retry``)
RERUN_COLUMN = ("adaptive_rerun", "bool")

# inputs derived from the built case (what the presets and ratios became), the same for every
# analysis of the tug-towline-barge system: column -> (unit, description)
DERIVED_COLUMNS: dict[str, tuple[str, str]] = {
    "L1_m": ("m", "tug length"),
    "L2_m": ("m", "towed-ship length"),
    "towline_length_m": ("m", "towline length l"),
    "tow_point_tug_m": ("m", "l_T, x of the tow point on the tug (negative aft of its CG)"),
    "tow_point_barge_m": ("m", "l_B, x of the tow point on the towed ship"),
    "pitch_factor_used": ("-", "propeller pitch factor (calibrated unless given)"),
    "speed0_mps": ("m/s", "initial speed of all bodies"),
}

STATUS_INVALID = "invalid"  # a case whose parameters failed the checks when it was built


def derived_inputs(systems: Any, y0s: Any) -> dict[str, np.ndarray]:
    """``DERIVED_COLUMNS`` of a stacked batch (numpy leaves with a leading case axis)."""
    return {
        "L1_m": np.asarray(systems.tug.length, dtype=float),
        "L2_m": np.asarray(systems.barge.length, dtype=float),
        "towline_length_m": np.asarray(systems.towline.length, dtype=float),
        "tow_point_tug_m": np.asarray(systems.tow_point_tug, dtype=float),
        "tow_point_barge_m": np.asarray(systems.tow_point_barge, dtype=float),
        "pitch_factor_used": np.asarray(systems.propeller.pitch_factor, dtype=float),
        "speed0_mps": np.asarray(y0s.q_dot[:, 0], dtype=float),
    }


@dataclass(frozen=True)
class AnalysisOutput:
    """Per-case results of one chunk: ``columns`` name -> (n,) array (display units, ``status``
    strings); ``timeseries`` None or (``t_s`` (n_t,), column -> (n, n_t) arrays)."""

    columns: dict[str, np.ndarray]
    timeseries: tuple[np.ndarray, dict[str, np.ndarray]] | None


@dataclass(frozen=True)
class Analysis:
    """One kind of per-case analysis.

    - ``batched(options, settings, timeseries)`` returns a JAX function
      ``f(systems, y0s, window_starts) -> dict of arrays`` over a leading case axis (the engine
      jit-compiles it; ``options`` and ``timeseries`` are static);
    - ``finish(raw, systems)`` turns its outputs (numpy) into ``AnalysisOutput``;
    - ``outputs`` column -> unit of the scalar columns ``finish`` returns besides ``status``;
    - ``bytes_per_case(config, timeseries)`` an upper estimate of one case's memory in a chunk;
    - ``check_settings(settings)`` problems of the extra ``[analysis]`` keys as (key, message);
    - ``retry(raw, systems, y0s, window_starts, options, timeseries)``, optional: called by the
      engine on a chunk's raw outputs (numpy, real cases only) to redo cases another way;
    - ``independent_cases``: each case's result depends on that case alone, also in how far the
      program runs (no loop that stops when the whole batch is done). Then, with several CPU
      devices, the engine runs ``batched`` on each device's share of the chunk separately
      (``shard_map``, no communication); otherwise it lets XLA partition the batch (GSPMD).
    """

    name: str
    description: str
    outputs: Mapping[str, str]
    batched: Callable[[Any, Mapping[str, Any], Any], Callable[..., dict[str, Any]]]
    finish: Callable[[dict[str, np.ndarray], Any], AnalysisOutput]
    bytes_per_case: Callable[[Mapping[str, Any], Any], int]
    check_settings: Callable[[Mapping[str, Any]], list[tuple[str, str]]]
    independent_cases: bool = False
    retry: Callable[..., dict[str, np.ndarray]] | None = None


ANALYSES: dict[str, Analysis] = {}


def register(analysis: Analysis) -> Analysis:
    """Add ``analysis`` to ``ANALYSES`` under its name (replacing one of the same name)."""
    ANALYSES[analysis.name] = analysis
    return analysis


# ---------------------------------------------------------------------------------------------
# "simulate": the nonlinear time simulation and the Table 5 metrics
# ---------------------------------------------------------------------------------------------


def _simulate_batched(options: Any, settings: Mapping[str, Any], timeseries: tuple[int, tuple[str, ...]] | None):
    from towjax.analysis.run import simulate_and_measure_batch

    def batch(systems: Any, y0s: Any, window_starts: Any) -> dict[str, Any]:
        traj, metrics = simulate_and_measure_batch(systems, y0s, window_starts, options)
        out = {
            "status": traj.status,
            "num_steps": traj.num_steps,
            "num_accepted_steps": traj.num_accepted_steps,
            "num_rejected_steps": traj.num_rejected_steps,
            **{f"metric/{k}": v for k, v in metrics.items()},
        }
        if timeseries is not None:
            stride, channels = timeseries
            out["ts"] = traj.ts[:, ::stride]
            out.update({f"channel/{c}": traj.channels[c][:, ::stride] for c in channels})
        return out

    return batch


# a fixed-step case that blew up (status "nan": the step was above the stability limit of a
# stiffened line, e.g. in a snatch load) is run again with this adaptive solver
RERUN_SOLVER = "tsit5"


def _simulate_retry(raw: dict[str, np.ndarray], systems: Any, y0s: Any, window_starts: np.ndarray, options: Any,
                    timeseries: tuple[int, tuple[str, ...]] | None) -> dict[str, np.ndarray]:  # fmt: skip
    """Rerun, one by one with ``RERUN_SOLVER`` (the scenario's rtol, atol, max_steps), the cases
    of a fixed-step chunk whose run ended in NaN; ``adaptive_rerun`` True marks them."""
    import dataclasses

    import jax

    from towjax.analysis.run import simulate_and_measure
    from towjax.analysis.simulate import FIXED_STEP_SOLVERS, STATUS_NAN

    raw["adaptive_rerun"] = np.zeros(len(raw["status"]), dtype=bool)
    if options.solver not in FIXED_STEP_SOLVERS:
        return raw
    bad = np.flatnonzero(np.asarray(raw["status"]) == STATUS_NAN)
    if bad.size == 0:
        return raw
    # the first step of the adaptive default (the fixed step may be far too large)
    adaptive = dataclasses.replace(options, solver=RERUN_SOLVER, adaptive=True, dt0=type(options)().dt0)
    raw = {k: np.array(v, copy=True) for k, v in raw.items()}  # the caller's arrays stay as they were
    for i in bad:
        system, y0 = jax.tree.map(lambda x, i=i: x[i], (systems, y0s))
        traj, metrics = jax.device_get(simulate_and_measure(system, y0, window_starts[i], adaptive))
        for k in ("status", "num_steps", "num_accepted_steps", "num_rejected_steps"):
            raw[k][i] = getattr(traj, k)
        for k, v in metrics.items():
            raw[f"metric/{k}"][i] = v
        if timeseries is not None:
            stride, channels = timeseries
            for c in channels:
                raw[f"channel/{c}"][i] = np.asarray(traj.channels[c])[::stride]
        raw["adaptive_rerun"][i] = True
    return raw


def _simulate_finish(raw: dict[str, np.ndarray], systems: Any) -> AnalysisOutput:
    from towjax.analysis.simulate import STATUS_NAMES, STATUS_OK

    codes = np.asarray(raw["status"])
    ok = codes == STATUS_OK
    columns: dict[str, np.ndarray] = {
        "status": np.array([STATUS_NAMES.get(int(c), f"unknown_{int(c)}") for c in codes], dtype=object)
    }
    lengths = {"L1": np.asarray(systems.tug.length, dtype=float), "L2": np.asarray(systems.barge.length, dtype=float)}
    for col, (_, key, factor, per) in METRIC_COLUMNS.items():
        v = np.asarray(raw[f"metric/{key}"], dtype=float) * factor
        if per is not None:
            v = v / lengths[per]
        columns[col] = np.where(ok, v, np.nan)
    for col in SOLVER_COLUMNS:
        columns[col] = np.asarray(raw[col], dtype=np.int64)
    columns[RERUN_COLUMN[0]] = np.asarray(raw.get(RERUN_COLUMN[0], np.zeros(len(codes), bool)), dtype=bool)
    timeseries = None
    if "ts" in raw:
        ts = np.asarray(raw["ts"])
        t = ts[0] if ts.ndim == 2 else ts
        chans = {
            CHANNEL_COLUMNS[k.split("/", 1)[1]][0]: np.asarray(v, dtype=float) * CHANNEL_COLUMNS[k.split("/", 1)[1]][1]
            for k, v in raw.items()
            if k.startswith("channel/")
        }
        timeseries = (np.asarray(t, dtype=float), chans)
    return AnalysisOutput(columns, timeseries)


def _simulate_bytes(config: Mapping[str, Any], timeseries: Any) -> int:
    """Saved trajectory (15 channels and t at every saved time) on the device, its host copy and
    the metric temporaries, the solver state and stages, and the decimated time series rows."""
    sim = config["simulation"]
    n_save = int(round(float(sim["t_end_s"]) / float(sim["save_dt_s"]))) + 1
    n_nodes = int(config["towline"].get("nodes", 30))
    state = 2 * (n_nodes + 5) + 1
    b = 8 * (n_save * (len(CHANNEL_COLUMNS) + 1) * 3 + state * 64)
    if timeseries is not None:
        every = timeseries.every_s or float(sim["save_dt_s"])
        n_ts = int(float(sim["t_end_s"]) // every) + 1
        b += 8 * n_ts * (len(timeseries.channels) + 3) * 3
    return b


def _no_settings(settings: Mapping[str, Any]) -> list[tuple[str, str]]:
    return [(k, "unknown key; the simulate analysis takes only kind") for k in settings]


register(
    Analysis(
        name="simulate",
        description="nonlinear time simulation (diffrax) and the Table 5 metrics of Fitriadhy & Yasukawa (2011)",
        outputs={col: unit for col, (unit, *_) in METRIC_COLUMNS.items()} | SOLVER_COLUMNS | dict([RERUN_COLUMN]),
        batched=_simulate_batched,
        finish=_simulate_finish,
        bytes_per_case=_simulate_bytes,
        check_settings=_no_settings,
        independent_cases=True,  # vmapped diffrax freezes a finished case; fixed steps are per case
        retry=_simulate_retry,
    )
)
