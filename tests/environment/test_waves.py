"""Sea states: spectra against MHKiT and DNV-RP-C205's formulas, realisations, linear kinematics,
the [waves] config check. Reference numbers are written here with their tolerance and reason."""

from __future__ import annotations

import math
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from towjax.analysis.spectral import periodogram
from towjax.core.registry import ConfigError, case_key
from towjax.environment.config import build_waves, check_waves, resolve_waves, sea_state_codes
from towjax.physics import wave_kinematics as wk
from towjax.physics import wave_spectra as ws
from towjax.physics.wave_realisation import realise

G = wk.GRAVITY


# ---- spectra ------------------------------------------------------------------------------------


def _dnv_jonswap(omega: np.ndarray, hs: float, tp: float, gamma: float) -> np.ndarray:
    """DNV-RP-C205 eqs. 3.5.3 and 3.5.5 written out independently of towjax (NumPy)."""
    wp = 2 * np.pi / tp
    pm = 5.0 / 16.0 * hs**2 * wp**4 * omega**-5.0 * np.exp(-5.0 / 4.0 * (omega / wp) ** -4.0)
    sigma = np.where(omega <= wp, 0.07, 0.09)
    return (1 - 0.287 * np.log(gamma)) * pm * gamma ** np.exp(-0.5 * ((omega - wp) / (sigma * wp)) ** 2)


SEAS = [(0.3, 7.5), (0.88, 7.5), (1.88, 8.8), (3.25, 9.7), (1.0, 4.0)]  # sea states 2-5 and a steep one


@pytest.mark.parametrize("hs,tp", SEAS)
@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0, "dnv"])
def test_jonswap_matches_mhkit(hs, tp, gamma):
    """towjax's JONSWAP equals MHKiT's ``jonswap_spectrum`` (IEC TS 62600-2, the same DNV
    normalisation) on the same grid to 1e-6 relative (observed ~5e-13: the same formula in
    another order of operations); S_f(f) = 2 pi S(2 pi f). Where MHKiT underflows to 0 (far below
    the peak) towjax's value must be negligible too."""
    resource = pytest.importorskip("mhkit.wave.resource")
    f = np.linspace(0.01, 1.0, 400)
    g = float(ws.dnv_peak_enhancement(hs, tp)) if gamma == "dnv" else gamma
    ref = np.asarray(resource.jonswap_spectrum(f, tp, hs, gamma=None if gamma == "dnv" else gamma)).ravel()
    got = 2 * np.pi * np.asarray(ws.jonswap(2 * np.pi * f, hs, tp, g))
    nz = ref > 0
    np.testing.assert_allclose(got[nz], ref[nz], rtol=1e-6)
    assert np.all(got[~nz] < 1e-30 * ref.max())


@pytest.mark.parametrize("hs,tp", SEAS)
def test_pierson_moskowitz_matches_mhkit(hs, tp):
    """As above for ``pierson_moskowitz_spectrum``: 1e-6 relative."""
    resource = pytest.importorskip("mhkit.wave.resource")
    f = np.linspace(0.01, 1.0, 400)
    ref = np.asarray(resource.pierson_moskowitz_spectrum(f, tp, hs)).ravel()
    got = 2 * np.pi * np.asarray(ws.pierson_moskowitz(2 * np.pi * f, hs, tp))
    nz = ref > 0
    np.testing.assert_allclose(got[nz], ref[nz], rtol=1e-6)
    assert np.all(got[~nz] < 1e-30 * ref.max())


@pytest.mark.parametrize("gamma", [1.0, 3.3, 7.0])
def test_jonswap_matches_dnv_formula_written_out(gamma):
    """Without MHKiT: the closed form of DNV-RP-C205 written in NumPy above, 1e-12 relative
    (rounding only); gamma = 1 is Pierson-Moskowitz exactly."""
    omega = np.linspace(0.05, 6.0, 500)
    np.testing.assert_allclose(
        np.asarray(ws.jonswap(omega, 2.0, 8.0, gamma)), _dnv_jonswap(omega, 2.0, 8.0, gamma), rtol=1e-12
    )
    np.testing.assert_allclose(
        np.asarray(ws.jonswap(omega, 2.0, 8.0, 1.0)), np.asarray(ws.pierson_moskowitz(omega, 2.0, 8.0)), rtol=1e-14
    )


def test_spectra_vanish_at_zero_frequency_with_finite_gradients():
    omega = jnp.array([0.0, -1.0, 0.5])
    assert np.all(np.asarray(ws.jonswap(omega, 2.0, 8.0))[:2] == 0.0)
    grad = jax.grad(lambda h: jnp.sum(ws.jonswap(omega, h, 8.0)))(2.0)
    assert np.isfinite(grad)


OMEGA = np.linspace(1e-3, 40.0, 400_001)  # dw = 1e-4 rad/s: Tp resolved to ~0.01 %, tail to 40 rad/s


@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0])
def test_jonswap_moments_give_back_hs_and_tp(gamma):
    """4 sqrt(m0) = Hs within 1 % (DNV's A_gamma normalisation is approximate: observed 0.04 %,
    0.14 %, 0.10 %, 0.02 % for these gammas; at gamma = 7 it is 0.9 %) and the peak at Tp within
    1 % (grid resolution 0.01 %)."""
    s = ws.jonswap(OMEGA, 2.0, 8.0, gamma)
    assert float(ws.significant_height(OMEGA, s)) == pytest.approx(2.0, rel=0.01)
    assert float(ws.peak_period(OMEGA, s)) == pytest.approx(8.0, rel=0.01)


def test_pierson_moskowitz_moments_and_ittc_forms():
    """PM: m0 = Hs^2 / 16 exactly (1e-6: trapezoid on the fine grid), T1 = 0.7718 Tp (1e-3: the
    m1 tail beyond 40 rad/s is ~3e-4 of m1). ITTC's printed form 173 Hs^2 T1^-4 w^-5
    exp(-691 T1^-4 w^-4) (Lewis 1989) equals the PM shape within 0.5 % where S > 1 % of the peak
    (its constants are rounded: 5/16 (2 pi)^4 (T1/Tp)^4 = 172.76, 5/4 (2 pi)^4 (T1/Tp)^4 = 691.0)."""
    s = ws.pierson_moskowitz(OMEGA, 2.0, 8.0)
    assert float(ws.spectral_moment(OMEGA, s, 0)) == pytest.approx(2.0**2 / 16, rel=1e-6)
    assert float(ws.mean_period(OMEGA, s)) == pytest.approx(8.0 * ws.ITTC_T1_OVER_TP, rel=1e-3)
    assert ws.ITTC_T1_OVER_TP == pytest.approx(0.7718, abs=1e-4)
    t1 = 8.0 * ws.ITTC_T1_OVER_TP
    omega = np.linspace(0.3, 3.0, 300)
    printed = 173.0 * 2.0**2 / t1**4 * omega**-5 * np.exp(-691.0 / (t1**4 * omega**4))
    ours = np.asarray(ws.ITTCSpectrum.from_mean_period(2.0, t1).density(omega))
    big = ours > 0.01 * ours.max()
    np.testing.assert_allclose(ours[big], printed[big], rtol=5e-3)


def test_seed_004_jonswap_form():
    """Eq. (4) of the towfish paper (seed 004): Hs from m0 within 1 % (rounded constants;
    observed 0.02 %) and the peak at 0.191 w T1 = 1, i.e. Tp = 2 pi 0.191 T1 = 1.200 T1 (0.5 %)."""
    s = ws.jonswap_ittc(OMEGA, 2.0, 6.0)
    assert float(ws.significant_height(OMEGA, s)) == pytest.approx(2.0, rel=0.01)
    assert float(ws.peak_period(OMEGA, s)) == pytest.approx(2 * np.pi * 0.191 * 6.0, rel=5e-3)


def test_dnv_peak_enhancement_branches():
    """DNV-RP-C205 3.5.5.5: 5 below Tp / sqrt(Hs) = 3.6, 1 above 5, exp(5.75 - 1.15 r) between."""
    assert float(ws.dnv_peak_enhancement(4.0, 7.0)) == 5.0  # r = 3.5
    assert float(ws.dnv_peak_enhancement(1.0, 6.0)) == 1.0  # r = 6
    assert float(ws.dnv_peak_enhancement(4.0, 8.6)) == pytest.approx(math.exp(5.75 - 1.15 * 4.3), rel=1e-12)


@pytest.mark.parametrize("s", [1.0, 5.0, 15.5])
def test_cos2s_spreading_integrates_to_one(s):
    """The normalisation Gamma(s+1) / (2 sqrt(pi) Gamma(s+1/2)): integral 1 to 1e-8 (trapezoid
    on 20001 points of a smooth periodic function)."""
    theta = np.linspace(-np.pi, np.pi, 20001)
    d = np.asarray(ws.cos2s_spreading(theta, 0.0, s))
    assert np.trapezoid(d, theta) == pytest.approx(1.0, abs=1e-8)


# ---- dispersion ---------------------------------------------------------------------------------


def test_dispersion_relation_solved_for_every_kh():
    """w^2 = g k tanh(k h) to 1e-12 relative from k h = 1e-4 (shallow) to 1e3 (deep); shallow
    limit k = w / sqrt(g h) and deep limit k = w^2 / g (h = inf exact)."""
    depth = 10.0
    omega = jnp.sqrt(G / depth * jnp.logspace(-4, 3, 200) * jnp.tanh(jnp.logspace(-4, 3, 200)))
    k = wk.dispersion_wavenumber(omega, depth)
    np.testing.assert_allclose(np.asarray(G * k * jnp.tanh(k * depth)), np.asarray(omega**2), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(k * depth), np.logspace(-4, 3, 200), rtol=1e-10)
    assert float(wk.dispersion_wavenumber(1e-4, 10.0)) == pytest.approx(1e-4 / math.sqrt(G * 10.0), rel=1e-6)
    assert float(wk.dispersion_wavenumber(1.3, jnp.inf)) == 1.3**2 / G
    assert float(wk.dispersion_wavenumber(0.0, 10.0)) == 0.0


def test_dispersion_gradients_are_the_implicit_ones():
    """dk/dw and dk/dh from jax.grad against the implicit function theorem of F = g k tanh(kh) - w^2
    (1e-10 relative: both exact) and central finite differences (1e-6: FD truncation)."""
    w, h = 0.9, 12.0
    k = float(wk.dispersion_wavenumber(w, h))
    sech2 = 1.0 / math.cosh(k * h) ** 2
    dF_dk = G * math.tanh(k * h) + G * k * h * sech2
    dk_dw, dk_dh = jax.grad(lambda w_, h_: wk.dispersion_wavenumber(w_, h_), argnums=(0, 1))(w, h)
    assert float(dk_dw) == pytest.approx(2 * w / dF_dk, rel=1e-10)
    assert float(dk_dh) == pytest.approx(-G * k * k * sech2 / dF_dk, rel=1e-10)
    eps = 1e-6
    fd = (float(wk.dispersion_wavenumber(w + eps, h)) - float(wk.dispersion_wavenumber(w - eps, h))) / (2 * eps)
    assert float(dk_dw) == pytest.approx(fd, rel=1e-6)


# ---- kinematics ---------------------------------------------------------------------------------


def _components(depth: float = 20.0, n: int = 6, seed: int = 3, spreading=5.0):
    return realise(ws.JONSWAP(2.0, 7.0), case_key(seed), n, heading=0.4, spreading=spreading, depth=depth)


_POINT = (3.0, -2.0, 1.5, 11.0)  # north, east, depth [m], time [s]


@jax.jit
def _field(c: wk.WaveComponents) -> dict:
    """Everything the identities below compare, in one compiled function (shared by the depths)."""
    x, y, z, t = _POINT
    return dict(
        jac=jax.jacfwd(lambda p: wk.particle_velocity(c, p[0], p[1], p[2], t))(jnp.array([x, y, z])),
        w_up_surface=-wk.particle_velocity(c, x, y, 0.0, t)[2],
        deta_dt=jax.grad(lambda t_: wk.elevation(c, x, y, t_))(t),
        w_bottom=wk.particle_velocity(c, x, y, jnp.where(jnp.isfinite(c.depth), c.depth, 0.0), t)[2],
        dv_dt=jax.jacfwd(lambda t_: wk.particle_velocity(c, x, y, z, t_))(t),
        acceleration=wk.particle_acceleration(c, x, y, z, t),
        p0=wk.dynamic_pressure(c, x, y, 0.0, t, density=1025.0),
        eta=wk.elevation(c, x, y, t),
        together=wk.kinematics(c, x, y, z, t, density=1025.0),
        separate=wk.Kinematics(
            wk.elevation(c, x, y, t),
            wk.particle_velocity(c, x, y, z, t),
            wk.particle_acceleration(c, x, y, z, t),
            wk.dynamic_pressure(c, x, y, z, t, density=1025.0),
        ),
    )


@pytest.mark.parametrize("depth", [8.0, 30.0, math.inf])
def test_linear_wave_field_satisfies_its_equations(depth):
    """The kinematics are the linear potential flow: continuity div u = 0 (NED: du_N/dx + du_E/dy +
    dw_down/dz), the kinematic surface condition w_up(z = 0) = d eta / dt, no flow through the
    seabed (w = 0 at z = h), acceleration = d u / dt, and p_dyn(z = 0) = rho g eta. All to 1e-9 of
    the scale (autodiff is exact; rounding only). ``kinematics`` equals the separate calls (1e-12)."""
    out = _field(_components(depth))
    together, separate = out.pop("together"), out.pop("separate")
    for a, b in zip(jax.tree.leaves(together), jax.tree.leaves(separate), strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-12, atol=1e-12)
    f = {k: np.asarray(v) for k, v in out.items()}
    scale = np.max(np.abs(f["jac"]))
    assert abs(np.trace(f["jac"])) < 1e-9 * scale
    assert f["w_up_surface"] == pytest.approx(f["deta_dt"], rel=1e-9)
    if math.isfinite(depth):
        assert abs(f["w_bottom"]) < 1e-12 * scale
    np.testing.assert_allclose(f["acceleration"], f["dv_dt"], rtol=1e-9, atol=1e-12)
    assert f["p0"] == pytest.approx(1025.0 * G * f["eta"], rel=1e-9)


def test_deep_water_regular_wave_values():
    """One deep-water component of a = 1 m, w = 0.8 rad/s travelling east: |u| = a w e^(-kz),
    crest under x = 0 at t = 0, pressure decays as e^(-kz) (hand formulas, 1e-12)."""
    k = 0.8**2 / G
    c = wk.WaveComponents(
        amplitude=jnp.array([1.0]), frequency=jnp.array([0.8]), wavenumber=jnp.array([k]), phase=jnp.array([0.0]),
        direction=jnp.array([math.pi / 2]), depth=jnp.array(jnp.inf), gravity=jnp.array(G),
    )  # fmt: skip
    v = np.asarray(wk.particle_velocity(c, 0.0, 0.0, 5.0, 0.0))
    np.testing.assert_allclose(v, [0.0, 0.8 * math.exp(-5 * k), 0.0], atol=1e-12)
    assert float(wk.elevation(c, 0.0, 0.0, 0.0)) == pytest.approx(1.0)
    assert float(wk.dynamic_pressure(c, 0.0, 0.0, 5.0, 0.0)) == pytest.approx(wk.WATER_DENSITY * G * math.exp(-5 * k))


def test_encounter_frequency_is_the_rate_of_phase_along_the_track():
    """For a body moving at (V_N, V_E) the phase of each component at its position advances at
    w_e = w - k V cos(mu - course) (jvp of the phase along x(t) = x0 + V t, 1e-12); head seas give
    w + k U."""
    c = _components(math.inf, spreading=None)
    vn, ve = 3.0, -1.0
    phase = lambda t: wk._phase(c, 2.0 + vn * t, 1.0 + ve * t, t)  # noqa: E731
    _, rate = jax.jvp(phase, (5.0,), (1.0,))
    np.testing.assert_allclose(np.asarray(wk.encounter_frequency(c, vn, ve)), np.asarray(rate), rtol=1e-12)
    head = wk.encounter_frequency(c, -3.0 * jnp.cos(0.4), -3.0 * jnp.sin(0.4))
    np.testing.assert_allclose(np.asarray(head), np.asarray(c.frequency + c.wavenumber * 3.0), rtol=1e-12)
    assert float(wk.relative_heading(math.pi, 0.0)) == pytest.approx(math.pi)
    assert float(wk.relative_heading(math.pi / 2 + 0.3, 0.3)) == pytest.approx(math.pi / 2)


# ---- realisations -------------------------------------------------------------------------------


def _leaves(c) -> list[np.ndarray]:
    return [np.asarray(x) for x in jax.tree.leaves(c)]


def test_same_key_same_components_bitwise_and_different_keys_differ():
    sea = ws.JONSWAP(1.0, 7.5)
    a = realise(sea, case_key(11), 10, spreading=4.0)
    b = realise(sea, case_key(11), 10, spreading=4.0)
    c = realise(sea, case_key(12), 10, spreading=4.0)
    assert all(np.array_equal(x, y) for x, y in zip(_leaves(a), _leaves(b), strict=True))
    for field in ("frequency", "phase", "direction"):
        assert not np.any(np.asarray(getattr(a, field)) == np.asarray(getattr(c, field))), field


@pytest.mark.slow  # one of the default run's slowest (issue 29's --durations pass); CI runs it
def test_same_seed_same_sea_in_another_process():
    """The components of seed 2024 computed in a fresh Python process are bitwise those of this one."""
    code = (
        "import towjax; towjax.enable_x64(); import numpy as np, jax;"
        "from towjax.environment.config import build_waves;"
        "c = build_waves({'sea_state': 4, 'spreading_s': 6.0}, 2024);"
        "print(''.join(np.asarray(x).tobytes().hex() for x in jax.tree.leaves(c)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    here = build_waves({"sea_state": 4, "spreading_s": 6.0}, 2024)
    assert out == "".join(np.asarray(x).tobytes().hex() for x in jax.tree.leaves(here))


def test_equal_energy_variance_is_the_band_m0():
    """Equal-energy bins: sum a^2 / 2 = m0 of the band exactly (1e-12), and m0 of the band
    [0.5, 4] w_p is m0 = Hs^2 / 16 of the whole JONSWAP spectrum within 1 % (0.5 % lies above
    4 w_p; A_gamma's error 0.1 %)."""
    sea = ws.JONSWAP(2.0, 8.0, 3.3)
    c = realise(sea, case_key(0), 25)
    grid = sea.peak_frequency * np.linspace(0.5, 4.0, 4096)
    m0_band = np.trapezoid(np.asarray(sea.density(grid)), grid)
    assert float(c.variance) == pytest.approx(m0_band, rel=1e-12)
    assert float(c.variance) == pytest.approx(2.0**2 / 16, rel=0.01)
    assert np.all(np.diff(np.asarray(c.frequency)) > 0)


@pytest.mark.parametrize("selection", ["equal_energy", "equal_width"])
def test_ensemble_variance_converges_to_m0(selection):
    """Over M = 4000 seeds the mean of eta^2 at a fixed point and time is m0 of the band within
    4 standard errors (the standard error is estimated from the same samples: std(eta^2) / sqrt(M),
    about 2.2 % of m0; a 4-sigma miss has probability 6e-5)."""
    sea = ws.JONSWAP(1.5, 7.0)
    grid = sea.peak_frequency * np.linspace(0.5, 4.0, 4096)
    m0_band = np.trapezoid(np.asarray(sea.density(grid)), grid)
    keys = jax.vmap(lambda i: jax.random.key_data(jax.random.PRNGKey(i)))(jnp.arange(4000))

    def eta2(key):
        c = realise(sea, key, 10, selection=selection)
        return wk.elevation(c, 10.0, 5.0, 30.0) ** 2

    samples = np.asarray(jax.jit(jax.vmap(eta2))(keys))
    se = samples.std() / math.sqrt(samples.size)
    assert abs(samples.mean() - m0_band) < 4 * se
    assert se < 0.03 * m0_band  # the test has the power it claims


@pytest.mark.slow
def test_ensemble_variance_converges_to_m0_tightly():
    """As ``test_ensemble_variance_converges_to_m0`` over 200000 seeds with short-crested
    equal-width seas in 40 m of water (standard error ~0.3 % of m0; 4 sigma)."""
    sea = ws.JONSWAP(2.5, 9.0)
    keys = jax.vmap(lambda i: jax.random.key_data(jax.random.PRNGKey(i)))(jnp.arange(200_000))

    def one(key):
        c = realise(sea, key, 20, selection="equal_width", spreading=6.0, depth=40.0)
        return wk.elevation(c, 3.0, 4.0, 50.0) ** 2

    eta2 = np.asarray(jax.jit(jax.vmap(one))(keys))
    grid = sea.peak_frequency * np.linspace(0.5, 4.0, 4096)
    m0_band = np.trapezoid(np.asarray(sea.density(grid)), grid)
    assert abs(eta2.mean() - m0_band) < 4 * eta2.std() / math.sqrt(eta2.size)


@pytest.mark.parametrize("selection,tolerance", [("equal_energy", 0.03), ("equal_width", 0.10)])
def test_periodogram_follows_the_spectrum(selection, tolerance):
    """One realisation of N = 200 components recorded for 32768 s (dt = 0.5 s): the cumulative
    energy of its periodogram follows the cumulative integral of S over [0.5, 4] w_p, the largest
    gap at most ``tolerance`` of m0 (a Kolmogorov-type distance). Equal-energy: 3 % (each component
    is a step of 1/200 = 0.5 %, beats of close components over a finite record ~1 %; observed
    0.7-1.2 % over four seeds); equal-width: 10 % (each amplitude is S at one random point of its
    bin, which near the JONSWAP peak varies by tens of percent across a bin; observed 4-6 %). The
    record's mean square equals the realisation's variance within 2 % (observed 0.6 %)."""
    sea = ws.JONSWAP(2.0, 8.0)
    c = realise(sea, case_key(5), 200, selection=selection)
    dt, n = 0.5, 65536
    eta = np.asarray(jax.jit(wk.elevation)(c, 0.0, 0.0, np.arange(n) * dt))
    omega, power = (np.asarray(a) for a in periodogram(eta, dt))
    dw = omega[1] - omega[0]
    wp = float(sea.peak_frequency)
    inside = (omega > 0.5 * wp) & (omega < 4.0 * wp)
    record = np.cumsum(power)[inside] * dw
    spectrum = np.cumsum(np.asarray(sea.density(omega)))[inside] * dw
    spectrum -= spectrum[0] - record[0]  # both start at the lower band edge
    assert np.max(np.abs(record - spectrum)) < tolerance * float(c.variance)
    assert float(np.mean(eta**2)) == pytest.approx(float(c.variance), rel=0.02)


def test_random_frequencies_avoid_the_early_repeat():
    """Equally spaced frequencies w_j = w_0 + j dw repeat the record after T = 2 pi / dw up to one
    common phase shift: the analytic signal Z(t) = sum a_j e^(i theta_j) has |corr(Z(t), Z(t + T))| = 1.
    Frequencies drawn inside equal-width bins do not repeat (|corr| < 0.8 over 600 s)."""
    sea = ws.JONSWAP(2.0, 8.0)
    n = 50
    c = realise(sea, case_key(9), n, selection="equal_width")
    dw = float(sea.peak_frequency) * 3.5 / n
    lag = 2 * np.pi / dw
    t = np.linspace(0.0, 600.0, 3001)
    centred = wk.WaveComponents(
        amplitude=c.amplitude, frequency=sea.peak_frequency * 0.5 + (jnp.arange(n) + 0.5) * dw, wavenumber=c.wavenumber,
        phase=c.phase, direction=c.direction, depth=c.depth, gravity=c.gravity,
    )  # fmt: skip

    def corr(comp):
        a, b = (
            np.asarray(jnp.sum(comp.amplitude * jnp.exp(1j * wk._phase(comp, 0.0, 0.0, s)), -1)) for s in (t, t + lag)
        )
        return abs(np.vdot(a, b)) / math.sqrt(np.vdot(a, a).real * np.vdot(b, b).real)

    assert corr(centred) > 0.999
    assert corr(c) < 0.8


def test_long_and_short_crested_directions():
    """Long-crested: every component travels to the heading. Short-crested cos-2s: over 20000
    draws E[cos(mu - heading)] = s / (s + 1) within 4 standard errors."""
    sea = ws.PiersonMoskowitz(1.0, 6.0)
    long = realise(sea, case_key(1), 12, heading=1.2)
    assert np.all(np.asarray(long.direction) == 1.2)
    s = 4.0
    short = realise(sea, case_key(1), 20000, heading=1.2, spreading=s, selection="equal_width")
    cosines = np.cos(np.asarray(short.direction) - 1.2)
    assert abs(cosines.mean() - s / (s + 1)) < 4 * cosines.std() / math.sqrt(cosines.size)


def test_jit_vmap_grad_over_sea_state_heading_and_seed():
    """vmap over (Hs, Tp, heading, key) equals a Python loop (1e-12); the gradient of the
    elevation w.r.t. Hs equals central finite differences (1e-7: eta is linear in Hs, FD exact
    up to rounding) and eta / Hs (homogeneity); the gradient w.r.t. Tp is finite."""
    hs = jnp.array([0.5, 1.0, 2.0])
    tp = jnp.array([6.0, 7.5, 9.0])
    heading = jnp.array([0.0, 1.0, 2.0])
    keys = jnp.stack([case_key(i) for i in range(3)])

    def eta(h, p, mu, key):
        c = realise(ws.JONSWAP(h, p), key, 10, heading=mu, depth=50.0, spreading=3.0)
        return wk.elevation(c, 20.0, -10.0, 7.0)

    batched = jax.jit(jax.vmap(eta))(hs, tp, heading, keys)
    eta = jax.jit(eta)
    loop = [eta(hs[i], tp[i], heading[i], keys[i]) for i in range(3)]
    np.testing.assert_allclose(np.asarray(batched), np.asarray(loop), rtol=1e-12)
    g, g_tp = jax.jit(jax.grad(eta, argnums=(0, 1)))(1.3, 7.0, 0.5, keys[0])
    eps = 1e-4
    fd = (eta(1.3 + eps, 7.0, 0.5, keys[0]) - eta(1.3 - eps, 7.0, 0.5, keys[0])) / (2 * eps)
    assert float(g) == pytest.approx(float(fd), rel=1e-7)
    assert float(g) == pytest.approx(float(eta(1.3, 7.0, 0.5, keys[0])) / 1.3, rel=1e-10)
    assert np.isfinite(float(g_tp))


# ---- bad input ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "make,field",
    [
        (lambda: ws.JONSWAP(-1.0, 8.0), "Hs_m"),
        (lambda: ws.JONSWAP(1.0, 0.0), "Tp_s"),
        (lambda: ws.JONSWAP(1.0, 8.0, 0.5), "gamma"),
        (lambda: ws.JONSWAP(1.0, 8.0, 50.0), "gamma"),
        (lambda: ws.PiersonMoskowitz(float("nan"), 8.0), "Hs_m"),
        (lambda: realise(ws.JONSWAP(1.0, 8.0), case_key(0), 10, heading="north"), "heading"),
        (lambda: realise(ws.JONSWAP(1.0, 8.0), case_key(0), 0), "components"),
        (lambda: realise(ws.JONSWAP(1.0, 8.0), case_key(0), 10, spreading=-2.0), "spreading_s"),
        (lambda: realise(ws.JONSWAP(1.0, 8.0), case_key(0), 10, selection="centre"), "selection"),
    ],
)
def test_bad_physics_input_is_an_error_naming_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_config_errors_all_at_once_naming_field_and_value():
    errors = dict(
        check_waves(
            {"Hs_m": -1.0, "sea_state": 9, "gamma": 0.5, "heading_deg": "north", "components": 2.5, "colour": 1}
        )
    )
    assert errors["waves.Hs_m"] == "must be > 0, got -1.0"
    assert "9" in errors["waves.sea_state"] and "[2, 3, 4, 5, 6, 7, 8]" in errors["waves.sea_state"]
    assert errors["waves.gamma"] == "must be in [1, 7] or 'dnv', got 0.5"
    assert errors["waves.heading_deg"] == "must be a number, got 'north'"
    assert errors["waves.components"] == "must be an integer, got 2.5"
    assert errors["waves.colour"].startswith("unknown key")
    assert check_waves({"sea_state": 2, "Tp_s": 20.0}) == [
        ("waves.Tp_s", "must be in [3.3, 12.8] s (sea state 2), got 20.0")
    ]
    assert check_waves({"sea_state": 5, "Hs_m": 1.0})[0][0] == "waves.Hs_m"
    assert check_waves({"Tp_s": 8.0}) == [("waves.Hs_m", "missing: give Hs_m or sea_state")]
    assert check_waves({"sea_state": 2, "spectrum": "ittc", "gamma": 2.0})[0][0] == "waves.gamma"
    assert (
        check_waves({"sea_state": 2, "omega_min_over_peak": 3.0, "omega_max_over_peak": 2.0})[0][0]
        == "waves.omega_max_over_peak"
    )
    assert check_waves(3.0) == [("waves", "must be a table, got 3.0")]
    # issue 30: gamma beyond DNV-RP-C205's JONSWAP range (at 50 the spectrum would be negative), a
    # sea-state code that is not an integer, and a cross-key rule reported with a single-key error
    too_peaked = check_waves({"Hs_m": 1.0, "Tp_s": 8.0, "gamma": 50.0})
    assert too_peaked == [("waves.gamma", "must be in [1, 7] or 'dnv', got 50.0")]
    assert [p for p, _ in check_waves({"sea_state": 2.0})] == ["waves.sea_state"]
    assert dict(check_waves({"spectrum": "ittc", "gamma": 2.0, "Hs_m": -1.0, "Tp_s": 8.0})).keys() == {
        "waves.Hs_m", "waves.gamma"}


def test_build_waves_rejects_before_building(monkeypatch):
    """A bad table raises ConfigError with every error before any realisation is built or traced."""
    import towjax.environment.config as wc

    def fail(*a, **k):
        raise AssertionError("realise called on an invalid table")

    monkeypatch.setattr(wc, "realise", fail)
    with pytest.raises(ConfigError) as exc:
        build_waves({"Hs_m": -2.0, "Tp_s": "long"}, 0)
    assert [p for p, _ in exc.value.errors] == ["waves.Hs_m", "waves.Tp_s"]


# ---- the [waves] table --------------------------------------------------------------------------


def test_sea_state_table_and_config_resolution():
    """The codes the seeds use are in the table (2 for seed 001; 2 to 5 for seed 004); a code alone
    gives its representative Hs and most probable Tp; 'dnv' gamma follows DNV-RP-C205."""
    table = sea_state_codes()
    assert {2, 3, 4, 5} <= set(table)
    for code, row in table.items():
        lo, hi = row["hs_range_m"]
        assert lo < row["hs_m"] <= hi, code
        assert row["tp_range_s"][0] < row["tp_s"] < row["tp_range_s"][1], code
    r = resolve_waves({"sea_state": 2, "spectrum": "ittc"})
    assert (r["Hs_m"], r["Tp_s"], r["gamma"]) == (0.3, 7.5, None)
    r = resolve_waves({"Hs_m": 4.0, "Tp_s": 7.0, "gamma": "dnv"})
    assert r["gamma"] == 5.0


def test_sea_state_and_heading_are_sweep_axes_and_seed_handling():
    """Sea states and headings change leaves, not the pytree structure (so they vmap as sweep
    axes); the case seed draws the sea unless the table fixes one."""
    a = build_waves({"sea_state": 2, "heading_deg": 90.0}, 1)
    b = build_waves({"sea_state": 5, "heading_deg": 180.0}, 2)
    assert jax.tree.structure(a) == jax.tree.structure(b)
    assert [x.shape for x in jax.tree.leaves(a)] == [x.shape for x in jax.tree.leaves(b)]
    np.testing.assert_allclose(np.asarray(a.direction), math.pi / 2)
    fixed = [build_waves({"sea_state": 3, "seed": 42}, s) for s in (1, 2)]
    assert np.array_equal(np.asarray(fixed[0].phase), np.asarray(fixed[1].phase))
    assert not np.array_equal(
        np.asarray(build_waves({"sea_state": 3}, 1).phase), np.asarray(build_waves({"sea_state": 3}, 2).phase)
    )
    seed001 = build_waves({"spectrum": "ittc", "sea_state": 2, "components": 10, "heading_deg": 90.0}, 0)
    assert seed001.amplitude.shape == (10,)
    assert 4 * math.sqrt(float(seed001.variance)) == pytest.approx(0.3, rel=0.01)


# ---- plots --------------------------------------------------------------------------------------


def test_figures_show_spectrum_periodogram_and_record():
    from matplotlib.figure import Figure

    from towjax.plots_waves import figure_elevation, figure_spectrum

    sea = ws.JONSWAP(2.0, 8.0)
    c = realise(sea, case_key(0), 50)
    t = np.arange(4096) * 0.5
    eta = np.asarray(wk.elevation(c, 0.0, 0.0, t))
    omega = np.linspace(0.01, 3.0, 600)
    fig = figure_spectrum(omega, np.asarray(sea.density(omega)), t, eta, title="JONSWAP")
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    assert len(ax.lines) == 2 and "Hs = 2.00 m" in ax.get_legend().get_texts()[0].get_text()
    fig2 = figure_elevation(t[:200], np.stack([eta[:200], -eta[:200]]), labels=["a", "b"])
    assert len(fig2.axes[0].lines) == 3  # two records and the zero line
