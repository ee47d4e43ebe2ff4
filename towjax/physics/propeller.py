"""Tug propellers, eq. (18) of Fitriadhy & Yasukawa (2011): X_P = (1 - t1) sum rho n^2 D^4 K_T(J).

The paper leaves K_T(J), the wake fraction w_p and the thrust deduction t1 open. towjax uses
the open-water curve of the MMG standard method (Yasukawa & Yoshimura 2015, KVLCC2 propeller),
K_T,std(x) = 0.2931 - 0.2753 x - 0.1359 x^2, and represents the pitch setting of the CPP by
evaluating it at x = J / p: K_T(J) = K_T,std(J / p). The pitch factor p is calibrated so that
the tug alone holds its design speed (7 kn at 300 rpm, section 4.1), see ``calibrate_pitch``.
The slip ratio of the rudder inflow model (eq. (24)) is measured against the zero-thrust
advance ratio of that curve, s = 1 - J / J0, J0 = p x0, K_T,std(x0) = 0.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array

from towjax.params import Hull, Propeller


def advance_ratio(prop: Propeller, u: Array) -> Array:
    """J = u (1 - w_p) / (n D) [-] for surge speed ``u`` [m/s] of the tug."""
    return u * (1.0 - prop.wake_fraction) / (prop.revolutions_per_second() * prop.diameter)


def thrust_coefficient(prop: Propeller, J: Array) -> Array:
    """K_T(J) = kt0 + kt1 (J/p) + kt2 (J/p)^2."""
    x = J / prop.pitch_factor
    return prop.kt0 + prop.kt1 * x + prop.kt2 * x * x


def zero_thrust_advance_ratio(prop: Propeller) -> Array:
    """J0 with K_T(J0) = 0 (positive root), the hydrodynamic pitch ratio of the set pitch."""
    a, b, c = prop.kt2, prop.kt1, prop.kt0
    x0 = (-b - jnp.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)
    return prop.pitch_factor * x0


def slip_ratio(prop: Propeller, J: Array) -> Array:
    """s = 1 - J / J0 (0 at zero thrust, 1 at bollard pull)."""
    return 1.0 - J / zero_thrust_advance_ratio(prop)


def propeller_surge_force(prop: Propeller, rho: Array, u: Array) -> Array:
    """X_P [N] of all propellers, eq. (18), for tug surge speed ``u`` [m/s]."""
    n = prop.revolutions_per_second()
    J = advance_ratio(prop, u)
    return (1.0 - prop.thrust_deduction) * prop.count * rho * n * n * prop.diameter**4 * thrust_coefficient(prop, J)


def calibrate_pitch(prop: Propeller, hull: Hull, rho: Array, speed: Array) -> Array:
    """Pitch factor p so that X_P(speed) balances the tug's straight-ahead resistance.

    Straight running at ``speed`` [m/s] with the rudder amidships: X_P = -X'uu (1/2) rho L d U^2.
    Solves K_T,std(J / p) = K_T,req for p in closed form (positive root of the quadratic).
    """
    n = prop.revolutions_per_second()
    resistance = -hull.Xuu * 0.5 * rho * hull.length * hull.draft * speed**2
    kt_required = resistance / ((1.0 - prop.thrust_deduction) * prop.count * rho * n * n * prop.diameter**4)
    a, b, c = prop.kt2, prop.kt1, prop.kt0 - kt_required
    x = (-b - jnp.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)
    J = speed * (1.0 - prop.wake_fraction) / (n * prop.diameter)
    return J / x
