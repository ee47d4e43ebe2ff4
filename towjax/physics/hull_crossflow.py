"""Hull forces that hold at large drift: lift from the linear MMG derivatives plus cross-flow drag.

A selectable alternative to ``hull_mmg.hull_forces`` (the same call shape plus a ``CrossflowDrag``),
and to ``hull_kijima.hull_forces`` (``kijima_hull_forces``: Kijima's linear derivatives, seed 001's
barge, whose L / B = 3.2 lies outside the range of Kijima's nonlinear terms), for a hull whose
drift leaves the range where a captive-test polynomial was fitted (seed 000's barge slews at
50-60 deg of drift; Table 2's cubic derivatives come from oblique towing at small angles).
The structure is Oltmann & Sharma's (1984, "Simulation of combined engine and rudder manoeuvres
using an improved model of hull-propeller-rudder interactions", 15th ONR Symposium):
an ideal-fluid and lift part linear in the lateral velocities and proportional to the ahead speed,
plus the cross-flow drag of the hull's sections, integrated along the length (Hooft 1994, "The
cross-flow drag on a manoeuvring ship", Ocean Eng. 21(3)):

    X = X_H of ``hull_mmg`` (Table 2's X'uu, X'vv, X'vr, X'rr, unchanged)
    Y = (1/2) rho L d |u| (Y'v v + Y'r r L)  -  (1/2) rho C_D d  int_{-L/2}^{L/2} s |s| dx
    N = (1/2) rho L^2 d |u| (N'v v + N'r r L)  -  (1/2) rho C_D d  int_{-L/2}^{L/2} x s |s| dx

with s(x) = v + x r the section's lateral velocity [m/s], x [m] forward of the CG, d the draft.

- **Matched at small drift**: |u| = U (1 - beta^2 / 2 + ...) and s |s| is of second order, so
  dY/dv, dY/dr, dN/dv, dN/dr at straight running are Table 2's Y'v, Y'r, N'v, N'r exactly: the
  linear course-stability analysis (eq. (50)) is untouched. The lift (with the Munk moment inside
  N'v) falls with cos(beta) and vanishes in pure sway, where only the drag remains, as it must.
- **C_D**, the hull's lateral drag coefficient in pure sway (force over (1/2) rho L d v^2), from
  the hull's own dimensions by the deep-water formula of UFC 4-159-03 (US DoD, "Design: moorings",
  2005, section 4-5.2, eqs. (12)-(13), fitted to "a wide range of ship and barge tests"):

      C_D = 0.22 sqrt(chi),   chi = L^2 A_m / (B V),   A_m = C_m B d  (so chi = L C_m / (B C_b))

  with C_m the midship-section coefficient (``midship_coefficient``: Kerlen's (1970) relation
  C_m = 1.006 - 0.0056 C_b^-3.56 where the hull gives none). Its example (FFG-7 in deep water,
  UFC 4-159-03 Table 4-6) is reproduced by the square root, not by 0.22 chi. The water is taken
  as deep (T / depth -> 0: seed 000 gives no depth); shallow water raises C_D (UFC eq. (11)).
- **Distribution**: C_D uniform along the length, the draft uniform (a wall-sided hull: seed
  000's barge, Cb = 0.92); Hooft's measured distribution (more drag aft) is left out, so in pure
  sway the drag has no moment about midships. The CG is taken at midships (the barge's lcb is
  1.7 % of L aft of it).
- The integrals by Simpson's rule on ``N_STRIPS`` strips: exact for the piecewise polynomials
  s|s| and x s|s| on every strip but the one where s changes sign (its kink); 32 strips are
  within 2e-5 of the closed form (tests/physics/test_hull_crossflow.py).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
from jax import Array

from towjax.physics.hull_kijima import KijimaHull
from towjax.physics.hull_kijima import surge_force as kijima_surge_force
from towjax.physics.hull_mmg import Hull, surge_force

N_STRIPS = 32  # Simpson strips along the hull (module docstring)
UFC_DEEP_WATER_FACTOR = 0.22  # UFC 4-159-03 eq. (12): C_0 = 0.22 sqrt(chi)


class CrossflowDrag(eqx.Module):
    """The cross-flow drag of one hull: ``cd`` C_D [-], its lateral drag coefficient in pure sway
    (force over (1/2) rho L d v^2), uniform along the length (module docstring)."""

    cd: Array


def midship_coefficient(block_coefficient: float) -> float:
    """C_m [-] from C_b by Kerlen's (1970) regression, C_m = 1.006 - 0.0056 C_b^-3.56."""
    if not 0.3 < block_coefficient <= 1.0:
        raise ValueError(f"block coefficient must lie in (0.3, 1], got {block_coefficient!r}")
    return min(1.0, 1.006 - 0.0056 * block_coefficient**-3.56)


def ufc_lateral_drag_coefficient(length: float, breadth: float, draft: float, volume: float,
                                 midship: float | None = None) -> float:  # fmt: skip
    """Deep-water lateral drag coefficient C_D = 0.22 sqrt(L^2 A_m / (B V)) of UFC 4-159-03
    (module docstring), from L, B, d [m] and the displaced volume V [m^3]; ``midship`` C_m
    (Kerlen's relation of the block coefficient V / (L B d) when None)."""
    for name, value in (("length", length), ("breadth", breadth), ("draft", draft), ("volume", volume)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    cb = volume / (length * breadth * draft)
    cm = midship_coefficient(cb) if midship is None else float(midship)
    chi = length**2 * cm * breadth * draft / (breadth * volume)
    return UFC_DEEP_WATER_FACTOR * math.sqrt(chi)


def crossflow_integrals(length: Array, v: Array, r: Array, n_strips: int = N_STRIPS) -> tuple[Array, Array]:
    """(int s|s| dx [m^3/s^2], int x s|s| dx [m^4/s^2]) over x in [-L/2, L/2], s = v + x r, by
    Simpson's rule on ``n_strips`` strips. Broadcasts over ``length``, ``v``, ``r`` (a batch axis
    of the fixed-step engine included: the strips run on a new last axis)."""
    length = jnp.asarray(length)
    frac = jnp.arange(2 * n_strips + 1) / (2 * n_strips) - 0.5  # x / L of the strips' ends and midpoints
    weights = jnp.ones(2 * n_strips + 1).at[1::2].set(4.0).at[2:-1:2].set(2.0) / (6.0 * n_strips)
    x = length[..., None] * frac
    s = jnp.asarray(v)[..., None] + x * jnp.asarray(r)[..., None]
    f = s * jnp.abs(s) * weights
    return jnp.sum(f, axis=-1) * length, jnp.sum(f * x, axis=-1) * length


def lateral_forces(
    length: Array, draft: Array, Yv: Array, Yr: Array, Nv: Array, Nr: Array, drag: CrossflowDrag,
    rho: Array, u: Array, v: Array, r: Array,
) -> tuple[Array, Array]:  # fmt: skip
    """Sway force Y [N] and yaw moment N [N m] of the lift + cross-flow model (module docstring)
    from the hull's ``length`` L, ``draft`` d [m] and linear derivatives in the v-form (Y'v, Y'r,
    N'v, N'r, primed by (1/2) rho L d U^2 and (1/2) rho L^2 d U^2, v' = v / U, r' = r L / U) of any
    derivative set: Table 2's (``hull_forces``) or Kijima's (``kijima_hull_forces``)."""
    q = 0.5 * rho * length * draft
    au = jnp.abs(u)
    rl = r * length
    i0, i1 = crossflow_integrals(length, v, r)
    qc = 0.5 * rho * drag.cd * draft
    Y = q * au * (Yv * v + Yr * rl) - qc * i0
    N = q * length * au * (Nv * v + Nr * rl) - qc * i1
    return Y, N


def hull_forces(
    hull: Hull, drag: CrossflowDrag, rho: Array, u: Array, v: Array, r: Array
) -> tuple[Array, Array, Array]:
    """Hull surge force, sway force [N] and yaw moment [N m] in the ship frame (x fwd, y stbd) of
    the lift + cross-flow model (module docstring). ``u, v`` [m/s] the CG's ship-frame velocity,
    ``r`` [rad/s] yaw rate; Table 2's X terms, linear Y/N derivatives; ``drag.cd`` the drag."""
    X = surge_force(hull, rho, u, v, r)
    Y, N = lateral_forces(hull.length, hull.draft, hull.Yv, hull.Yr, hull.Nv, hull.Nr, drag, rho, u, v, r)
    return X, Y, N


def kijima_hull_forces(
    hull: KijimaHull, drag: CrossflowDrag, rho: Array, u: Array, v: Array, r: Array
) -> tuple[Array, Array, Array]:
    """(X, Y, N) [N, N, N m] of a Kijima hull (``physics.hull_kijima``) at large drift: Kijima's
    surge terms (``hull_kijima.surge_force``) and linear derivatives kept, his nonlinear sway and
    yaw terms (Y'_bb ... N'_brr, fitted on conventional ships at moderate drift) replaced by the
    sections' cross-flow drag (``lateral_forces``). Kijima's beta form becomes the v-form by
    beta ~ -v / U: Y'v = -Y'_beta, N'v = -N'_beta (Y'_r, N'_r as they are, Y'_r with Kijima's
    m' + m'_x of the MMG sway equation). The linear part here is ``|u| (...)`` (lift falling
    as cos(beta), Oltmann & Sharma) where ``hull_kijima`` has ``U (...)``: the same to first order
    at small drift, so the straight-running derivatives are Kijima's exactly."""
    X = kijima_surge_force(hull, rho, u, v, r)
    Y, N = lateral_forces(hull.length, hull.draft, -hull.Yb, hull.Yr, -hull.Nb, hull.Nr, drag, rho, u, v, r)
    return X, Y, N


__all__ = ["N_STRIPS", "CrossflowDrag", "crossflow_integrals", "hull_forces", "kijima_hull_forces", "lateral_forces",
           "midship_coefficient", "ufc_lateral_drag_coefficient"]  # fmt: skip
