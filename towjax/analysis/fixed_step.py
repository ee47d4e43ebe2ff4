"""Fixed-step RK4 sweeps: a hand-written ``lax.scan`` loop over a batch with the case axis last.

For parameter sweeps this is towjax's fastest path (``benchmarks/suite.py`` measures it against
diffrax): every case takes the same steps, so a batch never waits for its slowest case, and
the whole batch runs as one array program. The towing system's right-hand side
(``tug_towline_barge.accelerations``) is written for broadcasting, so it runs on states of
shape (n, B) with parameter leaves of shape (B,) directly, without ``vmap``: every node
operation then reads B contiguous numbers (SIMD over cases), and XLA fuses the unrolled
recurrences of one right-hand side into a few loops.

Integrator: classical RK4 at a constant step ``dt`` [s] that divides ``save_dt``; the saved
channels are the system's ``outputs`` at t = 0, save_dt, ..., t_end, as ``simulate`` saves
them. An explicit method has a stability limit: ``dt`` must resolve the line's fastest mode
(about 1/7 s for the default 30-node towline, ``benchmarks/suite.py`` computes it from the
Jacobian's eigenvalues; shorter segments, i.e. more nodes or a shorter line, need smaller
steps). A case that goes unstable blows up and is flagged ``nan`` or ``diverged`` in its own
status, like any other divergent case; its neighbours are unaffected.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
from jax import Array

from towjax.analysis.metrics import towing_metrics
from towjax.analysis.simulate import (
    DIVERGENCE_SPEED,
    FIXED_STEP_SOLVERS,
    STATUS_DIVERGED,
    STATUS_NAN,
    STATUS_OK,
    Trajectory,
)
from towjax.systems import tug_towline_barge as ttb


def steps_per_save(dt: float, save_dt: float) -> int:
    """Number of ``dt`` steps per save interval; ``dt`` [s] must divide ``save_dt`` [s]."""
    k = int(round(save_dt / dt))
    if k < 1 or abs(k * dt - save_dt) > 1e-9 * save_dt:
        raise ValueError(f"simulation.dt0_s: the fixed step {dt} s must divide save_dt_s = {save_dt} s")
    return k


def rk4_step(vector_field: Callable[[Array, Any, Any], Any], system: Any, y: Any, dt: float) -> Any:
    """One classical RK4 step of ``vector_field(t, y, system)`` (autonomous) of size ``dt`` [s]."""

    def f(state: Any) -> Any:
        return vector_field(0.0, state, system)

    def axpy(a: Any, x: Any, b: float) -> Any:
        return jax.tree.map(lambda u, v: u + b * v, a, x)

    k1 = f(y)
    k2 = f(axpy(y, k1, 0.5 * dt))
    k3 = f(axpy(y, k2, 0.5 * dt))
    k4 = f(axpy(y, k3, dt))
    return jax.tree.map(lambda u, a, b, c, d: u + (dt / 6.0) * (a + 2.0 * (b + c) + d), y, k1, k2, k3, k4)


def simulate_fixed(
    system: Any,
    y0: Any,
    *,
    t_end: float = 650.0,
    save_dt: float = 1.0,
    dt: float = 0.1,
    vector_field: Callable[[Array, Any, Any], Any] = ttb.vector_field,
    output_fn: Callable[[Any, Any], dict[str, Array]] = ttb.outputs,
) -> Trajectory:
    """Integrate from t = 0 to ``t_end`` [s] with RK4 at the constant step ``dt`` [s].

    One case (state leaves (n,), parameters scalar) or a batch with the case axis last (state
    leaves (n, B), parameter leaves (B,)). Returns a ``Trajectory`` whose channels are
    (n_save, ...) (the case axis last, as given), ``status`` (...) int32 (ok / nan / diverged)
    and ``num_steps`` the fixed step count; no step is ever rejected. Differentiable: reverse
    mode stores the state once per save interval and recomputes the steps in between.
    """
    per_save = steps_per_save(dt, save_dt)
    n_save = int(round(t_end / save_dt)) + 1

    @jax.checkpoint  # reverse mode keeps one state per save interval and recomputes its steps
    def advance(y: Any) -> Any:
        return jax.lax.scan(lambda s, _: (rk4_step(vector_field, system, s, dt), None), y, None, length=per_save)[0]

    def interval(y: Any, _: None) -> tuple[Any, dict[str, Array]]:
        y = advance(y)
        return y, output_fn(system, y)

    first = output_fn(system, y0)
    _, outs = jax.lax.scan(interval, y0, None, length=n_save - 1)
    channels = {k: jnp.concatenate([first[k][None], outs[k]]) for k in first}
    finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(v), axis=0) for v in channels.values()]), axis=0)
    speed_keys = [k for k in ("u1", "v1", "u2", "v2") if k in channels]
    speed = jnp.max(jnp.stack([jnp.max(jnp.abs(channels[k]), axis=0) for k in speed_keys]), axis=0)
    status = jnp.where(finite, jnp.where(speed > DIVERGENCE_SPEED, STATUS_DIVERGED, STATUS_OK), STATUS_NAN)
    steps = jnp.full(status.shape, per_save * (n_save - 1), dtype=jnp.int32)
    ts = jnp.linspace(0.0, t_end, n_save).astype(channels[next(iter(first))].dtype)
    return Trajectory(
        ts=ts, channels=channels, status=status.astype(jnp.int32), num_steps=steps,
        num_accepted_steps=steps, num_rejected_steps=jnp.zeros_like(steps),
    )  # fmt: skip


def cases_last(tree: Any) -> Any:
    """Move the leading case axis of every leaf to the end ((B, ...) -> (..., B))."""
    return jax.tree.map(lambda x: jnp.moveaxis(x, 0, -1), tree)


def cases_first(tree: Any) -> Any:
    """Inverse of ``cases_last``."""
    return jax.tree.map(lambda x: jnp.moveaxis(x, -1, 0), tree)


@partial(jax.jit, static_argnames=("options",))
def simulate_fixed_and_measure_batch(
    systems: Any, y0s: Any, window_start: Array | float, options: Any
) -> tuple[Trajectory, dict[str, Array]]:
    """Fixed-step counterpart of ``run.simulate_and_measure_batch``: the same inputs (pytrees
    with a leading case axis, ``options`` a static ``SimulationOptions`` with ``solver`` in
    ``FIXED_STEP_SOLVERS`` and the step in ``dt0``) and the same outputs (leading case axis:
    channels (B, n_save), metrics (B,)). Internally the batch runs with the case axis last.
    ``window_start`` [s] is a scalar or (B,).
    """
    if options.solver not in FIXED_STEP_SOLVERS:
        raise ValueError(f"simulation.solver: {options.solver!r} is not a fixed-step solver {FIXED_STEP_SOLVERS}")
    traj = simulate_fixed(
        cases_last(systems), cases_last(y0s), t_end=options.t_end, save_dt=options.save_dt, dt=options.dt0
    )
    channels = {k: v.T for k, v in traj.channels.items()}  # (B, n_save)
    ws = jnp.broadcast_to(jnp.asarray(window_start), traj.status.shape)
    metrics = jax.vmap(towing_metrics, in_axes=(None, 0, 0))(traj.ts, channels, ws)
    n = traj.status.shape[0]
    out = Trajectory(
        ts=jnp.broadcast_to(traj.ts, (n, traj.ts.shape[0])), channels=channels, status=traj.status,
        num_steps=traj.num_steps, num_accepted_steps=traj.num_accepted_steps,
        num_rejected_steps=traj.num_rejected_steps,
    )  # fmt: skip
    return out, metrics
