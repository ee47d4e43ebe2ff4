"""Simulate-and-measure: one jitted call from parameters to the trajectory and its metrics."""

from __future__ import annotations

from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
from jax import Array

from towjax.analysis.fixed_step import simulate_fixed_and_measure_batch
from towjax.analysis.simulate import FIXED_STEP_SOLVERS, Trajectory, simulate


@partial(jax.jit, static_argnames=("options",))
def simulate_and_measure(
    system: Any, y0: Any, window_start: Array | float, options: Any
) -> tuple[Trajectory, dict[str, Array]]:
    """``simulate`` then the system's ``metrics``; ``options`` a hashable SimulationOptions (static).
    For a batch use ``simulate_and_measure_batch``, which picks the layout for the solver.

    Vmap it over ``system``, ``y0`` (and ``window_start``) for a batch of cases sharing the same
    static structure.
    """
    traj = simulate(system, y0, **options.kwargs())
    return traj, system.metrics(traj.ts, traj.channels, window_start)


@partial(jax.jit, static_argnames=("options",))
def simulate_and_measure_batch(
    systems: Any, y0s: Any, window_start: Array | float, options: Any
) -> tuple[Trajectory, dict[str, Array]]:
    """``simulate_and_measure`` over a leading batch axis of ``systems`` and ``y0s``.

    diffrax solvers are vmapped (each case keeps its own adaptive steps); fixed-step solvers run
    the whole batch as one array program with the case axis last
    (``fixed_step.simulate_fixed_and_measure_batch``). ``window_start`` [s] scalar or (B,).
    """
    if options.solver in FIXED_STEP_SOLVERS:
        return simulate_fixed_and_measure_batch(systems, y0s, window_start, options)
    ws = jnp.broadcast_to(jnp.asarray(window_start), jax.tree.leaves(y0s)[0].shape[:1])
    return jax.vmap(lambda s, y, w: simulate_and_measure(s, y, w, options))(systems, y0s, ws)
