"""Hull manoeuvring forces from the empirical derivatives of Kijima et al. (1990), computed from
the principal dimensions (the hull model of seed 001, Yoon & Kim 2012, section 3.1).

Source: K. Kijima, Y. Nakiri, Y. Tsutsui, M. Matsunaga (1990), "Prediction method of ship
manoeuvrability in deep and shallow water", MARSIM & ICSM 90, Tokyo, pp. 311-319 (even keel,
deep water). With k = 2 d / L, C_b the block coefficient, m' = 2 V / (L^2 d) (V the displaced
volume) and m'_x the primed surge added mass, drift angle beta [rad] and r' = r L / U:

    Y'_beta  = (pi / 2) k + 1.4 C_b B / L            N'_beta  = k
    Y'_r     = (m' + m'_x) - 1.5 C_b B / L           N'_r     = -0.54 k + k^2
    Y'_bb    = 2.5 d (1 - C_b) / B + 0.5             N'_bb    = -0.96 d (1 - C_b) / B + 0.066
    Y'_rr    = 0.343 d C_b / B - 0.07                N'_rr    = 0.5 C_b B / L - 0.09
    Y'_bbr   = 1.5 d C_b / B - 0.65                  N'_bbr   = -(57.5 (C_b B / L)^2 - 18.4 C_b B / L + 1.6)
    Y'_brr   = 5.95 d (1 - C_b) / B                  N'_brr   = -(0.5 d C_b / B - 0.05)

    Y'_H = Y'_beta beta + Y'_r r' + Y'_bb beta |beta| + Y'_rr r' |r'|
           + Y'_bbr beta^2 r' + Y'_brr beta r'^2
    N'_H = N'_beta beta + N'_r r' + N'_bb beta |beta| + N'_rr r' |r'| + N'_bbr beta^2 r' + N'_brr beta r'^2

(the transcription of the MANSIM formula collection). Y'_H is the hull force of the MMG sway
equation (m + m_y) v_dot + (m + m_x) u r = Y_H + ..., whose centrifugal term (m + m_x) u r is on
the left, which is why Y'_r contains m' + m'_x (for KVLCC2, Y'_r = 0.096 against the captive
0.083 of Yasukawa & Yoshimura 2015). Forces are Y = (1/2) rho L d U^2 Y'_H,
N = (1/2) rho L^2 d U^2 N'_H. Kijima's beta is the drift angle, beta = -atan(v / u) > 0 when the
ship drifts to port; this module uses the small-drift form beta ~ -v / U (= -sin beta exactly) in
every term, so that the forces are smooth polynomials in (v, r) divided by U only in the
nonlinear terms, finite at rest (assumption; exact for the linear terms at small drift).

Surge (not part of Kijima's 1990 lateral set): X = (1/2) rho L d (X'_uu u |u| + X'_vv v^2 +
X'_vr v r L + X'_rr (r L)^2), with X'_vv = 1.15 C_b B / L - 0.18, X'_vr = -1.91 C_b B / L + 0.08
and X'_rr = (-0.0027 + 0.0076 C_b d / B) L / d (the same collection's surge formulae, the
inertial m'_y term taken out because the surge equation carries (m + m_y) v r itself) and X'_uu
the straight-ahead resistance coefficient, which the caller gives (the seeds give no resistance).

Frames (ITTC/MMG): ship x forward, y starboard, z down; u, v [m/s] the velocity of the midship
point through the water, r [rad/s] the yaw rate; forces [N] and moment [N m] in the ship frame.
The formulae are valid for "conventional ships" (the seed says so): roughly 0.5 < C_b < 0.85,
2.5 < B / d < 4.5 and 4 < L / B < 8 (Kijima et al. 1990); the seed's barge (L / B = 3.2,
B / d = 15) and tug (C_b = 0.46) lie outside, as the seed itself notes.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

__all__ = ["KijimaHull", "block_coefficient", "hull_forces", "kijima_hull", "surge_force"]

_SPEED_FLOOR = 1e-3  # m/s, regularises U in the nonlinear terms only


class KijimaHull(eqx.Module):
    """One hull's dimensions and primed derivatives (module docstring). ``length``, ``breadth``,
    ``draft`` [m], ``volume`` [m^3]; every derivative non-dimensional, in Kijima's beta form;
    ``Xuu`` the resistance coefficient, ``Xvv``, ``Xvr``, ``Xrr`` the surge derivatives."""

    length: Array
    breadth: Array
    draft: Array
    volume: Array
    Xuu: Array
    Xvv: Array
    Xvr: Array
    Xrr: Array
    Yb: Array
    Yr: Array
    Ybb: Array
    Yrr: Array
    Ybbr: Array
    Ybrr: Array
    Nb: Array
    Nr: Array
    Nbb: Array
    Nrr: Array
    Nbbr: Array
    Nbrr: Array


def block_coefficient(length: ArrayLike, breadth: ArrayLike, draft: ArrayLike, volume: ArrayLike) -> Array:
    """C_b = V / (L B d) [-]."""
    return jnp.asarray(volume) / (jnp.asarray(length) * jnp.asarray(breadth) * jnp.asarray(draft))


def kijima_hull(length: ArrayLike, breadth: ArrayLike, draft: ArrayLike, volume: ArrayLike,
                resistance_coefficient: ArrayLike, surge_added_mass: ArrayLike) -> KijimaHull:  # fmt: skip
    """The derivatives of Kijima et al. (1990) (module docstring) of a hull of ``length`` L,
    ``breadth`` B, ``draft`` d [m] and displaced ``volume`` V [m^3], with X'_uu =
    ``resistance_coefficient`` (negative) and m'_x = ``surge_added_mass`` (primed by
    (1/2) rho L^2 d). Pure jnp: differentiable in the dimensions."""
    L, B, d, V = (jnp.asarray(x, dtype=float) for x in (length, breadth, draft, volume))
    cb = block_coefficient(L, B, d, V)
    k = 2.0 * d / L
    cbl = cb * B / L
    dcb = d * cb / B
    d1cb = d * (1.0 - cb) / B
    return KijimaHull(
        length=L, breadth=B, draft=d, volume=V,
        Xuu=jnp.asarray(resistance_coefficient, dtype=float),
        Xvv=1.15 * cbl - 0.18, Xvr=-1.91 * cbl + 0.08, Xrr=(-0.0027 + 0.0076 * dcb) * L / d,
        Yb=0.5 * jnp.pi * k + 1.4 * cbl, Yr=2.0 * V / (L * L * d) + jnp.asarray(surge_added_mass) - 1.5 * cbl,
        Ybb=2.5 * d1cb + 0.5, Yrr=0.343 * dcb - 0.07, Ybbr=1.5 * dcb - 0.65, Ybrr=5.95 * d1cb,
        Nb=k, Nr=-0.54 * k + k * k,
        Nbb=-0.96 * d1cb + 0.066, Nrr=0.5 * cbl - 0.09,
        Nbbr=-(57.5 * cbl * cbl - 18.4 * cbl + 1.6), Nbrr=-(0.5 * dcb - 0.05),
    )  # fmt: skip


def hull_forces(
    hull: KijimaHull, rho: ArrayLike, u: ArrayLike, v: ArrayLike, r: ArrayLike
) -> tuple[Array, Array, Array]:
    """(X_H, Y_H, N_H) [N, N, N m] in the ship frame for the velocity (``u``, ``v``) [m/s] through
    the water and yaw rate ``r`` [rad/s] (module docstring; beta ~ -v / U). Multiplied out so
    that U = |(u, v)| appears only in the nonlinear terms: with b = -v (= U beta), s = r L (= U r'),

        U^2 Y'_H = Y'_beta b U + Y'_r s U + Y'_bb b |b| + Y'_rr s |s| + (Y'_bbr b^2 s + Y'_brr b s^2) / U

    and the same for N. Shapes broadcast."""
    L, d = hull.length, hull.draft
    u, v, r = (jnp.asarray(x, dtype=float) for x in (u, v, r))
    U = jnp.sqrt(u * u + v * v + _SPEED_FLOOR**2)
    b, s = -v, r * L
    q = 0.5 * jnp.asarray(rho) * L * d
    X = _surge(hull, q, u, v, s)
    Y = q * (hull.Yb * b * U + hull.Yr * s * U + hull.Ybb * b * jnp.abs(b) + hull.Yrr * s * jnp.abs(s)
             + (hull.Ybbr * b * b * s + hull.Ybrr * b * s * s) / U)  # fmt: skip
    N = q * L * (hull.Nb * b * U + hull.Nr * s * U + hull.Nbb * b * jnp.abs(b) + hull.Nrr * s * jnp.abs(s)
                 + (hull.Nbbr * b * b * s + hull.Nbrr * b * s * s) / U)  # fmt: skip
    return X, Y, N


def surge_force(hull: KijimaHull, rho: ArrayLike, u: ArrayLike, v: ArrayLike, r: ArrayLike) -> Array:
    """X_H [N] of ``hull_forces``, (1/2) rho L d (X'_uu u|u| + X'_vv v^2 + X'_vr v r L + X'_rr (r L)^2):
    also the surge force of the large-drift model (``hull_crossflow.kijima_hull_forces``)."""
    u, v, r = (jnp.asarray(x, dtype=float) for x in (u, v, r))
    return _surge(hull, 0.5 * jnp.asarray(rho) * hull.length * hull.draft, u, v, r * hull.length)


def _surge(hull: KijimaHull, q: Array, u: Array, v: Array, s: Array) -> Array:
    """X_H [N] from q = (1/2) rho L d and s = r L [m/s] (shared by both entry points)."""
    return q * (hull.Xuu * u * jnp.abs(u) + hull.Xvv * v * v + hull.Xvr * v * s + hull.Xrr * s * s)
