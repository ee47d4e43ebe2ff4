"""Controllers: the tug's autopilot (eq. (25) of Fitriadhy & Yasukawa 2011) and its steering
machine (rate limit of section 4.1). Gains are parameter leaves; the rudder angle is state."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jax import Array

from towjax.physics.rudder import Rudder


class Autopilot(eqx.Module):
    """Autopilot of eq. (25): delta_cmd = -G1 (psi1 - psi_target) - G2 r1.

    ``G1`` [-] (rad of rudder per rad of heading error), ``G2`` [s]. ``engaged`` is 1.0 (on)
    or 0.0 (rudder held amidships); a leaf, so cases with and without autopilot batch together.
    """

    G1: Array
    G2: Array
    psi_target: Array
    engaged: Array


def autopilot_command(autopilot: Autopilot, psi1: Array, r1: Array) -> Array:
    """Commanded rudder angle [rad]: delta = -G1 (psi1 - psi_T) - G2 r1, times ``engaged``."""
    return autopilot.engaged * (-autopilot.G1 * (psi1 - autopilot.psi_target) - autopilot.G2 * r1)


def steering_rate(rudder: Rudder, delta: Array, delta_command: Array) -> Array:
    """d(delta)/dt [rad/s] of the steering machine.

    The command is limited to +-max_angle; the machine follows it as a first-order lag of
    ``time_constant`` whose rate is clipped to +-max_rate (2 deg/s in the paper).
    """
    target = jnp.clip(delta_command, -rudder.max_angle, rudder.max_angle)
    return jnp.clip((target - delta) / rudder.time_constant, -rudder.max_rate, rudder.max_rate)
