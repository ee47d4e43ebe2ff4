"""Nonlinear time simulation of any system (``towjax.core.System``) with diffrax or fixed steps.

One entry point, ``simulate``, for every system and solver: it integrates the system's vector
field (``system.vector_field(t, y)``; diffrax's ``f(t, y, args)`` with ``args`` the system) from
an initial state at t = 0, saves the system's channels (``system.outputs(t, y)``) every
``save_dt`` seconds, and never raises on a failed integration: ``Trajectory.status`` says what
happened (``classify``), so one bad case cannot kill a batch. Works under ``jit``, ``vmap`` (over
parameters and initial states) and ``grad``.

Solvers: a diffrax solver object (``diffrax.Tsit5()``, the implicit ``diffrax.Kvaerno5()`` for
stiff systems, ...) or its name in ``SOLVERS``, or the fixed-step classical RK4 (``FixedRK4()``
or ``"rk4"``, ``towjax.analysis.fixed_step``), the fastest for sweeps.

Digital controllers: a system with a ``sample_period`` T_s has ``discrete_update`` applied at
t_k = k T_s (k = 0, 1, ...), and the continuous field is integrated between sample instants, so
a zero-order hold changes exactly at the sample instants. Saved values are right-continuous: the
output at a sample instant is taken after its update. ``save_dt`` and T_s must be integer
multiples of one another (the fixed step must also divide T_s).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import diffrax
import jax
import jax.numpy as jnp
from jax import Array

from towjax.analysis.common import FIXED_STEP_SOLVERS as FIXED_STEP_SOLVERS  # noqa: F401  (re-exported: the names of a run)
from towjax.analysis.common import MEASURED_STATUS_NAMES as MEASURED_STATUS_NAMES
from towjax.analysis.common import MEASURED_STATUSES as MEASURED_STATUSES
from towjax.analysis.common import SOLVERS as SOLVERS
from towjax.analysis.common import STATUS_DIVERGED as STATUS_DIVERGED
from towjax.analysis.common import STATUS_FAILED as STATUS_FAILED
from towjax.analysis.common import STATUS_MAX_STEPS as STATUS_MAX_STEPS
from towjax.analysis.common import STATUS_NAMES as STATUS_NAMES
from towjax.analysis.common import STATUS_NAN as STATUS_NAN
from towjax.analysis.common import STATUS_OK as STATUS_OK
from towjax.analysis.common import STATUS_OUT_OF_RANGE as STATUS_OUT_OF_RANGE
from towjax.analysis.common import FixedRK4 as FixedRK4
from towjax.analysis.common import Trajectory as Trajectory
from towjax.analysis.common import classify as classify
from towjax.analysis.common import diffrax_solver as diffrax_solver
from towjax.analysis.common import is_fixed_step as is_fixed_step
from towjax.analysis.common import measured as measured
from towjax.analysis.common import precomputed as precomputed
from towjax.analysis.common import sampling as sampling
from towjax.analysis.common import select_tree as select_tree
from towjax.analysis.common import solver_choices as solver_choices


def simulate(
    system: Any,
    y0: Any,
    *,
    t_end: float = 650.0,
    save_dt: float = 1.0,
    solver: str | diffrax.AbstractSolver | FixedRK4 = "tsit5",
    adaptive: bool = True,
    dt0: float = 0.05,
    rtol: float = 1e-6,
    atol: float = 1e-6,
    max_steps: int = 100_000,
    adjoint: diffrax.AbstractAdjoint | None = None,
    vector_field: Callable[[Array, Any, Any], Any] | None = None,
    output_fn: Callable[[Any, Any], dict[str, Array]] | None = None,
) -> Trajectory:
    """Integrate ``system`` from ``y0`` at t = 0 to ``t_end`` [s].

    ``solver`` a diffrax solver (object or name of ``SOLVERS``) or the fixed-step RK4
    (``FixedRK4()`` / ``"rk4"``: ``fixed_step.simulate_fixed`` at the constant step ``dt0``, which
    must divide ``save_dt``); ``adaptive`` uses a PID step controller with ``rtol``, ``atol``
    (else a constant step ``dt0`` [s]); ``max_steps`` bounds the solver steps (per sample
    interval for a sampled system); ``adjoint`` defaults to diffrax's recursive checkpointing
    (memory-bounded reverse mode). Saves the channels at t = 0, save_dt, ..., t_end (``t_end`` a
    multiple of ``save_dt``). ``vector_field(t, y, system)`` and ``output_fn(system, y)``
    override the system's own (for reference formulations and invariants in tests). All keyword
    arguments are static (they fix shapes and code paths).
    """
    if is_fixed_step(solver):
        from towjax.analysis.fixed_step import simulate_fixed

        return simulate_fixed(
            system, y0, t_end=t_end, save_dt=save_dt, dt=dt0, vector_field=vector_field, output_fn=output_fn
        )
    system = precomputed(system)  # leaf-only tables once per run, not in every right-hand side
    solver_obj = diffrax_solver(solver)
    field = vector_field if vector_field is not None else (lambda t, y, args: args.vector_field(t, y))
    out = (lambda t, y, args: output_fn(args, y)) if output_fn is not None else (lambda t, y, args: args.outputs(t, y))
    n_save = int(round(t_end / save_dt)) + 1
    ts = jnp.linspace(0.0, t_end, n_save)
    controller: diffrax.AbstractStepSizeController
    if adaptive:
        controller = diffrax.PIDController(rtol=rtol, atol=atol, dtmax=save_dt)
    else:
        controller = diffrax.ConstantStepSize()
    adjoint = adjoint if adjoint is not None else diffrax.RecursiveCheckpointAdjoint()
    term = diffrax.ODETerm(field)
    plan = sampling(system, save_dt)
    if plan is None:
        sol = diffrax.diffeqsolve(
            term, solver_obj, t0=0.0, t1=t_end, dt0=dt0, y0=y0, args=system,
            saveat=diffrax.SaveAt(ts=ts, fn=out), stepsize_controller=controller, max_steps=max_steps,
            adjoint=adjoint, throw=False,
        )  # fmt: skip
        channels: dict[str, Array] = sol.ys
        stats = sol.stats
        return Trajectory(
            ts=ts, channels=channels, status=classify(system, channels, sol.result),
            num_steps=stats["num_steps"], num_accepted_steps=stats["num_accepted_steps"],
            num_rejected_steps=stats["num_rejected_steps"],
        )  # fmt: skip

    # sampled system: one diffeqsolve per sub-interval of length h, updates at sample instants
    h, per_save, per_sample = plan
    zero = jnp.zeros((), dtype=jnp.int32)

    def piece(carry: Any, k: Array) -> tuple[Any, None]:
        y, result, steps, accepted, rejected = carry
        t0 = k * h
        sol = diffrax.diffeqsolve(
            term, solver_obj, t0=t0, t1=t0 + h, dt0=jnp.minimum(dt0, h), y0=y, args=system,
            saveat=diffrax.SaveAt(t1=True), stepsize_controller=controller, max_steps=max_steps,
            adjoint=adjoint, throw=False,
        )  # fmt: skip
        y = jax.tree.map(lambda x: x[-1], sol.ys)
        t1 = (k + 1) * h
        y = select_tree((k + 1) % per_sample == 0, system.discrete_update(t1, y), y)
        code = jnp.where(
            sol.result == diffrax.RESULTS.successful,
            STATUS_OK,
            jnp.where(sol.result == diffrax.RESULTS.max_steps_reached, STATUS_MAX_STEPS, STATUS_FAILED),
        )
        result = jnp.where(result == STATUS_OK, code, result).astype(jnp.int32)  # the first failure
        return (y, result, steps + sol.stats["num_steps"], accepted + sol.stats["num_accepted_steps"],
                rejected + sol.stats["num_rejected_steps"]), None  # fmt: skip

    def interval(carry: Any, i: Array) -> tuple[Any, dict[str, Array]]:
        carry, _ = jax.lax.scan(piece, carry, i * per_save + jnp.arange(per_save))
        return carry, out((i + 1) * per_save * h, carry[0], system)

    y_start = system.discrete_update(jnp.zeros(()), y0)
    first = out(jnp.zeros(()), y_start, system)
    carry0 = (y_start, zero, zero, zero, zero)
    (_, result, steps, accepted, rejected), outs = jax.lax.scan(interval, carry0, jnp.arange(n_save - 1))
    channels = {k: jnp.concatenate([first[k][None], outs[k]]) for k in first}
    status = jnp.where(result == STATUS_OK, classify(system, channels, None), result).astype(jnp.int32)
    return Trajectory(ts=ts, channels=channels, status=status, num_steps=steps, num_accepted_steps=accepted,
                      num_rejected_steps=rejected)  # fmt: skip
