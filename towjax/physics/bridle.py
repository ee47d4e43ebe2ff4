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

__all__ = [
    "Bridle", "BridleLoads", "ChainBridle", "apex_error", "bridle_loads", "chain_angle_inverse", "chain_angle_map",
    "chain_attachment", "chain_bridle_for_tow_angle",
    "chain_leg_lengths", "chain_leg_tensions", "legs_for_tow_angle", "rigid_apex", "solve_apex",
]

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


def _main_pull(main: SpringLine, tug_point: Array, apex: Array,
               main_weight: Array | None) -> tuple[Array, Array, Array]:  # fmt: skip
    """The main line's (force on the apex (3,), tension [N], d force / d apex (3, 3)): the massless
    spring's (``_pull_and_stiffness``), or with ``main_weight`` w_s [N/m] the weighted line hung as
    an elastic catenary (``towline_spring.catenary_force``; its tension at the apex, its Jacobian
    by forward-mode differentiation through the catenary's solve)."""
    if main_weight is None:
        return _pull_and_stiffness(main.stiffness, main.length, tug_point, apex)
    from towjax.physics.towline_spring import catenary_force

    def pull(p: Array) -> tuple[Array, tuple[Array, Array]]:
        force, tension = catenary_force(main, main_weight, tug_point, p)
        return force, (force, tension)

    jac, (force, tension) = jax.jacfwd(pull, has_aux=True)(apex)  # one catenary solve for both
    return force, tension, jac


def solve_apex(bridle: Bridle, main: SpringLine, tug_point: ArrayLike, bow_earth: ArrayLike, guess: ArrayLike,
               main_weight: Array | None = None) -> Array:  # fmt: skip
    """The apex p (3,) [m] earth-fixed where the main line (``main``, from ``tug_point`` (3,)) and the
    legs (to ``bow_earth`` (2, 3), the bow points in earth axes) balance, by ``bridle.iterations``
    Newton steps from ``guess`` (3,) (the rigid apex in earth axes; module docstring), with the
    lines' tangent stiffness written out. Where every line is slack the residual is flat and the
    apex stays at the guess. ``main_weight`` w_s [N/m]: the main line hangs as a weighted elastic
    catenary (``_main_pull``); None, the massless spring."""
    tug_point, bow_earth = jnp.asarray(tug_point), jnp.asarray(bow_earth)
    guess = jnp.asarray(guess, dtype=float)
    k_reg = REGULARISATION * (main.stiffness + jnp.sum(bridle.leg_stiffness))
    max_step = MAX_STEP * jnp.min(bridle.leg_lengths)
    eye = jnp.eye(3)

    def newton(_: int, p: Array) -> Array:
        f_legs, _, j_legs = _pull_and_stiffness(bridle.leg_stiffness, bridle.leg_lengths, bow_earth, p)
        f_main, _, j_main = _main_pull(main, tug_point, p, main_weight)
        r = f_main + jnp.sum(f_legs, axis=0) + k_reg * (guess - p)
        jac = j_main + jnp.sum(j_legs, axis=0) - k_reg * eye
        step = -jnp.linalg.solve(jac, r)
        size = jnp.sqrt(jnp.sum(step * step) + _FLOOR**2)
        return p + step * jnp.minimum(1.0, max_step / size)  # a trust region: slack-taut kinks cannot fling it

    return jax.lax.fori_loop(0, bridle.iterations, newton, guess)


def bridle_loads(bridle: Bridle, main: SpringLine, tug_point: ArrayLike, bow_earth: ArrayLike,
                 guess: ArrayLike, main_weight: Array | None = None) -> BridleLoads:  # fmt: skip
    """The loads of the bridle on the ship (``BridleLoads``): the apex from ``solve_apex``, then each
    leg's pull on its bow point and the tensions. Arguments as ``solve_apex``."""
    tug_point, bow_earth = jnp.asarray(tug_point), jnp.asarray(bow_earth)
    apex = solve_apex(bridle, main, tug_point, bow_earth, guess, main_weight)
    on_apex, tensions, _ = _pull_and_stiffness(bridle.leg_stiffness, bridle.leg_lengths, bow_earth, apex)
    if main_weight is None:
        pull, main_tension, _ = _pull_and_stiffness(main.stiffness, main.length, tug_point, apex)
    else:  # the force alone: no Jacobian after the solve
        from towjax.physics.towline_spring import catenary_force

        pull, main_tension = catenary_force(main, main_weight, tug_point, apex)
    residual = jnp.sqrt(jnp.sum((pull + jnp.sum(on_apex, axis=0)) ** 2))
    return BridleLoads(leg_forces=-on_apex, leg_tensions=tensions, main_tension=main_tension, apex=apex,
                       residual=residual)  # fmt: skip


# ---- the bridle of a planar chain towline (seed 000's rigid lumped-mass line) ------------------------


class ChainBridle(eqx.Module):
    """A bridle of two inextensible, massless legs in the horizontal plane, for the rigid-segment
    towline of seed 000 (``towjax.systems.tug_towline_barge``). Body axes of the towed ship (x
    forward from its CG, y to starboard); every leaf a scalar [m] (a batch: (B,)):

    ``apex_dx`` the apex's x ahead of the bow points (which sit at the ship's ``tow_point_barge``
    x), ``apex_y`` the apex's y, ``bow_y_port``, ``bow_y_starboard`` the bow points' y. The legs'
    lengths follow: l_i = hypot(apex_dx, apex_y - y_i).

    The apex is massless and the legs pull only when taut, so the apex sits where the main line's
    pull T e (e the unit vector of the line's last segment, towards the tug) is balanced by the
    legs' pulls: T e = t_p u_p + t_s u_s with t >= 0, u_i the unit vector from bow point i to the
    apex. In the ship's frame, with gamma the angle of e from the ship's x axis and
    beta_i = atan2(apex_y - y_i, apex_dx) the legs' angles (beta_s < beta_p):

    - beta_s <= gamma <= beta_p: both legs taut, the apex is a body point (the effective tow point
      of seed 000's section 6) and the legs carry the 2 x 2 decomposition of T e;
    - gamma > beta_p: the starboard leg is slack; the port leg is a two-force member meeting the
      main line at a massless pin, so it is collinear with the line's last segment: the chain's
      last link is that segment plus the leg (length l_s + l_p), ending at the port bow point;
    - gamma < beta_s: the same with the starboard leg.

    The chain's geometry is then piecewise: the switch is continuous in position and velocity (at
    gamma = beta_i both forms put the apex at the same point), with a kink in the acceleration.
    The legs' own mass, drag and stretch are neglected (``bridle.Bridle`` is the elastic form).
    """

    apex_dx: Array
    apex_y: Array
    bow_y_port: Array
    bow_y_starboard: Array


def chain_leg_lengths(bridle: ChainBridle) -> tuple[Array, Array]:
    """(l_port, l_starboard) [m] of a ``ChainBridle``."""
    lp = jnp.sqrt(bridle.apex_dx**2 + (bridle.apex_y - bridle.bow_y_port) ** 2)
    ls = jnp.sqrt(bridle.apex_dx**2 + (bridle.apex_y - bridle.bow_y_starboard) ** 2)
    return lp, ls


def chain_attachment(bridle: ChainBridle, bow_x: Array, cos_gamma: Array,
                     sin_gamma: Array) -> tuple[Array, Array, Array]:  # fmt: skip
    """Where the chain towline ends on the ship and how much longer its last link is.

    ``bow_x`` [m] the bow points' x; (``cos_gamma``, ``sin_gamma``) of the angle gamma of the
    line's last segment from the ship's x axis (towards the tug). Returns (x_p, y_p, extra)
    [m]: the body point where the last link ends (the apex while both legs are taut, else the
    taut leg's bow point) and the length the taut leg adds to the last link (0 while both are
    taut); ``ChainBridle`` docstring. Broadcasts.
    """
    dx = bridle.apex_dx
    rel_p, rel_s = bridle.apex_y - bridle.bow_y_port, bridle.apex_y - bridle.bow_y_starboard
    lp, ls = chain_leg_lengths(bridle)
    # gamma > beta_p  <=>  sin(gamma - beta_p) > 0 (angles within (-pi/2, pi/2) of the legs; the
    # line pulling from aft of the beam is outside the model: both tests then pick one leg)
    port = sin_gamma * dx - cos_gamma * rel_p > 0.0
    starboard = sin_gamma * dx - cos_gamma * rel_s < 0.0
    xp = jnp.where(port | starboard, bow_x, bow_x + dx)
    yp = jnp.where(port, bridle.bow_y_port, jnp.where(starboard, bridle.bow_y_starboard, bridle.apex_y))
    extra = jnp.where(port, lp, jnp.where(starboard, ls, 0.0))
    return xp, yp, extra


def chain_leg_tensions(bridle: ChainBridle, tension: Array, cos_gamma: Array,
                       sin_gamma: Array) -> tuple[Array, Array]:  # fmt: skip
    """(t_port, t_starboard) [N] of the legs for the main line's tension ``tension`` [N] at the
    apex and its direction gamma (``chain_attachment``): T e = t_p u_p + t_s u_s while both are
    taut (Cramer's rule), else the taut leg carries T and the other none."""
    dx = bridle.apex_dx
    rel_p, rel_s = bridle.apex_y - bridle.bow_y_port, bridle.apex_y - bridle.bow_y_starboard
    lp, ls = chain_leg_lengths(bridle)
    upx, upy, usx, usy = dx / lp, rel_p / lp, dx / ls, rel_s / ls
    det = upx * usy - upy * usx
    tp = tension * (cos_gamma * usy - sin_gamma * usx) / det
    ts = tension * (upx * sin_gamma - upy * cos_gamma) / det
    port = sin_gamma * dx - cos_gamma * rel_p > 0.0
    starboard = sin_gamma * dx - cos_gamma * rel_s < 0.0
    tp = jnp.where(port, tension, jnp.where(starboard, 0.0, tp))
    ts = jnp.where(starboard, tension, jnp.where(port, 0.0, ts))
    return tp, ts


def chain_bridle_for_tow_angle(bow_spread: float, tow_angle: float, apex_distance: float) -> dict[str, float]:
    """The ``ChainBridle`` fields (plain floats) of a bridle whose apex lies ``apex_distance`` D
    [m] from the middle of bow points ``bow_spread`` [m] apart, at ``tow_angle`` [rad] from the
    centreline (positive to starboard; ``legs_for_tow_angle``'s convention)."""
    return {"apex_dx": apex_distance * math.cos(tow_angle), "apex_y": apex_distance * math.sin(tow_angle),
            "bow_y_port": -0.5 * bow_spread, "bow_y_starboard": 0.5 * bow_spread}  # fmt: skip


def chain_angle_map(bridle: ChainBridle, segment_length: Array, chi: Array) -> tuple[Array, Array]:
    """gamma(chi) and d gamma / d chi: the line's last-segment angle gamma from the ship's x axis as a
    function of the coordinate chi [rad] that the chain model integrates in its place.

    With gamma itself as the coordinate, the map from the coordinates to the positions of the
    nodes and the ship has a kink where a leg goes slack: node N sits at p_apex + l_s u(gamma)
    (both taut) or at b_i + (l_s + l_i) u(gamma) (one taut), whose derivatives l_s u' and
    (l_s + l_i) u' differ in size, so continuous rates would mean jumping velocities. chi is the
    angle scaled by the last link's length: gamma = chi between the legs' angles
    (beta_s <= chi <= beta_p), and beyond them gamma = beta_i + (chi - beta_i) l_s / (l_s + l_i),
    which makes the positions C^1 in chi (d/dchi = l_s u' on both sides): the switch is then
    continuous in every massive point's velocity, as the massless apex requires (no impulse).
    ``segment_length`` l_s [m]; broadcasts. chi is not periodic (it runs (l_s + l_i) / l_s times
    faster than gamma beyond a leg's angle), so it is taken unwrapped, from the continuous
    angles; the model holds while the line pulls from ahead of the ship's beam (|gamma| < pi / 2).
    """
    dx = bridle.apex_dx
    beta_p = jnp.arctan2(bridle.apex_y - bridle.bow_y_port, dx)
    beta_s = jnp.arctan2(bridle.apex_y - bridle.bow_y_starboard, dx)
    lp, ls = chain_leg_lengths(bridle)
    kp, ks = segment_length / (segment_length + lp), segment_length / (segment_length + ls)
    port, starboard = chi > beta_p, chi < beta_s
    gamma = jnp.where(port, beta_p + (chi - beta_p) * kp, jnp.where(starboard, beta_s + (chi - beta_s) * ks, chi))
    slope = jnp.where(port, kp, jnp.where(starboard, ks, 1.0))
    return gamma, slope


def chain_angle_inverse(bridle: ChainBridle, segment_length: Array, gamma: Array) -> Array:
    """chi(gamma), the inverse of ``chain_angle_map`` (both monotone; the legs' angles fixed)."""
    dx = bridle.apex_dx
    beta_p = jnp.arctan2(bridle.apex_y - bridle.bow_y_port, dx)
    beta_s = jnp.arctan2(bridle.apex_y - bridle.bow_y_starboard, dx)
    lp, ls = chain_leg_lengths(bridle)
    kp, ks = segment_length / (segment_length + lp), segment_length / (segment_length + ls)
    return jnp.where(gamma > beta_p, beta_p + (gamma - beta_p) / kp,
                     jnp.where(gamma < beta_s, beta_s + (gamma - beta_s) / ks, gamma))  # fmt: skip
