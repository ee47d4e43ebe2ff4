"""Forward-speed terms of the towed barge's heave-pitch hydrodynamics (``barge.forward_speed = "stf"``,
radiation and diffraction, or ``"stf_radiation"``; Salvesen, Tuck & Faltinsen 1970): the
frequency-domain coefficients against the textbook's and against Timman & Newman's symmetry, the
time domain (the memory's momentum output C_r A_r^-1 x, the diffraction's speed moment) against the
frequency domain, the zero-speed limit, the refusal, and seed 002's speed trends.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_towed_barge import (
    SEED002_BASE,
    SEED002_HEAVE_SPEED,
    SEED002_PITCH_SPEED,
    assert_settles_to_the_rao,
    pct,
    run_batch,
    with_base,
)

from towjax.core import registry
from towjax.core.registry import ConfigError
from towjax.systems.towed_barge_waves.linear import response, speed_corrected

STF = {"barge": {"forward_speed": "stf"}}
STF_RADIATION = {"barge": {"forward_speed": "stf_radiation"}}
CASES = {
    "u0509": {}, "u0728": {"tow": {"speed_mps": 0.728}},
    "rao_a": {"barge": {"initial_trim_deg": 0.0}},
    "level_u0728": {"barge": {"initial_trim_deg": 0.0}, "tow": {"speed_mps": 0.728}},
    "rao_b": {"barge": {"initial_trim_deg": 0.0}, "waves": {"wavelength_over_L": 2.0, "heading_deg": 150.0},
              "tow": {"speed_mps": 0.6}},
}  # fmt: skip


@pytest.fixture(scope="module")
def stf_runs() -> dict[str, dict]:
    """Seed 002's structure (1B raked, bridle, surge-heave-pitch) with the STF terms in radiation and
    diffraction (one batch) and in the radiation alone ("radiation <case>", another batch)."""
    runs = run_batch([with_base(with_base(SEED002_BASE, STF), c) for c in CASES.values()])
    out = dict(zip(CASES, runs, strict=True))
    runs = run_batch([with_base(with_base(SEED002_BASE, STF_RADIATION), c) for c in CASES.values()])
    return out | {f"radiation {k}": r for k, r in zip(CASES, runs, strict=True)}


def _symmetric(rng: np.random.Generator, n: int) -> np.ndarray:
    m = rng.normal(size=(n, n))
    return m + m.T + 2 * n * np.eye(n)


def test_speed_corrected_is_the_textbook_stf_in_heave_and_pitch():
    """On symmetric zero-speed A, B (surge, heave, pitch), ``speed_corrected`` gives STF's heave-pitch
    terms as the textbook writes them in these axes (heave down, pitch bow up; Fossen 2011, Handbook
    of Marine Craft Hydrodynamics, sec. 5.4): A33, B33 unchanged, A35 - U B33 / w^2, B35 + U A33,
    A53 + U B33 / w^2, B53 - U A33, A55 + U^2 A33 / w^2, B55 + U^2 B33 / w^2 (to round-off), and the
    surge row and column only the surge-heave coupling's terms; at U = 0 nothing changes."""
    rng = np.random.default_rng(0)
    a0, b0 = _symmetric(rng, 3), _symmetric(rng, 3)
    w, u, h, p = 2.3, 0.7, 1, 2
    a, b = speed_corrected(a0, b0, w, u, h, p)
    assert a[h, h] == a0[h, h] and b[h, h] == b0[h, h]
    np.testing.assert_allclose(a[h, p], a0[h, p] - u * b0[h, h] / w**2, rtol=1e-14)
    np.testing.assert_allclose(b[h, p], b0[h, p] + u * a0[h, h], rtol=1e-14)
    np.testing.assert_allclose(a[p, h], a0[p, h] + u * b0[h, h] / w**2, rtol=1e-14)
    np.testing.assert_allclose(b[p, h], b0[p, h] - u * a0[h, h], rtol=1e-14)
    np.testing.assert_allclose(a[p, p], a0[p, p] + u**2 * a0[h, h] / w**2, rtol=1e-14)
    np.testing.assert_allclose(b[p, p], b0[p, p] + u**2 * b0[h, h] / w**2, rtol=1e-14)
    np.testing.assert_allclose(b[0, p], b0[0, p] + u * a0[0, h], rtol=1e-14)  # surge-heave coupling's share
    assert a[0, 0] == a0[0, 0] and a[0, h] == a0[0, h]
    a_zero, b_zero = speed_corrected(a0, b0, w, 0.0, h, p)
    np.testing.assert_array_equal(a_zero, a0)
    np.testing.assert_array_equal(b_zero, b0)


def test_speed_corrected_keeps_timman_newmans_symmetry():
    """Timman & Newman (1962): at forward speed the coefficients are not symmetric, but
    A_jk(U) = A_kj(-U) and B_jk(U) = B_kj(-U). An independent property (not the formulas again):
    it fails if a sign of any term is flipped."""
    rng = np.random.default_rng(1)
    a0, b0 = _symmetric(rng, 3), _symmetric(rng, 3)
    a, b = speed_corrected(a0, b0, 1.7, 0.9, 1, 2)
    a_back, b_back = speed_corrected(a0, b0, 1.7, -0.9, 1, 2)
    np.testing.assert_allclose(a, a_back.T, rtol=1e-13)
    np.testing.assert_allclose(b, b_back.T, rtol=1e-13)
    assert not np.allclose(a, a.T)  # the speed made them asymmetric


def test_time_domain_settles_to_the_stf_rao(stf_runs):
    """The time domain integrates the STF terms through the memory (nu_eff into the states, U P_heave
    with P = A_inf nu_eff + C_r A_r^-1 x into pitch) and the diffraction's speed moment
    (``diffraction_speed_moment``); the frequency domain adds them to A, B and F (``speed_corrected``,
    -U / (i w_e) F_D,3): two implementations. Head seas lambda = L at 0.509 m/s (w_e 9.7 rad/s) and
    bow seas 150 deg, lambda = 2 L at 0.6 m/s, with both terms and with the radiation's alone,
    fitted at w_e over the last 20 s: every DOF within 2 % complex of the fitted model's RAO
    (observed <= 0.36 %, the window and the nonlinear terms, as without the terms); heave and pitch
    within 2 % of the table's RAO (observed <= 1.5 %, the fit's error), surge within 12 % (observed
    6.3 %: the nearly cancelling surge of the raked hull)."""
    for name in ("rao_a", "rao_b", "radiation rao_a", "radiation rao_b"):
        system = stf_runs[name]["case"].system
        assert system.speed_memory is not None
        assert system.speed_diffraction == (not name.startswith("radiation"))
        assert_settles_to_the_rao(name, stf_runs[name])


def test_the_terms_change_the_head_sea_rao_the_encounter_model_gives(stf_runs):
    """The option is wired: at 0.509 m/s, lambda = L, the STF heave RAO differs from the zero-speed
    one by more than 10 % (observed: 2.50e-3 against 1.82e-3 m, +37 %, and 2.56e-3 with the radiation's
    terms alone; B35 + U A33 couples the large pitch into heave), the diffraction's term moves the
    pitch RAO by more than 1 % (observed +2.1 %), and the frequency domain without the terms is the
    encounter model's."""
    entry = registry.get("towed_barge_waves")
    cfg = with_base(SEED002_BASE, CASES["rao_a"])
    plain = entry.configuration.build_case(cfg).system
    assert plain.speed_memory is None
    xi_plain, _ = response(plain)
    xi_stf, _ = response(stf_runs["rao_a"]["case"].system)
    heave, pitch = plain.free.index(2), plain.free.index(4)
    assert abs(abs(xi_stf[heave]) / abs(xi_plain[heave]) - 1.0) > 0.10
    xi_radiation, _ = response(stf_runs["radiation rao_a"]["case"].system)
    assert abs(abs(xi_stf[pitch]) / abs(xi_radiation[pitch]) - 1.0) > 0.01


def test_the_time_domain_terms_vanish_at_zero_speed_and_grow_with_it(stf_runs):
    """Every STF term carries U: with the speed set to 0 the memory's input is nu and the speed
    force zero (exactly); at U the heave input is shifted by exactly U theta, and the speed force
    of a state is the sum of a part linear and a part quadratic in U (checked at U, 2 U, 3 U)."""
    import equinox as eqx
    import jax.numpy as jnp

    system = stf_runs["u0509"]["case"].system
    rng = np.random.default_rng(2)
    eta, nu = jnp.asarray(rng.normal(size=6) * 0.01), jnp.asarray(rng.normal(size=6) * 0.01)
    x = jnp.asarray(rng.normal(size=system.radiation.order) * 1e-3)
    f = np.asarray(system.free)

    def terms(u: float) -> tuple[np.ndarray, np.ndarray]:
        s = eqx.tree_at(lambda m: m.speed, system, jnp.asarray(u))
        return tuple(np.asarray(v) for v in s.radiation_speed_terms(eta, nu, x))

    nu_eff, force = terms(0.0)
    np.testing.assert_array_equal(nu_eff, np.asarray(nu)[f])
    np.testing.assert_array_equal(force, 0.0)
    nu_eff, f1 = terms(0.5)
    shift = np.zeros(len(f))
    shift[system.free.index(2)] = 0.5 * float(eta[4])
    np.testing.assert_allclose(nu_eff - np.asarray(nu)[f], shift, rtol=1e-12, atol=1e-18)
    _, f2 = terms(1.0)
    _, f3 = terms(1.5)
    np.testing.assert_allclose(f3 - 3 * f2 + 3 * f1, 0.0, atol=1e-12 * np.max(np.abs(f3)))  # third difference


def test_stf_without_heave_and_pitch_is_refused_naming_the_field():
    entry = registry.get("towed_barge_waves")
    with pytest.raises(ConfigError) as err:
        entry.configuration.build_case({"barge": {"forward_speed": "stf", "dofs": "surge,heave"}})
    assert "barge.forward_speed" in str(err.value) and "surge,heave" in str(err.value)
    with pytest.raises(ConfigError) as err:
        entry.configuration.build_case({"barge": {"forward_speed": "strip"}})
    assert "barge.forward_speed" in str(err.value) and "strip" in str(err.value)


def test_seed002_pitch_falls_with_speed_under_stf(stf_runs):
    """Seed 002, 0.509 -> 0.728 m/s: pitch -35.94 % (CFD). With the STF terms the model's pitch falls
    -38.4 % (raked hull; -46.9 % with the radiation's terms alone, -54 % without any): the same
    direction, within a factor of 2 (both)."""
    for prefix in ("", "radiation "):
        m0, m1 = (stf_runs[prefix + k]["metrics"] for k in ("u0509", "u0728"))
        change = pct(m0["pitch_amplitude"], m1["pitch_amplitude"])
        assert change < -1.0 and 0.5 < change / SEED002_PITCH_SPEED < 2.0, (prefix, change)


@pytest.mark.xfail(strict=True, reason=(
    f"seed 002 sec. 4.2: heave {SEED002_HEAVE_SPEED:+.2f} % from 0.509 to 0.728 m/s; model with STF's "
    "forward-speed terms in radiation and diffraction (raked hull): -31 % (radiation's alone -34 %, none "
    "-28.3 %). The terms raise the heave at every speed (+37 % at 0.509, +32 % at 0.728 m/s: B35 + U A33 "
    "couples the pitch into heave) but the excitation, which nearly cancels along the hull at lambda = L, "
    "still falls as w_e grows; the CFD's sinkage and trim transient are not in the model (docs)"))  # fmt: skip
def test_seed002_heave_rises_with_speed_under_stf(stf_runs):
    m0, m1 = (stf_runs[k]["metrics"] for k in ("u0509", "u0728"))
    assert pct(m0["heave_amplitude"], m1["heave_amplitude"]) > 1.0


def _release_heave(run: dict) -> float:
    """Half the peak-to-peak heave [m] in the first 5 s (the trim's release)."""
    keep = run["ts"] <= 5.0
    heave = run["channels"]["heave"][keep]
    return 0.5 * float(heave.max() - heave.min())


def test_the_trim_release_heaves_more_at_speed_through_the_radiation_terms(stf_runs):
    """docs, "The trim's release": in the first 5 s after the seed's 5 deg trim is let go, the STF
    model's heave rises with speed (observed +35.6 % from 0.509 to 0.728 m/s; the CFD's heave
    +40.46 %, window unknown); with the radiation's terms alone the same to 1e-3 (observed to 1 um:
    the diffraction's term plays no part); released level (0 deg trim) it falls (observed -21 %):
    the decaying trim through the radiation's speed coupling is the cause."""
    stf = [_release_heave(stf_runs[k]) for k in ("u0509", "u0728")]
    radiation = [_release_heave(stf_runs[f"radiation {k}"]) for k in ("u0509", "u0728")]
    level = [_release_heave(stf_runs[k]) for k in ("rao_a", "level_u0728")]
    assert pct(*stf) > 20.0, stf
    np.testing.assert_allclose(radiation, stf, rtol=1e-3)
    assert pct(*level) < -1.0, level
