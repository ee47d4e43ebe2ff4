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

from collections.abc import Callable, Mapping
from typing import Any

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
from jax import Array

STATUS_OK = 0
STATUS_MAX_STEPS = 1
STATUS_NAN = 2
STATUS_FAILED = 3
STATUS_DIVERGED = 4
STATUS_OUT_OF_RANGE = 5  # finite and not diverged, but beyond the system's working range: metrics kept
STATUS_NAMES: dict[int, str] = {
    STATUS_OK: "ok",
    STATUS_MAX_STEPS: "max_steps",
    STATUS_NAN: "nan",
    STATUS_FAILED: "failed",
    STATUS_DIVERGED: "diverged",
    STATUS_OUT_OF_RANGE: "out_of_range",
}
# the statuses of a run whose metrics (and tuning objective) are computed; the others carry NaN
MEASURED_STATUSES: tuple[int, ...] = (STATUS_OK, STATUS_OUT_OF_RANGE)
MEASURED_STATUS_NAMES: tuple[str, ...] = tuple(STATUS_NAMES[c] for c in MEASURED_STATUSES)


def measured(status: Any) -> Any:
    """True where a status code (array) is one of ``MEASURED_STATUSES``: the run is finite, not
    diverged, and its metrics are computed (``ok``, or ``out_of_range``: flagged, but kept)."""
    return (status == STATUS_OK) | (status == STATUS_OUT_OF_RANGE)


SOLVERS: dict[str, Callable[[], diffrax.AbstractSolver]] = {
    "tsit5": diffrax.Tsit5,
    "dopri5": diffrax.Dopri5,
    "dopri8": diffrax.Dopri8,
    "bosh3": diffrax.Bosh3,
    "heun": diffrax.Heun,
    "ralston": diffrax.Ralston,
    "midpoint": diffrax.Midpoint,
    "euler": diffrax.Euler,
    "kvaerno3": diffrax.Kvaerno3,  # implicit (stiff systems); need adaptive steps or a small dt0
    "kvaerno4": diffrax.Kvaerno4,
    "kvaerno5": diffrax.Kvaerno5,
}


class FixedRK4(eqx.Module):
    """The fixed-step classical RK4 of ``towjax.analysis.fixed_step`` as a solver of ``simulate``
    (constant step ``dt0``, which must divide ``save_dt``; no tolerances, no step rejection)."""


# names of the fixed-step solvers (``simulate`` hands them the step ``dt0``)
FIXED_STEP_SOLVERS: tuple[str, ...] = ("rk4",)


def is_fixed_step(solver: Any) -> bool:
    """True for ``FixedRK4()`` or a name in ``FIXED_STEP_SOLVERS``."""
    return isinstance(solver, FixedRK4) or (isinstance(solver, str) and solver in FIXED_STEP_SOLVERS)


def solver_choices() -> list[str]:
    """Every solver name ``simulate`` accepts."""
    return sorted(SOLVERS) + list(FIXED_STEP_SOLVERS)


def diffrax_solver(solver: str | diffrax.AbstractSolver) -> diffrax.AbstractSolver:
    """The diffrax solver object of ``solver`` (a name of ``SOLVERS`` or an object, returned as is)."""
    if isinstance(solver, diffrax.AbstractSolver):
        return solver
    if solver not in SOLVERS:
        raise ValueError(f"simulation.solver: unknown solver {solver!r}; choose one of {solver_choices()}")
    return SOLVERS[solver]()


class Trajectory(eqx.Module):
    """Result of ``simulate``.

    ``ts`` (n_save,) [s]; ``channels`` dict of (n_save,) arrays (SI, radians; the system's
    ``channels`` table); ``status`` () int32 (``STATUS_NAMES``); ``num_steps``,
    ``num_accepted_steps``, ``num_rejected_steps`` () solver statistics. With a leading batch
    axis on every leaf when vmapped.
    """

    ts: Array
    channels: dict[str, Array]
    status: Array
    num_steps: Array
    num_accepted_steps: Array
    num_rejected_steps: Array


def classify(system: Any, channels: Mapping[str, Array], solver_result: Any = None) -> Array:
    """The status code of a saved run (channels (n_save, ...)): the solver's failure first
    (``max_steps`` or ``failed``), then ``nan`` if any saved value is not finite, then
    ``diverged`` by the system's own test (``system.diverged``), then ``out_of_range`` by its
    working-range test (``system.out_of_range``, where it has one), else ``ok``. ``solver_result``
    a ``diffrax.RESULTS`` value, or None for the fixed-step path (which cannot fail)."""
    finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(v), axis=0) for v in channels.values()]), axis=0)
    diverged = system.diverged(channels)
    test = getattr(system, "out_of_range", None)
    outside = jnp.zeros_like(diverged) if test is None else test(channels)
    kept = jnp.where(outside, STATUS_OUT_OF_RANGE, STATUS_OK)
    status = jnp.where(finite, jnp.where(diverged, STATUS_DIVERGED, kept), STATUS_NAN)
    if solver_result is not None:
        ok = solver_result == diffrax.RESULTS.successful
        failed = jnp.where(solver_result == diffrax.RESULTS.max_steps_reached, STATUS_MAX_STEPS, STATUS_FAILED)
        status = jnp.where(ok, status, failed)
    return status.astype(jnp.int32)


def sampling(system: Any, save_dt: float) -> tuple[float, int, int] | None:
    """(h, sub-intervals per save, sub-intervals per sample) of a system with a sample period, or
    None: the run advances in sub-intervals h = min(save_dt, T_s), one of which divides the other."""
    period = system.sample_period
    if period is None:
        return None
    period = float(period)
    if period <= 0:
        raise ValueError(f"sample_period: must be > 0, got {period}")
    small, large = sorted((period, save_dt))
    k = round(large / small)
    if k < 1 or abs(k * small - large) > 1e-9 * large:
        raise ValueError(
            f"simulation.save_dt_s: {save_dt} s and the sample period {period} s must be multiples of one another"
        )
    return (small, k, 1) if period <= save_dt else (small, 1, k)


def precomputed(system: Any) -> Any:
    """``system.precomputed()`` where the system has it (``core.System``), else the system: what
    the engine runs, at the start of a run, inside the traced program."""
    hook = getattr(system, "precomputed", None)
    return system if hook is None else hook()


def select_tree(pred: Array, a: Any, b: Any) -> Any:
    """``a`` where ``pred`` else ``b``, leaf by leaf (``pred`` a scalar or broadcastable)."""
    return jax.tree.map(lambda x, y: jnp.where(pred, x, y), a, b)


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
