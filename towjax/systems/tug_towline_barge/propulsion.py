"""The tug's propulsion against section 4.1: pitch calibrations (the readings) and what they imply.

Section 4.1: "The CPP propellers have 1.8 m diameter, 300 rpm and a total engine power of
1050 kW were used in the simulations for maintaining a constant speed of 7 knots on each of the
three tugs." The sentence fixes D, n and the engines' power but leaves open *what* holds 7 kn.
Readings (``propeller.calibration`` in the scenario), each a set pitch at 300 rpm:

- ``tug_alone_7kn``: the tug alone, free running, holds 7 kn (towjax's first reading);
- ``tow_7kn``: the whole tow (tug, line, barge) holds 7 kn in straight running;
- ``engine_power``: the propellers absorb the engines' 1050 kW in straight towing (the speed
  then follows from the pitch that takes that power).

All functions are pure JAX on a ``TowingSystem`` (speeds m/s, forces N, power W).
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import Array

from towjax.physics.hull_mmg import hull_forces
from towjax.physics.propeller import (
    advance_ratio,
    calibrate_pitch,
    effective_pitch,
    pitch_for_thrust,
    propeller_power,
    propeller_surge_force,
    thrust_coefficient,
    torque_coefficient,
)
from towjax.systems.tug_towline_barge.model import TowingSystem, straight_towing_speed, straight_towing_surplus

# towjax's first propulsion (before issue 15): the MMG standard curve at J / p, the pitch set so
# that the tug alone holds 7 kn, no engine limit. Scenario overrides; the NumPy baseline of the
# benchmark suite implements this model, and the published timings were measured with it.
FIRST_READING: tuple[str, ...] = (
    'propeller.open_water="mmg_standard"',
    'propeller.calibration="tug_alone_7kn"',
    "propeller.power_limit=false",
)


def with_pitch(system: TowingSystem, pitch: Array) -> TowingSystem:
    """``system`` with the propellers' set pitch replaced."""
    return eqx.tree_at(lambda s: s.propeller.pitch_factor, system, jnp.asarray(pitch, dtype=float))


def without_power_limit(system: TowingSystem) -> TowingSystem:
    """``system`` with the engine limit off (``Propeller.power_limited`` is static: a new module)."""
    return eqx.tree_at(lambda s: s.propeller, system, dataclasses.replace(system.propeller, power_limited=False))


def straight_towing_resistance(system: TowingSystem, speed: Array) -> Array:
    """Total resistance [N] of the straight tow at ``speed`` [m/s]: tug and barge hulls and the
    line's axial drag, rudders amidships (the propeller force taken out of the surge balance of
    ``model.straight_towing_surplus``)."""
    U = jnp.asarray(speed, dtype=float)
    return propeller_surge_force(system.propeller, system.rho, U) - straight_towing_surplus(system, U)


def tug_alone_resistance(system: TowingSystem, speed: Array) -> Array:
    """Straight-ahead resistance [N] of the tug alone, -X'uu (1/2) rho L d U^2."""
    X, _, _ = hull_forces(system.tug, system.rho, jnp.asarray(speed, dtype=float), 0.0, 0.0)
    return -X


def tug_alone_speed(system: TowingSystem, iterations: int = 40) -> Array:
    """Free-running speed [m/s] of the tug alone at the set pitch (Newton on X_P + X_H = 0)."""

    def surplus(U: Array) -> Array:
        return propeller_surge_force(system.propeller, system.rho, U) - tug_alone_resistance(system, U)

    def newton(_: int, U: Array) -> Array:
        f, df = jax.value_and_grad(surplus)(U)
        return jnp.clip(U - f / df, 0.05, 30.0)

    return jax.lax.fori_loop(0, iterations, newton, jnp.asarray(4.0, dtype=float))


def pitch_for_engine_power(system: TowingSystem, low: float, high: float, iterations: int = 48) -> Array:
    """Set pitch at which the propellers absorb ``max_power`` in straight towing (bisection on
    the pitch in [``low``, ``high``]; the absorbed power grows with the pitch)."""
    free = without_power_limit(system)

    def excess(p: Array) -> Array:
        s = with_pitch(free, p)
        return propeller_power(s.propeller, s.rho, straight_towing_speed(s)) - s.propeller.max_power

    def bisect(_: int, bounds: tuple[Array, Array]) -> tuple[Array, Array]:
        lo, hi = bounds
        mid = 0.5 * (lo + hi)
        above = excess(mid) > 0.0
        return jnp.where(above, lo, mid), jnp.where(above, mid, hi)

    lo, hi = jax.lax.fori_loop(0, iterations, bisect, (jnp.asarray(low, dtype=float), jnp.asarray(high, dtype=float)))
    return 0.5 * (lo + hi)


def calibrated_pitch(system: TowingSystem, calibration: str, design_speed: float) -> Array:
    """The set pitch of one reading (module docstring); ``design_speed`` [m/s]. The open-water model
    (the propeller's static ``wageningen``) selects the bracket of the engine-power search and, for
    the tug alone with the MMG model, towjax's first closed-form calibration (bit for bit)."""
    wageningen = system.propeller.wageningen
    prop, rho = system.propeller, system.rho
    V = jnp.asarray(design_speed, dtype=float)
    if calibration == "tug_alone_7kn":
        if not wageningen:
            return calibrate_pitch(prop, system.tug, rho, V)
        return pitch_for_thrust(prop, rho, V, tug_alone_resistance(system, V))
    if calibration == "tow_7kn":
        return pitch_for_thrust(prop, rho, V, straight_towing_resistance(system, V))
    if calibration == "engine_power":
        return pitch_for_engine_power(system, *((0.2, 1.6) if wageningen else (0.1, 3.0)))
    raise ValueError(f"propeller.calibration: unknown reading {calibration!r}")


def operating_point(system: TowingSystem) -> dict[str, Array]:
    """What a reading implies (SI): straight-towing speed, the tug-alone speed, and at the
    straight-towing point J, K_T, K_Q, thrust (after t1), absorbed power, the pitch run."""
    prop, rho = system.propeller, system.rho
    U = straight_towing_speed(system)
    J = advance_ratio(prop, U)
    p = effective_pitch(prop, rho, J)
    return {
        "straight_towing_speed": U,
        "tug_alone_speed": tug_alone_speed(system),
        "rpm": prop.rpm,
        "pitch_set": prop.pitch_factor,
        "pitch_run": p,
        "J": J,
        "KT": thrust_coefficient(prop, J, p),
        "KQ": torque_coefficient(prop, J, p),
        "thrust": propeller_surge_force(prop, rho, U),
        "power": propeller_power(prop, rho, U),
        "tug_alone_power": propeller_power(prop, rho, tug_alone_speed(system)),
    }
