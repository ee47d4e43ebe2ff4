"""Autopilot gain tuning by gradient descent through the whole nonlinear simulation.

The objective (``objective``) is a weighted sum of smooth surrogates of the Table 5 quantities,
each made dimensionless by a reference scale so that the default weights are comparable:

    J = w_psi1 <psi1^2> / psi1_ref^2 + w_Y1 <Y1^2> / L1^2 + w_delta <delta1^2> / delta_ref^2
      + w_psi2 <psi2^2> / psi2_ref^2 + w_Y2 <Y2^2> / L2^2 + w_tension softmax(T / T_0)

<.> is the mean over the metrics window (the mean square stands in for the amplitude: for a
sinusoid <x^2> = amplitude^2 / 2, and unlike max - min it is smooth); softmax(T) =
(1/beta) log <exp(beta T / T_0)> T_0 is a smooth peak of the tug-end tension, T_0 the tension of
straight towing (so the term is ~1 for a steady tow). Defaults (``ObjectiveWeights``): all
weights 1, psi1_ref = 1 deg (the tug should hold its heading to about a degree), psi2_ref =
delta_ref = 10 deg (a barge yawing 10 deg, a rudder working 10 deg count as much as that),
beta = 20; the Y terms use the ship lengths.

Gains are kept in their valid range by a logistic parametrisation, G = lo + (hi - lo)
sigmoid(theta), defaults G1 in [0.05, 30] and G2 in [0, 60] s. The optimiser is optax's Adam
behind ``optax.apply_if_finite`` (a NaN or infinite gradient skips the step and leaves the state
unchanged); gradients flow through diffrax with its recursive-checkpoint adjoint (memory bounded
by the number of stored checkpoints, ``TuneOptions.checkpoints``), or, with the fixed-step
``rk4`` solver, in forward mode (two tangents, ``value_and_gradient``), which costs fewer
forward runs here (``benchmarks/suite.py``, gradient section). Stopping rule:
``max_iterations``, or no relative improvement of the best objective by more than ``rtol`` for
``patience`` iterations.

Two modes: ``tune_per_case`` vmaps the whole optimiser over a batch (each case its own gains,
its own Adam state, its own NaN guard; a case that diverges is reported and the others go on);
``tune_robust`` finds one gain pair minimising the mean objective over a set of cases.

The core is generic (``tune_leaves_case``, ``tune_leaves_per_case``, ``tune_leaves_robust``):
it tunes any scalar array leaves of a parameter pytree named by dotted paths ("autopilot.G1",
"pid_pitch.Kp"), each in its own bounds [lower, upper] by the same logistic map, for an
objective given as a static callable ``objective_terms(system, trajectory, window_start,
weights) -> dict[str, scalar]`` whose terms sum to J, after an optional static
``prepare(system) -> system`` hook (for the towing system ``engage_autopilot``). The G1/G2
functions above are thin wrappers over it with paths ("autopilot.G1", "autopilot.G2"), the
towing ``objective_terms`` and ``engage_autopilot``.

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

from towjax.analysis.metrics import window_mask
from towjax.analysis.simulate import FIXED_STEP_SOLVERS, STATUS_OK, simulate


class ObjectiveWeights(eqx.Module):
    """Weights and reference scales of ``objective`` (module docstring). Angles in radians."""

    psi1: Array | float = 1.0
    Y1: Array | float = 1.0
    delta1: Array | float = 1.0
    psi2: Array | float = 1.0
    Y2: Array | float = 1.0
    tension: Array | float = 1.0
    psi1_ref: Array | float = float(np.radians(1.0))
    psi2_ref: Array | float = float(np.radians(10.0))
    delta_ref: Array | float = float(np.radians(10.0))
    beta: Array | float = 20.0


class GainBounds(eqx.Module):
    """Valid ranges of the autopilot gains: G1 [-], G2 [s]."""

    G1_min: Array | float = 0.05
    G1_max: Array | float = 30.0
    G2_min: Array | float = 0.0
    G2_max: Array | float = 60.0


def gains_from_theta(theta: Array, bounds: GainBounds) -> tuple[Array, Array]:
    """(G1, G2) = lo + (hi - lo) sigmoid(theta), theta shape (2,)."""
    s = jax.nn.sigmoid(theta)
    return (
        bounds.G1_min + (bounds.G1_max - bounds.G1_min) * s[0],
        bounds.G2_min + (bounds.G2_max - bounds.G2_min) * s[1],
    )


def theta_from_gains(G1: Array | float, G2: Array | float, bounds: GainBounds) -> Array:
    """Inverse of ``gains_from_theta``."""
    p1 = (jnp.asarray(G1) - bounds.G1_min) / (bounds.G1_max - bounds.G1_min)
    p2 = (jnp.asarray(G2) - bounds.G2_min) / (bounds.G2_max - bounds.G2_min)
    p = jnp.clip(jnp.stack([p1, p2]), 1e-6, 1.0 - 1e-6)
    return jnp.log(p) - jnp.log1p(-p)


GAIN_PATHS: tuple[str, str] = ("autopilot.G1", "autopilot.G2")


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


def engage_autopilot(system: Any) -> Any:
    """The towing system's ``prepare`` hook: the autopilot engaged (``engaged`` = 1)."""
    return eqx.tree_at(lambda s: s.autopilot.engaged, system, jnp.ones_like(system.autopilot.engaged))


def with_gains(system: Any, G1: Array, G2: Array) -> Any:
    """``system`` with the autopilot gains replaced (and the autopilot engaged)."""
    return engage_autopilot(with_leaves(system, GAIN_PATHS, (G1, G2)))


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


def objective_terms(
    system: Any, traj: Any, window_start: Array | float, weights: ObjectiveWeights | None = None
) -> dict[str, Array]:
    """The weighted terms of J for one trajectory of the tug-towline-barge system (module
    docstring), each dimensionless; ``weights`` None means ``ObjectiveWeights()``. The default
    ``objective_terms`` of the generic tuner (its call shape is the one a system's own objective
    must have: ``(system, trajectory, window_start [s], weights) -> dict[str, scalar]``)."""
    weights = weights if weights is not None else ObjectiveWeights()
    ch = traj.channels
    m = window_mask(traj.ts, window_start)
    cnt = jnp.maximum(jnp.sum(m), 1)

    def ms(x: Array) -> Array:
        return jnp.sum(jnp.where(m, x * x, 0.0)) / cnt

    T0 = jax.lax.stop_gradient(ch["tension_tug"][0])  # straight towing at the start: a scale only
    z = weights.beta * ch["tension_tug"] / T0
    zmax = jax.lax.stop_gradient(jnp.max(jnp.where(m, z, -jnp.inf)))
    softmax = (zmax + jnp.log(jnp.sum(jnp.where(m, jnp.exp(z - zmax), 0.0)) / cnt)) / weights.beta
    return {
        "psi1": weights.psi1 * ms(ch["psi1"]) / weights.psi1_ref**2,
        "Y1": weights.Y1 * ms(ch["Y1"]) / system.tug.length**2,
        "delta1": weights.delta1 * ms(ch["delta1"]) / weights.delta_ref**2,
        "psi2": weights.psi2 * ms(ch["psi2"]) / weights.psi2_ref**2,
        "Y2": weights.Y2 * ms(ch["Y2"]) / system.barge.length**2,
        "tension": weights.tension * softmax,
    }


towing_objective_terms = objective_terms  # the default objective of the generic core


def leaf_objective(
    values: Array,
    system: Any,
    y0: Any,
    window_start: Array | float,
    sim_options: Any,
    paths: Sequence[str],
    objective_terms: Callable[..., Mapping[str, Array]] = towing_objective_terms,
    prepare: Callable[[Any], Any] = no_prepare,
    weights: Any = None,
    checkpoints: int | None = 1000,
) -> tuple[Array, Array]:
    """(J, status) of one run with the leaves at ``paths`` set to ``values`` (P,) (each in its
    leaf's unit), then ``prepare``: J = sum of ``objective_terms(system, trajectory,
    window_start, weights)`` (the tuned system is passed), NaN unless the run's status is ok.
    Differentiable in ``values``; ``objective_terms`` and ``prepare`` are static callables.
    Reverse mode uses diffrax's recursive checkpointing with ``checkpoints`` stored states."""
    tuned = prepare(with_leaves(system, paths, values))
    adjoint = diffrax.RecursiveCheckpointAdjoint(checkpoints=checkpoints)
    traj = simulate(tuned, y0, adjoint=adjoint, **sim_options.kwargs())
    terms = objective_terms(tuned, traj, window_start, weights)
    J = sum(terms.values())
    J = jnp.where(traj.status == STATUS_OK, J, jnp.nan)
    return J, traj.status


def objective(
    G1: Array,
    G2: Array,
    system: Any,
    y0: Any,
    window_start: Array | float,
    sim_options: Any,
    weights: ObjectiveWeights | None = None,
    checkpoints: int | None = 1000,
) -> tuple[Array, Array]:
    """(J, status) of one simulated run with gains (G1 [-], G2 [s]) and the autopilot engaged;
    differentiable in G1, G2 (``leaf_objective`` on ``GAIN_PATHS`` with the towing objective).

    Reverse mode uses diffrax's recursive checkpointing with ``checkpoints`` stored states
    (1000 by default: about one recomputation for the 2,300-step default case; measured
    4.6 forward runs per gradient against 6.4 with diffrax's default).
    """
    weights = weights if weights is not None else ObjectiveWeights()
    return leaf_objective(jnp.stack([jnp.asarray(G1, dtype=float), jnp.asarray(G2, dtype=float)]), system, y0,
                          window_start, sim_options, GAIN_PATHS, towing_objective_terms, engage_autopilot, weights,
                          checkpoints)  # fmt: skip


def _gain_bounds_arrays(bounds: GainBounds) -> tuple[Array, Array]:
    lower = jnp.stack([jnp.asarray(bounds.G1_min, dtype=float), jnp.asarray(bounds.G2_min, dtype=float)])
    upper = jnp.stack([jnp.asarray(bounds.G1_max, dtype=float), jnp.asarray(bounds.G2_max, dtype=float)])
    return lower, upper


def _loss_theta(theta, system, y0, window_start, sim_options, weights, bounds, checkpoints=1000):
    """(J, status) at the unconstrained gains theta (2,) (the G1/G2 tuner's loss)."""
    G1, G2 = gains_from_theta(theta, bounds)
    return objective(G1, G2, system, y0, window_start, sim_options, weights, checkpoints)


def make_optimizer(options: TuneOptions) -> optax.GradientTransformation:
    """Adam guarded by ``apply_if_finite`` (a non-finite update is skipped, state kept)."""
    return optax.apply_if_finite(optax.adam(options.learning_rate), options.max_consecutive_nonfinite)


class TuneResult(eqx.Module):
    """Result of a tuning run (leading batch axis in per-case mode).

    ``parameters`` (P,) the best values found of the leaves at ``paths`` (static), each in its
    leaf's unit, ``parameters_initial`` (P,) the starting values; ``G1`` [-], ``G2`` [s] the
    same for the autopilot gains when ``paths`` holds "autopilot.G1" / "autopilot.G2" (NaN
    otherwise). ``objective_best`` is J of the best point evaluated (the minimum of the finite
    ``history``; NaN if none was finite), ``objective_initial`` J at the start (``history[0]``);
    ``history`` (max_iterations,) J at each iteration, NaN where the simulation failed and after
    the run stopped; ``status`` of the run at the best point (of the first run if none was
    finite); ``n_simulations`` simulations run for this case (each one forward run with its
    gradient; robust mode: times the number of cases), ``n_nonfinite`` iterations whose
    gradient was skipped; ``n_iterations`` iterations run.
    """

    G1: Array
    G2: Array
    G1_initial: Array
    G2_initial: Array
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
    return values[..., list(paths).index(name)] if name in paths else jnp.full(values.shape[:-1], jnp.nan)


def _result(paths, values, initial, loop, n_simulations) -> TuneResult:
    paths = tuple(paths)
    return TuneResult(
        G1=_named(paths, values, "autopilot.G1"), G2=_named(paths, values, "autopilot.G2"),
        G1_initial=_named(paths, initial, "autopilot.G1"), G2_initial=_named(paths, initial, "autopilot.G2"),
        objective_initial=loop["history"][0], objective_best=loop["best_J"], history=loop["history"],
        status=loop["best_status"], n_simulations=n_simulations, n_nonfinite=loop["n_bad"],
        parameters=values, parameters_initial=initial, n_iterations=loop["i"], paths=paths,
    )  # fmt: skip


def _defaults(weights: Any, objective_terms: Any, options: TuneOptions | None) -> tuple[Any, TuneOptions]:
    if weights is None and objective_terms is towing_objective_terms:
        weights = ObjectiveWeights()
    return weights, options if options is not None else TuneOptions()


def tune_leaves_case(
    system: Any,
    y0: Any,
    window_start: Array | float,
    sim_options: Any,
    paths: Sequence[str],
    initial: Array,
    lower: Array,
    upper: Array,
    objective_terms: Callable[..., Mapping[str, Array]] = towing_objective_terms,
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
    weights, options = _defaults(weights, objective_terms, options)
    paths = tuple(paths)
    initial = jnp.asarray(initial, dtype=float)
    lower, upper = jnp.asarray(lower, dtype=float), jnp.asarray(upper, dtype=float)
    if _concrete(initial, lower, upper):
        _raise_bounds(paths, lower, upper, initial)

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
    objective_terms: Callable[..., Mapping[str, Array]] = towing_objective_terms,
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
    weights, options = _defaults(weights, objective_terms, options)
    paths = tuple(paths)
    initial = jnp.asarray(initial, dtype=float)
    lower, upper = jnp.asarray(lower, dtype=float), jnp.asarray(upper, dtype=float)
    _raise_bounds(paths, lower, upper, initial)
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
    objective_terms: Callable[..., Mapping[str, Array]] = towing_objective_terms,
    prepare: Callable[[Any], Any] = no_prepare,
    weights: Any = None,
    options: TuneOptions | None = None,
) -> TuneResult:
    """One set of values (P,) of the leaves at ``paths`` minimising the mean J over a batch.

    Cases whose simulation fails are left out of the mean (an iteration counts as non-finite
    only if every case failed); ``status`` per case at the best point; ``n_simulations`` =
    iterations run times the number of cases. ``initial``, ``lower``, ``upper`` (P,)."""
    weights, options = _defaults(weights, objective_terms, options)
    paths = tuple(paths)
    initial = jnp.asarray(initial, dtype=float)
    lower, upper = jnp.asarray(lower, dtype=float), jnp.asarray(upper, dtype=float)
    _raise_bounds(paths, lower, upper, initial)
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
    objective_terms: Callable[..., Mapping[str, Array]] = towing_objective_terms,
    prepare: Callable[[Any], Any] = no_prepare,
    weights: Any = None,
) -> Array:
    """Forward J only (jitted) with the leaves at ``paths`` set to ``values`` (P,)."""
    weights, _ = _defaults(weights, objective_terms, None)
    return _evaluate_leaves_jit(jnp.asarray(values, dtype=float), system, y0, window_start, sim_options, tuple(paths),
                                objective_terms, prepare, weights)  # fmt: skip


@eqx.filter_jit
def _evaluate_leaves_jit(values, system, y0, window_start, sim_options, paths, objective_terms, prepare, weights):
    return leaf_objective(values, system, y0, window_start, sim_options, paths, objective_terms, prepare, weights)[0]


# -- the autopilot gains (G1, G2): thin wrappers over the generic core ---------------------------
def tune_per_case(
    systems: Any,
    y0s: Any,
    window_start: float,
    sim_options: Any,
    G1_initial: Array,
    G2_initial: Array,
    weights: ObjectiveWeights | None = None,
    bounds: GainBounds | None = None,
    options: TuneOptions | None = None,
) -> TuneResult:
    """Tune (G1, G2) of each case of a batch separately, in one vmapped optimisation
    (``tune_leaves_per_case`` on ``GAIN_PATHS``, towing objective, autopilot engaged).

    ``systems``, ``y0s``: pytrees with a leading batch axis (same static structure);
    ``G1_initial``, ``G2_initial`` shape (batch,). Every case has its own Adam state and NaN
    guard, so the result of a case does not depend on the others in the batch.
    """
    bounds = bounds if bounds is not None else GainBounds()
    lower, upper = _gain_bounds_arrays(bounds)
    initial = jnp.stack([jnp.asarray(G1_initial, dtype=float), jnp.asarray(G2_initial, dtype=float)], axis=-1)
    return tune_leaves_per_case(systems, y0s, window_start, sim_options, GAIN_PATHS, initial, lower, upper,
                                towing_objective_terms, engage_autopilot, weights, options)  # fmt: skip


def tune_case(
    system: Any,
    y0: Any,
    window_start: Array | float,
    sim_options: Any,
    G1_initial: Array,
    G2_initial: Array,
    weights: ObjectiveWeights,
    bounds: GainBounds,
    options: TuneOptions,
) -> TuneResult:
    """Tune (G1, G2) of one case (traceable, not jitted; vmap it for a batch). See
    ``tune_per_case`` and ``tune_leaves_case``."""
    lower, upper = _gain_bounds_arrays(bounds)
    initial = jnp.stack([jnp.asarray(G1_initial, dtype=float), jnp.asarray(G2_initial, dtype=float)])
    return tune_leaves_case(system, y0, window_start, sim_options, GAIN_PATHS, initial, lower, upper,
                            towing_objective_terms, engage_autopilot, weights, options)  # fmt: skip


def tune_robust(
    systems: Any,
    y0s: Any,
    window_start: float,
    sim_options: Any,
    G1_initial: float,
    G2_initial: float,
    weights: ObjectiveWeights | None = None,
    bounds: GainBounds | None = None,
    options: TuneOptions | None = None,
) -> TuneResult:
    """One gain pair minimising the mean objective over a batch of cases (e.g. all lengths);
    ``tune_leaves_robust`` on ``GAIN_PATHS``.

    Cases whose simulation fails are left out of the mean (an iteration counts in
    ``n_nonfinite`` only if every case failed); ``status`` per case at the best gains.
    """
    bounds = bounds if bounds is not None else GainBounds()
    lower, upper = _gain_bounds_arrays(bounds)
    initial = jnp.stack([jnp.asarray(G1_initial, dtype=float), jnp.asarray(G2_initial, dtype=float)])
    return tune_leaves_robust(systems, y0s, window_start, sim_options, GAIN_PATHS, initial, lower, upper,
                              towing_objective_terms, engage_autopilot, weights, options)  # fmt: skip


def evaluate(
    G1: Array, G2: Array, system: Any, y0: Any, window_start: float, sim_options: Any,
    weights: ObjectiveWeights | None = None,
) -> Array:  # fmt: skip
    """Forward objective only (jitted), for checks and grid baselines."""
    return _evaluate_jit(jnp.asarray(G1, dtype=float), jnp.asarray(G2, dtype=float), system, y0, window_start,
                         sim_options, weights if weights is not None else ObjectiveWeights())  # fmt: skip


@eqx.filter_jit
def _evaluate_jit(G1, G2, system, y0, window_start, sim_options, weights):
    return objective(G1, G2, system, y0, window_start, sim_options, weights)[0]


__all__ = [
    "GAIN_PATHS", "GainBounds", "ObjectiveWeights", "TuneOptions", "TuneResult", "check_leaf_bounds",
    "check_leaf_paths", "engage_autopilot", "evaluate", "evaluate_leaves", "gains_from_theta", "get_leaf",
    "leaf_getter", "leaf_objective", "no_prepare", "objective", "objective_terms", "params_from_theta",
    "theta_from_gains", "theta_from_params", "towing_objective_terms", "tune_case", "tune_leaves_case",
    "tune_leaves_per_case", "tune_leaves_robust", "tune_per_case", "tune_robust", "with_gains", "with_leaves",
]  # fmt: skip
