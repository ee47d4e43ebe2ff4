"""The barge towed in waves on a spring towline or a bridle (issue 14; seeds 002 and 003, Fitriadhy et
al., FLOW-3D CFD of a 1:50 barge in head waves), system ``towed_barge_waves``.

Reference numbers are copied here with their source (also in towjax/systems/towed_barge_waves/bridle_towline_cfd.toml).
The CFD found trends that a low-order model need not share; where the model disagrees the test
states the model's own result and docs/towed_barge_waves.md says why (no constant is tuned).
"""

from __future__ import annotations

import copy
import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from towjax.analysis.simulate import simulate
from towjax.core import registry
from towjax.core.registry import ConfigError
from towjax.physics.bridle import Bridle, bridle_loads, legs_for_tow_angle, rigid_apex
from towjax.physics.towline_spring import SpringLine
from towjax.systems.towed_barge_waves.linear import response
from towjax.systems.towed_barge_waves.model import DOF_NAMES, rotation

NAME = "towed_barge_waves"

# seed 002 (symmetrical bridle, barge 1B, lambda = L, 0.509 m/s unless varied), sections 4.1, 4.2, 5:
SEED002_HEAVE_L1_TO_L3 = 17.7  # % heave change, towline l' = 1 -> 3
SEED002_PITCH_L1_TO_L3 = -7.4  # % pitch change, l' = 1 -> 3
SEED002_TENSION_L1_TO_L2 = 8.5  # % max tension, "insignificant"
SEED002_HEAVE_SPEED = 40.46  # % heave, 0.509 -> 0.728 m/s
SEED002_PITCH_SPEED = -35.94  # % pitch, 0.509 -> 0.728 m/s
SEED002_TENSION_SPEED = 24.0  # % tension, 0.509 -> 0.728 m/s
# seed 003 (asymmetrical bridle, barge 2B, 25 deg unless varied), section 4.2:
SEED003_HEAVE_0655_0728 = -2.26  # %
SEED003_PITCH_0655_0728 = -10.2  # %
SEED003_TENSION_0509_0582 = 19.54  # %, "tension grows with speed"
SEED003_PITCH_25_35 = 12.1  # % pitch, tow angle 25 -> 35 deg (section 4.1)

LOADS = jax.jit(bridle_loads)  # one compilation for the bridle checks below
T_END, WINDOW = 40.0, 20.0  # model-scale seconds: 40 s ~ 60 encounter periods; the window skips the 5 deg trim


def pct(a: float, b: float) -> float:
    return 100.0 * (b - a) / a


def run_batch(configs: list[dict]) -> list[dict]:
    """Build, vmap-simulate (one compilation) and measure cases of one structure."""
    entry = registry.get(NAME)
    cases = [entry.configuration.build_case(c) for c in configs]
    systems = jax.tree.map(lambda *x: jnp.stack(x), *[c.system for c in cases])
    y0 = jax.tree.map(lambda *x: jnp.stack(x), *[c.initial_state for c in cases])
    opts = cases[0].options.kwargs()
    traj = jax.jit(jax.vmap(lambda s, y: simulate(s, y, **opts)))(systems, y0)
    out = []
    for i, c in enumerate(cases):
        ch = {k: np.asarray(v[i]) for k, v in traj.channels.items()}
        ts = np.asarray(traj.ts[i])
        metrics = {k: float(v) for k, v in c.system.metrics(jnp.asarray(ts), ch, c.window_start).items()}
        out.append({"case": c, "ts": ts, "channels": ch, "metrics": metrics, "status": int(traj.status[i])})
    return out


SEED002_BASE = {"simulation": {"t_end_s": T_END}, "metrics": {"window_start_s": WINDOW}}
SEED002_CASES = {
    "l1": {}, "l2": {"tow": {"towline_length_over_L": 2.0}}, "l3": {"tow": {"towline_length_over_L": 3.0}},
    "u0582": {"tow": {"speed_mps": 0.582}}, "u0655": {"tow": {"speed_mps": 0.655}},
    "u0728": {"tow": {"speed_mps": 0.728}},
    "rao_a": {"barge": {"initial_trim_deg": 0.0}},
    "rao_b": {"barge": {"initial_trim_deg": 0.0}, "waves": {"wavelength_over_L": 2.0, "heading_deg": 150.0},
              "tow": {"speed_mps": 0.6}},
    "free": {"tow": {"towline_stiffness_N_per_m": 0.0}, "waves": {"height_m": 0.0}, "barge": {"initial_trim_deg": 0.0}},
}  # fmt: skip


def with_base(base: dict, override: dict) -> dict:
    cfg = copy.deepcopy(base)
    for section, table in override.items():
        cfg.setdefault(section, {}).update(table)
    return cfg


@pytest.fixture(scope="module")
def seed002() -> dict[str, dict]:
    """All seed-002-structure cases (barge 1B at 1:50, bridle, surge-heave-pitch) in one batch."""
    names = list(SEED002_CASES)
    runs = run_batch([with_base(SEED002_BASE, SEED002_CASES[n]) for n in names])
    return dict(zip(names, runs, strict=True))


def test_all_runs_finish(seed002):
    assert all(r["status"] == 0 for r in seed002.values()), {k: r["status"] for k, r in seed002.items()}


def test_time_domain_settles_to_the_frequency_domain_rao_with_towline_and_speed(seed002):
    """Heave, pitch and surge of the towed barge in regular waves (bridle attached, forward speed
    0.509 and 0.6 m/s at model scale, head seas lambda = L and bow seas 150 deg lambda = 2 L: encounter
    frequencies 9.7 and 6.4 rad/s), fitted at w_e over the last 20 s, against two RAOs of the same
    model linearised about the steady tow (``linear.response``):

    - with the fitted radiation model's A(w), B(w) (what the time domain integrates): every DOF's
      complex amplitude within 2 % (observed <= 0.21 %: the 20 s window and the nonlinear terms);
    - with the database's table: heave and pitch within 2 % (observed <= 1.5 %: the radiation fit's
      error; near heave resonance at 9.7 rad/s the phase is the sensitive part), surge within 12 %.
      On the default raked hull at lambda = L the surge response nearly cancels (1.6e-4 m, a
      seventh of the box's 1.2e-3 m), so the fit's 2-3 % error in the surge-pitch coupling
      (A15 -0.702 against the table's -0.690, B15 -3.98 against -4.06 near 9.9 rad/s) is 9.2 % of it
      (the box: 0.5 %)."""
    for name in ("rao_a", "rao_b"):
        assert_settles_to_the_rao(name, seed002[name])


def assert_settles_to_the_rao(name: str, run: dict) -> None:
    """The run's free DOFs, fitted at w_e over the window, against ``linear.response``: every DOF
    within 2 % complex of the fitted radiation model's RAO; heave and pitch within 2 % of the
    table's, surge within 12 % (the tolerances' reasons: the tests that call this)."""
    system = run["case"].system
    xi, w_e = response(system)
    xf, _ = response(system, fitted=True)
    ts = run["ts"]
    keep = ts >= WINDOW
    basis = np.stack([np.ones(keep.sum()), np.cos(w_e * ts[keep]), -np.sin(w_e * ts[keep])], axis=1)
    for j, dof in enumerate(system.free):
        coef, *_ = np.linalg.lstsq(basis, run["channels"][DOF_NAMES[dof]][keep], rcond=None)
        z = coef[1] + 1j * coef[2]
        assert abs(z - xf[j]) < 0.02 * abs(xf[j]), (name, DOF_NAMES[dof], "fitted", z, xf[j])
        tol = 0.12 if dof == 0 else 0.02
        assert abs(z - xi[j]) < tol * abs(xi[j]), (name, DOF_NAMES[dof], "table", z, xi[j])


def test_seed002_towline_length(seed002):
    """Seed 002 sec. 4.1: the max tension changes "insignificantly" from 1 to 2 L (+8.5 %): the
    model agrees, within 2 % (observed 0.0 %). The heave and pitch trends with the line's length
    the model misses (strict xfails below): the line is horizontal and its 7.347 N/m is ~3e-3 of
    the heave and pitch hydrostatic stiffness, and its surge mode (0.7 rad/s) lies far below the
    encounter frequency (9.7 rad/s), so the towline length cannot reach the vertical motions of a
    linear model (docs, "model vs CFD"); a weighted catenary line does not either (below)."""
    m1, m2 = (seed002[k]["metrics"] for k in ("l1", "l2"))
    assert abs(pct(m1["tension_max"], m2["tension_max"])) < 2.0  # seed: +8.5 %, "insignificant" (agrees)


# a change within 1 % counts as flat (issue 25's reading of the trends): a direction needs more
@pytest.mark.xfail(strict=True, reason=(
    f"seed 002 sec. 4.1: heave {SEED002_HEAVE_L1_TO_L3:+.1f} % from l' = 1 to 3; model: -0.1 % (flat: the "
    "horizontal spring line cannot reach heave; the main line hung as a catenary of up to 0.19 N/m, a chain at "
    "1:50, gives +0.14 % on the bridle: its vertical stiffness ~T / l ~ 0.5 N/m is 2e-4 of the heave stiffness; sweeps/"
    "seed002_catenary.toml, docs 'Can the towline's length reach heave and pitch?')"))  # fmt: skip
def test_seed002_heave_rises_with_the_towline_length(seed002):
    m1, m3 = (seed002[k]["metrics"] for k in ("l1", "l3"))
    assert pct(m1["heave_amplitude"], m3["heave_amplitude"]) > 1.0


@pytest.mark.xfail(strict=True, reason=(
    f"seed 002 sec. 4.1: pitch {SEED002_PITCH_L1_TO_L3:+.1f} % from l' = 1 to 3; model: -0.1 % (flat, as heave; "
    "the 0.19 N/m catenary on the bridle: +0.25 %)"))
def test_seed002_pitch_falls_with_the_towline_length(seed002):
    m1, m3 = (seed002[k]["metrics"] for k in ("l1", "l3"))
    assert pct(m1["pitch_amplitude"], m3["pitch_amplitude"]) < -1.0


def test_seed002_towing_speed(seed002):
    """Seed 002 sec. 4.2 / 5, 0.509 -> 0.728 m/s: heave +40.46 %, pitch -35.94 %, tension +24 %.
    The model (the default raked hull): pitch falls (observed -54 %, the same direction, 1.5 times
    the size; the box: -78 %: the encounter frequency moves from 9.7 to 10.9 rad/s, past the pitch
    resonance), tension rises at every step (observed +103 % in the max: calm-water resistance
    ~ U^2, the seeds' +24 % is smaller). Heave the model misses (the strict xfail below)."""
    ms = [seed002[k]["metrics"] for k in ("l1", "u0582", "u0655", "u0728")]
    pitch = [m["pitch_amplitude"] for m in ms]
    tension = [m["tension_max"] for m in ms]
    assert all(b < a for a, b in zip(pitch, pitch[1:], strict=False)), pitch  # seed: -35.94 % overall
    assert -90.0 < pct(pitch[0], pitch[-1]) < -20.0  # seed -35.94 %: same sign, size within a factor 2.5
    assert all(b > a for a, b in zip(tension, tension[1:], strict=False)), tension  # seed: +24 %
    assert 10.0 < pct(tension[0], tension[-1]) < 150.0  # seed +24 %; U^2 alone would give +105 %


@pytest.mark.xfail(strict=True, reason=(
    f"seed 002 sec. 4.2: heave {SEED002_HEAVE_SPEED:+.2f} % from 0.509 to 0.728 m/s; model (raked hull): -28.3 % "
    "(the box: -29.5 %; at lambda = L the heave excitation nearly cancels along the hull and falls further as w_e "
    "grows; with STF's forward-speed radiation terms -34 % (test_forward_speed.py); sinkage and the trim transient "
    "of the CFD's heave are not in a linear model; docs)"))  # fmt: skip
def test_seed002_heave_rises_with_speed(seed002):
    m0, m1 = (seed002[k]["metrics"] for k in ("l1", "u0728"))
    assert pct(m0["heave_amplitude"], m1["heave_amplitude"]) > 1.0


def test_zero_spring_lets_the_barge_drift_freely(seed002):
    """Towline stiffness 0, calm water: the line never pulls and the barge coasts down from the tug's
    speed under its own resistance. The independent reference is the database's own slow-motion
    hydrodynamics, not the fitted model's: the table's surge added mass at its lowest frequency
    (a slow drift's A(0); A varies by 0.6 % over the table's lowest two frequencies) and its
    damping there, which vanishes (radiation makes no wave in a steady motion: B(0) = 0), so with
    c = -X'uu rho L d / 2 and u = U + x_dot: (m + A(0)) du/dt = -c u^2, integrated by scipy; the
    surge x(t) behind the moving frame within 1 % of it over 40 s and 10 m of drift (observed
    0.1 %; before the fit's static gain was removed (``radiation.fit_radiation(zero_dc=True)``) the
    fit's leak of 0.090 N s/m made the drift 5 % short of this reference)."""
    from scipy.integrate import solve_ivp

    r = seed002["free"]
    assert np.all(r["channels"]["tension"] == 0.0)
    assert np.all(np.diff(r["channels"]["surge"]) <= 1e-12)  # always falling back
    system = r["case"].system
    db = system.db
    u0 = float(system.speed)
    c = -float(system.hull.Xuu) * 0.5 * float(db.water_density) * float(system.hull.length) * float(
        system.hull.draft)  # fmt: skip
    a0 = float(np.asarray(db.added_mass)[0, 0, 0])  # the table's lowest frequency
    assert abs(float(np.asarray(db.added_mass)[1, 0, 0]) / a0 - 1.0) < 0.01  # flat there
    b_low = float(np.asarray(db.damping)[0, 0, 0])
    assert b_low < 1e-4 * float(np.max(np.asarray(db.damping)[:, 0, 0]))  # the table's B -> 0
    m = float(system.mass[0, 0]) + a0

    def rhs(t, y):
        return [-c * y[0] ** 2 / m, y[0] - u0]

    sol = solve_ivp(rhs, (0.0, r["ts"][-1]), [u0, 0.0], t_eval=r["ts"], rtol=1e-10, atol=1e-12)
    x = r["channels"]["surge"]
    assert abs(x[-1]) > 5.0
    np.testing.assert_allclose(x[-1], sol.y[1][-1], rtol=0.01)
    assert np.max(np.abs(x - sol.y[1])) < 0.01 * abs(sol.y[1][-1])


def test_the_radiation_fit_has_no_static_leak(seed002):
    """The fitted memory's damping at zero frequency, C_r (-A_r)^-1 B_r, is the table's (zero) to
    1e-7 of each DOF's peak damping (observed 3e-9: the correction's round-off; the uncorrected
    fit leaked 5.6e-3 in surge), and below the table's band (w <= its lowest frequency) the fitted
    surge damping stays within 1 % of the surge peak (observed 0.1 %): the low-frequency error
    that drove the free drift is bounded."""
    from towjax.systems.towed_barge_waves.linear import fitted_coefficients

    system = seed002["free"]["case"].system
    db = system.db
    w_low = float(np.asarray(db.frequency)[0])
    peaks = np.array([float(np.max(np.asarray(db.damping)[:, d, d])) for d in system.free])
    a, b, c = (np.asarray(v) for v in (system.radiation.a, system.radiation.b, system.radiation.c))
    b0 = c @ np.linalg.solve(-a, b)
    assert np.all(np.abs(np.diag(b0)) <= 1e-7 * peaks), (np.diag(b0), peaks)
    surge = list(system.free).index(0)
    for w in np.linspace(0.05, 1.0, 20) * w_low:
        _, b = fitted_coefficients(system, float(w))
        assert abs(b[surge, surge]) < 0.01 * peaks[surge], (w, b[surge, surge], peaks[surge])


def test_stiff_bridle_apex_is_a_rigid_body_point():
    """Bridle legs 1e5 times stiffer than the main line (the "infinitely stiff" limit; the apex
    balance is then ill-conditioned, the lines' transverse stiffness T / d being 1e-7 of the legs'
    axial one, so 1e5 rather than more): for barge poses in the horizontal plane (yaw +-25 deg,
    sway, surge) and a pull inside the legs' cone (between the two legs' directions, so that both
    stay taut), the apex sits at the body-fixed rigid apex r + R p_rigid within 2e-5 of the leg
    length (the legs' stretch T / k ~ 5e-6); with legs only 100 times stiffer it is measurably off
    (> 1e-4), so the test can fail. The balance's residual stays below 1e-3 of the tension."""
    spread = 0.213
    legs = legs_for_tow_angle(spread, math.radians(15.0), 0.213)  # legs at -14 and +38 deg to the centreline
    bow = jnp.array([[0.6095, -0.5 * spread, 0.0], [0.6095, 0.5 * spread, 0.0]])
    main = SpringLine(jnp.asarray(7.347), jnp.asarray(1.2), jnp.asarray(0.0))
    rng = np.random.default_rng(0)
    for ratio, bound in ((1e5, 2e-5), (1e2, None)):
        bridle = Bridle(bow, jnp.asarray(legs), jnp.full(2, 7.347 * ratio))
        for _ in range(5):
            yaw, sway, surge = rng.uniform(-0.44, 0.44), rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.1)
            pull = yaw + rng.uniform(-0.1, 0.4)  # inside the cone (-14, +38 deg) relative to the hull
            rot = rotation(jnp.asarray(0.0), jnp.asarray(0.0), jnp.asarray(yaw))
            r = jnp.array([surge, sway, 0.0])
            rigid = r + rot @ rigid_apex(bridle)
            tug = rigid + 1.3 * jnp.array([math.cos(pull), math.sin(pull), 0.0])
            loads = LOADS(bridle, main, tug, r + bow @ rot.T, rigid)
            offset = float(jnp.linalg.norm(loads.apex - rigid)) / min(legs)
            assert float(loads.main_tension) > 0.1 and float(jnp.min(loads.leg_tensions)) > 0.0
            assert float(loads.residual) < 1e-3 * float(loads.main_tension)
            if bound is not None:
                assert offset < bound, offset
            else:
                assert offset > 1e-4, offset


def test_bridle_balances_the_main_line():
    """The legs' pulls on the barge add up to the main line's pull on the apex (a massless apex), and
    a symmetrical bridle pulled straight ahead loads both legs equally (to 1e-6 of the tension: the
    solver's weak tie to the rigid apex, ``bridle.REGULARISATION``, carries k_reg |offset|)."""
    spread = 0.213
    legs = legs_for_tow_angle(spread, 0.0, 0.213)
    assert legs[0] == pytest.approx(legs[1])
    bow = jnp.array([[0.6, -0.5 * spread, 0.0], [0.6, 0.5 * spread, 0.0]])
    bridle = Bridle(bow, jnp.asarray(legs), jnp.full(2, 7347.0))
    main = SpringLine(jnp.asarray(7.347), jnp.asarray(1.2), jnp.asarray(0.0))
    rigid = rigid_apex(bridle)
    loads = LOADS(bridle, main, rigid + jnp.array([1.3, 0.0, 0.0]), bow, rigid)
    np.testing.assert_allclose(np.asarray(jnp.sum(loads.leg_forces, axis=0)),
                               np.array([float(loads.main_tension), 0.0, 0.0]), atol=1e-6 * float(loads.main_tension))
    assert float(loads.leg_tensions[0]) == pytest.approx(float(loads.leg_tensions[1]), rel=1e-9)


def test_spring_line_pulls_only_when_stretched():
    """T = k (d - l_0) along the line when taut, 0 when slack (seeds' spring, 7.347 N/m)."""
    from towjax.physics.towline_spring import spring_force

    line = SpringLine(jnp.asarray(7.347), jnp.asarray(1.0), jnp.asarray(0.0))
    force, tension = spring_force(line, jnp.array([1.2, 0.0, 0.0]), jnp.zeros(3))
    assert float(tension) == pytest.approx(7.347 * 0.2, rel=1e-12)
    np.testing.assert_allclose(np.asarray(force), [7.347 * 0.2, 0.0, 0.0], rtol=1e-12)
    force, tension = spring_force(line, jnp.array([0.0, 0.9, 0.0]), jnp.zeros(3))
    assert float(tension) == 0.0 and float(jnp.max(jnp.abs(force))) == 0.0


def test_bridle_loads_differentiate_like_finite_differences():
    """d(total leg force on the barge)/d(tug point) by forward-mode autodiff through the Newton
    solve of the apex against central differences (step 1e-6 m): within 1e-5 relative (the
    converged solve's derivative is the implicit function's)."""
    spread = 0.213
    legs = legs_for_tow_angle(spread, math.radians(20.0), 0.25)
    bow = jnp.array([[0.6, -0.5 * spread, 0.0], [0.6, 0.5 * spread, 0.0]])
    bridle = Bridle(bow, jnp.asarray(legs), jnp.full(2, 500.0))
    main = SpringLine(jnp.asarray(7.347), jnp.asarray(1.2), jnp.asarray(0.0))
    rigid = rigid_apex(bridle)

    def total(tug):
        return jnp.sum(bridle_loads(bridle, main, tug, bow, rigid).leg_forces, axis=0)

    tug = rigid + jnp.array([1.3, 0.1, 0.02])
    jac = np.asarray(jax.jit(jax.jacfwd(total))(tug))
    f = jax.jit(total)
    h = 1e-6
    fd = np.stack([(np.asarray(f(tug + h * e)) - np.asarray(f(tug - h * e))) / (2 * h) for e in np.eye(3)], axis=1)
    np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-5 * np.max(np.abs(fd)))


@pytest.mark.parametrize(
    ("override", "path"),
    [
        ({"bridle": {"leg_length_port_m": 0.05, "leg_length_starboard_m": 0.06}}, "bridle.leg_length_port_m"),
        ({"bridle": {"leg_length_port_m": 0.5, "leg_length_starboard_m": 0.2}}, "bridle.leg_length_port_m"),
        ({"bridle": {"tow_angle_deg": 90.0}}, "bridle.tow_angle_deg"),
        ({"bridle": {"tow_angle_deg": 120.0}}, "bridle.tow_angle_deg"),
        ({"waves": {"wavelength_over_L": 0.0}}, "waves.wavelength_over_L"),
        ({"waves": {"wavelength_over_L": 0.05}}, "waves.wavelength_over_L"),  # encounter frequency off the table
        ({"barge": {"dofs": "surge,heave,spin"}}, "barge.dofs"),
        ({"tow": {"speed_mps": -1.0}}, "tow.speed_mps"),
        ({"bridle": {"legs": 3}}, "bridle.legs"),
        # issue 25: a damping the bridle's lines do not have was accepted and ignored
        ({"tow": {"towline_damping_Ns_per_m": 50.0}}, "tow.towline_damping_Ns_per_m"),
        # and legs that cannot reach an apex name both legs, not the port one only
        ({"bridle": {"leg_length_port_m": 0.05, "leg_length_starboard_m": 0.06}}, "bridle.leg_length_starboard_m"),
        # legs longer than the main line (the configuration fuzzing: 1e300 m built a non-finite tow)
        ({"bridle": {"leg_length_port_m": 1e300, "leg_length_starboard_m": 1e300}}, "bridle.leg_length_port_m"),
        ({"bridle": {"leg_length_port_m": 1e300, "leg_length_starboard_m": 1e300}}, "bridle.leg_length_starboard_m"),
    ],
)
def test_bad_input_is_rejected_naming_the_field(override, path):
    """Legs that cannot reach an apex (too short across the bow, or differing by more than the
    bow spread), a tow angle at or above 90 deg, a zero wavelength and others: a ConfigError naming
    the field, before anything is built or compiled."""
    entry = registry.get(NAME)
    errors = entry.configuration.check(override)
    assert any(p == path for p, _ in errors), errors
    with pytest.raises(ConfigError) as info:
        entry.configuration.build_case(override)
    assert any(p == path for p, _ in info.value.errors)


def test_the_single_line_takes_a_damping():
    """The main line's damping is a single line's (bridle.legs = 0): accepted there and refused
    with the bridle (above), so no given value is silently ignored."""
    entry = registry.get(NAME)
    config = {"bridle": {"legs": 0}, "tow": {"towline_damping_Ns_per_m": 50.0}}
    assert entry.configuration.check(config) == []
    assert float(entry.configuration.build_case(config).system.main.damping) == 50.0


@pytest.mark.slow
def test_full_scale_is_the_froude_scaled_model():
    """The same case at 1:1 (speeds x sqrt(50), spring x 50^2, wave height x 50): the frequency-domain
    heave and pitch amplitudes scale as lengths (x 50) and angles (x 1) to 1e-6 -- the database and
    the radiation model are scaled consistently (``hydro``)."""
    entry = registry.get(NAME)
    model = entry.configuration.build_case({"barge": {"initial_trim_deg": 0.0}}).system
    lam = 50.0
    full = entry.configuration.build_case({"barge": {"scale": 1.0, "initial_trim_deg": 0.0},
                             "tow": {"speed_mps": 0.509 * math.sqrt(lam), "towline_stiffness_N_per_m": 7.347 * lam**2},
                             "waves": {"height_m": 0.03 * lam}}).system  # fmt: skip
    xm, wm = response(model)
    xf, wf = response(full)
    assert wm == pytest.approx(wf * math.sqrt(lam), rel=1e-9)
    scale = np.array([lam if d < 3 else 1.0 for d in model.free])
    np.testing.assert_allclose(np.abs(xf), np.abs(xm) * scale, rtol=1e-6)


# ---- seed 003: barge 2B, five DOFs, asymmetrical bridle (slow: two more compilations) ----------------

SEED003_BASE = {"barge": {"preset": "2B", "dofs": "surge,sway,heave,pitch,yaw", "initial_trim_deg": 0.0,
                          "initial_yaw_deg": 2.0},
                "simulation": {"t_end_s": 80.0}, "metrics": {"window_start_s": 40.0}}  # fmt: skip


# the ensemble of starts (issue 25): starting yaw x the wave's phase at t = 0
SEED003_ENSEMBLE_STARTS = tuple(itertools.product((1.0, 2.0, 3.0), (0.0, 90.0, 180.0, 270.0)))


def seed003_ensemble() -> dict[str, list[dict]]:
    """Seed 003's conditions, each from every start of ``SEED003_ENSEMBLE_STARTS`` (starting yaw
    [deg], wave phase [deg]): the single line, the bridle at 5-35 deg (0.509 m/s), the 25 deg
    bridle at 0.582-0.728 m/s; {condition: [metrics of each start]} (benchmarks/studies/seed003_ensemble.py)."""
    def starts(override: dict) -> list[dict]:
        return [with_base(with_base(SEED003_BASE, override),
                          {"barge": {"initial_yaw_deg": yaw}, "waves": {"phase_deg": phase}})
                for yaw, phase in SEED003_ENSEMBLE_STARTS]  # fmt: skip

    conditions = {"single line": {"bridle": {"legs": 0}}}
    bridled = {f"bridle {a:g} deg": {"bridle": {"tow_angle_deg": a}} for a in (5.0, 15.0, 25.0, 35.0)}
    bridled |= {f"25 deg, {u:g} m/s": {"bridle": {"tow_angle_deg": 25.0}, "tow": {"speed_mps": u}}
                for u in (0.582, 0.655, 0.728)}  # fmt: skip
    n = len(SEED003_ENSEMBLE_STARTS)
    out = {}
    for group in (conditions, bridled):  # one compiled batch per structure (single line, bridle)
        runs = run_batch([cfg for override in group.values() for cfg in starts(override)])
        for i, name in enumerate(group):
            out[name] = [r["metrics"] for r in runs[i * n:(i + 1) * n]]
    return out


@pytest.fixture(scope="module")
def seed003_ens() -> dict[str, np.ndarray]:
    """{condition: {metric: (12,) over the starts}} of ``seed003_ensemble``."""
    return {c: {m: np.array([r[m] for r in runs]) for m in runs[0]} for c, runs in seed003_ensemble().items()}


def _trend(ens: dict, a: str, b: str, metric: str) -> tuple[float, np.ndarray]:
    """(% change of the ensemble means from condition a to b, the per-start % changes)."""
    va, vb = ens[a][metric], ens[b][metric]
    return 100.0 * (vb.mean() / va.mean() - 1.0), 100.0 * (vb / va - 1.0)


# Seed 003's trends are judged on the ensemble of 12 starts (issue 25): the direction of the change
# of the ensemble means, held by at least 9 of the 12 starts (three quarters: one start's slewing
# phase can flip a small change); the size within a factor of 2 of the CFD's where the model
# claims it. Measured numbers: benchmarks/results/seed003_ensemble.md (mean [min, max] over the starts).
MOST_STARTS = 9


@pytest.mark.slow
def test_seed003_bridle_against_single_line_and_tow_angle(seed003_ens):
    """Seed 003 sec. 3.4 / 4.1 (Fig. 4): the 25 deg bridle holds the barge better than the single
    line. The model: barge 2B (course-unstable alone, seed 000 C = -0.251) slews in a large limit
    cycle on the single line and on every bridle with the apex one breadth ahead; the bridle cuts
    the YAW amplitude in every start (ensemble 0.830 -> 0.590 rad on the raked hull, asserted: the
    25 deg bridle's largest below 0.9 times the single line's smallest). Asserted besides: every
    start's sway amplitude is of the CFD's order (0.1 to 1 m at model scale; ensemble 0.28-0.98 m). The sway
    trends the model misses: strict xfails below."""
    e = seed003_ens
    assert e["bridle 25 deg"]["yaw_amplitude"].max() < 0.9 * e["single line"]["yaw_amplitude"].min()
    sways = np.concatenate([e[c]["sway_amplitude"] for c in ("single line", "bridle 5 deg", "bridle 15 deg",
                                                             "bridle 25 deg", "bridle 35 deg")])  # fmt: skip
    assert np.all((0.1 < sways) & (sways < 1.0)), sways  # seed: 0.31 m at 5 deg


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "seed 003 sec. 4.1: sway falls as the tow angle rises from 5 to 35 deg (0.31 m at 5 deg); model, ensemble of 12 "
    "starts (yaw 1-3 deg x wave phase), 80 s from 40 s, raked hull: 0.289 [0.282, 0.294], 0.294 [0.279, 0.307], "
    "0.523 [0.388, 0.625], 0.642 [0.350, 0.976] m at 5, 15, 25, 35 deg (+122 % from 5 to 35 deg; it rises in 12 "
    "of 12 starts; the box: +86 %)"))  # fmt: skip
def test_seed003_sway_falls_as_the_tow_angle_rises(seed003_ens):
    sways = [seed003_ens[f"bridle {a:g} deg"]["sway_amplitude"].mean() for a in (5.0, 15.0, 25.0, 35.0)]
    assert all(b < a for a, b in zip(sways, sways[1:], strict=False)), sways
    _, per_start = _trend(seed003_ens, "bridle 5 deg", "bridle 35 deg", "sway_amplitude")
    assert np.sum(per_start < 0) >= MOST_STARTS, per_start


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "seed 003 sec. 3.4, Fig. 4: the 25 deg bridle sways far less than the single line; model, ensemble of 12 "
    "starts, raked hull: 0.523 [0.388, 0.625] m on the bridle against 0.379 [0.369, 0.393] m on the single line "
    "(+38 %, more, not less; less in 0 of 12 starts; the box: +33 %)"))  # fmt: skip
def test_seed003_bridle_sways_less_than_the_single_line(seed003_ens):
    change, per_start = _trend(seed003_ens, "single line", "bridle 25 deg", "sway_amplitude")
    assert change < 0.0 and np.sum(per_start < 0) >= MOST_STARTS, (change, per_start)


@pytest.mark.slow
def test_seed003_pitch_rises_from_25_to_35_deg(seed003_ens):
    """Seed 003 sec. 4.1: pitch +12.1 % from the 25 to the 35 deg bridle. The model's direction:
    ensemble +46 % on the raked hull, in 12 of 12 starts (its size: strict xfail below)."""
    change, per_start = _trend(seed003_ens, "bridle 25 deg", "bridle 35 deg", "pitch_amplitude")
    assert change > 0.0 and np.sum(per_start > 0) >= MOST_STARTS, (change, per_start)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "seed 003 sec. 4.1: pitch +12.1 % from 25 to 35 deg; model, ensemble of 12 starts, raked hull: +46 % (the "
    "box: +61 %), beyond a factor of 2: the 35 deg bridle's larger slewing couples into pitch"))  # fmt: skip
def test_seed003_pitch_rise_from_25_to_35_deg_is_the_cfds_size(seed003_ens):
    change, _ = _trend(seed003_ens, "bridle 25 deg", "bridle 35 deg", "pitch_amplitude")
    assert 0.5 * SEED003_PITCH_25_35 < change < 2.0 * SEED003_PITCH_25_35, change


SPEEDS_25 = ("bridle 25 deg", "25 deg, 0.582 m/s", "25 deg, 0.655 m/s", "25 deg, 0.728 m/s")


@pytest.mark.slow
def test_seed003_speed_trends_on_the_25_deg_bridle(seed003_ens):
    """Seed 003 sec. 4.2, 25 deg asymmetrical bridle: tension grows with speed (+19.54 % from 0.509
    to 0.582 m/s), heave -2.26 % and pitch -10.2 % from 0.655 to 0.728 m/s. The model, on the
    ensemble on the raked hull: mean tension rises at every step (0.751, 0.981, 1.387, 1.607 N;
    the first step in 12 of 12 starts), heave and pitch fall from 0.655 to 0.728 (-9.2 % and
    -12.9 %, each in 12 of 12 starts: the seed's directions; pitch's size within a factor of 2 of
    the CFD's)."""
    e = seed003_ens
    tension = [e[c]["tension_mean"].mean() for c in SPEEDS_25]
    assert all(b > a for a, b in zip(tension, tension[1:], strict=False)), tension
    _, per_start = _trend(e, SPEEDS_25[0], SPEEDS_25[1], "tension_mean")
    assert np.sum(per_start > 0) >= MOST_STARTS, per_start
    for metric in ("heave_amplitude", "pitch_amplitude"):
        change, per_start = _trend(e, SPEEDS_25[2], SPEEDS_25[3], metric)
        assert change < -1.0 and np.sum(per_start < 0) >= MOST_STARTS, (metric, change, per_start)
    change, _ = _trend(e, SPEEDS_25[2], SPEEDS_25[3], "pitch_amplitude")
    assert 2.0 * SEED003_PITCH_0655_0728 < change < 0.5 * SEED003_PITCH_0655_0728, change


@pytest.mark.slow
def test_seed003_tension_rise_with_speed_is_the_cfds_size(seed003_ens):
    """Seed 003 sec. 4.2: mean tension +19.54 % from 0.509 to 0.582 m/s on the 25 deg bridle. The
    model's ensemble of 12 starts on the raked hull: +30.6 % (0.751 [0.723, 0.771] -> 0.981 [0.900,
    1.067] N), within a factor of 2 (was +40.5 % on the box, just beyond it, a strict xfail)."""
    change, _ = _trend(seed003_ens, SPEEDS_25[0], SPEEDS_25[1], "tension_mean")
    assert 0.5 * SEED003_TENSION_0509_0582 < change < 2.0 * SEED003_TENSION_0509_0582, change


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "seed 003 sec. 4.2: heave -2.26 % from 0.655 to 0.728 m/s; model, ensemble of 12 starts, raked hull: -9.2 % "
    "(the right direction, 4.1 times the size; the box: -19.8 %): zero-speed radiation at the encounter "
    "frequency (issue 25)"))  # fmt: skip
def test_seed003_heave_fall_with_speed_is_the_cfds_size(seed003_ens):
    change, _ = _trend(seed003_ens, SPEEDS_25[2], SPEEDS_25[3], "heave_amplitude")
    assert 2.0 * SEED003_HEAVE_0655_0728 < change < 0.5 * SEED003_HEAVE_0655_0728, change


def test_every_problem_is_reported_at_once_with_the_cross_field_rules():
    """Single-field errors in three sections, a leg given alone (a rule across two keys) and a
    window starting after the run (across sections): all reported by one check, while a rule
    whose input is itself invalid (the encounter frequency needs a valid scale) is left out
    rather than reported on a wrong value (``towjax.core.config.check_all``)."""
    entry = registry.get(NAME)
    errors = dict(entry.configuration.check({
        "barge": {"scale": -1.0, "dofs": "surge,spin"},
        "bridle": {"legs": 3, "leg_length_port_m": 0.5},
        "waves": {"wavelength_over_L": 0.05},
        "metrics": {"window_start_s": 100.0},
    }))  # fmt: skip
    assert set(errors) == {"barge.scale", "barge.dofs", "bridle.legs", "bridle.leg_length_port_m",
                           "metrics.window_start_s"}, errors  # fmt: skip
    assert "give both leg lengths or neither" in errors["bridle.leg_length_port_m"]
    # with a valid scale the encounter rule runs, beside the other sections' errors
    errors = dict(entry.configuration.check({"bridle": {"legs": 3}, "waves": {"wavelength_over_L": 0.05}}))
    assert set(errors) == {"bridle.legs", "waves.wavelength_over_L"}, errors
    assert "encounter frequency" in errors["waves.wavelength_over_L"]
