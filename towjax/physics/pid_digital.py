"""A digital PID controller with the hardware nonlinearities of seed 004's towfish, and their
differentiable stand-ins.

Controller, eq. (1) of the two-stage towfish paper: H(e) = Kc (e + (1/Ti) int e dt + Td de/dt),
one per channel, discretised at the sample period T_s (zero-order hold of the output between
samples; Astrom & Hagglund 1995, PID Controllers, section 3.6):

    e_m[k]   = Q(e[k], sensor resolution)                 (vertical-gyro precision)
    e_d[k]   = DZ(e_m[k], dead zone)                      (dead zone around zero tilt)
    I[k+1]   = clip(I[k] + T_s e_d[k], +-I_max),  I_max = u_max Ti / Kc    (anti-windup by clamping)
    u[k]     = Kc (e_d[k] + I[k+1] / Ti + Td (e_d[k] - e_d[k-1]) / T_s)

The dead zone (standard form DZ(e) = e - clip(e, -z, z), continuous) acts on the error that
enters all three paths, as the paper places it "around the zero tilt condition": inside +-z the
controller holds its output and its integral (no chatter, no limit cycle of an integral acting
alone); outside, it drives the tilt back to the edge of the zone. (An assumption: the paper does
not say where in the loop the dead zone sits; with it on the proportional and derivative paths
only, the integral path alone limit-cycles at ~1 deg with the Ziegler-Nichols gains.)

Actuator (stern plane, position delta): commanded position quantised to the shaft encoder's
resolution and limited to +-delta_max; delta_dot =
clip((delta_c - delta) / tau, +-rate_max), a first-order servo with a rate limit.

Nonlinearities and gradients: every nonlinearity here takes a static ``mode``:
``"exact"`` (the hardware function; its derivative is zero almost everywhere for a quantiser),
``"smooth"`` (a smooth surrogate, used forward and backward: identity for a quantiser,
z-softened dead zone and saturation) or ``"ste"`` (straight-through estimator: the exact value
forward, the surrogate's derivative backward, f = stop_gradient(exact(x)) + (s(x) - stop_gradient(s(x)));
Bengio, Leonard & Courville 2013, arXiv:1308.3432). Gradient tuning uses ``"ste"``, so that the
forward run keeps the exact hardware while the gradient sees the surrogate. Written this way the
forward value is exact(x) bit for bit (s - s = 0 exactly), so a tuner's run and a plain
``"exact"`` run of the same gains give the same objective; the form s + stop_gradient(exact - s)
differs from exact(x) in the last bit, which a quantiser or the dead zone can turn into a
different command.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

__all__ = ["MODES", "dead_zone", "pid_update", "quantise", "rate_limited_servo", "saturate"]

MODES: tuple[str, ...] = ("exact", "smooth", "ste")


def _combine(exact: Array, smooth: Array, mode: str) -> Array:
    if mode == "exact":
        return exact
    if mode == "smooth":
        return smooth
    if mode == "ste":
        # forward: exact bit for bit (s - s = 0); gradient: the surrogate's alone
        return jax.lax.stop_gradient(exact) + (smooth - jax.lax.stop_gradient(smooth))
    raise ValueError(f"nonlinearity mode: expected one of {list(MODES)}, got {mode!r}")


def quantise(x: ArrayLike, step: ArrayLike, mode: str = "exact") -> Array:
    """Round ``x`` to a multiple of ``step`` (> 0; a step of 0 passes x through). Surrogate: identity."""
    x, step = jnp.asarray(x), jnp.asarray(step)
    safe = jnp.where(step > 0, step, 1.0)
    exact = jnp.where(step > 0, jnp.round(x / safe) * safe, x)
    return _combine(exact, x, mode)


def _soft_abs(x: Array, width: Array) -> Array:
    return jnp.sqrt(x**2 + width**2) - width


def saturate(x: ArrayLike, limit: ArrayLike, mode: str = "exact", softness: ArrayLike = 0.05) -> Array:
    """clip(x, -limit, limit). Surrogate: limit tanh(x / limit) blended with identity inside
    (softness the fraction of the limit over which the corner is rounded):
    x - (soft_relu(x - limit) - soft_relu(-x - limit)), soft_relu(y) = (y + sqrt(y^2 + w^2)) / 2, w = softness limit."""
    x, limit = jnp.asarray(x), jnp.asarray(limit)
    exact = jnp.clip(x, -limit, limit)
    w = softness * limit

    def soft_relu(y: Array) -> Array:
        return 0.5 * (y + jnp.sqrt(y**2 + w**2))

    smooth = x - soft_relu(x - limit) + soft_relu(-x - limit)
    return _combine(exact, smooth, mode)


def dead_zone(x: ArrayLike, half_width: ArrayLike, mode: str = "exact", softness: ArrayLike = 0.25) -> Array:
    """DZ(x) = x - clip(x, -z, z) (zero inside |x| <= z, slope 1 outside). Surrogate: the same
    with the corners rounded over ``softness`` z (a half width of 0 passes x through)."""
    x, z = jnp.asarray(x), jnp.asarray(half_width)
    exact = x - jnp.clip(x, -z, z)
    w = softness * z + 1e-12

    def soft_relu(y: Array) -> Array:
        return 0.5 * (y + jnp.sqrt(y**2 + w**2)) - 0.5 * w

    smooth = soft_relu(x - z) - soft_relu(-x - z)
    return _combine(exact, smooth, mode)


def pid_update(
    error: ArrayLike,
    integral: ArrayLike,
    previous: ArrayLike,
    gain: ArrayLike,
    integral_time: ArrayLike,
    derivative_time: ArrayLike,
    period: ArrayLike,
    sensor_resolution: ArrayLike,
    dead_zone_half_width: ArrayLike,
    output_limit: ArrayLike,
    mode: str = "exact",
) -> tuple[Array, Array, Array]:
    """One sample of the digital PID (module docstring), per channel (arrays broadcast).

    ``error`` e[k] = reference - measured [rad]; ``integral`` I[k] [rad s]; ``previous`` e_d[k-1]
    [rad]; ``gain`` Kc [-] (deflection per error), ``integral_time`` Ti [s], ``derivative_time``
    Td [s], ``period`` T_s [s]; ``output_limit`` u_max [rad] (the anti-windup clamp).
    Returns (u[k] [rad], I[k+1], e_d[k])."""
    e_m = quantise(error, sensor_resolution, mode)
    e_d = dead_zone(e_m, dead_zone_half_width, mode)
    i_max = output_limit * integral_time / jnp.maximum(gain, 1e-9)
    integral = saturate(integral + period * e_d, i_max, mode)
    u = gain * (e_d + integral / integral_time + derivative_time * (e_d - previous) / period)
    return u, integral, e_d


def rate_limited_servo(
    position: ArrayLike, command: ArrayLike, time_constant: ArrayLike, rate_limit: ArrayLike, mode: str = "exact"
) -> Array:
    """delta_dot [rad/s] = clip((delta_c - delta) / tau, +-rate_limit) of a servo at ``position``
    [rad] tracking ``command`` [rad] with ``time_constant`` tau [s]."""
    return saturate((jnp.asarray(command) - position) / time_constant, rate_limit, mode)
