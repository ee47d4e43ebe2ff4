"""The case table of a sweep: one row per case, a stable id per case, structural groups, chunks.

- ``case_id``: the first 16 hex digits of the sha256 of the canonical JSON of the case's resolved
  inputs (the full scenario after defaults, base and axes, numbers as floats except integer
  paths, keys sorted) and its seed. The same inputs give the same id in any sweep, any order and
  any chunking. "Resolved" is as the system's builder (``towjax.api.resolve``) has it: values that come from a
  preset (a hull's derivatives, the propeller's diameter, the default G1) are not expanded, so
  stating a preset's own value explicitly makes a different id for the same physics.
- Input columns: every key of the resolved scenario, named ``SECTION_KEY`` with the unit
  appended where the key does not already end with one (``tug_length_m``,
  ``towline_length_over_L2``, ``autopilot_G2_s``); units in ``input_units``.
- Groups: cases that share their static structure (the system, the values of its registry
  entry's ``static_paths`` such as the towline node count, the simulation options, the analysis
  and the saved time series), so one compiled program serves the whole group. Named
  ``N<nodes>-<hash>`` for the tug-towline-barge system (the static values then a hash).
- Chunks: each group's cases in design order, ``chunk_size`` at a time; every chunk of a group
  has the same shape ``min(chunk_size, group size)`` (the last one is padded by the engine).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

import pandas as pd

from towjax.sweep.spec import SweepSpec, canonical_value, integer_paths
from towjax.sweep.spec import _get as _get

ID_HEX_DIGITS = 16

# key -> (unit, suffix to append to the column name); keys whose names already carry their unit
# (``_deg``, ``_s``, ``_mps``, ``_knots``, ``_over_L2``) or are text/flags are handled below
_KEY_UNITS: dict[str, tuple[str, str]] = {
    "length": ("m", "_m"),
    "breadth": ("m", "_m"),
    "draft": ("m", "_m"),
    "diameter": ("m", "_m"),
    "volume": ("m^3", "_m3"),
    "area": ("m^2", "_m2"),
    "mass_per_length": ("kg/m", "_kgpm"),
    "rho": ("kg/m^3", "_kgpm3"),
    "rpm": ("1/min", ""),
}
_SUFFIX_UNITS = (
    ("_deg_per_s", "deg/s"),
    ("_deg", "deg"),
    ("_mps", "m/s"),
    ("_knots", "kn"),
    ("_s", "s"),
)


def input_column(path: str) -> str:
    """Column name of scenario ``path`` (``tug.length`` -> ``tug_length_m``)."""
    section, key = path.split(".")
    return f"{section}_{key}{_KEY_UNITS.get(key, ('', ''))[1]}"


def input_units(path: str, value: Any = None, integers: frozenset[str] = frozenset()) -> str:
    """Unit of scenario ``path``: SI or as its name says; '-' for ratios and coefficients,
    'text', 'bool' or 'count' for presets and solver names, flags and integers."""
    key = path.split(".")[1]
    if key in _KEY_UNITS:
        return _KEY_UNITS[key][0]
    if path in integers:
        return "count"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, str):
        return "text"
    for suffix, unit in _SUFFIX_UNITS:
        if key.endswith(suffix):
            return unit
    return "-"


def canonical_config(
    config: dict[str, dict[str, Any]], integers: frozenset[str] | None = None
) -> dict[str, dict[str, Any]]:
    """``config`` with numbers normalised as ``canonical_value`` (what ids are hashed from);
    ``integers``: the system's integer paths (default: those of the system the config names)."""
    if integers is None:
        from towjax.core import registry

        integers = integer_paths(registry.system_of(config))
    return {
        s: {k: canonical_value(f"{s}.{k}", v, integers) for k, v in t.items()} if isinstance(t, dict) else t
        for s, t in config.items()
    }


def canonical_json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False, ensure_ascii=True)


def case_id(config: dict[str, dict[str, Any]], seed: int, integers: frozenset[str] | None = None) -> str:
    """Stable id of a case: hash of its resolved inputs and seed (see module docstring);
    ``integers`` as in ``canonical_config``."""
    text = canonical_json({"scenario": canonical_config(config, integers), "seed": int(seed)})
    return hashlib.sha256(text.encode()).hexdigest()[:ID_HEX_DIGITS]


def structure(config: dict[str, dict[str, Any]], spec: SweepSpec) -> dict[str, Any]:
    """What fixes the compiled program of a case: the system, the values of its static paths
    (``towline_nodes`` for ``towline.nodes``; a default taken from the entry's default
    configuration or preset when the case leaves it out), simulation options, analysis and saved
    time series."""
    from towjax.core import registry

    entry = registry.get(spec.system)
    static = {p.replace(".", "_"): _static_value(entry, config, p) for p in entry.configuration.static_paths}
    ts = spec.timeseries
    return {
        "system": spec.system,
        **static,
        "simulation": canonical_config({"simulation": config["simulation"]})["simulation"],
        "analysis": spec.analysis,
        "analysis_settings": spec.analysis_settings,
        "timeseries": None if ts is None else {"every_s": ts.every_s, "channels": list(ts.channels)},
    }


def _static_value(entry: Any, config: dict[str, Any], path: str) -> Any:
    value = _get(config, path)
    if value is None:
        value = _get(dict(entry.configuration.defaults), path)
    if value is None:
        value = entry.configuration.static_defaults.get(path)
    return int(value) if path in entry.configuration.integer_paths and value is not None else value


def group_name(struct: dict[str, Any]) -> str:
    """``<label>-<digest>`` of a group's structure: the label the system's entry gives
    (``SystemEntry.outputs.group_label``, default the system's name), the first 8 hex digits of the
    structure's SHA-256."""
    from towjax.core import registry

    digest = hashlib.sha256(canonical_json(struct).encode()).hexdigest()[:8]
    name = struct.get("system")
    entry = registry.get(name) if isinstance(name, str) and name in registry.names() else None
    label_of = entry.outputs.group_label if entry is not None else None
    label = label_of(struct) if label_of is not None else name or "group"
    return f"{label}-{digest}"


@dataclass(frozen=True)
class CaseTable:
    """``frame``: one row per case in design order (``case_index``, ``case_id``, ``group``,
    ``seed``, then the input columns); ``configs`` the resolved scenario of each case;
    ``groups`` group name -> structure; ``units`` column -> unit of the input columns."""

    frame: pd.DataFrame
    configs: tuple[dict[str, dict[str, Any]], ...]
    groups: dict[str, dict[str, Any]]
    units: dict[str, str]
    paths: dict[str, str]  # column -> scenario path


def _from_base(spec: SweepSpec) -> bool:
    """Whether every case is the base with exactly the axis paths set (as ``spec._expand`` makes
    them): then the columns and ids of the other paths need no per-case work."""
    paths = set(spec.axis_paths)
    if len(spec.case_overrides) != len(spec.case_configs) or not spec.case_configs:
        return False
    first = spec.case_overrides[0]
    return set(first) == paths and all(len(ov) == len(paths) for ov in spec.case_overrides)


def _case_ids_from_base(spec: SweepSpec, integers: frozenset[str]) -> list[str]:
    """``case_id`` of every case of a ``_from_base`` sweep, from one canonical JSON text of the
    first case with the axis values and seed left as slots (the same text, so the same ids, as
    ``case_id``: keys sorted, values as ``canonical_json`` writes them), filled per case."""
    axis = list(spec.axis_paths)
    slot = "\x00towjax-slot-{}\x00"
    config = canonical_config(spec.case_configs[0], integers)
    for k, path in enumerate(axis):
        section, key = path.split(".")
        config[section][key] = slot.format(k)
    text = canonical_json({"scenario": config, "seed": slot.format(len(axis))})
    tokens = {canonical_json(slot.format(k)): k for k in range(len(axis) + 1)}
    pieces: list[str] = []
    order: list[int] = []
    rest = text
    while True:
        found = [(rest.find(t), t) for t in tokens if rest.find(t) >= 0]
        if not found:
            pieces.append(rest)
            break
        pos, tok = min(found)
        pieces.append(rest[:pos])
        order.append(tokens[tok])
        rest = rest[pos + len(tok) :]
    cache: dict[tuple[int, type, Any], str] = {}

    def encode(k: int, value: Any) -> str:
        key = (k, type(value), value)
        if key not in cache:
            cache[key] = canonical_json(value if k == len(axis) else canonical_value(axis[k], value, integers))
        return cache[key]

    ids = []
    for ov, seed in zip(spec.case_overrides, spec.case_seeds, strict=True):
        values = [encode(k, ov[axis[k]]) if k < len(axis) else encode(k, int(seed)) for k in order]
        out = pieces[0] + "".join(v + p for v, p in zip(values, pieces[1:], strict=True))
        ids.append(hashlib.sha256(out.encode()).hexdigest()[:ID_HEX_DIGITS])
    return ids


def build_table(spec: SweepSpec) -> CaseTable:
    """The case table of a validated sweep.

    For the sweeps ``spec.parse`` makes (every case the base plus its axis values) the paths
    off the axes take their one value for all cases, the ids are filled into one canonical
    text per sweep and the cases share one structural group unless an axis sets a simulation
    or static path: about 10 us per case instead of about 90 (80,000 cases in about 1 s).
    """
    configs = spec.case_configs
    seeds = spec.case_seeds
    integers = integer_paths(spec.system)
    fast = _from_base(spec)
    if fast:
        ids = _case_ids_from_base(spec, integers)
    else:
        ids = [case_id(c, s, integers) for c, s in zip(configs, seeds, strict=True)]
    if len(set(ids)) != len(ids):
        seen: dict[str, int] = {}
        for i, cid in enumerate(ids):
            if cid in seen:
                raise ValueError(f"cases {seen[cid]} and {i} have the same inputs (id {cid})")
            seen[cid] = i
    groups: dict[str, dict[str, Any]] = {}
    group_of: list[str] = []
    cache: dict[str, str] = {}
    from towjax.core import registry

    entry = registry.get(spec.system)
    structural = [p for p in spec.axis_paths if p.startswith("simulation.") or p in entry.configuration.static_paths]
    if fast and not structural and configs:  # no axis changes the structure: one group
        struct = structure(configs[0], spec)
        groups[group_name(struct)] = struct
        group_of = [group_name(struct)] * len(configs)
    else:
        for c in configs:
            key = canonical_json([c["simulation"], [_get(c, p) for p in entry.configuration.static_paths]])
            if key not in cache:
                struct = structure(c, spec)
                cache[key] = group_name(struct)
                groups.setdefault(cache[key], struct)
            group_of.append(cache[key])

    # input columns: every key of the resolved scenario, sections in scenario order
    first = configs[0] if configs else spec.base
    defaults = dict(entry.configuration.defaults)
    order = list(defaults) + [s for s in first if s not in defaults]
    paths: list[str] = [f"{s}.{k}" for s in order if s in first and isinstance(first[s], dict) for k in first[s]]
    data: dict[str, Any] = {
        "case_index": pd.array(range(len(configs)), dtype="int64"),
        "case_id": ids,
        "group": group_of,
        "seed": pd.array(seeds, dtype="int64"),
    }
    units: dict[str, str] = {"case_index": "-", "case_id": "text", "group": "text", "seed": "count"}
    colpaths: dict[str, str] = {}
    axis = set(spec.axis_paths)
    for path in paths:
        section, key = path.split(".")
        if fast and path not in axis:
            values = [canonical_value(path, first[section].get(key), integers)] * len(configs)
        elif fast:
            values = [canonical_value(path, ov[path], integers) for ov in spec.case_overrides]
        else:
            values = [canonical_value(path, c[section].get(key), integers) for c in configs]
        kinds = {type(v) for v in values}
        if len(kinds) > 1:  # e.g. initial.speed_mps mixing "equilibrium" and numbers
            values = [str(v) for v in values]
        col = input_column(path)
        data[col] = values
        units[col] = input_units(path, values[0] if values else None, integers)
        colpaths[col] = path
    frame = pd.DataFrame(data)
    return CaseTable(frame, tuple(configs), groups, units, colpaths)


@dataclass(frozen=True)
class Chunk:
    """``index``: chunk number (file ``part-<index>``); ``case_indices``: its cases in design
    order; ``shape``: the batch size it is compiled for (>= len(case_indices))."""

    index: int
    group: str
    case_indices: tuple[int, ...]
    shape: int


def plan_chunks(table: CaseTable, chunk_size: int) -> list[Chunk]:
    """Chunks of every group, groups in order of first appearance."""
    members: dict[str, list[int]] = {}
    for i, g in enumerate(table.frame["group"]):
        members.setdefault(g, []).append(i)
    chunks: list[Chunk] = []
    for g, idx in members.items():
        shape = min(chunk_size, len(idx))
        for start in range(0, len(idx), chunk_size):
            chunks.append(Chunk(len(chunks), g, tuple(idx[start : start + chunk_size]), shape))
    return chunks
