"""The frequency-domain response (RAO) of the towed barge: the same model linearised about the steady
tow, with the towline (or bridle) and the forward speed, solved at the encounter frequency.

About the calm-water equilibrium eta_eq (``TowedBargeWaves.equilibrium``) the free DOFs obey

    [-w_e^2 (M + A(w_e)) + i w_e (B(w_e) + B_l) + K_l] xi = F(w_e, mu - psi_eq) exp(i phi_0)

with A, B the database's added mass and damping interpolated linearly at the encounter frequency
w_e = |w - k U cos mu|, K_l = -d f_static / d eta and B_l = -d f_static / d nu the linearised
hydrostatics, hull (MMG: resistance slope, lift, Munk moment) and towline loads (forward-mode
autodiff of ``static_loads``), F the database's excitation (``physics.wave_excitation``) and
phi_0 = -k (X_0 cos mu + Y_0 sin mu) + phi the wave's phase at the mean position of the reference
point at t = 0. With ``barge.forward_speed = "stf"`` A and B carry the forward-speed terms of
Salvesen, Tuck & Faltinsen (1970) in heave and pitch (``speed_corrected``; the model's docstring
derives them), and the pitch excitation STF's -U / (i w_e) F_D,3 (not with ``"stf_radiation"``).
The steady response is eta(t) = eta_eq + Re(xi a exp(i w_e t)) (head or bow seas, w_e > 0).
This is what the time-domain model must settle to in small regular waves
(tests/systems/towed_barge_waves/test_towed_barge.py); the RAO plots over wavelength and heading use it too.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from towjax.physics.wave_excitation import diffraction_transfer, excitation_transfer
from towjax.systems.towed_barge_waves.model import TowedBargeWaves, static_jacobians


def _interp(table: np.ndarray, grid: np.ndarray, w: float) -> np.ndarray:
    i = int(np.clip(np.searchsorted(grid, w) - 1, 0, grid.size - 2))
    t = (w - grid[i]) / (grid[i + 1] - grid[i])
    return (1 - t) * table[i] + t * table[i + 1]


def linear_loads(system: TowedBargeWaves, eq: Any | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(K_l, B_l) (m, m) over the free DOFs at the equilibrium ``eq`` (module docstring)."""
    eq = system.equilibrium() if eq is None else eq
    f = np.asarray(system.free)
    _, k, b = static_jacobians(system, eq["eta"], eq["nu"])
    return -np.asarray(k)[np.ix_(f, f)], -np.asarray(b)[np.ix_(f, f)]


def speed_corrected(
    added_mass: np.ndarray, damping: np.ndarray, w: float, u: float, heave: int, pitch: int
) -> tuple[np.ndarray, np.ndarray]:
    """(A(U), B(U)) (m, m): zero-speed ``added_mass`` and ``damping`` (m, m) at the encounter frequency
    ``w`` [rad/s] with the forward-speed terms of the radiation at speed ``u`` [m/s] (Salvesen, Tuck
    & Faltinsen 1970 without end terms; heave down and pitch bow up, the database's axes), ``heave``
    and ``pitch`` the two DOFs' indices. With m~ = A - i B / w the force -i w m~ nu_eff + U e_p
    (m~ nu_eff)_h, nu_eff = i w eta + U theta e_h, gives, for every row i and column j:

        A_ip -= U B_ih / w^2,  B_ip += U A_ih;   A_pj += U B_hj / w^2,  B_pj -= U A_hj;
        A_pp += U^2 A_hh / w^2,  B_pp += U^2 B_hh / w^2

    which on a symmetric (zero-speed, reciprocal) A and B is STF's A35 - U B33 / w^2, B35 + U A33,
    A53 + U B33 / w^2, B53 - U A33, A55 + U^2 A33 / w^2, B55 + U^2 B33 / w^2 (the U A53 and U A35 of
    the pitch row and column cancel)."""
    a, b = np.array(added_mass, dtype=float), np.array(damping, dtype=float)
    a0, b0 = a.copy(), b.copy()
    a[:, pitch] -= u * b0[:, heave] / w**2
    b[:, pitch] += u * a0[:, heave]
    a[pitch, :] += u * b0[heave, :] / w**2
    b[pitch, :] -= u * a0[heave, :]
    a[pitch, pitch] += u**2 * a0[heave, heave] / w**2
    b[pitch, pitch] += u**2 * b0[heave, heave] / w**2
    return a, b


def response(system: TowedBargeWaves, eq: Any | None = None, *, fitted: bool = False) -> tuple[np.ndarray, float]:
    """(xi a (m,) complex, w_e [rad/s]): the steady complex amplitude of the free DOFs in the system's
    first wave component (module docstring); ``fitted``: with the fitted radiation model's A(w), B(w)
    (``fitted_coefficients``) instead of the database's table."""
    eq = system.equilibrium() if eq is None else eq
    f = np.asarray(system.free)
    kl, bl = linear_loads(system, eq)
    w = system.waves
    a, omega, k, mu, phi = (float(np.asarray(v)[0]) for v in (w.amplitude, w.frequency, w.wavenumber, w.direction,
                                                              w.phase))  # fmt: skip
    u = float(system.speed)
    w_e = omega - k * u * np.cos(mu)
    db = system.db
    grid = np.asarray(db.frequency)
    if fitted:
        am, bm = fitted_coefficients(system, abs(w_e))
    else:
        am = _interp(np.asarray(db.added_mass), grid, abs(w_e))[np.ix_(f, f)]
        bm = _interp(np.asarray(db.damping), grid, abs(w_e))[np.ix_(f, f)]
    if system.speed_memory is not None:
        am, bm = speed_corrected(am, bm, abs(w_e), u, system.free.index(2), system.free.index(4))
    eta = np.asarray(eq["eta"])
    x0 = float(system.origin_x) + eta[0]
    y0 = eta[1]
    force = np.asarray(excitation_transfer(db, w_e, mu - eta[5]))[f]
    if system.speed_diffraction:  # STF's diffraction pitch moment -U / (i w_e) F_D,3 (model docstring)
        heave_diffraction = complex(np.asarray(diffraction_transfer(db, w_e, mu - eta[5]))[2])
        force[system.free.index(4)] += -u * heave_diffraction / (1j * w_e)
    phase0 = -k * (x0 * np.cos(mu) + y0 * np.sin(mu)) + phi
    z = -(w_e**2) * (np.asarray(system.mass)[np.ix_(f, f)] + am) + 1j * w_e * (bm + bl) + kl
    return np.linalg.solve(z, force * np.exp(1j * phase0)) * a, float(w_e)


def fitted_coefficients(system: TowedBargeWaves, w: float) -> tuple[np.ndarray, np.ndarray]:
    """(A(w), B(w)) (m, m) of the system's fitted radiation model (what the time domain integrates):
    K(i w) = C_r (i w - A_r)^-1 B_r = B(w) + i w (A(w) - A_inf)."""
    ss = system.radiation
    a, b, c = (np.asarray(v) for v in (ss.a, ss.b, ss.c))
    k = c @ np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b)
    return np.asarray(ss.added_mass_inf) + k.imag / w, k.real
