"""The right-hand side as it was before issue 6's changes (towjax commit 9014869), kept here only
so that ``benchmarks/suite.py`` can measure what each change gained, in the same run.

Same equations as ``towjax.systems.tug_towline_barge.accelerations`` (the suite checks that both
give the same accelerations to rounding); the formulation differs in what the benchmark found
slow on this CPU: ``jnp.cumsum`` along the line (XLA's reduce-window), LAPACK's batched
tridiagonal solver (one call per case), (N + 1, 2) vectors reduced along the short axis, a
division per node for every 1/m, and trigonometric functions that XLA recomputes in each
fused loop. Not part of the package; nothing in towjax imports it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import Array

from towjax.physics.controllers import steering_rate
from towjax.physics.hull_mmg import munk_correction
from towjax.physics.towline_lumped_mass import node_drag, node_mass, segment_length
from towjax.systems.tug_towline_barge import (
    TowState,
    barge_hydrodynamic_forces,
    rudder_command,
    tug_hydrodynamic_forces,
)
from towjax.systems.tug_towline_barge.model import TowingSystem
from towjax.systems.tug_towline_barge.params import Towline


def node_velocities(line: Towline, Xd0: Array, Yd0: Array, theta: Array, theta_dot: Array) -> tuple[Array, Array]:
    """Velocities (dX_i/dt, dY_i/dt), i = 1..N+1, shape (N + 1,), the time derivative of eq. (1)."""
    ls = segment_length(line)
    return (
        Xd0 + ls * jnp.cumsum(jnp.sin(theta) * theta_dot),
        Yd0 - ls * jnp.cumsum(jnp.cos(theta) * theta_dot),
    )


def node_frame_velocities(Xd: Array, Yd: Array, theta: Array) -> tuple[Array, Array]:
    """(U_C, V_C) [m/s]: axial and normal velocity of each node in its segment's frame."""
    c, s = jnp.cos(theta), jnp.sin(theta)
    return Xd * c + Yd * s, -Xd * s + Yd * c


def _split(system: TowingSystem, q: Array) -> tuple[Array, Array, Array, Array, Array]:
    N = system.towline.n_nodes
    return q[0], q[1], q[2], q[3 : 4 + N], q[4 + N]


def quasi_velocities(system: TowingSystem, q: Array, q_dot: Array) -> Array:
    """w = J(q) q_dot, shape (6 + 2N,): [u1, v1, r1, u2, v2, r2, U_C (N,), V_C (N,)] [m/s, rad/s].

    Ship-frame surge and sway velocities of each CG and yaw rates; axial and normal velocities of
    the towline nodes in their segments' frames. Linear in ``q_dot``.
    """
    N = system.towline.n_nodes
    _, _, psi1, theta, psi2 = _split(system, q)
    Xd1, Yd1, r1, theta_dot, r2 = _split(system, q_dot)
    c1, s1 = jnp.cos(psi1), jnp.sin(psi1)
    u1 = Xd1 * c1 + Yd1 * s1
    v1 = -Xd1 * s1 + Yd1 * c1
    lT = system.tow_point_tug
    Xd, Yd = node_velocities(system.towline, Xd1 - lT * s1 * r1, Yd1 + lT * c1 * r1, theta, theta_dot)
    U_C, V_C = node_frame_velocities(Xd[:N], Yd[:N], theta[:N])
    c2, s2 = jnp.cos(psi2), jnp.sin(psi2)
    lB = system.tow_point_barge
    Xd2 = Xd[N] + lB * s2 * r2
    Yd2 = Yd[N] - lB * c2 * r2
    u2 = Xd2 * c2 + Yd2 * s2
    v2 = -Xd2 * s2 + Yd2 * c2
    return jnp.concatenate([jnp.stack([u1, v1, r1, u2, v2, r2]), U_C, V_C])


def _frame(psi: Array) -> tuple[Array, Array]:
    """Earth-frame unit vectors of a ship's x (forward) and y (starboard) axes."""
    c, s = jnp.cos(psi), jnp.sin(psi)
    return jnp.stack([c, s]), jnp.stack([-s, c])


def _ship_free_acceleration(
    masses: tuple[Array, Array, Array], forces: Array, u: Array, v: Array, r: Array, arm: Array, psi: Array
) -> tuple[Array, Array, Array, Array]:
    """MMG eqs. (6)-(8) without the line, evaluated at a point ``arm`` [m] ahead of the CG.

    Returns (a_point (2,), x_hat, y_hat, per-unit-force term helpers) where a_point is the
    earth-frame acceleration of the point for zero line force.
    """
    Mx, My, Iz = masses
    xh, yh = _frame(psi)
    X, Y, N = forces[0], forces[1], forces[2]
    ax = (X + My * v * r) / Mx - r * v  # u_dot - r v
    ay = (Y - Mx * u * r) / My + r * u  # v_dot + r u
    a_point = xh * ax + yh * (ay + arm * N / Iz) - xh * arm * r * r
    return a_point, xh, yh, jnp.stack([ax, ay, N / Iz])


def accelerations(system: TowingSystem, state: TowState) -> tuple[Array, Array]:
    """(q_ddot, tensions): accelerations by the towline's constraint forces, O(N).

    Newton-Euler form of the same model: each ship obeys its MMG equations (6)-(8) with the line
    force at its tow point (eqs. (9)-(11)); node i obeys M_i a_i = T_i e_i - T_{i+1} e_{i+1} + F_i
    with M_i = m_i (I + k_F n_i n_i^T), e_j = (cos theta_j, sin theta_j) (pointing towards the
    tug), n_j its normal, F_i the drag of eq. (5). The rigid segments impose
    e_j . (a_{j-1} - a_j) = -l_s theta_dot_j^2 (j = 1..N+1; a_0, a_{N+1} the tow points), which
    is a symmetric tridiagonal system for the N + 1 tensions T_j [N] (positive = taut); the
    normal components then give theta_ddot_j = n_j . (a_{j-1} - a_j) / l_s.

    The added mass k_F m_i normal to segment i turns with the segment; the terms this brings into
    the paper's eq. (4) (the Munk-like k_F m_i U_C V_C and k_F m_i theta_dot terms) enter as the
    forces described in the code. The result equals the Lagrangian form (``accelerations_lagrange``)
    to rounding, with and without k_F (tested). Returns q_ddot (N + 5,) and T (N + 1,).
    """
    line = system.towline
    N = line.n_nodes
    q, qd = state.q, state.q_dot
    _, _, psi1, theta, psi2 = _split(system, q)
    _, _, r1, theta_dot, r2 = _split(system, qd)
    w = quasi_velocities(system, q, qd)
    u1, v1, u2, v2 = w[0], w[1], w[3], w[4]
    lT, lB = system.tow_point_tug, system.tow_point_barge
    ls = segment_length(line)
    m = node_mass(line)
    c = line.kF / (1.0 + line.kF)  # M_i^-1 = (I - c n n^T) / m

    if system.hydrodynamics:
        f1 = tug_hydrodynamic_forces(system, w, state.rudder_angle)
        f2 = barge_hydrodynamic_forces(system, w)
        F_C, R_C = node_drag(line, system.rho, w[6 : 6 + N], w[6 + N :])
    else:  # ideal fluid: only the added masses act, i.e. Kirchhoff's Munk moment, which the MMG
        # derivatives otherwise carry inside N'v (see hull_mmg.munk_correction)
        zero = jnp.zeros(())
        f1 = jnp.stack([zero, zero, -munk_correction(system.tug, system.rho, u1, v1)])
        f2 = jnp.stack([zero, zero, -munk_correction(system.barge, system.rho, u2, v2)])
        F_C = R_C = jnp.zeros((N,))
    m1 = system.tug.virtual_masses(system.rho)
    m2 = system.barge.virtual_masses(system.rho)

    e = jnp.stack([jnp.cos(theta), jnp.sin(theta)], axis=-1)  # (N+1, 2)
    n = jnp.stack([-jnp.sin(theta), jnp.cos(theta)], axis=-1)
    F = F_C[:, None] * e[:N] + R_C[:, None] * n[:N]  # (N, 2) node drags, earth frame

    # Added mass whose direction turns with segment i (the k_F terms of eq. (4)): node i's
    # momentum is M(theta_i) P_dot_i, so it feels -dM/dt P_dot_i = m k_F theta_dot_i (V_C e + U_C n),
    # and dT/dtheta_i = -m k_F U_C V_C acts on theta_i alone: a force pair across segment i,
    # +g_i n_i on node i and -g_i n_i on node i - 1 (the tug's tow point for i = 1), g_i = m k_F U_C V_C / l_s.
    U_C, V_C = w[6 : 6 + N], w[6 + N :]
    mk = m * line.kF
    g = (mk * U_C * V_C / ls)[:, None] * n[:N]  # (N, 2)
    F = F + mk * theta_dot[:N, None] * (V_C[:, None] * e[:N] + U_C[:, None] * n[:N]) + g
    F = F.at[:-1].add(-g[1:])
    x1_axis, y1_axis = _frame(psi1)
    g0 = -g[0]  # on the tug, at its tow point
    f1 = f1 + jnp.stack([g0 @ x1_axis, g0 @ y1_axis, lT * (g0 @ y1_axis)])

    # tow points: a = A + T B (line force -T_1 e_1 on the tug, +T_{N+1} e_{N+1} on the barge)
    A0, x1, y1, _ = _ship_free_acceleration(m1, f1, u1, v1, r1, lT, psi1)
    e1 = e[0]
    B0 = -((e1 @ x1) / m1[0] * x1 + (e1 @ y1) * (1.0 / m1[1] + lT * lT / m1[2]) * y1)
    AB, x2, y2, _ = _ship_free_acceleration(m2, f2, u2, v2, r2, lB, psi2)
    eN = e[N]
    BB = (eN @ x2) / m2[0] * x2 + (eN @ y2) * (1.0 / m2[1] + lB * lB / m2[2]) * y2

    # tridiagonal system, row j = 1..N+1 (index k = j - 1)
    ee = jnp.sum(e[1:] * e[:-1], axis=-1)  # e_j . e_{j-1}, j = 2..N+1  (N,)
    ne = jnp.sum(n[:N] * e[1:], axis=-1)  # n_{j-1} . e_j, j = 2..N+1
    off = ee / m
    diag_prev = jnp.concatenate([jnp.reshape(e1 @ B0, (1,)), -(1.0 - c * ne * ne) / m])
    diag_next = jnp.concatenate([-jnp.ones((N,)) / m, jnp.reshape(-(eN @ BB), (1,))])
    diag = diag_prev + diag_next
    MF = (F - c * jnp.sum(n[:N] * F, axis=-1, keepdims=True) * n[:N]) / m  # M_i^-1 F_i  (N, 2)
    const_prev = jnp.concatenate([jnp.reshape(e1 @ A0, (1,)), jnp.sum(e[1:] * MF, axis=-1)])
    const_next = jnp.concatenate([-jnp.sum(e[:N] * F, axis=-1) / m, jnp.reshape(-(eN @ AB), (1,))])
    rhs = -(ls * theta_dot * theta_dot + const_prev + const_next)
    zero = jnp.zeros((1,))
    T = jax.lax.linalg.tridiagonal_solve(
        jnp.concatenate([zero, off]), diag, jnp.concatenate([off, zero]), rhs[:, None]
    )[:, 0]

    # accelerations of every point of the chain, then the angles
    force_nodes = T[:N, None] * e[:N] - T[1:, None] * e[1:] + F  # (N, 2)
    a_nodes = (force_nodes - c * jnp.sum(n[:N] * force_nodes, axis=-1, keepdims=True) * n[:N]) / m
    a0 = A0 + T[0] * B0
    aN = AB + T[N] * BB
    a_all = jnp.concatenate([a0[None], a_nodes, aN[None]])  # (N+2, 2)
    theta_ddot = jnp.sum(n * (a_all[:-1] - a_all[1:]), axis=-1) / ls

    # ships: CG accelerations and yaw accelerations with the line force
    f_line_1 = -T[0] * e1
    r1_dot = (f1[2] + lT * (f_line_1 @ y1)) / m1[2]
    ax1 = (f1[0] + m1[1] * v1 * r1 + f_line_1 @ x1) / m1[0] - r1 * v1
    ay1 = (f1[1] - m1[0] * u1 * r1 + f_line_1 @ y1) / m1[1] + r1 * u1
    a_cg1 = x1 * ax1 + y1 * ay1
    r2_dot = (f2[2] + lB * T[N] * (eN @ y2)) / m2[2]
    qdd = jnp.concatenate([a_cg1, jnp.reshape(r1_dot, (1,)), theta_ddot, jnp.reshape(r2_dot, (1,))])
    return qdd, T


def vector_field(t: Array, state: TowState, system: TowingSystem) -> TowState:
    """diffrax vector field dy/dt = f(t, y, args) of the coupled system (args = system)."""
    del t
    qdd, _ = accelerations(system, state)
    delta_rate = steering_rate(system.rudder, state.rudder_angle, rudder_command(system, state))
    return type(state)(q=state.q_dot, q_dot=qdd, rudder_angle=delta_rate)
