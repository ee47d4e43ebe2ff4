"""Sweep files on their own: every class of invalid file rejected with its path before anything
runs (physical ranges and the work limit included), integer paths, every error at once, the
designs (ranges, zips, random, seeds) and case ids, and divergent cases flagged without touching
their chunk's other cases. Split from test_sweep.py (which keeps the runs that share its
``quick_runs`` fixture) so that the two test processes share the work evenly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import assert_frames_equal, write_sweep

from towjax import cli
from towjax.sweep import SweepError, parse, read_cases, run_sweep
from towjax.sweep.cases import build_table, plan_chunks

REPO = Path(__file__).resolve().parents[2]
INT_OUTPUTS = ["num_steps", "num_accepted_steps", "num_rejected_steps"]




# ---------------------------------------------------------------------------------------------
# divergent cases
# ---------------------------------------------------------------------------------------------

# a negative damping ratio makes the test oscillator grow as exp(|zeta| omega t): past the system's
# own divergence test (|x| > 1e6) within 20 s. Since issue 16's physical ranges no towing
# configuration can ask for a runaway (30,000 rpm used to be the example), so the engine's
# handling of divergent cases is shown on the test system, through the same sweep path.
DIVERGENT = """
system = "test_oscillator"

[base]
simulation.t_end_s = 20.0

[[axes]]
zip = [
  { path = "oscillator.omega_rad_per_s", values = [1.0, 1.2, 1.4, 1.6, 1.8, 2.0, 2.2] },
  { path = "oscillator.zeta", values = ZETA },
]

[run]
chunk_size = 7
"""


def test_divergent_cases_are_flagged_and_do_not_touch_the_others(tmp_path: Path) -> None:
    """Two runaway cases (zeta = -1) in a chunk of 7: status "diverged", NaN metrics; the other
    cases of the same chunk equal a run of the chunk without them, bitwise."""
    import oscillator_system  # noqa: F401  (registers the test system)

    mixed = DIVERGENT.replace("ZETA", "[0.1, 0.1, -1.0, 0.1, 0.1, -1.0, 0.1]")
    clean = DIVERGENT.replace("ZETA", "[0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]")
    s_mixed = run_sweep(parse(mixed, source="mixed.toml"), tmp_path / "mixed", progress=False)
    run_sweep(parse(clean, source="clean.toml"), tmp_path / "clean", progress=False)
    assert s_mixed.n_chunks == 1 and s_mixed.status_counts == {"diverged": 2, "ok": 5}
    a, b = read_cases(tmp_path / "mixed"), read_cases(tmp_path / "clean")
    bad = a["oscillator_zeta"] < 0
    outputs = ["x_amplitude_m", "x_mean_square_m2"]
    assert a.loc[bad, "status"].tolist() == ["diverged", "diverged"]
    assert a.loc[~bad, "status"].eq("ok").all() and b["status"].eq("ok").all()
    assert a.loc[bad, outputs].isna().all().all()
    assert (a.loc[bad, "num_steps"] > 0).all()
    # the same program (chunk of 7) and per-case independent lanes: bitwise equal
    assert a.loc[~bad, "case_id"].tolist() == b.loc[~bad, "case_id"].tolist()
    assert_frames_equal(a.loc[~bad, outputs + INT_OUTPUTS], b.loc[~bad, outputs + INT_OUTPUTS])



# ---------------------------------------------------------------------------------------------
# invalid sweep files: every class rejected with its path, nothing written
# ---------------------------------------------------------------------------------------------

OK_AXIS = '[[axes]]\npath = "towline.length_over_L2"\nvalues = [1.0, 2.0]\n'

INVALID = [
    ("unknown top-level key", "colour = 3\n" + OK_AXIS, "colour"),
    ("unknown scenario key in base", "[base]\ntowline.nodez = 8\n" + OK_AXIS, "base.towline.nodez"),
    ("unknown axis path", '[[axes]]\npath = "towline.lenght"\nvalues = [1.0]\n', "axes[0].path"),
    ("unknown key in an axis", '[[axes]]\npath = "autopilot.G1"\nvalues = [1.0]\nstep = 1\n', "axes[0].step"),
    ("unknown run key", OK_AXIS + "[run]\nchunksize = 4\n", "run.chunksize"),
    ("values not a list", '[[axes]]\npath = "autopilot.G1"\nvalues = 2.0\n', "axes[0].values"),
    ("wrong value type", '[[axes]]\npath = "towline.nodes"\nvalues = [8, "ten"]\n', "axes[0].values[1]"),
    ("range num not an integer", '[[axes]]\npath = "autopilot.G1"\nrange = {start = 1, stop = 2, num = 2.5}\n',
     "axes[0].range.num"),
    ("chunk size not an integer", OK_AXIS + "[run]\nchunk_size = 1.5\n", "run.chunk_size"),
    ("NaN value", '[[axes]]\npath = "autopilot.G1"\nvalues = [1.0, nan]\n', "axes[0].values[1]"),
    ("infinite range end", '[[axes]]\npath = "autopilot.G1"\nrange = {start = 1, stop = inf, num = 3}\n',
     "axes[0].range.stop"),
    ("NaN in base", "[base]\ntowline.CD = nan\n" + OK_AXIS, "base.towline.CD"),
    ("negative length", '[[axes]]\npath = "towline.length_over_L2"\nrange = {start = -1.0, stop = 2.0, num = 4}\n',
     "axes[0].range.start"),
    ("zero nodes", '[[axes]]\npath = "towline.nodes"\nvalues = [0, 8]\n', "axes[0].values[0]"),
    ("negative mass", '[[axes]]\npath = "towline.mass_per_length"\nvalues = [-225.0]\n', "axes[0].values[0]"),
    ("non-positive random range", '[[axes]]\nsample = "sobol"\nn = 8\nranges = [{path = "tug.length", start = -5.0, '
     "stop = 40.0}]\n", "axes[0].ranges[0]"),
    ("empty values", '[[axes]]\npath = "autopilot.G1"\nvalues = []\n', "axes[0].values"),
    ("empty range", '[[axes]]\npath = "autopilot.G1"\nrange = {start = 1, stop = 2, num = 0}\n', "axes[0].range.num"),
    ("empty random design", '[[axes]]\nsample = "lhs"\nn = 0\n'
     'ranges = [{path = "autopilot.G1", start = 1, stop = 2}]\n', "axes[0].n"),
    ("zip of unequal lengths", '[[axes]]\nzip = [{path = "autopilot.G1", values = [1.0, 2.0]}, '
     '{path = "autopilot.G2_s", values = [2.0]}]\n', "axes[0].zip"),
    ("bad combination", '[[axes]]\npath = "simulation.t_end_s"\nvalues = [10.0, 40.0]\n[[axes]]\n'
     'path = "metrics.window_start_s"\nvalues = [5.0, 20.0]\n', "axes (case 1"),
    ("design too large for the memory", "[base]\nsimulation.save_dt_s = 0.01\n"
     '[[axes]]\npath = "autopilot.G1"\nrange = {start = 1, stop = 10, num = 1000}\n'
     "[run]\nchunk_size = 1000\nmemory_limit_gb = 2\n", "run.chunk_size"),
    ("too many cases for the memory", '[[axes]]\nsample = "sobol"\nn = 100000000\n'
     'ranges = [{path = "autopilot.G1", start = 1, stop = 2}]\n[run]\nmemory_limit_gb = 4\n', "axes[0].n"),
    # physical ranges (issue 16: values no ship has)
    ("tow point off the barge", '[[axes]]\npath = "tow_points.barge_over_L2"\nvalues = [0.5, 500.0]\n',
     "axes[0].values[1]"),
    ("negative autopilot gain", '[[axes]]\npath = "autopilot.G1"\nvalues = [-500.0]\n', "axes[0].values[0]"),
    ("rpm no engine has", '[[axes]]\npath = "propeller.rpm"\nvalues = [300.0, 30000.0]\n', "axes[0].values[1]"),
    ("blade tip faster than 80 m/s", '[[axes]]\npath = "propeller.rpm"\nvalues = [900.0]\n', "axes[0].values[0]"),
    # the work limit of one run, before anything is compiled (10^5 nodes x 100,000 steps)
    ("too much work for one run", "[base]\ntowline.nodes = 100000\n" + OK_AXIS, "run.work_limit"),
    ("work limit not positive", OK_AXIS + "[run]\nwork_limit = -1\n", "run.work_limit"),
    ("repeated value", '[[axes]]\npath = "autopilot.G1"\nvalues = [1.0, 1]\n', "axes[0].values[1]"),
    ("path set by two axes", OK_AXIS + OK_AXIS, "axes[1].path"),
    ("unknown analysis", OK_AXIS + '[analysis]\nkind = "stabilty"\n', "analysis.kind"),
    ("time series not a multiple of save_dt", OK_AXIS + "[output]\ntimeseries = {every_s = 2.5}\n",
     "output.timeseries.every_s"),
    ("missing base file", 'base = "no_such_scenario.toml"\n' + OK_AXIS, "base"),
    ("not TOML", "[[axes]\npath = 1\n", "<file>"),
]  # fmt: skip


@pytest.mark.parametrize(("what", "text", "path"), INVALID, ids=[w for w, _, _ in INVALID])
def test_invalid_sweep_file_is_rejected_with_its_path(what: str, text: str, path: str, tmp_path: Path, capsys) -> None:
    sweep = write_sweep(tmp_path, text)
    out = tmp_path / "results"
    with pytest.raises(SweepError) as info:
        parse(text, source=str(sweep), base_dir=tmp_path)
    assert any(p.startswith(path) for p, _ in info.value.errors), info.value.errors
    rc = cli.main(["sweep", str(sweep), "-o", str(out)])
    assert rc == cli.EXIT_USAGE
    assert path in capsys.readouterr().err
    assert not out.exists()


def test_integer_paths_refuse_non_integral_values_instead_of_truncating() -> None:
    text = ('[[axes]]\npath = "towline.nodes"\nvalues = [8.9, 10.0]\n'
            '[[axes]]\npath = "simulation.max_steps"\nvalues = [50.5, 99.9]\n')  # fmt: skip
    with pytest.raises(SweepError) as info:
        parse(text)
    paths = [p for p, _ in info.value.errors]
    assert paths == ["axes[0].values[0]", "axes[1].values[0]", "axes[1].values[1]"], info.value.errors
    assert "8.9" in info.value.errors[0][1]
    spec = parse('[[axes]]\npath = "towline.nodes"\nvalues = [8.0, 10]\n')  # integral floats are integers
    assert [c["towline"]["nodes"] for c in spec.case_configs] == [8, 10]


def test_every_error_is_reported_at_once(tmp_path: Path) -> None:
    text = (
        "colour = 1\n[base]\ntowline.nodes = 0\n"
        '[[axes]]\npath = "autopilot.G1"\nvalues = [1.0, inf]\n'
        '[[axes]]\npath = "towline.length_over_L2"\nvalues = []\n'
        "[run]\nchunk_size = 0\n"
    )
    with pytest.raises(SweepError) as info:
        parse(text)
    paths = [p for p, _ in info.value.errors]
    for expected in ("colour", "base.towline.nodes", "axes[0].values[1]", "axes[1].values", "run.chunk_size"):
        assert expected in paths, paths
    with pytest.raises(SweepError) as info:
        parse(OK_AXIS, chunk_size=0)
    assert [p for p, _ in info.value.errors] == ["--chunk-size"]


# ---------------------------------------------------------------------------------------------
# designs (no simulation)
# ---------------------------------------------------------------------------------------------


def test_designs_ranges_zips_random_and_seeds() -> None:
    spec = parse(
        """
seeds = {count = 2}
[[axes]]
path = "towline.length_over_L2"
range = {start = 1.0, stop = 3.0, num = 5}
[[axes]]
path = "autopilot.G1"
logrange = {start = 1.0, stop = 100.0, num = 3}
[[axes]]
zip = [{path = "barge.preset", values = ["2B", "2Bs"]}, {path = "tow_points.barge_over_L2", values = [0.5, 0.25]}]
"""
    )
    assert spec.n_cases == 5 * 3 * 2 * 2
    table = build_table(spec)
    df = table.frame
    assert sorted(df["towline_length_over_L2"].unique()) == [1.0, 1.5, 2.0, 2.5, 3.0]
    np.testing.assert_allclose(sorted(df["autopilot_G1"].unique()), [1.0, 10.0, 100.0], rtol=1e-12)
    zipped = set(zip(df["barge_preset"], df["tow_points_barge_over_L2"], strict=True))
    assert zipped == {("2B", 0.5), ("2Bs", 0.25)}
    assert df["seed"].tolist()[:4] == [0, 1, 0, 1] and df["case_id"].is_unique
    # the last factor varies fastest, seeds innermost
    assert df["barge_preset"].tolist()[:4] == ["2B", "2B", "2Bs", "2Bs"]

    sobol = """
[[axes]]
sample = "SAMPLER"
n = 64
seed = 7
ranges = [{path = "towline.length_over_L2", start = 1.0, stop = 3.0},
          {path = "autopilot.G1", start = 1.0, stop = 10.0, scale = "log"},
          {path = "towline.nodes", start = 6, stop = 8}]
"""
    for sampler in ("sobol", "lhs"):
        a = build_table(parse(sobol.replace("SAMPLER", sampler))).frame
        b = build_table(parse(sobol.replace("SAMPLER", sampler))).frame
        assert a["case_id"].tolist() == b["case_id"].tolist()  # reproducible from its seed
        assert a["towline_length_over_L2"].between(1.0, 3.0).all() and a["autopilot_G1"].between(1.0, 10.0).all()
        assert a["towline_nodes"].map(type).eq(int).all() and a["towline_nodes"].between(6, 8).all()
        assert len(a) == 64
    lhs = build_table(parse(sobol.replace("SAMPLER", "lhs"))).frame
    # Latin hypercube: one point in each of the 64 strata of every (linear) range
    strata = np.floor((lhs["towline_length_over_L2"] - 1.0) / 2.0 * 64).astype(int)
    assert sorted(strata) == list(range(64))
    other_seed = build_table(parse(sobol.replace("SAMPLER", "sobol").replace("seed = 7", "seed = 8"))).frame
    first_seed = build_table(parse(sobol.replace("SAMPLER", "sobol"))).frame
    assert other_seed["case_id"].tolist() != first_seed["case_id"].tolist()

    # table form of [axes]
    t = parse('[axes]\n"towline.length_over_L2" = [1.0, 2.0]\n"autopilot.G1" = {start = 1, stop = 4, num = 2}\n')
    assert t.n_cases == 4 and t.axis_paths == ("towline.length_over_L2", "autopilot.G1")


def test_ids_are_stable_and_groups_follow_structure() -> None:
    a = parse('[[axes]]\npath = "towline.length_over_L2"\nvalues = [2, 3.0]\n')
    b = parse('[base]\ntowline.length_over_L2 = 2.0\n[[axes]]\npath = "autopilot.engaged"\nvalues = [true]\n')
    # integer 2 and float 2.0 are the same input, and the default scenario has the autopilot
    # engaged: the same resolved scenario, the same id
    assert build_table(a).frame["case_id"][0] == build_table(b).frame["case_id"][0]
    grouped = parse('[[axes]]\npath = "towline.nodes"\nvalues = [6, 8]\n[[axes]]\npath = "autopilot.G1"\n'
                    "values = [1.0, 2.0, 3.0]\n[run]\nchunk_size = 2\n")  # fmt: skip
    table = build_table(grouped)
    assert len(table.groups) == 2 and {g["towline_nodes"] for g in table.groups.values()} == {6, 8}
    chunks = plan_chunks(table, grouped.chunk_size)
    # per group: 3 cases in chunks of 2 (the last padded to the group's shape 2)
    assert [(len(c.case_indices), c.shape) for c in chunks] == [(2, 2), (1, 2), (2, 2), (1, 2)]
    for c in chunks:
        assert len({table.frame["group"][i] for i in c.case_indices}) == 1




# ---------------------------------------------------------------------------------------------
# every shipped sweep file
# ---------------------------------------------------------------------------------------------

SHIPPED = sorted((REPO / "sweeps").glob("*.toml"))


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_shipped_sweep_file_groups_cases_that_share_a_program(path):
    """Each file in sweeps/ parses, and within each of its groups the first and the last case
    build to the same run options and the same parameter structure (one compiled program per
    group; a per-case fixed step that varies inside a group, as seed 001's line length once made
    it, stops the engine at its first chunk)."""
    import jax

    from towjax.core import registry
    from towjax.sweep import load

    spec = load(path)
    table = build_table(spec)
    entry = registry.get(spec.system)
    frame = table.frame
    for group in table.groups:
        rows = np.flatnonzero(frame["group"].to_numpy() == group)
        first, last = (table.configs[i] for i in (rows[0], rows[-1]))
        if spec.analysis == "stability":  # parameters only
            a, b = entry.configuration.build_parameters(first), entry.configuration.build_parameters(last)
            assert jax.tree.structure(a) == jax.tree.structure(b), group
            continue
        ca, cb = entry.configuration.build_case(first, 0), entry.configuration.build_case(last, 0)
        assert ca.options == cb.options, group
        assert jax.tree.structure(ca.system) == jax.tree.structure(cb.system), group


@pytest.mark.parametrize(
    ("seeds", "path"),
    [("[2, 1180591620717411303424]", "seeds[1]"), ("[-1]", "seeds[0]"), ("{count = 3, start = 9223372036854775806}",
                                                                        "seeds.count")],
)  # fmt: skip
def test_seeds_outside_the_case_tables_range_are_refused_naming_them(seeds, path):
    """A seed at or above 2^63 (the case table's int64; 2^70 was a traceback) or below 0, or a
    count that runs past 2^63 - 1: a SweepError at the seed's path, before anything is built."""
    import oscillator_system  # noqa: F401  (registers the test system)

    text = f'system = "test_oscillator"\nseeds = {seeds}\n[[axes]]\npath = "oscillator.zeta"\nvalues = [0.1]\n'
    with pytest.raises(SweepError) as info:
        parse(text, source="seeds.toml")
    assert path in [p for p, _ in info.value.errors], info.value.errors


def test_an_axis_with_a_non_finite_value_still_reports_its_other_values_errors():
    """``values = [2.0, nan, -1.0]``: the nan (never a value) and the -1.0 (below the key's bound)
    in one report; the -1.0 was hidden while the axis was dropped for its nan (issue 30)."""
    text = 'system = "towfish_two_stage"\n[[axes]]\npath = "tow.speed_mps"\nvalues = [2.0, nan, -1.0]\n'
    with pytest.raises(SweepError) as info:
        parse(text, source="nan.toml")
    assert [p for p, _ in info.value.errors] == ["axes[0].values[1]", "axes[0].values[2]"], info.value.errors


ZIPPED_LEGS = """system = "towed_barge_waves"
[[axes]]
zip = [
  { path = "bridle.leg_length_port_m", values = [PORT] },
  { path = "bridle.leg_length_starboard_m", values = [STARBOARD] },
]
"""


def test_a_zip_is_checked_point_by_point_with_its_members_together():
    """Both bridle legs zipped (a rule ties them: both or neither): each point is checked with both
    legs set, so a valid pair is accepted (it was refused, each leg checked alone on a base with
    no legs: "give both leg lengths or neither", issue 25), and a point that breaks the rule or
    cannot reach an apex is named with all its members' values."""
    spec = parse(ZIPPED_LEGS.replace("PORT", "1.0, 1.5").replace("STARBOARD", "1.0, 1.5"), source="legs.toml")
    assert spec.n_cases == 2
    with pytest.raises(SweepError) as info:
        parse(ZIPPED_LEGS.replace("PORT", "1.0, 0.0, 0.01").replace("STARBOARD", "1.0, 1.5, 0.01"), source="legs.toml")
    where = [p for p, _ in info.value.errors]
    assert where[0] == ("axes[0] (point 1: bridle.leg_length_port_m = 0.0, bridle.leg_length_starboard_m = 1.5)")
    assert "give both leg lengths or neither" in info.value.errors[0][1]
    assert all(w.startswith("axes[0] (point 2:") for w in where[1:]) and len(where) == 3, info.value.errors
    assert "cannot reach an apex" in info.value.errors[1][1]
