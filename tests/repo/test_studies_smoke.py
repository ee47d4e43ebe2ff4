"""Smoke checks of the studies (benchmarks/studies/) that write their results through
``benchmarks/report.py``'s ``write_report``: each runs, in its smallest form, into a temporary
folder and writes ``<stem>.json`` and ``<stem>.md`` (as test_benchmarks_smoke.py runs the suite).
Not a check of their numbers: the system tests and the docs' table checks hold those."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

STUDIES = Path(__file__).resolve().parents[2] / "benchmarks" / "studies"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"study_{name}", STUDIES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run(args: list[str], timeout: float) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def _written(folder: Path, stem: str) -> tuple[dict, str]:
    return json.loads((folder / f"{stem}.json").read_text()), (folder / f"{stem}.md").read_text()


class _AnyNumber(dict):
    """A measurement dict whose every key reads 1.0 (the diagnosis functions' own records)."""

    def __missing__(self, key: str) -> float:
        return 1.0


def test_seed001_diagnosis_report_from_a_record(tmp_path):
    """``seed001_diagnosis.markdown`` writes every section of the diagnosis from ``measure``'s
    record (which takes minutes: here a made-up one of its shape), and ``write_report`` stores
    the record as JSON and the lines as markdown."""
    study = _load("seed001_diagnosis")
    any_ = _AnyNumber
    record = {
        "free_tug": {"as built": any_()},
        "rudder_budget": {"Y_R": 1.0, "line_pull": 2.0},
        "yaw_damping": {"tug": {"r_prime": [0.1]}, "barge": {"r_prime": [0.1]}},
        "turn": {"as built": any_()},
        "course_change": {"as built": any_()},
        "barge_kijima": {"Nr": -0.05},
        "barge_regime": {"drift_max_deg": 3.0, "r_prime_max": 0.7},
        "hull_models": {"kijima": any_()},
        "barge_yaw_moment": {"kijima": {0.2: -0.01}},
        "roll": any_(),
        "roll_sources": {"as built": any_()},
    }
    lines = study.markdown(record)
    for header in ("== free tug", "== rudders vs line", "== yaw damping", "== coupled 35 deg turn",
                   "== coupled 45 deg port course change", "== barge hull model", "== roll"):  # fmt: skip
        assert sum(line.startswith(header) for line in lines) == 1, header
    assert lines.count("```") == 2 and lines[-1] == "```"
    study.report.write_report(tmp_path, "seed001_diagnosis", record, lines, echo=False)
    rec, md = _written(tmp_path, "seed001_diagnosis")
    assert rec["barge_regime"] == record["barge_regime"] and md == "\n".join(lines) + "\n"


@pytest.mark.slow  # one interpreter with jax and towjax per study
@pytest.mark.parametrize("name", ["pigtail_trims", "rigid_limit", "seed001_diagnosis", "seed003_ensemble",
                                  "towfish_low_speed"])  # fmt: skip
def test_study_imports_and_takes_out(name):
    """Each study imports (``--help`` exits 0) and names its output folder with ``--out``."""
    assert "--out" in _run([str(STUDIES / f"{name}.py"), "--help"], timeout=300).stdout


@pytest.mark.slow  # about 30 s of static solves on 2 cores
def test_pigtail_trims_writes_its_report(tmp_path):
    _run([str(STUDIES / "pigtail_trims.py"), "--out", str(tmp_path)], timeout=900)
    rec, md = _written(tmp_path, "pigtail_trims")
    assert len(rec["rows"]) == 8 and md.count("\n| ") == 8 + 1  # the rows and the header


@pytest.mark.slow  # two compilations of a short batch
def test_rigid_limit_writes_its_report(tmp_path):
    _run([str(STUDIES / "rigid_limit.py"), "--nodes", "4", "--t-end", "40", "--stiffness", "1e7",
          "--out", str(tmp_path / "rigid_limit")], timeout=900)  # fmt: skip
    rec, md = _written(tmp_path, "rigid_limit")
    assert set(rec["models"]) == {"rigid", "elastic_1e+07"} and "## elastic_1e+07" in md


@pytest.mark.slow  # the --quick tables: 1 and 2 m/s, no coefficient table
def test_towfish_low_speed_quick_writes_its_report(tmp_path):
    proc = _run([str(STUDIES / "towfish_low_speed.py"), "--quick", "--out", str(tmp_path)], timeout=900)
    rec, md = _written(tmp_path, "towfish_low_speed_quick")
    assert rec["quick"] and md.strip() == proc.stdout.strip()  # the report is what it printed
    assert all(len(m["steady"]) == 4 and m["modes"] for m in rec["models"].values())


@pytest.mark.slow  # about 2 min on 2 cores: 96 runs of 80 s in two batches
def test_seed003_ensemble_writes_its_report(tmp_path):
    _run([str(STUDIES / "seed003_ensemble.py"), "--out", str(tmp_path)], timeout=1200)
    rec, md = _written(tmp_path, "seed003_ensemble")
    assert len(rec["conditions"]) == 8 and all(len(v) == 12 for v in rec["conditions"].values())
    assert len(rec["trends"]) == 6 and "## Trends on the ensemble" in md
