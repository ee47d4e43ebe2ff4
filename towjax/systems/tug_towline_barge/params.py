"""Parameter pytrees of the tug-towline-barge components, and their validation.

The component classes (``Hull``, ``Propeller``, ``Rudder``, ``Autopilot``, ``Towline``) live
beside their force functions in ``towjax.physics`` (``hull_mmg``, ``propeller``, ``rudder``,
``controllers``, ``towline_lumped_mass``), so that ``physics`` imports nothing above it (issue
27); they are re-exported here. The classes are frozen ``equinox.Module`` dataclasses.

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
from typing import Any, TypeVar

import equinox as eqx

from towjax.physics.controllers import Autopilot
from towjax.physics.hull_mmg import DERIVATIVE_NAMES, Hull
from towjax.physics.propeller import Propeller
from towjax.physics.rudder import Rudder
from towjax.physics.towline_lumped_mass import Towline

_S = TypeVar("_S")

__all__ = [
    "DERIVATIVE_NAMES", "Autopilot", "Hull", "ParameterError", "Propeller", "Rudder", "Towline",
    "deg", "iter_leaves", "knots", "leaf_errors", "show", "tow_point_errors", "validate", "validate_towing",
]  # fmt: skip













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


def validate(system: _S) -> _S:
    """Check every leaf of ``system`` is finite and physical; raise ParameterError naming them
    (``leaf_errors``). Returns ``system`` unchanged so it can be chained. The checks that relate
    leaves to each other are the system's own (the tug-towline-barge system's tow points on
    their hulls: ``validate_towing``)."""
    errors = leaf_errors(system)
    if errors:
        raise ParameterError(errors)
    return system


def leaf_errors(system: Any) -> list[tuple[str, str]]:
    """Every (path, message) of a leaf of ``system`` that is not finite or not physical.

    The bounds are those the scenario schema declares (``towjax.systems.tug_towline_barge.schema.leaf_bounds``:
    lengths and masses > 0, drag coefficients >= 0, the wake fraction in [0, 1), ...), so
    there is one list of constraints; static counts must be integers >= 1. Works on concrete
    values only (call it before ``jit``); a batched pytree is checked element-wise.
    """
    import numpy as np

    from towjax.core.config import bounds_message, within
    from towjax.systems.tug_towline_barge.schema import leaf_bounds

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


def tow_point_errors(system: Any, errors: list[tuple[str, str]] = ()) -> list[tuple[str, str]]:
    """The tow points on their hulls, or a bridle's apex ahead of the barge
    (``schema.OnHull*``): l_T in [-0.5, 0.5] L1 and l_B in [-0.5, 2] L2 of the CG
    (element-wise on a stacked pytree); a tow point already named in ``errors`` is skipped."""
    import numpy as np

    out: list[tuple[str, str]] = []
    for leaf, hull, ahead in (("tow_point_tug", "tug", 0.5), ("tow_point_barge", "barge", 2.0)):
        if hasattr(system, leaf) and hasattr(system, hull) and not any(p == leaf for p, _ in errors):
            x = np.asarray(getattr(system, leaf), float)
            length = np.asarray(getattr(system, hull).length, float)
            ok = (x >= -0.5 * length * (1 + 1e-12)) & (x <= ahead * length * (1 + 1e-12))
            if not np.all(ok):
                out.append((leaf, f"must lie within [-0.5, {ahead:g}] {hull}.length of the {hull}'s CG, "
                                  f"got {show(x, ok)}"))  # fmt: skip
    return out


def validate_towing(system: Any) -> Any:
    """Every leaf finite and physical (``leaf_errors``) and the tow points on their
    hulls (``tow_point_errors``); raises ``towjax.systems.tug_towline_barge.params.ParameterError`` naming them all.
    Element-wise on a stacked pytree; returns ``system`` unchanged."""
    errors = leaf_errors(system)
    errors += tow_point_errors(system, errors)
    if errors:
        raise ParameterError(errors)
    return system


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

