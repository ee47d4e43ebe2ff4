"""The main catenary and depressor of a two-stage tow as a translating spherical pendulum whose
pivot follows the sea surface (section V.D of the two-stage towfish paper, seed 004).

The ship (the pivot) moves at the tow speed U along the inertial x axis (north) and follows the
surface particle motion of the waves at its position unattenuated (the paper's worst case): for
the components of ``towjax.physics.wave_kinematics.WaveComponents`` (amplitude a_j, frequency w_j,
wavenumber k_j, phase phi_j, direction mu_j travelling TO), with the phase at the moving pivot
theta_j = w_ej t + phi_j, w_ej = w_j - k_j U cos(mu_j) (encounter frequency), deep-water
particle displacement at the surface (Faltinsen 1990, Table 2.1):

    horizontal a_j sin(theta_j) along mu_j,   vertical a_j cos(theta_j) up (-z in NED).

The depressor (mass m, position r, NED) hangs from the pivot P(t) on a rigid massless link of
length l (the main catenary): m r_ddot = F + lambda d_hat, d = r - P, with lambda from the
constraint g = (|d|^2 - l^2) / 2 = 0 enforced at the acceleration level with Baumgarte
stabilisation, g_ddot + 2 a g_dot + b^2 g = 0 (Baumgarte 1972, Comput. Methods Appl. Mech. Eng. 1):

    lambda = -m (|d_dot|^2 + d . (F/m - P_ddot) + 2 a d . d_dot + b^2 g) / |d|,   tension = -lambda.

Cartesian coordinates with a constraint force have no coordinate singularity (the pendulum may
hang straight down at zero speed).
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from towjax.physics.wave_kinematics import WaveComponents

__all__ = ["constrained_acceleration", "link_drag", "surface_pivot_motion"]


def surface_pivot_motion(waves: WaveComponents, speed: ArrayLike, t: ArrayLike) -> tuple[Array, Array, Array]:
    """(position, velocity, acceleration) (3,) each, NED [m, m/s, m/s^2], of a pivot moving at
    ``speed`` U [m/s] north and following the surface particle motion (module docstring)."""
    U = jnp.asarray(speed)
    we = waves.frequency - waves.wavenumber * U * jnp.cos(waves.direction)
    theta = we * t + waves.phase
    a, c, s = waves.amplitude, jnp.cos(waves.direction), jnp.sin(waves.direction)
    sin_t, cos_t = jnp.sin(theta), jnp.cos(theta)
    pos = jnp.stack([U * t + jnp.sum(a * sin_t * c), jnp.sum(a * sin_t * s), -jnp.sum(a * cos_t)])
    vel = jnp.stack([U + jnp.sum(a * we * cos_t * c), jnp.sum(a * we * cos_t * s), jnp.sum(a * we * sin_t)])
    acc = jnp.stack([-jnp.sum(a * we**2 * sin_t * c), -jnp.sum(a * we**2 * sin_t * s), jnp.sum(a * we**2 * cos_t)])
    return pos, vel, acc


def link_drag(d: ArrayLike, velocity: ArrayLike, density: ArrayLike, drag_area_normal: ArrayLike) -> Array:
    """Normal drag [N] of the main catenary lumped at the depressor: -rho/2 C_dA |v_n| v_n with
    v_n the velocity ``velocity`` [m/s] (relative to the water) normal to the link ``d``
    (cross-flow principle, Hoerner 1965 ch. 3); ``drag_area_normal`` C_dA [m^2]."""
    d, v = jnp.asarray(d), jnp.asarray(velocity)
    n = d / jnp.sqrt(d @ d)
    vn = v - (v @ n) * n
    return -0.5 * density * drag_area_normal * jnp.sqrt(vn @ vn + 1e-12) * vn


def constrained_acceleration(
    r: ArrayLike,
    r_dot: ArrayLike,
    pivot: ArrayLike,
    pivot_vel: ArrayLike,
    pivot_acc: ArrayLike,
    mass: ArrayLike,
    force: ArrayLike,
    length: ArrayLike,
    baumgarte_a: ArrayLike = 2.0,
    baumgarte_b: ArrayLike = 2.0,
) -> tuple[Array, Array]:
    """(r_ddot [m/s^2] (3,), link tension [N]) of the depressor (module docstring); ``force`` (3,)
    every force but the link's [N], ``mass`` [kg] (added mass included), ``length`` l [m]."""
    d = jnp.asarray(r) - pivot
    dd = jnp.asarray(r_dot) - pivot_vel
    dist = jnp.sqrt(d @ d)
    g = 0.5 * (d @ d - length**2)
    lam = -mass * (dd @ dd + d @ (force / mass - pivot_acc) + 2.0 * baumgarte_a * (d @ dd) + baumgarte_b**2 * g) / dist
    return (force + lam * d / dist) / mass, -lam
