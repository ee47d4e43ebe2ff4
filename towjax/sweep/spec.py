"""Sweep files: the TOML description of a set of cases, parsed and validated in full.

A sweep file is a base scenario plus axes. Layout (every table optional except what a sweep
needs; units are in the key names as in scenario files)::

    name = "table5"                       # optional label, kept in the results' metadata
    system = "tug_towline_barge"          # optional: the system of the base scenario (the default)
    description = "..."                   # optional
    base = "scenario.toml"                # optional: a scenario file (relative to this file) ...
    seeds = [0, 1, 2]                     # optional: repeat every case per seed; or {count = 3, start = 0}

    [base]                                # ... or the scenario inline: the sections of a scenario
    towline.nodes = 20                    # file (tug, barge, ..., simulation, metrics)

    [[axes]]                              # one factor of the full-factorial product
    path = "towline.length_over_L2"       # a scenario path SECTION.KEY
    values = [1.0, 2.0, 3.0]              # or range = {start, stop, num} (linear, both ends
                                          # included), or logrange = {start, stop, num}
    [[axes]]                              # a zipped group: members vary together, equal lengths
    zip = [{path = "autopilot.G1", values = [1, 5, 10]},
           {path = "autopilot.G2_s", values = [2, 10, 20]}]
    [[axes]]                              # a random design over ranges (scipy.stats.qmc)
    sample = "sobol"                      # or "lhs" (Latin hypercube)
    n = 1000
    seed = 0                              # of the design's scrambling, recorded
    ranges = [{path = "towline.length_over_L2", start = 1.0, stop = 3.0},
              {path = "autopilot.G1", start = 1.0, stop = 10.0, scale = "log"}]

    [analysis]
    kind = "simulate"                     # a name of ``towjax.sweep.analyses.ANALYSES``

    [output]
    timeseries = false                    # or true (every saved sample) or
                                          # {every_s = 10, channels = ["psi2", "Y2"]}
    [run]
    chunk_size = 64                       # cases per jit(vmap) call
    memory_limit_gb = 8                   # per process; default half the machine's memory
    work_limit = 1e9                      # state elements x steps of one run (core.registry.DEFAULT_WORK_LIMIT)
    precision = "float64"                 # or "float32" (analysis "simulate" only): the cases run in
                                          # float32 once a sample of them agrees with float64
    float32_check_cases = 4               # that sample's size (cases spread over the design)
    float32_rtol = 1e-3                   # the agreement asked of every metric (``execute.float32_check``)

Instead of ``[[axes]]`` a table ``[axes]`` maps paths to values or ranges, all crossed:
``[axes]`` then ``"towline.length_over_L2" = [1.0, 2.0]`` and
``"autopilot.G1" = {start = 1, stop = 10, num = 4, scale = "log"}``.

The design is the full-factorial product of the factors in file order (the last varies
fastest), then the seeds (innermost). A random design is one factor of ``n`` points, so it can be
crossed with lists (e.g. presets x Sobol). Sobol points for ``n`` not a power of two lose some
balance (scipy's warning is silenced; choose n = 2^k for the best properties). Integer paths
(``towline.nodes``, ``simulation.max_steps``) take integral ranges; random designs round them.

``load`` reports every problem at once as ``SweepError.errors`` = [(path in the file, message)]:
unknown keys, wrong types, NaN or infinite numbers, empty axes, duplicate values or paths,
non-physical values (the system's ``SystemEntry.configuration.check`` and the parameter checks on the base, on every
listed value and on the extremes of ranges), invalid combinations, and a design whose chunks or
case table would not fit in ``run.memory_limit_gb``. An invalid base does not hide the axis
values' own errors (those at the axis' path). Nothing is run or written by this module.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from towjax.core import tables
from towjax.core.registry import DEFAULT_WORK_LIMIT, ConfigError

# paths whose values are integers in every system (the system's own: ``SystemEntry.configuration.integer_paths``)
GENERIC_INTEGER_PATHS = frozenset({"simulation.max_steps"})
DEFAULT_CHUNK_SIZE = 64
PRECISIONS = ("float64", "float32")
DEFAULT_FLOAT32_CHECK_CASES = 4  # cases of a float32 sweep run in both precisions before the rest
DEFAULT_FLOAT32_RTOL = 1e-3  # the relative agreement asked of every metric (``execute.float32_check``)
_MAX_LISTED_CASE_ERRORS = 8
_MAX_CHECKED_VALUES = 200
_MAX_CHECKED_CASES = 10_000  # combinations checked one by one; above, numeric axes by their extremes
# memory of one case's row in the case table held by the driver (inputs, resolved config)
CASE_TABLE_BYTES_PER_CASE = 8_000


class SweepError(ValueError):
    """An invalid sweep file; ``errors`` is every (path in the file, message) found."""

    def __init__(self, errors: list[tuple[str, str]], source: str = "sweep file"):
        self.errors = errors
        self.source = source
        lines = "\n".join(f"  {p}: {m}" for p, m in errors)
        super().__init__(f"invalid {source} ({len(errors)} error{'s' if len(errors) != 1 else ''}):\n{lines}")


@dataclass(frozen=True)
class Axis:
    """One input of the design: scenario ``path``, its ``values`` (in design order), ``where``
    its place in the sweep file (for messages)."""

    path: str
    values: tuple[Any, ...]
    where: str
    kind: str  # "values" | "range" | "logrange" | "sobol" | "lhs"
    bounds: tuple[Any, Any] | None = None  # (start, stop) of a random design's range


@dataclass(frozen=True)
class Factor:
    """Axes that vary together (one axis, a zipped group or a random design); ``n`` points."""

    axes: tuple[Axis, ...]
    where: str

    @property
    def n(self) -> int:
        return len(self.axes[0].values) if self.axes else 0


@dataclass(frozen=True)
class TimeseriesSpec:
    """Decimated time series to save: every ``every_s`` seconds (None: every saved sample)."""

    every_s: float | None
    channels: tuple[str, ...]


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file. ``base`` is the resolved base scenario (defaults merged);
    ``fingerprint`` the sha256 of the sweep text (and of the base file's text, if any)."""

    text: str
    source: str
    fingerprint: str
    name: str
    description: str
    base: dict[str, dict[str, Any]]
    base_file: str | None
    base_text: str | None
    factors: tuple[Factor, ...]
    seeds: tuple[int, ...]
    analysis: str
    analysis_settings: dict[str, Any]
    timeseries: TimeseriesSpec | None
    chunk_size: int
    memory_limit_gb: float
    memory_limit_given: bool
    precision: str = "float64"  # "float64" | "float32" (``[run] precision``)
    float32_check_cases: int = DEFAULT_FLOAT32_CHECK_CASES
    float32_rtol: float = DEFAULT_FLOAT32_RTOL
    case_configs: tuple[dict[str, dict[str, Any]], ...] = field(repr=False, default=())
    case_overrides: tuple[dict[str, Any], ...] = field(repr=False, default=())
    case_seeds: tuple[int, ...] = field(repr=False, default=())

    @property
    def n_cases(self) -> int:
        return len(self.case_configs)

    @property
    def system(self) -> str:
        """The registered system every case of this sweep runs (``system = "..."`` of the base)."""
        from towjax.core.registry import system_of

        return system_of(self.base)

    @property
    def axis_paths(self) -> tuple[str, ...]:
        return tuple(a.path for f in self.factors for a in f.axes)

    def design_summary(self) -> str:
        parts = []
        for f in self.factors:
            names = ", ".join(a.path for a in f.axes)
            kind = f.axes[0].kind
            label = {"values": "list", "range": "range", "logrange": "log range"}.get(kind, kind)
            parts.append(f"{f.n} ({label}: {names})" if len(f.axes) == 1 else f"{f.n} ({label}, zipped: {names})")
        if len(self.seeds) > 1:
            parts.append(f"{len(self.seeds)} seeds")
        return " x ".join(parts) if parts else "the base case only"


# ---------------------------------------------------------------------------------------------
# entry points
# ---------------------------------------------------------------------------------------------


def load(path: str | os.PathLike[str], *, chunk_size: int | None = None) -> SweepSpec:
    """Read and validate the sweep file at ``path``; ``chunk_size`` overrides ``run.chunk_size``
    (its errors are named ``--chunk-size``). Raises SweepError with every problem."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SweepError([("<file>", f"cannot read {str(p)!r}: {exc.strerror or exc}")], str(p)) from None
    return parse(text, source=str(p), base_dir=p.parent, chunk_size=chunk_size)


def parse(
    text: str,
    *,
    source: str = "<sweep>",
    base_dir: str | os.PathLike[str] | None = None,
    chunk_size: int | None = None,
) -> SweepSpec:
    """Validate sweep TOML ``text``; ``base_dir`` resolves ``base = "file.toml"``."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError([("<file>", f"not valid TOML: {exc}")], source) from None
    return _Parser(doc, text, source, Path(base_dir) if base_dir is not None else Path.cwd(), chunk_size).run()


def integer_paths(system: str) -> frozenset[str]:
    """Paths of ``system``'s configuration whose values are integers (they may fix shapes)."""
    from towjax.core import registry

    return GENERIC_INTEGER_PATHS | registry.get(system).configuration.integer_paths


def canonical_value(path: str, value: Any, integers: frozenset[str]) -> Any:
    """The value as it is hashed and stored: integers on the ``integers`` paths (the system's,
    ``integer_paths``), other numbers as floats."""
    if isinstance(value, bool) or isinstance(value, str):
        return value
    if isinstance(value, int | float | np.integer | np.floating):
        return int(value) if path in integers else float(value)
    return value


# ---------------------------------------------------------------------------------------------
# the parser
# ---------------------------------------------------------------------------------------------

_TOP_KEYS = {"name", "description", "system", "base", "seeds", "axes", "analysis", "output", "run"}
_AXIS_KEYS = {"path", "values", "range", "logrange"}
_RANGE_KEYS = {"start", "stop", "num", "scale"}
_SAMPLE_KEYS = {"sample", "n", "seed", "ranges", "scramble"}
_SAMPLE_RANGE_KEYS = {"path", "start", "stop", "scale"}
_SAMPLERS = ("sobol", "lhs")


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _fmt(x: Any) -> str:
    return repr(x)


class _Parser:
    def __init__(self, doc: dict[str, Any], text: str, source: str, base_dir: Path, chunk_size: int | None):
        self.doc = doc
        self.text = text
        self.source = source
        self.base_dir = base_dir
        self.chunk_size_override = chunk_size
        self.errors: list[tuple[str, str]] = []
        self.memory_gb = default_memory_limit_gb()
        self.work_limit = DEFAULT_WORK_LIMIT
        self.precision, self.float32_check_cases, self.float32_rtol = "float64", DEFAULT_FLOAT32_CHECK_CASES, \
            DEFAULT_FLOAT32_RTOL
        self.chunk_where = "run.chunk_size"

    def err(self, path: str, msg: str) -> None:
        if (path, msg) not in self.errors:
            self.errors.append((path, msg))

    def fail_if_errors(self) -> None:
        if self.errors:
            raise SweepError(self.errors, self.source)

    # -- top level ------------------------------------------------------------------------
    def run(self) -> SweepSpec:
        from towjax.sweep.analyses import ANALYSES

        doc = self.doc
        for key in doc:
            if key not in _TOP_KEYS:
                self.err(key, f"unknown key; expected one of {sorted(_TOP_KEYS)}")
        name = self._str("name", doc.get("name", ""))
        description = self._str("description", doc.get("description", ""))
        base_cfg, base_file, base_text = self._base(doc.get("base"), doc.get("system"))
        seeds = self._seeds(doc.get("seeds"))
        chunk_size, memory_gb, memory_given = self._run(doc.get("run", {}))
        self.memory_gb = memory_gb
        factors = self._axes(doc.get("axes"))
        self.axis_paths_given = bool(factors)
        analysis, settings = self._analysis(doc.get("analysis", {}), ANALYSES)
        timeseries = self._output(doc.get("output", {}))
        if self.precision == "float32" and analysis != "simulate":
            self.err("run.precision", f'"float32" runs the analysis "simulate" only, not {analysis!r}')

        # every point of a factor distinct (so every case is)
        for f in factors:
            points: dict[tuple[Any, ...], int] = {}
            for j in range(f.n):
                point = tuple((type(a.values[j]).__name__, a.values[j]) for a in f.axes)
                if point in points:
                    a = f.axes[0]
                    if len(f.axes) == 1 and a.kind == "values":
                        self.err(f"{a.where}[{j}]", f"repeats the value {a.values[j]!r} of {a.where}[{points[point]}]")
                    else:
                        what = ", ".join(f"{b.path} = {b.values[j]!r}" for b in f.axes)
                        self.err(f.where, f"point {j} ({what}) repeats point {points[point]}")
                    continue
                points[point] = j

        # every path set once
        seen: dict[str, str] = {}
        for f in factors:
            for a in f.axes:
                if a.path in seen:
                    at = f"{f.where}.path" if len(f.axes) == 1 and f.where.startswith("axes[") else f.where
                    self.err(at, f"{a.path!r} is already set by {seen[a.path]}")
                else:
                    seen[a.path] = f.where

        base_ok = base_cfg is not None and not any(p.startswith(("base", "system")) for p, _ in self.errors)
        if base_ok:
            self._check_axis_values(base_cfg, factors)
        else:  # the values' own errors still, beside the base's
            self._check_axis_values(self.invalid_base, factors, own_errors_only=True)
        self.fail_if_errors()
        assert base_cfg is not None

        n_cases = math.prod(f.n for f in factors) * len(seeds)
        table_gb = n_cases * CASE_TABLE_BYTES_PER_CASE / 1e9
        if table_gb > memory_gb:
            self.err(
                "axes",
                f"the design has {n_cases:,} cases ({' x '.join(str(f.n) for f in factors)} x {len(seeds)} "
                f"seeds); its case table alone needs about {table_gb:.3g} GB, more than run.memory_limit_gb = "
                f"{memory_gb:g}; split the sweep into several files",
            )
            self.fail_if_errors()

        configs, overrides, case_seeds = self._expand(base_cfg, factors, seeds)
        self._check_cases(configs, overrides, factors, len(seeds))
        self._check_timeseries(timeseries, configs)
        self._check_memory(ANALYSES[analysis], settings, configs, timeseries, min(chunk_size, len(configs)), memory_gb)
        self.fail_if_errors()

        digest = hashlib.sha256(self.text.encode())
        if base_text is not None:
            digest.update(b"\0base\0" + base_text.encode())
        return SweepSpec(
            text=self.text,
            source=self.source,
            fingerprint=digest.hexdigest(),
            name=name or Path(self.source).stem,
            description=description,
            base=base_cfg,
            base_file=base_file,
            base_text=base_text,
            factors=tuple(factors),
            seeds=tuple(seeds),
            analysis=analysis,
            analysis_settings=settings,
            timeseries=timeseries,
            chunk_size=chunk_size,
            memory_limit_gb=memory_gb,
            memory_limit_given=memory_given,
            precision=self.precision,
            float32_check_cases=self.float32_check_cases,
            float32_rtol=self.float32_rtol,
            case_configs=tuple(configs),
            case_overrides=tuple(overrides),
            case_seeds=tuple(case_seeds),
        )

    def _str(self, path: str, value: Any) -> str:
        if not isinstance(value, str):
            self.err(path, f"must be a string, got {_fmt(value)}")
            return ""
        return value

    # -- base -----------------------------------------------------------------------------
    def _base(self, base: Any, system: Any = None) -> tuple[dict[str, Any] | None, str | None, str | None]:
        """The resolved base scenario (None if invalid; then ``self.invalid_base`` is the merged
        scenario as far as it could be read, for the checks of the axis values)."""
        from towjax.core import registry

        base_file = base_text = None
        self.entry = registry.get(registry.system_of({}))  # until the base names its system
        self.system_known = True  # False: the file names no registered system (nothing to check against)
        if system is not None:  # the top-level key: known before the base is read (issue 30's fuzzing: a
            # base = 3 beside system = "yoon_kim_2012" had the axes checked against the default system)
            if isinstance(system, str) and system in registry.names():
                self.entry = registry.get(system)
            else:
                self.err("system", f"unknown system {_fmt(system)}; choose one of {registry.names()}")
                self.system_known = False
        self.invalid_base: dict[str, Any] = dict(self.entry.configuration.defaults)
        self.invalid_base_paths: set[str] = set()  # the paths of the base's own errors
        if base is None:
            table: dict[str, Any] = {}
        elif isinstance(base, str):
            base_file = base
            p = Path(base) if Path(base).is_absolute() else self.base_dir / base
            try:
                base_text = p.read_text(encoding="utf-8")
            except OSError as exc:
                self.err("base", f"cannot read scenario file {str(p)!r}: {exc.strerror or exc}")
                return None, base_file, None
            try:
                table = tomllib.loads(base_text)
            except tomllib.TOMLDecodeError as exc:
                self.err("base", f"scenario file {base!r} is not valid TOML: {exc}")
                return None, base_file, base_text
        elif isinstance(base, dict):
            table = base
        else:
            self.err("base", f"must be a table of scenario sections or a scenario file name, got {_fmt(base)}")
            return None, None, None
        name = system if system is not None else table.get("system", registry.system_of({}))
        if isinstance(name, str) and name in registry.names():
            self.entry = registry.get(name)
        else:
            self.err("system", f"unknown system {_fmt(name)}; choose one of {registry.names()}")
            self.system_known = False
            return None, base_file, base_text
        cfg = tables.merge(dict(self.entry.configuration.defaults), table)
        if system is not None:  # the top-level key of the sweep file goes into the base scenario
            if "system" in table and table["system"] != system:
                self.err("system", f"is {_fmt(system)} but the base scenario says system = {_fmt(table['system'])}")
            else:
                cfg["system"] = system
        where = f"base ({base_file})" if base_file else "base"
        errors = self.entry.configuration.check(cfg)
        for path, msg in errors:
            at = "system" if path == "system" and system is not None else f"base.{path}"
            self.err(at, msg if not base_file else f"{msg} (in {base_file})")
        self.invalid_base = cfg
        self.invalid_base_paths = {p for p, _ in errors}
        if errors:
            return None, base_file, base_text
        cfg = registry.without_implied_system(cfg)  # case ids of sweeps of the implied system unchanged
        try:
            self.entry.configuration.build_parameters(cfg)
        except ValueError as exc:
            for path, msg in getattr(exc, "errors", [("", str(exc))]):
                self.err(f"base.{path}", f"{msg} ({where})")
                self.invalid_base_paths.add(path)
            return None, base_file, base_text
        return cfg, base_file, base_text

    # -- seeds ----------------------------------------------------------------------------
    def _seeds(self, seeds: Any) -> list[int]:
        from towjax.core.registry import seed_problem

        if seeds is None:
            return [0]
        if isinstance(seeds, list):
            if not seeds:
                self.err("seeds", "is empty; give at least one seed (or leave it out: one seed, 0)")
                return [0]
            out = []
            for i, s in enumerate(seeds):
                problem = seed_problem(s)
                if problem:
                    self.err(f"seeds[{i}]", problem)
                elif s in out:
                    self.err(f"seeds[{i}]", f"repeats seed {s}")
                else:
                    out.append(s)
            return out or [0]
        if isinstance(seeds, dict):
            for k in seeds:
                if k not in ("count", "start"):
                    self.err(f"seeds.{k}", "unknown key; expected count, start")
            count, start = seeds.get("count"), seeds.get("start", 0)
            ok = True
            if not _is_int(count) or count < 1:
                self.err("seeds.count", f"must be an integer >= 1, got {_fmt(count)}")
                ok = False
            if seed_problem(start):
                self.err("seeds.start", seed_problem(start))
                ok = False
            elif ok and seed_problem(start + count - 1):
                self.err("seeds.count", f"the last seed, start + count - 1 = {start + count - 1}, "
                                        f"{seed_problem(start + count - 1)}")  # fmt: skip
                ok = False
            if ok and not self._fits(count, "seeds.count"):  # before the list of seeds is made
                ok = False
            return list(range(start, start + count)) if ok else [0]
        self.err("seeds", f"must be a list of integers or {{count = N, start = 0}}, got {_fmt(seeds)}")
        return [0]

    # -- axes -----------------------------------------------------------------------------
    def _axes(self, axes: Any) -> list[Factor]:
        if axes is None:
            return []
        factors: list[Factor] = []
        if isinstance(axes, dict):
            for key, spec in axes.items():
                if isinstance(spec, dict) and "." not in key and not (set(spec) & _RANGE_KEYS):
                    for sub, subspec in spec.items():  # [axes.towline] length_over_L2 = [...]
                        f = self._table_axis(f"{key}.{sub}", f"axes.{key}.{sub}", subspec)
                        if f:
                            factors.append(f)
                else:
                    where = f'axes."{key}"' if "." in key else f"axes.{key}"
                    f = self._table_axis(key, where, spec)
                    if f:
                        factors.append(f)
            return factors
        if not isinstance(axes, list):
            self.err("axes", f"must be an array of tables [[axes]] or a table [axes], got {_fmt(axes)}")
            return []
        for i, entry in enumerate(axes):
            where = f"axes[{i}]"
            if not isinstance(entry, dict):
                self.err(where, f"must be a table, got {_fmt(entry)}")
                continue
            if "zip" in entry:
                f = self._zip(entry, where)
            elif "sample" in entry:
                f = self._sample(entry, where)
            else:
                ax = self._axis(entry, where)
                f = Factor((ax,), where) if ax else None
            if f:
                factors.append(f)
        return factors

    def _table_axis(self, path: str, where: str, spec: Any) -> Factor | None:
        if isinstance(spec, list):
            ax = self._axis({"path": path, "values": spec}, where, values_where=where)
        elif isinstance(spec, dict):
            scale = spec.get("scale", "linear")
            body = {k: v for k, v in spec.items() if k != "scale"}
            if scale == "log":
                ax = self._axis({"path": path, "logrange": body}, where, range_where=where)
            elif scale == "linear":
                ax = self._axis({"path": path, "range": body}, where, range_where=where)
            else:
                self.err(f"{where}.scale", f"must be 'linear' or 'log', got {_fmt(scale)}")
                return None
        else:
            self.err(where, f"must be a list of values or a range {{start, stop, num}}, got {_fmt(spec)}")
            return None
        return Factor((ax,), where) if ax else None

    def _path(self, entry: dict[str, Any], where: str) -> str | None:
        path = entry.get("path")
        if path is None:
            self.err(f"{where}.path", "missing; give the scenario path SECTION.KEY, e.g. towline.length_over_L2")
            return None
        if not isinstance(path, str):
            self.err(f"{where}.path", f"must be a string SECTION.KEY, got {_fmt(path)}")
            return None
        parts = path.split(".")
        if len(parts) != 2 or not all(parts):
            self.err(f"{where}.path", f"must be SECTION.KEY, e.g. towline.length_over_L2, got {path!r}")
            return None
        if not self.system_known:
            return path  # no system to ask whether the path exists (the system's error is reported)
        probe = {parts[0]: {parts[1]: _probe(path, self.entry.name)}}
        errs = [m for p, m in self.entry.configuration.check(probe) if p in (path, parts[0])]
        if any(m.startswith(("unknown section", "unknown key")) for m in errs):
            self.err(f"{where}.path", f"{path!r}: {errs[0]}")
            return None
        return path

    def _axis(
        self, entry: dict[str, Any], where: str, values_where: str | None = None, range_where: str | None = None
    ) -> Axis | None:
        for k in entry:
            if k not in _AXIS_KEYS | {"zip", "sample"}:
                self.err(f"{where}.{k}", "unknown key; expected path and one of values, range, logrange")
        path = self._path(entry, where)
        given = [k for k in ("values", "range", "logrange") if k in entry]
        if len(given) != 1:
            self.err(where, "give exactly one of values = [...], range = {start, stop, num}, "
                     "logrange = {start, stop, num}" + (f" (got {', '.join(given)})" if given else ""))  # fmt: skip
            return None
        kind = given[0]
        if kind == "values":
            at = values_where or f"{where}.values"
            values = self._values(entry["values"], at, path)
        else:
            at = range_where or f"{where}.{kind}"
            values = self._range(entry[kind], at, path, log=(kind == "logrange"))
        if path is None or values is None:
            return None
        return Axis(path, tuple(values), at, kind)

    def _values(self, values: Any, where: str, path: str | None) -> list[Any] | None:
        if not isinstance(values, list):
            self.err(where, f"must be a list of values, got {_fmt(values)}")
            return None
        if not values:
            self.err(where, "is empty; an axis needs at least one value")
            return None
        out, ok, good = [], True, []
        for j, v in enumerate(values):
            if isinstance(v, float) and not math.isfinite(v):
                self.err(f"{where}[{j}]", f"must be finite, got {_fmt(v)}")
                ok = False
            elif isinstance(v, dict | list):
                self.err(f"{where}[{j}]", f"must be a number, string or boolean, got {_fmt(v)}")
                ok = False
            elif path in integer_paths(self.entry.name) and isinstance(v, float) and not float(v).is_integer():
                self.err(f"{where}[{j}]", f"{path} takes integers, got {_fmt(v)} (not rounded or truncated)")
                ok = False
            else:
                out.append(canonical_value(path or "", v, integer_paths(self.entry.name)))
                good.append((j, out[-1]))
        if not ok and path is not None:
            # the axis is dropped; its other values' own errors still, beside these (every problem at once)
            for j, v in good:
                for p, m in self._own_errors(self.invalid_base, path, v):
                    self.err(f"{where}[{j}]", f"{path} = {v!r}: {m}" if p == path else f"{path} = {v!r} makes {p}: {m}")
        return out if ok else None

    def _range(self, spec: Any, where: str, path: str | None, *, log: bool) -> list[Any] | None:
        if not isinstance(spec, dict):
            self.err(where, f"must be a table {{start, stop, num}}, got {_fmt(spec)}")
            return None
        for k in spec:
            if k not in {"start", "stop", "num"}:
                self.err(f"{where}.{k}", "unknown key; expected start, stop, num")
        ok = True
        for k in ("start", "stop"):
            v = spec.get(k)
            if v is None:
                self.err(f"{where}.{k}", "missing")
                ok = False
            elif not _is_number(v):
                self.err(f"{where}.{k}", f"must be a number, got {_fmt(v)}")
                ok = False
            elif not math.isfinite(v):
                self.err(f"{where}.{k}", f"must be finite, got {_fmt(v)}")
                ok = False
            elif log and v <= 0:
                self.err(f"{where}.{k}", f"a log range needs start and stop > 0, got {_fmt(v)}")
                ok = False
        num = spec.get("num")
        if num is None:
            self.err(f"{where}.num", "missing; the number of values")
            ok = False
        elif not _is_int(num):
            self.err(f"{where}.num", f"must be an integer, got {_fmt(num)}")
            ok = False
        elif num < 1:
            self.err(f"{where}.num", f"is {num}: an empty axis; give num >= 1")
            ok = False
        elif not self._fits(num, f"{where}.num"):
            ok = False
        if not ok:
            return None
        start, stop = float(spec["start"]), float(spec["stop"])
        if num > 1 and start == stop:
            self.err(where, f"start equals stop ({start:g}) with num = {num}: every value would repeat")
            return None
        if log:
            vals = np.geomspace(start, stop, num)
        else:
            vals = np.linspace(start, stop, num)
        vals[0], vals[-1] = start, stop  # exact end points
        return self._typed(path, vals.tolist(), where, rounding=False)

    def _typed(self, path: str | None, vals: list[float], where: str, *, rounding: bool) -> list[Any] | None:
        if path not in integer_paths(self.entry.name):
            return [float(v) for v in vals]
        out = []
        for v in vals:
            r = round(v)
            if not rounding and abs(v - r) > 1e-9 * max(1.0, abs(v)):
                self.err(where, f"{path} takes integers; this range gives {v:g} (choose start, stop and num "
                         "so the steps are whole numbers)")  # fmt: skip
                return None
            out.append(int(r))
        if not rounding and len(set(out)) != len(out):
            self.err(where, f"{path} takes integers; this range repeats values {out}")
            return None
        return out

    def _zip(self, entry: dict[str, Any], where: str) -> Factor | None:
        for k in entry:
            if k != "zip":
                self.err(f"{where}.{k}", "unknown key; a zipped group has only zip = [{path, values}, ...]")
        members = entry["zip"]
        if not isinstance(members, list) or not members:
            self.err(f"{where}.zip", f"must be a non-empty list of axes {{path, values | range | logrange}}, got "
                     f"{_fmt(members)}")  # fmt: skip
            return None
        axes = []
        for j, m in enumerate(members):
            w = f"{where}.zip[{j}]"
            if not isinstance(m, dict):
                self.err(w, f"must be a table {{path, values}}, got {_fmt(m)}")
                continue
            if "zip" in m or "sample" in m:
                self.err(w, "zipped groups and random designs cannot be nested in a zip")
                continue
            ax = self._axis(m, w)
            if ax:
                axes.append(ax)
        if len(axes) != len(members):
            return None
        lengths = {len(a.values) for a in axes}
        if len(lengths) > 1:
            self.err(f"{where}.zip", "zipped axes must have equal lengths, got "
                     + ", ".join(f"{a.path}: {len(a.values)}" for a in axes))  # fmt: skip
            return None
        return Factor(tuple(axes), where)

    def _sample(self, entry: dict[str, Any], where: str) -> Factor | None:
        for k in entry:
            if k not in _SAMPLE_KEYS:
                self.err(f"{where}.{k}", f"unknown key; a random design has {sorted(_SAMPLE_KEYS)}")
        sampler = entry.get("sample")
        ok = True
        if sampler not in _SAMPLERS:
            self.err(f"{where}.sample", f"must be one of {list(_SAMPLERS)}, got {_fmt(sampler)}")
            ok = False
        n = entry.get("n")
        if not _is_int(n):
            self.err(f"{where}.n", f"must be an integer (the number of points), got {_fmt(n)}")
            ok = False
        elif n < 1:
            self.err(f"{where}.n", f"is {n}: an empty design; give n >= 1")
            ok = False
        elif not self._fits(n, f"{where}.n"):
            ok = False
        seed = entry.get("seed", 0)
        if not _is_int(seed) or seed < 0:
            self.err(f"{where}.seed", f"must be an integer >= 0, got {_fmt(seed)}")
            ok = False
        scramble = entry.get("scramble", True)
        if not isinstance(scramble, bool):
            self.err(f"{where}.scramble", f"must be true or false, got {_fmt(scramble)}")
            ok = False
        ranges = entry.get("ranges")
        if not isinstance(ranges, list) or not ranges:
            self.err(f"{where}.ranges", "must be a non-empty list of {path, start, stop[, scale]}, got "
                     f"{_fmt(ranges)}")  # fmt: skip
            return None
        bounds = []
        for j, r in enumerate(ranges):
            w = f"{where}.ranges[{j}]"
            if not isinstance(r, dict):
                self.err(w, f"must be a table {{path, start, stop}}, got {_fmt(r)}")
                ok = False
                continue
            for k in r:
                if k not in _SAMPLE_RANGE_KEYS:
                    self.err(f"{w}.{k}", f"unknown key; expected {sorted(_SAMPLE_RANGE_KEYS)}")
            path = self._path(r, w)
            scale = r.get("scale", "linear")
            if scale not in ("linear", "log"):
                self.err(f"{w}.scale", f"must be 'linear' or 'log', got {_fmt(scale)}")
                ok = False
            lo_hi = []
            for k in ("start", "stop"):
                v = r.get(k)
                if not _is_number(v):
                    self.err(f"{w}.{k}", "missing" if v is None else f"must be a number, got {_fmt(v)}")
                elif not math.isfinite(v):
                    self.err(f"{w}.{k}", f"must be finite, got {_fmt(v)}")
                elif scale == "log" and v <= 0:
                    self.err(f"{w}.{k}", f"a log scale needs start and stop > 0, got {_fmt(v)}")
                else:
                    lo_hi.append(float(v))
                    continue
                ok = False
            if len(lo_hi) == 2 and lo_hi[0] >= lo_hi[1]:
                self.err(w, f"start must be < stop, got start = {lo_hi[0]:g}, stop = {lo_hi[1]:g}")
                ok = False
            if path is None:
                ok = False
            bounds.append((path, lo_hi, scale, w))
        if not ok:
            return None
        from scipy.stats import qmc

        d = len(bounds)
        if sampler == "sobol":
            engine = qmc.Sobol(d, scramble=scramble, seed=seed)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "balance properties" for n != 2^k
                unit = engine.random(n)
        else:
            engine = qmc.LatinHypercube(d, scramble=scramble, seed=seed)
            unit = engine.random(n)
        axes = []
        for k, (path, (lo, hi), scale, w) in enumerate(bounds):
            u = unit[:, k]
            vals = np.exp(np.log(lo) + u * (np.log(hi) - np.log(lo))) if scale == "log" else lo + u * (hi - lo)
            typed = self._typed(path, vals.tolist(), w, rounding=True)
            ends = self._typed(path, [lo, hi], w, rounding=True)
            if typed is None or ends is None:
                return None
            axes.append(Axis(path, tuple(typed), w, sampler, (ends[0], ends[1])))
        return Factor(tuple(axes), where)

    def _fits(self, n: int, where: str) -> bool:
        """False (with an error) when ``n`` cases alone would overflow the case table's memory."""
        gb = n * CASE_TABLE_BYTES_PER_CASE / 1e9
        if gb > self.memory_gb:
            self.err(where, f"is {n:,}: that many cases need about {gb:.3g} GB for the case table alone, more "
                     f"than run.memory_limit_gb = {self.memory_gb:g}; split the sweep into several files")  # fmt: skip
            return False
        return True

    # -- analysis, output, run ------------------------------------------------------------
    def _analysis(self, table: Any, registry: dict[str, Any]) -> tuple[str, dict[str, Any]]:
        if not isinstance(table, dict):
            self.err("analysis", f"must be a table with kind = ..., got {_fmt(table)}")
            return "simulate", {}
        kind = table.get("kind", "simulate")
        if kind not in registry:
            self.err("analysis.kind", f"unknown analysis {kind!r}; choose one of {sorted(registry)}")
            return "simulate", {}
        settings = {k: v for k, v in table.items() if k != "kind"}
        if not self.system_known:
            return kind, settings
        for path, msg in registry[kind].check_settings(self.entry, settings):
            self.err(f"analysis.{path}", msg)
        return kind, settings

    def _output(self, table: Any) -> TimeseriesSpec | None:
        CHANNEL_COLUMNS = self.entry.system_type.channels  # noqa: N806

        if not isinstance(table, dict):
            self.err("output", f"must be a table, got {_fmt(table)}")
            return None
        for k in table:
            if k != "timeseries":
                self.err(f"output.{k}", "unknown key; expected timeseries")
        ts = table.get("timeseries", False)
        all_channels = tuple(CHANNEL_COLUMNS)
        if ts is False:
            return None
        if ts is True:
            return TimeseriesSpec(None, all_channels)
        if not isinstance(ts, dict):
            self.err("output.timeseries", f"must be false, true or {{every_s = 10}}, got {_fmt(ts)}")
            return None
        for k in ts:
            if k not in ("every_s", "channels"):
                self.err(f"output.timeseries.{k}", "unknown key; expected every_s, channels")
        every = ts.get("every_s")
        if every is not None and (not _is_number(every) or not math.isfinite(every) or every <= 0):
            self.err("output.timeseries.every_s", f"must be a number > 0 [s], got {_fmt(every)}")
            every = None
        channels = ts.get("channels", list(all_channels))
        if not isinstance(channels, list) or not channels:
            self.err("output.timeseries.channels", f"must be a non-empty list of channel names, got {_fmt(channels)}")
            channels = list(all_channels)
        for j, c in enumerate(channels):
            if c not in CHANNEL_COLUMNS and self.system_known:
                self.err(f"output.timeseries.channels[{j}]", f"unknown channel {c!r}; choose from {list(all_channels)}")
        channels = [c for c in all_channels if c in channels]
        return TimeseriesSpec(float(every) if every is not None else None, tuple(channels))

    def _run(self, table: Any) -> tuple[int, float, bool]:
        if not isinstance(table, dict):
            self.err("run", f"must be a table, got {_fmt(table)}")
            table = {}
        keys = ("chunk_size", "memory_limit_gb", "work_limit", "precision", "float32_check_cases", "float32_rtol")
        for k in table:
            if k not in keys:
                self.err(f"run.{k}", f"unknown key; expected {', '.join(keys)}")
        self._precision(table)
        work = table.get("work_limit", DEFAULT_WORK_LIMIT)
        if not _is_number(work) or not math.isfinite(work) or work <= 0:
            self.err("run.work_limit", f"must be a number > 0 [state elements x steps per case], got {_fmt(work)}")
            work = DEFAULT_WORK_LIMIT
        self.work_limit = float(work)
        chunk = table.get("chunk_size", DEFAULT_CHUNK_SIZE)
        where = "run.chunk_size"
        if self.chunk_size_override is not None:
            chunk, where = self.chunk_size_override, "--chunk-size"
        if not _is_int(chunk) or chunk < 1:
            self.err(where, f"must be an integer >= 1, got {_fmt(chunk)}")
            chunk = DEFAULT_CHUNK_SIZE
        self.chunk_where = where
        given = "memory_limit_gb" in table
        mem = table.get("memory_limit_gb", default_memory_limit_gb())
        if not _is_number(mem) or not math.isfinite(mem) or mem <= 0:
            self.err("run.memory_limit_gb", f"must be a number > 0 [GB], got {_fmt(mem)}")
            mem = default_memory_limit_gb()
        return int(chunk), float(mem), given

    def _precision(self, table: dict[str, Any]) -> None:
        """``run.precision`` and its float32 agreement check's settings (``self.precision``,
        ``float32_check_cases``, ``float32_rtol``), each bad value named with its field."""
        self.precision, self.float32_check_cases, self.float32_rtol = "float64", DEFAULT_FLOAT32_CHECK_CASES, \
            DEFAULT_FLOAT32_RTOL
        precision = table.get("precision", "float64")
        if precision not in PRECISIONS:
            self.err("run.precision", f"must be one of {list(PRECISIONS)}, got {_fmt(precision)}")
        else:
            self.precision = precision
        n = table.get("float32_check_cases", DEFAULT_FLOAT32_CHECK_CASES)
        if not _is_int(n) or n < 1:
            self.err("run.float32_check_cases", f"must be an integer >= 1 (cases run in both precisions), got "
                     f"{_fmt(n)}")  # fmt: skip
        else:
            self.float32_check_cases = n
        rtol = table.get("float32_rtol", DEFAULT_FLOAT32_RTOL)
        if not _is_number(rtol) or not math.isfinite(rtol) or not 0 < rtol < 1:
            self.err("run.float32_rtol", f"must be a number in (0, 1) (relative agreement of the metrics), got "
                     f"{_fmt(rtol)}")  # fmt: skip
        else:
            self.float32_rtol = float(rtol)
        if precision == "float64":  # settings of a check that would not run: a mistake, not ignored
            for k in ("float32_check_cases", "float32_rtol"):
                if k in table:
                    self.err(f"run.{k}", 'applies only with run.precision = "float32"')

    # -- value checks ---------------------------------------------------------------------
    def _check_axis_values(self, base: dict[str, Any], factors: list[Factor], own_errors_only: bool = False) -> None:
        """Each axis value on the (valid) base: scenario checks for every value, the parameter
        checks (build_system) for the extremes of numeric axes and every non-numeric value.
        ``own_errors_only`` (an invalid base): only the values' own errors (``_own_errors``), nothing built.
        A zipped group's values are checked together, point by point (``_check_zip_points``): its
        members set keys that a rule ties together (e.g. the towed barge's two bridle legs, given
        both or neither), so a member alone on the base may break a rule that the point keeps."""
        for f in factors:
            if len(f.axes) > 1 and all(a.bounds is None for a in f.axes):
                self._check_zip_points(base, f, own_errors_only)
                continue
            for a in f.axes:
                if a.bounds is not None:
                    # a random design: its range's ends (every point lies between them)
                    checks = [(f"{a.where}.start", a.bounds[0]), (f"{a.where}.stop", a.bounds[1])]
                    to_build = set(a.bounds)
                elif all(_is_number(v) for v in a.values):
                    lo, hi = min(a.values), max(a.values)
                    to_build = {lo, hi}
                    checks = [(self._value_where(a, j), v) for j, v in enumerate(a.values)]
                    if len(a.values) > _MAX_CHECKED_VALUES:
                        # the scenario rules are signs, bounds and finiteness: the extremes decide
                        checks = [(self._value_where(a, a.values.index(v)), v) for v in sorted(to_build)]
                else:
                    checks = [(self._value_where(a, j), v) for j, v in enumerate(a.values)]
                    to_build = None
                for where, v in checks:
                    try:
                        cfg = tables.set_path(base, a.path, v)
                    except ConfigError:  # an invalid base whose section is not a table
                        continue
                    errs = self._own_errors(base, a.path, v) if own_errors_only else self.entry.configuration.check(cfg)
                    for p, m in errs:
                        self.err(where, f"{a.path} = {v!r}: {m}" if p == a.path else f"{a.path} = {v!r} makes {p}: {m}")
                    if not errs and not own_errors_only and (to_build is None or v in to_build):
                        try:
                            self.entry.configuration.build_parameters(cfg)
                        except ValueError as exc:
                            for p, m in getattr(exc, "errors", [("", str(exc))]):
                                self.err(where, f"{a.path} = {v!r} gives {p}: {m}")

    def _check_zip_points(self, base: dict[str, Any], f: Factor, own_errors_only: bool) -> None:
        """A zipped group's points on the base, every member set at once: the scenario checks for
        every point (at most ``_MAX_CHECKED_VALUES``, then the points that hold a member's extreme),
        the parameter checks for the points that hold a numeric member's extreme (or every point
        where a member is not numeric). Errors name the point and all its members' values."""
        n = f.n
        numeric = [a for a in f.axes if all(_is_number(v) for v in a.values)]
        extremes: set[int] = set()
        for a in numeric:
            extremes |= {a.values.index(min(a.values)), a.values.index(max(a.values))}
        to_build = set(range(n)) if len(numeric) < len(f.axes) else extremes
        points = range(n) if n <= _MAX_CHECKED_VALUES else sorted(extremes | to_build)
        for j in points:
            values = {a.path: a.values[j] for a in f.axes}
            what = ", ".join(f"{p} = {v!r}" for p, v in values.items())
            where = f"{f.where} (point {j}: {what})"
            try:
                cfg = base
                for p, v in values.items():
                    cfg = tables.set_path(cfg, p, v)
            except ConfigError:  # an invalid base whose section is not a table
                continue
            errs = self._own_errors_of(base, values) if own_errors_only else self.entry.configuration.check(cfg)
            for p, m in errs:
                self.err(where, f"{p}: {m}")
            if not errs and not own_errors_only and j in to_build:
                try:
                    self.entry.configuration.build_parameters(cfg)
                except ValueError as exc:
                    for p, m in getattr(exc, "errors", [("", str(exc))]):
                        self.err(where, f"gives {p}: {m}")

    def _own_errors(self, base: dict[str, Any], path: str, value: Any) -> list[tuple[str, str]]:
        """``_own_errors_of`` for one value."""
        return self._own_errors_of(base, {path: value})

    def _own_errors_of(self, base: dict[str, Any], values: dict[str, Any]) -> list[tuple[str, str]]:
        """The scenario check's errors of ``values`` ({path: value}, set together) on ``base`` that
        are the values' own: those at one of the paths, and those at a path where the base alone
        has no error (a rule across keys that a value breaks, e.g. yoon_kim_2012's towline.length_m
        against initial.tow_point_distance_m), so that an invalid base hides none of them (issue
        30). Empty where the base's section of a path is not a table, or the file names no
        registered system."""
        if not self.system_known:
            return []
        try:
            cfg = base
            for path, value in values.items():
                cfg = tables.set_path(cfg, path, value)
        except ConfigError:
            return []
        bad = self.invalid_base_paths

        def the_base_s(p: str) -> bool:
            return any(b == p or p.startswith(b + ".") or b.startswith(p + ".") for b in bad)

        return [(p, m) for p, m in self.entry.configuration.check(cfg) if p in values or not the_base_s(p)]

    @staticmethod
    def _value_where(a: Axis, j: int) -> str:
        if a.kind == "values":
            return f"{a.where}[{j}]"
        if a.kind in ("range", "logrange"):
            n = len(a.values)
            return f"{a.where}.start" if j == 0 else f"{a.where}.stop" if j == n - 1 else f"{a.where} (value {j})"
        return f"{a.where} (point {j})"

    def _expand(
        self, base: dict[str, Any], factors: list[Factor], seeds: list[int]
    ) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[int]]:
        configs, overrides, case_seeds = [], [], []
        index_sets = [range(f.n) for f in factors]
        for combo in itertools.product(*index_sets):
            ov: dict[str, Any] = {}
            for f, i in zip(factors, combo, strict=True):
                for a in f.axes:
                    ov[a.path] = a.values[i]
            # sections are tables of scalars: a copy of each table is a deep copy, ~50x faster
            cfg = {k: dict(t) if isinstance(t, dict) else copy.deepcopy(t) for k, t in base.items()}
            for path, v in ov.items():
                section, key = path.split(".")
                cfg.setdefault(section, {})[key] = v
            for s in seeds:
                configs.append(cfg)
                overrides.append(ov)
                case_seeds.append(s)
        return configs, overrides, case_seeds

    def _check_cases(
        self, configs: list[dict[str, Any]], overrides: list[dict[str, Any]], factors: list[Factor], n_seeds: int
    ) -> None:
        """Combinations the per-axis checks cannot see (e.g. metrics.window_start_s vs t_end_s).
        In a design of more than ``_MAX_CHECKED_CASES`` combinations each single numeric axis
        takes part with its extremes only (as in ``_check_axis_values``: the scenario rules are
        signs, bounds and finiteness), so a large grid checks its corners, not every point."""
        if len({a for ov in overrides[:1] for a in ov}) < 2:
            return
        reduce = math.prod(f.n for f in factors) > _MAX_CHECKED_CASES
        points: list[list[int]] = []
        for f in factors:
            vals = f.axes[0].values
            if reduce and len(f.axes) == 1 and all(_is_number(v) for v in vals):
                points.append(sorted({vals.index(min(vals)), vals.index(max(vals))}))
            else:
                points.append(list(range(f.n)))
        sizes = [f.n for f in factors]
        todo = []
        for combo in itertools.product(*points):
            i = 0
            for j, size in zip(combo, sizes, strict=True):
                i = i * size + j
            todo.append(i * n_seeds)  # seed repeats share the config
        bad = 0
        for i in todo:
            cfg, ov = configs[i], overrides[i]
            errs = self.entry.configuration.check(cfg)
            if errs:
                bad += 1
                if bad <= _MAX_LISTED_CASE_ERRORS:
                    combo = ", ".join(f"{p} = {v!r}" for p, v in ov.items())
                    for p, m in errs:
                        self.err(f"axes (case {i}: {combo})", f"{p}: {m}")
        if bad > _MAX_LISTED_CASE_ERRORS:
            self.err("axes", f"... and {bad - _MAX_LISTED_CASE_ERRORS} more invalid combinations")

    def _check_timeseries(self, ts: TimeseriesSpec | None, configs: list[dict[str, Any]]) -> None:
        if ts is None or ts.every_s is None:
            return
        for save_dt in sorted({float(c["simulation"]["save_dt_s"]) for c in configs}):
            k = ts.every_s / save_dt
            if abs(k - round(k)) > 1e-9 * max(1.0, k) or round(k) < 1:
                self.err(
                    "output.timeseries.every_s",
                    f"must be a whole multiple of simulation.save_dt_s = {save_dt:g}, got {ts.every_s:g}",
                )

    def _check_memory(
        self, analysis: Any, settings: dict[str, Any], configs: list[dict[str, Any]], ts: TimeseriesSpec | None,
        chunk: int, limit_gb: float,
    ) -> None:  # fmt: skip
        """One chunk of the most demanding structural group must fit: a representative case of each
        group (static paths and simulation options) is built and its memory read from
        ``jax.eval_shape`` of the analysis (``Analysis.bytes_per_case``), nothing compiled."""
        worst, worst_cfg = 0, None
        seen: set[Any] = set()
        static = self.entry.configuration.static_paths
        for cfg in configs:
            sim = cfg.get("simulation")
            try:  # a tuple of the scalars: hashing it is ~20x faster than a JSON text per case
                key: Any = (tuple(sorted(sim.items())) if isinstance(sim, dict) else sim,
                            tuple(_get(cfg, p) for p in static))  # fmt: skip
                hash(key)
            except TypeError:
                key = json.dumps([sim, [_get(cfg, p) for p in static]], sort_keys=True, default=str)
            if key in seen:
                continue
            seen.add(key)
            try:
                if analysis.parameters_only:  # no initial state to build (nor its compilation)
                    from towjax.core.registry import Case

                    case = Case(self.entry.configuration.build_parameters(cfg), None, None, 0.0, cfg)
                else:
                    case = self.entry.configuration.build_case(cfg, 0)
            except ValueError:
                continue  # reported by the case checks
            if not analysis.parameters_only:  # the work limit of one run (issue 16), before any compilation
                from towjax.core.registry import work_problem

                problem = work_problem(case.initial_state, case.options, self.work_limit, "run.work_limit")
                if problem:
                    static = ", ".join(f"{p} = {_get(cfg, p)!r}" for p in self.entry.configuration.static_paths)
                    self.err("run.work_limit", f"a case ({static}): {problem}")
                    continue
            try:
                b = analysis.bytes_per_case(case, settings, ts)
            except (ValueError, TypeError, ArithmeticError) as exc:  # a case its system cannot trace: refused
                static = ", ".join(f"{p} = {_get(cfg, p)!r}" for p in self.entry.configuration.static_paths)
                self.err("axes" if self.axis_paths_given else "base", f"a case ({static}) cannot be traced for "
                         f"its memory estimate: {type(exc).__name__}: {exc}")  # fmt: skip
                continue
            if b > worst:
                worst, worst_cfg = b, cfg
        need_gb = (chunk * worst + len(configs) * CASE_TABLE_BYTES_PER_CASE) / 1e9 + PROCESS_BASELINE_GB
        if worst_cfg is not None and need_gb > limit_gb:
            sim = worst_cfg["simulation"]
            self.err(
                self.chunk_where,
                f"a chunk of {chunk} cases needs about {need_gb:.3g} GB ({worst / 1e6:.3g} MB per case for "
                f"t_end_s = {sim['t_end_s']:g} saved every {sim['save_dt_s']:g} s, plus "
                f"{PROCESS_BASELINE_GB:g} GB for the process), more than run.memory_limit_gb = {limit_gb:g}; "
                "lower the chunk size, save less often (simulation.save_dt_s) or raise the limit",
            )


def _get(config: dict[str, Any], path: str) -> Any:
    """The value at dotted ``path`` of a configuration, or None."""
    node: Any = config
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


# the memory a worker process takes before any chunk (JAX, XLA, the compiled programs)
PROCESS_BASELINE_GB = 1.0


def default_memory_limit_gb() -> float:
    """Half of this machine's physical memory [GB] (8 GB where it cannot be read)."""
    try:
        return 0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 1e9
    except (ValueError, OSError, AttributeError):
        return 8.0


def _probe(path: str, system: str) -> Any:
    """A value of the right kind for ``path``, to ask the system's check whether the path exists."""
    return 1 if path in integer_paths(system) else 1.0
