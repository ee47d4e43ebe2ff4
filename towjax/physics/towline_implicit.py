"""Implicit time steps for the elastic line (``towline_elastic``): generalised-alpha with a
block-tridiagonal Newton solve (issue 31).

The explicit RK4 step of the lumped line is bounded by its fastest axial mode (``stable_time_step``:
7.3 ms for the seed's 11 elements, 4 ms with 20), whatever the motions of interest. This module
integrates the same equations, a = A(x, v, t) of ``towline_elastic.line_derivatives`` (interior
node positions x, velocities v, (N - 1, 3)), with the generalised-alpha method of Chung & Hulbert
(1993), whose step is set by the accuracy of the motions that matter.

Method (Chung & Hulbert 1993, eqs. 3-5 and 25; a_n is the algorithmic acceleration, carried):

    x_{n+1} = x_n + h v_n + h^2 ((1/2 - beta) a_n + beta a_{n+1})
    v_{n+1} = v_n + h ((1 - gamma) a_n + gamma a_{n+1})
    (1 - alpha_m) a_{n+1} + alpha_m a_n = A(x_{n+1-alpha_f}, v_{n+1-alpha_f}, ends_{n+1-alpha_f})
    y_{n+1-alpha_f} = (1 - alpha_f) y_{n+1} + alpha_f y_n   (x, v and the prescribed ends alike)

    alpha_m = (2 rho_inf - 1) / (rho_inf + 1),  alpha_f = rho_inf / (rho_inf + 1),
    gamma = 1/2 - alpha_m + alpha_f,  beta = (1 - alpha_m + alpha_f)^2 / 4

Second-order accurate, unconditionally stable for linear systems; ``rho_inf`` in [0, 1] is the
spectral radius of the amplification matrix as h omega -> infinity: modes far above 1/h are damped
by that factor per step (rho_inf = 0: annihilated in one step, asymptotic annihilation; 1: no
numerical damping, the trapezoidal rule), while the low-frequency dissipation is of third order
in h omega (minimal among second-order schemes with that rho_inf). The line's physical axial
damping (ratio 0.5) already damps the fast modes; the default rho_inf = 0.5 adds numerical damping
only where h omega >~ 1.

Newton solve per step, for the unknown a_{n+1} (residual R as above):

    dR/da_{n+1} = (1 - alpha_m) I - (1 - alpha_f) (beta h^2 dA/dx + gamma h dA/dv)

Node i's acceleration depends on nodes i - 1, i, i + 1 only (the two segments at node i, and its
tangent and mass matrix from its neighbours), so the Jacobian is block-tridiagonal with 3 x 3
blocks. Its blocks are exact: 9 forward-mode directional derivatives (``jax.linearize``, nodes
coloured i mod 3, one direction per colour and component; three neighbouring nodes never share a
colour). The linear solve is the block Thomas algorithm of ``block_tridiagonal``, O(N) per case.
``newton_iterations`` full Newton iterations from the predictor a_{n+1} = a_n (a fixed count, so
every case of a batch takes the same work; 2 reach the round-off of the tests' lines at
h <= 0.1 s). Cost per step: (1 + 9) right-hand sides' worth of forward-mode work and one
block-tridiagonal solve (N - 1 3 x 3 inversions) per iteration, against 4 right-hand sides per
RK4 step. Differentiable: reverse and forward mode go through the unrolled iterations and solves.

Shapes as ``towline_elastic``: one case, or trailing case axes on the leaves, nodes and ends.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from towjax.physics.block_tridiagonal import solve_block_tridiagonal
from towjax.physics.towline_elastic import ElasticLine, line_derivatives

__all__ = [
    "AlphaCoefficients",
    "alpha_coefficients",
    "EndStates",
    "implicit_line_step",
    "simulate_prescribed_ends_implicit",
]


class AlphaCoefficients(NamedTuple):
    """Generalised-alpha parameters (module docstring) of one spectral radius rho_inf."""

    alpha_m: float
    alpha_f: float
    gamma: float
    beta: float


def alpha_coefficients(rho_inf: float) -> AlphaCoefficients:
    """Chung & Hulbert's (1993) optimal parameters for the spectral radius ``rho_inf`` in [0, 1]."""
    rho = float(rho_inf)
    if not 0.0 <= rho <= 1.0:
        raise ValueError(f"rho_inf: the spectral radius must lie in [0, 1], got {rho_inf!r}")
    am = (2.0 * rho - 1.0) / (rho + 1.0)
    af = rho / (rho + 1.0)
    gamma = 0.5 - am + af
    return AlphaCoefficients(am, af, gamma, 0.25 * (1.0 - am + af) ** 2)


class EndStates(NamedTuple):
    """The two end points (tow points) at one instant, earth frame, each (3,) or (3, *cases)."""

    end_a_position: Array
    end_a_velocity: Array
    end_b_position: Array
    end_b_velocity: Array


def _colour_tangents(n: int, dtype: Any) -> Array:
    """(9, n, 3): direction 3 c + k is component k at every node i with i mod 3 = c."""
    colour = jnp.arange(n) % 3
    t = (colour[None, :, None] == jnp.arange(3)[:, None, None]).astype(dtype)  # (3, n, 1)
    eye = jnp.eye(3, dtype=dtype)  # (k, m)
    return (t[:, None, :, :] * eye[None, :, None, :]).reshape(9, n, 3)


def _blocks(columns: Array) -> tuple[Array, Array, Array]:
    """Lower, diagonal, upper blocks (n, 3, 3, *cases) from the 9 coloured products (9, n, 3, *cases):
    block (j, i)[m, k] = columns[3 (i mod 3) + k][j, m] for |i - j| <= 1."""
    n = columns.shape[1]
    cols = columns.reshape(3, 3, *columns.shape[1:])  # (colour, k, n, m, *cases)
    j = jnp.arange(n)

    def gather(i: Array) -> Array:
        b = cols[i % 3, :, j]  # advanced indices first: (n, k, m, *cases)
        return jnp.swapaxes(b, 1, 2)  # (n, m, k, *cases)

    return gather(j - 1), gather(j), gather(j + 1)


def implicit_line_step(
    line: ElasticLine,
    x: Array,
    v: Array,
    a: Array,
    ends_start: EndStates,
    ends_end: EndStates,
    h: ArrayLike,
    *,
    current_velocity: ArrayLike | Callable[[Array], Array] = 0.0,
    parted: ArrayLike = False,
    rho_inf: float = 0.5,
    newton_iterations: int = 2,
) -> tuple[Array, Array, Array]:
    """One generalised-alpha step of size ``h`` [s] (module docstring) of the interior nodes.

    ``x``, ``v`` (N - 1, 3, *cases) [m, m/s] and ``a`` the algorithmic acceleration [m/s^2] at the
    start (``towline_elastic.line_derivatives``' acceleration at the first step); ``ends_start``,
    ``ends_end`` the prescribed end points at the step's start and end (interpolated to
    t_{n+1-alpha_f} like the nodes). Returns (x, v, a) at the step's end.
    """
    c = alpha_coefficients(rho_inf)
    af, am, beta, gamma = c.alpha_f, c.alpha_m, c.beta, c.gamma
    pairs = zip(ends_start, ends_end, strict=True)
    ends = EndStates(*((1.0 - af) * jnp.asarray(e1) + af * jnp.asarray(e0) for e0, e1 in pairs))
    x_pred = x + h * v + h * h * (0.5 - beta) * a
    v_pred = v + h * (1.0 - gamma) * a

    def accel(a1: Array) -> Array:
        xm = (1.0 - af) * (x_pred + h * h * beta * a1) + af * x
        vm = (1.0 - af) * (v_pred + h * gamma * a1) + af * v
        return line_derivatives(line, xm, vm, *ends, current_velocity, parted).node_velocity_dot

    n = x.shape[0]
    tangents = _colour_tangents(n, x.dtype)
    tangents = tangents.reshape(tangents.shape + (1,) * (x.ndim - 2))

    def newton(a1: Array, _: Any) -> tuple[Array, None]:
        acc, lin = jax.linearize(accel, a1)
        residual = (1.0 - am) * a1 + am * a - acc
        # dA/da1 = (1 - alpha_f) (beta h^2 dA/dx + gamma h dA/dv) by the chain rule through accel
        columns = jax.vmap(lin)(jnp.broadcast_to(tangents, (9, *x.shape)))  # (9, n, 3, *cases)
        lower, diag, upper = _blocks(-columns)
        diag = diag + (1.0 - am) * jnp.eye(3, dtype=x.dtype).reshape((1, 3, 3) + (1,) * (x.ndim - 2))
        return a1 - solve_block_tridiagonal(lower, diag, upper, residual), None

    a1 = jax.lax.scan(newton, a, None, length=newton_iterations)[0]
    return x_pred + h * h * beta * a1, v_pred + h * gamma * a1, a1


def simulate_prescribed_ends_implicit(
    line: ElasticLine,
    node_position: Array,
    node_velocity: Array,
    end_motion: Callable[[Array], tuple[Array, Array, Array, Array]],
    dt: float,
    n_steps: int,
    *,
    current_velocity: ArrayLike | Callable[[Array], Array] = 0.0,
    every: int = 1,
    parted: ArrayLike = False,
    rho_inf: float = 0.5,
    newton_iterations: int = 2,
) -> tuple[Array, Array, Array, Array]:
    """The line alone with prescribed end motions, generalised-alpha at the step ``dt`` [s]: the
    same call and returns as ``towline_elastic.simulate_prescribed_ends`` (times (S,), tensions
    (S, N, *cases), final node positions and velocities), S = n_steps // every."""
    x0, v0 = jnp.asarray(node_position), jnp.asarray(node_velocity)
    t0 = jnp.zeros((), dtype=jnp.result_type(float))

    def rates(t: Array, x: Array, v: Array) -> Any:
        return line_derivatives(line, x, v, *end_motion(t), current_velocity, parted)

    def step(carry: tuple[Array, Array, Array, Array], _: Any) -> tuple[tuple[Array, Array, Array, Array], None]:
        t, x, v, a = carry
        x, v, a = implicit_line_step(
            line, x, v, a, EndStates(*end_motion(t)), EndStates(*end_motion(t + dt)), dt,
            current_velocity=current_velocity, parted=parted, rho_inf=rho_inf, newton_iterations=newton_iterations,
        )  # fmt: skip
        return (t + dt, x, v, a), None

    def sample(carry: tuple[Array, Array, Array, Array], _: Any) -> tuple[Any, tuple[Array, Array]]:
        carry = jax.lax.scan(step, carry, None, length=every)[0]
        t, x, v, _ = carry
        return carry, (t, rates(t, x, v).tension)

    a0 = rates(t0, x0, v0).node_velocity_dot
    (t, x, v, _), (times, tension) = jax.lax.scan(sample, (t0, x0, v0, a0), None, length=n_steps // every)
    return times, tension, x, v
