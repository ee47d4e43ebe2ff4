"""Parameter pytrees of the components of the towing systems (frozen ``equinox.Module`` dataclasses).

Every physical number is an array leaf, so a batch of cases is one pytree whose leaves carry a
leading batch axis and ``jax.vmap`` / ``jax.grad`` see every number. Only structure is static:
the towline node count, the propeller and rudder counts, and the ``hydrodynamics`` switch.

Units are SI and angles radians everywhere in this module. Primed MMG derivatives are
non-dimensional as in Table 4 of Fitriadhy & Yasukawa (2011): forces by (1/2) rho L d U^2,
moments by (1/2) rho L^2 d U^2, added masses by (1/2) rho L^2 d, added yaw inertia by
(1/2) rho L^4 d, v' = v / U, r' = r L / U.

Axes (ITTC/MMG): earth-fixed X north, Y east; ship-fixed x forward, y starboard; heading psi
from X towards Y (clockwise seen from above); drift angle beta = -atan(v / u); r = dpsi/dt.
Subscript 1 is the tug, 2 the towed ship.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import equinox as eqx
import jax.numpy as jnp
from jax import Array

if TYPE_CHECKING:
    from towjax.systems.tug_towline_barge.model import TowingSystem

Scalar = Array | float

DERIVATIVE_NAMES: tuple[str, ...] = (
    "Xuu", "Xvv", "Xvr", "Xrr",
    "Yv", "Yr", "Yvvv", "Yvvr", "Yvrr", "Yrrr",
    "Nv", "Nr", "Nvvv", "Nvvr", "Nvrr", "Nrrr",
    "mx", "my", "Jz",
)  # fmt: skip


def _f(x: Scalar) -> Array:
    return jnp.asarray(x, dtype=float)


class Hull(eqx.Module):
    """One ship's hull: principal dimensions (Table 1) and MMG derivatives (Table 2).

    Attributes are SI (m, m^3); derivatives are primed (non-dimensional, Table 4).
    ``mx, my, Jz`` are the primed added mass in surge and sway and added yaw inertia.
    """

    length: Array
    breadth: Array
    draft: Array
    volume: Array
    kzz_over_L: Array
    Xuu: Array
    Xvv: Array
    Xvr: Array
    Xrr: Array
    Yv: Array
    Yr: Array
    Yvvv: Array
    Yvvr: Array
    Yvrr: Array
    Yrrr: Array
    Nv: Array
    Nr: Array
    Nvvv: Array
    Nvvr: Array
    Nvrr: Array
    Nrrr: Array
    mx: Array
    my: Array
    Jz: Array

    def mass(self, rho: Array) -> Array:
        """Displacement mass rho * volume [kg]."""
        return rho * self.volume

    def virtual_masses(self, rho: Array) -> tuple[Array, Array, Array]:
        """(m + m_x, m + m_y, I_zz + J_zz) [kg, kg, kg m^2], Table 4 dimensionalisation."""
        m = self.mass(rho)
        half_ld = 0.5 * rho * self.length**2 * self.draft
        inertia = m * (self.kzz_over_L * self.length) ** 2
        return (
            m + self.mx * half_ld,
            m + self.my * half_ld,
            inertia + self.Jz * 0.5 * rho * self.length**4 * self.draft,
        )

    def course_stability_index(self) -> Array:
        """C = N'r / (Y'r - m' - m'x) - N'v / Y'v, m' = volume / ((1/2) L^2 d).

        Positive means stable on course (Table 2 of Fitriadhy & Yasukawa 2011).
        """
        m_prime = self.volume / (0.5 * self.length**2 * self.draft)
        return self.Nr / (self.Yr - m_prime - self.mx) - self.Nv / self.Yv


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


class Rudder(eqx.Module):
    """Twin rudders of the tug with the steering machine (Table 3, eqs. (19)-(24)).

    ``area`` [m^2] of one rudder; ``max_angle`` [rad]; ``max_rate`` [rad/s] (2 deg/s in the
    paper); ``time_constant`` [s] of the first-order steering machine before the rate limit.
    ``kappa`` is the propeller-flow correction of eq. (24) (0.6 / epsilon). ``race_inflow``
    1.0: the rudders sit in the propeller race, u_R of eq. (24); 0.0: they see the hull's wake
    only, u_R = epsilon u (1 - w_p) (``physics.rudder``; a leaf so both readings batch together).
    """

    area: Array
    f_alpha: Array
    tR: Array
    aH: Array
    xH_prime: Array
    xR_prime: Array
    epsilon: Array
    gammaR: Array
    lR_prime: Array
    eta: Array
    kappa: Array
    max_angle: Array
    max_rate: Array
    time_constant: Array
    race_inflow: Array
    count: int = eqx.field(static=True, default=2)


class Autopilot(eqx.Module):
    """Autopilot of eq. (25): delta_cmd = -G1 (psi1 - psi_target) - G2 r1.

    ``G1`` [-] (rad of rudder per rad of heading error), ``G2`` [s]. ``engaged`` is 1.0 (on)
    or 0.0 (rudder held amidships); a leaf, so cases with and without autopilot batch together.
    """

    G1: Array
    G2: Array
    psi_target: Array
    engaged: Array


class Towline(eqx.Module):
    """2-D lumped-mass towline of section 2.2 (eqs. (1), (4), (5)).

    ``n_nodes`` = N lumped masses joined by N + 1 rigid, equal segments of ``length`` / (N + 1).
    Each node carries ``mass_per_length * length / N`` and the drag area
    ``diameter * length / N`` (so the whole line's mass and profile area are kept exactly).
    ``CD`` normal and ``CF`` axial drag coefficients, ``kF`` added-mass coefficient (normal to
    the segment).
    """

    length: Array
    mass_per_length: Array
    diameter: Array
    CD: Array
    CF: Array
    kF: Array
    n_nodes: int = eqx.field(static=True, default=30)


# ---------------------------------------------------------------------------------------------
# Validation: done on concrete Python / NumPy values, before anything is traced or compiled.
# ---------------------------------------------------------------------------------------------


def iter_leaves(module: eqx.Module, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """Yield (dotted path, value) for every array leaf and static int of a parameter pytree."""
    for name in module.__dataclass_fields__:
        value = getattr(module, name)
        path = f"{prefix}{name}"
        if isinstance(value, eqx.Module):
            yield from iter_leaves(value, path + ".")
        else:
            yield path, value


class ParameterError(ValueError):
    """Invalid parameters; ``errors`` lists every (path, message) found."""

    def __init__(self, errors: list[tuple[str, str]]):
        self.errors = errors
        super().__init__("invalid parameters:\n" + "\n".join(f"  {p}: {m}" for p, m in errors))


def validate(system: TowingSystem) -> TowingSystem:
    """Check every leaf of ``system`` is finite and physical; raise ParameterError naming them
    (``leaf_errors``). Returns ``system`` unchanged so it can be chained. The checks that relate
    leaves to each other are the system's own (the tug-towline-barge system's tow points on
    their hulls: ``towjax.systems.tug_towline_barge.entry.validate``)."""
    errors = leaf_errors(system)
    if errors:
        raise ParameterError(errors)
    return system


def leaf_errors(system: Any) -> list[tuple[str, str]]:
    """Every (path, message) of a leaf of ``system`` that is not finite or not physical.

    The bounds are those the scenario schema declares (``towjax.config_schema.leaf_bounds``:
    lengths and masses > 0, drag coefficients >= 0, the wake fraction in [0, 1), ...), so
    there is one list of constraints; static counts must be integers >= 1. Works on concrete
    values only (call it before ``jit``); a batched pytree is checked element-wise.
    """
    import numpy as np

    from towjax.config_schema import leaf_bounds
    from towjax.core.config import bounds_message, within

    bounds = leaf_bounds()
    errors: list[tuple[str, str]] = []
    for path, value in iter_leaves(system):
        if isinstance(value, bool) or value is None:  # static flags; an absent optional part (bridle)
            continue
        if isinstance(value, int):
            if value < 1:
                errors.append((path, f"must be an integer >= 1, got {value}"))
            continue
        arr = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            errors.append((path, f"must be finite, got {show(arr)}"))
            continue
        b = bounds.get(path)
        if b is not None:
            ok = within(b)(arr)
            if not np.all(ok):
                errors.append((path, f"{bounds_message(b)}, got {show(arr, ok)}"))
    return errors


def show(arr: Any, ok: Any = None) -> str:
    """The offending value of ``arr`` (its first non-finite element, else its first element
    outside the bounds where ``ok`` is False, else its smallest), for messages."""
    import numpy as np

    a = np.asarray(arr, dtype=float)
    if a.ndim == 0:
        return repr(float(a))
    flat = a.ravel()
    if not np.all(np.isfinite(flat)):
        bad = flat[~np.isfinite(flat)]
    elif ok is not None and not np.all(ok):
        bad = flat[~np.asarray(ok).ravel()]
    else:
        bad = flat[[np.argmin(flat)]]
    return f"{float(bad[0])!r} (in an array of shape {a.shape})"


def knots(value_knots: float) -> float:
    """Knots to m/s (1 kn = 1852 m / 3600 s)."""
    return value_knots * 1852.0 / 3600.0


def deg(value_deg: float) -> float:
    """Degrees to radians."""
    return math.radians(value_deg)


def __getattr__(name: str) -> Any:
    """``TowingSystem`` lives with its system (``towjax.systems.tug_towline_barge.model``); kept
    importable from here for existing code."""
    if name == "TowingSystem":
        from towjax.systems.tug_towline_barge.model import TowingSystem

        return TowingSystem
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
