"""The generic layers know no one system (DESIGN.md, "Systems: the one interface"): ``towjax
stability`` draws any system's diagram from its registry entry (``SystemEntry.stability_diagram``),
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
            "force_mps2": float(choices["--force"]),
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
    options=(DiagramOption("--force", "oscillator.force_mps2", ("0.5", "1.0"), "0.5", "forcing amplitude"),),
    variant_flag="--control",
    variant_path="controller.gain_per_s2",
    variant_column="gain_per_s2",
    variants={"off": (0.0,), "both": (0.0, 3.0)},
    variant_default="both",
    variant_labels={0.0: "no control", 3.0: "K = 3"},
    margin_column="margin_per_s",
    table=_osc_table,
    annotate=lambda config, plane, choices: (f"oscillator, F = {choices['--force']}", [(1.0, "omega = 1")]),
    analysis="generic linear stability at the equilibrium",
    units={"margin_per_s": "1/s"},
)


@pytest.fixture
def osc_with_diagram(monkeypatch):
    """The test oscillator's entry with ``OSC_DIAGRAM``, for the duration of one test."""
    entry = dataclasses.replace(registry.get(osc.NAME), stability_diagram=OSC_DIAGRAM)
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
    assert registry.get(osc.NAME).stability_diagram is None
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
