"""The Python API of every system (``towjax.build_case``, ``simulate``, ``tune``, ``registry``)
and the package's layers (issue 27): checked on the analytic oscillator, whose answer is exact,
and on the tug system for the equivalence with its own builder."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import oscillator_system as osc
import pytest

import towjax
from towjax.core import ConfigError

PACKAGE = Path(towjax.__file__).resolve().parent


def test_build_case_and_simulate_any_system_match_the_analytic_response() -> None:
    """x'' + 2 zeta omega x' + omega^2 x = F cos(Omega t + phase) without control: RK4 at 0.01 s
    over 20 s is accurate to about 1e-9 m (global error O(dt^4)); 1e-7 m leaves room for
    round-off and still fails for any wrong term (the forcing alone moves x by 0.5 m)."""
    case = towjax.build_case(system=osc.NAME, overrides=["initial.x_m=0.3"], seed=3)
    assert case.config["initial"]["x_m"] == 0.3
    traj, metrics = towjax.simulate(case)
    assert int(traj.status) == 0
    ts = np.asarray(traj.ts)
    phase = float(case.system.phase())
    exact = osc.forced_response(ts, 1.0, 0.1, 0.5, 0.7, phase, 0.3, 0.0)
    np.testing.assert_allclose(np.asarray(traj.channels["x"]), exact, rtol=0, atol=1e-7)
    assert float(metrics["x_mean_square"]) == pytest.approx(float(np.mean(exact**2)), abs=1e-7)


def test_a_configs_system_key_names_the_system_and_must_agree_with_the_argument() -> None:
    case = towjax.build_case({"system": osc.NAME, "oscillator": {"zeta": 0.2}})
    assert float(case.system.zeta) == 0.2
    with pytest.raises(ConfigError) as err:
        towjax.build_case({"system": osc.NAME}, system="towfish_two_stage")
    assert err.value.errors[0][0] == "system" and "towfish_two_stage" in err.value.errors[0][1]
    with pytest.raises(ConfigError) as err:
        towjax.build_case(system="no_such_system")
    assert err.value.errors[0][0] == "system" and "no_such_system" in err.value.errors[0][1]


def test_every_problem_is_reported_at_once_with_its_path_and_value() -> None:
    with pytest.raises(ConfigError) as err:
        towjax.build_case(system=osc.NAME, overrides=["oscillator.zeta=nan", "oscillator.omega_rad_per_s=-1",
                                                      "initial.bogus=1"])  # fmt: skip
    paths = {p for p, _ in err.value.errors}
    assert paths == {"oscillator.zeta", "oscillator.omega_rad_per_s", "initial.bogus"}, err.value.errors
    assert any("-1" in m for p, m in err.value.errors if p == "oscillator.omega_rad_per_s")
    with pytest.raises(ConfigError) as err:  # malformed overrides, both named
        towjax.build_case(system=osc.NAME, overrides=["no_equals_sign", "a.b.c=1"])
    assert [p for p, _ in err.value.errors] == ["no_equals_sign", "a.b.c"]


def test_tune_lowers_the_declared_objective_within_the_bounds() -> None:
    from towjax.analysis.tune import TuneOptions

    overrides = ["controller.sample_period_s=0.5", "controller.gain_per_s2=1.0", "simulation.t_end_s=10"]
    case = towjax.build_case(system=osc.NAME, overrides=overrides)
    result = towjax.tune(case, {"gain": (0.0, 5.0)}, options=TuneOptions(max_iterations=8, learning_rate=0.3))
    gain = float(np.asarray(result.parameters)[0])
    assert float(np.asarray(result.parameters_initial)[0]) == 1.0  # it starts from the case's value
    assert 0.0 <= gain <= 5.0 and abs(gain - 1.0) > 1e-3
    assert float(result.objective_best) < float(result.objective_initial)
    with pytest.raises(ConfigError):
        towjax.tune(case, {"oscillator_omega": (0.0, 1.0)})  # not a leaf of the system


def test_the_api_builds_the_tug_case_its_own_builder_builds() -> None:
    from towjax.systems.tug_towline_barge import scenario

    overrides = ["towline.length_over_L2=3.0", "towline.nodes=6", "simulation.t_end_s=5"]
    a = towjax.build_case(overrides=overrides)
    b = scenario.build_case(overrides=overrides)
    assert a.config == b.config and a.options == b.options and a.window_start == b.window_start
    import jax

    for x, y in zip(jax.tree.leaves(a.system), jax.tree.leaves(b.system), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


# ---- the layers (issue 27): the import graph of the installed package's source -------------------


def _modules() -> dict[str, Path]:
    out = {}
    for p in PACKAGE.rglob("*.py"):
        parts = ("towjax", *p.relative_to(PACKAGE).with_suffix("").parts)
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = p
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """towjax modules ``name`` imports, function-level imports included (``from a import b`` is
    an edge to ``a`` and, where ``a.b`` is a module, to it)."""
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    targets: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                head = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(head + ([base] if base else []))
            targets.add(base)
            targets |= {f"{base}.{a.name}" for a in node.names}
    out = set()
    for t in targets:
        while t and t not in modules:
            t = t.rpartition(".")[0]
        if t and t != name:
            out.add(t)
    return out


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    modules = _modules()
    return {m: _imports(m, p, modules) for m, p in modules.items()}


def test_no_generic_module_imports_a_system_and_physics_imports_nothing_above(graph) -> None:
    generic = {m: sorted(d for d in deps if d.startswith("towjax.systems."))
               for m, deps in graph.items() if not m.startswith("towjax.systems")}  # fmt: skip
    assert {m: d for m, d in generic.items() if d} == {}
    allowed = ("towjax.physics", "towjax.hydro")
    physics = {m: sorted(d for d in deps if not d.startswith(allowed))
               for m, deps in graph.items() if m.startswith("towjax.physics")}  # fmt: skip
    assert {m: d for m, d in physics.items() if d} == {}


def test_the_import_graph_has_no_cycle(graph) -> None:
    """Every strongly connected component is one module (the registry's plug-in loader, which
    imports the ``towjax.systems`` package by name to register the built-in systems, aside)."""
    loader = ("towjax.core.registry", "towjax.systems")
    g = {m: {d for d in deps if (m, d) != loader} for m, deps in graph.items()}
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    cycle: list[str] = []

    def visit(v: str, path: list[str]) -> bool:
        state[v] = 1
        for w in sorted(g.get(v, ())):
            if state.get(w) == 1:
                cycle.extend(path[path.index(w):] + [v, w] if w in path else [v, w])
                return True
            if w not in state and visit(w, [*path, v]):
                return True
        state[v] = 2
        return False

    found = any(visit(v, []) for v in sorted(g) if v not in state)
    assert not found, f"import cycle: {' -> '.join(cycle)}"


def test_the_top_level_package_imports_nothing_until_its_api_is_used() -> None:
    src = (PACKAGE / "__init__.py").read_text(encoding="utf-8")
    top = [n for n in ast.parse(src).body if isinstance(n, ast.Import | ast.ImportFrom)]
    assert all(isinstance(n, ast.ImportFrom) and n.module in ("__future__", "typing") for n in top)
    assert set(towjax._LAZY) <= set(towjax.__all__)
    assert math.isfinite(float(towjax.build_case(system=osc.NAME).window_start))


# ---- one [simulation] section for every system (issue 27) ---------------------------------------

SECTION_SYSTEMS = ("tug_towline_barge", "towed_barge_waves", "towfish_two_stage")


@pytest.mark.parametrize("name", SECTION_SYSTEMS)
def test_every_system_checks_simulation_with_the_shared_section(name: str) -> None:
    """The solvers a system accepts are the integrators' table (``analysis.config.SOLVER_NAMES``,
    the towed barge accepted 7 of 12 before), and the same mistake gets the same message."""
    from towjax.analysis.config import SOLVER_NAMES
    from towjax.core import registry
    from towjax.core.tables import merge

    entry = registry.get(name)

    def sim_errors(table: dict) -> list[tuple[str, str]]:
        cfg = merge(dict(entry.configuration.defaults), {"simulation": table})
        return [(p, m) for p, m in entry.configuration.check(cfg) if p.startswith("simulation.")]

    for solver in SOLVER_NAMES:
        assert sim_errors({"solver": solver}) == [], solver
    (path, msg), = sim_errors({"solver": "rk99"})
    assert path == "simulation.solver" and "'rk99'" in msg and "tsit5" in msg
    t_end = float(entry.configuration.defaults["simulation"]["t_end_s"])
    assert [p for p, _ in sim_errors({"save_dt_s": t_end / 2.5})] == ["simulation.save_dt_s"]
    both = sim_errors({"max_steps": 8.5, "rtol": -1.0})  # both reported, each at its path
    assert sorted(p for p, _ in both) == ["simulation.max_steps", "simulation.rtol"]
