"""Nonlinear time simulation of the coupled towing system with diffrax.

One entry point, ``simulate``, for every system and solver: it integrates the system's vector
field (``f(t, y, args) -> dy/dt``, args = the parameter pytree) from an initial state, saves the
system's derived channels every ``save_dt`` seconds, and never raises on a failed integration:
the returned ``Trajectory.status`` says what happened, so one bad case cannot kill a batch.
Works under ``jit``, ``vmap`` (over parameters and initial states) and ``grad``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import diffrax
import equinox as eqx
import jax.numpy as jnp
from jax import Array

from towjax.systems import tug_towline_barge as ttb

STATUS_OK = 0
STATUS_MAX_STEPS = 1
STATUS_NAN = 2
STATUS_FAILED = 3
STATUS_DIVERGED = 4
STATUS_NAMES: dict[int, str] = {
    STATUS_OK: "ok",
    STATUS_MAX_STEPS: "max_steps",
    STATUS_NAN: "nan",
    STATUS_FAILED: "failed",
    STATUS_DIVERGED: "diverged",
}

SOLVERS: dict[str, Callable[[], diffrax.AbstractSolver]] = {
    "tsit5": diffrax.Tsit5,
    "dopri5": diffrax.Dopri5,
    "dopri8": diffrax.Dopri8,
    "bosh3": diffrax.Bosh3,
    "heun": diffrax.Heun,
    "ralston": diffrax.Ralston,
    "midpoint": diffrax.Midpoint,
    "euler": diffrax.Euler,
}

# Fixed-step solvers of ``analysis.fixed_step`` (hand-written lax.scan loops, fastest for sweeps):
# ``simulate`` hands them the step ``dt0``; ``adaptive``, tolerances and ``max_steps`` do not apply.
FIXED_STEP_SOLVERS: tuple[str, ...] = ("rk4",)

# A saved speed above this [m/s] marks the case "diverged" (no tow reaches it physically).
DIVERGENCE_SPEED = 50.0


class Trajectory(eqx.Module):
    """Result of ``simulate``.

    ``ts`` (n_save,) [s]; ``channels`` dict of (n_save,) arrays (SI, radians; see
    ``tug_towline_barge.outputs``); ``status`` () int32
    (``STATUS_NAMES``); ``num_steps``, ``num_accepted_steps``, ``num_rejected_steps`` () solver
    statistics. With a leading batch axis on every leaf when vmapped.
    """

    ts: Array
    channels: dict[str, Array]
    status: Array
    num_steps: Array
    num_accepted_steps: Array
    num_rejected_steps: Array


def simulate(
    system: Any,
    y0: Any,
    *,
    t_end: float = 650.0,
    save_dt: float = 1.0,
    solver: str = "tsit5",
    adaptive: bool = True,
    dt0: float = 0.05,
    rtol: float = 1e-6,
    atol: float = 1e-6,
    max_steps: int = 100_000,
    adjoint: diffrax.AbstractAdjoint | None = None,
    vector_field: Callable[[Array, Any, Any], Any] = ttb.vector_field,
    output_fn: Callable[[Any, Any], dict[str, Array]] = ttb.outputs,
) -> Trajectory:
    """Integrate ``vector_field`` from ``y0`` at t = 0 to ``t_end`` [s].

    ``solver`` one of ``SOLVERS`` (diffrax) or ``FIXED_STEP_SOLVERS`` (``fixed_step.simulate_fixed``
    at the constant step ``dt0``, which must divide ``save_dt``); ``adaptive`` uses a PID step controller with ``rtol``,
    ``atol`` (else a constant step ``dt0`` [s]); ``max_steps`` bounds the work per case;
    ``adjoint`` defaults to diffrax's recursive checkpointing (memory-bounded reverse mode).
    Saves ``output_fn(system, y)`` at t = 0, save_dt, ..., t_end (``t_end`` a multiple of
    ``save_dt``). All keyword arguments are static (they fix shapes and code paths).
    """
    if solver in FIXED_STEP_SOLVERS:
        from towjax.analysis.fixed_step import simulate_fixed

        return simulate_fixed(
            system, y0, t_end=t_end, save_dt=save_dt, dt=dt0, vector_field=vector_field, output_fn=output_fn
        )
    if solver not in SOLVERS:
        choices = sorted(SOLVERS) + list(FIXED_STEP_SOLVERS)
        raise ValueError(f"simulation.solver: unknown solver {solver!r}; choose one of {choices}")
    n_save = int(round(t_end / save_dt)) + 1
    ts = jnp.linspace(0.0, t_end, n_save)
    controller: diffrax.AbstractStepSizeController
    if adaptive:
        controller = diffrax.PIDController(rtol=rtol, atol=atol, dtmax=save_dt)
    else:
        controller = diffrax.ConstantStepSize()
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(vector_field),
        SOLVERS[solver](),
        t0=0.0,
        t1=t_end,
        dt0=dt0,
        y0=y0,
        args=system,
        saveat=diffrax.SaveAt(ts=ts, fn=lambda t, y, args: output_fn(args, y)),
        stepsize_controller=controller,
        max_steps=max_steps,
        adjoint=adjoint if adjoint is not None else diffrax.RecursiveCheckpointAdjoint(),
        throw=False,
    )
    channels: dict[str, Array] = sol.ys
    finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(v)) for v in channels.values()]))
    speed_keys = [k for k in ("u1", "v1", "u2", "v2") if k in channels]
    speed = jnp.max(jnp.abs(jnp.stack([channels[k] for k in speed_keys]))) if speed_keys else jnp.zeros(())
    ok = sol.result == diffrax.RESULTS.successful
    status = jnp.where(
        ok,
        jnp.where(finite, jnp.where(speed > DIVERGENCE_SPEED, STATUS_DIVERGED, STATUS_OK), STATUS_NAN),
        jnp.where(sol.result == diffrax.RESULTS.max_steps_reached, STATUS_MAX_STEPS, STATUS_FAILED),
    ).astype(jnp.int32)
    stats = sol.stats
    return Trajectory(
        ts=ts,
        channels=channels,
        status=status,
        num_steps=stats["num_steps"],
        num_accepted_steps=stats["num_accepted_steps"],
        num_rejected_steps=stats["num_rejected_steps"],
    )
