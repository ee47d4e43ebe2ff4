"""Tug + lumped-mass towline + towed barge of Fitriadhy & Yasukawa (2011), coupled.

Generalised coordinates (n = N + 5; shape (n,) each):

    q = [X1, Y1, psi1, theta_1, ..., theta_{N+1}, psi2]

(X1, Y1) the tug's CG [m], psi1, psi2 the headings [rad], theta_j the angles of the N + 1 rigid
towline segments to the X axis [rad] (eq. (1); theta_{N+2} = psi2, l_{N+2} = l_B). The barge's
CG follows from the chain: X2 = X_{N+1} - l_B cos(psi2), Y2 = Y_{N+1} - l_B sin(psi2).

Equations of motion: Lagrange's equations in q, the derivation the paper uses for eqs. (2)-(4)
and (12)-(13), written once for the whole system instead of being split by hand:

    M(q) q_ddot = J(q)^T F(w) + dT/dq - (d/dq (dT/dq_dot)) q_dot

with w = J(q) q_dot the "quasi-velocities" [u1, v1, r1, u2, v2, r2, U_C1..U_CN, V_C1..V_CN]
(ship-frame velocities of both ships, segment-frame velocities of the nodes), the kinetic energy
T = (1/2) sum_k D_k w_k^2 with D = [M_x1, M_y1, I_z1, M_x2, M_y2, I_z2, m_i, (1 + k_F) m_i],
M = J^T diag(D) J, and F the forces conjugate to w: MMG hull, propeller and rudder forces on the
tug (eqs. (14)-(24)), hull forces on the barge, line drag (eq. (5)). J, dT/dq and the velocity
terms come from ``jax`` autodiff. The line tension is a constraint force: it never appears as an
unknown, and it is recovered afterwards from each ship's MMG equations (6)-(7) (``tensions``).

With anisotropic added mass, Lagrange's equations of a rigid body contain the Munk moment
-(M_y - M_x) u v; the MMG equations (6)-(8) do not (it is inside N'v), so the forces F include
the cancelling moment of ``hull_mmg.munk_correction``. The resulting ship equations are exactly
eqs. (6)-(8) with the towline force and moment of eqs. (9)-(11) (tested in tests/).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import Array

from towjax.params import TowingSystem
from towjax.physics.controllers import autopilot_command, steering_rate
from towjax.physics.hull_mmg import hull_forces, munk_correction
from towjax.physics.propeller import propeller_surge_force
from towjax.physics.rudder import rudder_forces
from towjax.physics.towline_lumped_mass import (
    node_drag,
    node_frame_velocities,
    node_inertias,
    node_mass,
    node_positions,
    node_velocities,
    segment_length,
)


class TowState(eqx.Module):
    """State of the coupled system.

    ``q`` (N + 5,) generalised coordinates (see module docstring) [m, rad];
    ``q_dot`` (N + 5,) their rates [m/s, rad/s]; ``rudder_angle`` () the tug's delta1 [rad],
    positive to turn to starboard.
    """

    q: Array
    q_dot: Array
    rudder_angle: Array


def n_coordinates(system: TowingSystem) -> int:
    """Number of generalised coordinates, N + 5."""
    return system.towline.n_nodes + 5


def _split(system: TowingSystem, q: Array) -> tuple[Array, Array, Array, Array, Array]:
    N = system.towline.n_nodes
    return q[0], q[1], q[2], q[3 : 4 + N], q[4 + N]


def positions(system: TowingSystem, q: Array) -> dict[str, Array]:
    """Earth-frame positions [m]: tug CG, tow points, line nodes (N+1,), barge CG."""
    X1, Y1, psi1, theta, psi2 = _split(system, q)
    X0 = X1 + system.tow_point_tug * jnp.cos(psi1)
    Y0 = Y1 + system.tow_point_tug * jnp.sin(psi1)
    Xn, Yn = node_positions(system.towline, X0, Y0, theta)
    N = system.towline.n_nodes
    X2 = Xn[N] - system.tow_point_barge * jnp.cos(psi2)
    Y2 = Yn[N] - system.tow_point_barge * jnp.sin(psi2)
    return {"X1": X1, "Y1": Y1, "X0": X0, "Y0": Y0, "X_nodes": Xn, "Y_nodes": Yn, "X2": X2, "Y2": Y2}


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


def inertias(system: TowingSystem) -> Array:
    """D, shape (6 + 2N,): the diagonal inertia conjugate to ``quasi_velocities`` [kg, kg m^2]."""
    N = system.towline.n_nodes
    Mx1, My1, Iz1 = system.tug.virtual_masses(system.rho)
    Mx2, My2, Iz2 = system.barge.virtual_masses(system.rho)
    m_axial, m_normal = node_inertias(system.towline)
    ones = jnp.ones((N,))
    return jnp.concatenate([jnp.stack([Mx1, My1, Iz1, Mx2, My2, Iz2]), m_axial * ones, m_normal * ones])


def kinetic_energy(system: TowingSystem, q: Array, q_dot: Array) -> Array:
    """T = (1/2) sum D_k w_k^2 [J], ships with added masses, nodes with normal added mass."""
    w = quasi_velocities(system, q, q_dot)
    return 0.5 * jnp.sum(inertias(system) * w * w)


def tug_hydrodynamic_forces(system: TowingSystem, w: Array, rudder_angle: Array) -> Array:
    """(X, Y, N) on the tug [N, N, N m]: hull + propeller + rudder, eq. (14)."""
    u1, v1, r1 = w[0], w[1], w[2]
    XH, YH, NH = hull_forces(system.tug, system.rho, u1, v1, r1)
    XP = propeller_surge_force(system.propeller, system.rho, u1)
    XR, YR, NR = rudder_forces(system.rudder, system.propeller, system.rho, system.tug.length, u1, v1, r1, rudder_angle)
    return jnp.stack([XH + XP + XR, YH + YR, NH + NR])


def barge_hydrodynamic_forces(system: TowingSystem, w: Array) -> Array:
    """(X, Y, N) on the unpropelled towed ship [N, N, N m]: hull forces only."""
    return jnp.stack(hull_forces(system.barge, system.rho, w[3], w[4], w[5]))


def generalised_forces_w(system: TowingSystem, w: Array, rudder_angle: Array) -> Array:
    """F conjugate to w, shape (6 + 2N,): MMG forces (+ Munk correction) and line drag."""
    N = system.towline.n_nodes
    if not system.hydrodynamics:
        return jnp.zeros_like(w)
    f1 = tug_hydrodynamic_forces(system, w, rudder_angle)
    f2 = barge_hydrodynamic_forces(system, w)
    f1 = f1.at[2].add(munk_correction(system.tug, system.rho, w[0], w[1]))
    f2 = f2.at[2].add(munk_correction(system.barge, system.rho, w[3], w[4]))
    F_C, R_C = node_drag(system.towline, system.rho, w[6 : 6 + N], w[6 + N :])
    return jnp.concatenate([f1, f2, F_C, R_C])


def accelerations_lagrange(system: TowingSystem, state: TowState) -> tuple[Array, Array, Array]:
    """(q_ddot, w, F): generalised accelerations from Lagrange's equations (module docstring).

    Dense: builds the (N+5) x (N+5) mass matrix by autodiff and solves it by Cholesky, O(N^3).
    The reference formulation; ``accelerations`` (O(N)) is the one the simulations use.
    """
    q, qd = state.q, state.q_dot
    D = inertias(system)

    def vel(qd_: Array) -> Array:
        return quasi_velocities(system, q, qd_)

    w = vel(qd)
    J = jax.jacfwd(vel)(qd)  # (6 + 2N, N + 5), exact since w is linear in q_dot
    M = J.T @ (D[:, None] * J)

    def momentum(q_: Array) -> Array:  # dT/dq_dot at fixed q_dot
        J_ = jax.jacfwd(lambda v: quasi_velocities(system, q_, v))(qd)
        return J_.T @ (D * (J_ @ qd))

    _, dp_dq_qd = jax.jvp(momentum, (q,), (qd,))
    dT_dq = jax.grad(kinetic_energy, argnums=1)(system, q, qd)
    F = generalised_forces_w(system, w, state.rudder_angle)
    rhs = J.T @ F + dT_dq - dp_dq_qd
    qdd = jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(M), rhs)
    return qdd, w, F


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


def rudder_command(system: TowingSystem, state: TowState) -> Array:
    """Autopilot command delta_cmd [rad], eq. (25), from the tug heading and yaw rate."""
    return autopilot_command(system.autopilot, state.q[2], state.q_dot[2])


def vector_field(t: Array, state: TowState, system: TowingSystem) -> TowState:
    """diffrax vector field dy/dt = f(t, y, args) of the coupled system (args = system)."""
    del t
    qdd, _ = accelerations(system, state)
    delta_rate = steering_rate(system.rudder, state.rudder_angle, rudder_command(system, state))
    return TowState(q=state.q_dot, q_dot=qdd, rudder_angle=delta_rate)


def vector_field_lagrange(t: Array, state: TowState, system: TowingSystem) -> TowState:
    """``vector_field`` with the dense Lagrangian accelerations (reference; O(N^3))."""
    del t
    qdd, _, _ = accelerations_lagrange(system, state)
    delta_rate = steering_rate(system.rudder, state.rudder_angle, rudder_command(system, state))
    return TowState(q=state.q_dot, q_dot=qdd, rudder_angle=delta_rate)


def ship_frame_line_forces(system: TowingSystem, state: TowState) -> tuple[Array, Array]:
    """Towline force and moment on each ship in its own frame, from eqs. (6)-(8) solved for them.

    Uses the Lagrangian accelerations (``accelerations_lagrange``): the force is what the ship's
    MMG equations need to move as the Lagrangian chain moves it (a check of eqs. (9)-(11)).

    Returns (tug, barge), each shape (3,): (F_Tx [N], F_Ty [N], M_Tz [N m]). For the tug these
    are eqs. (9)-(11); M_Tz = l_T F_Ty holds by construction of the chain (tested).
    """
    qdd, w, F = accelerations_lagrange(system, state)
    _, w_dot = jax.jvp(lambda q_, v_: quasi_velocities(system, q_, v_), (state.q, state.q_dot), (state.q_dot, qdd))
    out = []
    for k, hull in ((0, system.tug), (3, system.barge)):
        Mx, My, Iz = hull.virtual_masses(system.rho)
        u, v, r = w[k], w[k + 1], w[k + 2]
        ud, vd, rd = w_dot[k], w_dot[k + 1], w_dot[k + 2]
        fx, fy = F[k], F[k + 1]
        fn = F[k + 2] - (munk_correction(hull, system.rho, u, v) if system.hydrodynamics else 0.0)
        out.append(jnp.stack([Mx * ud - My * v * r - fx, My * vd + Mx * u * r - fy, Iz * rd - fn]))
    return out[0], out[1]


def outputs(system: TowingSystem, state: TowState) -> dict[str, Array]:
    """Derived channels saved along a run (SI units, radians), one scalar each.

    X1, Y1, psi1, u1, v1, r1, delta1 (tug); X2, Y2, psi2, u2, v2, r2 (barge);
    tension_tug, tension_barge [N]: tension of the first and last segment (positive = taut; the
    rigid-segment model can also carry compression, which shows as a negative value).
    """
    pos = positions(system, state.q)
    w = quasi_velocities(system, state.q, state.q_dot)
    _, tension = accelerations(system, state)
    return {
        "X1": pos["X1"], "Y1": pos["Y1"], "psi1": state.q[2],
        "u1": w[0], "v1": w[1], "r1": w[2], "delta1": state.rudder_angle,
        "X2": pos["X2"], "Y2": pos["Y2"], "psi2": state.q[-1],
        "u2": w[3], "v2": w[4], "r2": w[5],
        "tension_tug": tension[0],
        "tension_barge": tension[-1],
    }  # fmt: skip


def straight_towing_speed(system: TowingSystem, iterations: int = 40) -> Array:
    """Speed U [m/s] of steady straight towing, rudder amidships, line straight behind the tug.

    Solves X_P(U) + X_H,tug(U) + X_H,barge(U) + sum F_C(U) = 0 by Newton's method (fixed
    iteration count, differentiable); the propeller's thrust falls with U and the resistances rise, so the root
    is unique.
    """
    N = system.towline.n_nodes

    def surplus(U: Array) -> Array:
        w = jnp.concatenate([jnp.stack([U, 0.0, 0.0, U, 0.0, 0.0]), U * jnp.ones((N,)), jnp.zeros((N,))])
        F = generalised_forces_w(system, w, jnp.zeros(()))
        return F[0] + F[3] + jnp.sum(F[6 : 6 + N])

    def newton(_: int, U: Array) -> Array:
        f, df = jax.value_and_grad(surplus)(U)
        return jnp.clip(U - f / df, 0.05, 30.0)

    return jax.lax.fori_loop(0, iterations, newton, jnp.asarray(3.0, dtype=float))


def initial_state(
    system: TowingSystem,
    speed: Array | float,
    line_angle: Array | float = 0.0,
    psi1: Array | float = 0.0,
    psi2: Array | float = 0.0,
) -> TowState:
    """Tug CG at the origin, every segment at ``line_angle`` to X [rad], rigid-body translation.

    All bodies move with ``speed`` [m/s] along X (theta_dot = 0, r = 0), headings ``psi1``,
    ``psi2`` [rad], rudder amidships. With ``line_angle`` = 10 deg this is section 4.4's start.
    """
    n = n_coordinates(system)
    N = system.towline.n_nodes
    theta = jnp.full((N + 1,), jnp.asarray(line_angle, dtype=float))
    q = jnp.concatenate([jnp.zeros((2,)), jnp.reshape(jnp.asarray(psi1, dtype=float), (1,)), theta,
                         jnp.reshape(jnp.asarray(psi2, dtype=float), (1,))])  # fmt: skip
    q_dot = jnp.zeros((n,)).at[0].set(jnp.asarray(speed, dtype=float))
    return TowState(q=q, q_dot=q_dot, rudder_angle=jnp.zeros(()))
