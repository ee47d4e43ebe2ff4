"""A rigid body in 6 DOF in an ideal fluid: Euler-angle kinematics, the generalised inertia with
added mass and coupling, Kirchhoff's equations of motion, weight and buoyancy with an offset CG.

Frames (the two-stage towfish paper of seed 004, section V): body frame at the centre of
buoyancy (CB), x_B forward along the hull's axis, y_B starboard, z_B down; inertial frame with
z_I along gravity (NED). Position X = [x, y, z] [m] of the body origin in the inertial frame,
attitude Phi = [phi, theta, psi] [rad] (roll, pitch, yaw; XYZ Euler angles as in Fossen 1994),
body velocities v = [u, v, w] [m/s], omega = [p, q, r] [rad/s].

Kinematics, eq. (2) of the paper: X_dot = J1(phi, theta, psi) v, Phi_dot = J2(phi, theta) omega.

Dynamics, eq. (3): with the 6x6 generalised inertia I = [[M, D^T], [D, J]] (M: mass times the
identity plus added mass; J: rigid-body plus added inertia about the CB; D: coupling from the CG
offset, m S(r_cg), plus hydrodynamic coupling), the momenta P = M v + D^T omega and
Pi = J omega + D v, and

    [v_dot; omega_dot] = I^-1 [P x omega + F_ext; Pi x omega + P x v + M_ext].

For a body in an unbounded ideal fluid these are Kirchhoff's equations (Lamb 1932, art. 124;
Leonard 1997, "Stability of a bottom-heavy underwater vehicle", Automatica 33), whose P x v
term is the inviscid (Munk) moment. All functions are pure jnp: arrays in, arrays out.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

__all__ = [
    "body_to_inertial", "euler_rates_matrix", "generalised_inertia", "gravity_wrench", "kirchhoff_accelerations",
    "skew", "spheroid_added_mass",
]  # fmt: skip


def skew(a: ArrayLike) -> Array:
    """S(a) (3, 3) with S(a) b = a x b."""
    a = jnp.asarray(a)
    z = jnp.zeros_like(a[0])
    return jnp.stack([jnp.stack([z, -a[2], a[1]]), jnp.stack([a[2], z, -a[0]]), jnp.stack([-a[1], a[0], z])])


def body_to_inertial(euler: ArrayLike) -> Array:
    """J1(phi, theta, psi) (3, 3) of eq. (2): body-frame vectors to the inertial frame (Fossen 1994, eq. 2.18)."""
    phi, theta, psi = euler[0], euler[1], euler[2]
    cf, sf, ct, st, cp, sp = jnp.cos(phi), jnp.sin(phi), jnp.cos(theta), jnp.sin(theta), jnp.cos(psi), jnp.sin(psi)
    return jnp.stack([
        jnp.stack([ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp]),
        jnp.stack([ct * sp, cf * cp + sf * st * sp, -sf * cp + cf * st * sp]),
        jnp.stack([-st, sf * ct, cf * ct]),
    ])  # fmt: skip


def euler_rates_matrix(euler: ArrayLike) -> Array:
    """J2(phi, theta) (3, 3) of eq. (2): Phi_dot = J2 omega (singular at theta = +-90 deg)."""
    phi, theta = euler[0], euler[1]
    cf, sf, ct, tt = jnp.cos(phi), jnp.sin(phi), jnp.cos(theta), jnp.tan(theta)
    one, zero = jnp.ones_like(phi), jnp.zeros_like(phi)
    return jnp.stack([
        jnp.stack([one, sf * tt, cf * tt]),
        jnp.stack([zero, cf, -sf]),
        jnp.stack([zero, sf / ct, cf / ct]),
    ])  # fmt: skip


def spheroid_added_mass(length: ArrayLike, diameter: ArrayLike, density: ArrayLike) -> tuple[Array, Array, Array]:
    """Added mass of a prolate spheroid (Lamb 1932, art. 373; Fossen 1994, section 2.4.1; Imlay 1961):
    (m_axial [kg], m_transverse [kg], I_transverse [kg m^2]) = (-X_udot, -Y_vdot = -Z_wdot,
    -M_qdot = -N_rdot), with e = sqrt(1 - (d/L)^2), alpha0 = 2 (1 - e^2)/e^3 (ln((1+e)/(1-e))/2 - e),
    beta0 = 1/e^2 - (1 - e^2)/(2 e^3) ln((1+e)/(1-e)), displaced mass m_f = rho pi L d^2 / 6:
    m_axial = alpha0/(2 - alpha0) m_f, m_transverse = beta0/(2 - beta0) m_f,
    I_transverse = e^4 (beta0 - alpha0) / ((2 - e^2)(2 e^2 - (2 - e^2)(beta0 - alpha0))) m_f (L^2 + d^2)/20.
    Roll added inertia of a body of revolution is zero."""
    L, d, rho = jnp.asarray(length), jnp.asarray(diameter), jnp.asarray(density)
    e = jnp.sqrt(1.0 - (d / L) ** 2)
    log = jnp.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e**2) / e**3 * (0.5 * log - e)
    beta0 = 1.0 / e**2 - (1.0 - e**2) / (2.0 * e**3) * log
    mf = rho * jnp.pi * L * d**2 / 6.0
    k_rot = e**4 * (beta0 - alpha0) / ((2.0 - e**2) * (2.0 * e**2 - (2.0 - e**2) * (beta0 - alpha0)))
    return alpha0 / (2.0 - alpha0) * mf, beta0 / (2.0 - beta0) * mf, k_rot * mf * (L**2 + d**2) / 20.0


def generalised_inertia(mass: ArrayLike, inertia_cb: ArrayLike, r_cg: ArrayLike, added: ArrayLike) -> Array:
    """I (6, 6) of eq. (3): rigid body of ``mass`` [kg] with inertia tensor ``inertia_cb`` (3, 3)
    [kg m^2] about the CB (the origin), CG at ``r_cg`` (3,) [m] in the body frame, plus the
    added-mass matrix ``added`` (6, 6) [kg, kg m, kg m^2] (symmetric, positive semidefinite). The
    rigid-body coupling is D = m S(r_cg) (angular momentum m r_cg x v; linear momentum m(v + omega x r_cg))."""
    m = jnp.asarray(mass)
    D = m * skew(r_cg)
    rigid = jnp.block([[m * jnp.eye(3), D.T], [D, jnp.asarray(inertia_cb)]])
    return rigid + jnp.asarray(added)


def kirchhoff_accelerations(
    inertia: ArrayLike, v: ArrayLike, omega: ArrayLike, force: ArrayLike, moment: ArrayLike
) -> tuple[Array, Array]:
    """(v_dot, omega_dot) of eq. (3): ``inertia`` I (6, 6), body velocities ``v``, ``omega`` (3,),
    external ``force`` [N] and ``moment`` [N m] about the CB (3,), body frame."""
    inertia = jnp.asarray(inertia)
    P = inertia[:3, :3] @ v + inertia[:3, 3:] @ omega
    Pi = inertia[3:, :3] @ v + inertia[3:, 3:] @ omega
    rhs = jnp.concatenate([jnp.cross(P, omega) + force, jnp.cross(Pi, omega) + jnp.cross(P, v) + moment])
    acc = jnp.linalg.solve(inertia, rhs)
    return acc[:3], acc[3:]


def gravity_wrench(euler: ArrayLike, weight: ArrayLike, buoyancy: ArrayLike, r_cg: ArrayLike) -> tuple[Array, Array]:
    """Weight and buoyancy in the body frame (section V.B): W = W J1^-1 z_I at the CG, B = -B J1^-1 z_I
    at the CB; force W - B [N] and moment r_cg x W [N m] about the CB. ``weight``, ``buoyancy`` [N]."""
    z_body = body_to_inertial(euler).T @ jnp.array([0.0, 0.0, 1.0])
    w = jnp.asarray(weight) * z_body
    return w - jnp.asarray(buoyancy) * z_body, jnp.cross(jnp.asarray(r_cg), w)
