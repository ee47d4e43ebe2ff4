"""The two-stage towfish of seed 004 (issue 13): the paper's findings, static trim against a
separate static solve, the digital PID's continuous limit, the surrogate gradient against finite
differences, Ziegler-Nichols, the presets' coefficients, bad input. Reference statements are the
paper's section VI (copied here; the tests never read ../shared):

- "The passive system fails to meet the tilt performance specification, because of a roll bias
  due to the offset CG ... the roll fluctuations are too small to be resolved" (Fig. 9), and the
  same for pitch (Fig. 10), sea state code 2, 1-3 m/s;
- with PID feedback "the controller clearly meets the performance specifications throughout the
  range of towing speeds, with no roll excursions beyond +-0.5 deg" (Figs. 11, 12);
- "While the roll performance specification is still met, even in sea state code 5 conditions,
  the pitch specification is not" (Fig. 13); "At sea state code 3 ... the system rarely violates
  the pitch specification" (Fig. 14).
"""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from towjax.analysis.run import simulate_and_measure_batch
from towjax.analysis.simulate import STATUS_OK, STATUS_OUT_OF_RANGE, simulate
from towjax.core import ConfigError, registry
from towjax.systems.towfish_two_stage import build, coefficients, tuning

DEG = 180.0 / math.pi
SPEEDS = (1.0, 2.0, 3.0)
T_END = 150.0
WINDOW = 50.0


def _config(**sections):
    return build.merged({k: dict(v) for k, v in sections.items()})


def _case(seed=1, **sections):
    sections.setdefault("simulation", {})
    sections["simulation"] = {"t_end_s": T_END, **sections["simulation"]}
    return build.build_case(_config(**sections), seed)


def _stack(trees):
    return jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *trees)


# the 1 m/s Ziegler-Nichols gains the presets held before issue 24 (Kcr 48.02, Pcr 5.363 s; roll 14.38, 3.059 s)
FORMER_1_MPS_GAINS = {"pitch_Kc": 0.25 * 48.02, "pitch_Ti_s": 0.5 * 5.363, "pitch_Td_s": 0.12 * 5.363,
                      "roll_Kc": 0.25 * 14.38, "roll_Ti_s": 0.5 * 3.059, "roll_Td_s": 0.12 * 3.059}  # fmt: skip


@pytest.fixture(scope="module")
def findings():
    """One vmapped run of every case of the findings (one compilation): sea state 2 passive and
    PID, sea states 3 and 5 PID, at 1, 2, 3 m/s, and the calm static-trim case (level start)."""
    labels, cases = [], []
    for name, ss, fb in (("passive2", 2, False), ("pid2", 2, True), ("pid3", 3, True), ("pid5", 5, True)):
        for U in SPEEDS:
            labels.append((name, U))
            cases.append(_case(tow={"speed_mps": U}, controller={"feedback": fb}, waves={"sea_state": ss}))
    # the former 1 m/s gains (read from the saturated planes' limit cycle, issue 24) at sea state 5: it tumbles
    labels.append(("tumble", 1.0))
    cases.append(_case(tow={"speed_mps": 1.0}, controller=FORMER_1_MPS_GAINS, waves={"sea_state": 5}))
    trim = _case(tow={"speed_mps": 2.0}, controller={"feedback": False}, initial={"start": "level"})
    trim_system = build.calm(trim.system)
    labels.append(("trim", 2.0))
    systems = _stack([c.system for c in cases] + [trim_system])
    y0s = _stack([c.initial_state for c in cases] + [trim.initial_state])
    traj, metrics = simulate_and_measure_batch(systems, y0s, WINDOW, cases[0].options)
    metrics = {k: np.asarray(v) for k, v in metrics.items()}
    rows = {lab: {k: v[i] for k, v in metrics.items()} for i, lab in enumerate(labels)}
    channels = {k: np.asarray(v) for k, v in traj.channels.items()}
    return {
        "rows": rows,
        "status": np.asarray(traj.status),
        "channels": channels,
        "labels": labels,
        "trim_system": trim_system,
    }


def test_every_findings_run_ends_ok_or_beyond_the_instruments_working_range(findings):
    """The PID runs end ok; the passive ones (and the static-trim run, passive too) are flagged
    out_of_range (their -22.6 deg roll bias is beyond the instrument's 15 deg working range), with
    their metrics; so is the tumble (``test_a_tumbling_towfish_is_flagged_out_of_range``)."""
    status = dict(zip(findings["labels"], findings["status"], strict=True))
    for label, code in status.items():
        expected = STATUS_OUT_OF_RANGE if label[0] in ("passive2", "tumble", "trim") else STATUS_OK
        assert code == expected, label


def test_a_tumbling_towfish_is_flagged_out_of_range(findings):
    """Issue 24: a towfish that tumbles (1 m/s, sea state 5, the former 1 m/s gains: the planes
    saturate, roll 24 deg, pitch 41 deg, measured) ended ok, because the divergence test trips only
    at 1.5 rad of roll or 1.2 rad of pitch; beyond the instrument's working range (15 deg of roll,
    20 deg of pitch, ``towfish.working_*_deg``) it is now flagged ``out_of_range`` in its own
    row, its metrics kept. The limits are the system's: 14.9 deg passes, 15.1 does not."""
    i = findings["labels"].index(("tumble", 1.0))
    assert findings["status"][i] == STATUS_OUT_OF_RANGE
    assert np.max(np.abs(findings["channels"]["roll"][i])) * DEG > 15.0
    r = findings["rows"][("tumble", 1.0)]
    assert np.isfinite(r["pitch_max_abs"]) and r["pitch_max_abs"] * DEG > 20.0
    system = findings["trim_system"]
    zero = np.zeros((3, 4))

    def flagged(roll_deg, pitch_deg):
        ch = {"roll": zero + np.radians(roll_deg), "pitch": zero + np.radians(pitch_deg)}
        return np.asarray(system.out_of_range(ch)).tolist()

    assert flagged(np.array([14.9, -14.9, 15.1, 0.0]), np.array([19.9, -19.9, 0.0, -20.1])) == [
        False, False, True, True]  # fmt: skip


@pytest.mark.parametrize("speed", SPEEDS)
def test_passive_sea_state_2_fails_the_spec_through_static_biases_with_tiny_fluctuations(findings, speed):
    """Fig. 9 / 10: the roll bias of the port CG offset (y_cg = -0.5 cm against a 1.2 cm
    righting arm: about -23 deg) and a pitch bias (the pigtail's pull at the nose) put the tilt
    outside +-1 deg, while the fluctuations are small beside the biases: roll std < 0.01 deg
    (hundreds of times below the bias), pitch std below 0.2 deg and below a fifth of its bias."""
    r = findings["rows"][("passive2", speed)]
    assert not r["spec_met"]
    assert abs(r["roll_mean"]) * DEG > 5.0
    assert abs(r["pitch_mean"]) * DEG > 0.5
    assert r["roll_std"] * DEG < 0.01
    assert r["pitch_std"] * DEG < 0.2 and r["pitch_std"] < 0.2 * abs(r["pitch_mean"])


@pytest.mark.parametrize("speed", SPEEDS)
def test_pid_meets_the_spec_at_sea_state_2(findings, speed):
    """Figs. 11 / 12: with the Ziegler-Nichols PID the tilt stays within +-1 deg at every speed."""
    r = findings["rows"][("pid2", speed)]
    assert r["spec_met"]
    assert r["pitch_max_abs"] * DEG < 1.0


@pytest.mark.parametrize(
    "speed",
    [pytest.param(1.0, marks=pytest.mark.xfail(strict=True, reason=(
        "paper (Figs. 11, 12): no roll excursion beyond +-0.5 deg at 1-3 m/s, sea state 2; model, seed 1, 150 s, "
        "1 m/s with the ZN gains of the first sustained oscillation (issue 24): max |roll| 0.52 deg (the 1 m/s "
        "dead-zone limit cycle, docs 'The 1 m/s departures'; 0.17 deg with the former saturated-cycle gains)"))),
     2.0, 3.0],
)  # fmt: skip
def test_pid_holds_roll_within_half_a_degree_at_sea_state_2(findings, speed):
    """Figs. 11 / 12: with the Ziegler-Nichols PID roll stays within +-0.5 deg (the regulation band
    the gyro's 0.5 deg precision asks for). Missed at 1 m/s (strict xfail, the numbers in it)."""
    assert findings["rows"][("pid2", speed)]["roll_max_abs"] * DEG < 0.5


def test_sea_state_5_roll_is_held_and_pitch_is_not(findings):
    """Fig. 13: at sea state 5 the roll stays within the spec at every speed (< 1 deg; measured
    0.54, 0.22, 0.06 deg) while pitch leaves the +-0.5 deg regulation band at 1 and 2 m/s, and at
    1 m/s it leaves +-1 deg (at 3 m/s the model's pitch stays inside, 0.48 deg: the strict xfail
    below)."""
    rows = findings["rows"]
    for U in SPEEDS:
        assert rows[("pid5", U)]["roll_max_abs"] * DEG < 1.0
    for U in (1.0, 2.0):
        assert rows[("pid5", U)]["pitch_max_abs"] * DEG > 0.5
        assert rows[("pid5", U)]["pitch_excursions_per_100s"] > 0
    assert rows[("pid5", 1.0)]["pitch_max_abs"] * DEG > 1.0


@pytest.mark.xfail(strict=True, reason=(
    "paper (Fig. 13): at sea state 5 the roll is held but the pitch is not; model (seed 1, 150 s, from 50 s): at "
    "3 m/s the pitch stays inside the +-0.5 deg regulation band, max 0.48 deg "
    "(docs/towfish_two_stage.md)"))  # fmt: skip
def test_sea_state_5_pitch_leaves_the_regulation_band_at_3_mps(findings):
    """Fig. 13 at 3 m/s: pitch beyond +-0.5 deg at sea state 5 (missed: strict xfail)."""
    assert findings["rows"][("pid5", 3.0)]["pitch_max_abs"] * DEG > 0.5


def test_pitch_excursions_are_rare_at_sea_state_3(findings):
    """Fig. 14: at sea state 3 the count of |pitch| > 0.5 deg excursions per 100 s is at most 2 at
    2 and 3 m/s, fewer than at sea state 5 there. At 1 m/s this model misses it (the strict xfail
    below carries the numbers): the
    tilt limit-cycles at about 0.5-0.7 deg through the dead zone (tens of excursions per 100 s,
    whatever the sea): inside the dead zone the planes are held, and the trimmed tow with its
    planes held is open-loop unstable at 1 m/s (tests/test_towfish_pigtail.py,
    test_the_trimmed_tow_is_open_loop_unstable_at_1_mps; docs/towfish_two_stage.md)."""
    rows = findings["rows"]
    ss3 = [rows[("pid3", U)]["pitch_excursions_per_100s"] for U in (2.0, 3.0)]
    ss5 = [rows[("pid5", U)]["pitch_excursions_per_100s"] for U in (2.0, 3.0)]
    assert max(ss3) <= 2.0 and sum(ss5) > sum(ss3)


@pytest.mark.xfail(strict=True, reason=(
    "paper (Fig. 14): at sea state 3 pitch excursions beyond 0.5 deg are rare at every speed; model (seed 1, "
    "150 s, from 50 s): 32 per 100 s at 1 m/s, max pitch 1.19 deg, the dead-zone limit cycle of the open-loop "
    "unstable trimmed tow (docs/towfish_two_stage.md, 'The 1 m/s departures')"))  # fmt: skip
def test_pitch_excursions_are_rare_at_sea_state_3_and_1_mps(findings):
    """Fig. 14 at 1 m/s: at most 2 excursions per 100 s, as at 2 and 3 m/s (missed: strict xfail)."""
    assert findings["rows"][("pid3", 1.0)]["pitch_excursions_per_100s"] <= 2.0


def test_static_trim_is_the_static_solve(findings):
    """Feedback off, no waves, started level: after 150 s the towfish rests at the attitude that the
    separate static solve (Newton on the 9 steady-state equations) gives, to 0.05 deg (the slow
    sway-yaw mode of the tow has not quite died out)."""
    y_eq, residual = build.static_equilibrium(findings["trim_system"], "attitude")
    assert residual < 1e-8
    i = findings["labels"].index(("trim", 2.0))
    ch = findings["channels"]
    assert abs(ch["roll"][i, -1] - float(y_eq["fish"]["euler"][0])) * DEG < 0.05
    assert abs(ch["pitch"][i, -1] - float(y_eq["fish"]["euler"][1])) * DEG < 0.05
    # it started level, so it did move there
    assert abs(ch["roll"][i, 0]) < 1e-12 and abs(float(y_eq["fish"]["euler"][0])) * DEG > 5.0


def test_bad_input_is_an_error_naming_the_field():
    """Negative gain and sample period, a pigtail shorter than zero, a sea state outside the table:
    each an error at its path, all reported at once, before anything is compiled."""
    cfg = _config(controller={"pitch_Kc": -1.0, "sample_period_s": -0.1}, pigtail={"length_m": -5.0},
                  waves={"sea_state": 9})  # fmt: skip
    paths = {p for p, _ in build.check(cfg)}
    assert {"controller.pitch_Kc", "controller.sample_period_s", "pigtail.length_m", "waves.sea_state"} <= paths
    with pytest.raises(ConfigError) as info:
        build.build_case(cfg, 0)
    assert "pigtail.length_m" in str(info.value) and "-5.0" in str(info.value)
    assert {p for p, _ in build.check(_config(waves={"sea_state": 1}))} == {"waves.sea_state"}
    assert build.check(_config()) == []


def test_presets_coefficients_are_the_documented_estimates():
    """The hull and fin coefficients in the presets file are what coefficients.estimate computes
    from its geometry (ITTC-1957 friction with Hoerner's form factor, slender-body base lift,
    DATCOM fin lift slope, DNV plate added mass), to the 5 digits written there."""
    p = build.preset()
    est = coefficients.estimate(p["towfish"], p["fins"], p["water"]["density_kg_per_m3"])
    for key, value in p["towfish"]["coefficients"].items():
        assert est[key] == pytest.approx(value, rel=2e-4), key
    # the DATCOM slope tends to the thin-aerofoil 2 pi kappa for a long fin and to pi A / 2 for a short one
    from towjax.physics.foils import datcom_lift_slope

    assert float(datcom_lift_slope(1e4, 2 * math.pi)) == pytest.approx(2 * math.pi, rel=1e-3)
    assert float(datcom_lift_slope(1e-3, 2 * math.pi)) == pytest.approx(math.pi * 1e-3 / 2, rel=1e-3)


def test_registered_and_entry_builds_the_default_case():
    entry = registry.get("towfish_two_stage")
    assert entry.system_type is type(build.parameters(build.merged()))
    assert entry.tune is not None and set(entry.tune.parameters) == set(tuning.GAIN_PATHS)


def _pitch_history(system, y0, t_end=20.0):
    tr = simulate(system, y0, t_end=t_end, save_dt=0.04, solver="rk4", dt0=0.005)
    return np.asarray(tr.channels["pitch"]), np.asarray(tr.channels["roll"])


@pytest.mark.slow
def test_digital_pid_tends_to_the_continuous_pid_as_the_sample_period_goes_to_zero():
    """Quantisers and dead zone off, sea state 3, from a 1 deg pitch and roll offset: the digital
    PID's histories approach the continuous PID's as T_s = 0.04, 0.02, 0.01 s, the error falling
    about linearly in T_s (the zero-order hold delays by T_s / 2): each halving at least 1.6 times
    smaller (measured 0.089, 0.043, 0.021 deg: first order), and below 0.03 deg at T_s = 0.01 s."""
    off = {"sensor_resolution_deg": 0.0, "dead_zone_deg": 0.0}
    base = _config(controller={**off, "mode": "continuous"}, actuator={"encoder_resolution_deg": 0.0},
                   waves={"sea_state": 3}, simulation={"save_dt_s": 0.04, "dt0_s": 0.005})  # fmt: skip
    cont = build.parameters(base, 3)
    y0 = build.initial_state(cont)
    y0["fish"]["euler"] = np.asarray(y0["fish"]["euler"]) + np.radians([1.0, 1.0, 0.0])
    e = y0["fish"]["euler"]
    y0["pid"]["previous"] = -np.array([e[1], e[0]])  # a bumpless start: no derivative kick at t = 0
    p_ref, r_ref = _pitch_history(cont, y0)
    errors = []
    for period in (0.04, 0.02, 0.01):
        dig = eqx.tree_at(lambda s: s.waves, build.parameters(_config(
            controller={**off, "sample_period_s": period}, actuator={"encoder_resolution_deg": 0.0},
            waves={"sea_state": 3}, simulation={"save_dt_s": 0.04, "dt0_s": 0.005}), 3), cont.waves)  # fmt: skip
        dig = dataclasses.replace(dig, period=period)
        p, r = _pitch_history(dig, y0)
        errors.append(max(np.max(np.abs(p - p_ref)), np.max(np.abs(r - r_ref))) * DEG)
    print("max |digital - continuous| [deg] at T_s = 0.04, 0.02, 0.01 s:", errors)
    assert errors[0] > 1.6 * errors[1] > 1.6**2 * errors[2]
    assert errors[2] < 0.03


def test_objective_gradient_wrt_pid_gains_matches_finite_differences_on_the_smooth_surrogate():
    """d J / d (Kc, Ti, Td) of the pitch channel by forward-mode autodiff through the whole 20 s
    simulation against central differences (step 1e-4 relative), both on the smooth surrogate
    (controller.nonlinearity = "smooth": the quantisers are the identity, the dead zone and the
    limits rounded), sea state 3 from a 1 deg pitch offset: agreement to 1e-4 relative (the
    differences' truncation error is ~1e-8 relative; the run is float64)."""
    from towjax.analysis import tune

    cfg = _config(controller={"nonlinearity": "smooth"}, waves={"sea_state": 3},
                  simulation={"t_end_s": 20.0}, metrics={"window_start_s": 2.0})  # fmt: skip
    c = build.build_case(cfg, 4)
    y0 = jax.tree.map(jnp.asarray, c.initial_state)
    y0 = {**y0, "fish": {**y0["fish"], "euler": y0["fish"]["euler"].at[1].add(1.0 / DEG)}}
    paths = ("controller.pitch.gain", "controller.pitch.integral_time", "controller.pitch.derivative_time")
    x0 = jnp.array([float(tune.get_leaf(c.system, p)) for p in paths])

    def loss(x):
        return tune.leaf_objective(x, c.system, y0, c.window_start, c.options, paths, tuning.objective_terms,
                                   tune.no_prepare, tuning.Weights())[0]  # fmt: skip

    jvp = jax.jit(lambda x, v: jax.jvp(loss, (x,), (v,)))
    J0, _ = jvp(x0, jnp.zeros(3))
    assert np.isfinite(float(J0)) and float(J0) > 0
    for i in range(3):
        e = jnp.zeros(3).at[i].set(1.0)
        _, dJ = jvp(x0, e)
        h = 1e-4 * float(x0[i])
        fd = (float(jvp(x0 + h * e, jnp.zeros(3))[0]) - float(jvp(x0 - h * e, jnp.zeros(3))[0])) / (2 * h)
        assert float(dJ) == pytest.approx(fd, rel=1e-4, abs=1e-9 * abs(float(J0)) / float(x0[i])), paths[i]
        assert abs(fd) > 1e-6 * float(J0) / float(x0[i])  # the gain matters


def _check_ziegler_nichols(speed, channel):
    """The automated Ziegler-Nichols procedure (P-only trials vmapped over 16 gains, then 16
    between the bracketing two) at ``speed`` gives the presets' Kcr and Pcr (which it produced;
    rounded to 4 digits, hence 1e-3) and reads them from the first sustained oscillation of the
    linear loop: every trial of the second pass below Kcr decays (growth rate < 0), the first at or
    above it does not, that one stays linear (angle within 2 deg, planes off their limits) for at
    least two 3 s windows, and the growth curve has no fall below Kcr (the onset is unambiguous;
    falls above it are printed: measured at 1 m/s roll, 9.77, and 3 m/s roll, 5.14 and 5.90, where
    the oscillation beats between two modes). The gains follow the paper's rule."""
    system = build.parameters(_config(tow={"speed_mps": speed}))
    r = tuning.ziegler_nichols(system, channel, np.geomspace(0.1, 3000, 16))
    c, i = build.preset()["controller"], SPEEDS.index(speed)
    print(speed, channel, "Kcr", r["Kcr"], "Pcr", r["Pcr"], "growth falls at", r["non_monotonic_gains"])
    assert r["Kcr"] == pytest.approx(c[f"zn_{channel}_Kcr"][i], rel=1e-3)
    assert r["Pcr"] == pytest.approx(c[f"zn_{channel}_Pcr_s"][i], rel=1e-3)
    fine_g, fine_r, fine_lin = r["gains"][16:], r["growth"][16:], r["linear_s"][16:]
    first = int(np.nonzero(fine_g >= r["Kcr"])[0][0])
    assert fine_r[:first].max() < 0.0 <= fine_r[first]
    assert fine_lin[first] >= 6.0
    assert r["onset_unambiguous"]
    assert (r["Kc"], r["Ti"], r["Td"]) == pytest.approx((0.25 * r["Kcr"], 0.5 * r["Pcr"], 0.12 * r["Pcr"]))
    gains = build.zn_gains(speed)
    assert gains[f"{channel}_Kc"] == pytest.approx(r["Kc"], rel=1e-3)
    return r


@pytest.mark.parametrize("channel", ["pitch", "roll"])
def test_ziegler_nichols_at_1_mps_reads_the_first_sustained_oscillation(channel):
    """Issue 24: at 1 m/s the presets held pitch Kcr 48.02, Pcr 5.363 s (roll 14.38, 3.059 s),
    read where the old growth ratio (last third over middle third) passed 1 after the planes had
    saturated: a bounded limit cycle of 40 deg, whatever the gain, with its own period. The loop
    itself first sustains its oscillation at pitch Kcr 14.22, Pcr 1.026 s (roll 8.90, 0.872 s;
    10.10, 1.188 s before the pigtail's lumped drag damped the nose, issue 24), which the presets
    now hold (``_check_ziegler_nichols``)."""
    r = _check_ziegler_nichols(1.0, channel)
    assert r["Kcr"] < 20.0 and r["Pcr"] < 1.3  # not the saturated limit cycle (Kcr 48, period ~5 s)


@pytest.mark.slow
@pytest.mark.parametrize("speed", [2.0, 3.0])
@pytest.mark.parametrize("channel", ["pitch", "roll"])
def test_ziegler_nichols_by_simulation_reproduces_the_presets_gains(speed, channel):
    """``_check_ziegler_nichols`` at 2 and 3 m/s (at 1 m/s in the default run)."""
    _check_ziegler_nichols(speed, channel)


@pytest.mark.slow
def test_gradient_tuned_gains_beat_ziegler_nichols_on_fresh_seas():
    """Where the waves beat the ZN gains (2 m/s, sea state 5: pitch beyond +-0.5 deg, Fig. 13),
    tune Kc, Ti, Td of the pitch channel by gradient descent through the simulation over three sea
    realisations (straight-through gradients, exact hardware forward), then judge both gain sets
    by the exact forward model on three fresh realisations (seeds not used in tuning): the tuned
    gains have a lower mean objective and a lower mean fraction of time outside +-0.5 deg."""
    from towjax.analysis import tune

    def batch(seeds):
        cs = [_case(seed, tow={"speed_mps": 2.0}, waves={"sea_state": 5}, simulation={"t_end_s": 80.0},
                    metrics={"window_start_s": 20.0}) for seed in seeds]  # fmt: skip
        return _stack([c.system for c in cs]), _stack([c.initial_state for c in cs]), cs[0]

    S, Y, c0 = batch([10, 11, 12])
    paths = tuning.GAIN_PATHS[:3]
    res = tuning.tune_gains(S, Y, 20.0, c0.options, paths,
                            tune.TuneOptions(learning_rate=0.08, max_iterations=15, patience=15))  # fmt: skip
    assert float(res.objective_best) < float(res.objective_initial)
    Sf, Yf, _ = batch([100, 101, 102])
    tuned = tune.with_leaves(Sf, paths, [jnp.full(3, v) for v in np.asarray(res.parameters)])
    zn_scores = tuning.exact_scores(Sf, Yf, 20.0, c0.options)
    tuned_scores = tuning.exact_scores(tuned, Yf, 20.0, c0.options)
    print(
        "ZN:",
        {k: zn_scores[k].mean() for k in ("pitch_outside_half_deg", "rms_tilt")},
        "tuned:",
        np.asarray(res.parameters),
        {k: tuned_scores[k].mean() for k in ("pitch_outside_half_deg", "rms_tilt")},
    )

    def J(systems):
        def one(s, y):
            return tune.leaf_objective(jnp.zeros(0), s, y, 20.0, c0.options, (), tuning.objective_terms,
                                       tune.no_prepare, tuning.Weights())[0]  # fmt: skip

        return float(np.mean(np.asarray(jax.jit(jax.vmap(one))(systems, Yf))))

    assert J(tuned) < J(Sf)
    assert tuned_scores["pitch_outside_half_deg"].mean() < zn_scores["pitch_outside_half_deg"].mean()


TOWFISH_TUNE = """
system = "towfish_two_stage"
seeds = [3]
[base]
tow.speed_mps = 1.0
waves.sea_state = 3
simulation.t_end_s = 12.0
metrics.window_start_s = 2.0
[analysis]
kind = "tune"
max_iterations = 3
learning_rate = 0.2
[analysis.parameters]
"controller.pitch.gain" = {min = 0.01, max = 20}
"controller.pitch.integral_time" = {min = 0.2, max = 60}
"""


def test_towjax_tune_objective_is_a_plain_runs_of_the_tuned_gains(tmp_path):
    """Issue 24: ``towjax tune`` (through the engine) of the pitch Kc, Ti at 1 m/s reports an
    objective_tuned that a plain run of a case built with the tuned gains gives, to 1e-9 relative
    (measured: equal to the last bits). The case's start depends on the gains (the integrators
    hold the trim, integral = u Ti / Kc), which the tuner now rebuilds for each trial
    (``TowfishSystem.consistent_initial_state``), and its straight-through forward run is the
    exact model's bit for bit. The stale start (the tuned gains on the case built for the ZN
    ones), what the tuner used to score, gives another J."""
    import pandas as pd

    from towjax.analysis import tune
    from towjax.sweep import spec as S
    from towjax.sweep.tune_run import run_tune

    spec = S.parse(TOWFISH_TUNE, source="towfish_tune.toml")
    run_tune(spec, tmp_path / "out", progress=False)
    row = pd.read_parquet(tmp_path / "out" / "tuned.parquet").iloc[0]
    assert row["status"] == "ok"
    kc, ti = float(row["controller_pitch_gain_tuned"]), float(row["controller_pitch_integral_time_tuned"])
    zn = build.zn_gains(1.0)
    assert (kc, ti) != pytest.approx((zn["pitch_Kc"], zn["pitch_Ti_s"]), rel=1e-6)  # it moved

    def J(case, system=None):
        s = case.system if system is None else system
        traj = simulate(s, case.initial_state, **case.options.kwargs())
        return float(sum(tuning.objective_terms(s, traj, case.window_start, tuning.Weights()).values()))

    config = spec.case_configs[0]
    plain = build.build_case({**config, "controller": {**config["controller"], "pitch_Kc": kc, "pitch_Ti_s": ti}}, 3)
    zn_case = build.build_case(config, 3)
    assert J(plain) == pytest.approx(row["objective_tuned"], rel=1e-9)
    assert J(zn_case) == pytest.approx(row["objective_initial"], rel=1e-9)
    stale = tune.with_leaves(zn_case.system, ("controller.pitch.gain", "controller.pitch.integral_time"), [kc, ti])
    print("J tuned", row["objective_tuned"], "plain", J(plain), "stale start", J(zn_case, stale))
    assert abs(J(zn_case, stale) - J(plain)) > 1e-6


def test_straight_through_nonlinearities_are_exact_forward_and_surrogate_backward():
    """``nonlinearity = "ste"`` (the tuner's): each hardware nonlinearity gives the exact value bit
    for bit (so a tuner's run and a plain run agree, issue 24) and the smooth surrogate's
    derivative alone (not the exact function's added to it: that doubled the slope of the
    saturation and the dead zone and blew the tangents up to 1e56 through a run)."""
    from towjax.physics import pid_digital as P

    x = jnp.linspace(-0.6, 0.6, 241)  # rad: through the dead zone, the limits and many encoder steps
    cases = {
        "quantise": lambda v, m: P.quantise(v, 0.01 / DEG, m),
        "saturate": lambda v, m: P.saturate(v, 0.35, m),
        "dead_zone": lambda v, m: P.dead_zone(v, 0.5 / DEG, m),
    }
    for name, f in cases.items():
        np.testing.assert_array_equal(np.asarray(f(x, "ste")), np.asarray(f(x, "exact")), err_msg=name)
        slope = jax.vmap(jax.grad(lambda v, f=f: f(v, "ste")))(x)
        smooth = jax.vmap(jax.grad(lambda v, f=f: f(v, "smooth")))(x)
        np.testing.assert_array_equal(np.asarray(slope), np.asarray(smooth), err_msg=name)


def test_excursion_rate_is_per_100_s_of_the_window():
    """Issue 24: the excursions per 100 s divide by the window's length (50 to 200 s: 150 s), not
    by its samples times the save step (751 x 0.2 s = 150.2 s). A pitch of 0.6 deg amplitude and
    10 s period leaves |pitch| = 0.5 deg upwards once per half period: 30 times in the window,
    20 per 100 s exactly (before: 19.97)."""
    from towjax.systems.towfish_two_stage.model import tilt_metrics

    ts = jnp.linspace(0.0, 200.0, 1001)
    pitch = 0.6 / DEG * jnp.sin(2 * jnp.pi * ts / 10.0)
    zero = jnp.zeros_like(ts)
    channels = {"roll": zero, "pitch": pitch, "plane_starboard": zero, "plane_port": zero}
    m = tilt_metrics(ts, channels, 50.0)
    assert float(m["pitch_excursions_per_100s"]) == pytest.approx(20.0, rel=1e-12)
    assert float(m["roll_excursions_per_100s"]) == 0.0
