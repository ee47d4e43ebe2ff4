"""Froude scaling of a hydrodynamic database and of its fitted radiation model (configuration time,
numpy; the results are ordinary array leaves).

A model at scale 1 : lambda in the same water (density and gravity unchanged) has lengths / lambda,
times and periods / sqrt(lambda), frequencies x sqrt(lambda), masses and forces / lambda^3. With
e_i = 0 for a translation and 1 for a rotation (surge..yaw = 0, 0, 0, 1, 1, 1):

    A_ij, A_ij(inf)  [kg m^(e_i + e_j)]           / lambda^(3 + e_i + e_j)
    B_ij             [kg/s m^(e_i + e_j)]         / lambda^(2.5 + e_i + e_j)
    C_ij             [N/m m^(e_i + e_j)]          / lambda^(2 + e_i + e_j)
    F_i, F_FK,i per unit wave amplitude [N/m, N m/m]  / lambda^(2 + e_i)
    K_ij(t) retardation                            K_ij,m(t) = K_ij,f(sqrt(lambda) t) / lambda^(2 + e_i + e_j)

so the state-space memory x_dot = a x + b nu, mu = c x scales as a x sqrt(lambda), the rows of c
(force DOF i) / lambda^(2 + e_i), the columns of b (velocity DOF j) / lambda^(e_j): c exp(a t) b then
is K_m(t) exactly. The fit itself is done once per (hull, DOFs) at full scale (``fitted``).
"""

from __future__ import annotations

import dataclasses
from functools import cache
from typing import Any

import jax.numpy as jnp
import numpy as np

from towjax.hydro import database
from towjax.hydro.database import HydroDatabase
from towjax.physics.radiation import RadiationStateSpace, fit_radiation

E = np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])  # length exponent of each DOF's unit
FIT_ORDER = 6  # ERA order per DOF pair (tests/hydro/test_hydro.py: < 2 % on heave and pitch of 1B)
FIT_ENERGETIC = 0.2  # the fit's error band: damping >= 20 % of its peak


def scale_database(db: HydroDatabase, lam: float, *, froude_krylov: bool = True) -> HydroDatabase:
    """``db`` (full scale) at scale 1 : ``lam`` (module docstring); ``lam`` = 1 leaves the tables as
    they are. ``froude_krylov`` False drops the Froude-Krylov table (only STF's diffraction term reads
    it), so that a case that does not need it does not carry it through a sweep's batch."""
    if not froude_krylov and db.froude_krylov_re is not None:
        db = dataclasses.replace(db, froude_krylov_re=None, froude_krylov_im=None)
    if lam == 1.0:
        return db
    pair = E[:, None] + E[None, :]
    f = jnp.asarray

    def per_amplitude(table: Any) -> Any:  # F_i, F_FK,i per unit wave amplitude: / lambda^(2 + e_i)
        return None if table is None else f(np.asarray(table) / lam ** (2.0 + E))

    dims = tuple((k, v / lam) for k, v in db.dimensions)
    return HydroDatabase(
        frequency=f(np.asarray(db.frequency) * np.sqrt(lam)), heading=db.heading,
        added_mass=f(np.asarray(db.added_mass) / lam ** (3.0 + pair)),
        damping=f(np.asarray(db.damping) / lam ** (2.5 + pair)),
        added_mass_inf=f(np.asarray(db.added_mass_inf) / lam ** (3.0 + pair)),
        excitation_re=per_amplitude(db.excitation_re), excitation_im=per_amplitude(db.excitation_im),
        hydrostatic_stiffness=f(np.asarray(db.hydrostatic_stiffness) / lam ** (2.0 + pair)),
        water_density=db.water_density, gravity=db.gravity, displaced_volume=f(float(db.displaced_volume) / lam**3),
        hull=db.hull, dimensions=dims,
        froude_krylov_re=per_amplitude(db.froude_krylov_re), froude_krylov_im=per_amplitude(db.froude_krylov_im),
    )  # fmt: skip


@cache
def _fit(hull: str, dofs: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    db = database.load(hull)
    fit = fit_radiation(np.asarray(db.frequency), np.asarray(db.added_mass), np.asarray(db.damping),
                        np.asarray(db.added_mass_inf), dofs, order=FIT_ORDER, energetic=FIT_ENERGETIC)  # fmt: skip
    m = fit.model
    return np.asarray(m.a), np.asarray(m.b), np.asarray(m.c), np.asarray(m.added_mass_inf)


def fitted(hull: str, dofs: tuple[int, ...], lam: float) -> RadiationStateSpace:
    """The radiation state-space model of ``hull``'s DOFs ``dofs`` at scale 1 : ``lam`` (cached fit
    at full scale, then scaled; module docstring)."""
    a, b, c, a_inf = _fit(hull, tuple(dofs))
    e = E[list(dofs)]
    f = jnp.asarray
    return RadiationStateSpace(
        a=f(a * np.sqrt(lam)), b=f(b / lam ** e[None, :]), c=f(c / lam ** (2.0 + e)[:, None]),
        added_mass_inf=f(a_inf / lam ** (3.0 + e[:, None] + e[None, :])), dofs=tuple(dofs),
    )  # fmt: skip
