"""Batched block-tridiagonal linear solves: the block Thomas algorithm (block LU without pivoting).

The system, for N block rows of size k (issue 31: the Jacobian of a chain of nodes, k = 3):

    L_i x_{i-1} + D_i x_i + U_i x_{i+1} = b_i,   i = 0..N-1   (L_0 and U_{N-1} are ignored)

Forward elimination (Golub & Van Loan 2013, section 4.5.1, block form):

    D'_0 = D_0,                 b'_0 = b_0
    D'_i = D_i - L_i D'_{i-1}^-1 U_{i-1},   b'_i = b_i - L_i D'_{i-1}^-1 b'_{i-1}

back substitution: x_{N-1} = D'_{N-1}^-1 b'_{N-1}, x_i = D'_i^-1 (b'_i - U_i x_{i+1}).

Cost O(N k^3) per case (never a dense (N k)^2 factorisation); stable without pivoting for block
diagonally dominant systems (the implicit line's iteration matrices are: the mass term dominates).
For k = 3 the block inverses are closed-form (adjugate / determinant), elementwise over cases.

Shapes: ``lower``, ``diag``, ``upper`` (N, k, k, *cases), ``rhs`` (N, k, *cases): the case axes
trail (each operation then reads contiguous cases, as ``towline_elastic``'s batched form), or
there are none (one case). ``jax.vmap`` over a leading case axis works as well. Pure jax: works
under ``jit``, ``vmap`` and ``grad`` (reverse mode differentiates through the two scans).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import Array

__all__ = ["solve_block_tridiagonal", "block_tridiagonal_matvec", "dense_from_blocks"]


def _inv3(a: Array) -> Array:
    """Inverse of 3 x 3 matrices (3, 3, *cases) by the adjugate."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    c10 = a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]
    c11 = a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]
    c12 = a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]
    c20 = a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]
    c21 = a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]
    c22 = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    adj = jnp.stack([jnp.stack([c00, c10, c20]), jnp.stack([c01, c11, c21]), jnp.stack([c02, c12, c22])])
    return adj / det


def _inv(a: Array) -> Array:
    """Inverse of k x k matrices (k, k, *cases)."""
    if a.shape[0] == 3:
        return _inv3(a)
    moved = jnp.moveaxis(jnp.moveaxis(a, 0, -1), 0, -1)  # (*cases, k, k)
    return jnp.moveaxis(jnp.moveaxis(jnp.linalg.inv(moved), -1, 0), -1, 0)


def _mm(a: Array, b: Array) -> Array:
    """Matrix products over the two leading axes: (k, k, *c) @ (k, m, *c) or (k, k, *c) @ (k, *c)."""
    if b.ndim == a.ndim:
        return jnp.einsum("ij...,jl...->il...", a, b)
    return jnp.einsum("ij...,j...->i...", a, b)


def solve_block_tridiagonal(lower: Array, diag: Array, upper: Array, rhs: Array) -> Array:
    """x (N, k, *cases) with L_i x_{i-1} + D_i x_i + U_i x_{i+1} = b_i (module docstring).

    ``lower[i]`` couples row i to unknown i - 1 (``lower[0]`` ignored), ``upper[i]`` row i to
    unknown i + 1 (``upper[N-1]`` ignored); blocks (N, k, k, *cases), ``rhs`` (N, k, *cases).
    """
    lower, diag, upper, rhs = (jnp.asarray(a) for a in (lower, diag, upper, rhs))
    n = diag.shape[0]
    dtype = jnp.result_type(lower, diag, upper, rhs)
    cases = jnp.broadcast_shapes(lower.shape[3:], diag.shape[3:], upper.shape[3:], rhs.shape[2:])
    k = diag.shape[1]
    lower = jnp.broadcast_to(lower, (n, k, k, *cases)).astype(dtype)
    diag = jnp.broadcast_to(diag, (n, k, k, *cases)).astype(dtype)
    upper = jnp.broadcast_to(upper, (n, k, k, *cases)).astype(dtype)
    rhs = jnp.broadcast_to(rhs, (n, k, *cases)).astype(dtype)
    inv0 = _inv(diag[0])
    g0 = _mm(inv0, upper[0])  # D'_0^-1 U_0
    y0 = _mm(inv0, rhs[0])  # D'_0^-1 b'_0

    Pair = tuple[Array, Array]

    def forward(carry: Pair, row: tuple[Array, Array, Array, Array]) -> tuple[Pair, Pair]:
        g_prev, y_prev = carry
        li, di, ui, bi = row
        inv = _inv(di - _mm(li, g_prev))
        g = _mm(inv, ui)
        y = _mm(inv, bi - _mm(li, y_prev))
        return (g, y), (g, y)

    if n == 1:
        return y0[None]
    _, (gs, ys) = jax.lax.scan(forward, (g0, y0), (lower[1:], diag[1:], upper[1:], rhs[1:]))
    gs = jnp.concatenate([g0[None], gs], axis=0)  # (N, k, k, *cases); gs[N-1] unused
    ys = jnp.concatenate([y0[None], ys], axis=0)

    def backward(x_next: Array, row: tuple[Array, Array]) -> tuple[Array, Array]:
        g, y = row
        x = y - _mm(g, x_next)
        return x, x

    x_last = ys[-1]
    _, xs = jax.lax.scan(backward, x_last, (gs[:-1], ys[:-1]), reverse=True)
    return jnp.concatenate([xs, x_last[None]], axis=0)


def block_tridiagonal_matvec(lower: Array, diag: Array, upper: Array, x: Array) -> Array:
    """A x for the block-tridiagonal A of (``lower``, ``diag``, ``upper``), x (N, k, *cases)."""
    y = jnp.einsum("nij...,nj...->ni...", diag, x)
    y = y.at[1:].add(jnp.einsum("nij...,nj...->ni...", lower[1:], x[:-1]))
    return y.at[:-1].add(jnp.einsum("nij...,nj...->ni...", upper[:-1], x[1:]))


def dense_from_blocks(lower: Array, diag: Array, upper: Array) -> Array:
    """The dense (N k, N k) matrix of one case's blocks (N, k, k) (for tests and small checks)."""
    n, k = diag.shape[0], diag.shape[1]
    a = jnp.zeros((n * k, n * k), dtype=jnp.result_type(lower, diag, upper))
    for i in range(n):
        a = a.at[i * k : (i + 1) * k, i * k : (i + 1) * k].set(diag[i])
        if i > 0:
            a = a.at[i * k : (i + 1) * k, (i - 1) * k : i * k].set(lower[i])
        if i < n - 1:
            a = a.at[i * k : (i + 1) * k, (i + 1) * k : (i + 2) * k].set(upper[i])
    return a
