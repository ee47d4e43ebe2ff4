"""JAX paths and measuring tools of the benchmark suite (``benchmarks/suite.py``).

- ``rk4_batch``: the sweep engine's fixed-step path (``towjax.analysis.fixed_step``, RK4 in a
  ``lax.scan`` with the case axis last), the alternative to diffrax's adaptive Tsit5 for sweeps;
- ``simulate_rk4`` / ``rk4_batch_chunked``: the same RK4 written per case and vmapped (case axis
  first), over towjax's vector field or the pre-issue-6 one (``legacy_rhs``): the "before" rows.
- ``cast_tree``: a parameter pytree or state with its floating leaves as float32/float64. towjax
  turns on ``jax_enable_x64``; float32 runs are traced inside ``jax.enable_x64(False)`` so that
  every default-dtype constant inside towjax is float32 too (casting the leaves alone fails:
  towjax builds some arrays with the default dtype, which is float64 under x64).
- ``count_ops``: the arithmetic of a function, counted on its jaxpr after common-subexpression
  elimination, by class (add/mul, div, sqrt, each transcendental, compare/select).
- ``machine_rates``: this machine's rate for each class, from tight jitted loops over arrays.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import legacy_rhs
import numpy as np

from towjax.analysis import fixed_step
from towjax.analysis.fixed_step import simulate_fixed_and_measure_batch
from towjax.systems import tug_towline_barge as ttb
from towjax.systems.tug_towline_barge.metrics import towing_metrics
from towjax.systems.tug_towline_barge.scenario import SimulationOptions


def cast_tree(tree: Any, dtype) -> Any:
    """``tree`` with every floating leaf converted to a NumPy array of ``dtype``."""

    def cast(x):
        if hasattr(x, "dtype") and np.issubdtype(np.asarray(x).dtype, np.floating):
            return np.asarray(x, dtype=dtype)
        return x

    return jax.tree.map(cast, tree)


def stack_trees(trees: list) -> Any:
    """Stack pytrees of the same structure along a new leading batch axis (NumPy)."""
    return jax.tree.map(lambda *x: np.stack([np.asarray(a) for a in x]), *trees)


def rk4_step(system: Any, y: Any, dt: float, legacy: bool = False) -> Any:
    """One RK4 step (``towjax.analysis.fixed_step.rk4_step``) of ``ttb.vector_field``, or of
    ``legacy_rhs.vector_field`` with ``legacy``; dt [s] a Python float (dtype of y kept)."""
    return fixed_step.rk4_step(legacy_rhs.vector_field if legacy else ttb.vector_field, system, 0.0, y, dt)


def simulate_rk4(
    system: Any,
    y0: Any,
    *,
    t_end: float,
    dt: float,
    save_dt: float = 1.0,
    unroll: int = 1,
    save_states: bool = False,
    legacy: bool = False,
) -> tuple[dict, Any]:
    """Fixed-step RK4 from t = 0 to ``t_end`` [s]; channels (n_save,) as ``simulate`` saves them.

    Returns (channels, states) where states are the full states at the saved times if
    ``save_states`` (else None).
    """
    per_save = int(round(save_dt / dt))
    if abs(per_save * dt - save_dt) > 1e-9 * save_dt:
        raise ValueError(f"dt = {dt} must divide save_dt = {save_dt}")
    n_save = int(round(t_end / save_dt)) + 1

    def interval(y, _):
        y = jax.lax.scan(lambda s, _: (rk4_step(system, s, dt, legacy), None), y, None, length=per_save, unroll=unroll)[
            0
        ]
        return y, (ttb.outputs(system, y), y if save_states else None)

    first = ttb.outputs(system, y0)
    _, (outs, states) = jax.lax.scan(interval, y0, None, length=n_save - 1)
    channels = {k: jnp.concatenate([first[k][None], outs[k]]) for k in first}
    if save_states:
        states = jax.tree.map(lambda a, b: jnp.concatenate([a[None], b]), y0, states)
    return channels, states


ENGINE_CHUNK = 1000  # cases per call of the sweep engine's fixed-step program (sweeps/random_10000.toml)


@partial(jax.jit, static_argnames=("t_end", "dt", "save_dt"))
def rk4_batch(systems: Any, y0s: Any, window_start: float, *, t_end: float, dt: float, save_dt: float = 1.0
              ) -> tuple[dict, dict]:  # fmt: skip
    """The sweep engine's fixed-step path: ``towjax.analysis.fixed_step.simulate_fixed_and_measure_batch``
    (RK4 ``lax.scan`` over the batch with the case axis last), as ``towjax sweep`` runs it with
    ``solver = "rk4"``; a batch over ``ENGINE_CHUNK`` cases runs as a ``lax.map`` over chunks of
    that many (the engine's chunks). Returns (channels (B, n_save), metrics (B,))."""
    opts = SimulationOptions(t_end=t_end, save_dt=save_dt, solver="rk4", adaptive=False, dt0=dt)
    B = int(jax.tree.leaves(y0s)[0].shape[0])

    def run(sy):
        traj, metrics = simulate_fixed_and_measure_batch(sy[0], sy[1], window_start, opts)
        return traj.channels, metrics

    if B > ENGINE_CHUNK and B % ENGINE_CHUNK == 0:
        split = jax.tree.map(lambda x: x.reshape((B // ENGINE_CHUNK, ENGINE_CHUNK) + x.shape[1:]), (systems, y0s))
        out = jax.lax.map(run, split)
        return jax.tree.map(lambda x: x.reshape((B,) + x.shape[2:]), out)
    return run((systems, y0s))


@partial(jax.jit, static_argnames=("t_end", "dt", "chunk", "save_dt", "legacy"))
def rk4_batch_chunked(systems: Any, y0s: Any, window_start: float, *, t_end: float, dt: float, chunk: int,
                      save_dt: float = 1.0, legacy: bool = False) -> tuple[dict, dict]:  # fmt: skip
    """``simulate_rk4`` + towing metrics, vmapped (case axis first) within chunks of ``chunk``
    cases, a sequential ``lax.map`` over the chunks: the fastest JAX path before issue 6's engine
    changes. ``legacy`` uses the right-hand side of that time (``legacy_rhs.vector_field``)."""
    n_save = int(round(t_end / save_dt)) + 1

    def one(sy):
        system, y0 = sy
        ch, _ = simulate_rk4(system, y0, t_end=t_end, dt=dt, save_dt=save_dt, legacy=legacy)
        ts = jnp.linspace(0.0, t_end, n_save).astype(ch["psi2"].dtype)
        return ch, towing_metrics(ts, ch, window_start)

    return jax.lax.map(one, (systems, y0s), batch_size=chunk)


def flat_vector_field(system: Any) -> Callable[[jax.Array], jax.Array]:
    """y -> dy/dt on the flattened state [q, q_dot, delta] (for Jacobians)."""
    n = ttb.n_coordinates(system)

    def f(y):
        s = ttb.TowState(q=y[:n], q_dot=y[n : 2 * n], rudder_angle=y[2 * n])
        d = ttb.vector_field(0.0, s, system)
        return jnp.concatenate([d.q, d.q_dot, d.rudder_angle[None]])

    return f


def flatten_state(state: Any) -> np.ndarray:
    return np.concatenate([np.asarray(state.q), np.asarray(state.q_dot), np.asarray(state.rudder_angle)[None]])


def rk4_stability_limit(eigenvalues: np.ndarray) -> float:
    """Largest dt [s] with every lambda dt inside classical RK4's stability region.

    |1 + z + z^2/2 + z^3/6 + z^4/24| <= 1, found by bisection along each eigenvalue's ray.
    """

    def stable(z):
        return abs(1 + z + z * z / 2 + z**3 / 6 + z**4 / 24) <= 1.0 + 1e-12

    limit = math.inf
    for lam in eigenvalues:
        if abs(lam) < 1e-9 or (lam.real > 0 and abs(lam.imag) < 1e-9):
            continue  # the slow (physically unstable) modes of the slewing barge are not step limits
        if lam.real > 0:
            continue
        lo, hi = 0.0, 10.0 / abs(lam)
        if stable(hi * lam):
            continue
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if stable(mid * lam) else (lo, mid)
        limit = min(limit, lo)
    return limit


# ------------------------------------------------------------------------------------------
# Operation counts
# ------------------------------------------------------------------------------------------

ADDMUL = {"add", "sub", "mul", "neg", "add_any", "square"}
DIV = {"div", "rem"}
SQRT = {"sqrt", "rsqrt", "cbrt"}
TRANSCENDENTAL = {"sin", "cos", "tan", "atan2", "atan", "asin", "acos", "exp", "exp2", "log", "log1p", "expm1",
                  "tanh", "logistic", "pow", "erf", "sinh", "cosh"}  # fmt: skip
COMPARE = {"abs", "max", "min", "sign", "select_n", "clamp", "lt", "le", "gt", "ge", "eq", "ne", "and", "or",
           "not", "is_finite", "floor", "ceil", "round"}  # fmt: skip
MOVES = {"slice", "squeeze", "concatenate", "broadcast_in_dim", "reshape", "stack", "convert_element_type",
         "dynamic_slice", "dynamic_update_slice", "gather", "transpose", "iota", "copy", "copy_p", "pad", "rev",
         "expand_dims", "select_and_scatter_add", "split"}  # fmt: skip
_CALLS = {"jit", "pjit", "closed_call", "core_call", "custom_jvp_call", "custom_vjp_call", "custom_vjp_call_jaxpr",
          "remat", "checkpoint"}  # fmt: skip


def _size(v) -> int:
    return int(np.prod(v.aval.shape)) if hasattr(v.aval, "shape") else 1


def _fresh(env: dict, body: Any, eqn: Any) -> dict:
    """env for a loop body whose inputs are this equation's own (JAX may share one traced body
    between identical loops; without this its second use would look like a repeat)."""
    inner = dict(env)
    for i, v in enumerate(body.invars):
        inner[id(v)] = ("loop", id(eqn), i)
    return inner


def count_ops(fn: Callable, *args) -> dict[str, Any]:
    """Arithmetic of ``fn(*args)``, counted element by element on its jaxpr.

    Nested calls are inlined and repeated expressions (same primitive, parameters and inputs)
    counted once, as XLA's CSE would. Classes: ``addmul`` (add, sub, mul, neg; a dot product
    of length K as 2K - 1, a sum of n as n - 1, x^k as its multiplications), ``div``,
    ``sqrt``, each transcendental by name, ``compare`` (abs, max, min, select, ...), ``moves``
    (slices, concatenations: no arithmetic). ``tridiagonal_solve`` of n rows counts as
    Thomas' algorithm, 6n add/mul and 2n div. A scan's body counts once per trip (its length),
    a while loop's once (towjax's are one-trip fusion barriers, ``numerics.sincos_stored``); loops
    are listed in ``loops``, unknown primitives in ``unknown``.
    """
    closed = jax.make_jaxpr(fn)(*args)
    counts: Counter = Counter()
    unknown: Counter = Counter()
    loops: list[str] = []
    seen: dict = {}

    def canon(v, env):
        if type(v).__name__ == "Literal":
            return ("lit", repr(v.val))
        return env.get(id(v), ("var", id(v)))

    def walk(jaxpr, env):
        for e in jaxpr.eqns:
            name = e.primitive.name
            ins = tuple(canon(v, env) for v in e.invars)
            sub = e.params.get("jaxpr", e.params.get("call_jaxpr", e.params.get("fun_jaxpr")))
            if name in _CALLS and sub is not None:
                inner = sub.jaxpr if hasattr(sub, "jaxpr") else sub
                inner_env = dict(env)
                for iv, c in zip(inner.invars, ins, strict=False):
                    inner_env[id(iv)] = c
                walk(inner, inner_env)
                for ov, iv in zip(e.outvars, inner.outvars, strict=False):
                    env[id(ov)] = canon(iv, inner_env)
                continue
            key = (name, repr(sorted((k, repr(v)) for k, v in e.params.items())), ins)
            if key in seen:
                for ov, prev in zip(e.outvars, seen[key], strict=True):
                    env[id(ov)] = prev
                continue
            seen[key] = tuple(("var", id(ov)) for ov in e.outvars)
            out = sum(_size(v) for v in e.outvars)
            if name in ADDMUL:
                counts["addmul"] += out
            elif name in DIV:
                counts["div"] += out
            elif name in SQRT:
                counts["sqrt"] += out
            elif name in TRANSCENDENTAL:
                counts[name] += out
            elif name in COMPARE:
                counts["compare"] += out
            elif name in MOVES:
                counts["moves"] += out
            elif name == "integer_pow":
                k = abs(int(e.params["y"]))
                counts["addmul"] += out * max(int(math.log2(k)) + bin(k).count("1") - 1, 0) if k >= 2 else 0
                if e.params["y"] < 0:
                    counts["div"] += out
            elif name == "dot_general":
                ((lc, _), _) = e.params["dimension_numbers"]
                K = int(np.prod([e.invars[0].aval.shape[i] for i in lc])) if lc else 1
                counts["addmul"] += out * (2 * K - 1)
            elif name in ("reduce_sum", "reduce_max", "reduce_min", "argmax", "argmin"):
                cls = "addmul" if name == "reduce_sum" else "compare"
                counts[cls] += _size(e.invars[0]) - out
            elif name in ("cumsum", "cumprod", "cummax", "cummin"):
                counts["addmul" if name in ("cumsum", "cumprod") else "compare"] += out
            elif name == "scatter-add" or name == "scatter_add":
                counts["addmul"] += _size(e.invars[2])
            elif name == "tridiagonal_solve":
                rows = _size(e.invars[1])
                cols = (
                    _size(e.invars[3]) // max(e.invars[3].aval.shape[-2], 1) if len(e.invars[3].aval.shape) > 1 else 1
                )
                counts["addmul"] += 6 * rows * cols
                counts["div"] += 2 * rows * cols
            elif name in ("while", "scan", "cond"):
                loops.append(name)
                trips = int(e.params.get("length", 1)) if name == "scan" else 1
                before = Counter(counts)
                for k in ("body_jaxpr", "jaxpr", "cond_jaxpr"):
                    if k in e.params:
                        walk(e.params[k].jaxpr, _fresh(env, e.params[k].jaxpr, e))
                for br in e.params.get("branches", ()):
                    walk(br.jaxpr, _fresh(env, br.jaxpr, e))
                if trips > 1:  # a scan's body runs once per row
                    for k in list(counts):
                        counts[k] = before.get(k, 0) + trips * (counts[k] - before.get(k, 0))
            else:
                unknown[name] += out

    walk(closed.jaxpr, {})
    result: dict[str, Any] = dict(counts)
    result["transcendental"] = sum(counts[k] for k in TRANSCENDENTAL)
    result["unknown"] = dict(unknown)
    result["loops"] = loops
    return result


def xla_cost(compiled) -> dict[str, float]:
    """flops, transcendentals and bytes accessed from XLA's cost analysis of a compiled function."""
    ca = compiled.cost_analysis()
    if isinstance(ca, list | tuple):
        ca = ca[0] if ca else {}
    ca = ca or {}
    return {k: float(ca.get(k, float("nan"))) for k in ("flops", "transcendentals", "bytes accessed")}


def memory_bytes(compiled) -> int | None:
    """Bytes of the XLA buffers of a compiled function (arguments + outputs + temporaries)."""
    try:
        m = compiled.memory_analysis()
        return int(m.argument_size_in_bytes + m.output_size_in_bytes + m.temp_size_in_bytes)
    except Exception:  # noqa: BLE001 - not every backend reports it
        return None


# ------------------------------------------------------------------------------------------
# Machine rates
# ------------------------------------------------------------------------------------------

# y -> op(y) chains that stay bounded and away from denormals: (op, operations counted per link,
# adds per link to take off at the add/mul rate). An add costs one FMA instruction (2 counted ops).
RATE_KERNELS: dict[str, tuple[Callable, int, int]] = {
    "addmul": (lambda y: y * 0.999 + 0.001, 2, 0),  # one fused multiply-add = 2 operations
    "div": (lambda y: 1.5 / (y + 0.5), 1, 1),  # the add keeps XLA from cancelling a / (b / y)
    "sqrt": (lambda y: jnp.sqrt(y + 0.1), 1, 1),
    "sin": (lambda y: jnp.sin(y), 1, 0),
    "cos": (lambda y: jnp.cos(y), 1, 0),
    "atan2": (lambda y: jnp.arctan2(y, 1.3), 1, 0),
    "exp": (lambda y: jnp.exp(-y), 1, 0),
}


def machine_rates(
    dtype, n_elements: int = 1 << 16, chain: int = 16, repeats: int = 200, sharding=None, classes=None
) -> dict[str, float]:
    """Operations per second of each class on this machine (jitted tight loops over arrays).

    Each kernel applies ``chain`` dependent links of its op to every element of an array of
    ``n_elements`` (fused by XLA into one loop, so the data stay in cache), ``repeats`` times
    inside a fori_loop; best of 3. The helper adds of the div and sqrt kernels are taken off at
    the add/mul rate. With a ``sharding`` the array is split over its devices (the rate of all of
    them together).
    """
    out: dict[str, float] = {}
    for name, (op, per_link, adds) in RATE_KERNELS.items():
        if classes is not None and name not in classes and name != "addmul":
            continue

        def body(_, y, op=op):
            for _ in range(chain):
                y = op(y)
            return y

        fn = jax.jit(lambda y, body=body: jax.lax.fori_loop(0, repeats, body, y))
        x = jnp.full((n_elements,), 0.7, dtype=dtype)
        if sharding is not None:
            x = jax.device_put(x, sharding)
        jax.block_until_ready(fn(x))
        best = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            jax.block_until_ready(fn(x))
            best = min(best, time.perf_counter() - t0)
        links = n_elements * chain * repeats
        if adds:
            best = max(best - links * adds * 2 / out["addmul"], 0.1 * best)
        out[name] = links * per_link / best
    return out


def bound_seconds(counts: dict[str, Any], rates: dict[str, float]) -> dict[str, float]:
    """Time [s] the counted operations need at the measured rates, by class and in total.

    compare/select ops run at the add/mul rate; a transcendental without its own measured rate
    (tan, log, ...) at the slowest measured one.
    """
    slowest = min(rates[k] for k in ("sin", "cos", "atan2", "exp") if k in rates)
    parts = {
        "addmul": counts.get("addmul", 0) / rates["addmul"],
        "compare": counts.get("compare", 0) / rates["addmul"],
        "div": counts.get("div", 0) / rates["div"],
        "sqrt": counts.get("sqrt", 0) / rates["sqrt"],
    }
    for k in TRANSCENDENTAL:
        if counts.get(k):
            parts[k] = counts[k] / rates.get(k, slowest)
    parts["total"] = sum(parts.values())
    return parts
