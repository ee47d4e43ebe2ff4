"""Twin rudders of the tug, eqs. (19)-(24) of Fitriadhy & Yasukawa (2011).

X_R = -(1 - t_R) sum F_N sin(delta),  Y_R = -(1 + a_H) sum F_N cos(delta),
N_R = -(x_R + a_H x_H) sum F_N cos(delta),  F_N = (1/2) rho A_R U_R^2 f_alpha sin(alpha_R),
U_R = sqrt(u_R^2 + v_R^2),  alpha_R = delta - atan(v_R / u_R),  v_R = U gamma_R beta_R,
beta_R = beta - l'_R r',  u_R from Yoshimura & Nomoto (1978), eq. (24):
u_R = eps u (1 - w_p) sqrt(1 - 2 (1 - eta kappa) s + (1 - eta kappa (2 - kappa)) s^2) / (1 - s)
(``Rudder.race_inflow`` = 1; = 0 keeps only the hull's wake, u_R = eps u (1 - w_p)).

Positive delta turns the ship to starboard (Y_R < 0, N_R > 0). With s = 1 - J / J_ref the factor
u (1 - w_p) / (1 - s) equals n D J_ref (J_ref of ``propeller.race_reference_advance_ratio``),
which is how it is evaluated here (finite at bollard pull).
Both rudders see the same inflow (the paper's twin-rudder sums are taken as twice one rudder).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jax import Array

from towjax.physics.propeller import (
    Propeller,
    advance_ratio,
    effective_pitch,
    race_reference_advance_ratio,
    slip_ratio,
)


class Rudder(eqx.Module):
    """Twin rudders of the tug with the steering machine (Table 3, eqs. (19)-(24)).

    ``area`` [m^2] of one rudder; ``max_angle`` [rad]; ``max_rate`` [rad/s] (2 deg/s in the
    paper); ``time_constant`` [s] of the first-order steering machine before the rate limit.
    ``kappa`` is the propeller-flow correction of eq. (24) (0.6 / epsilon). ``race_inflow``
    1.0: the rudders sit in the propeller race, u_R of eq. (24); 0.0: they see the hull's wake
    only, u_R = epsilon u (1 - w_p) (``physics.rudder``; a leaf so both readings batch together).
    """

    area: Array
    f_alpha: Array
    tR: Array
    aH: Array
    xH_prime: Array
    xR_prime: Array
    epsilon: Array
    gammaR: Array
    lR_prime: Array
    eta: Array
    kappa: Array
    max_angle: Array
    max_rate: Array
    time_constant: Array
    race_inflow: Array
    count: int = eqx.field(static=True, default=2)


def rudder_inflow(
    rudder: Rudder,
    prop: Propeller,
    ship_length: Array,
    u: Array,
    v: Array,
    r: Array,
    rho: Array | None = None,
    operating_point: tuple[Array, Array] | None = None,
) -> tuple[Array, Array]:
    """(u_R, v_R) [m/s], the longitudinal and lateral inflow to the rudder, eqs. (23)-(24).

    ``race_inflow`` = 1: u_R of eq. (24) at the pitch the propellers run at (the engine limit
    needs ``rho`` [kg/m^3]; without it the set pitch); 0: u_R = epsilon u (1 - w_p), the hull's
    wake without the propeller's acceleration (eq. (24) at s = 0). ``operating_point``: (J, p) of
    ``propeller.propeller_operating_point`` at ``u`` where the caller has it (the same numbers).
    """
    if operating_point is not None:
        J, pitch = operating_point
    else:
        J = advance_ratio(prop, u)
        pitch = prop.pitch_factor if rho is None else effective_pitch(prop, rho, J)
    s = slip_ratio(prop, J, pitch)
    ek = rudder.eta * rudder.kappa
    root = jnp.sqrt(1.0 - 2.0 * (1.0 - ek) * s + (1.0 - ek * (2.0 - rudder.kappa)) * s * s)
    n = prop.revolutions_per_second()
    u_race = rudder.epsilon * n * prop.diameter * race_reference_advance_ratio(prop, pitch) * root
    u_wake = rudder.epsilon * u * (1.0 - prop.wake_fraction)
    u_R = jnp.where(rudder.race_inflow > 0.5, u_race, u_wake)
    U = jnp.sqrt(u * u + v * v + 1e-12)
    beta = jnp.arctan2(-v, u)
    # v_R = U gamma_R (beta - l'_R r'), with U r' = r L
    v_R = rudder.gammaR * (U * beta - rudder.lR_prime * r * ship_length)
    return u_R, v_R


def rudder_forces(
    rudder: Rudder,
    prop: Propeller,
    rho: Array,
    ship_length: Array,
    u: Array,
    v: Array,
    r: Array,
    delta: Array,
    operating_point: tuple[Array, Array] | None = None,
) -> tuple[Array, Array, Array]:
    """(X_R, Y_R, N_R) [N, N, N m] of all rudders in the tug frame, rudder angle ``delta`` [rad];
    ``operating_point`` as ``rudder_inflow``."""
    u_R, v_R = rudder_inflow(rudder, prop, ship_length, u, v, r, rho, operating_point)
    alpha_R = delta - jnp.arctan2(v_R, u_R)
    F_N = rudder.count * 0.5 * rho * rudder.area * (u_R * u_R + v_R * v_R) * rudder.f_alpha * jnp.sin(alpha_R)
    x_R = rudder.xR_prime * ship_length
    x_H = rudder.xH_prime * ship_length
    return (
        -(1.0 - rudder.tR) * F_N * jnp.sin(delta),
        -(1.0 + rudder.aH) * F_N * jnp.cos(delta),
        -(x_R + rudder.aH * x_H) * F_N * jnp.cos(delta),
    )
