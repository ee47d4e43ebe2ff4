"""The configuration reference, ``docs/config_reference.md``, generated from the systems' schemas.

Every registered system declares its scenario file as pydantic models (``Configuration.schema``,
one field per section, ``towjax.core.config``); this module reads those declarations and writes,
per system and section, each key's type, default, unit, range or choices and description, so the
reference cannot drift from what ``check`` accepts:

- the description is the key's docstring (the string literal below it; ``ConfigModel`` reads
  them, ``use_attribute_docstrings``) or its ``Field(description=...)``; a trailing ``[unit]``
  is its unit, else the unit its name carries (``_m``, ``_deg_per_s``, ... ``UNIT_SUFFIXES``);
- the default is the system's default scenario (``Configuration.defaults``, then
  ``static_defaults``); a key with neither is filled from the system's presets when a case is
  built, or its description says what leaving it out means;
- the range is the field's bounds (``field_bounds``), the choices a ``Literal``'s values or an
  ``Accepts`` marker's.

``render()`` returns the page's text; ``python docs/make_config_reference.py`` writes it and
``tests/repo/test_docs.py`` checks that the committed page equals it. Nothing here writes a file.
"""

from __future__ import annotations

import re
import types
import typing
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import BaseModel
from pydantic.fields import FieldInfo

from towjax.core import registry
from towjax.core.config import Accepts, _bounds_text, _strip, field_bounds

__all__ = ["COMMAND", "UNIT_SUFFIXES", "key_rows", "render", "unit_of"]

COMMAND = "python docs/make_config_reference.py"  # the command that regenerates the page

# the units key names carry (DESIGN.md: units in the names), longest first where one ends another
UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_deg_per_s", "deg/s"), ("_kg_per_m", "kg/m"), ("_Ns_per_m", "N s/m"), ("_N_per_m", "N/m"),
    ("_mps", "m/s"), ("_m2", "m^2"), ("_m3", "m^3"), ("_kW", "kW"), ("_kg", "kg"), ("_kn", "kn"),
    ("_cm", "cm"), ("_deg", "deg"), ("_m", "m"), ("_s", "s"), ("_N", "N"), ("_t", "t"),
    ("_over_L1", "- (of L1)"), ("_over_L2", "- (of L2)"),
    ("_over_L", "- (of the length L)"),
    ("_over_B", "- (of the breadth B)"), ("_over_peak", "- (of the peak frequency)"),
)  # fmt: skip
_UNIT_AT_END = re.compile(r"\s*\[([^\[\]]+)\]\.?\s*$")


def unit_of(name: str, description: str) -> tuple[str, str]:
    """(unit, description without it) of a key: the description's trailing ``[unit]``, else the
    unit its name ends in (``UNIT_SUFFIXES``), else ""."""
    m = _UNIT_AT_END.search(description)
    if m:
        text = description[: m.start()].rstrip()
        return m.group(1), text + "." if text and text[-1] not in ".:;!?" else text
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit, description
    return "", description


def _metadata(info: FieldInfo) -> list[Any]:
    """The field's metadata, and that of an ``Annotated`` type inside ``X | None`` (which pydantic
    keeps on the union's member, not on the field)."""
    out = list(info.metadata)
    ann = info.annotation
    if typing.get_origin(ann) in (typing.Union, types.UnionType):
        for arg in typing.get_args(ann):
            if typing.get_origin(arg) is Annotated:
                for m in typing.get_args(arg)[1:]:
                    out += list(m.metadata) if isinstance(m, FieldInfo) else [m]
    return out


def _accepts(info: FieldInfo) -> Accepts | None:
    return next((m for m in _metadata(info) if isinstance(m, Accepts)), None)


def _kind(info: FieldInfo) -> str:
    accepts = _accepts(info)
    if accepts is not None:
        return accepts.kind
    ann = _strip(info.annotation)
    if typing.get_origin(ann) is Literal:
        values = typing.get_args(ann)
        return "integer" if all(isinstance(v, int) for v in values) else "text"
    names = {float: "number", int: "integer", bool: "true / false", str: "text", list: "list", dict: "table"}
    return names.get(ann, getattr(ann, "__name__", str(ann)))


def _choices(info: FieldInfo) -> list[Any] | None:
    accepts = _accepts(info)
    if accepts is not None and accepts.choices is not None:
        return list(accepts.choices())
    ann = _strip(info.annotation)
    return list(typing.get_args(ann)) if typing.get_origin(ann) is Literal else None


def _range(info: FieldInfo) -> str:
    choices = _choices(info)
    if choices is not None:
        return ", ".join(_toml(c) for c in choices)
    accepts = _accepts(info)
    if accepts is not None and accepts.bounds is not None:
        bounds = accepts.bounds
    else:
        bounds = field_bounds(types.SimpleNamespace(metadata=_metadata(info)))  # type: ignore[arg-type]
    return _bounds_text(bounds)


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{}" if not value else "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    return repr(value)


def _one_line(text: str | None) -> str:
    """A docstring as one Markdown line: whitespace joined, RST's double backticks as single."""
    return " ".join((text or "").split()).replace("``", "`").replace("|", "\\|")


def key_rows(
    section: type[BaseModel], defaults: Mapping[str, Any], static: Mapping[str, Any], prefix: str
) -> list[tuple[str, str, str, str, str, str]]:
    """(key, type, default, unit, range or choices, description) of each key of ``section``, in
    declaration order; ``defaults`` the section's default table, ``static`` the system's
    ``static_defaults`` (paths), ``prefix`` the section's name."""  # fmt: skip
    rows = []
    for name, info in section.model_fields.items():
        if name in defaults:
            default = _toml(defaults[name]) if defaults[name] is not None else "(none)"
        elif f"{prefix}.{name}" in static:
            default = _toml(static[f"{prefix}.{name}"])
        else:
            default = "—"
        unit, text = unit_of(name, _one_line(info.description))
        rows.append((f"`{name}`", _kind(info), default, unit, _range(info), text or "(no description)"))
    return rows


def _section_model(info: FieldInfo) -> type[BaseModel] | None:
    model = _strip(info.annotation)
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _system(entry: registry.SystemEntry) -> list[str]:
    config = entry.configuration
    schema = config.schema
    out = [
        f"## {entry.name}",
        "",
        _one_line(entry.description),
        "",
        f'Selected by `system = "{entry.name}"`'
        + (" (the default: a file without `system` runs it)." if entry.name == registry.DEFAULT_SYSTEM else "."),
    ]
    out.append("")
    if schema is None:
        return [*out, "(This system declares no schema.)", ""]
    sections = [(name, info) for name, info in schema.model_fields.items() if name != "system"]
    out += ["Sections: " + ", ".join(f"[`[{name}]`](#{entry.name}-{name})" for name, _ in sections) + ".", ""]
    for name, info in sections:
        out += [f'<a id="{entry.name}-{name}"></a>', "", f"### {entry.name}: [{name}]", ""]
        model = _section_model(info)
        doc = _one_line(info.description or (model.__doc__ if model is not None else None))
        doc = re.sub(rf"^\[{name}\]:?\s*", "", doc)  # the heading names it ("[x]: ..." would read as a link label)
        doc = doc[:1].upper() + doc[1:]
        if doc:
            out += [doc, ""]
        if model is None:
            out += ["Its keys are not declared in this system's schema; the description says where they are.", ""]
            continue
        presets = config.presets().get(name)
        if presets:
            out += ["Presets: " + ", ".join(f"`{p}`" for p in presets) + f" (`towjax presets {entry.name}`).", ""]
        defaults = config.defaults.get(name) or {}
        out += ["| key | type | default | unit | range / choices | description |", "|---|---|---|---|---|---|"]
        out += ["| " + " | ".join(row) + " |" for row in key_rows(model, defaults, config.static_defaults, name)]
        out.append("")
    return out


def render() -> str:
    """The text of ``docs/config_reference.md`` for the package's own systems (sorted by name):
    those whose registering module is in ``towjax``, so that a plugin or a test system registered
    in the same process (e.g. the tests' oscillator, by an earlier test) does not change the page."""
    names = [n for n in registry.names() if registry.get(n).registering_module.startswith("towjax.")]
    lines = [
        "# Configuration reference",
        "",
        "<!-- Generated from the systems' schemas by towjax.core.config_reference; do not edit by hand.",
        f"     Regenerate after changing a schema: {COMMAND}",
        "     (tests/repo/test_docs.py fails while this file differs from what that command writes.) -->",
        "",
        "Every key of every section of a scenario file, per system, as its schema declares it "
        f"(regenerate with `{COMMAND}`; a description is the key's docstring in its schema, so improve it "
        "there). Units are in the key names where the key is not in SI or is a ratio; **default** is "
        "the system's default scenario: **—** means the key is filled from the system's presets when a "
        "case is built, or its description says what leaving it out means. A sweep file's `[base]` takes "
        "the same sections and its axes the same dotted paths (`towline.nodes`, `waves.Hs_m`); how the "
        "sections are merged and checked: [cli.md](cli.md).",
        "",
        "Systems: " + ", ".join(f"[{n}](#{n})" for n in names) + ".",
        "",
    ]
    for name in names:
        lines += _system(registry.get(name))
    return "\n".join(lines).rstrip() + "\n"
