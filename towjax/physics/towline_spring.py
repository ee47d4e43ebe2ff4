"""A massless elastic towline: a spring that pulls only when stretched (seeds 002/003).

The CFD studies of seeds 002 and 003 (Fitriadhy et al., towed barge in head waves) model the
towline as "a polyester mooring line with spring coefficient 7.347 N/m" (model scale) between
the tug and the barge. Between its two ends p_a (tug side) and p_b (towed side), earth-fixed
[m], distance d = |p_a - p_b|, natural length l_0 [m] and stiffness k [N/m]:

    T = max(k (d - l_0) + c d_dot, 0)  while d > l_0,   T = 0 otherwise            [N]
    F_b = T (p_a - p_b) / d                                                       (force on end b)

The line is straight (no weight, no drag: the seeds' spring has none); it goes slack (T = 0)
when d < l_0. ``damping`` c [N s/m] acts on the rate of stretch while the line is taut (zero in
the seeds). Shapes: points (..., 3), parameters (...) broadcast; pure JAX.

With a weight. ``catenary_force`` gives the same line a submerged weight w_s [N/m] and hangs it as
the quasi-static elastic catenary (Irvine 1981; ``towline_elastic.catenary_tensions``) between
the ends, with EA = k l_0 so that its axial stiffness is the spring's: the horizontal tension H
and the vertical components then follow the sag, so the line pulls the towed end down by
V_b = V_0 + w_s L (V_0 the upward component at end a) and the pull's angle changes with the line's
length and the ends' heights. The line carries no inertia or drag (quasi-static: its own
transverse modes are taken as faster than the ends' motions), lies in one medium (no seabed, no
free surface crossing) and, like the spring, the damping c acts along the chord on its rate of
stretch while the chord is longer than l_0. As w_s -> 0 it tends to the spring when taut.

Same call shape as the other towline components (``towline_lumped_mass``, ``bridle``): the line's
parameters first, then the end points, returning forces in earth axes.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from towjax.physics.towline_elastic import catenary_guess, catenary_tensions, catenary_xz

__all__ = ["SpringLine", "catenary_force", "catenary_span", "spring_force", "spring_tension"]

_DISTANCE_FLOOR = 1e-12  # m, keeps the unit vector finite when the ends coincide


class SpringLine(eqx.Module):
    """``stiffness`` k [N/m], ``length`` l_0 [m] (unstretched), ``damping`` c [N s/m]; scalars or (...)."""

    stiffness: Array
    length: Array
    damping: Array


def spring_tension(line: SpringLine, distance: ArrayLike, rate: ArrayLike = 0.0) -> Array:
    """T [N] (module docstring) at end-to-end ``distance`` d [m] and stretch rate ``rate`` [m/s]."""
    stretch = jnp.asarray(distance) - line.length
    taut = stretch > 0.0
    return jnp.where(taut, line.stiffness * stretch + line.damping * jnp.asarray(rate), 0.0).clip(min=0.0)


def spring_force(line: SpringLine, p_a: ArrayLike, p_b: ArrayLike, v_a: ArrayLike = 0.0,
                 v_b: ArrayLike = 0.0) -> tuple[Array, Array]:  # fmt: skip
    """(F_b (..., 3) [N], T (...) [N]): the force on end ``p_b`` (pulled towards ``p_a``) and the
    tension, for end points (..., 3) [m] and their velocities (..., 3) [m/s] (module docstring).
    The force on end a is -F_b."""
    p_a, p_b = jnp.asarray(p_a), jnp.asarray(p_b)
    rel = p_a - p_b
    d = jnp.sqrt(jnp.sum(rel * rel, axis=-1) + _DISTANCE_FLOOR**2)
    unit = rel / d[..., None]
    rate = jnp.sum((jnp.asarray(v_a) - jnp.asarray(v_b)) * unit, axis=-1)
    tension = spring_tension(line, d, rate)
    return tension[..., None] * unit, tension


def catenary_force(line: SpringLine, weight: ArrayLike, p_a: ArrayLike, p_b: ArrayLike, v_a: ArrayLike = 0.0,
                   v_b: ArrayLike = 0.0, iterations: int = 40) -> tuple[Array, Array]:  # fmt: skip
    """(F_b (3,) [N], T_b [N]): the force on end ``p_b`` and the tension there of the spring line
    given a submerged ``weight`` w_s [N/m] > 0 and hung as an elastic catenary with EA = k l_0
    (module docstring), earth axes NED (z down), one case (vmap for more). In NED, with e the
    horizontal unit vector from b towards a, F_b = (H e, V_0 + w_s L) + c d_dot u (u the chord's
    unit vector from b to a, while the chord exceeds l_0); the force on end a is
    (-H e, -V_0) - c d_dot u, and F_a + F_b = (0, 0, w_s L), the line's weight."""
    p_a, p_b = jnp.asarray(p_a), jnp.asarray(p_b)
    weight = jnp.asarray(weight)
    rel = p_a - p_b
    span = jnp.sqrt(rel[0] ** 2 + rel[1] ** 2 + _DISTANCE_FLOOR**2)
    rise = rel[2]  # end b above end a (NED: z down)
    ea = line.stiffness * line.length
    start = catenary_guess(span, rise, line.length, weight)
    chord = jnp.sqrt(span**2 + rise**2)
    # a taut line: the guess's H from the straight line's stretch (FAST's guess has none)
    start = start.at[0].set(jnp.maximum(start[0], jnp.log(jnp.maximum(ea * (chord / line.length - 1.0), 1e-300))))
    h, v0 = catenary_tensions(line.length, ea, weight, span, rise, start, iterations)
    vb = v0 + weight * line.length  # upward tension component at b: the line pulls b down by vb
    e = jnp.stack([rel[0], rel[1]]) / span
    unit = rel / chord
    rate = jnp.sum((jnp.asarray(v_a) - jnp.asarray(v_b)) * unit)
    damping = jnp.where(chord > line.length, line.damping * rate, 0.0)
    force = jnp.stack([h * e[0], h * e[1], vb]) + damping * unit
    return force, jnp.sqrt(h**2 + vb**2)


def catenary_span(line: SpringLine, weight: ArrayLike, horizontal_tension: ArrayLike, rise: ArrayLike,
                  iterations: int = 40) -> Array:  # fmt: skip
    """The horizontal span X [m] at which the catenary line of ``catenary_force`` carries the
    horizontal tension H = ``horizontal_tension`` [N] > 0 with end b ``rise`` [m] above end a
    (Newton on V_0 for h(L) = rise, then X = x(L)): the steady tow's distance between the ends."""
    ea = line.stiffness * line.length
    h, w, rise = jnp.asarray(horizontal_tension), jnp.asarray(weight), jnp.asarray(rise)

    def step(_: int, v0: Array) -> Array:
        r, dr = jax.value_and_grad(lambda v: catenary_xz(h, v, line.length, w, ea)[1] - rise)(v0)
        return v0 - r / dr

    v0 = jax.lax.fori_loop(0, iterations, step, -0.5 * w * line.length)
    return catenary_xz(h, v0, line.length, w, ea)[0]
