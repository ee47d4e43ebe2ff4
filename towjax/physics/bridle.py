"""A bridle: two legs from an apex to two points on the towed ship's bow, meeting the main towline
at the apex (seeds 002/003: symmetrical and asymmetrical bridle towlines; seed 000 section 6:
a bridle moves the effective tow point forward).

Geometry (body axes of the towed ship: x forward, y starboard, z down, origin at its reference
point): leg i (0 port, 1 starboard) runs from the bow point b_i to the apex p. Each leg is an
elastic line of unstretched length l_i and axial stiffness k_i [N/m] that pulls only when taut,
``towline_spring`` (a "rigid" leg is a stiff one: k_i -> inf). The apex is massless, so it sits
where the three lines balance (static equilibrium at every instant):

    R(p) = F_main(p) + sum_i F_leg,i(p) = 0
    F_main = T_0 (p_tug - p) / |p_tug - p|,  T_0 = k_0 max(|p_tug - p| - l_0, 0)   (main line)
    F_leg,i = T_i (b_i - p) / |b_i - p|,     T_i = k_i max(|b_i - p| - l_i, 0)

solved by Newton's method from the rigid apex (below) with the lines' 3 x 3 tangent stiffness, a
fixed number of steps (``iterations``), a trust region and a weak tie to the rigid apex
(``REGULARISATION``, ``MAX_STEP``), so it traces, vmaps and differentiates and stays finite
through slack-taut transitions. The loads on the ship are the legs' pulls at the bow points,
T_i (p - b_i) / |p - b_i|.

The rigid apex: with both legs taut at their unstretched lengths in the plane of the bow points
(z the bow points' mean), the apex is the apex of the triangle (b_0, b_1, p) ahead of the bow:

    s = |b_1 - b_0|,  a = (l_0^2 - l_1^2 + s^2) / (2 s),  h = sqrt(l_0^2 - a^2)
    p = b_0 + a e + h n    (e the unit vector from b_0 to b_1, n the forward normal to e in the plane)

which exists only if |l_0 - l_1| < s < l_0 + l_1 (``apex_error``); as k_i -> inf the apex is
this body-fixed point (a rigid triangle in its plane: in the horizontal plane a bridle with both
legs taut is a rigid extension of the hull, so the effective tow point is the apex).

A bridle given by its tow angle (``legs_for_tow_angle``): the apex at distance D from the middle
of the bow points, at the tow angle theta from the centreline (positive to starboard); theta = 0
is the symmetrical bridle, theta > 0 an asymmetrical one (the convention assumed here for seed
003's "tow angle", whose figure is not in the text); the legs are as long as their bow points'
distances to that apex.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

from towjax.physics.towline_spring import SpringLine

__all__ = ["Bridle", "BridleLoads", "apex_error", "bridle_loads", "legs_for_tow_angle", "rigid_apex", "solve_apex"]

_FLOOR = 1e-12
REGULARISATION = 1e-7  # a spring k_reg = 1e-7 (k_0 + k_1 + k_2) ties the apex to the rigid apex: it keeps the
# Jacobian invertible where the lines are slack (the apex then stays at the rigid apex), at a force error
# k_reg |p - p_rigid| (1e-7 of the legs' own pull at the same offset)
MAX_STEP = 0.1  # a Newton step moves the apex at most 0.1 of the shorter leg


class Bridle(eqx.Module):
    """``bow_points`` (2, 3) [m] body-frame leg ends (port row 0, starboard row 1), ``leg_lengths``
    (2,) [m] unstretched, ``leg_stiffness`` (2,) [N/m]; ``iterations`` (static) Newton steps of the
    apex balance (module docstring)."""

    bow_points: Array
    leg_lengths: Array
    leg_stiffness: Array
    iterations: int = eqx.field(static=True, default=10)


class BridleLoads(eqx.Module):
    """``leg_forces`` (2, 3) [N] earth axes, on the ship at the bow points; ``leg_tensions`` (2,) [N];
    ``main_tension`` [N]; ``apex`` (3,) [m] earth-fixed; ``residual`` [N], |R(p)| after the solve."""

    leg_forces: Array
    leg_tensions: Array
    main_tension: Array
    apex: Array
    residual: Array


def rigid_apex(bridle: Bridle) -> Array:
    """The body-frame apex (3,) [m] of the legs taut at their unstretched lengths (module docstring)."""
    b0, b1 = bridle.bow_points[0], bridle.bow_points[1]
    l0, l1 = bridle.leg_lengths[0], bridle.leg_lengths[1]
    base = b1 - b0
    s = jnp.sqrt(jnp.sum(base * base) + _FLOOR**2)
    e = base / s
    n = jnp.array([1.0, 0.0, 0.0]) - e[0] * e  # forward, normal to e (bow points on one z: horizontal)
    n = n / jnp.sqrt(jnp.sum(n * n) + _FLOOR**2)
    a = (l0**2 - l1**2 + s**2) / (2.0 * s)
    h = jnp.sqrt(jnp.maximum(l0**2 - a**2, 0.0))
    return b0 + a * e + h * n


def apex_error(bow_spread: float, leg_lengths: tuple[float, float]) -> str | None:
    """Why legs of ``leg_lengths`` [m] on bow points ``bow_spread`` [m] apart cannot meet at an apex
    ahead of the bow (numpy, for configuration checks), or None when they can."""
    l0, l1 = (float(v) for v in leg_lengths)
    s = float(bow_spread)
    if not (l0 > 0 and l1 > 0):
        return f"leg lengths must be > 0, got {l0:g} and {l1:g} m"
    if l0 + l1 <= s:
        return f"the legs ({l0:g} + {l1:g} m) cannot reach an apex across the bow points {s:g} m apart"
    if abs(l0 - l1) >= s:
        return (f"the legs ({l0:g} and {l1:g} m) differ by {abs(l0 - l1):g} m >= the bow spread {s:g} m: the apex "
                "would lie on the line through the bow points, not ahead of them")  # fmt: skip
    return None


def legs_for_tow_angle(bow_spread: float, tow_angle: float, apex_distance: float) -> tuple[float, float]:
    """Leg lengths (port, starboard) [m] of the bridle whose apex lies ``apex_distance`` D [m] from
    the middle of bow points ``bow_spread`` [m] apart (at one x), at ``tow_angle`` theta [rad] from
    the centreline, positive to starboard (module docstring). Plain floats, for configuration."""
    ax, ay = apex_distance * math.cos(tow_angle), apex_distance * math.sin(tow_angle)
    half = 0.5 * bow_spread
    return math.hypot(ax, ay + half), math.hypot(ax, ay - half)


def _pull_and_stiffness(stiffness: Array, length: Array, anchor: Array, apex: Array) -> tuple[Array, Array, Array]:
    """Force (..., 3) on the apex of lines from ``apex`` to ``anchor`` (..., 3), their tensions (...)
    and dF/dp (..., 3, 3) = -[k u u^T + (T / d)(I - u u^T)] while taut (zero when slack)."""
    rel = anchor - apex
    d = jnp.sqrt(jnp.sum(rel * rel, axis=-1) + _FLOOR**2)
    u = rel / d[..., None]
    taut = d > length
    t = jnp.where(taut, stiffness * (d - length), 0.0)
    uu = u[..., :, None] * u[..., None, :]
    # the tangent takes a line as taut from just below its length, so a Newton step that starts on
    # the kink (the rigid apex: legs exactly at length) sees the legs' stiffness
    k = jnp.where(d > length * (1.0 - 1e-6), stiffness, 0.0)
    jac = -(k[..., None, None] * uu + (t / d)[..., None, None] * (jnp.eye(3) - uu))
    return t[..., None] * u, t, jac


def solve_apex(bridle: Bridle, main: SpringLine, tug_point: ArrayLike, bow_earth: ArrayLike, guess: ArrayLike) -> Array:
    """The apex p (3,) [m] earth-fixed where the main line (``main``, from ``tug_point`` (3,)) and the
    legs (to ``bow_earth`` (2, 3), the bow points in earth axes) balance, by ``bridle.iterations``
    Newton steps from ``guess`` (3,) (the rigid apex in earth axes; module docstring), with the
    lines' tangent stiffness written out. Where every line is slack the residual is flat and the
    apex stays at the guess."""
    tug_point, bow_earth = jnp.asarray(tug_point), jnp.asarray(bow_earth)
    guess = jnp.asarray(guess, dtype=float)
    k_reg = REGULARISATION * (main.stiffness + jnp.sum(bridle.leg_stiffness))
    max_step = MAX_STEP * jnp.min(bridle.leg_lengths)
    eye = jnp.eye(3)

    def newton(_: int, p: Array) -> Array:
        f_legs, _, j_legs = _pull_and_stiffness(bridle.leg_stiffness, bridle.leg_lengths, bow_earth, p)
        f_main, _, j_main = _pull_and_stiffness(main.stiffness, main.length, tug_point, p)
        r = f_main + jnp.sum(f_legs, axis=0) + k_reg * (guess - p)
        jac = j_main + jnp.sum(j_legs, axis=0) - k_reg * eye
        step = -jnp.linalg.solve(jac, r)
        size = jnp.sqrt(jnp.sum(step * step) + _FLOOR**2)
        return p + step * jnp.minimum(1.0, max_step / size)  # a trust region: slack-taut kinks cannot fling it

    return jax.lax.fori_loop(0, bridle.iterations, newton, guess)


def bridle_loads(bridle: Bridle, main: SpringLine, tug_point: ArrayLike, bow_earth: ArrayLike,
                 guess: ArrayLike) -> BridleLoads:  # fmt: skip
    """The loads of the bridle on the ship (``BridleLoads``): the apex from ``solve_apex``, then each
    leg's pull on its bow point and the tensions. Arguments as ``solve_apex``."""
    tug_point, bow_earth = jnp.asarray(tug_point), jnp.asarray(bow_earth)
    apex = solve_apex(bridle, main, tug_point, bow_earth, guess)
    on_apex, tensions, _ = _pull_and_stiffness(bridle.leg_stiffness, bridle.leg_lengths, bow_earth, apex)
    pull, main_tension, _ = _pull_and_stiffness(main.stiffness, main.length, tug_point, apex)
    residual = jnp.sqrt(jnp.sum((pull + jnp.sum(on_apex, axis=0)) ** 2))
    return BridleLoads(leg_forces=-on_apex, leg_tensions=tensions, main_tension=main_tension, apex=apex,
                       residual=residual)  # fmt: skip
