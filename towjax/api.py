"""The Python API of every system: build a case, simulate it, tune it, run a sweep.

These functions know no system: they look the system up in the registry (``towjax.core.registry``)
by the configuration's ``system`` key or the ``system`` argument, and use what its entry declares
(defaults, schema, builder, tuning objective). ``towjax`` re-exports them::

    import towjax
    towjax.enable_x64()
    case = towjax.build_case(system="towfish_two_stage", overrides=["waves.sea_state=3"])
    trajectory, metrics = towjax.simulate(case)

Every input is checked before anything is compiled; problems are raised together as a
``towjax.core.ConfigError`` naming each dotted path and its value.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

from towjax.core import registry
from towjax.core.registry import Case, ConfigError, SystemEntry
from towjax.core.tables import merge, parse_assignment, set_path

__all__ = ["build", "build_case", "memory_problem", "resolve", "run_sweep", "simulate", "tune"]


def _system_name(config: Mapping[str, Any], system: str | None) -> str:
    named = config.get("system")
    if system is not None and named is not None and named != system:
        raise ConfigError([("system", f"the configuration names {named!r} but system={system!r} was asked for")])
    name = system if system is not None else named if named is not None else registry.DEFAULT_SYSTEM
    if not isinstance(name, str) or name not in registry.names():
        raise ConfigError([("system", f"unknown system {name!r}; choose one of {registry.names()}")])
    return name


def resolve(
    config: Mapping[str, Any] | None = None, *, system: str | None = None, overrides: Sequence[str] = ()
) -> tuple[SystemEntry, dict[str, Any]]:
    """(registry entry, full configuration) of a case: the system's defaults merged with
    ``config`` (a table of sections, as read from a scenario TOML; its ``system`` key or the
    ``system`` argument names the system, default ``registry.DEFAULT_SYSTEM``), then each
    ``overrides`` item ``"SECTION.KEY=VALUE"`` (VALUE read as TOML), checked by the system's schema:
    every problem is raised at once (``ConfigError``)."""
    config = dict(config or {})
    entry = registry.get(_system_name(config, system))
    config.pop("system", None)
    merged = merge(dict(entry.configuration.defaults), config)
    errors: list[tuple[str, str]] = []
    for text in overrides:
        try:
            path, value = parse_assignment(text)
            merged = set_path(merged, path, value)
        except ConfigError as exc:
            errors.extend(exc.errors)
    if errors:
        raise ConfigError(errors)
    errors = entry.configuration.check(merged)
    if errors:
        raise ConfigError(errors)
    return entry, merged


def build(
    config: Mapping[str, Any] | None = None, *, system: str | None = None, overrides: Sequence[str] = (), seed: int = 0
) -> tuple[SystemEntry, Case]:
    """(registry entry, built case): ``resolve`` then the system's builder with wave seed ``seed``
    (an integer in [0, 2^63), ``registry.seed_problem``; its error comes with the configuration's)."""
    seed_error = registry.seed_problem(seed)
    try:
        entry, merged = resolve(config, system=system, overrides=overrides)
    except ConfigError as exc:
        raise ConfigError([*exc.errors, ("seed", seed_error)] if seed_error else exc.errors) from None
    if seed_error:
        raise ConfigError([("seed", seed_error)])
    return entry, entry.configuration.build_case(merged, seed)


def build_case(
    config: Mapping[str, Any] | None = None, *, system: str | None = None, overrides: Sequence[str] = (), seed: int = 0
) -> Case:
    """A validated case of any registered system (``Case``: parameter pytree ``system``,
    ``initial_state``, static ``options``, ``window_start`` [s], resolved ``config``). See
    ``resolve`` for the arguments; ``seed`` the wave seed (systems with random seas). Needs JAX's
    64-bit mode (``towjax.enable_x64()``)."""
    from towjax import require_x64

    require_x64()
    return build(config, system=system, overrides=overrides, seed=seed)[1]


def simulate(case: Case) -> tuple[Any, dict[str, Any]]:
    """(trajectory, metrics) of one case: the nonlinear run with the case's solver options
    (``towjax.analysis.run.simulate_and_measure``). ``trajectory.channels`` holds the system's
    saved channels (SI, radians; shapes (n_save,)), ``metrics`` its metric scalars."""
    from towjax.analysis.run import simulate_and_measure

    return simulate_and_measure(case.system, case.initial_state, case.window_start, case.options)


def memory_problem(case: Case) -> str | None:
    """Why a run would not fit in memory (None if it does), before anything is compiled: its
    saved outputs (``t_end / save_dt + 1`` samples of every output, shapes from
    ``jax.eval_shape`` of the system's ``outputs``, float64) against half of this machine's
    memory (``towjax.sweep.spec.default_memory_limit_gb``)."""
    import jax
    import numpy as np

    from towjax.sweep.spec import default_memory_limit_gb

    shapes = jax.eval_shape(case.system.outputs, 0.0, case.initial_state)
    per_sample = sum(int(np.prod(x.shape)) for x in jax.tree.leaves(shapes)) * 8
    n_save = int(round(case.options.t_end / case.options.save_dt)) + 1
    need_gb, limit_gb = 2 * n_save * per_sample / 1e9, default_memory_limit_gb()  # the outputs, then their copy
    if need_gb > limit_gb:
        return (f"simulation.t_end_s / simulation.save_dt_s: {n_save:,} saved samples need about {need_gb:.3g} GB, "
                f"more than the {limit_gb:.3g} GB this machine allows (half its memory); shorten the run or save "
                "less often")  # fmt: skip
    return None


def tune(
    case: Case,
    parameters: Mapping[str, tuple[float, float]] | None = None,
    *,
    weights: Any = None,
    options: Any = None,
) -> Any:
    """Tune leaves of one case's parameters by gradient descent on the system's objective
    (``SystemEntry.tune``; ``towjax.analysis.tune.tune_leaves_case``). ``parameters``: dotted
    leaf path -> (lower, upper) bounds in the leaf's unit (default: the system's declared tuned
    leaves); the run starts from the case's values. ``weights`` of the objective's terms
    (default the system's), ``options`` a ``towjax.analysis.tune.TuneOptions``. Returns the
    ``TuneResult`` (best values, history, status)."""
    import numpy as np

    from towjax.analysis.tune import get_leaf, tune_leaves_case

    entry = registry.entry_of_type(type(case.system))
    spec = entry.tune if entry is not None else None
    if spec is None:
        raise ConfigError([("system", f"{type(case.system).__name__} declares no tuning objective")])
    parameters = dict(parameters if parameters is not None else spec.parameters)
    if not parameters:
        raise ConfigError([("parameters", "name at least one leaf to tune, e.g. {'autopilot.G1': (0.5, 20.0)}")])
    paths = tuple(parameters)
    try:
        initial = np.array([float(get_leaf(case.system, p)) for p in paths])
    except (AttributeError, TypeError, ValueError) as exc:
        raise ConfigError([("parameters", f"not a scalar leaf of the system: {exc}")]) from None
    lower = np.array([float(parameters[p][0]) for p in paths])
    upper = np.array([float(parameters[p][1]) for p in paths])
    prepare = spec.prepare_for(paths) if spec.prepare_for is not None else spec.prepare
    kwargs: dict[str, Any] = {"weights": spec.weights if weights is None else weights, "options": options}
    if prepare is not None:
        kwargs["prepare"] = prepare
    return tune_leaves_case(case.system, case.initial_state, case.window_start, case.options, paths, initial, lower,
                            upper, spec.objective_terms, **kwargs)  # fmt: skip


def run_sweep(spec: Any, results_dir: str | os.PathLike[str], **kwargs: Any) -> Any:
    """Run a sweep into ``results_dir`` (parquet store; ``towjax.sweep.execute.run_sweep``, whose
    keywords ``resume``, ``scheduler``, ``workers``, ``progress`` pass through). ``spec``: a
    ``SweepSpec`` (``towjax.sweep.spec.parse(text)``) or the path of a sweep TOML file.
    Returns the run's summary (cases, timings, chunks)."""
    from towjax.sweep import spec as sweep_spec
    from towjax.sweep.execute import run_sweep as _run_sweep

    if isinstance(spec, str | os.PathLike):
        spec = sweep_spec.load(spec)
    return _run_sweep(spec, results_dir, **kwargs)
