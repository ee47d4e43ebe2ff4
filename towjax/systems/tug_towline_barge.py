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
    node_positions,
    node_velocities,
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


def accelerations(system: TowingSystem, state: TowState) -> tuple[Array, Array, Array]:
    """(q_ddot, w, F): generalised accelerations from Lagrange's equations (module docstring)."""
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


def rudder_command(system: TowingSystem, state: TowState) -> Array:
    """Autopilot command delta_cmd [rad], eq. (25), from the tug heading and yaw rate."""
    return autopilot_command(system.autopilot, state.q[2], state.q_dot[2])


def vector_field(t: Array, state: TowState, system: TowingSystem) -> TowState:
    """diffrax vector field dy/dt = f(t, y, args) of the coupled system (args = system)."""
    del t
    qdd, _, _ = accelerations(system, state)
    delta_rate = steering_rate(system.rudder, state.rudder_angle, rudder_command(system, state))
    return TowState(q=state.q_dot, q_dot=qdd, rudder_angle=delta_rate)


def ship_frame_line_forces(system: TowingSystem, state: TowState) -> tuple[Array, Array]:
    """Towline force and moment on each ship in its own frame, from eqs. (6)-(8) solved for them.

    Returns (tug, barge), each shape (3,): (F_Tx [N], F_Ty [N], M_Tz [N m]). For the tug these
    are eqs. (9)-(11); M_Tz = l_T F_Ty holds by construction of the chain (tested).
    """
    qdd, w, F = accelerations(system, state)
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
    tension_tug, tension_barge [N]: magnitude of the line force at each tow point.
    """
    pos = positions(system, state.q)
    w = quasi_velocities(system, state.q, state.q_dot)
    f_tug, f_barge = ship_frame_line_forces(system, state)
    return {
        "X1": pos["X1"], "Y1": pos["Y1"], "psi1": state.q[2],
        "u1": w[0], "v1": w[1], "r1": w[2], "delta1": state.rudder_angle,
        "X2": pos["X2"], "Y2": pos["Y2"], "psi2": state.q[-1],
        "u2": w[3], "v2": w[4], "r2": w[5],
        "tension_tug": jnp.hypot(f_tug[0], f_tug[1]),
        "tension_barge": jnp.hypot(f_barge[0], f_barge[1]),
    }  # fmt: skip


def straight_towing_speed(system: TowingSystem, iterations: int = 40) -> Array:
    """Speed U [m/s] of steady straight towing, rudder amidships, line straight behind the tug.

    Solves X_P(U) + X_H,tug(U) + X_H,barge(U) + sum F_C(U) = 0 by Newton's method (unrolled,
    differentiable); the propeller's thrust falls with U and the resistances rise, so the root
    is unique.
    """
    N = system.towline.n_nodes

    def surplus(U: Array) -> Array:
        w = jnp.concatenate([jnp.stack([U, 0.0, 0.0, U, 0.0, 0.0]), U * jnp.ones((N,)), jnp.zeros((N,))])
        F = generalised_forces_w(system, w, jnp.zeros(()))
        return F[0] + F[3] + jnp.sum(F[6 : 6 + N])

    U = jnp.asarray(3.0)
    for _ in range(iterations):
        f, df = jax.value_and_grad(surplus)(U)
        U = jnp.clip(U - f / df, 0.05, 30.0)
    return U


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
