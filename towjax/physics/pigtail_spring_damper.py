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

Normal drag (issue 24): the cable moves through the water, and its normal drag per metre,
q = rho/2 C_dn d |v_n| v_n (the cross-flow principle, Hoerner 1965, Fluid-Dynamic Drag, ch. 3;
C_dn = 1.2 for a subcritical circular cylinder), is the very normal load that sags it. A cable
under a uniform normal load q carries it to its ends: to first order in the sag its end
tangents leave the chord at the angle q l / (2 H), so each end takes the normal force q l / 2
besides the chord tension (Irvine 1981, Cable Structures, section 2.2, the shallow cable's end
slopes). The model lumps it so, on each end's own velocity through the water normal to the
chord: -rho/2 (C_dn d l / 2) |v_n| v_n at each end (``towjax.physics.pendulum_tow.link_drag``,
the rule of the main catenary's normal drag lumped at the depressor). It sets the steady
chord's direction (the chord streams behind the depressor, as the elastic lumped-mass line
does) and damps the towfish's slow swing on the pigtail. Without it the chord took the
direction of the towfish's own pull (67 to 75 deg steep at 1 m/s, where this drag would be
ten times the pull) and that swing grew at 1 m/s: docs/towfish_low_speed.md, which also gives
its limits (the lumping's rigid-chord velocity profile).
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
