"""The two-stage towfish of seed 004 (issue 13): the paper's findings over an ensemble of fresh
seas (issue 24: 10 seeds, 200 s windows, per speed; slow; ``towfish_two_stage.ensemble``), the
working-range status, static trim against a separate static solve, the digital PID's continuous
limit, the surrogate gradient against finite differences, Ziegler-Nichols, the presets'
coefficients, bad input. Reference statements are the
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


@pytest.fixture(scope="module")
def findings():
    """One vmapped run (one compilation) of the status checks' cases: the passive tow at sea
    state 2 and 2 m/s and the calm static-trim case (level start). The paper's findings are judged
    over fresh seas by the slow ensemble tests below (``towfish_two_stage.ensemble``), not from one
    seed. (The tumble this fixture held, the former 1 m/s gains at sea state 5, no longer tumbles
    on the model with the pigtail's lumped drag, 3cb70c0: roll 0.53, pitch 0.72 deg, seed 1,
    150 s, measured.)"""
    labels = [("passive2", 2.0)]
    cases = [_case(tow={"speed_mps": 2.0}, controller={"feedback": False}, waves={"sea_state": 2})]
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


def test_a_towfish_beyond_the_instruments_working_range_is_flagged_out_of_range(findings):
    """Issue 24: a towfish that tumbles ended ok, because the divergence test trips only at
    1.5 rad of roll or 1.2 rad of pitch; beyond the instrument's working range (15 deg of roll,
    20 deg of pitch, ``towfish.working_*_deg``) it is flagged ``out_of_range`` in its own row, its
    metrics kept: the passive run (its -22.6 deg roll bias) and the static-trim run (passive too)
    are. The limits are the system's: 14.9 deg passes, 15.1 does not. That the PID runs end ok is
    checked over the ensemble (``test_every_pid_run_of_the_ensemble_ends_ok``, slow)."""
    status = dict(zip(findings["labels"], findings["status"], strict=True))
    assert all(code == STATUS_OUT_OF_RANGE for code in status.values()), status
    r = findings["rows"][("passive2", 2.0)]
    assert np.isfinite(r["roll_mean"]) and abs(r["roll_mean"]) * DEG > 15.0
    system = findings["trim_system"]
    zero = np.zeros((3, 4))

    def flagged(roll_deg, pitch_deg):
        ch = {"roll": zero + np.radians(roll_deg), "pitch": zero + np.radians(pitch_deg)}
        return np.asarray(system.out_of_range(ch)).tolist()

    assert flagged(np.array([14.9, -14.9, 15.1, 0.0]), np.array([19.9, -19.9, 0.0, -20.1])) == [
        False, False, True, True]  # fmt: skip


# -- the paper's findings over fresh seas (issue 24; slow) -----------------------------------------
#
# Each finding is judged over ensemble.FRESH_SEEDS (10 wave seeds, 1000-1009, used by no other test
# and no sweep file), 250 s runs from 50 s, at 1, 2 and 3 m/s, by the rules of ensemble.FINDINGS
# (one module-level run: the tuner on seed 2000, then 300 cases in one vmapped batch). A finding the
# model misses is a strict xfail carrying the paper's statement and the ensemble's numbers (mean and
# min-max over the seeds), from benchmarks/results/towfish_ensemble.md.

MISSES = {
    ("passive_pitch_bias", 3.0): (
        "paper (Fig. 10): the passive system fails the spec because of static pitch biases; model (10 fresh seeds): "
        "at 3 m/s the pitch bias is -0.81 deg, inside the +-1 deg spec (the roll bias alone fails it)"
    ),
    ("ss5_pitch_lost", 1.0): (
        "paper (Fig. 13): at sea state 5 the pitch specification is not met; model (10 fresh seeds, 200 s): at "
        "1 m/s max |pitch| 0.99 (0.89 to 1.11) deg, beyond 1 deg in 4 of 10 seeds only"
    ),
    ("ss5_pitch_lost", 2.0): (
        "paper (Fig. 13): at sea state 5 the pitch specification is not met; model (10 fresh seeds): at 2 m/s "
        "max |pitch| 0.91 (0.85 to 0.95) deg, inside +-1 deg in every seed"
    ),
    ("ss5_pitch_lost", 3.0): (
        "paper (Fig. 13): at sea state 5 the pitch specification is not met; model (10 fresh seeds): at 3 m/s "
        "max |pitch| 0.78 (0.72 to 0.83) deg, inside +-1 deg in every seed"
    ),
    ("ss3_remedy", 1.0): (
        "paper: the tilt regulation requirements can be met at sea state 3 by a longer pigtail and/or tuned gains; "
        "model (10 fresh seeds, 200 s): at 1 m/s the ZN gains on the 50 m pigtail keep the tilt within 0.5 deg in "
        "8 of 10 seeds (max 0.43, 0.36 to 0.60 deg); the tuner leaves the gains where they are (inside the dead "
        "zone J has no slope); on the cable law (the linear law has no trim at 100 m) the longer pigtail lowers the "
        "tilt, 1.52 (50 m) -> 1.36 (75 m) -> 1.25 (1.15 to 1.37) deg (100 m), but the cable law's tow is far "
        "more disturbed than the linear spring's and no length reaches 0.5 deg"
    ),
    ("ss3_remedy", 2.0): (
        "paper: the tilt regulation requirements can be met at sea state 3 by a longer pigtail and/or tuned gains; "
        "model (10 fresh seeds, 200 s): at 2 m/s the ZN gains on the 50 m pigtail keep the tilt within 0.5 deg in "
        "8 of 10 seeds (max 0.42, 0.35 to 0.54 deg); the tuner leaves the gains where they are; on the cable law "
        "the longer pigtail lowers the tilt, 0.87 (50 m) -> 0.73 (75 m) -> 0.70 (0.63 to 0.78) deg (100 m), none "
        "within 0.5 deg"
    ),
}


def _speeds(finding):
    """The speeds, each a strict xfail where ``MISSES`` names the finding there."""
    return [pytest.param(U, marks=pytest.mark.xfail(strict=True, reason=MISSES[(finding, U)]))
            if (finding, U) in MISSES else U for U in SPEEDS]  # fmt: skip


@pytest.fixture(scope="module")
def ensemble():
    """The gains tuned at sea states 3 and 5 (``ensemble.tune_gains``, seed 2000) and every
    condition of the findings over the fresh seeds (``ensemble.run``), with the verdicts."""
    from towjax.systems.towfish_two_stage import ensemble as E

    tuned = E.tune_gains()
    ens = E.run(E.standard_conditions(tuned=tuned))
    verdicts = {(v.finding, v.speed): v for v in E.judge(ens)}
    for v in verdicts.values():
        print(v.finding, v.speed, "holds" if v.holds else "misses", v.note, v.measured)
    return {"ens": ens, "tuned": tuned, "verdicts": verdicts}


def _judge(ensemble, finding, speed):
    v = ensemble["verdicts"][(finding, speed)]
    assert v.holds, f"{finding} at {speed} m/s: {v.note} {v.measured}"


def test_the_ensembles_seeds_are_fresh():
    """The ensemble's seeds (1000-1009, and the tuner's 2000) are in no towfish sweep file, so the
    findings are judged on seas no shipped study used (the tests' other checks use seeds 0-12 and
    100-102)."""
    import tomllib
    from pathlib import Path

    from towjax.systems.towfish_two_stage import ensemble as E

    ours = set(E.FRESH_SEEDS) | {E.TUNING_SEED}
    assert len(E.FRESH_SEEDS) >= 10
    files = sorted((Path(__file__).resolve().parents[3] / "sweeps").glob("*.toml"))
    seen = 0
    for path in files:
        doc = tomllib.loads(path.read_text())
        if doc.get("system") != "towfish_two_stage":
            continue
        seen += 1
        seeds = doc.get("seeds", [0])
        if isinstance(seeds, dict):
            seeds = range(seeds.get("start", 0), seeds.get("start", 0) + seeds["count"])
        assert not ours & set(seeds), path.name
    assert seen >= 5


@pytest.mark.slow
def test_every_pid_run_of_the_ensemble_ends_ok(ensemble):
    """Every PID run of the ensemble on the paper's 50 m pigtail (sea states 2-5, ZN and tuned
    gains) ends ok, inside the instrument's working range; the passive runs end out_of_range (their
    roll bias). The longer pigtails on the 250 m catenary (the remedy) are not held to it: on this
    model the 100 m pigtail tumbles at every speed and the 75 m one at 2 and 3 m/s (measured,
    benchmarks/results/towfish_ensemble.md; the remedy's strict xfails)."""
    ens = ensemble["ens"]
    for i, c in enumerate(ens.conditions):
        if "pigtail" in c.name:
            continue
        expected = STATUS_OUT_OF_RANGE if c.name == "passive2" else STATUS_OK
        assert (ens.status[i] == expected).all(), (c.name, c.speed, ens.status[i])


@pytest.mark.slow
@pytest.mark.parametrize("speed", _speeds("passive_roll_bias"))
def test_passive_sea_state_2_fails_the_spec_by_its_roll_bias(ensemble, speed):
    """Fig. 9: planes at zero, sea state 2: in every seed the roll bias of the port CG offset
    (about -23 deg) breaks the +-1 deg spec while the roll fluctuates by less than 0.05 deg about
    it (a twentieth of the spec: 'too small to be resolved' at the figure's scale)."""
    _judge(ensemble, "passive_roll_bias", speed)


@pytest.mark.slow
@pytest.mark.parametrize("speed", _speeds("passive_pitch_bias"))
def test_passive_sea_state_2_fails_the_spec_by_a_pitch_bias_with_small_fluctuations(ensemble, speed):
    """Fig. 10: in every seed the static pitch bias alone breaks the spec (|mean| > 1 deg) and the
    pitch stays within 0.5 deg of it (trimming the bias out would leave it inside the regulation
    band: the paper's 'only small fluctuations')."""
    _judge(ensemble, "passive_pitch_bias", speed)


@pytest.mark.slow
@pytest.mark.parametrize("speed", _speeds("pid_spec_ss2"))
def test_pid_meets_the_spec_at_sea_state_2(ensemble, speed):
    """Figs. 11, 12: with the ZN PID, |pitch| and |roll| stay within 1 deg in every seed."""
    _judge(ensemble, "pid_spec_ss2", speed)


@pytest.mark.slow
@pytest.mark.parametrize("speed", _speeds("pid_roll_half_deg_ss2"))
def test_pid_holds_roll_within_half_a_degree_at_sea_state_2(ensemble, speed):
    """Fig. 11: 'no roll excursions beyond +-0.5 deg': max |roll| < 0.5 deg in every seed."""
    _judge(ensemble, "pid_roll_half_deg_ss2", speed)


@pytest.mark.slow
@pytest.mark.parametrize("speed", _speeds("ss5_roll_held"))
def test_sea_state_5_roll_is_held(ensemble, speed):
    """Fig. 13: at sea state 5 the roll spec is still met: max |roll| < 1 deg in every seed."""
    _judge(ensemble, "ss5_roll_held", speed)


@pytest.mark.slow
@pytest.mark.parametrize("speed", _speeds("ss5_pitch_lost"))
def test_sea_state_5_pitch_is_lost(ensemble, speed):
    """Fig. 13: at sea state 5 the pitch spec is not met: max |pitch| > 1 deg in more than half of
    the seeds."""
    _judge(ensemble, "ss5_pitch_lost", speed)


@pytest.mark.slow
@pytest.mark.parametrize("speed", _speeds("ss3_excursions_rare"))
def test_pitch_excursions_are_rare_at_sea_state_3(ensemble, speed):
    """Fig. 14: at sea state 3 at most 2 pitch excursions beyond 0.5 deg per 100 s (the mean over
    the seeds; one in 50 s: 'rarely')."""
    _judge(ensemble, "ss3_excursions_rare", speed)


def _regular_cases():
    out = []
    for ss in (4, 5):
        for U in SPEEDS:
            reason = MISSES.get((f"ss{ss}_excursions_regular", U))
            marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
            out.append(pytest.param(U, ss, marks=marks, id=f"{U:g}mps-ss{ss}"))
    return out


@pytest.mark.slow
@pytest.mark.parametrize(("speed", "sea_state"), _regular_cases())
def test_pitch_excursions_are_regular_above_sea_state_3(ensemble, speed, sea_state):
    """Fig. 14: above sea state 3, at least 5 excursions per 100 s on average (one in 20 s:
    'regularly') and one at least in every seed."""
    _judge(ensemble, f"ss{sea_state}_excursions_regular", speed)


@pytest.mark.slow
@pytest.mark.parametrize("speed", _speeds("ss3_remedy"))
def test_a_longer_pigtail_or_tuned_gains_meet_the_regulation_band_at_sea_state_3(ensemble, speed):
    """'The tilt regulation requirements can be met, in sea state 3 conditions, by using a longer
    pigtail length and/or by tuning the control parameters': one of the 75 m or 100 m pigtail (on
    a 250 m catenary, on the cable law), the gains tuned at sea state 3, or both keeps |pitch| and
    |roll| within +-0.5 deg throughout the window in every seed."""
    _judge(ensemble, "ss3_remedy", speed)


@pytest.mark.slow
@pytest.mark.parametrize("speed", SPEEDS)
def test_on_the_cable_law_a_longer_pigtail_lowers_the_tilt_at_sea_state_3(ensemble, speed):
    """The remedy's mechanism (the paper's section VI: a longer, softer pigtail isolates the
    towfish from the depressor's heave), on one law for every length (the cable law; the linear
    law has no trim at 100 m): the mean over the seeds of the max tilt falls from 50 to 75 to
    100 m at every speed (measured 1.52 / 1.36 / 1.25, 0.87 / 0.73 / 0.70, 0.73 / 0.64 / 0.62 deg
    at 1 / 2 / 3 m/s), and the 100 m pigtail's is lower than the 50 m one's in at least 8 of the
    10 seeds."""
    ens = ensemble["ens"]

    def tilt(name):
        return np.maximum(ens.values("pitch_max_abs", name, speed), ens.values("roll_max_abs", name, speed))

    t50, t75, t100 = tilt("cable50"), tilt("pigtail75"), tilt("pigtail100")
    assert t50.mean() > t75.mean() > t100.mean(), (t50.mean() * DEG, t75.mean() * DEG, t100.mean() * DEG)
    assert (t100 < t50).sum() >= 8, (t50 * DEG, t100 * DEG)


@pytest.mark.slow
@pytest.mark.parametrize("speed", _speeds("tuned_beats_zn"))
def test_gradient_tuned_gains_beat_ziegler_nichols_on_fresh_seas(ensemble, speed):
    """The pitch gains tuned at sea state 5 on seed 2000 (``ensemble.tune_gains``: Adam through the
    simulation, straight-through gradients, the exact hardware forward) against the ZN gains on the
    10 fresh seeds at sea state 5, where the ZN gains leave the +-0.5 deg band at every speed: a
    lower mean J and a mean time outside +-0.5 deg no higher. The tuner moved the gains
    (otherwise the comparison is empty)."""
    zn, tuned = build.zn_gains(speed), ensemble["tuned"][(5, speed)]
    assert tuned["pitch_Kc"] != pytest.approx(zn["pitch_Kc"], rel=1e-3)
    _judge(ensemble, "tuned_beats_zn", speed)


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


def test_a_fish_too_heavy_for_its_prolate_hull_is_refused_naming_its_mass():
    """The hull is a prolate spheroid of the preset's 2.032 m displacing m (1 + b) / rho: from
    rho pi L^3 / (6 (1 + b)) = 4288 kg (b = 0.05, rho = 1025) it would be as wide as long. A heavier
    fish was a bare math domain error in coefficients.hull_geometry (issue 30's fuzzing: 1e300)."""
    heaviest = 1025.0 * math.pi * 2.032**3 / (6 * 1.05)
    for mass in (4300.0, 1e300):
        errors = build.check(_config(towfish={"mass_kg": mass}))
        assert [p for p, _ in errors] == ["towfish.mass_kg"], errors
        assert f"{heaviest:.4g}" in errors[0][1] and repr(mass) in errors[0][1]
    assert build.check(_config(towfish={"mass_kg": 4280.0})) == []  # the rule only: the trim is another matter


def test_a_reference_tension_that_would_break_the_pigtail_is_refused_naming_it():
    """The linear law's reference tension stretches the umbilical by at most 10 % (H / EA; the
    preset's EA = 1e6 N: at most 1e5 N). A huge one (1e300 N, as the fuzzing draws) gave a rest
    length of -5e295 m and a NaN static residual, reported against pigtail.length_m."""
    for tension in (1.0001e5, 1e300):
        errors = build.check(_config(pigtail={"reference_tension_N": tension}))
        assert [p for p, _ in errors] == ["pigtail.reference_tension_N"], errors
        assert "1e+05 N" in errors[0][1] and repr(tension) in errors[0][1]
    assert build.check(_config(pigtail={"reference_tension_N": 1e5})) == []
    # the rule is the linear law's: the cable law and the elastic line do not read the tension
    assert build.check(_config(pigtail={"reference_tension_N": 1e300, "law": "cable"})) == []
    assert build.check(_config(pigtail={"reference_tension_N": 1e300, "model": "elastic"})) == []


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


TOWFISH_TUNE = """
system = "towfish_two_stage"
seeds = [3]
[base]
tow.speed_mps = 1.0
waves.sea_state = 5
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


@pytest.mark.slow  # one of the default run's slowest (issue 29's --durations pass); CI runs it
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
