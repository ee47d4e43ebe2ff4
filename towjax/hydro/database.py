"""Read the hydrodynamic databases that ship with towjax (``towjax/presets/hydro/<hull>.npz``).

A database holds, for one hull at zero forward speed, the linear potential-flow coefficients
computed by ``towjax.hydro.make_db`` (capytaine), already in towjax's frames:

- body axes x forward, y starboard, z down, origin at the database's reference point (recorded in
  ``meta["reference_point"]``; for the barges: waterline amidships on the centreline); the 6 DOFs
  in the order surge, sway, heave [m], roll, pitch, yaw [rad] (``DOFS``); forces [N] and moments
  [N m] about the reference point, in the same axes (heave force positive down, pitch moment
  positive bow up);
- ``frequency`` w (Nw,) [rad/s], increasing; ``heading`` beta (Nh,) [rad] on [0, pi], the
  relative wave heading = travel-to direction minus ship heading (0 following seas, pi head
  seas, +pi/2 waves travelling to starboard, docs/environment.md, "Sea states"); the hulls are symmetric port
  and starboard, so beta < 0 is the mirror image (``wave_excitation``);
- ``added_mass`` A_ij(w) (Nw, 6, 6) [kg, kg m, kg m^2], ``damping`` B_ij(w) (Nw, 6, 6) [kg/s, ...],
  ``added_mass_inf`` A_ij(inf) (6, 6), i the force, j the motion;
- ``excitation`` F_i(w, beta) (Nw, Nh, 6) complex [N/m, N m/m] per unit wave amplitude (Froude-Krylov +
  diffraction): force(t) = Re(F a exp(i(w t + phi))) for the wave eta = a cos(w t + phi) at the
  reference point;
- ``froude_krylov`` F_FK,i(w, beta) (Nw, Nh, 6) complex, the barges' only: the Froude-Krylov part of
  ``excitation`` (the incident wave's pressure over the wetted mesh); ``excitation - froude_krylov``
  is the diffraction force;
- ``hydrostatic_stiffness`` C_ij (6, 6) [N/m, N/rad, N m/rad] about the reference point with the
  centre of gravity there (meta);
- ``meta``: mesh parameters, water density, gravity, depth, capytaine version, hull dimensions.

Hulls (``HULLS``; ``towjax.hydro.make_db`` documents the meshes): ``barge_1B`` (seed 002, a box),
``barge_2B`` (seed 003's wide barge, a box on a coarser mesh), ``barge_1B_raked`` and
``barge_2B_raked`` (the same barges with raked ends that displace the seeds' volumes, Cb 0.92, on
the same bands), ``barge_yoon_kim`` (seed 001's barge, a box) and ``tug_yoon_kim`` (seed 001's
tug, a Wigley hull). Their bands end at 2.2, 1.9, 2.5 and 4.0 rad/s, where the coarse meshes stop
resolving the waves; heave, roll and pitch are well inside, but the surge, sway and yaw damping of
the barges, and the tug's heave and pitch damping, are still large there, so radiation fits of
those modes lean on the extrapolated tail
(``towjax.physics.radiation``) and are a few to 30 % off in added mass at the band's top.

``load(name)`` returns a ``HydroDatabase`` (an equinox module: every number an array leaf, the
hull's name and dimensions static), checked on reading; ``check_hull`` and ``check_frequencies``
reject a database for another hull or a frequency outside its range, naming the field.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

__all__ = ["DOFS", "HULLS", "HydroDatabase", "check_frequencies", "check_hull", "check_waves", "load", "metadata"]

DOFS: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
HULLS: tuple[str, ...] = ("barge_1B", "barge_2B", "barge_1B_raked", "barge_2B_raked", "barge_yoon_kim", "tug_yoon_kim")
_HULL_KEYS = ("length_m", "breadth_m", "draft_m")


class HydroDatabase(eqx.Module):
    """One hull's coefficients (module docstring for frames, units and shapes)."""

    frequency: Array  # (Nw,) rad/s
    heading: Array  # (Nh,) rad, relative heading on [0, pi]
    added_mass: Array  # (Nw, 6, 6)
    damping: Array  # (Nw, 6, 6)
    added_mass_inf: Array  # (6, 6)
    excitation_re: Array  # (Nw, Nh, 6) real part of F
    excitation_im: Array  # (Nw, Nh, 6) imaginary part of F
    hydrostatic_stiffness: Array  # (6, 6)
    water_density: Array  # () kg/m^3
    gravity: Array  # () m/s^2
    displaced_volume: Array  # () m^3
    hull: str = eqx.field(static=True)
    dimensions: tuple[tuple[str, float], ...] = eqx.field(static=True)  # (("length_m", L), ...)
    froude_krylov_re: Array | None = None  # (Nw, Nh, 6) real part of F_FK, where the database has it
    froude_krylov_im: Array | None = None  # (Nw, Nh, 6) imaginary part of F_FK

    @property
    def excitation(self) -> Array:
        """F (Nw, Nh, 6) complex."""
        return self.excitation_re + 1j * self.excitation_im

    @property
    def frequency_range(self) -> tuple[float, float]:
        """(w_min, w_max) [rad/s] of the table."""
        w = np.asarray(self.frequency)
        return float(w[0]), float(w[-1])


@cache
def _raw(name: str) -> dict[str, Any]:
    if name not in HULLS:
        raise ValueError(f"hull: no hydrodynamic database for {name!r}; available: {list(HULLS)}")
    with resources.files("towjax.presets").joinpath("hydro", f"{name}.npz").open("rb") as fh:
        with np.load(fh) as data:
            out = {k: np.asarray(data[k]) for k in data.files}
    out["meta"] = json.loads(str(out["meta"]))
    return out


def _check_tables(name: str, raw: dict[str, Any]) -> None:
    w, beta = raw["frequency"], raw["heading"]
    nw, nh = w.size, beta.size
    shapes = {"added_mass": (nw, 6, 6), "damping": (nw, 6, 6), "added_mass_inf": (6, 6),
              "excitation": (nw, nh, 6), "hydrostatic_stiffness": (6, 6)}  # fmt: skip
    for key, shape in shapes.items():
        if raw[key].shape != shape:
            raise ValueError(f"{name}.{key}: shape {raw[key].shape}, expected {shape}")
        if not np.all(np.isfinite(raw[key])):
            raise ValueError(f"{name}.{key}: non-finite values")
    if "froude_krylov" in raw and (raw["froude_krylov"].shape != (nw, nh, 6)
                                   or not np.all(np.isfinite(raw["froude_krylov"]))):  # fmt: skip
        raise ValueError(f"{name}.froude_krylov: shape {raw['froude_krylov'].shape} or values; expected finite "
                         f"{(nw, nh, 6)}")  # fmt: skip
    if nw < 2 or np.any(np.diff(w) <= 0) or w[0] <= 0:
        raise ValueError(f"{name}.frequency: must be positive and strictly increasing")
    if np.any(np.diff(beta) <= 0) or abs(beta[0]) > 1e-9 or abs(beta[-1] - np.pi) > 1e-9:
        raise ValueError(f"{name}.heading: must increase from 0 to pi (port-starboard symmetric hull)")


def load(name: str = "barge_1B") -> HydroDatabase:
    """The database of hull ``name`` (one of ``HULLS``), read from the package's data and checked
    (shapes, finite numbers, increasing frequencies, headings 0 to pi)."""
    raw = _raw(name)
    _check_tables(name, raw)
    meta = raw["meta"]
    f = jnp.asarray
    return HydroDatabase(
        frequency=f(raw["frequency"]), heading=f(raw["heading"]), added_mass=f(raw["added_mass"]),
        damping=f(raw["damping"]), added_mass_inf=f(raw["added_mass_inf"]),
        excitation_re=f(raw["excitation"].real), excitation_im=f(raw["excitation"].imag),
        hydrostatic_stiffness=f(raw["hydrostatic_stiffness"]), water_density=f(float(meta["water_density_kg_m3"])),
        gravity=f(float(meta["gravity_m_s2"])), displaced_volume=f(float(meta["displaced_volume_m3"])),
        hull=name, dimensions=tuple((k, float(meta[k])) for k in _HULL_KEYS),
        froude_krylov_re=f(raw["froude_krylov"].real) if "froude_krylov" in raw else None,
        froude_krylov_im=f(raw["froude_krylov"].imag) if "froude_krylov" in raw else None,
    )  # fmt: skip


def metadata(name: str = "barge_1B") -> dict[str, Any]:
    """The metadata of hull ``name``'s database (mesh, density, depth, capytaine version, ...)."""
    return dict(_raw(name)["meta"])


def check_hull(db: HydroDatabase, *, rtol: float = 1e-3, **dimensions: float) -> None:
    """Raise ValueError naming the field if the hull being simulated (``length_m``, ``breadth_m``,
    ``draft_m`` [m]) is not the database's hull (relative tolerance ``rtol``)."""
    own = dict(db.dimensions)
    for key, value in dimensions.items():
        if key not in own:
            raise ValueError(f"hull.{key}: not a hull dimension of the database; expected one of {list(own)}")
        if not abs(float(value) - own[key]) <= rtol * abs(own[key]):
            raise ValueError(f"hull.{key}: the database {db.hull!r} is for {key} = {own[key]:g}, got {float(value):g}")


def check_frequencies(db: HydroDatabase, frequency: ArrayLike, *, field: str = "frequency") -> None:
    """Raise ValueError naming ``field`` if any frequency [rad/s] lies outside the database's range
    (the wave-load functions clamp to the range inside a compiled program; check before)."""
    w = np.asarray(frequency, dtype=float)
    lo, hi = db.frequency_range
    bad = w[(w < lo * (1 - 1e-12)) | (w > hi * (1 + 1e-12))]
    if bad.size:
        raise ValueError(
            f"{field}: {bad.ravel()[0]:.6g} rad/s lies outside the database {db.hull!r} range [{lo:g}, {hi:g}] rad/s"
        )


def check_waves(db: HydroDatabase, waves: Any, *, speed_max: float = 0.0, field: str = "waves") -> None:
    """Raise ValueError naming the field if a realisation's components (``WaveComponents``, numpy-
    readable leaves) or the encounter frequencies a body could see at speeds up to ``speed_max``
    [m/s] in any direction (|w - k V|, |w + k V|) leave the database's range: ``<field>.frequency``
    or ``<field>.encounter_frequency``. Call before compiling (the loads clamp inside it)."""
    w, k = np.asarray(waves.frequency, dtype=float), np.asarray(waves.wavenumber, dtype=float)
    check_frequencies(db, w, field=f"{field}.frequency")
    if speed_max > 0.0:
        lo, hi = np.abs(w - k * speed_max), w + k * speed_max
        lo_bound, hi_bound = db.frequency_range
        if np.any(hi > hi_bound * (1 + 1e-12)) or np.any(np.minimum(lo, hi) < lo_bound * (1 - 1e-12)):
            bad = hi[hi > hi_bound * (1 + 1e-12)]
            value = bad.ravel()[0] if bad.size else float(np.min(lo))
            raise ValueError(
                f"{field}.encounter_frequency: {value:.6g} rad/s at {speed_max:g} m/s lies outside the database "
                f"{db.hull!r} range [{lo_bound:g}, {hi_bound:g}] rad/s"
            )
