"""Property-based fuzzing of sweep files and of results folders (issue 30; Hypothesis).

Sweep files: for each system in the registry (nothing here names one), a small valid sweep file
is drawn from the system's own defaults (one or two axes, each on a key of
``SystemEntry.configuration.defaults`` with its default value, as a list, a one-value range, a
zipped group or the ``[axes]`` table form; seeds; the analysis kinds the system declares:
``simulate``, ``tune`` where ``SystemEntry.tune``, ``stability`` where it may have one), then one
to three of its fields are mutated (unknown keys, wrong types, NaN and inf, negative and huge
seeds, empty axes and ranges, unknown paths, unknown analyses and settings, a bad base, ...).
Through ``towjax sweep`` (``towjax.cli.main``) every file is refused with exit 2 and no
traceback: an invalid one naming each field that got a never-valid value, a valid one by the
work limit (``[run] work_limit = 1`` element-step, so nothing compiles) or, for a linear
analysis, because the results folder it names holds another sweep's results. That folder (a
real results folder) stays byte-identical.

Results folders: a tiny sweep of the test oscillator is run once; each example damages a copy
(truncations, bit flips, deletions and swaps of parquet parts and completion markers, markers
rewritten with JSON of the wrong shape), then ``towjax verify`` must exit 3 naming every damaged
chunk, and ``towjax sweep ... --resume`` must give the clean dataset bitwise (the same program)
or refuse clearly (exit 2); never a traceback.

The default run has a small budget (derandomised: the same examples each run); ``-m slow`` a
large one. Shrunk failures the harness found stay below as fixed examples.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import json
import math
import shutil
from pathlib import Path
from typing import Any

import oscillator_system  # noqa: F401  (registers the test system: the harness fuzzes it too)
import pytest
from conftest import assert_frames_equal, toml_key, toml_value

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from towjax import cli  # noqa: E402
from towjax.core import registry  # noqa: E402
from towjax.sweep import read_cases, read_timeseries  # noqa: E402

SYSTEMS = registry.names()
MAX_SEED = 2**63 - 1
ZZ = "no_such_key_zz"

# ---------------------------------------------------------------------------------------------
# writing a sweep document (a dict) as TOML: every table inline, so the keys stay top-level
# ---------------------------------------------------------------------------------------------


def toml_text(doc: dict[str, Any]) -> str:
    return "".join(f"{toml_key(k)} = {toml_value(v)}\n" for k, v in doc.items())


# ---------------------------------------------------------------------------------------------
# valid sweep files from a system's defaults
# ---------------------------------------------------------------------------------------------


@functools.cache
def _leaves(system: str) -> tuple[tuple[str, Any], ...]:
    """(path, default) of every scalar key of the system's defaults (the axes a file may take)."""
    defaults = registry.get(system).configuration.defaults
    return tuple(
        (f"{s}.{k}", v)
        for s, t in sorted(defaults.items())
        if isinstance(t, dict)
        for k, v in sorted(t.items())
        if isinstance(v, int | float | str | bool)
    )


def _kinds(system: str) -> list[str]:
    entry = registry.get(system)
    return ["simulate"] + (["tune"] if entry.tune is not None else []) + (
        ["stability"] if entry.stability is not None else [])  # fmt: skip


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


@st.composite
def valid_sweeps(draw: Any, system: str) -> dict[str, Any]:
    """A small valid sweep file of ``system`` (a dict): 1-2 axes at default values, seeds, an
    analysis kind the system declares, the work limit at 1 element-step."""
    leaves = _leaves(system)
    picks = draw(st.lists(st.sampled_from(range(len(leaves))), min_size=1, max_size=2, unique=True))
    axes = [leaves[i] for i in picks]
    shape = draw(st.sampled_from(["list", "range", "table", "zip"]))
    if shape == "zip" and len(axes) == 2:
        design: Any = [{"zip": [{"path": p, "values": [v]} for p, v in axes]}]
    elif shape == "table":
        design = {p: [v] for p, v in axes}
    else:
        design = [{"path": p, "range": {"start": v, "stop": v, "num": 1}} if shape == "range" and _is_number(v)
                  else {"path": p, "values": [v]} for p, v in axes]  # fmt: skip
    doc: dict[str, Any] = {"name": "fuzz", "system": system, "axes": design}
    seeds = draw(st.sampled_from(["none", "list", "count"]))
    if seeds == "list":
        doc["seeds"] = draw(st.lists(st.integers(0, MAX_SEED), min_size=1, max_size=2, unique=True))
    elif seeds == "count":
        doc["seeds"] = {"count": draw(st.integers(1, 2)), "start": draw(st.integers(0, 1000))}
    kind = draw(st.sampled_from(_kinds(system)))
    if kind != "simulate":
        doc["analysis"] = {"kind": kind}
    if kind == "tune" and draw(st.booleans()):
        doc["analysis"].update(max_iterations=2, mode=draw(st.sampled_from(["per_case", "robust"])))
    if kind == "simulate" and draw(st.booleans()):
        channel = sorted(registry.get(system).system_type.channels)[0]
        doc["output"] = {"timeseries": draw(st.sampled_from([True, {"channels": [channel]}]))}
    doc["run"] = {"work_limit": 1, "chunk_size": draw(st.integers(1, 4))}
    return doc


# ---------------------------------------------------------------------------------------------
# mutations: each slot changes one field; returns the paths that must be named (None: the
# mutated file may be valid)
# ---------------------------------------------------------------------------------------------

NAN, INF = math.nan, math.inf


def _first_axis(doc: dict[str, Any]) -> dict[str, Any]:
    """The first [[axes]] entry, the design made a plain list of single axes first."""
    design = doc["axes"]
    if isinstance(design, dict):
        design = [{"path": p, "values": v} for p, v in design.items()]
    elif "zip" in design[0]:
        design = design[0]["zip"]
    doc["axes"] = design
    return design[0]


def _m_top(draw: Any, doc: dict[str, Any], system: str) -> set[str] | None:
    which = draw(st.sampled_from(["unknown", "name", "description", "system"]))
    if which == "unknown":
        doc[ZZ] = 1
        return {ZZ}
    doc[which] = {"name": 3, "description": [1], "system": "no_such_system_zz"}[which]
    return {which}


def _m_seeds(draw: Any, doc: dict[str, Any], system: str) -> set[str] | None:
    value, must = draw(st.sampled_from([
        ([-1], "seeds[0]"), ([2**63], "seeds[0]"), ([2**70], "seeds[0]"), ([1.5], "seeds[0]"), ([NAN], "seeds[0]"),
        ([True], "seeds[0]"), (["a"], "seeds[0]"), ([], "seeds"), ("x", "seeds"), ([0, 0], "seeds[1]"),
        ({"count": 0}, "seeds.count"), ({"count": 1.5}, "seeds.count"), ({"count": 2, "start": -1}, "seeds.start"),
        ({"count": 1, "start": 2**63}, "seeds.start"), ({"count": 2, "start": MAX_SEED}, "seeds.count"),
        ({"count": 2**62}, "seeds.count"), ({"count": 1, ZZ: 1}, f"seeds.{ZZ}"),
    ]))  # fmt: skip
    doc["seeds"] = value
    return {must}


def _m_axis_values(draw: Any, doc: dict[str, Any], system: str) -> set[str] | None:
    axis = _first_axis(doc)
    axis.pop("range", None)
    value, never = draw(st.sampled_from([
        ([], True), ([NAN], True), ([INF], True), ([-INF], True), ([{"x": 1}], True), ([[1.0, 2.0]], True),
        ("abc", True), ([0], False), ([-1], False), ([1e300], False), ([-1e300], False), (["no-such-choice-zz"], None),
        ("drawn", False),
    ]))  # fmt: skip
    if value == "drawn":  # any finite number: refused naming the value, or accepted and built (no traceback)
        value = [draw(st.one_of(st.floats(allow_nan=False, allow_infinity=False), st.integers(-(10**6), 2**40)))]
    axis["values"] = value
    if never is None:  # a word: never valid for a number or a bool, for a key of choices an unknown one
        return {"axes[0].values[0]"}
    return ({"axes[0].values"} if isinstance(value, str) or not value else {"axes[0].values[0]"}) if never else None


def _m_axis_shape(draw: Any, doc: dict[str, Any], system: str) -> set[str] | None:
    axis = _first_axis(doc)
    path = axis["path"]
    section = path.split(".")[0]
    which = draw(st.sampled_from([
        "path_section", "path_key", "path_nodot", "path_number", "path_missing", "both", "unknown_key",
        "range_nan", "range_num0", "range_num_float", "range_missing", "range_repeat", "range_huge", "logrange_neg",
        "axes_number", "axes_entry", "duplicate", "zip_lengths", "sample_kind", "sample_n", "sample_seed",
        "sample_ranges",
    ]))  # fmt: skip
    values = axis.get("values", [0.0])
    if which.startswith("path_"):
        axis["path"] = {"path_section": "no_such_section_zz.key", "path_key": f"{section}.{ZZ}",
                        "path_nodot": "nodot", "path_number": 1, "path_missing": None}[which]  # fmt: skip
        if axis["path"] is None:
            del axis["path"]
        return {"axes[0].path"}
    if which == "both":
        axis["range"] = {"start": 1.0, "stop": 2.0, "num": 2}
        axis["values"] = values
        return {"axes[0]"}
    if which == "unknown_key":
        axis[ZZ] = 1
        return {f"axes[0].{ZZ}"}
    if which.startswith(("range_", "logrange_")):
        axis.pop("values", None)
        kind = "logrange" if which.startswith("log") else "range"
        spec, must = {
            "range_nan": ({"start": NAN, "stop": 1.0, "num": 2}, "axes[0].range.start"),
            "range_num0": ({"start": 1.0, "stop": 2.0, "num": 0}, "axes[0].range.num"),
            "range_num_float": ({"start": 1.0, "stop": 2.0, "num": 1.5}, "axes[0].range.num"),
            "range_missing": ({"start": 1.0, "num": 2}, "axes[0].range.stop"),
            "range_repeat": ({"start": 1.0, "stop": 1.0, "num": 3}, "axes[0]"),
            "range_huge": ({"start": 1.0, "stop": 2.0, "num": 2**62}, "axes[0].range.num"),
            "logrange_neg": ({"start": -1.0, "stop": 2.0, "num": 2}, "axes[0].logrange.start"),
        }[which]
        axis.pop("range", None)
        axis[kind] = spec
        return {must}
    if which == "axes_number":
        doc["axes"] = 3
        return {"axes"}
    if which == "axes_entry":
        doc["axes"] = [3]
        return {"axes[0]"}
    if which == "duplicate":
        doc["axes"] = [axis, dict(axis)]
        return {"axes[1].path"}
    if which == "zip_lengths":
        other = next((p for p, _ in _leaves(system) if p != path), None)
        if other is None:
            return None
        doc["axes"] = [{"zip": [{"path": path, "values": values}, {"path": other, "values": [1.0, 2.0, 3.0]}]}]
        return {"axes[0].zip"}
    sample = {"sample": "sobol", "n": 2, "seed": 0, "ranges": [{"path": path, "start": 1.0, "stop": 2.0}]}
    key, value = {"sample_kind": ("sample", "bogus_zz"), "sample_n": ("n", 0), "sample_seed": ("seed", -1),
                  "sample_ranges": ("ranges", [])}[which]  # fmt: skip
    sample[key] = value
    doc["axes"] = [sample]
    return {f"axes[0].{key}"}


def _m_analysis(draw: Any, doc: dict[str, Any], system: str) -> set[str] | None:
    entry = registry.get(system)
    options: list[tuple[Any, str | None]] = [
        ({"kind": "no_such_analysis_zz"}, "analysis.kind"), (3, "analysis"), ({"kind": 1}, "analysis.kind"),
        ({"kind": "simulate", ZZ: 1}, f"analysis.{ZZ}"), ({"kind": "stability"}, None),
    ]  # fmt: skip
    if entry.tune is None:
        options.append(({"kind": "tune"}, "analysis.kind"))
    else:
        options += [({"kind": "tune", "learning_rate": NAN}, "analysis.learning_rate"),
                    ({"kind": "tune", "learning_rate": -1.0}, "analysis.learning_rate"),
                    ({"kind": "tune", "max_iterations": 1.5}, "analysis.max_iterations"),
                    ({"kind": "tune", "patience": 0}, "analysis.patience"),
                    ({"kind": "tune", "mode": "bogus_zz"}, "analysis.mode"),
                    ({"kind": "tune", "bounds": 3}, "analysis.bounds"),
                    ({"kind": "tune", "parameters": {}}, "analysis.parameters"),
                    ({"kind": "tune", "parameters": {"no.such.leaf": {"min": 0.0, "max": 1.0}}}, "analysis.parameters"),
                    ({"kind": "tune", ZZ: 1}, f"analysis.{ZZ}")]  # fmt: skip
    if entry.stability is not None:
        options.append(({"kind": "stability", ZZ: 1}, f"analysis.{ZZ}"))
    value, must = draw(st.sampled_from(options))
    doc["analysis"] = value
    return {must} if must else None


def _m_run(draw: Any, doc: dict[str, Any], system: str) -> set[str] | None:
    value, must = draw(st.sampled_from([
        ({"chunk_size": 0}, "run.chunk_size"), ({"chunk_size": 1.5}, "run.chunk_size"),
        ({"chunk_size": "x"}, "run.chunk_size"), ({"memory_limit_gb": NAN}, "run.memory_limit_gb"),
        ({"memory_limit_gb": -1.0}, "run.memory_limit_gb"), ({"work_limit": NAN}, "run.work_limit"),
        ({"work_limit": -1}, "run.work_limit"), ({"work_limit": 0}, "run.work_limit"),
        ({"work_limit": "x"}, "run.work_limit"), ({"work_limit": INF}, "run.work_limit"), (3, "run"),
        ({ZZ: 1}, f"run.{ZZ}"),
    ]))  # fmt: skip
    doc["run"] = value
    return {must}


def _m_output(draw: Any, doc: dict[str, Any], system: str) -> set[str] | None:
    value, must = draw(st.sampled_from([
        ({"timeseries": "x"}, "output.timeseries"), ({"timeseries": {"every_s": -1.0}}, "output.timeseries.every_s"),
        ({"timeseries": {"every_s": NAN}}, "output.timeseries.every_s"),
        ({"timeseries": {"channels": ["no_such_channel_zz"]}}, "output.timeseries.channels[0]"),
        ({"timeseries": {"channels": []}}, "output.timeseries.channels"),
        ({"timeseries": {ZZ: 1}}, f"output.timeseries.{ZZ}"), ({ZZ: 1}, f"output.{ZZ}"), (3, "output"),
    ]))  # fmt: skip
    doc["output"] = value
    return {must}


def _m_base(draw: Any, doc: dict[str, Any], system: str) -> set[str] | None:
    axes = set(_axis_paths(doc))
    free = [p for p, _ in _leaves(system) if p not in axes]
    which = draw(st.sampled_from(["number", "file", "section", "nan"] if free else ["number", "file", "section"]))
    if which == "nan":
        path = draw(st.sampled_from(free))
        section, key = path.split(".")
        doc["base"] = {section: {key: draw(st.sampled_from([NAN, INF, {"x": 1}]))}}
        return {f"base.{path}"}
    doc["base"] = {"number": 3, "file": "no_such_file_zz.toml", "section": {"no_such_section_zz": {"a": 1}}}[which]
    return {"base.no_such_section_zz" if which == "section" else "base"}


def _axis_paths(doc: dict[str, Any]) -> list[str]:
    design = doc.get("axes")
    if isinstance(design, dict):
        return list(design)
    out = []
    for a in design if isinstance(design, list) else []:
        for m in a.get("zip", [a]) if isinstance(a, dict) else []:
            if isinstance(m, dict) and isinstance(m.get("path"), str):
                out.append(m["path"])
    return out


MUTATIONS = {"top": _m_top, "seeds": _m_seeds, "axis_values": _m_axis_values, "axis_shape": _m_axis_shape,
             "analysis": _m_analysis, "run": _m_run, "output": _m_output, "base": _m_base}  # fmt: skip


@st.composite
def mutated_sweeps(draw: Any, system: str) -> tuple[dict[str, Any], set[str] | None]:
    """(sweep document, paths that must be named; None where the file may be valid)."""
    doc = draw(valid_sweeps(system))
    slots = draw(st.lists(st.sampled_from(sorted(MUTATIONS)), min_size=0, max_size=3, unique=True))
    if "axis_shape" in slots:  # it may replace the design as a whole: not with the values' mutation
        slots = [s for s in slots if s != "axis_values"]
    must: set[str] | None = set()
    for slot in sorted(slots):  # the base's after the axes' (it avoids the axes' paths)
        got = MUTATIONS[slot](draw, doc, system)
        must = None if got is None or must is None else must | got
    if "top" in slots and doc.get("system") == "no_such_system_zz":
        must = {"system"} if must is not None else None  # the rest is read against no system
    return doc, must


# ---------------------------------------------------------------------------------------------
# the check through the command line
# ---------------------------------------------------------------------------------------------


def folder_digest(root: Path) -> dict[str, str]:
    """Relative path -> SHA-256 of every file under ``root`` (hidden ones included) and '<dir>' of
    every folder: what a refused run must leave as it was."""
    out = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        out[rel] = "<dir>" if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``towjax.cli.main(argv)``: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = cli.main(argv)
    return rc, out.getvalue(), err.getvalue()


def check_sweep_file(doc: dict[str, Any], must: set[str] | None, folder: Path, work: Path) -> None:
    """``towjax sweep FILE -o FOLDER`` (a results folder of another sweep), and ``towjax tune``
    for a tune analysis: exit 2, no traceback, every path of ``must`` named, the folder
    byte-identical; a valid file is refused by the work limit or by the folder."""
    analysis = doc.get("analysis")
    tune = isinstance(analysis, dict) and analysis.get("kind") == "tune"
    for command in ("sweep", "tune") if tune else ("sweep",):
        _check_command(command, doc, must, folder, work)


def _check_command(command: str, doc: dict[str, Any], must: set[str] | None, folder: Path, work: Path) -> None:
    sweep = work / "fuzz.toml"
    sweep.write_text(toml_text(doc), encoding="utf-8")
    before = folder_digest(folder)
    rc, out, err = run_cli([command, str(sweep), "-o", str(folder), "--quiet"])
    text = out + err
    assert "Traceback" not in text, text
    assert rc == cli.EXIT_USAGE, (rc, text, toml_text(doc))
    if must:
        missing = sorted(m for m in must if m not in err)
        assert not missing, f"{missing} not named in:\n{err}\nfor:\n{toml_text(doc)}"
    if must == set():  # valid: refused for the work limit or for the folder only
        assert "run.work_limit" in err or "different sweep file" in err, (err, toml_text(doc))
        assert "invalid" not in err or all(
            line.startswith("  run.work_limit") for line in err.splitlines()[1:] if line.startswith("  ")
        ), err
    assert folder_digest(folder) == before, f"the refused run changed {folder} for:\n{toml_text(doc)}"


# ---------------------------------------------------------------------------------------------
# the tiny results folder
# ---------------------------------------------------------------------------------------------

TINY_OSC = """
name = "tiny-oscillator"
system = "test_oscillator"
[base]
simulation = { solver = "tsit5", adaptive = true, rtol = 1e-8, atol = 1e-8, t_end_s = 5.0 }

[[axes]]
path = "oscillator.zeta"
values = [0.05, 0.2]

[[axes]]
path = "controller.gain_per_s2"
values = [0.0, 1.0]

[output]
timeseries = { every_s = 1.0 }

[run]
chunk_size = 2
"""


@pytest.fixture(scope="module")
def tiny_results(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(sweep file, results folder) of TINY_OSC run through ``towjax sweep`` (a valid file: exit 0)."""
    root = tmp_path_factory.mktemp("tiny_osc")
    sweep = root / "tiny.toml"
    sweep.write_text(TINY_OSC, encoding="utf-8")
    rc, out, err = run_cli(["sweep", str(sweep), "-o", str(root / "clean"), "--quiet"])
    assert rc == cli.EXIT_OK, out + err
    assert run_cli(["verify", str(root / "clean")])[0] == cli.EXIT_OK
    return sweep, root / "clean"


def _fuzz_sweeps(system: str, examples: int, folder: Path, work: Path) -> None:
    @settings(max_examples=examples, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])  # fmt: skip
    @given(mutated_sweeps(system))
    def run(case: tuple[dict[str, Any], set[str] | None]) -> None:
        check_sweep_file(*case, folder, work)

    run()


@pytest.mark.parametrize("system", SYSTEMS)
def test_mutated_sweep_files_are_refused_naming_the_fields(system, tiny_results, tmp_path):
    """A small budget per system through ``towjax sweep`` into another sweep's results folder."""
    folder = tmp_path / "results"
    shutil.copytree(tiny_results[1], folder)
    _fuzz_sweeps(system, 12, folder, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("system", SYSTEMS)
def test_mutated_sweep_files_large_budget(system, tiny_results, tmp_path):
    folder = tmp_path / "results"
    shutil.copytree(tiny_results[1], folder)
    _fuzz_sweeps(system, 300, folder, tmp_path)


# ---------------------------------------------------------------------------------------------
# damaging the results folder
# ---------------------------------------------------------------------------------------------

PARTS = ("cases/part-00000.parquet", "cases/part-00001.parquet", "timeseries/part-00000.parquet",
         "timeseries/part-00001.parquet", "_chunks/part-00000.json", "_chunks/part-00001.json")  # fmt: skip
# markers rewritten as JSON of the wrong shape
BAD_MARKERS = ("[]", "1", "null", '"x"', "{}", '{"case_ids": 1}', '{"bytes": 3}', '{"bytes": {"cases": "x"}}',
               '{"sha256": []}', '{"bytes": [], "sha256": 1}')  # fmt: skip


@st.composite
def damages(draw: Any) -> list[tuple[Any, ...]]:
    """1-3 operations on the parts and markers: truncate, flip a bit, delete, swap, rewrite."""
    ops = []
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["truncate", "flip", "delete", "swap", "rewrite"]))
        target = draw(st.sampled_from(PARTS))
        if op == "truncate":
            ops.append((op, target, draw(st.floats(0.0, 0.999))))
        elif op == "flip":
            ops.append((op, target, draw(st.floats(0.0, 0.999)), draw(st.integers(0, 7))))
        elif op == "swap":
            ops.append((op, target, target.replace("00000", "#").replace("00001", "00000").replace("#", "00001")))
        elif op == "rewrite":
            ops.append((op, target.replace("cases/", "_chunks/").replace("timeseries/", "_chunks/").replace(
                ".parquet", ".json"), draw(st.sampled_from(BAD_MARKERS))))  # fmt: skip
        else:
            ops.append((op, target))
    return ops


def apply_damage(root: Path, ops: list[tuple[Any, ...]]) -> None:
    for op, target, *args in ops:
        path = root / target
        if not path.exists():
            continue
        if op == "truncate":
            data = path.read_bytes()
            path.write_bytes(data[: int(args[0] * len(data))])
        elif op == "flip":
            data = bytearray(path.read_bytes())
            if data:
                data[int(args[0] * len(data))] ^= 1 << args[1]
                path.write_bytes(bytes(data))
        elif op == "delete":
            path.unlink()
        elif op == "swap":
            other = root / args[0]
            if other.exists():
                a, b = path.read_bytes(), other.read_bytes()
                path.write_bytes(b)
                other.write_bytes(a)
        elif op == "rewrite":
            path.write_text(args[0], encoding="utf-8")


def _changed(clean: Path, now: Path) -> bool:
    """Whether a part or marker differs from the clean one: its bytes, for a marker its JSON (a
    marker that lost only its final newline says the same)."""
    if not now.exists():
        return True
    a, b = clean.read_bytes(), now.read_bytes()
    if a == b:
        return False
    if clean.suffix == ".json":
        try:
            return json.loads(a) != json.loads(b)
        except ValueError:
            return True
    return True


def check_damaged_folder(ops: list[tuple[Any, ...]], sweep: Path, clean: Path, copy: Path) -> None:
    if copy.exists():
        shutil.rmtree(copy)
    shutil.copytree(clean, copy)
    apply_damage(copy, ops)
    damaged = sorted({Path(p).stem for p in PARTS if _changed(clean / p, copy / p)})

    rc, out, err = run_cli(["verify", str(copy)])
    text = out + err
    assert "Traceback" not in text, text
    if not damaged:
        assert rc == cli.EXIT_OK, text
    else:
        assert rc == cli.EXIT_NOT_OK, (rc, text, ops)
        assert all(name in out for name in damaged), (damaged, out, ops)

    rc, out, err = run_cli(["sweep", str(sweep), "-o", str(copy), "--resume", "--quiet"])
    text = out + err
    assert "Traceback" not in text, text
    if rc == cli.EXIT_USAGE:  # a clear refusal
        assert err.strip(), text
        return
    assert rc == cli.EXIT_OK, (rc, text, ops)
    assert_frames_equal(read_cases(copy), read_cases(clean))  # the same program: bitwise
    assert_frames_equal(read_timeseries(copy), read_timeseries(clean))
    assert run_cli(["verify", str(copy)])[0] == cli.EXIT_OK


def _fuzz_folder(examples: int, sweep: Path, clean: Path, work: Path) -> None:
    @settings(max_examples=examples, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
    @given(damages())
    # found by the harness: a marker that is JSON but not an object (or its tables not tables)
    # ended towjax verify and --resume in a traceback (AttributeError, TypeError)
    @example([("rewrite", "_chunks/part-00000.json", "[]")])
    @example([("rewrite", "_chunks/part-00001.json", '{"bytes": 3}')])
    @example([("rewrite", "_chunks/part-00000.json", '{"bytes": [], "sha256": 1}')])
    @example([("truncate", "_chunks/part-00000.json", 0.998046875)])  # its final newline only: intact
    # a flip in a marker's backend ("in-probess") or timings: intact for verify (now the marker's checksum)
    @example([("flip", "_chunks/part-00000.json", 0.75, 0)])
    # two whole chunks swapped, parts and markers: intact for verify (now the marker's chunk number)
    @example([("swap", "cases/part-00000.parquet", "cases/part-00001.parquet"),
              ("swap", "timeseries/part-00000.parquet", "timeseries/part-00001.parquet"),
              ("swap", "_chunks/part-00000.json", "_chunks/part-00001.json")])  # fmt: skip
    def run(ops: list[tuple[Any, ...]]) -> None:
        check_damaged_folder(ops, sweep, clean, work / "copy")

    run()


def test_a_damaged_results_folder_is_named_by_verify_and_restored_by_resume(tiny_results, tmp_path):
    sweep, clean = tiny_results
    _fuzz_folder(20, sweep, clean, tmp_path)


@pytest.mark.slow
def test_a_damaged_results_folder_large_budget(tiny_results, tmp_path):
    sweep, clean = tiny_results
    _fuzz_folder(200, sweep, clean, tmp_path)


# ---------------------------------------------------------------------------------------------
# every problem at once (fixed regressions)
# ---------------------------------------------------------------------------------------------


def test_waves_missing_height_is_reported_with_the_sections_other_errors():
    from towjax.environment.config import check_waves

    assert check_waves({"components": -1}) == [
        ("waves.Hs_m", "missing: give Hs_m or sea_state"),
        ("waves.Tp_s", "missing: give Tp_s or sea_state"),
        ("waves.components", "must be an integer >= 1, got -1"),
    ]
    # an invalid sea_state is reported on its own, without the "missing" it would otherwise hide
    assert [p for p, _ in check_waves({"sea_state": "x", "Tp_s": 8.0})] == ["waves.sea_state"]
    # the band's default upper edge below a given lower one, beside the other errors
    assert [p for p, _ in check_waves({"Hs_m": 1.0, "Tp_s": 8.0, "omega_min_over_peak": 5.0, "components": 0})] == [
        "waves.components", "waves.omega_max_over_peak"]  # fmt: skip


def test_an_invalid_base_hides_no_axis_values_own_errors(tmp_path):
    """yoon_kim_2012: an invalid base (simulation.t_end_s) and an axis on the start distance with a
    value that is out of range (-3) and one that breaks the rule across keys (500 m, beyond the
    line's 115 m): all three in one refusal."""
    from towjax.sweep.spec import SweepError, parse

    text = toml_text({"system": "yoon_kim_2012", "base": {"simulation": {"t_end_s": -1.0}},
                      "axes": [{"path": "initial.tow_point_distance_m", "values": [10.0, -3.0, 500.0]}]})  # fmt: skip
    with pytest.raises(SweepError) as exc:
        parse(text)
    named = [p for p, _ in exc.value.errors]
    assert named == ["base.simulation.t_end_s", "axes[0].values[1]", "axes[0].values[2]"], exc.value.errors
    assert "towline.length_m" in exc.value.errors[2][1]


def test_the_sweep_files_system_is_read_before_an_invalid_base():
    """Found by the harness: ``base = 3`` beside ``system = "yoon_kim_2012"`` had the axes and the
    analysis checked against the default system (a spurious unknown-key error, and kind = "tune"
    accepted for a system without a tuning objective); an unknown system beside it went unnamed."""
    from towjax.sweep.spec import SweepError, parse

    axes = [{"path": "barge.resistance_coefficient", "values": [-0.047]}]
    doc = {"system": "yoon_kim_2012", "axes": axes, "analysis": {"kind": "tune"}, "base": 3}
    with pytest.raises(SweepError) as exc:
        parse(toml_text(doc))
    assert [p for p, _ in exc.value.errors] == ["base", "analysis.kind"], exc.value.errors
    with pytest.raises(SweepError) as exc:
        parse(toml_text({**doc, "system": "no_such_system_zz"}))
    assert [p for p, _ in exc.value.errors] == ["system", "base"], exc.value.errors


@pytest.mark.parametrize(
    ("system", "path", "value"),
    [
        # found by the harness (a number drawn for an axis): the towed barge's database is scaled by up
        # to lambda^5, zero at 1e-300 (ZeroDivisionError); 1e15 wave components (an integral float)
        # ended the towfish's checks in an allocation abort of XLA
        ("towed_barge_waves", "barge.scale", 1e-300),
        ("towfish_two_stage", "waves.components", 1e15),
        # yoon_kim_2012: 1e300 line elements overflowed the jitted build (OverflowError); a run of
        # 1e-300 s (a "whole multiple" of save_dt_s: zero samples) failed in its metrics (ValueError)
        ("yoon_kim_2012", "towline.elements", 1e300),
        ("yoon_kim_2012", "simulation.t_end_s", 1e-300),
    ],
)
def test_axis_values_beyond_a_bound_are_refused_before_anything_is_built(system, path, value):
    from towjax.sweep.spec import SweepError, parse

    doc = {"system": system, "axes": [{"path": path, "values": [value]}], "run": {"work_limit": 1}}
    with pytest.raises(SweepError) as exc:
        parse(toml_text(doc))
    assert [p for p, _ in exc.value.errors] == ["axes[0].values[0]"], exc.value.errors


EXTREMES = (0, -1, 1e-300, 1e-9, 1e7, 1e15, 1e300, -1e300, 2**40)


@pytest.mark.slow
@pytest.mark.parametrize("system", SYSTEMS)
def test_every_numeric_key_as_an_axis_at_extreme_values_is_refused_or_valid(system):
    """Each numeric key of the system's defaults as a one-value axis at each of ``EXTREMES``: the
    file is refused (``SweepError``) or valid, never another exception (the harness' search for
    missing bounds, run exhaustively)."""
    from towjax.sweep.spec import SweepError, parse

    for path, default in _leaves(system):
        if not _is_number(default):
            continue
        for value in EXTREMES:
            doc = {"system": system, "axes": [{"path": path, "values": [value]}], "run": {"work_limit": 1}}
            with contextlib.suppress(SweepError):
                parse(toml_text(doc))
