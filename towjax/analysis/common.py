"""What every integrator of towjax shares: status codes, the solver table, ``Trajectory``, and the
helpers of a run (status classification, sampling, precomputed tables, branch selection).

``towjax.analysis.simulate`` (diffrax) and ``towjax.analysis.fixed_step`` (RK4) both build on this
module, so neither imports the other at module level; ``simulate`` re-exports every name here.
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
