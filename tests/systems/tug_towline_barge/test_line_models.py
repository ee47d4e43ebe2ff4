"""The selectable towline models of the tug-towline-barge system (issue 12, item 1): the elastic
line (``towline.model = "elastic"``, ``model_elastic``) with a large axial stiffness and no sag
reproduces the rigid chain of Fitriadhy & Yasukawa (2011) (Table 5's cases), and the rigid model
is untouched by the option.

Default run: Table 5's three towline lengths with N = 6 nodes over the first 80 s (one vmapped
batch per model; the two stiffnesses share one compiled program at one step); the full Table 5
(N = 30, 650 s, EA = 1e7, 1e8, 1e9 N) is the slow test, as ``benchmarks/studies/rigid_limit.py`` runs it.
"""

from __future__ import annotations

from pathlib import Path

import jax
import numpy as np
import pytest

from towjax.analysis.run import simulate_and_measure_batch
from towjax.core.registry import ConfigError
from towjax.systems.tug_towline_barge import model as rigid_model
from towjax.systems.tug_towline_barge import model_elastic as me
from towjax.systems.tug_towline_barge.entry import build_case, build_parameters, check
from towjax.systems.tug_towline_barge.metrics import display_metrics

REPO = Path(__file__).resolve().parents[3]
LENGTHS = (1.0, 2.0, 3.0)
SHORT = {"nodes": 6, "t_end_s": 80.0}
# N: the "large" stiffness of the limit (strain 0.1 % at 100 kN; the full study finds 1e8 and 1e9 N
# within 0.1 % of each other) and a soft one (strain 10 %) for the convergence
STIFF, SOFT = 1e8, 1e6


def _stack(cases):
    systems = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.system for c in cases])
    y0s = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.initial_state for c in cases])
    traj, metrics = simulate_and_measure_batch(systems, y0s, cases[0].window_start, cases[0].options)
    return jax.tree.map(np.asarray, traj), {k: np.asarray(v) for k, v in metrics.items()}


def _config(length, towline=None, simulation=None):
    return {"towline": {"length_over_L2": length, "nodes": SHORT["nodes"], **(towline or {})},
            "simulation": {"t_end_s": SHORT["t_end_s"], **(simulation or {})}}  # fmt: skip


@pytest.fixture(scope="module")
def short_runs():
    """Rigid (rk4 at 0.05 s) and elastic at EA = 1e6 and 1e8 N (rk4 at the stiff line's step, one
    batch of six), l' = 1, 2, 3, N = 6, 80 s."""
    rigid = [build_case(_config(lp, simulation={"solver": "rk4", "adaptive": False, "dt0_s": 0.05}))
             for lp in LENGTHS]  # fmt: skip
    auto = build_case(_config(1.0, {"model": "elastic", "axial_stiffness_N": STIFF}))
    dt = auto.options.dt0  # the automatic step of the stiffest, shortest line: stable for all six
    sim = {"solver": "rk4", "adaptive": False, "dt0_s": dt}
    elastic = [build_case(_config(lp, {"model": "elastic", "axial_stiffness_N": ea}, sim))
               for ea in (SOFT, STIFF) for lp in LENGTHS]  # fmt: skip
    r_traj, r_metrics = _stack(rigid)
    e_traj, e_metrics = _stack(elastic)
    assert list(r_traj.status) == [0] * 3 and list(e_traj.status) == [0] * 6
    soft_auto = build_case(_config(1.0, {"model": "elastic", "axial_stiffness_N": SOFT}))
    return rigid, elastic, r_traj, e_traj, r_metrics, e_metrics, (soft_auto, auto)


# ---- the option leaves the rigid model as it was -------------------------------------------------


def test_rigid_is_the_default_and_unchanged():
    """Leaving ``towline.model`` out or giving "rigid" builds the same case as before (bitwise the
    same pytree, state and options), and the parameters-only path gives the same pytree."""
    import towjax.systems.tug_towline_barge.scenario as scenario

    base = {"towline": {"length_over_L2": 2.0, "nodes": SHORT["nodes"]}}
    before = scenario.build_case(base)  # the system's case as it was built before the option
    for cfg in (base, {"towline": {**base["towline"], "model": "rigid"}}):
        c = build_case(cfg)
        assert type(c.system) is rigid_model.TowingSystem and c.options == before.options
        leaves = jax.tree.leaves((c.system, c.initial_state))
        for a, b in zip(leaves, jax.tree.leaves((before.system, before.initial_state)), strict=True):
            assert np.array_equal(np.asarray(a), np.asarray(b))
        assert jax.tree.structure(build_parameters(scenario.resolve(cfg))) == jax.tree.structure(before.system)


def test_bad_line_model_input_is_rejected_naming_the_field():
    cases = [
        ({"towline": {"model": "chain"}}, "towline.model"),
        ({"towline": {"model": "elastic", "axial_stiffness_N": -1.0}}, "towline.axial_stiffness_N"),
        ({"towline": {"model": "elastic", "axial_stiffness_N": 0.0}}, "towline.axial_stiffness_N"),
        ({"towline": {"model": "elastic", "damping_ratio": -0.1}}, "towline.damping_ratio"),
        ({"towline": {"axial_stiffness_N": 1e8}}, "towline.axial_stiffness_N"),  # rigid takes no EA
        ({"towline": {"model": "rigid", "damping_ratio": 0.5}}, "towline.damping_ratio"),
        ({"simulation": {"step_fraction": 0.5}}, "simulation.step_fraction"),  # rigid: no automatic step
        ({"towline": {"model": "elastic"}, "simulation": {"step_fraction": 1.5}}, "simulation.step_fraction"),
    ]
    for cfg, path in cases:
        import towjax.systems.tug_towline_barge.scenario as scenario

        errors = check(scenario.merge(scenario.DEFAULT_SCENARIO, cfg))
        assert path in [p for p, _ in errors], (cfg, errors)
        with pytest.raises(ConfigError) as info:
            build_case(cfg)
        assert path in [p for p, _ in info.value.errors]
    # a given rk4 step above the elastic line's stable step (before any simulation is compiled)
    with pytest.raises(ConfigError) as info:
        build_case(_config(1.0, {"model": "elastic", "axial_stiffness_N": 1e9},
                           {"solver": "rk4", "adaptive": False, "dt0_s": 0.01}))  # fmt: skip
    assert [p for p, _ in info.value.errors] == ["simulation.dt0_s"]
    assert "stable" in info.value.errors[0][1]


@pytest.mark.slow  # the short_runs fixture: 9 runs, ~30 s (the default run's budget)
def test_elastic_case_starts_from_the_chain_state_with_a_stable_step(short_runs):
    """The elastic case: fixed-step rk4 at a divisor of save_dt not above the line's stable step
    (a stiffer line gets a smaller step, as 1 / sqrt(EA)); at t = 0 the same ships' state as the
    chain's, the barge moved aft by the line's static stretch only, the same tensions at both ends
    (the first saved sample of each run is t = 0)."""
    rigid, elastic, r_traj, e_traj, _, _, autos = short_runs
    for c in autos:
        assert c.system.elastic is not None and not c.system.broadcasts
        assert c.options.solver == "rk4" and not c.options.adaptive
        stable = me.stable_step(c.system)
        assert c.options.dt0 <= stable and c.options.dt0 > 0.9 * stable  # the largest divisor below it
        assert 1.0 / c.options.dt0 == pytest.approx(round(1.0 / c.options.dt0), abs=1e-9)
    assert autos[1].options.dt0 == pytest.approx(autos[0].options.dt0 * np.sqrt(SOFT / STIFF), rel=0.05)
    assert r_traj.ts[0, 0] == 0.0 and e_traj.ts[0, 0] == 0.0
    for j, c in enumerate(elastic):
        i = j % 3
        ea = float(c.system.elastic.axial_stiffness)
        r0 = {k: float(v[i, 0]) for k, v in r_traj.channels.items()}
        e0 = {k: float(v[j, 0]) for k, v in e_traj.channels.items()}
        for k in ("X1", "Y1", "psi1", "u1", "v1", "r1", "psi2", "u2", "v2", "r2"):
            assert e0[k] == pytest.approx(r0[k], abs=1e-12), (j, k)
        stretch = float(rigid[i].system.towline.length) * r0["tension_tug"] / ea
        gap = np.hypot(e0["X2"] - r0["X2"], e0["Y2"] - r0["Y2"])
        assert gap == pytest.approx(stretch, rel=0.02), j
        # the tension the chain carries at t = 0, within the elastic line's damping and drag share
        for k in ("tension_tug", "tension_barge"):
            assert e0[k] == pytest.approx(r0[k], rel=2e-3), (j, k)


def test_elastic_line_is_the_rigid_line_mass_and_drag():
    """The mapping of ``model_elastic.elastic_line``: each of the N interior nodes carries the chain
    node's mass w l / N and normal added mass k_F w l / N; the whole line's axial and normal drag
    areas are the chain's; the line is neutrally buoyant (no sag)."""
    c = build_case(_config(2.0, {"model": "elastic"}))
    s = c.system
    line = me.elastic_line(s)
    N, length, w = s.towline.n_nodes, float(s.towline.length), float(s.towline.mass_per_length)
    assert line.n_elements == N + 1
    l_e = float(line.element_length)
    assert float(line.mass_per_length) * l_e == pytest.approx(w * length / N, rel=1e-12)
    added = float(line.water_density) * np.pi / 4 * float(line.diameter) ** 2 * l_e * float(line.normal_added_mass)
    assert added == pytest.approx(float(s.towline.kF) * w * length / N, rel=1e-12)
    assert float(line.normal_drag) * float(line.diameter) * length == pytest.approx(
        float(s.towline.CD) * float(s.towline.diameter) * length)
    assert float(line.tangential_drag) * np.pi == pytest.approx(float(s.towline.CF))
    from towjax.physics.towline_elastic import submerged_weight_per_length

    assert abs(float(submerged_weight_per_length(line))) < 1e-9 * w * 9.81
    # the line stays in its plane: no vertical node acceleration at the start
    rates = me.line_rates(s, c.initial_state)
    assert np.max(np.abs(np.asarray(rates.node_velocity_dot)[:, 2])) < 1e-9


# ---- the rigid limit, shortened (N = 8, 120 s) ----------------------------------------------------

# tolerances of the shortened comparison, with their reason: besides the stretch, the two models
# differ by O(1/N) in how the line's drag is spread (the elastic line puts half an element's drag on
# each tow point, 1/14 of it at N = 6) and by the chain's rotating added-mass terms (left out, as
# MoorDyn leaves them out). Measured at N = 6 over 0-80 s, EA = 1e8 N: RMS differences of the
# histories 1 % of the rigid signal's range for psi2, Y2 and u1, 3-4 % for the tug-end tension
# (its range is small: 65-95 kN); tolerances twice that.
HISTORY_TOL = {"psi2": 0.02, "Y2": 0.02, "u1": 0.03, "tension_tug": 0.08}
CONVERGING = ("psi2", "Y2", "u1", "tension_tug")


def _rms_difference(e_traj, r_traj, i_e, i_r, key):
    a, b = e_traj.channels[key][i_e], r_traj.channels[key][i_r]
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.ptp(b))


@pytest.mark.slow  # the short_runs fixture: 9 runs, ~30 s (the default run's budget)
def test_stiff_elastic_line_reproduces_the_rigid_histories(short_runs):
    _, _, r_traj, e_traj, _, _, _ = short_runs
    for i in range(3):
        for key, tol in HISTORY_TOL.items():
            assert _rms_difference(e_traj, r_traj, 3 + i, i, key) < tol, (LENGTHS[i], key)


@pytest.mark.slow  # the short_runs fixture: 9 runs, ~30 s (the default run's budget)
def test_elastic_line_converges_to_the_rigid_one_as_the_stiffness_grows(short_runs):
    """EA = 1e6 -> 1e8 N: at every length the histories of psi2, Y2, u1 and the tug-end tension
    come closer to the chain's, each of them, and their summed difference falls by more than half
    (measured: by 70 %; the stretch and its axial oscillations shrink as 1 / EA, 1 / sqrt(EA))."""
    _, _, r_traj, e_traj, _, _, _ = short_runs
    for i in range(3):
        soft = {k: _rms_difference(e_traj, r_traj, i, i, k) for k in CONVERGING}
        stiff = {k: _rms_difference(e_traj, r_traj, 3 + i, i, k) for k in CONVERGING}
        for k in CONVERGING:
            assert stiff[k] < soft[k], (LENGTHS[i], k, soft[k], stiff[k])
        assert sum(stiff.values()) < 0.5 * sum(soft.values()), (LENGTHS[i], soft, stiff)


@pytest.mark.slow  # the short_runs fixture: 9 runs, ~30 s (the default run's budget)
def test_stiff_elastic_line_reproduces_the_rigid_table_5_metrics_short(short_runs):
    """The Table 5 metrics over the short window, elastic (EA = 1e8 N) against rigid, each within a
    tolerance with its reason: the mean speed 0.5 % and the tensions' mean and peak 1 % (measured
    0.2 % and 0.4 %: the same resistance, the same line force); the barge's slewing psi2 and Y2
    amplitudes 3 % (measured 2 %, the drag spread); the tug's psi1 and delta1 amplitudes 15 %
    (measured up to 12 %: the tug's yaw is 0.2-0.5 deg in the first 80 s, and the half element's
    drag on its tow point, 1/14 of the line's at N = 6, is what differs most; 0.7 % at N = 30 over
    650 s, the slow test). Y1 (the tug's 0.1-1 m lateral motion) and the period (no full period in
    80 s) are left to the slow test."""
    rigid, _, _, _, r_m, e_m, _ = short_runs
    tol = {"u1_mean_mps": 0.005, "tension_tug_mean_kN": 0.01, "tension_tug_peak_kN": 0.01,
           "tension_barge_mean_kN": 0.01, "tension_barge_peak_kN": 0.01, "psi2_amplitude_deg": 0.03,
           "Y2_over_L2": 0.03, "psi1_amplitude_deg": 0.15, "delta1_amplitude_deg": 0.15}  # fmt: skip
    for i in range(3):
        s = rigid[i].system
        r = display_metrics({k: v[i] for k, v in r_m.items()}, float(s.tug.length), float(s.barge.length))
        e = display_metrics({k: v[3 + i] for k, v in e_m.items()}, float(s.tug.length), float(s.barge.length))
        for key, rel in tol.items():
            assert e[key] == pytest.approx(r[key], rel=rel), (LENGTHS[i], key, e[key], r[key])


@pytest.mark.slow  # builds every case of the file (~14 s); its grouping is also in test_sweep_files' shipped check
def test_line_models_sweep_file_compares_both_models_on_the_same_cases():
    """sweeps/line_models.toml: valid; each length once per model; the elastic cases at a step
    below their line's stable step and one set of options per model (one compiled program each)."""
    from towjax.sweep import spec as sweep_spec
    from towjax.sweep.cases import build_table

    spec = sweep_spec.load(REPO / "sweeps" / "line_models.toml")
    table = build_table(spec)
    frame = table.frame
    assert sorted(frame["towline_model"]) == ["elastic"] * 3 + ["rigid"] * 3
    assert len(table.groups) == 2
    for cfg in table.configs:
        if cfg["towline"]["model"] == "elastic":
            system = build_parameters(cfg)
            assert system.elastic is not None
            assert cfg["simulation"]["dt0_s"] <= me.stable_step(system)


# ---- the full Table 5 (slow) --------------------------------------------------------------------


@pytest.mark.slow  # three lengths x (rigid + 3 stiffnesses) at N = 30 over 650 s: about 3-4 min on 2 cores
def test_table_5_rigid_limit_full():
    """Table 5 (N = 30, 650 s, l' = 1, 2, 3), as ``benchmarks/studies/rigid_limit.py`` runs it: the elastic
    line at EA = 1e9 N against the rigid chain, each metric within its tolerance (reasons below);
    the elastic metrics converge as EA grows 1e7 -> 1e8 -> 1e9 N (each step changes them less than
    the one before), and the tension peak, the most stiffness-sensitive metric, approaches the
    chain's (1.2-2.2 % off at 1e7 N, 0.1 % at 1e9 N in the measured study)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("rigid_limit", REPO / "benchmarks" / "studies" / "rigid_limit.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    rigid, _, _ = bench.run_table5(30, 650.0, None)
    elastic = {ea: bench.run_table5(30, 650.0, ea)[0] for ea in (1e7, 1e8, 1e9)}

    def rel(a, b, k):
        return (a[k] - b[k]) / abs(b[k])

    # tolerances with their reason: at 1e9 N the stretch is T / EA = 1e-4; what is left is the
    # O(1/N) drag spread and the chain's rotating added-mass terms, measured 0.02-0.7 % on every
    # metric but the tug's lateral excursion Y1/L1 (a 0.5-1 m motion: 2 %): tolerances 1 % and 3 %
    tol = {k: 0.01 for k in bench.METRICS} | {"Y1_over_L1": 0.03}
    for i in range(3):
        for k, t in tol.items():
            assert abs(rel(elastic[1e9][i], rigid[i], k)) < t, (LENGTHS[i], k, rel(elastic[1e9][i], rigid[i], k))
        for k in bench.METRICS:
            step1 = abs(elastic[1e8][i][k] - elastic[1e7][i][k])
            step2 = abs(elastic[1e9][i][k] - elastic[1e8][i][k])
            assert step2 <= step1, (LENGTHS[i], k, step1, step2)
        k = "tension_tug_peak_kN"
        assert abs(rel(elastic[1e9][i], rigid[i], k)) < 0.2 * abs(rel(elastic[1e7][i], rigid[i], k)), LENGTHS[i]


def test_elastic_line_saves_the_systems_channels_and_columns():
    """Both line models fill the same tables (one sweep store for both): every channel of
    ``tables.CHANNELS`` (the bridle's are 0 on the elastic line) and every derived column."""
    from towjax.systems.tug_towline_barge import tables

    rigid = build_case(_config(1.0))
    elastic = build_case(_config(1.0, {"model": "elastic", "axial_stiffness_N": SOFT}))
    for c in (rigid, elastic):
        out = c.system.outputs(0.0, c.initial_state)
        assert set(out) == set(tables.CHANNELS)
        assert set(c.system.derived_inputs(c.initial_state)) == set(tables.DERIVED_COLUMNS)
    assert float(elastic.system.outputs(0.0, elastic.initial_state)["bridle_leg_slack"]) == 0.0
