"""Array helpers of the models, written for XLA on CPUs: sums and solves along a towline.

Every function works along axis 0 and treats trailing axes as batch axes, so the same code
runs one case (arrays (n,)) or a batch with the case axis last (arrays (n, B)). Measured with
``benchmarks/suite.py`` (section "rhs"): on a CPU, XLA runs each fused loop over the whole batch,
and it recomputes a cheap-looking elementwise producer (a sine, a step of a recurrence) inside
every fused loop that reads it. Hence:

- ``prefix_sum`` and ``solve_symmetric_tridiagonal`` are ``lax.scan`` loops over the rows (a
  loop body is a fusion boundary), not ``jnp.cumsum`` (XLA's reduce-window, O(n^2)) or LAPACK's
  gtsv (a separate call per case); unrolled Python loops were slower still (each unrolled row
  recomputed the rows before it);
- ``sincos_stored`` evaluates the sines and cosines of the segment angles, which many fused
  loops read, once and stores them (``_evaluate_once``, a fusion barrier).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
from jax import Array


def prefix_sum(x: Any) -> Any:
    """Cumulative sum along axis 0: x_0, x_0 + x_1, ... (same shape as ``x``). ``x`` may be a
    pytree of arrays with the same leading length, summed in one loop."""

    def step(acc: Any, row: Any) -> tuple[Any, Any]:
        acc = jax.tree.map(jnp.add, acc, row)
        return acc, acc

    return jax.lax.scan(step, jax.tree.map(lambda a: jnp.zeros_like(a[0]), x), x)[1]


def solve_symmetric_tridiagonal(off: Array, diag: Array, rhs: Array) -> Array:
    """x with A x = rhs for a symmetric tridiagonal A, along axis 0.

    ``diag`` (n, ...) the diagonal, ``off`` (n - 1, ...) the coupling of rows k and k + 1,
    ``rhs`` (n, ...); returns x (n, ...). Thomas' algorithm without pivoting (n reciprocals,
    about 6 n multiply-adds), stable for diagonally dominant or positive definite matrices such
    as a chain's constraint mass matrix G M^-1 G^T.
    """
    zero = jnp.zeros_like(off[:1])
    lower = jnp.concatenate([zero, off])  # couples row k to row k - 1
    upper = jnp.concatenate([off, zero])  # couples row k to row k + 1

    def forward(carry: tuple[Array, Array], row: tuple[Array, ...]) -> tuple[tuple[Array, Array], tuple[Array, Array]]:
        cp_prev, dp_prev = carry
        lo, d, up, r = row
        inv = 1.0 / (d - lo * cp_prev)
        cp, dp = up * inv, (r - lo * dp_prev) * inv
        return (cp, dp), (cp, dp)

    z = jnp.zeros_like(diag[0])
    _, (cp, dp) = jax.lax.scan(forward, (z, z), (lower, diag, upper, rhs))

    def back(x_next: Array, row: tuple[Array, Array]) -> tuple[Array, Array]:
        c, d = row
        x = d - c * x_next
        return x, x

    return jax.lax.scan(back, z, (cp, dp), reverse=True)[1]


def _evaluate_once(fn: Callable[..., Any], *args: Array) -> Any:
    # a while loop of one trip whose count XLA cannot know (it starts at 1 only for a NaN), with
    # a body tied to the counter so that it is not hoisted out: fusion does not cross it
    flat = jnp.ravel(args[0])
    start = jnp.where(flat[0] == flat[0], 0, 1).astype(jnp.int32)
    zero = flat[0] * 0.0  # derived from the input, so it varies like it under shard_map
    init = jax.tree.map(lambda s: jnp.broadcast_to(zero, s.shape).astype(s.dtype), jax.eval_shape(fn, *args))

    def body(carry: tuple[Array, Any]) -> tuple[Array, Any]:
        i, _ = carry
        shift = i.astype(flat.dtype) * 0.0
        return i + 1, fn(*[a + shift for a in args])

    return jax.lax.while_loop(lambda carry: carry[0] < 1, body, (start, init))[1]


# sin and cos of |r| <= pi/4 as odd / even polynomials: the minimax coefficients of fdlibm's
# __kernel_sin and __kernel_cos (Sun Microsystems, freely redistributable), error below 1 ulp
_SIN = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
        2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)  # fmt: skip
_COS = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
        -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)  # fmt: skip
# pi/2 in three parts of 33 bits each: k * part is exact for |k| < 2^20 (|x| below 1.6e6 rad)
_PIO2 = (1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624871116645580e-21)


def _horner(r2: Array, coefficients: tuple[float, ...]) -> Array:
    acc = coefficients[-1]
    for c in coefficients[-2::-1]:
        acc = c + r2 * acc
    return acc


@jax.custom_jvp
def sincos(x: Array) -> tuple[Array, Array]:
    """(sin x, cos x) [-] of an angle ``x`` [rad], any shape, from one shared range reduction.

    x = k pi/2 + r with |r| <= pi/4 (Cody and Waite's reduction with pi/2 in three parts), then
    polynomials in r and the quadrant k mod 4. Written in multiply-adds and selects, so XLA
    vectorises it over a batch; its elementwise sin and cos in float64 ran several times slower
    on this CPU (``benchmarks/suite.py``, machine rates). Agrees with numpy to about 1 ulp for
    |x| < 1.6e6 rad (tested); derivatives are exact (cos x, -sin x).
    """
    x = jnp.asarray(x)
    k = jnp.round(x * (2.0 / jnp.pi))
    r = ((x - k * _PIO2[0]) - k * _PIO2[1]) - k * _PIO2[2]
    r2 = r * r
    s = r + r * r2 * _horner(r2, _SIN)
    c = 1.0 - 0.5 * r2 + r2 * r2 * _horner(r2, _COS)
    q = jnp.bitwise_and(k.astype(jnp.int32), 3)
    sin = jnp.where(q == 0, s, jnp.where(q == 1, c, jnp.where(q == 2, -s, -c)))
    cos = jnp.where(q == 0, c, jnp.where(q == 1, -s, jnp.where(q == 2, -c, s)))
    return sin, cos


@sincos.defjvp
def _sincos_jvp(primals: tuple[Array], tangents: tuple[Array]) -> tuple[tuple[Array, Array], tuple[Array, Array]]:
    (x,), (dx,) = primals, tangents
    sin, cos = sincos(x)
    return (sin, cos), (cos * dx, -sin * dx)


@jax.custom_jvp
def sincos_stored(*angles: Array) -> tuple[tuple[Array, Array], ...]:
    """((sin a, cos a) for each of ``angles``), evaluated once and stored (``_evaluate_once``: XLA
    computes them in their own loop and every consumer reads them, instead of re-evaluating them
    inside each consumer's fused loop), with a derivative (cos a da, -sin a da) that reads the
    stored values too (differentiating the polynomials again would bring the recomputation back
    into the derivative code). Works under ``jit``, ``vmap``, ``jvp`` and ``grad``."""
    return _evaluate_once(lambda *a: tuple(sincos(x) for x in a), *angles)


@sincos_stored.defjvp
def _sincos_stored_jvp(primals: tuple, tangents: tuple) -> tuple[Any, Any]:
    out = sincos_stored(*primals)
    return out, tuple((c * da, -s * da) for (s, c), da in zip(out, tangents, strict=True))
