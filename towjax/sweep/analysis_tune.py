"""The "tune" analysis: per-case gradient tuning of parameter leaves inside the sweep engine.

Selected in a sweep file by ``[analysis] kind = "tune"``. What is tuned and how is the system's
(its registry entry's ``TuneSpec``): by default its ``TuneSpec.parameters`` (for the
tug-towline-barge system the autopilot gains ``autopilot.G1``, ``autopilot.G2``): every case
starts from its own values (so a sweep axis over them sets the starting points) and gets its
own best values (``towjax.analysis.tune.tune_leaves_case``, vmapped over each chunk), with the
objective, weights and ``prepare`` hook of the ``TuneSpec``. Extra keys of ``[analysis]`` (all
optional):

    learning_rate = 0.1        max_iterations = 40        patience = 8        rtol = 1e-3
    checkpoints = 1000         # stored states of the recursive-checkpoint adjoint
    bounds = {G1_min = 0.05, G1_max = 30, G2_min_s = 0, G2_max_s = 60}   # of the default leaves

plus the objective's own keys (``TuneSpec.settings_keys``; the tug's ``weights = {psi1 = 1, Y1
= 1, delta1 = 1, psi2 = 1, Y2 = 1, tension = 1}`` and ``references = {psi1_deg = 1, psi2_deg =
10, delta1_deg = 10}``). The keys of ``bounds`` are ``<name>_min<unit>`` and ``<name>_max<unit>``
of each default leaf (``TuneSpec.names``, else the path with underscores). Or, instead of
``bounds``, any scalar leaves of the parameter pytree by their dotted paths, in the leaves' SI
units (the autopilot's G2 in seconds, angles in radians), each with its bounds and optionally
one starting value for every case (else each case's own value):

    parameters = {"autopilot.G1" = {min = 0.05, max = 30, initial = 5},
                  "autopilot.G2" = {min = 0, max = 60}}

The paths are checked against the sweep's system (each must be a numeric scalar leaf), the
bounds must be finite with min < max and the initial value within them. The ``prepare`` hook is
``TuneSpec.prepare_for(paths)`` (the tug's engages the autopilot when one of its leaves is
tuned; otherwise the cases are simulated as given).

Columns (``outputs``, which depend on the system and the settings): for each leaf named in
``TuneSpec.names`` ``<name>_initial<unit>`` and ``<name>_tuned<unit>`` (the tug's G1_initial,
G2_initial_s, G1_tuned, G2_tuned_s; NaN for a leaf not tuned), with ``parameters`` (or for a
default leaf without a name) ``<path>_initial`` and ``<path>_tuned`` per path (dots as
underscores, e.g. ``autopilot_G1_tuned``, SI units of the leaf), objective_initial,
objective_tuned (J of the best point evaluated), simulations
(simulations run for the case, each with its gradient), nonfinite_iterations,
objective_history (the case's J per iteration, a list of ``max_iterations`` floats, NaN after
it stopped; a list column of the cases parquet), and status (of the run at the tuned values).
``towjax tune`` runs ``mode = "per_case"`` through the engine with this analysis and writes its
tuned.parquet and history.parquet from these columns; ``mode = "robust"`` (one set of values
for all cases, the mean objective) cannot be split into chunks and runs there as one batch
(``towjax.sweep.tune_run``); in ``towjax sweep`` the analysis always tunes per case.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from towjax.sweep.analyses import Analysis, AnalysisOutput, register

_NUMBER = (int, float)
_MODES = ("per_case", "robust")
_PARAMETER_KEYS = ("min", "max", "initial")
_SCALARS = {"learning_rate": "pos", "max_iterations": "int", "patience": "int", "rtol": "pos", "checkpoints": "int"}

# the columns after the tuned values
OUTPUTS: dict[str, str] = {
    "objective_initial": "-",
    "objective_tuned": "-",
    "simulations": "-",
    "nonfinite_iterations": "-",
}


def _is_number(v: Any) -> bool:
    return isinstance(v, _NUMBER) and not isinstance(v, bool)


def _entry(entry: Any) -> Any:
    """``entry``, the registry entry of the sweep's system (a TypeError where it is missing: the
    sweep layer knows no default system)."""
    if entry is None:
        raise TypeError("the tune analysis needs the registry entry of the sweep's system")
    return entry


def column_stem(path: str) -> str:
    """Column stem of a tuned leaf: the dotted path with underscores (``autopilot_G1``)."""
    return path.replace(".", "_")


def _name_suffix(spec: Any, path: str) -> tuple[str, str, str]:
    """(name, unit suffix, unit) of a leaf: its ``TuneSpec.names`` entry ("G2", "_s", "s"),
    else the path's column stem, no suffix and "SI"."""
    if path in spec.names:
        name, unit = spec.names[path]
        return name, "" if unit in ("", "-") else f"_{unit}", unit or "-"
    return column_stem(path), "", "SI"


def named_columns(spec: Any, path: str) -> tuple[str, str, str]:
    """(initial column, tuned column, unit) of a leaf by its name (``G2_initial_s``)."""
    name, suffix, unit = _name_suffix(spec, path)
    return f"{name}_initial{suffix}", f"{name}_tuned{suffix}", unit


def bound_keys(spec: Any, path: str) -> tuple[str, str]:
    """The ``bounds`` keys of a default leaf (``G2_min_s``, ``G2_max_s``)."""
    name, suffix, _ = _name_suffix(spec, path)
    return f"{name}_min{suffix}", f"{name}_max{suffix}"


def _tune_spec(entry: Any) -> Any:
    if entry.tune is None:
        raise ValueError(f"system {entry.name!r} has no tuning objective (SystemEntry.tune)")
    return entry.tune


def check_settings(settings: Mapping[str, Any], entry: Any) -> list[tuple[str, str]]:
    """Problems of the extra ``[analysis]`` keys as (key path, message), all at once, for the
    system of ``entry`` (default the default system)."""
    entry = _entry(entry)
    if entry.tune is None:
        return [("kind", f"system {entry.name!r} has no tuning objective (SystemEntry.tune)")]
    spec = entry.tune
    bounds_keys = {k for p in spec.parameters for k in bound_keys(spec, p)}
    errors: list[tuple[str, str]] = []
    for key, value in settings.items():
        if key == "mode":
            if value not in _MODES:
                errors.append((key, f"must be one of {list(_MODES)}, got {value!r}"))
        elif key in _SCALARS:
            ok = _is_number(value) and math.isfinite(value) and value > 0
            if _SCALARS[key] == "int":
                ok = ok and isinstance(value, int)
            if not ok:
                kind = "an integer >= 1" if _SCALARS[key] == "int" else "a finite number > 0"
                errors.append((key, f"must be {kind}, got {value!r}"))
        elif key in spec.settings_keys:
            errors += spec.check_settings({key: value}) if spec.check_settings is not None else []
        elif key == "bounds":
            if not isinstance(value, dict):
                errors.append((key, f"must be a table, got {value!r}"))
                continue
            for k, v in value.items():
                if k not in bounds_keys:
                    errors.append((f"{key}.{k}", f"unknown key; expected one of {sorted(bounds_keys)}"))
                elif not _is_number(v) or not math.isfinite(v) or v < 0:
                    errors.append((f"{key}.{k}", f"must be a finite number >= 0, got {v!r}"))
            b = default_bounds(spec, value)
            for p in spec.parameters:
                lo, hi = bound_keys(spec, p)
                if (lo in value or hi in value) and b[lo] >= b[hi]:
                    name = hi if hi in value else lo
                    errors.append((f"bounds.{name}", f"needs {lo} < {hi}, got {b[lo]} and {b[hi]}"))
        elif key == "parameters":
            errors += _check_parameters(value, entry)
        else:
            known = ["mode", "parameters", *_SCALARS, *sorted(spec.settings_keys), "bounds"]
            errors.append((key, f"unknown key; expected one of {sorted(known)}"))
    if "parameters" in settings and "bounds" in settings:
        errors.append(("bounds", "give the gains' bounds in parameters, not both bounds and parameters"))
    return errors


def default_bounds(spec: Any, given: Mapping[str, Any] | None = None) -> dict[str, float]:
    """``bounds`` key -> value of the default leaves: ``TuneSpec.parameters`` with the finite
    numbers of ``given`` (the ``bounds`` table) over them."""
    out: dict[str, float] = {}
    for p, (lo, hi) in spec.parameters.items():
        klo, khi = bound_keys(spec, p)
        out[klo], out[khi] = float(lo), float(hi)
    for k, v in (given or {}).items():
        if k in out and _is_number(v) and math.isfinite(v):
            out[k] = float(v)
    return out


@functools.lru_cache(maxsize=8)
def _default_system(name: str) -> Any:
    """The default parameters of system ``name`` (the sweep's), to check parameter paths against."""
    from towjax.core import registry

    entry = registry.get(name)
    return entry.configuration.build_parameters({k: v for k, v in entry.configuration.defaults.items()})


def _check_for(entry: Any, settings: Mapping[str, Any]) -> list[tuple[str, str]]:
    return check_settings(settings, entry)


def _check_parameters(value: Any, entry: Any) -> list[tuple[str, str]]:
    from towjax.analysis import tune as T

    if not isinstance(value, dict) or not value:
        return [("parameters", f"must be a non-empty table of path = {{min, max, initial}}, got {value!r}")]
    errors: list[tuple[str, str]] = [
        (f"parameters.{p}", m) for p, m in T.check_leaf_paths(_default_system(entry.name), list(value))
    ]
    for path, item in value.items():
        where = f"parameters.{path}"
        if not isinstance(item, dict):
            errors.append((where, f"must be a table {{min = ..., max = ..., initial = ...}}, got {item!r}"))
            continue
        for k, v in item.items():
            if k not in _PARAMETER_KEYS:
                errors.append((f"{where}.{k}", f"unknown key; expected one of {list(_PARAMETER_KEYS)}"))
            elif not _is_number(v) or not math.isfinite(v):
                errors.append((f"{where}.{k}", f"must be a finite number, got {v!r}"))
        for k in ("min", "max"):
            if k not in item:
                errors.append((f"{where}.{k}", "missing: every tuned parameter needs finite bounds min < max"))
        lo, hi, ini = (item.get(k) for k in _PARAMETER_KEYS)
        if not all(_is_number(x) and math.isfinite(x) for x in (lo, hi)):
            continue
        if lo >= hi:
            errors.append((f"{where}.max", f"must be > min = {lo}, got {hi}"))
        elif _is_number(ini) and math.isfinite(ini) and not lo <= ini <= hi:
            errors.append((f"{where}.initial", f"must lie within [min, max] = [{lo}, {hi}], got {ini}"))
    return errors


def components(settings: Mapping[str, Any], entry: Any) -> tuple[Any, dict[str, float], Any]:
    """(objective weights, bounds of the default leaves by ``bounds`` key, TuneOptions) from
    validated ``[analysis]`` settings for the system of ``entry`` (default the default system):
    the weights from ``TuneSpec.weights_from`` (else ``TuneSpec.weights``)."""
    from towjax.analysis import tune as T

    spec = _tune_spec(_entry(entry))
    weights = spec.weights_from(settings) if spec.weights_from is not None else spec.weights
    bounds = default_bounds(spec, settings.get("bounds", {}))
    options = T.TuneOptions(
        learning_rate=float(settings.get("learning_rate", 0.1)),
        max_iterations=int(settings.get("max_iterations", 40)),
        patience=int(settings.get("patience", 8)),
        rtol=float(settings.get("rtol", 1e-3)),
        checkpoints=int(settings.get("checkpoints", 1000)),
    )
    return weights, bounds, options


def parameter_spec(
    settings: Mapping[str, Any], entry: Any
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, Any, bool]:
    """(paths, lower (P,), upper (P,), initial, generic) of validated settings: the
    ``parameters`` table, or else the system's default leaves (``TuneSpec.parameters``) with
    ``bounds``; ``initial`` (P,) of floats with NaN where each case starts from its own leaf
    value; ``generic`` whether the ``parameters`` table was given."""
    if "parameters" in settings:
        table = settings["parameters"]
        paths = tuple(table)
        lower = np.array([float(table[p]["min"]) for p in paths])
        upper = np.array([float(table[p]["max"]) for p in paths])
        initial = np.array([float(table[p].get("initial", np.nan)) for p in paths])
        return paths, lower, upper, initial, True
    spec = _tune_spec(_entry(entry))
    b = default_bounds(spec, settings.get("bounds", {}))
    paths = tuple(spec.parameters)
    lower = np.array([b[bound_keys(spec, p)[0]] for p in paths])
    upper = np.array([b[bound_keys(spec, p)[1]] for p in paths])
    return paths, lower, upper, np.full(len(paths), np.nan), False


def prepare_for(paths: tuple[str, ...], entry: Any) -> Any:
    """The ``prepare`` hook for tuning ``paths`` of the system of ``entry``: its
    ``TuneSpec.prepare_for(paths)``, else its ``prepare``, else none."""
    from towjax.analysis import tune as T

    spec = _tune_spec(_entry(entry))
    if spec.prepare_for is not None:
        return spec.prepare_for(paths)
    return spec.prepare or T.no_prepare


def value_columns(
    spec: Any, paths: tuple[str, ...], generic: bool, always_named: bool
) -> tuple[list[tuple[str, str, str, str]], list[tuple[str, str, str]]]:
    """The value columns: (named, stems). ``named``: (path, initial column, tuned column, unit)
    of the leaves of ``TuneSpec.names`` (all of them where ``always_named``, NaN when not tuned;
    else those tuned); ``stems``: (path, ``<path>_initial``, ``<path>_tuned``) per tuned path
    where ``generic`` (a ``parameters`` table) or the path has no name."""
    named = [(p, *named_columns(spec, p)) for p in spec.names if always_named or p in paths]
    stems = [(p, f"{column_stem(p)}_initial", f"{column_stem(p)}_tuned") for p in paths
             if generic or p not in spec.names]  # fmt: skip
    return named, stems


def _batched(options: Any, settings: Mapping[str, Any], timeseries: Any):
    import jax
    import jax.numpy as jnp

    from towjax.analysis import tune as T
    from towjax.sweep.analyses import entry_of_type

    def one(system: Any, y0: Any, window_start: Any) -> dict[str, Any]:
        entry = entry_of_type(type(system))
        spec = _tune_spec(entry)
        weights, _, tune_options = components(settings, entry)
        paths, lower, upper, initial, generic = parameter_spec(settings, entry)
        fixed = ~np.isnan(initial)
        own = jnp.stack([jnp.asarray(T.get_leaf(system, p), dtype=float) for p in paths])
        x0 = jnp.where(fixed, jnp.asarray(np.nan_to_num(initial)), own)
        r = T.tune_leaves_case(system, y0, window_start, options, paths, x0, lower, upper, spec.objective_terms,
                               prepare_for(paths, entry), weights, tune_options)  # fmt: skip
        out = {
            "status": r.status, "objective_initial": r.objective_initial, "objective_tuned": r.objective_best,
            "simulations": r.n_simulations, "nonfinite_iterations": r.n_nonfinite, "history": r.history,
        }  # fmt: skip
        for p in spec.names:  # NaN where not tuned
            ini, tun, _ = named_columns(spec, p)
            out[ini], out[tun] = r.initial_value(p), r.value(p)
        for k, p in enumerate(paths):
            if generic or p not in spec.names:
                out[f"{column_stem(p)}_initial"] = r.parameters_initial[k]
                out[f"{column_stem(p)}_tuned"] = r.parameters[k]
        return out

    return jax.vmap(one)


HISTORY_COLUMN = ("objective_history", "list[-]")  # per case: J at each iteration, NaN after the stop


def outputs(system_type: type, settings: Mapping[str, Any]) -> dict[str, str]:
    """The columns of the tune analysis for a system class and the ``[analysis]`` settings: the
    named leaves' columns of its ``TuneSpec.names`` (the tug's G1/G2; NaN for a leaf not tuned),
    the objective and counts, ``<path>_initial`` and ``<path>_tuned`` per path of ``parameters``
    (or per default leaf without a name; SI units of the leaf), and ``objective_history`` (a
    list of ``max_iterations`` floats per case, the objective J [-] of each iteration)."""
    from towjax.sweep.analyses import entry_of_type

    spec = _tune_spec(entry_of_type(system_type))
    generic = "parameters" in settings
    paths = tuple(settings["parameters"]) if generic else tuple(spec.parameters)
    named, stems = value_columns(spec, paths, generic, always_named=True)
    cols = {ini: u for _, ini, _, u in named}
    cols.update({tun: u for _, _, tun, u in named})
    cols.update(OUTPUTS)
    for _, ini, tun in stems:
        cols[ini] = "SI"
        cols[tun] = "SI"
    cols[HISTORY_COLUMN[0]] = HISTORY_COLUMN[1]
    return cols


def _finish(raw: dict[str, np.ndarray], systems: Any) -> AnalysisOutput:
    from towjax.analysis.simulate import STATUS_NAMES

    codes = np.asarray(raw["status"])
    columns: dict[str, np.ndarray] = {
        "status": np.array([STATUS_NAMES.get(int(c), f"unknown_{int(c)}") for c in codes], dtype=object)
    }
    for col in outputs(type(systems), {"parameters": dict.fromkeys(_tuned_stems(raw, type(systems)))}):
        if col == HISTORY_COLUMN[0]:
            history = np.asarray(raw["history"], dtype=float)
            columns[col] = np.empty(len(codes), dtype=object)
            columns[col][:] = list(history)  # one (max_iterations,) array per case
            continue
        dtype = np.int64 if col in ("simulations", "nonfinite_iterations") else float
        columns[col] = np.asarray(raw[col], dtype=dtype)
    return AnalysisOutput(columns, None)


def _tuned_stems(raw: Mapping[str, Any], system_type: type) -> list[str]:
    """The column stems of the ``<path>_tuned`` columns of ``raw`` (not the named leaves')."""
    from towjax.sweep.analyses import entry_of_type

    spec = _tune_spec(entry_of_type(system_type))
    named = {named_columns(spec, p)[1] for p in spec.names}
    return [k[: -len("_tuned")] for k in raw if k.endswith("_tuned") and k not in named]


def _bytes(case: Any, settings: Mapping[str, Any], timeseries: Any) -> int:
    """Reverse mode keeps its checkpointed states (1000 by default) plus a few copies of one
    simulation's saved trajectory (sizes from ``jax.eval_shape``, ``analyses.nbytes``)."""
    import jax

    from towjax.analysis.run import simulate_and_measure
    from towjax.sweep.analyses import nbytes

    traj, _ = jax.eval_shape(
        lambda s, y: simulate_and_measure(s, y, case.window_start, case.options), case.system, case.initial_state
    )
    return int(settings.get("checkpoints", 1000)) * 8 * nbytes(case.initial_state) + 6 * nbytes(traj)


register(
    Analysis(
        name="tune",
        description="per-case tuning of the system's tuned leaves (TuneSpec.parameters, e.g. the tug's autopilot "
        "gains G1, G2, or selected parameter leaves) by Adam through the simulation",
        outputs=outputs,
        batched=_batched,
        finish=_finish,
        bytes_per_case=_bytes,
        check_settings=_check_for,
    )
)
