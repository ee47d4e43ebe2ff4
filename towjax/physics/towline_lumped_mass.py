"""2-D lumped-mass towline of Fitriadhy & Yasukawa (2011), section 2.2.

N nodes of mass m_i joined by N + 1 rigid segments of length l_s = l / (N + 1); segment j makes
the angle theta_j with the earth-fixed X axis and points from the tug towards the towed ship,
so that, eq. (1),

    X_i = X_0 - sum_{j<=i} l_s cos(theta_j),   Y_i = Y_0 - sum_{j<=i} l_s sin(theta_j)

with (X_0, Y_0) the tug's tow point; node N + 1 is the towed ship's tow point. Node i takes the
normal / axial directions of segment i. Its kinetic energy is
(1/2) m_i (U_Ci^2 + (1 + k_F) V_Ci^2) (added mass k_F m_i normal to the line, the m_ci, m_si of
eq. (4)), and the fluid drags on it are, eq. (5),

    R_Ci = -(1/2) rho S_i C_D |V_Ci| V_Ci (normal),  F_Ci = -(1/2) rho S_i C_F |U_Ci| U_Ci (axial)

with V_Ci = -X_i' sin(theta_i) + Y_i' cos(theta_i), U_Ci = X_i' cos(theta_i) + Y_i' sin(theta_i),
S_i = diameter * l / N.

Shapes: the node axis is always axis 0 and any trailing axes are batch axes, so every function
here takes one case (``theta`` (N + 1,), parameters scalar) or a batch with the case axis last
(``theta`` (N + 1, B), parameters (B,)) by broadcasting alone. Sums along the line use
``numerics.prefix_sum`` (a loop over the rows, not XLA's reduce-window).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jax import Array

from towjax.physics.numerics import prefix_sum


class Towline(eqx.Module):
    """2-D lumped-mass towline of section 2.2 (eqs. (1), (4), (5)).

    ``n_nodes`` = N lumped masses joined by N + 1 rigid, equal segments of ``length`` / (N + 1).
    Each node carries ``mass_per_length * length / N`` and the drag area
    ``diameter * length / N`` (so the whole line's mass and profile area are kept exactly).
    ``CD`` normal and ``CF`` axial drag coefficients, ``kF`` added-mass coefficient (normal to
    the segment).
    """

    length: Array
    mass_per_length: Array
    diameter: Array
    CD: Array
    CF: Array
    kF: Array
    n_nodes: int = eqx.field(static=True, default=30)


def segment_length(line: Towline) -> Array:
    """l_s = l / (N + 1) [m]."""
    return line.length / (line.n_nodes + 1)


def node_mass(line: Towline) -> Array:
    """m_i = mass_per_length * l / N [kg] (the whole line's mass shared by the N nodes)."""
    return line.mass_per_length * line.length / line.n_nodes


def node_positions(line: Towline, X0: Array, Y0: Array, theta: Array) -> tuple[Array, Array]:
    """Positions (X_i, Y_i), i = 1..N+1, shape (N + 1,), of eq. (1); ``theta`` shape (N + 1,)."""
    ls = segment_length(line)
    return X0 - ls * prefix_sum(jnp.cos(theta)), Y0 - ls * prefix_sum(jnp.sin(theta))


def node_velocities(line: Towline, Xd0: Array, Yd0: Array, theta: Array, theta_dot: Array) -> tuple[Array, Array]:
    """Velocities (dX_i/dt, dY_i/dt), i = 1..N+1, shape (N + 1,), the time derivative of eq. (1)."""
    ls = segment_length(line)
    return (
        Xd0 + ls * prefix_sum(jnp.sin(theta) * theta_dot),
        Yd0 - ls * prefix_sum(jnp.cos(theta) * theta_dot),
    )


def node_frame_velocities(Xd: Array, Yd: Array, theta: Array) -> tuple[Array, Array]:
    """(U_C, V_C) [m/s]: axial and normal velocity of each node in its segment's frame."""
    c, s = jnp.cos(theta), jnp.sin(theta)
    return Xd * c + Yd * s, -Xd * s + Yd * c


def node_inertias(line: Towline) -> tuple[Array, Array]:
    """(axial, normal) inertia of one node [kg]: m_i and (1 + k_F) m_i."""
    m = node_mass(line)
    return m, m * (1.0 + line.kF)


def node_drag(line: Towline, rho: Array, U_C: Array, V_C: Array) -> tuple[Array, Array]:
    """(F_C, R_C) [N]: axial and normal drag of each node, eq. (5)."""
    S = line.diameter * line.length / line.n_nodes
    return (
        -0.5 * rho * S * line.CF * jnp.abs(U_C) * U_C,
        -0.5 * rho * S * line.CD * jnp.abs(V_C) * V_C,
    )
