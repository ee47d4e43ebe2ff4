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

The cable law (issue 24, ``pigtail.law = "cable"``): the linear spring is the tangent of the
shallow cable's chord-tension relation at one reference tension H. Far from H it no longer
describes the cable: with a long pigtail (k ~ 1 / l^3) its rest length turns negative and the
spring pulls the towfish onto the depressor (at 100 m and H = 115 N, l_0 = -35 m, against a pull
of about 50 N). The cable law keeps the relation itself, the elastic parabolic cable's chord
under a chord tension H and a normal load q (Irvine 1981, section 2.2, the same two terms the
stiffness above linearises):

    c(H) = l / (1 + (q l)^2 / (24 H^2)) + H l / EA,

solved for H >= 0 at the chord c = |d| (``cable_chord_tension``); c(H) rises monotonically from
0 (a slack, fully sagged cable carries nothing: the law never pushes) through l (the taut
cable) to the elastic stretch beyond. Its normal load is the cable's own normal drag, the very
load lumped at its ends above: q = (|f_a| + |f_b|) / l, each end's lump being q_i l / 2, so the
chord's sag follows the tow's speed and the chord's angle to the flow ("stiffness determined from
variations in the hydrostatic cable profile and tension at varying speeds", the paper's section
V.D) instead of a fixed q and H. Assumptions: the cable is quasi-static (its sag responds at
once; its mass is neglected, as in the spring model); the load is uniform along it (the mean of
the ends'); at a sag parameter q l / H beyond ~8 (sag beyond a span) the parabola is outside its
theory, and the 1 / (1 + x) form keeps the chord between 0 and l there. The damping acts along
the chord on the local stiffness k = dH/dc, c_d = 2 zeta sqrt(k m), and the total is clipped at 0
(a cable does not push).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

__all__ = ["cable_chord_tension", "cable_spring_force", "irvine_stiffness", "rest_length", "spring_damper_force"]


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


CABLE_NEWTON_ITERATIONS = 40  # from an upper bound on a convex cubic: 2/3 per step far away, then quadratic


def cable_chord_tension(
    chord: ArrayLike, length: ArrayLike, normal_load: ArrayLike, axial_stiffness: ArrayLike
) -> tuple[Array, Array]:
    """(H [N], local stiffness dH/dc [N/m]) of the elastic parabolic cable at the chord ``chord``
    c [m] (module docstring, the cable law): the root H >= 0 of c = l H^2 / (H^2 + a) + H l / EA,
    a = (q l)^2 / 24, i.e. of the cubic p(H) = H^3 + EA (1 - c / l) H^2 + a H - a EA c / l.

    Newton's method from an upper bound of the root, min(sqrt(a c / (l - c)) (the inextensible
    cable's root, c < l), EA c / l (the elastic term's alone)); above the root p is increasing and
    convex, so the iterates fall monotonically onto it. The derivative with respect to every input
    is the implicit function theorem's (one Newton step on the stopped root), so gradients flow
    without differentiating the iterations."""
    c, l, q, EA = (jnp.asarray(v) for v in (chord, length, normal_load, axial_stiffness))
    a = (q * l) ** 2 / 24.0
    r = c / l
    b = EA * (1.0 - r)
    dd = a * EA * r

    def cubic(H: Array) -> Array:
        return ((H + b) * H + a) * H - dd

    def slope(H: Array) -> Array:
        return (3.0 * H + 2.0 * b) * H + a

    tiny = 1e-30
    inextensible = jnp.where(r < 1.0, jnp.sqrt(a * r / jnp.maximum(1.0 - r, tiny)), jnp.inf)
    H0 = jnp.maximum(jnp.minimum(inextensible, EA * r), 1e-12)

    def step(_: int, H: Array) -> Array:
        return jnp.maximum(H - cubic(H) / jnp.maximum(slope(H), tiny), 0.0)

    H = jax.lax.stop_gradient(jax.lax.fori_loop(0, CABLE_NEWTON_ITERATIONS, step, H0))
    H = H - cubic(H) / jnp.maximum(slope(H), tiny)  # the implicit function theorem's derivative
    dc_dH = l * 2.0 * a * H / (H**2 + a) ** 2 + l / EA
    return jnp.maximum(H, 0.0), 1.0 / dc_dH


def cable_spring_force(
    a: ArrayLike,
    a_dot: ArrayLike,
    b: ArrayLike,
    b_dot: ArrayLike,
    length: ArrayLike,
    normal_load: ArrayLike,
    axial_stiffness: ArrayLike,
    damping_ratio: ArrayLike,
    mass: ArrayLike,
) -> Array:
    """Force [N] (3,) on end ``a`` from end ``b`` of the cable law (module docstring):
    max(H(|d|) + 2 zeta sqrt(k m) d_hat . d_dot, 0) d_hat, d = b - a, with
    ``length`` l [m], ``normal_load`` q [N/m], ``axial_stiffness`` EA [N], ``damping_ratio`` zeta
    [-] against ``mass`` m [kg] on the local stiffness k = dH/dc."""
    d = jnp.asarray(b) - a
    dist = jnp.sqrt(d @ d)
    n = d / dist
    H, k = cable_chord_tension(dist, length, normal_load, axial_stiffness)
    damping = 2.0 * damping_ratio * jnp.sqrt(k * mass)
    tension = jnp.maximum(H + damping * (n @ (jnp.asarray(b_dot) - a_dot)), 0.0)
    return tension * n
