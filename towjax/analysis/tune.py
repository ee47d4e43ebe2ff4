"""Gradient tuning of any parameter leaves by gradient descent through the whole nonlinear simulation.

The core (``tune_leaves_case``, ``tune_leaves_per_case``, ``tune_leaves_robust``) tunes any
scalar array leaves of a parameter pytree named by dotted paths ("autopilot.G1", "pid_pitch.Kp"),
each in its own bounds [lower, upper] by the logistic map value = lower + (upper - lower)
sigmoid(theta), for an objective given as a static callable ``objective_terms(system,
trajectory, window_start, weights) -> dict[str, scalar]`` whose terms sum to J, after an
optional static ``prepare(system) -> system`` hook (the tug-towline-barge system's
``engage_autopilot``). With ``objective_terms`` None the system's own objective, weights and
hook come from its registry entry (``SystemEntry.tune``, a ``TuneSpec``); a system defines them
in its folder (the tug's: ``towjax.systems.tug_towline_barge.tune``, which also keeps its G1/G2
wrappers ``tune_per_case``, ``tune_robust``, ``objective``, ...; this module names no system).

The optimiser is optax's Adam behind ``optax.apply_if_finite`` (a NaN or infinite gradient skips
the step and leaves the state unchanged); gradients flow through diffrax with its
recursive-checkpoint adjoint (memory bounded by the number of stored checkpoints,
``TuneOptions.checkpoints``), or, with the fixed-step ``rk4`` solver, in forward mode (one
tangent per tuned leaf, ``value_and_gradient``), which costs fewer forward runs for a few
leaves (``benchmarks/suite.py``, gradient section). Stopping rule: ``max_iterations``, or no
relative improvement of the best objective by more than ``rtol`` for ``patience`` iterations.

Two modes: ``tune_leaves_per_case`` vmaps the whole optimiser over a batch (each case its own
values, its own Adam state, its own NaN guard; a case that diverges is reported and the others
go on); ``tune_leaves_robust`` finds one set of values minimising the mean objective over a set
of cases.

Every trial starts from the initial state a case built with the trial's values would start from:
``leaf_objective`` passes ``y0`` through the system's ``consistent_initial_state`` after it sets
the leaves (inside the differentiated function), so a state that depends on a tuned leaf (the
towfish's integrators holding the trim, integral = u Ti / Kc) follows the trial values, and the
reported objective is the one a plain run of the tuned case gives.

Honesty of the result: the loop is a ``lax.while_loop`` that stops when the case's patience runs
out or after ``max_iterations``; every iteration evaluates J and its gradient (one simulation
with its tangents or adjoint) at the current point, records J in ``history`` and, when it is the
best so far, that point, its J and its status. The reported best is therefore the best point
actually evaluated, with the objective of that very evaluation (no re-evaluation), and
``n_simulations`` counts the evaluations a case made. Under ``vmap`` a while loop runs until the
slowest case of the batch stops (a stopped case's carry is frozen and the extra work discarded);
``n_simulations`` counts per case only the evaluations whose results that case used.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax import Array

from towjax.analysis.simulate import FIXED_STEP_SOLVERS, STATUS_NAN, measured, simulate


# -- leaves by dotted path --------------------------------------------------------------------
def leaf_getter(path: str) -> Callable[[Any], Any]:
    """``f(tree) -> tree.a.b`` for ``path`` "a.b" (a getattr chain, as ``eqx.tree_at`` wants)."""
    parts = tuple(path.split("."))

    def get(tree: Any) -> Any:
        for name in parts:
            tree = getattr(tree, name)
        return tree

    return get


def get_leaf(tree: Any, path: str) -> Any:
    """The node of ``tree`` at the dotted ``path``."""
    return leaf_getter(path)(tree)


def with_leaves(system: Any, paths: Sequence[str], values: Array | Sequence[Any]) -> Any:
    """``system`` with the leaves at ``paths`` replaced by ``values[k]`` (float arrays), by one
    ``eqx.tree_at``; differentiable in ``values``. No other change (see ``prepare`` hooks)."""
    getters = tuple(leaf_getter(p) for p in paths)
    new = tuple(jnp.asarray(values[k], dtype=float) for k in range(len(getters)))
    return eqx.tree_at(lambda s: tuple(g(s) for g in getters), system, new)


def _is_array_leaf(x: Any) -> bool:
    if isinstance(x, bool | np.bool_):
        return False
    if isinstance(x, int | float | np.number):
        return True
    if isinstance(x, np.ndarray | jax.Array):
        return jnp.issubdtype(x.dtype, jnp.floating) or jnp.issubdtype(x.dtype, jnp.integer)
    return False


def check_leaf_paths(system: Any, paths: Sequence[str], batch_ndim: int = 0) -> list[tuple[str, str]]:
    """Problems (path, message) of tuning the leaves at ``paths`` of ``system``: each must name,
    by a chain of attributes, a numeric array leaf of shape ``batch_shape`` (scalar per case;
    ``batch_ndim`` leading batch axes); no path twice."""
    errors: list[tuple[str, str]] = []
    seen: set[str] = set()
    for p in paths:
        if not isinstance(p, str) or not p or any(not part.isidentifier() for part in p.split(".")):
            errors.append((str(p), "must be a dotted path of attribute names, e.g. 'autopilot.G1'"))
            continue
        if p in seen:
            errors.append((p, "is named twice"))
            continue
        seen.add(p)
        node, where = system, []
        for part in p.split("."):
            if not hasattr(node, part) or part.startswith("_"):
                there = ".".join(where) or "the system"
                errors.append((p, f"no parameter {part!r} in {there} ({type(node).__name__})"))
                break
            node = getattr(node, part)
            where.append(part)
        else:
            if not _is_array_leaf(node):
                errors.append((p, f"is not a numeric array leaf (it is a {type(node).__name__})"))
            elif np.ndim(node) != batch_ndim:
                errors.append((p, f"must be a scalar per case, got shape {np.shape(node)}"))
    return errors


def check_leaf_bounds(
    paths: Sequence[str], lower: Any, upper: Any, initial: Any | None = None
) -> list[tuple[str, str]]:
    """Problems (path, message) of concrete bounds: ``lower`` < ``upper``, both finite, and
    ``lower`` <= ``initial`` <= ``upper`` (``initial`` (P,) or (batch, P)), one entry per path."""
    errors: list[tuple[str, str]] = []
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    n = len(paths)
    if lo.shape != (n,) or hi.shape != (n,):
        return [("bounds", f"lower and upper must have shape ({n},), got {lo.shape} and {hi.shape}")]
    ini = None if initial is None else np.asarray(initial, dtype=float)
    if ini is not None and ini.shape[-1:] != (n,):
        return [("initial", f"must have a last axis of length {n}, got shape {ini.shape}")]
    for k, p in enumerate(paths):
        if not (np.isfinite(lo[k]) and np.isfinite(hi[k])):
            errors.append((p, f"bounds must be finite, got [{lo[k]}, {hi[k]}]"))
        elif not lo[k] < hi[k]:
            errors.append((p, f"lower bound {lo[k]} must be < upper bound {hi[k]}"))
        elif ini is not None:
            v = ini[..., k]
            bad = ~np.isfinite(v) | (v < lo[k]) | (v > hi[k])
            if np.any(bad):
                errors.append((p, f"initial value {np.ravel(v[bad])[0]} outside [{lo[k]}, {hi[k]}]"))
    return errors


def _concrete(*xs: Any) -> bool:
    return not any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves(xs))


def _checked(paths: Sequence[str], initial: Any, lower: Any, upper: Any) -> tuple[tuple[str, ...], Array, Array, Array]:
    """(paths, initial, lower, upper) as a tuple and float arrays, the bounds checked when they
    are concrete (``check_leaf_bounds``; ValueError naming the path)."""
    initial = jnp.asarray(initial, dtype=float)
    lower, upper = jnp.asarray(lower, dtype=float), jnp.asarray(upper, dtype=float)
    if _concrete(initial, lower, upper):
        _raise_bounds(paths, lower, upper, initial)
    return tuple(paths), initial, lower, upper


def _raise_bounds(paths: Sequence[str], lower: Any, upper: Any, initial: Any) -> None:
    errors = check_leaf_bounds(paths, lower, upper, initial)
    if errors:
        raise ValueError("tuning bounds: " + "; ".join(f"{p}: {m}" for p, m in errors))


def params_from_theta(theta: Array, lower: Array, upper: Array) -> Array:
    """Parameter values (P,) = lower + (upper - lower) sigmoid(theta), in the leaves' units."""
    return lower + (upper - lower) * jax.nn.sigmoid(theta)


def theta_from_params(values: Array, lower: Array, upper: Array) -> Array:
    """Inverse of ``params_from_theta`` (values on or past a bound are clipped 1e-6 inside)."""
    p = jnp.clip((jnp.asarray(values, dtype=float) - lower) / (upper - lower), 1e-6, 1.0 - 1e-6)
    return jnp.log(p) - jnp.log1p(-p)


def no_prepare(system: Any) -> Any:
    """The identity ``prepare`` hook: tune the leaves and change nothing else."""
    return system


@dataclass(frozen=True)
class TuneOptions:
    """Static settings of a tuning run (simulation options are a ``SimulationOptions``)."""

    learning_rate: float = 0.1
    max_iterations: int = 40
    patience: int = 8
    rtol: float = 1e-3
    max_consecutive_nonfinite: int = 5
    checkpoints: int = 1000  # stored states of diffrax's recursive-checkpoint adjoint
    gradient: str = "auto"  # "forward", "reverse", or "auto": forward for fixed-step solvers


def gradient_mode(options: TuneOptions, sim_options: Any) -> str:
    """How ``_tune_one`` differentiates: ``options.gradient``, or for "auto" forward mode with a
    fixed-step solver (two gains: two tangents through the plain scan, no stored trajectory)
    and reverse mode with diffrax (its recursive-checkpoint adjoint; diffrax's adaptive loop has
    no forward mode here)."""
    if options.gradient not in ("auto", "forward", "reverse"):
        raise ValueError(f"tune.gradient: expected 'auto', 'forward' or 'reverse', got {options.gradient!r}")
    if options.gradient != "auto":
        return options.gradient
    return "forward" if sim_options.solver in FIXED_STEP_SOLVERS else "reverse"


def value_and_gradient(loss_fn: Any, theta: Array, mode: str) -> tuple[tuple[Array, Array], Array]:
    """((J, status), dJ/dtheta) of ``loss_fn(theta) -> (J, status)``, like
    ``jax.value_and_grad(loss_fn, has_aux=True)``; ``mode`` "forward" takes one tangent per
    component of ``theta`` (vmapped, the primal run shared), "reverse" one adjoint pass."""
    if mode == "reverse":
        return jax.value_and_grad(loss_fn, has_aux=True)(theta)

    def along(v: Array) -> tuple[Array, Array, Array]:
        return jax.jvp(loss_fn, (theta,), (v,), has_aux=True)

    J, dJ, status = jax.vmap(along, out_axes=(None, 0, None))(jnp.eye(theta.shape[0], dtype=theta.dtype))
    return (J, status), dJ


def leaf_objective(
    values: Array,
    system: Any,
    y0: Any,
    window_start: Array | float,
    sim_options: Any,
    paths: Sequence[str],
    objective_terms: Callable[..., Mapping[str, Array]] | None = None,
    prepare: Callable[[Any], Any] = no_prepare,
    weights: Any = None,
    checkpoints: int | None = 1000,
) -> tuple[Array, Array]:
    """(J, status) of one run with the leaves at ``paths`` set to ``values`` (P,) (each in its
    leaf's unit), then ``prepare``, from ``y0`` made consistent with those leaves
    (``consistent_initial_state``: the run starts where a case built with ``values`` starts, e.g.
    with the integrators holding the trim for the trial gains): J = sum of
    ``objective_terms(system, trajectory, window_start, weights)`` (the tuned system is passed),
    NaN unless the run's status is ok or out_of_range (``simulate.measured``: a run beyond the
    working range is scored, not dropped);
    a run that ended ok with a non-finite J gets status ``STATUS_NAN``, never ok.
    Differentiable in ``values``; ``objective_terms`` and ``prepare`` are static callables.
    Reverse mode uses diffrax's recursive checkpointing with ``checkpoints`` stored states."""
    objective_terms, weights = _objective_of(system, objective_terms, weights)
    tuned = prepare(with_leaves(system, paths, values))
    y0 = consistent_initial_state(tuned, y0)
    adjoint = diffrax.RecursiveCheckpointAdjoint(checkpoints=checkpoints)
    traj = simulate(tuned, y0, adjoint=adjoint, **sim_options.kwargs())
    terms = objective_terms(tuned, traj, window_start, weights)
    J = sum(terms.values())
    kept = measured(traj.status)  # ok or out_of_range: a run beyond the working range keeps its J (dropping
    # it from a robust mean would favour the gains that leave the range)
    J = jnp.where(kept, J, jnp.nan)
    # a run that ended ok but whose objective is not finite is reported as such, never as ok
    status = jnp.where(kept & ~jnp.isfinite(J), STATUS_NAN, traj.status)
    return J, status


def consistent_initial_state(system: Any, y0: Any) -> Any:
    """``y0`` made consistent with the leaves of ``system``: the system's
    ``consistent_initial_state`` (``towjax.core.system``), which recomputes every part of the
    initial state that its builder derives from leaves; ``y0`` for a system without one."""
    rebuild = getattr(system, "consistent_initial_state", None)
    return y0 if rebuild is None else rebuild(y0)


def make_optimizer(options: TuneOptions) -> optax.GradientTransformation:
    """Adam guarded by ``apply_if_finite`` (a non-finite update is skipped, state kept)."""
    return optax.apply_if_finite(optax.adam(options.learning_rate), options.max_consecutive_nonfinite)


class TuneResult(eqx.Module):
    """Result of a tuning run (leading batch axis in per-case mode).

    ``parameters`` (P,) the best values found of the leaves at ``paths`` (static), each in its
    leaf's unit, ``parameters_initial`` (P,) the starting values (``value(path)``,
    ``initial_value(path)`` pick one leaf, NaN when not tuned). ``objective_best`` is J of the
    best point evaluated (the minimum of the finite
    ``history``; NaN if none was finite), ``objective_initial`` J at the start (``history[0]``);
    ``history`` (max_iterations,) J at each iteration, NaN where the simulation failed and after
    the run stopped; ``status`` of the run at the best point (of the first run if none was
    finite); ``n_simulations`` simulations run for this case (each one forward run with its
    gradient; robust mode: times the number of cases), ``n_nonfinite`` iterations whose
    gradient was skipped; ``n_iterations`` iterations run.
    """

    objective_initial: Array
    objective_best: Array
    history: Array
    status: Array
    n_simulations: Array
    n_nonfinite: Array
    parameters: Array
    parameters_initial: Array
    n_iterations: Array
    paths: tuple[str, ...] = eqx.field(static=True, default=())

    def value(self, path: str) -> Array:
        """The best value found of the leaf at ``path`` (leading batch axes kept; NaN if not tuned)."""
        return _named(self.paths, self.parameters, path)

    def initial_value(self, path: str) -> Array:
        """The starting value of the leaf at ``path`` (NaN if not tuned)."""
        return _named(self.paths, self.parameters_initial, path)


def _tune_loop(theta0: Array, loss_fn: Callable[[Array], tuple[Array, Array]], options: TuneOptions, mode: str):
    """Adam on theta (P,) for ``loss_fn(theta) -> (J, status)`` (traced), in a while loop that
    ends after ``options.max_iterations`` iterations or when J has not improved relatively by
    more than ``rtol`` for ``patience`` iterations. One simulation (with gradient) per iteration;
    the best point is the best one evaluated, with that evaluation's J and status."""
    opt = make_optimizer(options)
    status_shape = jax.eval_shape(loss_fn, theta0)[1]
    n_max = options.max_iterations

    def cond(c: dict[str, Array]) -> Array:
        return (c["i"] < n_max) & (c["since"] < options.patience)

    def body(c: dict[str, Array]) -> dict[str, Array]:
        theta, best_J = c["theta"], c["best_J"]
        (J, status), g = value_and_gradient(loss_fn, theta, mode)
        finite = jnp.isfinite(J) & jnp.all(jnp.isfinite(g))
        better = finite & (J < best_J)
        improved = finite & (~jnp.isfinite(best_J) | (J < best_J - options.rtol * jnp.abs(best_J)))
        record = better | (c["i"] == 0)  # the first point stands in for the best until one is finite
        updates, state = opt.update(jnp.where(finite, g, jnp.nan), c["state"], theta)
        return {
            "i": c["i"] + 1,
            "theta": optax.apply_updates(theta, updates),
            "state": state,
            "best_theta": jnp.where(record, theta, c["best_theta"]),
            "best_J": jnp.where(better, J, best_J),
            "best_status": jnp.where(record, status, c["best_status"]),
            "since": jnp.where(improved, 0, c["since"] + 1),
            "n_bad": c["n_bad"] + jnp.where(finite, 0, 1),
            "history": c["history"].at[c["i"]].set(jnp.where(finite, J, jnp.nan)),
        }

    init = {
        "i": jnp.asarray(0),
        "theta": theta0,
        "state": opt.init(theta0),
        "best_theta": theta0,
        "best_J": jnp.asarray(jnp.inf, dtype=theta0.dtype),
        "best_status": jnp.zeros(status_shape.shape, status_shape.dtype),
        "since": jnp.asarray(0),
        "n_bad": jnp.asarray(0),
        "history": jnp.full((n_max,), jnp.nan, dtype=theta0.dtype),
    }
    c = jax.lax.while_loop(cond, body, init)
    c["best_J"] = jnp.where(jnp.isfinite(c["best_J"]), c["best_J"], jnp.nan)
    return c


def _named(paths: Sequence[str], values: Array, name: str) -> Array:
    if name in paths:
        return values[..., list(paths).index(name)]
    return (np if isinstance(values, np.ndarray) else jnp).full(values.shape[:-1], np.nan)


def _result(paths, values, initial, loop, n_simulations) -> TuneResult:
    paths = tuple(paths)
    return TuneResult(
        objective_initial=loop["history"][0], objective_best=loop["best_J"], history=loop["history"],
        status=loop["best_status"], n_simulations=n_simulations, n_nonfinite=loop["n_bad"],
        parameters=values, parameters_initial=initial, n_iterations=loop["i"], paths=paths,
    )  # fmt: skip


def _objective_of(system: Any, objective_terms: Any, weights: Any) -> tuple[Any, Any]:
    """``objective_terms`` and ``weights``, or (``objective_terms`` None) the system's own from its
    registry entry's ``TuneSpec`` (its weights where ``weights`` is None)."""
    if objective_terms is not None:
        return objective_terms, weights
    from towjax.core import registry

    entry = registry.entry_of_type(type(system))
    if entry is None or entry.tune is None:
        raise ValueError(f"tuning: no objective_terms given and {type(system).__name__} has no registered objective")
    return entry.tune.objective_terms, weights if weights is not None else entry.tune.weights


def _defaults(
    system: Any, weights: Any, objective_terms: Any, options: TuneOptions | None
) -> tuple[Any, Any, TuneOptions]:
    objective_terms, weights = _objective_of(system, objective_terms, weights)
    return objective_terms, weights, options if options is not None else TuneOptions()


def tune_leaves_case(
    system: Any,
    y0: Any,
    window_start: Array | float,
    sim_options: Any,
    paths: Sequence[str],
    initial: Array,
    lower: Array,
    upper: Array,
    objective_terms: Callable[..., Mapping[str, Array]] | None = None,
    prepare: Callable[[Any], Any] = no_prepare,
    weights: Any = None,
    options: TuneOptions | None = None,
) -> TuneResult:
    """Tune the scalar leaves at ``paths`` of one case (traceable, not jitted; vmap it for a
    batch, as ``tune_leaves_per_case`` does). ``initial``, ``lower``, ``upper`` (P,) in the
    leaves' units; values are kept in [lower, upper] by lower + (upper - lower) sigmoid(theta)
    (an initial value on a bound starts 1e-6 of the range inside). ``objective_terms``,
    ``prepare``: static callables (see ``leaf_objective``). Concrete bounds are checked
    (``check_leaf_bounds``, ValueError); traced ones cannot be and are the caller's to check.
    ``n_simulations`` = iterations run (one simulation with its gradient each; the reported
    best is one of them, so nothing is evaluated again)."""
    objective_terms, weights, options = _defaults(system, weights, objective_terms, options)
    paths, initial, lower, upper = _checked(paths, initial, lower, upper)

    def loss(theta: Array) -> tuple[Array, Array]:
        values = params_from_theta(theta, lower, upper)
        return leaf_objective(values, system, y0, window_start, sim_options, paths, objective_terms, prepare, weights,
                              options.checkpoints)  # fmt: skip

    loop = _tune_loop(theta_from_params(initial, lower, upper), loss, options, gradient_mode(options, sim_options))
    values = params_from_theta(loop["best_theta"], lower, upper)
    return _result(paths, values, initial, loop, loop["i"])


def tune_leaves_per_case(
    systems: Any,
    y0s: Any,
    window_start: float,
    sim_options: Any,
    paths: Sequence[str],
    initial: Array,
    lower: Array,
    upper: Array,
    objective_terms: Callable[..., Mapping[str, Array]] | None = None,
    prepare: Callable[[Any], Any] = no_prepare,
    weights: Any = None,
    options: TuneOptions | None = None,
) -> TuneResult:
    """Tune the leaves at ``paths`` of each case of a batch separately, in one jitted, vmapped
    optimisation. ``systems``, ``y0s``: pytrees with a leading batch axis; ``initial``
    (batch, P), ``lower``, ``upper`` (P,) in the leaves' units, checked first (ValueError naming
    the path). Each case has its own Adam state, NaN guard and stopping point, so its result
    does not depend on the others; the vmapped loop computes until the slowest case stops, and
    ``n_simulations`` counts per case only the simulations whose results that case used."""
    objective_terms, weights, options = _defaults(systems, weights, objective_terms, options)
    paths, initial, lower, upper = _checked(paths, initial, lower, upper)
    if initial.ndim != 2:
        raise ValueError(f"tuning initial: expected shape (batch, {len(paths)}), got {initial.shape}")
    return _tune_leaves_per_case_jit(systems, y0s, window_start, sim_options, paths, initial, lower, upper,
                                     objective_terms, prepare, weights, options)  # fmt: skip


@eqx.filter_jit
def _tune_leaves_per_case_jit(systems, y0s, window_start, sim_options, paths, initial, lower, upper, objective_terms,
                              prepare, weights, options):  # fmt: skip
    def one(system, y0, x0):
        return tune_leaves_case(system, y0, window_start, sim_options, paths, x0, lower, upper, objective_terms,
                                prepare, weights, options)  # fmt: skip

    return jax.vmap(one)(systems, y0s, initial)


def tune_leaves_robust(
    systems: Any,
    y0s: Any,
    window_start: float,
    sim_options: Any,
    paths: Sequence[str],
    initial: Array,
    lower: Array,
    upper: Array,
    objective_terms: Callable[..., Mapping[str, Array]] | None = None,
    prepare: Callable[[Any], Any] = no_prepare,
    weights: Any = None,
    options: TuneOptions | None = None,
) -> TuneResult:
    """One set of values (P,) of the leaves at ``paths`` minimising the mean J over a batch.

    Cases whose simulation fails are left out of the mean (an iteration counts as non-finite
    only if every case failed); ``status`` per case at the best point; ``n_simulations`` =
    iterations run times the number of cases. ``initial``, ``lower``, ``upper`` (P,)."""
    objective_terms, weights, options = _defaults(systems, weights, objective_terms, options)
    paths, initial, lower, upper = _checked(paths, initial, lower, upper)
    return _tune_leaves_robust_jit(systems, y0s, window_start, sim_options, paths, initial, lower, upper,
                                   objective_terms, prepare, weights, options)  # fmt: skip


@eqx.filter_jit
def _tune_leaves_robust_jit(systems, y0s, window_start, sim_options, paths, initial, lower, upper, objective_terms,
                            prepare, weights, options):  # fmt: skip
    def loss(theta):
        values = params_from_theta(theta, lower, upper)

        def one(s, y):
            return leaf_objective(values, s, y, window_start, sim_options, paths, objective_terms, prepare, weights,
                                  options.checkpoints)  # fmt: skip

        Js, status = jax.vmap(one)(systems, y0s)
        ok = jnp.isfinite(Js)
        J = jnp.sum(jnp.where(ok, Js, 0.0)) / jnp.maximum(jnp.sum(ok), 1)
        return jnp.where(jnp.any(ok), J, jnp.nan), status

    loop = _tune_loop(theta_from_params(initial, lower, upper), loss, options, gradient_mode(options, sim_options))
    values = params_from_theta(loop["best_theta"], lower, upper)
    n_cases = jax.tree.leaves(systems)[0].shape[0]
    return _result(paths, values, initial, loop, loop["i"] * n_cases)


def evaluate_leaves(
    values: Array,
    system: Any,
    y0: Any,
    window_start: float,
    sim_options: Any,
    paths: Sequence[str],
    objective_terms: Callable[..., Mapping[str, Array]] | None = None,
    prepare: Callable[[Any], Any] = no_prepare,
    weights: Any = None,
) -> Array:
    """Forward J only (jitted) with the leaves at ``paths`` set to ``values`` (P,)."""
    objective_terms, weights, _ = _defaults(system, weights, objective_terms, None)
    return _evaluate_leaves_jit(jnp.asarray(values, dtype=float), system, y0, window_start, sim_options, tuple(paths),
                                objective_terms, prepare, weights)  # fmt: skip


@eqx.filter_jit
def _evaluate_leaves_jit(values, system, y0, window_start, sim_options, paths, objective_terms, prepare, weights):
    return leaf_objective(values, system, y0, window_start, sim_options, paths, objective_terms, prepare, weights)[0]


__all__ = [
    "TuneOptions", "TuneResult", "check_leaf_bounds", "check_leaf_paths", "consistent_initial_state",
    "evaluate_leaves", "get_leaf",
    "gradient_mode", "leaf_getter", "leaf_objective", "make_optimizer", "no_prepare", "params_from_theta",
    "theta_from_params", "tune_leaves_case", "tune_leaves_per_case", "tune_leaves_robust", "value_and_gradient",
    "with_leaves",
]  # fmt: skip
