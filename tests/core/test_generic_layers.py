"""The generic layers know no one system (DESIGN.md, "Systems: the one interface"): ``towjax
stability`` draws any system's diagram from its registry entry (``SystemEntry.stability.diagram``),
``towjax presets`` lists every system's presets, the accepted ``system`` names come from the
registry, and the tow-point check lives in the tug's entry.

The test system ``oscillator_system`` (x'' + 2 zeta omega x' + omega^2 x = ...) gets a diagram
here; its generic linear margin is -zeta omega for |zeta| < 1 (the held command's neutral mode
excluded), which the diagram's maps must reproduce to 1e-12.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import oscillator_system as osc
import pyarrow.parquet as pq
import pytest

from towjax import cli
from towjax.core import registry
from towjax.core.registry import DiagramAxis, DiagramOption, StabilityDiagram


def _osc_table(cases, choices):
    import pandas as pd

    return pd.DataFrame(
        {
            "force_mps2": float(choices["force"]),
            "gain_per_s2": cases["controller_gain_per_s2"].to_numpy(float),
            "zeta": cases["oscillator_zeta"].to_numpy(float),
            "omega_rad_per_s": cases["oscillator_omega_rad_per_s"].to_numpy(float),
            "margin_per_s": cases["margin_per_s"].to_numpy(float),
        }
    )


OSC_DIAGRAM = StabilityDiagram(
    planes={
        "zeta-omega": (
            DiagramAxis("zeta", "oscillator.zeta", (-0.5, 0.5), "zeta [-]"),
            DiagramAxis("omega_rad_per_s", "oscillator.omega_rad_per_s", (0.5, 2.0), "omega [rad/s]"),
        )
    },
    default_plane="zeta-omega",
    options=(DiagramOption("force", "oscillator.force_mps2", ("0.5", "1.0"), "0.5", "forcing amplitude"),),
    variant_name="control",
    variant_path="controller.gain_per_s2",
    variant_column="gain_per_s2",
    variants={"off": (0.0,), "both": (0.0, 3.0)},
    variant_default="both",
    variant_labels={0.0: "no control", 3.0: "K = 3"},
    margin_column="margin_per_s",
    table=_osc_table,
    annotate=lambda config, plane, choices: (f"oscillator, F = {choices['force']}", [(1.0, "omega = 1")]),
    analysis="generic linear stability at the equilibrium",
    units={"margin_per_s": "1/s"},
)


@pytest.fixture
def osc_with_diagram(monkeypatch):
    """The test oscillator's entry with ``OSC_DIAGRAM``, for the duration of one test."""
    entry = dataclasses.replace(registry.get(osc.NAME), stability=registry.Stability(diagram=OSC_DIAGRAM))
    monkeypatch.setitem(registry._REGISTRY, osc.NAME, entry)
    return entry


def test_stability_command_draws_another_systems_diagram(osc_with_diagram, tmp_path, capsys):
    """``towjax stability --system test_oscillator``: the system's own options (--force, --control),
    its plane and labels; the maps are -zeta omega on the grid (the generic analysis), the same
    for both variants (the held gain adds no dynamics to the linearisation)."""
    out, png = tmp_path / "s.parquet", tmp_path / "s.png"
    n = 3
    rc = cli.main(["stability", "--system", osc.NAME, "--force", "1.0", "--n", str(n), "-o", str(out),
                   "--plot", str(png), "--quiet"])  # fmt: skip
    assert rc == 0, capsys.readouterr().err
    printed = capsys.readouterr().out
    assert "1.0 zeta-omega no control:" in printed and "1.0 zeta-omega K = 3:" in printed
    table = pq.read_table(out)
    df = table.to_pandas()
    assert len(df) == 2 * n * n and (df["force_mps2"] == 1.0).all()
    np.testing.assert_array_equal(df["gain_per_s2"].to_numpy(), np.repeat([0.0, 3.0], n * n))
    zeta, omega = np.meshgrid(np.linspace(-0.5, 0.5, n), np.linspace(0.5, 2.0, n))  # x fastest
    for k in range(2):
        part = df.iloc[k * n * n : (k + 1) * n * n]
        np.testing.assert_allclose(part["zeta"], zeta.ravel(), atol=1e-15)
        np.testing.assert_allclose(part["omega_rad_per_s"], omega.ravel(), atol=1e-15)
        np.testing.assert_allclose(part["margin_per_s"], -(zeta * omega).ravel(), rtol=0, atol=1e-12)
    meta = json.loads(table.schema.metadata[b"towjax"])
    assert meta["system"] == osc.NAME and meta["plane"] == "zeta-omega" and meta["x"] == "zeta"
    assert meta["scenario"]["oscillator"]["force_mps2"] == 1.0 and meta["scenario"]["controller"]["gain_per_s2"] == 3.0
    assert 'system = "test_oscillator"' in meta["engine"]["sweep_text"]
    assert png.stat().st_size > 1000


def test_stability_system_options_are_listed_and_checked(osc_with_diagram, tmp_path, capsys):
    out = tmp_path / "s.parquet"
    assert cli.main(["stability", "--system", osc.NAME, "--system-options", "-o", str(out)]) == 0
    listed = capsys.readouterr().out
    assert "--force 0.5|1.0" in listed and "--control off|both" in listed and "--plane zeta-omega" in listed
    assert cli.main(["stability", "--system", osc.NAME, "--force", "2", "-o", str(out)]) == 2
    assert "--force: '2' is not one of '0.5', '1.0'" in capsys.readouterr().err
    assert cli.main(["stability", "--system", osc.NAME, "--barge", "2B", "-o", str(out)]) == 2
    assert "--barge: no such option of this system's diagram; its options: --force, --control" in (
        capsys.readouterr().err
    )
    assert cli.main(["stability", "--system", osc.NAME, "--plane", "lT-lB", "-o", str(out)]) == 2
    assert "--plane: 'lT-lB' is not one of 'zeta-omega'" in capsys.readouterr().err
    assert not out.exists()


def test_stability_refuses_a_system_without_a_diagram_naming_system(tmp_path, capsys):
    out = tmp_path / "s.parquet"
    assert registry.get(osc.NAME).diagram is None
    assert cli.main(["stability", "--system", osc.NAME, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"--system: system {osc.NAME!r} has no stability diagram" in err and "tug_towline_barge" in err
    assert cli.main(["stability", "--system", "no_such_system", "-o", str(out)]) == 2
    assert "--system: unknown system 'no_such_system'" in capsys.readouterr().err
    assert not out.exists()


def test_the_tugs_diagram_options_keep_their_names(tmp_path, capsys):
    """The default system's diagram takes --barge, --autopilot, --rudder-derivatives as before."""
    out = tmp_path / "s.parquet"
    assert cli.main(["stability", "--barge", "3X", "-o", str(out)]) == 2
    assert "--barge: '3X' is not one of '2B', '2Bs'" in capsys.readouterr().err
    assert cli.main(["stability", "--autopilot=sometimes", "-o", str(out)]) == 2
    assert "--autopilot: 'sometimes' is not one of 'on', 'off', 'both'" in capsys.readouterr().err
    assert cli.main(["stability", "--rudder-derivatives", "-o", str(out)]) == 2
    assert "--rudder-derivatives: needs a value" in capsys.readouterr().err
    assert cli.main(["stability", "--system", "tug_towline_barge", "--system-options", "-o", str(out)]) == 0
    listed = capsys.readouterr().out
    assert "--plane lprime-lB|lT-lB" in listed and "--barge 2B|2Bs" in listed and "--autopilot on|off|both" in listed
    assert not out.exists()


# -- tune: the tuned leaves and their columns come from the entry's TuneSpec --------------------
def test_tune_columns_and_bounds_come_from_the_tune_spec():
    """The tug's named gains keep their columns and bounds keys (G1_*, G2_*_s); the towfish's PID
    gains (its TuneSpec.parameters) get ``<path>_initial`` / ``<path>_tuned`` through the same code,
    with bounds keys of their own; a key of another system's objective is refused for this one."""
    from towjax.sweep.analysis_tune import check_settings, outputs, parameter_spec

    tug, fish = registry.get("tug_towline_barge"), registry.get("towfish_two_stage")
    cols = list(outputs(tug.system_type, {}))
    assert cols[:4] == ["G1_initial", "G2_initial_s", "G1_tuned", "G2_tuned_s"] and "autopilot_G1_tuned" not in cols
    paths, lo, hi, ini, generic = parameter_spec({"bounds": {"G2_max_s": 40.0}}, tug)
    assert paths == ("autopilot.G1", "autopilot.G2") and not generic
    np.testing.assert_array_equal(lo, [0.05, 0.0])
    np.testing.assert_array_equal(hi, [30.0, 40.0])
    fish_paths = tuple(fish.tune.parameters)
    assert len(fish_paths) == 6 and "controller.pitch.gain" in fish_paths
    cols = outputs(fish.system_type, {})
    for p in fish_paths:
        stem = p.replace(".", "_")
        assert cols[f"{stem}_initial"] == "SI" and cols[f"{stem}_tuned"] == "SI"
    assert not any(c.startswith(("G1", "G2")) for c in cols)
    paths, lo, hi, _, generic = parameter_spec({"bounds": {"controller_pitch_gain_max": 8.0}}, fish)
    assert paths == fish_paths and not generic and hi[0] == 8.0 and lo[0] == fish.tune.parameters[paths[0]][0]
    assert check_settings({"bounds": {"controller_pitch_gain_max": 8.0}}, fish) == []
    errors = dict(check_settings({"bounds": {"G1_max": 3.0}, "weights": {"psi1": 1.0}}, fish))
    assert "unknown key" in errors["bounds.G1_max"] and "controller_pitch_gain_max" in errors["bounds.G1_max"]
    assert "unknown key" in errors["weights"]
    assert check_settings({"weights": {"psi1": 2.0}, "bounds": {"G1_max": 3.0}}, tug) == []
    errors = dict(check_settings({"bounds": {"controller_pitch_gain_max": 1.0, "G1_min": 5.0, "G1_max": 4.0}}, tug))
    assert (
        "bounds.controller_pitch_gain_max" in errors
        and errors["bounds.G1_max"] == "needs G1_min < G1_max, got 5.0 and 4.0"
    )


OSC_DEFAULT_TUNE = (
    'system = "test_oscillator"\n[base.controller]\nsample_period_s = 0.5\ngain_per_s2 = 0.4\n'
    "[base.simulation]\nt_end_s = 10.0\n"
    '[[axes]]\npath = "oscillator.zeta"\nvalues = [0.1, 0.3]\n'
    '[analysis]\nkind = "tune"\nmax_iterations = 3\nlearning_rate = 0.3\nbounds = {gain_max = 2.0}\n'
)


def test_tune_without_a_parameters_table_tunes_the_systems_default_leaves(tmp_path, capsys):
    """No ``parameters`` table: the test oscillator's TuneSpec.parameters (``gain`` in [0, 5],
    here ``bounds = {gain_max = 2}``) are tuned from each case's own gain, into the columns
    ``gain_initial`` / ``gain_tuned``, the same numbers as ``tune_leaves_per_case``; the CLI
    shows those columns."""
    import jax
    import pandas as pd

    from towjax.analysis import tune as T
    from towjax.sweep import spec as S
    from towjax.sweep.analysis_tune import components

    path = tmp_path / "osc_tune.toml"
    path.write_text(OSC_DEFAULT_TUNE)
    out = tmp_path / "out"
    assert cli.main(["tune", str(path), "-o", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "gain_initial" in printed and "gain_tuned" in printed and "G1_initial" not in printed
    spec = S.parse(OSC_DEFAULT_TUNE)
    entry = registry.get(osc.NAME)
    cases = [entry.configuration.build_case(c, s) for c, s in zip(spec.case_configs, spec.case_seeds, strict=True)]
    stack = lambda trees: jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *trees)  # noqa: E731
    _, bounds, options = components(spec.analysis_settings, entry)
    assert bounds == {"gain_min": 0.0, "gain_max": 2.0}
    r = T.tune_leaves_per_case(stack([c.system for c in cases]), stack([c.initial_state for c in cases]),
                               cases[0].window_start, cases[0].options, ("gain",), np.full((2, 1), 0.4),
                               np.array([0.0]), np.array([2.0]), entry.tune.objective_terms, T.no_prepare,
                               entry.tune.weights, options)  # fmt: skip
    tuned = pd.read_parquet(out / "tuned.parquet")
    np.testing.assert_array_equal(tuned["gain_initial"], [0.4, 0.4])
    np.testing.assert_allclose(tuned["gain_tuned"], np.asarray(r.parameters)[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tuned["objective_tuned"], np.asarray(r.objective_best), rtol=0, atol=1e-12)
    meta = json.loads(pq.read_table(out / "tuned.parquet").schema.metadata[b"towjax"])
    assert meta["bounds"] == {"gain_min": 0.0, "gain_max": 2.0} and meta["parameters"]["gain"]["column"] == "gain"


# -- presets, system names, the tow-point check ---------------------------------------------------
TUG_PRESETS = """tug presets (--set tug.preset=NAME):
  SL_1_0    L = 60.96 m, B = 13.72 m, d = 3.35 m
  SL_0_66   L = 40 m, B = 9 m, d = 2.2 m
  SL_0_5    L = 30 m, B = 6.75 m, d = 1.65 m
barge presets (--set barge.preset=NAME):
  2B        L = 60.96 m, B = 21.34 m, d = 2.74 m
  2Bs       L = 60.96 m, B = 21.34 m, d = 2.74 m
"""  # the output of ``towjax presets`` before it listed every system (Table 1 of the paper)


def test_presets_lists_every_system_the_tug_first_and_unchanged(capsys):
    assert cli.main(["presets"]) == 0
    out = capsys.readouterr().out
    first, rest = out.split("\n", 1)
    assert first.startswith("system tug_towline_barge ") and rest.startswith(TUG_PRESETS)
    for name in registry.names():
        entry = registry.get(name)
        if not entry.configuration.presets():
            continue
        block = out.split(f"system {name} ", 1)[1].split("\nsystem ", 1)[0]
        for section, choices in entry.configuration.presets().items():
            assert f"{section} presets" in block, (name, section)
            for choice in choices:
                assert f"\n  {choice}" in block, (name, choice)
    assert "manoeuvre presets:\n" in out  # no "--set manoeuvre.preset": that key does not exist


def test_system_names_come_from_the_registry():
    import towjax.systems.tug_towline_barge.scenario as scenario
    from towjax.systems.tug_towline_barge.schema import system_names

    assert system_names() == tuple(registry.names()) and osc.NAME in system_names()
    ((path, msg),) = scenario.check({"system": "no_such_system"})
    assert path == "system" and msg == f"unknown system 'no_such_system'; choose one of {registry.names()}"
    ((path, msg),) = scenario.check({"system": 3})
    assert path == "system" and msg == f"must be one of {registry.names()}, got 3"
    assert scenario.check({"system": "tug_towline_barge"}) == []


def test_the_tow_point_check_is_the_tug_entrys():
    """``tug_towline_barge.params.validate`` checks leaves only; the tug's entry adds its tow points on their
    hulls with the same message as before (element-wise on a batch, via validate_parameters)."""
    import equinox as eqx

    import towjax.systems.tug_towline_barge.scenario as scenario
    from towjax.systems.tug_towline_barge.params import validate

    entry = registry.get("tug_towline_barge")
    s = scenario.build_system(scenario.resolve())
    bad = eqx.tree_at(lambda x: x.tow_point_tug, s, np.asarray(0.6 * float(s.tug.length)))
    assert validate(bad) is bad
    with pytest.raises(scenario.ScenarioError) as info:
        entry.configuration.validate_parameters(bad)
    assert info.value.errors == [("tow_point_tug", "must lie within [-0.5, 0.5] tug.length of the tug's CG, got 24.0")]
