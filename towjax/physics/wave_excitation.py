"""First-order wave excitation on a body from a hydrodynamic database, in the time domain.

For a body at north x, east y [m] with heading psi [rad] and velocity (V_N, V_E) [m/s] over ground,
in a sea of components j (``WaveComponents``: amplitude a_j, frequency w_j, wavenumber k_j,
phase phi_j, travel-to direction mu_j), the force on the body at time t is

    f_i(t) = sum_j a_j Re( F_i(w_e,j, beta_j) exp(i theta_j) )
    theta_j = w_j t - k_j (x cos mu_j + y sin mu_j) + phi_j      (the wave's phase at the reference point)
    w_e,j = w_j - k_j (V_N cos mu_j + V_E sin mu_j)               (encounter frequency)
    beta_j = mu_j - psi                                           (relative heading, 0 following, pi head)

with F_i the database's excitation transfer function (``towjax.hydro.database``: Froude-Krylov +
diffraction per unit amplitude, body axes x forward, y starboard, z down, about the reference
point, DOFs surge..yaw), interpolated bilinearly in frequency and heading (real and imaginary
parts) and evaluated at the encounter frequency (the usual forward-speed approximation of a
zero-speed database; Fossen 2011, Handbook of Marine Craft Hydrodynamics, section 10.2). Since
the body's position enters theta_j, the force oscillates at the encounter frequency as it moves.
The hulls are port-starboard symmetric: F_i(w, -beta) = s_i F_i(w, beta), s = (1, -1, 1, -1, 1, -1)
(sway, roll, yaw change sign). |w_e| is used for an overtaken component (w_e < 0, F(-w) = conj F(w)).
Frequencies outside the table are clamped to its ends inside the compiled program; check them
beforehand with ``towjax.hydro.database.check_frequencies``.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from towjax.hydro.database import HydroDatabase
from towjax.physics.wave_kinematics import WaveComponents

__all__ = ["MIRROR", "diffraction_speed_moment", "diffraction_transfer", "excitation_transfer", "wave_excitation_force"]

MIRROR = (1.0, -1.0, 1.0, -1.0, 1.0, -1.0)  # F_i(w, -beta) = MIRROR_i F_i(w, beta)


def _bracket(grid: Array, x: Array) -> tuple[Array, Array]:
    """Lower index i0 (clamped to [0, n - 2]) and weight in [0, 1] of ``x`` in the increasing ``grid``."""
    n = grid.shape[0]
    xc = jnp.clip(x, grid[0], grid[-1])
    i0 = jnp.clip(jnp.searchsorted(grid, xc, side="right") - 1, 0, n - 2)
    w = (xc - grid[i0]) / (grid[i0 + 1] - grid[i0])
    return i0, w


def excitation_transfer(db: HydroDatabase, omega: ArrayLike, beta: ArrayLike) -> Array:
    """F(w, beta) (..., 6) complex [N/m, N m/m]: the database's excitation at frequencies ``omega``
    (...) [rad/s] (|omega| with the conjugate for omega < 0) and relative headings ``beta`` (...)
    [rad] (any angle; wrapped, mirrored for beta < 0), bilinear in (w, beta) (module docstring)."""
    return _transfer(db, omega, beta, diffraction=False)


def diffraction_transfer(db: HydroDatabase, omega: ArrayLike, beta: ArrayLike) -> Array:
    """F_D = F - F_FK (..., 6) complex [N/m, N m/m]: the diffraction part of the excitation (the
    database's ``froude_krylov`` table removed), interpolated as ``excitation_transfer`` (bilinear, so
    the difference of the two interpolations: four corners of each table, not the tables' difference)."""
    if db.froude_krylov_re is None or db.froude_krylov_im is None:
        raise ValueError(f"hull: the database {db.hull!r} has no froude_krylov table (python -m "
                         "towjax.hydro.make_db --froude-krylov-only adds it)")  # fmt: skip
    return _transfer(db, omega, beta, diffraction=True)


def _transfer(db: HydroDatabase, omega: ArrayLike, beta: ArrayLike, *, diffraction: bool) -> Array:
    omega, beta = jnp.broadcast_arrays(jnp.asarray(omega, dtype=float), jnp.asarray(beta, dtype=float))
    wrapped = jnp.angle(jnp.exp(1j * beta))  # (-pi, pi]
    i0, tw = _bracket(db.frequency, jnp.abs(omega))
    j0, tb = _bracket(db.heading, jnp.abs(wrapped))
    tw, tb = tw[..., None], tb[..., None]

    def corners(table: Array) -> Array:
        return ((1 - tw) * (1 - tb) * table[i0, j0] + tw * (1 - tb) * table[i0 + 1, j0]
                + (1 - tw) * tb * table[i0, j0 + 1] + tw * tb * table[i0 + 1, j0 + 1])  # fmt: skip

    re, im = corners(db.excitation_re), corners(db.excitation_im)
    if diffraction:
        re, im = re - corners(db.froude_krylov_re), im - corners(db.froude_krylov_im)
    sign = jnp.where(wrapped[..., None] < 0, jnp.asarray(MIRROR), 1.0)
    return re * sign + 1j * (im * sign * jnp.where(omega[..., None] < 0, -1.0, 1.0))


def _phases(
    waves: WaveComponents, t: ArrayLike, x: ArrayLike, y: ArrayLike, heading: ArrayLike, vn: ArrayLike, ve: ArrayLike
) -> tuple[Array, Array, Array]:
    """(theta_j, w_e,j, beta_j) (..., N) of the module docstring for a body at (x, y) with heading
    ``heading`` moving at (vn, ve), the body arguments (...) broadcast against the components (N,)."""
    t, x, y, psi, vn, ve = (jnp.asarray(v, dtype=float)[..., None] for v in (t, x, y, heading, vn, ve))
    cos_mu, sin_mu = jnp.cos(waves.direction), jnp.sin(waves.direction)
    k = waves.wavenumber
    theta = waves.frequency * t - k * (x * cos_mu + y * sin_mu) + waves.phase
    omega_e = waves.frequency - k * (vn * cos_mu + ve * sin_mu)
    return theta, omega_e, waves.direction - psi


def wave_excitation_force(
    db: HydroDatabase,
    waves: WaveComponents,
    t: ArrayLike,
    x: ArrayLike = 0.0,
    y: ArrayLike = 0.0,
    heading: ArrayLike = 0.0,
    velocity_north: ArrayLike = 0.0,
    velocity_east: ArrayLike = 0.0,
) -> Array:
    """Wave excitation f (..., 6) [N, N m] in body axes about the reference point (module
    docstring) at time ``t`` [s] for a body at north ``x``, east ``y`` [m], ``heading`` psi [rad],
    moving at (``velocity_north``, ``velocity_east``) [m/s]; body arguments (...) broadcast with
    the components' leading axes, components on the last axis (N,)."""
    theta, omega_e, beta = _phases(waves, t, x, y, heading, velocity_north, velocity_east)
    transfer = excitation_transfer(db, omega_e, beta)  # (..., N, 6)
    phasor = waves.amplitude * jnp.exp(1j * theta)  # (..., N)
    return jnp.real(jnp.sum(transfer * phasor[..., None], axis=-2))


def diffraction_speed_moment(
    db: HydroDatabase,
    waves: WaveComponents,
    t: ArrayLike,
    speed: ArrayLike,
    x: ArrayLike = 0.0,
    y: ArrayLike = 0.0,
    heading: ArrayLike = 0.0,
    velocity_north: ArrayLike = 0.0,
    velocity_east: ArrayLike = 0.0,
) -> Array:
    """The forward-speed term of the diffraction pitch moment (..., 6) [N m] (Salvesen, Tuck &
    Faltinsen 1970, without end terms; heave down, pitch bow up): a strip's diffraction force is
    that of the water's motion relative to it, -(d/dt - U d/dx)[m w_wave], whose moment about the
    reference point gains -U times the time integral of the heave diffraction force,

        f_5 = -U sum_j a_j Re( F_D,3(w_e,j, beta_j) exp(i theta_j) / (i w_e,j) )

    (theta_j, w_e,j, beta_j as ``wave_excitation_force``; F_D = ``diffraction_transfer``), at the
    forward speed ``speed`` [m/s]; the other five entries are zero."""
    theta, omega_e, beta = _phases(waves, t, x, y, heading, velocity_north, velocity_east)
    heave = diffraction_transfer(db, omega_e, beta)[..., 2]  # (..., N)
    moment = -jnp.asarray(speed) * jnp.real(jnp.sum(waves.amplitude * heave * jnp.exp(1j * theta) / (1j * omega_e),
                                                    axis=-1))  # fmt: skip
    zero = jnp.zeros_like(moment)
    return jnp.stack([zero, zero, zero, zero, moment, zero], axis=-1)
