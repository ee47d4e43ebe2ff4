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

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

SOLVER_COLUMNS: dict[str, str] = {"num_steps": "-", "num_accepted_steps": "-", "num_rejected_steps": "-"}
# True where a fixed-step case blew up and was run again adaptively (``_simulate_retry``)
RERUN_COLUMN = ("adaptive_rerun", "bool")

STATUS_INVALID = "invalid"  # a case whose parameters failed the checks when it was built


def derived_inputs(systems: Any, y0s: Any) -> dict[str, np.ndarray]:
    """The system's ``derived_columns`` of a stacked batch (numpy leaves with a leading case axis)."""
    return systems.derived_inputs(y0s)


def entry_of_type(system_type: type) -> Any:
    """The registry entry whose ``system_type`` is ``system_type`` (None if none is)."""
    from towjax.core import registry

    return registry.entry_of_type(system_type)


def channel_columns(system_type: type) -> dict[str, tuple[str, float, str]]:
    """channel -> (display column, factor from SI, display unit) of a system class."""
    return {k: (c.column, c.factor, c.display_unit) for k, c in system_type.channels.items()}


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
    - ``outputs(system_type, settings)`` column -> unit of the scalar columns ``finish`` returns
      besides ``status``, for a system class (``towjax.core.System``) and the ``[analysis]`` keys;
    - ``bytes_per_case(case, settings, timeseries)`` an upper estimate of one case's memory in a
      chunk, from a built representative ``Case`` of its group (``jax.eval_shape``, no compiling;
      for ``parameters_only`` its ``initial_state`` and ``options`` are None);
    - ``check_settings(entry, settings)`` problems of the extra ``[analysis]`` keys for a system's
      registry entry, as (key, message);
    - ``retry(raw, systems, y0s, window_starts, options, timeseries)``, optional: called by the
      engine on a chunk's raw outputs (numpy, real cases only) to redo cases another way;
    - ``independent_cases``: each case's result depends on that case alone, also in how far the
      program runs (no loop that stops when the whole batch is done). Then, with several CPU
      devices, the engine runs ``batched`` on each device's share of the chunk separately
      (``shard_map``, no communication); otherwise it lets XLA partition the batch (GSPMD);
    - ``parameters_only``: ``batched`` reads only the parameter pytrees (a linear analysis): the
      engine then builds each chunk's parameters alone (``towjax.sweep.batch.parameters_batch``,
      no initial states or simulation options) and passes ``y0s = None``, window starts 0;
    - ``split_over_devices``: False runs each chunk on this process's first device only, not
      split over several CPU devices (``execute._place``).
    """

    name: str
    description: str
    outputs: Callable[[type, Mapping[str, Any]], Mapping[str, str]]
    batched: Callable[[Any, Mapping[str, Any], Any], Callable[..., dict[str, Any]]]
    finish: Callable[[dict[str, np.ndarray], Any], AnalysisOutput]
    bytes_per_case: Callable[[Any, Mapping[str, Any], Any], int]
    check_settings: Callable[[Any, Mapping[str, Any]], list[tuple[str, str]]]
    independent_cases: bool = False
    parameters_only: bool = False
    split_over_devices: bool = True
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


# the rerun's compiled programs of this process: (options, structure, shapes) -> callable
_RETRY_PROGRAMS: dict[Any, Any] = {}


def _retry_program(args: tuple[Any, Any, Any], options: Any) -> Any:
    """``simulate_and_measure(system, y0, window_start, options)`` of one case as a compiled
    callable, once per process and structure; with the command's compilation cache on, from the
    exported program there (``program_cache``), so that a later sweep's rerun neither traces nor
    lowers diffrax's adaptive loop again (about 8 s for the tug-towline-barge system, issue 32)."""
    import jax

    import towjax.sweep.program_cache as program_cache
    from towjax.analysis.run import simulate_and_measure

    def run(system: Any, y0: Any, window_start: Any) -> dict[str, Any]:  # plain containers: the cache pickles them
        traj, metrics = simulate_and_measure(system, y0, window_start, options)
        fields = ("status", "num_steps", "num_accepted_steps", "num_rejected_steps")
        return {**{k: getattr(traj, k) for k in fields}, "channels": dict(traj.channels), "metrics": dict(metrics)}

    leaves = jax.tree.leaves(args)
    key = (options, str(jax.tree.structure(args)), tuple((np.shape(x), np.asarray(x).dtype.str) for x in leaves))
    if key not in _RETRY_PROGRAMS:
        if program_cache.cache_folder() is None:
            _RETRY_PROGRAMS[key] = jax.jit(run)
        else:
            entry = entry_of_type(type(args[0]))
            modules = (entry.registering_module,) if entry is not None else ()
            try:
                _RETRY_PROGRAMS[key] = program_cache.exported_program(repr(("retry",) + key), run, args, modules)
            except NotImplementedError:  # a program with host callbacks (equinox's checks, EQX_ON_ERROR
                _RETRY_PROGRAMS[key] = jax.jit(run)  # unset before equinox was imported) is not exported
    return _RETRY_PROGRAMS[key]


def _simulate_retry(raw: dict[str, np.ndarray], systems: Any, y0s: Any, window_starts: np.ndarray, options: Any,
                    timeseries: tuple[int, tuple[str, ...]] | None) -> dict[str, np.ndarray]:  # fmt: skip
    """Rerun, one by one with ``RERUN_SOLVER`` (the scenario's rtol, atol, max_steps), the cases
    of a fixed-step chunk whose run ended in NaN; ``adaptive_rerun`` True marks them."""
    import dataclasses

    import jax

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
        args = (system, y0, np.asarray(window_starts[i]))
        out = jax.device_get(_retry_program(args, adaptive)(*args))
        for k in ("status", "num_steps", "num_accepted_steps", "num_rejected_steps"):
            raw[k][i] = out[k]
        for k, v in out["metrics"].items():
            raw[f"metric/{k}"][i] = v
        if timeseries is not None:
            stride, channels = timeseries
            for c in channels:
                raw[f"channel/{c}"][i] = np.asarray(out["channels"][c])[::stride]
        raw["adaptive_rerun"][i] = True
    return raw


def _simulate_finish(raw: dict[str, np.ndarray], systems: Any) -> AnalysisOutput:
    from towjax.analysis.simulate import STATUS_NAMES, measured

    codes = np.asarray(raw["status"])
    ok = np.asarray(measured(codes))  # ok or out_of_range: the metrics are kept
    columns: dict[str, np.ndarray] = {
        "status": np.array([STATUS_NAMES.get(int(c), f"unknown_{int(c)}") for c in codes], dtype=object)
    }
    metrics = {k.split("/", 1)[1]: np.asarray(v) for k, v in raw.items() if k.startswith("metric/")}
    for col, v in systems.metric_table(metrics).items():
        columns[col] = np.where(ok, np.asarray(v, dtype=float), np.nan)
    for col in SOLVER_COLUMNS:
        columns[col] = np.asarray(raw[col], dtype=np.int64)
    columns[RERUN_COLUMN[0]] = np.asarray(raw.get(RERUN_COLUMN[0], np.zeros(len(codes), bool)), dtype=bool)
    timeseries = None
    if "ts" in raw:
        ts = np.asarray(raw["ts"])
        t = ts[0] if ts.ndim == 2 else ts
        table = channel_columns(type(systems))
        chans = {
            table[k.split("/", 1)[1]][0]: np.asarray(v, dtype=float) * table[k.split("/", 1)[1]][1]
            for k, v in raw.items()
            if k.startswith("channel/")
        }
        timeseries = (np.asarray(t, dtype=float), chans)
    return AnalysisOutput(columns, timeseries)


def nbytes(tree: Any) -> int:
    """Bytes of every array (or ``jax.ShapeDtypeStruct``) leaf of ``tree``."""
    import jax

    return int(sum(np.prod(x.shape, dtype=np.int64) * np.dtype(x.dtype).itemsize for x in jax.tree.leaves(tree)))


def _simulate_bytes(case: Any, settings: Mapping[str, Any], timeseries: Any) -> int:
    """One case's memory in a chunk, from the shapes ``jax.eval_shape`` gives (no compiling): the
    saved trajectory (every channel and t at every saved time) on the device, its host copy and
    the metric temporaries (3 copies), the solver state and its stages and adjoint checkpoints
    (64 states), and the decimated time series rows (3 copies)."""
    import jax

    from towjax.analysis.run import simulate_and_measure

    traj, metrics = jax.eval_shape(
        lambda s, y: simulate_and_measure(s, y, case.window_start, case.options), case.system, case.initial_state
    )
    b = 3 * (nbytes(traj) + nbytes(metrics)) + 64 * nbytes(case.initial_state)
    if timeseries is not None:
        opts = case.options
        every = timeseries.every_s or opts.save_dt
        n_ts = int(opts.t_end // every) + 1
        n_ch = len(timeseries.channels) if timeseries.channels else len(type(case.system).channels)
        b += 8 * n_ts * (n_ch + 3) * 3
    return b


def _no_settings(entry: Any, settings: Mapping[str, Any]) -> list[tuple[str, str]]:
    return [(k, "unknown key; the simulate analysis takes only kind") for k in settings]


def _simulate_outputs(system_type: type, settings: Mapping[str, Any]) -> dict[str, str]:
    return {col: c.unit for col, c in system_type.metric_columns.items()} | SOLVER_COLUMNS | dict([RERUN_COLUMN])


register(
    Analysis(
        name="simulate",
        description="nonlinear time simulation (diffrax or fixed-step RK4) and the system's metrics",
        outputs=_simulate_outputs,
        batched=_simulate_batched,
        finish=_simulate_finish,
        bytes_per_case=_simulate_bytes,
        check_settings=_no_settings,
        independent_cases=True,  # vmapped diffrax freezes a finished case; fixed steps are per case
        retry=_simulate_retry,
    )
)
