"""Simulate-and-measure: one jitted call from parameters to the trajectory and its metrics."""

from __future__ import annotations

from functools import partial
from typing import Any

import jax
from jax import Array

from towjax.analysis.metrics import towing_metrics
from towjax.analysis.simulate import Trajectory, simulate


@partial(jax.jit, static_argnames=("options",))
def simulate_and_measure(
    system: Any, y0: Any, window_start: Array | float, options: Any
) -> tuple[Trajectory, dict[str, Array]]:
    """``simulate`` then ``towing_metrics``; ``options`` a hashable SimulationOptions (static).

    Vmap it over ``system``, ``y0`` (and ``window_start``) for a batch of cases sharing the same
    static structure.
    """
    traj = simulate(system, y0, **options.kwargs())
    return traj, towing_metrics(traj.ts, traj.channels, window_start)


@partial(jax.jit, static_argnames=("options",))
def simulate_and_measure_batch(
    systems: Any, y0s: Any, window_start: Array | float, options: Any
) -> tuple[Trajectory, dict[str, Array]]:
    """``simulate_and_measure`` vmapped over a leading batch axis of ``systems`` and ``y0s``."""
    return jax.vmap(lambda s, y: simulate_and_measure(s, y, window_start, options))(systems, y0s)
