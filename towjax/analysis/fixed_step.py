"""Fixed-step RK4: a hand-written ``lax.scan`` loop, for one case or a batch with the case axis last.

For parameter sweeps this is towjax's fastest path (``benchmarks/suite.py`` measures it against
diffrax): every case takes the same steps, so a batch never waits for its slowest case, and
the whole batch runs as one array program. A system that declares ``broadcasts = True`` (the
tug-towline-barge system: ``tug_towline_barge.accelerations`` is written for broadcasting) runs
on states of shape (n, B) with parameter leaves of shape (B,) directly, without ``vmap``: every
node operation then reads B contiguous numbers (SIMD over cases), and XLA fuses the unrolled
recurrences of one right-hand side into a few loops. Other systems are vmapped over the case axis.

Time is carried: step i of the run evaluates the field at t = i dt (+ the RK4 stage offsets)
and the channels are saved with their t. A system with a ``sample_period`` T_s (a multiple of
``dt``) has ``discrete_update`` applied after every step that ends on a sample instant (and at
t = 0), as in ``simulate``.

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

from towjax.analysis.common import FIXED_STEP_SOLVERS, Trajectory, classify, precomputed, select_tree


def steps_per_save(dt: float, save_dt: float) -> int:
    """Number of ``dt`` steps per save interval; ``dt`` [s] must divide ``save_dt`` [s]."""
    k = int(round(save_dt / dt))
    if k < 1 or abs(k * dt - save_dt) > 1e-9 * save_dt:
        raise ValueError(f"simulation.dt0_s: the fixed step {dt} s must divide save_dt_s = {save_dt} s")
    return k


def steps_per_sample(dt: float, period: float) -> int:
    """Number of ``dt`` steps per sample period ``period`` [s] (which ``dt`` must divide)."""
    k = int(round(period / dt))
    if k < 1 or abs(k * dt - period) > 1e-9 * period:
        raise ValueError(f"simulation.dt0_s: the fixed step {dt} s must divide the sample period {period} s")
    return k


def rk4_step(vector_field: Callable[[Array, Any, Any], Any], system: Any, t: Array | float, y: Any, dt: float) -> Any:
    """One classical RK4 step of ``vector_field(t, y, system)`` from time ``t`` [s], size ``dt`` [s].

    The four stages run as a ``lax.scan`` over their nodes c = (0, 1/2, 1/2, 1) and weights
    b = (1, 2, 2, 1) / 6, so the right-hand side is traced and compiled once per step, not four
    times (issue 32: the program of a sweep's group, and its compile time, shrink by about the
    three copies): stage i evaluates k_i = f(t + c_i dt, y + c_i dt k_(i-1)) and the step
    accumulates y_(n+1) = y_n + dt sum b_i k_i. The same method as the textbook's unrolled form;
    the sum's order differs, so results agree with it to round-off."""

    def stage(carry: tuple[Any, Any], cw: tuple[Array, Array]) -> tuple[tuple[Any, Any], None]:
        k, acc = carry
        c, w = cw
        k = vector_field(t + c * dt, jax.tree.map(lambda u, v: u + (c * dt) * v, y, k), system)
        return (k, jax.tree.map(lambda a, v: a + w * v, acc, k)), None

    zero = jax.tree.map(jnp.zeros_like, y)
    nodes = jnp.array([0.0, 0.5, 0.5, 1.0])
    weights = jnp.array([1.0, 2.0, 2.0, 1.0]) * (dt / 6.0)
    (_, acc), _ = jax.lax.scan(stage, (zero, zero), (nodes, weights))
    return jax.tree.map(lambda u, a: u + a, y, acc)


def staggered_line_step(
    field: Callable[[Array, Any], Any],
    with_node_rates: Callable[[Any, Array, Array], Any],
    ends: Callable[[Any], Any],
    line: Any,
    nodes: tuple[Array, Array, Array],
    t: Array | float,
    y: Any,
    h: Array | float,
    *,
    rho_inf: float = 0.5,
    newton_iterations: int = 2,
    current_velocity: Any = 0.0,
) -> tuple[Any, Array, Array, Array]:
    """One step of size ``h`` [s] of a system of bodies on an elastic line, the line implicit
    (``physics.towline_implicit.implicit_line_step``: generalised-alpha with a block-tridiagonal
    Newton solve) and the bodies explicit (RK4), staggered (issue 31):

    1. predictor: the bodies by RK4 over the step with the line's interior nodes coasting at
       their velocity v_n (so that a stiff end element does not see the bodies' motion as stretch);
    2. the line by one generalised-alpha step, its ends prescribed at ``ends`` of y_n and of the
       predicted bodies (interpolated to t_{n+1-alpha_f} as the method does);
    3. corrector: the bodies again by RK4 from y_n, the nodes moving linearly from (x_n, v_n) to
       the line step's (x_{n+1}, v_{n+1}), so the tow points feel the line's new state.

    ``field(t, y)`` is the coupled system's dy/dt (``y`` without the line's algorithmic
    acceleration); ``with_node_rates(rates, x_dot, v_dot)`` returns ``rates`` with the interior
    nodes' rates replaced; ``ends(y)`` the ``towline_implicit.EndStates`` of a state; ``nodes``
    (x_n, v_n, a_n) (N - 1, 3) at the step's start. Returns (the corrected state, whose node
    entries are to be replaced, x_{n+1}, v_{n+1}, a_{n+1}). 8 evaluations of ``field`` and one
    implicit line step per step."""
    from towjax.physics.towline_implicit import implicit_line_step

    x, v, a = nodes
    zero = jnp.zeros_like(x)

    def rates(x_dot: Array, v_dot: Array) -> Callable[[Array, Any, Any], Any]:
        return lambda s, u, _: with_node_rates(field(s, u), x_dot, v_dot)

    predicted = rk4_step(rates(v, zero), None, t, y, h)
    x1, v1, a1 = implicit_line_step(line, x, v, a, ends(y), ends(predicted), h, current_velocity=current_velocity,
                                    rho_inf=rho_inf, newton_iterations=newton_iterations)  # fmt: skip
    corrected = rk4_step(rates((x1 - x) / h, (v1 - v) / h), None, t, y, h)
    return corrected, x1, v1, a1


def _system_field(t: Array, y: Any, system: Any) -> Any:
    return system.vector_field(t, y)


def simulate_fixed(
    system: Any,
    y0: Any,
    *,
    t_end: float = 650.0,
    save_dt: float = 1.0,
    dt: float = 0.1,
    vector_field: Callable[[Array, Any, Any], Any] | None = None,
    output_fn: Callable[[Any, Any], dict[str, Array]] | None = None,
) -> Trajectory:
    """Integrate from t = 0 to ``t_end`` [s] with RK4 at the constant step ``dt`` [s].

    One case (state leaves (n,), parameters scalar) or, for a system with ``broadcasts``, a
    batch with the case axis last (state leaves (n, B), parameter leaves (B,)). Returns a
    ``Trajectory`` whose channels are (n_save, ...) (the case axis last, as given), ``status``
    (...) int32 (ok / nan / diverged, ``simulate.classify``) and ``num_steps`` the fixed step
    count; no step is ever rejected. ``vector_field(t, y, system)`` and ``output_fn(system, y)``
    override the system's own. A system whose ``fixed_step_method`` is not None takes its own
    steps (``core.system``) instead of RK4 (unless ``vector_field`` is given). Differentiable:
    reverse mode stores the state once per save interval and recomputes the steps in between.
    """
    system = precomputed(system)  # leaf-only tables once per run, not in every right-hand side
    field = vector_field if vector_field is not None else _system_field
    out = (lambda t, y: output_fn(system, y)) if output_fn is not None else system.outputs
    per_save = steps_per_save(dt, save_dt)
    n_save = int(round(t_end / save_dt)) + 1
    period = system.sample_period
    per_sample = None if period is None else steps_per_sample(dt, float(period))

    own_step = getattr(system, "fixed_step_method", None) if vector_field is None else None

    def step(y: Any, i: Array) -> tuple[Any, None]:
        t = i * dt
        y = rk4_step(field, system, t, y, dt) if own_step is None else own_step(t, y, dt)
        if per_sample is not None:
            y = select_tree((i + 1) % per_sample == 0, system.discrete_update(t + dt, y), y)
        return y, None

    @jax.checkpoint  # reverse mode keeps one state per save interval and recomputes its steps
    def advance(y: Any, k: Array) -> Any:
        return jax.lax.scan(step, y, k * per_save + jnp.arange(per_save))[0]

    def interval(y: Any, k: Array) -> tuple[Any, dict[str, Array]]:
        y = advance(y, k)
        return y, out((k + 1) * save_dt, y)

    if per_sample is not None:
        y0 = system.discrete_update(jnp.zeros(()), y0)
    first = out(jnp.zeros(()), y0)
    _, outs = jax.lax.scan(interval, y0, jnp.arange(n_save - 1))
    channels = {k: jnp.concatenate([first[k][None], outs[k]]) for k in first}
    status = classify(system, channels)
    steps = jnp.full(status.shape, per_save * (n_save - 1), dtype=jnp.int32)
    ts = jnp.linspace(0.0, t_end, n_save).astype(channels[next(iter(first))].dtype)
    return Trajectory(
        ts=ts, channels=channels, status=status, num_steps=steps,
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
    channels (B, n_save), metrics (B,), the system's ``metrics``). A system with ``broadcasts``
    runs with the case axis last; others are vmapped. ``window_start`` [s] is a scalar or (B,).
    """
    if options.solver not in FIXED_STEP_SOLVERS:
        raise ValueError(f"simulation.solver: {options.solver!r} is not a fixed-step solver {FIXED_STEP_SOLVERS}")
    kw = dict(t_end=options.t_end, save_dt=options.save_dt, dt=options.dt0)
    if systems.broadcasts:  # a class attribute, or a property of the instance (its structure)
        traj = simulate_fixed(cases_last(systems), cases_last(y0s), **kw)
        channels = {k: v.T for k, v in traj.channels.items()}  # (B, n_save)
        n = traj.status.shape[0]
        traj = Trajectory(
            ts=jnp.broadcast_to(traj.ts, (n, traj.ts.shape[0])), channels=channels, status=traj.status,
            num_steps=traj.num_steps, num_accepted_steps=traj.num_accepted_steps,
            num_rejected_steps=traj.num_rejected_steps,
        )  # fmt: skip
    else:
        traj = jax.vmap(lambda s, y: simulate_fixed(s, y, **kw))(systems, y0s)
    ws = jnp.broadcast_to(jnp.asarray(window_start), traj.status.shape)
    metrics = jax.vmap(lambda s, t, ch, w: s.metrics(t, ch, w))(systems, traj.ts, traj.channels, ws)
    return traj, metrics
