"""The system-interface refactor (issue 10) changed no result of the tug-towline-barge system.

``tests/data/pre_refactor_reference.json`` was written by ``tests/reference_models/refactor_reference.py``
at commit 503b553, before the refactor: the Table 5 metrics (adaptive Tsit5 and fixed-step RK4),
eq. (50) margins on 12 x 12 grids of both planes, barges and autopilot settings, and the tuning
objective at three gain pairs with 4 iterations of the tuner's history. Recomputed here through
today's code, with the propulsion of that time selected explicitly (``FIRST_PROPULSION``: issue 15
changed the default reading of section 4.1), and compared to 1e-9 relative (the issue's bound;
the same operations in the same order should agree to rounding, ~1e-13, so 1e-9 leaves room
only for reassociation by XLA).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parents[2]  # tests/
REFERENCE = json.loads((HERE / "data" / "pre_refactor_reference.json").read_text())
RTOL = 1e-9
# The adaptive run after issue 15: the propeller now computes the B-series branch and the power
# limiter and selects them away, which reorders XLA's fused arithmetic, and the adaptive step
# control turns that round-off into differences up to the integrator's own tolerance (rtol =
# 1e-6 in the scenario; observed 1.3e-9 to 1.2e-7 on the l' = 1 peaks, by environment). The
# refactor itself met 1e-9 here (measured at f5d6970); the fixed-step runs below still do.
RTOL_ADAPTIVE_AFTER_ISSUE_15 = 1e-6


def _script():
    path = HERE / "reference_models" / "refactor_reference.py"
    spec = importlib.util.spec_from_file_location("refactor_reference", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _close(new, old, what, rtol=RTOL):
    for k, v in old.items():
        np.testing.assert_allclose(np.asarray(new[k], dtype=float), np.asarray(v, dtype=float), rtol=rtol, atol=0.0,
                                   err_msg=f"{what}/{k}")  # fmt: skip


@pytest.mark.slow
def test_table5_metrics_unchanged_adaptive():
    mod = _script()
    _close(mod.table5(base=mod.FIRST_PROPULSION), REFERENCE["table5_tsit5"], "table5_tsit5",
           rtol=RTOL_ADAPTIVE_AFTER_ISSUE_15)  # fmt: skip


@pytest.mark.slow  # the fixed-step regression guard (15 s); the stability guard stays default
def test_table5_metrics_unchanged_rk4():
    mod = _script()
    rk4 = ("simulation.solver=rk4", "simulation.dt0_s=0.1")
    _close(mod.table5(rk4, base=mod.FIRST_PROPULSION), REFERENCE["table5_rk4"], "table5_rk4")


def test_stability_margins_unchanged():
    mod = _script()
    _close(mod.stability(base=mod.FIRST_PROPULSION), REFERENCE["stability_12x12"], "stability")


@pytest.mark.slow  # a tuning run against the stored reference (about 1.5 min); CI runs it with -m slow
def test_tuning_objective_and_history_unchanged():
    mod = _script()
    _close(mod.tuning(base=mod.FIRST_PROPULSION), REFERENCE["tuning"], "tuning")
