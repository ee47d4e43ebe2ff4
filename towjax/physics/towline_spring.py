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

Same call shape as the other towline components (``towline_lumped_mass``, ``bridle``): the line's
parameters first, then the end points, returning forces in earth axes.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

__all__ = ["SpringLine", "spring_force", "spring_tension"]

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
