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
"""

from __future__ import annotations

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


def with_gains(system: Any, G1: Array, G2: Array) -> Any:
    """``system`` with the autopilot gains replaced (and the autopilot engaged)."""
    return eqx.tree_at(
        lambda s: (s.autopilot.G1, s.autopilot.G2, s.autopilot.engaged),
        system,
        (jnp.asarray(G1, dtype=float), jnp.asarray(G2, dtype=float), jnp.ones_like(system.autopilot.engaged)),
    )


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


def objective_terms(system: Any, traj: Any, window_start: Array | float, weights: ObjectiveWeights) -> dict[str, Array]:
    """The weighted terms of J for one trajectory (module docstring), each dimensionless."""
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
    """(J, status) of one simulated run with gains (G1, G2); differentiable in G1, G2.

    Reverse mode uses diffrax's recursive checkpointing with ``checkpoints`` stored states
    (1000 by default: about one recomputation for the 2,300-step default case; measured
    4.6 forward runs per gradient against 6.4 with diffrax's default).
    """
    weights = weights if weights is not None else ObjectiveWeights()
    adjoint = diffrax.RecursiveCheckpointAdjoint(checkpoints=checkpoints)
    traj = simulate(with_gains(system, G1, G2), y0, adjoint=adjoint, **sim_options.kwargs())
    terms = objective_terms(system, traj, window_start, weights)
    J = sum(terms.values())
    J = jnp.where(traj.status == STATUS_OK, J, jnp.nan)
    return J, traj.status


def _loss_theta(theta, system, y0, window_start, sim_options, weights, bounds, checkpoints=1000):
    G1, G2 = gains_from_theta(theta, bounds)
    return objective(G1, G2, system, y0, window_start, sim_options, weights, checkpoints)


def make_optimizer(options: TuneOptions) -> optax.GradientTransformation:
    """Adam guarded by ``apply_if_finite`` (a non-finite update is skipped, state kept)."""
    return optax.apply_if_finite(optax.adam(options.learning_rate), options.max_consecutive_nonfinite)


class TuneResult(eqx.Module):
    """Result of a tuning run (leading batch axis in per-case mode).

    ``G1``, ``G2`` best gains found; ``objective_initial``, ``objective_best``; ``history``
    (iterations,) objective at each iteration (NaN where the simulation failed); ``status``
    of the run at the best gains; ``n_simulations`` forward+gradient evaluations used (each one
    simulation with its adjoint); ``n_nonfinite`` iterations whose gradient was skipped.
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


def _tune_one(theta0, system, y0, window_start, sim_options, weights, bounds, options, loss_fn):
    """Optimise theta (2,) for the scalar loss ``loss_fn(theta) -> (J, status)`` (traced)."""
    opt = make_optimizer(options)
    mode = gradient_mode(options, sim_options)

    def grad_fn(theta: Array) -> tuple[tuple[Array, Array], Array]:
        return value_and_gradient(loss_fn, theta, mode)

    def body(carry, _):
        theta, state, best_theta, best_J, since, stopped, n_sim, n_bad = carry
        (J, _), g = grad_fn(theta)
        finite = jnp.isfinite(J) & jnp.all(jnp.isfinite(g))
        improved = finite & (J < best_J * (1.0 - options.rtol))
        better = finite & (J < best_J)
        best_theta = jnp.where(better & ~stopped, theta, best_theta)
        best_J = jnp.where(better & ~stopped, J, best_J)
        since = jnp.where(improved, 0, since + 1)
        updates, new_state = opt.update(jnp.where(finite, g, jnp.nan), state, theta)
        new_theta = optax.apply_updates(theta, updates)
        keep = stopped
        theta_n = jnp.where(keep, theta, new_theta)
        state_n = jax.tree.map(lambda a, b: jnp.where(keep, a, b), state, new_state)
        n_sim = n_sim + jnp.where(stopped, 0, 1)
        n_bad = n_bad + jnp.where(stopped | finite, 0, 1)
        stopped = stopped | (since >= options.patience)
        return (theta_n, state_n, best_theta, best_J, since, stopped, n_sim, n_bad), jnp.where(finite, J, jnp.nan)

    init = (
        theta0,
        opt.init(theta0),
        theta0,
        jnp.asarray(jnp.inf),
        jnp.asarray(0),
        jnp.asarray(False),
        jnp.asarray(0),
        jnp.asarray(0),
    )
    carry, history = jax.lax.scan(body, init, None, length=options.max_iterations)
    _, _, best_theta, best_J, _, _, n_sim, n_bad = carry
    return best_theta, best_J, history, n_sim, n_bad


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
    """Tune (G1, G2) of each case of a batch separately, in one vmapped optimisation.

    ``systems``, ``y0s``: pytrees with a leading batch axis (same static structure);
    ``G1_initial``, ``G2_initial`` shape (batch,). Every case has its own Adam state and NaN
    guard, so the result of a case does not depend on the others in the batch.
    """
    weights = weights if weights is not None else ObjectiveWeights()
    bounds = bounds if bounds is not None else GainBounds()
    options = options if options is not None else TuneOptions()
    return _tune_per_case_jit(systems, y0s, window_start, sim_options, jnp.asarray(G1_initial, dtype=float),
                              jnp.asarray(G2_initial, dtype=float), weights, bounds, options)  # fmt: skip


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
    """Tune one case (traceable, not jitted; vmap it for a batch). See ``tune_per_case``."""
    theta0 = theta_from_gains(G1_initial, G2_initial, bounds)

    def loss(theta: Array) -> tuple[Array, Array]:
        return _loss_theta(theta, system, y0, window_start, sim_options, weights, bounds, options.checkpoints)

    best_theta, _, history, n_sim, n_bad = _tune_one(
        theta0, system, y0, window_start, sim_options, weights, bounds, options, loss
    )
    G1, G2 = gains_from_theta(best_theta, bounds)
    J_best, status = objective(G1, G2, system, y0, window_start, sim_options, weights, options.checkpoints)
    return TuneResult(
        G1=G1, G2=G2, G1_initial=jnp.asarray(G1_initial, dtype=float), G2_initial=jnp.asarray(G2_initial, dtype=float),
        objective_initial=history[0], objective_best=J_best, history=history, status=status,
        n_simulations=n_sim + 1, n_nonfinite=n_bad,
    )  # fmt: skip


@eqx.filter_jit
def _tune_per_case_jit(systems, y0s, window_start, sim_options, G1_0, G2_0, weights, bounds, options):
    def one(system, y0, g1, g2):
        return tune_case(system, y0, window_start, sim_options, g1, g2, weights, bounds, options)

    return jax.vmap(one)(systems, y0s, G1_0, G2_0)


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
    """One gain pair minimising the mean objective over a batch of cases (e.g. all lengths).

    Cases whose simulation fails are left out of the mean (their count is in ``n_nonfinite``
    only if every case failed); ``status`` per case at the best gains.
    """
    weights = weights if weights is not None else ObjectiveWeights()
    bounds = bounds if bounds is not None else GainBounds()
    options = options if options is not None else TuneOptions()
    return _tune_robust_jit(systems, y0s, window_start, sim_options, jnp.asarray(G1_initial, dtype=float),
                            jnp.asarray(G2_initial, dtype=float), weights, bounds, options)  # fmt: skip


@eqx.filter_jit
def _tune_robust_jit(systems, y0s, window_start, sim_options, G1_0, G2_0, weights, bounds, options):
    def batch_J(G1, G2):
        return jax.vmap(lambda s, y: objective(G1, G2, s, y, window_start, sim_options, weights))(systems, y0s)

    def loss(theta):
        G1, G2 = gains_from_theta(theta, bounds)
        Js, status = batch_J(G1, G2)
        ok = jnp.isfinite(Js)
        J = jnp.sum(jnp.where(ok, Js, 0.0)) / jnp.maximum(jnp.sum(ok), 1)
        return jnp.where(jnp.any(ok), J, jnp.nan), status

    theta0 = theta_from_gains(G1_0, G2_0, bounds)
    best_theta, best_J, history, n_sim, n_bad = _tune_one(
        theta0, None, None, window_start, sim_options, weights, bounds, options, loss
    )
    G1, G2 = gains_from_theta(best_theta, bounds)
    J_best, status = loss(best_theta)
    n_cases = jax.tree.leaves(systems)[0].shape[0]
    return TuneResult(
        G1=G1, G2=G2, G1_initial=G1_0, G2_initial=G2_0, objective_initial=history[0], objective_best=J_best,
        history=history, status=status, n_simulations=(n_sim + 1) * n_cases, n_nonfinite=n_bad,
    )  # fmt: skip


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
    "GainBounds", "ObjectiveWeights", "TuneOptions", "TuneResult", "evaluate", "gains_from_theta",
    "objective", "objective_terms", "theta_from_gains", "tune_case", "tune_per_case", "tune_robust", "with_gains",
]  # fmt: skip
