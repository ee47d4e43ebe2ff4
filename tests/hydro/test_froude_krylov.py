"""The barges' Froude-Krylov tables (``froude_krylov`` in the databases, ``towjax.hydro.make_db.froude_krylov``)
and the diffraction's forward-speed pitch moment built on them (``physics.wave_excitation``)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from towjax.hydro import database
from towjax.physics.wave_excitation import diffraction_speed_moment, diffraction_transfer, excitation_transfer
from towjax.physics.wave_kinematics import WaveComponents

BARGES = ("barge_1B", "barge_2B", "barge_1B_raked", "barge_2B_raked")
RHO, G = 1025.0, 9.80665


@pytest.mark.parametrize("hull", ("barge_1B", "barge_2B"))
def test_box_froude_krylov_heave_in_head_seas_is_the_closed_form(hull):
    """A box L x B x d in deep water, head seas, the wave's crest at the reference point at t = 0:
    the incident pressure rho g a exp(-k d) cos(k x) on the bottom pushes it up, so (heave down)
    F_FK,3 = -rho g B exp(-k d) (2 / k) sin(k L / 2), real. The mesh integral (one point per 2.0 or
    2.5 m panel) within 0.5 % of the heave's peak over the whole band (observed <= 0.11 %)."""
    db = database.load(hull)
    length, breadth, draft = (dict(db.dimensions)[k] for k in ("length_m", "breadth_m", "draft_m"))
    w = np.asarray(db.frequency)
    k = w**2 / G
    head = int(np.argmin(np.abs(np.asarray(db.heading) - np.pi)))
    fk = np.asarray(db.froude_krylov_re)[:, head, 2] + 1j * np.asarray(db.froude_krylov_im)[:, head, 2]
    exact = -RHO * G * breadth * np.exp(-k * draft) * (2.0 / k) * np.sin(k * length / 2.0)
    assert np.max(np.abs(fk - exact)) < 5e-3 * np.max(np.abs(exact))


@pytest.mark.parametrize("hull", BARGES)
def test_froude_krylov_tends_to_the_hydrostatic_heave_stiffness(hull):
    """As w -> 0 the wave is a slow change of level: F_FK,3 / a -> -C33 = -rho g A_wp (heave down).
    At the table's lowest frequency (0.1 rad/s, lambda ~ 6 km) within 0.5 % (observed 0.27-0.30 %:
    k d and (k L)^2 / 24 at 0.1 rad/s); the diffraction there is small (< 2 % of |F3|)."""
    db = database.load(hull)
    fk = np.asarray(db.froude_krylov_re)[0, :, 2]
    c33 = float(np.asarray(db.hydrostatic_stiffness)[2, 2])
    np.testing.assert_allclose(fk, -c33, rtol=5e-3)
    total = np.abs(np.asarray(excitation_transfer(db, float(db.frequency[0]), np.asarray(db.heading))))[:, 2]
    diffraction = np.abs(np.asarray(diffraction_transfer(db, float(db.frequency[0]), np.asarray(db.heading))))[:, 2]
    assert np.all(diffraction < 0.02 * total)


def test_a_database_without_the_table_is_refused_naming_it():
    db = database.load("tug_yoon_kim")
    assert db.froude_krylov_re is None
    with pytest.raises(ValueError, match="froude_krylov"):
        diffraction_transfer(db, 1.0, np.pi)


def test_diffraction_speed_moment_is_minus_u_times_the_integral_of_the_heave_diffraction():
    """f_5(t) = -U int F_D,3 dt: its time derivative (central differences, the body moving at the
    speed it carries) is -U times the heave diffraction force at that instant, within 1e-6 of its
    amplitude; the other entries are zero, and at U = 0 it vanishes."""
    db = database.load("barge_1B_raked")
    one = {"amplitude": [0.7], "frequency": [0.9], "wavenumber": [0.9**2 / G], "phase": [0.4], "direction": [np.pi]}
    waves = WaveComponents(**{k: jnp.asarray(v) for k, v in one.items()}, depth=jnp.asarray(np.inf),
                           gravity=jnp.asarray(G))  # fmt: skip
    u = 3.6

    def moment(t: float) -> np.ndarray:
        return np.asarray(diffraction_speed_moment(db, waves, t, u, x=u * t, velocity_north=u))

    def heave_diffraction(t: float) -> float:
        k = 0.9**2 / G
        w_e = 0.9 + k * u  # head seas, mu = pi
        theta = 0.9 * t + k * (u * t) + 0.4
        return float(np.real(0.7 * complex(np.asarray(diffraction_transfer(db, w_e, np.pi))[2]) * np.exp(1j * theta)))

    h = 1e-4
    for t in (0.0, 1.3, 7.9):
        m = moment(t)
        assert np.all(m[[0, 1, 2, 3, 5]] == 0.0)
        rate = (moment(t + h)[4] - moment(t - h)[4]) / (2 * h)
        scale = u * 0.7 * abs(complex(np.asarray(diffraction_transfer(db, 0.9 + 0.9**2 / G * u, np.pi))[2]))
        assert abs(rate - (-u * heave_diffraction(t))) < 1e-6 * scale
    assert np.all(np.asarray(diffraction_speed_moment(db, waves, 2.0, 0.0, velocity_north=u)) == 0.0)
