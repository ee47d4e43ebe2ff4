"""The block Thomas solver (towjax/physics/block_tridiagonal.py) against a dense solve
(numpy.linalg.solve) on random block diagonally dominant systems, batched (trailing case axis and
vmap), and its gradient against finite differences."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from towjax.physics.block_tridiagonal import block_tridiagonal_matvec, dense_from_blocks, solve_block_tridiagonal

solve = jax.jit(solve_block_tridiagonal)


def random_system(rng: np.random.Generator, n: int, k: int, cases: tuple[int, ...] = ()):
    lower = rng.normal(size=(n, k, k, *cases))
    upper = rng.normal(size=(n, k, k, *cases))
    diag = rng.normal(size=(n, k, k, *cases))
    # block diagonal dominance: each diagonal block gets 3 k on its diagonal (the off-diagonal
    # blocks' row sums are O(k) for unit normals), as the implicit line's mass term does
    diag = diag + (3.0 * k * np.eye(k)).reshape((1, k, k) + (1,) * len(cases))
    rhs = rng.normal(size=(n, k, *cases))
    return lower, diag, upper, rhs


@pytest.mark.parametrize("n,k", [(1, 3), (2, 3), (19, 3), (7, 2), (5, 4)])
def test_matches_dense_solve(n, k):
    """One case: x within 1e-10 (relative to |x|) of numpy.linalg.solve on the dense matrix."""
    rng = np.random.default_rng(n * 10 + k)
    lower, diag, upper, rhs = random_system(rng, n, k)
    x = np.asarray(solve(lower, diag, upper, rhs))
    dense = np.asarray(dense_from_blocks(jnp.asarray(lower), jnp.asarray(diag), jnp.asarray(upper)))
    x_ref = np.linalg.solve(dense, rhs.reshape(-1)).reshape(n, k)
    assert np.max(np.abs(x - x_ref)) < 1e-10 * np.max(np.abs(x_ref))
    residual = np.asarray(block_tridiagonal_matvec(lower, diag, upper, x)) - rhs
    assert np.max(np.abs(residual)) < 1e-10 * np.max(np.abs(rhs))


@pytest.mark.slow  # ~3 s: compiles the batched, vmapped and one-case solves
def test_trailing_case_axis_and_vmap_match_one_case_at_a_time():
    """A batch of 3 cases on a trailing axis, and the same batch vmapped over a leading axis, equal
    the one-case solves (to 1e-12: the same operations in another order of evaluation)."""
    rng = np.random.default_rng(3)
    lower, diag, upper, rhs = random_system(rng, 11, 3, (6,))
    x_batch = np.asarray(solve(lower, diag, upper, rhs))
    first = lambda a: np.moveaxis(a, -1, 0)  # noqa: E731
    x_vmap = np.asarray(jax.vmap(solve_block_tridiagonal)(first(lower), first(diag), first(upper), first(rhs)))
    for c in range(3):
        x_one = np.asarray(solve(lower[..., c], diag[..., c], upper[..., c], rhs[..., c]))
        assert np.max(np.abs(x_batch[..., c] - x_one)) < 1e-12
        assert np.max(np.abs(x_vmap[c] - x_one)) < 1e-12


@pytest.mark.slow  # ~3 s: compiles the solve and its reverse mode
def test_gradient_matches_finite_differences():
    """d(sum w x)/d(diag) and d/d(rhs) by reverse mode against central differences (step 1e-6,
    relative error < 1e-6: the function is smooth and well conditioned)."""
    rng = np.random.default_rng(5)
    lower, diag, upper, rhs = random_system(rng, 6, 3)
    w = rng.normal(size=rhs.shape)

    def f(d, b):
        return jnp.sum(w * solve_block_tridiagonal(lower, d, upper, b))

    gd, gb = jax.jit(jax.grad(f, argnums=(0, 1)))(diag, rhs)
    f_jit = jax.jit(f)  # the six perturbed cases in one call of the compiled f each
    h = 1e-6
    for idx in [(0, 0, 0), (2, 1, 2), (5, 2, 1)]:
        e = np.zeros_like(diag)
        e[idx] = h
        fd = (float(f_jit(diag + e, rhs)) - float(f_jit(diag - e, rhs))) / (2 * h)
        assert float(gd[idx]) == pytest.approx(fd, rel=1e-6, abs=1e-9)
    for idx in [(0, 1), (3, 0), (5, 2)]:
        e = np.zeros_like(rhs)
        e[idx] = h
        fd = (float(f_jit(diag, rhs + e)) - float(f_jit(diag, rhs - e))) / (2 * h)
        assert float(gb[idx]) == pytest.approx(fd, rel=1e-6, abs=1e-9)
