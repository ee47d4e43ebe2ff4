"""The pigtail of a two-stage tow as a linear spring-damper along the line between its ends
(section V.D of the two-stage towfish paper, seed 004: "a linear spring-damper whose stiffness
is determined from variations in the hydrostatic cable profile and tension at varying speeds").

Stiffness: the chord stiffness of a shallow cable of length l under a tension H with a
distributed normal load q [N/m] (the drag on the float-buoyed, on average neutrally buoyant
pigtail), the elastic catenary of Irvine (1981, Cable Structures, section 2.2: dH/d(chord) =
12 H^3 / (q^2 l^3) for small sag) in series with the elastic stiffness EA / l:

    k = 1 / (q^2 l^3 / (12 H^3) + l / EA).

Its chord at that tension is l (1 - (q l)^2 / (24 H^2)) to first order in the sag (the same
theory), written here as l / (1 + (q l)^2 / (24 H^2)), equal to that order and positive for any
length (an assumption for long pigtails, beyond the small-sag theory); it sets the rest length of
the linear spring l_0 = chord - H / k, so that the spring carries the tension H at that chord:
F = H + k (|d| - chord). l_0 may be negative (a soft, long pigtail): the law is that linearisation.
Damping c = 2 zeta sqrt(k m) with a damping ratio zeta against a mass m (the towfish's
mass with its surge added mass); the paper gives no number (an assumption, documented).
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

__all__ = ["irvine_stiffness", "rest_length", "spring_damper_force"]


def irvine_stiffness(
    length: ArrayLike, tension: ArrayLike, normal_load: ArrayLike, axial_stiffness: ArrayLike
) -> Array:
    """k [N/m] (module docstring): ``length`` l [m], ``tension`` H [N], ``normal_load`` q [N/m],
    ``axial_stiffness`` EA [N]."""
    l, H, q = jnp.asarray(length), jnp.asarray(tension), jnp.asarray(normal_load)
    return 1.0 / (q**2 * l**3 / (12.0 * H**3) + l / axial_stiffness)


def rest_length(length: ArrayLike, tension: ArrayLike, normal_load: ArrayLike, stiffness: ArrayLike) -> Array:
    """l_0 [m] = l / (1 + (q l)^2 / (24 H^2)) - H / k (module docstring; may be negative)."""
    l, H, q = jnp.asarray(length), jnp.asarray(tension), jnp.asarray(normal_load)
    return l / (1.0 + (q * l) ** 2 / (24.0 * H**2)) - H / stiffness


def spring_damper_force(
    a: ArrayLike,
    a_dot: ArrayLike,
    b: ArrayLike,
    b_dot: ArrayLike,
    stiffness: ArrayLike,
    damping: ArrayLike,
    rest: ArrayLike,
) -> Array:
    """Force [N] (3,) on end ``a`` (position, velocity (3,)) from end ``b``: (k (|d| - l_0) + c d_hat . d_dot) d_hat,
    d = b - a (positive: a pulled towards b). Linear: it also pushes when shorter than l_0 (the paper's model)."""
    d = jnp.asarray(b) - a
    dist = jnp.sqrt(d @ d)
    n = d / dist
    return (stiffness * (dist - rest) + damping * (n @ (jnp.asarray(b_dot) - a_dot))) * n
