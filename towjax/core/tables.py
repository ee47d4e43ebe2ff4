"""Configuration tables of any system: merging, ``--set`` assignments, TOML text.

A configuration is a nested table of sections (``{section: {key: value}}``) with an optional
top-level ``system`` key. These helpers know no system: the CLI, the sweep specification and every
system's builder share them, and each raises ``towjax.core.ConfigError`` with the dotted path
and the offending value.
"""

from __future__ import annotations

import copy
import tomllib
from typing import Any

from towjax.core.registry import ConfigError

__all__ = ["load_toml", "merge", "parse_assignment", "set_path", "without_system"]


def merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """Section-wise merge of ``override`` into a deep copy of ``base``: a table replaces keys of
    the base's table of the same name, anything else replaces the entry (unknown keys are kept,
    for the system's schema to report)."""
    out = copy.deepcopy(base)
    for section, table in override.items():
        if isinstance(table, dict) and isinstance(out.get(section), dict):
            out[section].update(copy.deepcopy(table))
        else:
            out[section] = copy.deepcopy(table)
    return out


def parse_assignment(text: str) -> tuple[str, Any]:
    """``PATH=VALUE`` of ``--set``: VALUE read as a TOML value, else taken as a bare string."""
    if "=" not in text:
        raise ConfigError([(text, "expected PATH=VALUE, e.g. simulation.t_end_s=300")])
    path, raw = text.split("=", 1)
    path, raw = path.strip(), raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return path, value


def set_path(config: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """Return a copy of ``config`` with ``section.key`` set to ``value``."""
    parts = path.split(".")
    if len(parts) != 2:
        raise ConfigError([(path, "a path is SECTION.KEY, e.g. simulation.t_end_s")])
    out = copy.deepcopy(config)
    section = out.setdefault(parts[0], {})
    if not isinstance(section, dict):
        raise ConfigError([(parts[0], f"is not a table, got {section!r}")])
    section[parts[1]] = value
    return out


def without_system(config: dict[str, Any], default: str) -> dict[str, Any]:
    """``config`` without its top-level ``system`` key where that names ``default`` (the system
    a configuration without the key means), so resolved configurations compare equal."""
    if config.get("system", default) != default:
        return config
    return {k: v for k, v in config.items() if k != "system"}


def load_toml(text: str) -> dict[str, Any]:
    """Parse configuration TOML text; a syntax error becomes a ``ConfigError`` at ``<file>``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError([("<file>", f"not valid TOML: {exc}")]) from None
