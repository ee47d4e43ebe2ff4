"""Tug propellers, eq. (18) of Fitriadhy & Yasukawa (2011): X_P = (1 - t1) sum rho n^2 D^4 K_T(J).

Section 4.1 gives the CPP's diameter (1.8 m), its speed (300 rpm), the engines' total power
(1050 kW) and the speed to hold (7 kn); the paper leaves K_T(J), K_Q(J), the wake fraction w_p
and the thrust deduction t1 open. Two open-water models (``Propeller.wageningen``, static: a
case compiles only the model it uses):

- MMG standard (0): K_T,std(x) = 0.2931 - 0.2753 x - 0.1359 x^2 (Yasukawa & Yoshimura 2015,
  KVLCC2 propeller), the CPP setting represented by x = J / p, p = ``pitch_factor``: towjax's
  first model, which keeps the bollard thrust independent of the pitch and scales the open-water
  efficiency by p. Its torque is K_Q,B(x) of the screw that curve comes from, B4-43 at
  P/D = 0.721 (Wageningen B-series, ``physics.wageningen_b``), at the same x = J / p.
- Wageningen B-series (1): K_T(J, P/D), K_Q(J, P/D) of a B-screw with ``blade_count`` Z and
  ``blade_area_ratio`` A_E/A_0, the CPP setting P/D = ``pitch_factor`` (a CPP at reduced pitch
  approximated by the fixed-pitch screw of that P/D).

Power absorbed: P = count 2 pi n Q = count 2 pi rho n^3 D^5 K_Q (open-water torque: relative
rotative and shaft efficiencies taken as 1). Engine limit (``power_limited``, static): the pitch
the propellers run at is the set pitch, or the lower pitch at which they absorb ``max_power``
when the set pitch would absorb more (the load control of a CPP at constant rpm), found by
Newton's method on K_Q(J, p) = K_Q,max = max_power / (count 2 pi rho n^3 D^5).

Cost (issue 32): the open-water model and the engine limit are static, so a case compiles only
the model it uses and no limiter where there is none; the B-series' 39 + 47 terms are evaluated
as 4 x 5 tables c_st of J^s (P/D)^t collapsed over (A_E/A_0, Z) (``wageningen_b.collapsed_table``;
the calibration's Newton works on the table's polynomial in P/D at its J); and
``propeller_operating_point`` gives (J, p) once per right-hand side, so that thrust and rudder
inflow share one limiter. Dropping the unused branch changes how XLA fuses the rest, so results
move by round-off (1e-12 relative in the headline sweep's metrics, more where a snatching tow
amplifies it; the commit that made the change gives the figures).

The rudder inflow of eq. (24) needs the slip ratio s = 1 - J / J_ref: for the MMG model J_ref
is the zero-thrust advance ratio of the set pitch, J0 = p x0 with K_T,std(x0) = 0 (finite at
bollard pull); for the B-series J_ref = P/D, the nominal slip of Yoshimura & Nomoto (1978).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import Array

from towjax.physics import wageningen_b
from towjax.physics.hull_mmg import Hull


class Propeller(eqx.Module):
    """Twin controllable-pitch propellers of the tug (section 2.4.2, eq. (18); section 4.1).

    J = u1 (1 - wp) / (n D). Two open-water models, chosen by the static ``wageningen`` (a model
    choice is structure: a case compiles only the model it uses, and the sweep engine groups cases
    by it, issue 32):

    - ``wageningen`` False: the MMG standard curve K_T(J) = kt0 + kt1 (J/p) + kt2 (J/p)^2 with the
      CPP setting represented by p = ``pitch_factor`` (towjax's first model), and K_Q(J/p) of
      the B4-43 screw at P/D = 0.721, the propeller that curve comes from (KVLCC2);
    - ``wageningen`` True: the Wageningen B-series K_T(J, P/D), K_Q(J, P/D) with
      ``blade_count`` Z and ``blade_area_ratio`` A_E/A_0, the CPP setting P/D = ``pitch_factor``.

    ``max_power`` [W] is the engines' total power; with the static ``power_limited`` True the pitch
    is taken back whenever the propellers would absorb more (``physics.propeller``); False compiles
    no limiter at all. ``pitch_factor`` is calibrated by the scenario (``propeller.calibration``)
    unless given.
    """

    diameter: Array
    rpm: Array
    kt0: Array
    kt1: Array
    kt2: Array
    pitch_factor: Array
    wake_fraction: Array
    thrust_deduction: Array
    blade_count: Array
    blade_area_ratio: Array
    max_power: Array
    wageningen: bool = eqx.field(static=True, default=False)
    power_limited: bool = eqx.field(static=True, default=False)
    count: int = eqx.field(static=True, default=2)
    # (K_T, K_Q) tables collapsed over (A_E/A_0, Z), {(s, t): c_st}: None as built; filled once per
    # run by ``physics.propeller.precompute_open_water`` (``System.precomputed``), never by hand
    open_water_tables: Any = None

    def revolutions_per_second(self) -> Array:
        return self.rpm / 60.0

# the screw the MMG standard K_T curve comes from (KVLCC2: 4 blades, A_E/A_0 = 0.431, P/D = 0.721)
MMG_STANDARD_SCREW = {"pitch_ratio": 0.721, "area_ratio": 0.431, "blades": 4.0}
_LIMITER_ITERATIONS = 4


def advance_ratio(prop: Propeller, u: Array) -> Array:
    """J = u (1 - w_p) / (n D) [-] for surge speed ``u`` [m/s] of the tug."""
    return u * (1.0 - prop.wake_fraction) / (prop.revolutions_per_second() * prop.diameter)


def _mmg_kt(prop: Propeller, J: Array, pitch: Array) -> Array:
    x = J / pitch
    return prop.kt0 + prop.kt1 * x + prop.kt2 * x * x


def _b_table(prop: Propeller, terms: tuple[tuple[float, int, int, int, int], ...]) -> wageningen_b.Table:
    """The B-series table of ``terms`` (K_T's or K_Q's) collapsed over the screw's (A_E/A_0, Z):
    the one ``precompute_open_water`` stored, or computed here from the leaves."""
    if prop.open_water_tables is not None:
        return prop.open_water_tables[0 if terms is wageningen_b.KT_TERMS else 1]
    return wageningen_b.collapsed_table(terms, prop.blade_area_ratio, prop.blade_count)


def precompute_open_water(prop: Propeller) -> Propeller:
    """``prop`` with its B-series (K_T, K_Q) tables collapsed over (A_E/A_0, Z) once, from its
    leaves (``Propeller.open_water_tables``), for a run's loop to read instead of collapsing the
    39 + 47 terms in every right-hand side (issue 32: about 430 of the 530 operations the B-series
    reading adds to one right-hand side). Traceable and differentiable (the tables are functions
    of the leaves, computed inside the run); the same arithmetic, so the same values. The MMG
    model's tables are constants folded at trace time: returned unchanged."""
    if not prop.wageningen or prop.open_water_tables is not None:
        return prop
    tables = tuple(
        wageningen_b.collapsed_table(terms, prop.blade_area_ratio, prop.blade_count)
        for terms in (wageningen_b.KT_TERMS, wageningen_b.KQ_TERMS)
    )
    return dataclasses.replace(prop, open_water_tables=tables)


def thrust_coefficient(prop: Propeller, J: Array, pitch: Array | None = None) -> Array:
    """K_T(J) [-] at ``pitch`` (default: the set ``pitch_factor``) of the selected model."""
    pitch = prop.pitch_factor if pitch is None else pitch
    if prop.wageningen:
        return wageningen_b.evaluate(_b_table(prop, wageningen_b.KT_TERMS), J, pitch)
    return _mmg_kt(prop, J, pitch)


def torque_coefficient(prop: Propeller, J: Array, pitch: Array | None = None) -> Array:
    """K_Q(J) [-] = Q / (rho n^2 D^5) at ``pitch`` (default: the set one) of the selected model."""
    pitch = prop.pitch_factor if pitch is None else pitch
    if prop.wageningen:
        return wageningen_b.evaluate(_b_table(prop, wageningen_b.KQ_TERMS), J, pitch)
    sc = MMG_STANDARD_SCREW
    return wageningen_b.torque_coefficient(J / pitch, sc["pitch_ratio"], sc["area_ratio"], sc["blades"])


def max_torque_coefficient(prop: Propeller, rho: Array) -> Array:
    """K_Q at which all propellers together absorb ``max_power`` [W] at the set rpm."""
    n = prop.revolutions_per_second()
    return prop.max_power / (prop.count * 2.0 * jnp.pi * rho * n**3 * prop.diameter**5)


def _torque_in_pitch(prop: Propeller, J: Array) -> Callable[[Array], tuple[Array, Array]]:
    """p -> (K_Q(J, p), dK_Q/dp) at a fixed J: for the B-series the table collapsed once into its
    polynomial in P/D at this J, with the analytic slope; for the MMG model by forward-mode AD."""
    if prop.wageningen:
        d = wageningen_b.pitch_polynomial(_b_table(prop, wageningen_b.KQ_TERMS), J)

        def kq(p: Array) -> tuple[Array, Array]:
            p2 = p * p
            p3 = p2 * p
            value = d[0] + d[1] * p + d[2] * p2 + d[3] * p3 + d[6] * p3 * p3
            slope = d[1] + 2.0 * d[2] * p + 3.0 * d[3] * p2 + 6.0 * d[6] * p3 * p2
            return value, slope

        return kq

    def kq_mmg(p: Array) -> tuple[Array, Array]:
        return jax.jvp(lambda p_: torque_coefficient(prop, J, p_), (p,), (jnp.ones_like(p),))

    return kq_mmg


def effective_pitch(prop: Propeller, rho: Array, J: Array) -> Array:
    """The pitch the propellers run at [-]: the set one, or with ``power_limited`` the lower one
    that absorbs ``max_power`` when the set pitch would absorb more (module docstring): four
    Newton steps on K_Q(J, p) = K_Q,max from the set pitch, clipped to [0.05, 1] times it."""
    p_set = prop.pitch_factor
    if not prop.power_limited:
        return p_set
    kq_max = max_torque_coefficient(prop, rho)
    kq = _torque_in_pitch(prop, J)
    p = p_set
    kq_set = None
    for _ in range(_LIMITER_ITERATIONS):
        value, slope = kq(p)
        kq_set = value if kq_set is None else kq_set  # the first step is at the set pitch
        p = jnp.clip(p - (value - kq_max) / jnp.maximum(slope, 1e-6), 0.05 * p_set, p_set)
    return jnp.where(kq_set > kq_max, p, p_set)


def propeller_operating_point(prop: Propeller, rho: Array, u: Array) -> tuple[Array, Array]:
    """(J, p): the advance ratio at tug surge speed ``u`` [m/s] and the pitch the propellers run
    at (engine limit applied), for ``propeller_surge_force`` and ``rudder_inflow`` to share."""
    J = advance_ratio(prop, u)
    return J, effective_pitch(prop, rho, J)


def zero_thrust_advance_ratio(prop: Propeller, pitch: Array | None = None) -> Array:
    """J0 with K_T,std(J0 / p) = 0 (positive root) of the MMG model, the hydrodynamic pitch ratio."""
    pitch = prop.pitch_factor if pitch is None else pitch
    a, b, c = prop.kt2, prop.kt1, prop.kt0
    x0 = (-b - jnp.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)
    return pitch * x0


def race_reference_advance_ratio(prop: Propeller, pitch: Array | None = None) -> Array:
    """J_ref of the slip ratio s = 1 - J / J_ref: J0 (MMG model) or P/D (B-series)."""
    pitch = prop.pitch_factor if pitch is None else pitch
    return pitch if prop.wageningen else zero_thrust_advance_ratio(prop, pitch)


def slip_ratio(prop: Propeller, J: Array, pitch: Array | None = None) -> Array:
    """s = 1 - J / J_ref (0 at zero slip, 1 at bollard pull)."""
    return 1.0 - J / race_reference_advance_ratio(prop, pitch)


def propeller_surge_force(
    prop: Propeller, rho: Array, u: Array, operating_point: tuple[Array, Array] | None = None
) -> Array:
    """X_P [N] of all propellers, eq. (18), for tug surge speed ``u`` [m/s] (engine limit applied);
    ``operating_point`` (J, p) of ``propeller_operating_point`` where the caller has it."""
    n = prop.revolutions_per_second()
    J, p = propeller_operating_point(prop, rho, u) if operating_point is None else operating_point
    kt = thrust_coefficient(prop, J, p)
    return (1.0 - prop.thrust_deduction) * prop.count * rho * n * n * prop.diameter**4 * kt


def propeller_power(prop: Propeller, rho: Array, u: Array) -> Array:
    """Power absorbed by all propellers [W], count 2 pi rho n^3 D^5 K_Q(J, effective pitch)."""
    n = prop.revolutions_per_second()
    J, p = propeller_operating_point(prop, rho, u)
    kq = torque_coefficient(prop, J, p)
    return prop.count * 2.0 * jnp.pi * rho * n**3 * prop.diameter**5 * kq


def calibrate_pitch(prop: Propeller, hull: Hull, rho: Array, speed: Array) -> Array:
    """Pitch factor p of the MMG model so that X_P(speed) balances the tug's straight-ahead resistance.

    Straight running at ``speed`` [m/s] with the rudder amidships: X_P = -X'uu (1/2) rho L d U^2.
    Solves K_T,std(J / p) = K_T,req for p in closed form (positive root of the quadratic).
    (towjax's first calibration; ``pitch_for_thrust`` is the general one.)
    """
    n = prop.revolutions_per_second()
    resistance = -hull.Xuu * 0.5 * rho * hull.length * hull.draft * speed**2
    kt_required = resistance / ((1.0 - prop.thrust_deduction) * prop.count * rho * n * n * prop.diameter**4)
    a, b, c = prop.kt2, prop.kt1, prop.kt0 - kt_required
    x = (-b - jnp.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)
    J = speed * (1.0 - prop.wake_fraction) / (n * prop.diameter)
    return J / x


def pitch_for_thrust(prop: Propeller, rho: Array, speed: Array, thrust: Array, iterations: int = 30) -> Array:
    """Set pitch [-] at which X_P(``speed`` [m/s]) = ``thrust`` [N] (the net surge force, after t1),
    without the engine limit: closed form for the MMG model, Newton on P/D for the B-series (the
    table collapsed to a polynomial in P/D at this J once, its derivative analytic)."""
    n = prop.revolutions_per_second()
    kt_required = thrust / ((1.0 - prop.thrust_deduction) * prop.count * rho * n * n * prop.diameter**4)
    J = advance_ratio(prop, speed)
    if not prop.wageningen:
        a, b, c = prop.kt2, prop.kt1, prop.kt0 - kt_required
        return J / ((-b - jnp.sqrt(b * b - 4.0 * a * c)) / (2.0 * a))
    d = wageningen_b.pitch_polynomial(_b_table(prop, wageningen_b.KT_TERMS), J)

    def newton(_: int, p: Array) -> Array:
        p2 = p * p
        p3 = p2 * p
        f = d[0] + d[1] * p + d[2] * p2 + d[3] * p3 + d[6] * p3 * p3
        df = d[1] + 2.0 * d[2] * p + 3.0 * d[3] * p2 + 6.0 * d[6] * p3 * p2
        return jnp.clip(p - (f - kt_required) / df, 0.05, 3.0)

    return jax.lax.fori_loop(0, iterations, newton, jnp.full_like(J, 0.8))
