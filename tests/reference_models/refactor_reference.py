"""Reference numbers of the tug-towline-barge system for the system-interface refactor (issue 10).

``python tests/reference_models/refactor_reference.py OUT.json`` computes, with whatever towjax is importable:

- the Table 5 metrics (l' = 1, 2, 3, the default scenario: adaptive Tsit5, 650 s) and the same on
  the fixed-step RK4 path (dt = 0.1 s);
- eq. (50) margins on 12 x 12 grids of both planes, both barges, with and without autopilot;
- the tuning objective at three gain pairs and the optimiser's history of 4 iterations on the
  short fixed-step case of ``tests/analysis/test_tune.py``.

It was run at commit 503b553 (before the refactor) to write ``tests/data/pre_refactor_reference.json``;
``tests/systems/tug_towline_barge/test_refactor_regression.py`` recomputes the same numbers and compares them to 1e-9
relative. The script uses only APIs that exist before and after the refactor.
"""

from __future__ import annotations

import dataclasses
import json
import sys

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

try:  # after the refactor the eq. (50) analysis lives with its system
    from towjax.systems.tug_towline_barge import linear as st  # noqa: E402
except ImportError:  # before it (commit 503b553)
    from towjax.analysis import stability as st  # noqa: E402
from towjax.analysis import tune as T  # noqa: E402
from towjax.analysis.run import simulate_and_measure_batch  # noqa: E402
from towjax.systems.tug_towline_barge import tune as towing  # noqa: E402
from towjax.systems.tug_towline_barge.scenario import build_case  # noqa: E402


def _stack(cases):
    systems = jax.tree.map(lambda *x: np.stack(x), *[c.system for c in cases])
    y0s = jax.tree.map(lambda *x: np.stack(x), *[c.initial_state for c in cases])
    return systems, y0s


# the propulsion the reference was computed with, before issue 15 changed the default reading
# (``tests/systems/tug_towline_barge/test_refactor_regression.py`` passes it as ``base``; commit
# 503b553 knows none of these keys)
FIRST_PROPULSION = (
    'propeller.open_water="mmg_standard"', 'propeller.calibration="tug_alone_7kn"', "propeller.power_limit=false",
)  # fmt: skip


def table5(extra: tuple[str, ...] = (), base: tuple[str, ...] = ()) -> dict[str, list[float]]:
    cases = [build_case(overrides=[*base, f"towline.length_over_L2={lp}", *extra]) for lp in (1.0, 2.0, 3.0)]
    systems, y0s = _stack(cases)
    traj, metrics = simulate_and_measure_batch(systems, y0s, cases[0].window_start, cases[0].options)
    return {k: np.asarray(v).tolist() for k, v in metrics.items()}


def stability(n: int = 12, base: tuple[str, ...] = ()) -> dict[str, list[float]]:
    out = {}
    for plane in ("lprime-lB", "lT-lB"):
        for barge in ("2B", "2Bs"):
            for ap in (False, True):
                c = build_case(overrides=[*base, f"barge.preset={barge}", f"autopilot.engaged={str(ap).lower()}"])
                batch, _ = st.plane_grid(c.system, plane, n)
                m = np.asarray(st.stability_batch(batch)["margin_eq50"])
                out[f"{plane}/{barge}/{ap}"] = m.tolist()
    return out


def tuning(base: tuple[str, ...] = ()) -> dict[str, list[float]]:
    c = build_case(overrides=[*base, "towline.nodes=10"])
    opts = dataclasses.replace(c.options, t_end=150.0, adaptive=False, dt0=0.25, solver="rk4")
    J = [float(towing.evaluate(g1, g2, c.system, c.initial_state, 1.0, opts)) for g1, g2 in ((5, 10), (2, 8), (12, 30))]
    systems, y0s = _stack([c])
    res = towing.tune_per_case(systems, y0s, 1.0, opts, np.array([5.0]), np.array([10.0]),
                          options=T.TuneOptions(max_iterations=4))  # fmt: skip
    return {"objective": J, "history": np.asarray(res.history)[0].tolist()}


def main() -> None:
    ref = {
        "table5_tsit5": table5(),
        "table5_rk4": table5(("simulation.solver=rk4", "simulation.dt0_s=0.1")),
        "stability_12x12": stability(),
        "tuning": tuning(),
    }
    with open(sys.argv[1], "w") as fh:
        json.dump(ref, fh, indent=1)


if __name__ == "__main__":
    main()
