"""Shared helpers of the test-suite. Reference numbers are copied here from the papers (the
tests never read ../shared)."""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any

# no persistent compilation cache in the tests (they would write into the user's cache folder);
# tests/sweep/test_sweep.py checks the cache itself in a folder of its own
os.environ.setdefault("TOWJAX_COMPILATION_CACHE", "off")

import jax  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from towjax.analysis.run import simulate_and_measure, simulate_and_measure_batch  # noqa: E402
from towjax.systems.tug_towline_barge.scenario import Case, build_case  # noqa: E402

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing
# start JAX's backend now: one CPU device in every test process (pytest-xdist runs several),
# whichever test comes first (the CLI's use_cpu_devices then leaves the device count alone)
jax.devices()


def case(*overrides: str, **option_changes) -> Case:
    """The default scenario with ``--set`` style overrides and SimulationOptions changes."""
    c = build_case(overrides=list(overrides))
    if option_changes:
        c = dataclasses.replace(c, options=dataclasses.replace(c.options, **option_changes))
    return c


def runaway_case(*overrides: str, **option_changes) -> Case:
    """``case`` with the propellers at 30,000 rpm and a fixed pitch of 0.45 with an engine limit
    that never binds (1e15 W; the limit is static structure, so the runaway case keeps it and
    batches with normal ones): the tow runs away past 50 m/s. No configuration can ask for this
    since issue 16's physical ranges (the blade tip would pass 2,800 m/s), so the leaves are set
    after the case is built: these tests are about the engine's handling of a divergent case,
    not about input checks."""
    import equinox as eqx

    c = case(*overrides, **option_changes)
    s = eqx.tree_at(lambda x: (x.propeller.rpm, x.propeller.pitch_factor, x.propeller.max_power), c.system,
                    (np.asarray(30000.0), np.asarray(0.45), np.asarray(1e15)))  # fmt: skip
    return dataclasses.replace(c, system=s)


def run(c: Case):
    traj, metrics = simulate_and_measure(c.system, c.initial_state, c.window_start, c.options)
    return jax.tree.map(np.asarray, traj), {k: float(v) for k, v in metrics.items()}


def stack(cases: list[Case]):
    """Stack the leaves of several cases (same structure) along a new batch axis."""
    systems = jax.tree.map(lambda *x: np.stack(x), *[c.system for c in cases])
    y0s = jax.tree.map(lambda *x: np.stack(x), *[c.initial_state for c in cases])
    return systems, y0s


def run_batch(cases: list[Case]):
    systems, y0s = stack(cases)
    traj, metrics = simulate_and_measure_batch(systems, y0s, cases[0].window_start, cases[0].options)
    return jax.tree.map(np.asarray, traj), {k: np.asarray(v) for k, v in metrics.items()}


@pytest.fixture(scope="session")
def default_case() -> Case:
    return case()


def write_sweep(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    p = tmp_path / name  # a sweep file written for a test
    p.write_text(text, encoding="utf-8")
    return p


def assert_frames_equal(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Bitwise equality of two tables (NaN equal to NaN)."""
    assert list(a.columns) == list(b.columns)
    pd.testing.assert_frame_equal(a.reset_index(drop=True), b.reset_index(drop=True), check_exact=True)


def toml_key(k: str) -> str:
    """A TOML key: bare where it can be, quoted otherwise."""
    return k if k.replace("_", "").isalnum() else json.dumps(k)


def toml_value(v: Any) -> str:
    """``v`` as a TOML value (tables inline), for tests that write configuration and sweep files
    (NaN and infinities as TOML's nan / inf; strings JSON-escaped, which TOML reads alike)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)
