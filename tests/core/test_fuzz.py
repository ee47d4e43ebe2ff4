"""Property-based fuzzing of every registered system's configuration (issue 30; Hypothesis).

For each system in the registry (a new system is fuzzed by registering it: nothing here names
one), configurations are generated from its own declaration (the keys of its defaults,
``SystemEntry.configuration.defaults``, and of its pydantic document, ``Configuration.schema``)
by mutating one to three of its keys: a value no schema may accept (NaN, +-inf, a
table, a list where a scalar is, a word that is no choice, a number where a bool or a word is),
or one that may or may not be valid (0, -1, +-1e300), plus unknown keys and sections. Through the
public entry point (``towjax.api.resolve``, the check every command runs first) each must be:

- refused with a ``ConfigError`` naming every field that got a never-valid value (and nothing
  else escapes: no traceback);
- or, when the check accepts it, built: ``Configuration.build_parameters`` gives the parameter
  pytree or a ``ValueError`` carrying its (path, message) errors, never another exception.

The default run has a small budget per system; ``-m slow`` a large one. Shrunk failures found by
the harness stay below as fixed examples.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import oscillator_system  # noqa: F401  (registers the test system: the harness fuzzes it too)
import pytest
from conftest import toml_value

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from towjax import api  # noqa: E402
from towjax.core import registry  # noqa: E402
from towjax.core.registry import ConfigError  # noqa: E402

NEVER_VALID = ("nan", "inf", "-inf", "table", "list", "word")  # refused wherever they go
MAYBE_VALID = ("zero", "minus_one", "huge", "minus_huge")  # valid for some keys, not others


def _value(kind: str, old: Any) -> Any:
    """The mutated value of a leaf whose default is ``old``."""
    if kind == "word" and isinstance(old, str):
        return "no-such-choice-zz"
    if kind == "word" and isinstance(old, bool):
        return 1  # a number where a bool is: never a bool
    return {"nan": math.nan, "inf": math.inf, "-inf": -math.inf, "table": {"x": 1}, "list": [1.0, 2.0],
            "word": "no-such-choice-zz", "zero": 0, "minus_one": -1, "huge": 1e300,
            "minus_huge": -1e300}[kind]  # fmt: skip


def _section_models(schema: Any) -> dict[str, Any]:
    """Section name -> its pydantic model, from a system's document model (``Configuration.schema``)."""
    import typing

    from pydantic import BaseModel

    out = {}
    for name, info in (schema.model_fields.items() if schema is not None else ()):
        for tp in (info.annotation, *typing.get_args(info.annotation)):
            if isinstance(tp, type) and issubclass(tp, BaseModel):
                out[name] = tp
    return out


@functools.cache
def _leaves(system: str) -> tuple[tuple[str, str, Any], ...]:
    """(section, key, default) of every key of the system: its default configuration's and every
    key its schema declares (default None where the defaults leave it out, e.g. [waves] gamma)."""
    configuration = registry.get(system).configuration
    out = {(s, k): v for s, t in configuration.defaults.items() if isinstance(t, dict) for k, v in t.items()}
    for section, model in _section_models(configuration.schema).items():
        for key in model.model_fields:
            out.setdefault((section, key), None)
    return tuple((s, k, v) for (s, k), v in sorted(out.items()))


def _is_list_key(system: str, section: str, key: str) -> bool:
    model = _section_models(registry.get(system).configuration.schema).get(section)
    info = model.model_fields.get(key) if model is not None else None
    return info is not None and "list" in str(info.annotation)


def _never_valid(kind: str, old: Any, list_key: bool = False) -> bool:
    if kind not in NEVER_VALID:
        return False
    if kind == "list" and (isinstance(old, list) or list_key):
        return False  # a list where a list is (e.g. a vector): may be valid
    if kind == "word" and isinstance(old, str):
        return True  # an unknown choice; free text keys would be exempt, none is a leaf of a section
    return True


@st.composite
def mutated_configs(draw: Any, system: str) -> tuple[dict[str, Any], set[str]]:
    """(configuration, paths that must be named) of one mutation of ``system``'s defaults."""
    leaves = _leaves(system)
    picks = draw(st.lists(st.sampled_from(range(len(leaves))), min_size=1, max_size=3, unique=True))
    config: dict[str, dict[str, Any]] = {}
    must: set[str] = set()
    for i in picks:
        section, key, old = leaves[i]
        kind = draw(st.sampled_from(NEVER_VALID + MAYBE_VALID))
        config.setdefault(section, {})[key] = _value(kind, old)
        if _never_valid(kind, old, _is_list_key(system, section, key)):
            must.add(f"{section}.{key}")
    if draw(st.booleans()):
        section = leaves[picks[0]][0]
        config.setdefault(section, {})["no_such_key_zz"] = 1.0
        must.add(f"{section}.no_such_key_zz")
    if draw(st.integers(0, 4)) == 0:
        config["no_such_section_zz"] = {"a": 1}
        must.add("no_such_section_zz")
    return config, must


def _check_one(system: str, config: dict[str, Any], must: set[str]) -> None:
    try:
        entry, merged = api.resolve(config, system=system)
    except ConfigError as exc:
        named = {p for p, _ in exc.errors}
        assert all(isinstance(m, str) and m for _, m in exc.errors), exc.errors
        missing = {p for p in must if not any(n == p or n.startswith(p + ".") for n in named)}
        assert not missing, f"{system}: {sorted(missing)} not named by {exc.errors} for {config}"
        return
    assert not must, f"{system}: {sorted(must)} accepted in {config}"
    try:
        built = entry.configuration.build_parameters(merged)
    except ValueError as exc:  # refused when built: with its errors, as a ConfigError is
        assert getattr(exc, "errors", None), f"{system}: {config} raised {exc!r} without errors"
        return
    bad = _non_finite(built) - _non_finite_by_default(system)  # deep water's depth is inf by design
    assert not bad, f"{system}: {config} was accepted and built non-finite parameters at {sorted(bad)[:5]}"


def _non_finite(built: Any) -> set[str]:
    """The paths of the floating-point leaves of a parameter pytree that hold a NaN or an inf."""
    import jax
    import numpy as np

    return {jax.tree_util.keystr(p) for p, x in jax.tree_util.tree_leaves_with_path(built)
            if np.asarray(x).dtype.kind == "f" and not np.all(np.isfinite(np.asarray(x)))}  # fmt: skip


@functools.cache
def _non_finite_by_default(system: str) -> frozenset[str]:
    entry, merged = api.resolve({}, system=system)
    return frozenset(_non_finite(entry.configuration.build_parameters(merged)))


def _fuzz(system: str, examples: int, check: Any = None) -> None:
    """``examples`` mutations of ``system``, each through ``check(system, config, must)``
    (default ``_check_one``; ``_cli_one`` for the command line)."""
    one = check or _check_one

    @settings(max_examples=examples, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])  # fmt: skip
    @given(mutated_configs(system))
    def run(case: tuple[dict[str, Any], set[str]]) -> None:
        one(system, *case)

    run()


SYSTEMS = registry.names()


@pytest.mark.parametrize("system", SYSTEMS)
def test_mutated_configurations_are_refused_naming_the_fields_or_build(system):
    """A small budget per system (derandomised: the same examples each run)."""
    _fuzz(system, 40)


@pytest.mark.slow
@pytest.mark.parametrize("system", SYSTEMS)
def test_mutated_configurations_large_budget(system):
    _fuzz(system, 1500)


def _toml(system: str, config: dict[str, Any]) -> str:
    lines = [f'system = "{system}"']
    for section, table in config.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {toml_value(v)}" for k, v in table.items() if v is not None]
    return "\n".join(lines) + "\n"


def _cli_one(system: str, config: dict[str, Any], must: set[str]) -> None:
    """``towjax simulate`` on the mutated scenario file with the work limit at 1 element-step: every
    case is refused (exit 2) before anything compiles, naming the fields that must be named,
    without a traceback, and the output folder keeps what it held."""
    import contextlib
    import io
    import tempfile
    from pathlib import Path

    from towjax import cli

    with tempfile.TemporaryDirectory() as tmp:
        scenario = Path(tmp) / "case.toml"
        scenario.write_text(_toml(system, config))
        keep = Path(tmp) / "out" / "keep.txt"
        keep.parent.mkdir()
        keep.write_text("before")
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = cli.main(["simulate", str(scenario), "--work-limit", "1", "-o", str(keep.parent / "run.parquet")])
        text = err.getvalue()
        assert rc == cli.EXIT_USAGE, (rc, text)
        assert "Traceback" not in text, text
        assert all(p in text for p in must), (sorted(must), text)
        assert sorted(p.name for p in keep.parent.iterdir()) == ["keep.txt"] and keep.read_text() == "before"


@pytest.mark.parametrize("system", SYSTEMS)
def test_the_cli_refuses_mutated_scenarios_with_exit_2_and_writes_nothing(system):
    """Through ``towjax simulate`` (a small budget; the work limit refuses the valid ones too)."""
    _fuzz(system, 10, _cli_one)


@pytest.mark.slow
@pytest.mark.parametrize("system", SYSTEMS)
def test_the_cli_refuses_mutated_scenarios_large_budget(system):
    _fuzz(system, 150, _cli_one)
