"""Configuration by schema: the pieces every system's config schema is declared with.

A system declares its scenario file as pydantic v2 models (one per section, units in the key
names) built from ``ConfigModel`` and the annotated types below; ``check(model, data)``
validates a nested dict against it and returns every problem at once as (dotted path,
message), the message naming the rule and the offending value, e.g.
``("towline.nodes", "must be an integer >= 1, got 8.9")``.

Numbers are strict: a bool is not a number, a float is not an integer (no silent truncation),
NaN and infinities are rejected; unknown sections and keys are errors. Keys left out stay
``None`` (their defaults are not validated): the system fills them from its presets.

Cross-field rules are model or field validators that raise ``field_errors((key, message),
...)``: each error is reported at ``<the validated model's path>.<key>``. A rule across
sections reads the other section's valid value from ``info.data`` or, where that section has
errors of its own, with ``raw_value`` (so its error is reported with the others). Rules that
need the whole document (a preset's table, a frequency range) are ``Rule``s passed to
``check_all``: each runs where every path it reads is valid on its own, so its errors come with
the single-field ones, never after them.
"""

from __future__ import annotations

import math
import types
import typing
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cache
from typing import Annotated, Any, Literal

import annotated_types as at
from pydantic import BaseModel, ConfigDict, Field, PlainValidator, TypeAdapter, ValidationError, ValidationInfo
from pydantic.fields import FieldInfo
from pydantic_core import PydanticCustomError

__all__ = [
    "ConfigModel", "Count", "Finite", "Fraction", "NonNegative", "Positive", "check", "field_errors",
    "choice_of", "field_bounds", "literal_of", "message", "or_words", "raw_value", "Rule", "check_all", "Accepts",
]  # fmt: skip

# a string literal below a key is its description (``use_attribute_docstrings``), for the generated
# reference, docs/config_reference.md (``towjax.core.config_reference``); a trailing "[unit]" is its unit
STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, validate_default=False,
                    use_attribute_docstrings=True)


class ConfigModel(BaseModel):
    """Base of every config section: unknown keys forbidden, strict finite numbers."""

    model_config = STRICT


# A finite number (an int is accepted and read as a float; a bool is not a number).
Finite = float
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Fraction = Annotated[float, Field(ge=0, lt=1)]  # in [0, 1)
Count = Annotated[int, Field(ge=1)]  # an integer >= 1 (8.0 and 8.9 are not integers)


@dataclass(frozen=True)
class Accepts:
    """What a key of a custom-validated type accepts, in words, for the configuration reference
    (``towjax.core.config_reference``; validation ignores it): ``kind`` (e.g. "number or 'deep'"),
    ``choices()`` its valid values where they are a list, ``bounds`` its numeric range."""

    kind: str
    choices: Callable[[], Iterable[Any]] | None = None
    bounds: Bounds | None = None


def literal_of(names: Iterable[str]) -> Any:
    """``Literal[name, ...]`` of a list of names known only at run time (presets, solvers)."""
    return Literal[tuple(names)]  # type: ignore[valid-type]


def choice_of(names: Callable[[], Iterable[str]], what: str) -> Any:
    """A text field whose valid values ``names()`` gives when a configuration is checked (not
    when the model is declared: e.g. the registered systems, which may import the model's
    module); errors read as a ``Literal``'s: "unknown <what> 'x'; choose one of [...]", or "must
    be one of [...], got 3" for a value that is not text."""

    def validate(value: Any) -> Any:
        choices = list(names())
        if isinstance(value, str) and value in choices:
            return value
        text = (f"unknown {what} {value!r}; choose one of {choices}" if isinstance(value, str)
                else f"must be one of {choices}, got {value!r}")  # fmt: skip
        raise PydanticCustomError(_VALUE_ERROR, "{message}", {"message": text})

    return Annotated[str, PlainValidator(validate, json_schema_input_type=str), Accepts("text", choices=names)]


# ---- cross-field errors ------------------------------------------------------------------------

_FIELD_ERRORS = "config_field_errors"
_VALUE_ERROR = "config_value_error"


def field_errors(*errors: tuple[str, str]) -> PydanticCustomError:
    """The exception a model validator raises for the (key, message) errors of its keys."""
    summary = "; ".join(m for _, m in errors)
    return PydanticCustomError(_FIELD_ERRORS, "{summary}", {"summary": summary, "errors": errors})


@cache
def _adapter(tp: Any) -> TypeAdapter[Any]:
    return TypeAdapter(tp, config=STRICT)


def raw_value(info: ValidationInfo, path: str, tp: Any) -> Any:
    """The input at dotted ``path`` of the whole document being checked (``check`` passes it as
    the validation context) if it is a valid ``tp``, else None: a cross-section rule can then
    run even where the other section has errors of its own."""
    node = (info.context or {}).get("data")
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    try:
        return _adapter(tp).validate_python(node)
    except ValidationError:
        return None


# ---- a number or one of some words (e.g. speed_mps = 3.2 or "equilibrium") --------------------


def or_words(number_type: Any, *words: str) -> Any:
    """``number_type`` or one of ``words``; errors read e.g. "must be > 0 or 'equilibrium', got -1"."""
    adapter = TypeAdapter(number_type, config=STRICT)
    info = FieldInfo.from_annotation(number_type)
    alternatives = " or ".join(repr(w) for w in words)

    def validate(value: Any) -> Any:
        if isinstance(value, str) and value in words:
            return value
        try:
            return adapter.validate_python(value)
        except ValidationError as exc:
            err = exc.errors(include_url=False)[0]
            rule = message(err, info).rsplit(", got ", 1)[0]
            text = f"{rule} or {alternatives}, got {value!r}"
            raise PydanticCustomError(_VALUE_ERROR, "{message}", {"message": text}) from None

    kind = f"number or {alternatives}"
    return Annotated[float | str, PlainValidator(validate, json_schema_input_type=float | str),
                     Accepts(kind, bounds=field_bounds(info))]


# ---- validation and messages ------------------------------------------------------------------


def check(model: type[BaseModel], data: Any) -> list[tuple[str, str]]:
    """Every problem of ``data`` against ``model`` as (dotted path, message); empty when valid."""
    try:
        model.model_validate(data, context={"data": data})
    except ValidationError as exc:
        return errors_of(exc, model)
    return []


@dataclass(frozen=True)
class Rule:
    """A cross-field rule of a whole configuration: ``inputs`` the dotted paths it reads,
    ``check(data) -> [(path, message)]`` its errors (``data`` the document as given, every input
    present and valid on its own)."""

    inputs: tuple[str, ...]
    check: Callable[[Any], list[tuple[str, str]]]


def check_all(model: type[BaseModel], data: Any, rules: Iterable[Rule] = ()) -> list[tuple[str, str]]:
    """``check(model, data)`` and then every rule whose inputs are present and have no error of
    their own (an error at the path, above it or below it), in order: every problem at once."""
    errors = check(model, data)
    bad = [p for p, _ in errors]

    def usable(path: str) -> bool:
        if any(b == path or b.startswith(path + ".") or path.startswith(b + ".") for b in bad):
            return False
        node = data
        for part in path.split("."):
            if not isinstance(node, dict) or part not in node or node[part] is None:
                return False
            node = node[part]
        return True

    for rule in rules:
        if all(usable(p) for p in rule.inputs):
            errors += [e for e in rule.check(data) if e not in errors]
    return errors


def errors_of(exc: ValidationError, model: type[BaseModel]) -> list[tuple[str, str]]:
    """(dotted path, message) of every error of ``exc`` raised validating ``model``."""
    out: list[tuple[str, str]] = []
    for err in exc.errors(include_url=False):
        loc = tuple(str(p) for p in err["loc"])
        path = ".".join(loc)
        if err["type"] == _FIELD_ERRORS:
            for key, msg in err["ctx"]["errors"]:
                out.append((f"{path}.{key}" if path else key, msg))
            continue
        if err["type"] == "extra_forbidden":
            parent = _model_at(model, loc[:-1])
            names = sorted(parent.model_fields) if parent is not None else []
            what = "section" if len(loc) == 1 else "key"
            out.append((path, f"unknown {what}; expected one of {names}"))
            continue
        out.append((path, message(err, _field_at(model, loc))))
    return out


_TYPE_MESSAGES = {
    "float_type": "must be a number", "float_parsing": "must be a number",
    "int_type": "must be an integer", "int_from_float": "must be an integer", "int_parsing": "must be an integer",
    "bool_type": "must be true or false", "bool_parsing": "must be true or false",
    "string_type": "must be a string", "finite_number": "must be finite",
    "model_type": "must be a table", "model_attributes_type": "must be a table", "dict_type": "must be a table",
    "missing": "missing",
}  # fmt: skip
_BOUND_ERRORS = {"greater_than", "greater_than_equal", "less_than", "less_than_equal"}


def message(err: Any, info: FieldInfo | None = None) -> str:
    """Today's wording of one pydantic error dict (``info``: the field's declaration, if known)."""
    kind, value = err["type"], err.get("input")
    if kind in (_VALUE_ERROR,):
        return err["ctx"]["message"]
    rule = _TYPE_MESSAGES.get(kind)
    if kind in ("int_type", "int_from_float", "int_parsing") and info is not None:
        bounds = _bounds_text(field_bounds(info))
        if bounds:
            rule = f"must be an integer {bounds}"
    if kind == "missing":
        return rule  # type: ignore[return-value]
    if rule is not None:
        return f"{rule}, got {value!r}"
    if kind in _BOUND_ERRORS:
        text = _bounds_text(field_bounds(info)) if info is not None else ""
        if not text:
            op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}[kind]
            text = f"{op} {_num(next(iter(err['ctx'].values())))}"
        integer = info is not None and _strip(info.annotation) is int
        return f"must be {'an integer ' if integer else ''}{text}, got {value!r}"
    if kind == "literal_error":
        choices = _choices(info) if info is not None else None
        shown = choices if choices is not None else err["ctx"]["expected"]
        if isinstance(value, str):
            key = str(err["loc"][-1]) if err.get("loc") else "value"
            return f"unknown {key} {value!r}; choose one of {shown}"
        return f"must be one of {shown}, got {value!r}"
    return f"{err['msg']}, got {value!r}"


Bounds = tuple[float | None, bool, float | None, bool]  # (low, low inclusive, high, high inclusive)


def field_bounds(info: FieldInfo) -> Bounds:
    """The numeric bounds declared on a field (``None`` where there is none)."""
    lo, lo_inc, hi, hi_inc = None, False, None, False
    for m in info.metadata:
        if isinstance(m, at.Gt):
            lo, lo_inc = m.gt, False
        elif isinstance(m, at.Ge):
            lo, lo_inc = m.ge, True
        elif isinstance(m, at.Lt):
            hi, hi_inc = m.lt, False
        elif isinstance(m, at.Le):
            hi, hi_inc = m.le, True
    return lo, lo_inc, hi, hi_inc  # type: ignore[return-value]


def bounds_message(bounds: Bounds) -> str:
    """``"must be > 0"``, ``"must be in [0, 1)"``, ... of some bounds ("" when unbounded)."""
    text = _bounds_text(bounds)
    return f"must be {text}" if text else ""


def within(bounds: Bounds) -> Callable[[Any], Any]:
    """A NumPy predicate ``x -> bool array``: where ``x`` lies within ``bounds``."""
    lo, lo_inc, hi, hi_inc = bounds

    def ok(x: Any) -> Any:
        res = x == x
        if lo is not None:
            res = res & ((x >= lo) if lo_inc else (x > lo))
        if hi is not None:
            res = res & ((x <= hi) if hi_inc else (x < hi))
        return res

    return ok


def _bounds_text(bounds: Bounds) -> str:
    lo, lo_inc, hi, hi_inc = bounds
    if lo is not None and hi is not None:
        return f"in {'[' if lo_inc else '('}{_num(lo)}, {_num(hi)}{']' if hi_inc else ')'}"
    if lo is not None:
        return f"{'>=' if lo_inc else '>'} {_num(lo)}"
    if hi is not None:
        return f"{'<=' if hi_inc else '<'} {_num(hi)}"
    return ""


def _num(x: Any) -> str:
    return f"{x:g}" if isinstance(x, float) and math.isfinite(x) else repr(x)


def _choices(info: FieldInfo) -> list[Any] | None:
    ann = _strip(info.annotation)
    return list(typing.get_args(ann)) if typing.get_origin(ann) is Literal else None


def _strip(ann: Any) -> Any:
    """The model class or Literal inside ``Annotated[...]`` / ``X | None``."""
    while True:
        origin = typing.get_origin(ann)
        if origin is Annotated:
            ann = typing.get_args(ann)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(ann) if a is not type(None)]
            if len(args) != 1:
                return ann
            ann = args[0]
        else:
            return ann


def _model_at(model: type[BaseModel], loc: tuple[str, ...]) -> type[BaseModel] | None:
    current: Any = model
    for part in loc:
        if not (isinstance(current, type) and issubclass(current, BaseModel)) or part not in current.model_fields:
            return None
        current = _strip(current.model_fields[part].annotation)
    return current if isinstance(current, type) and issubclass(current, BaseModel) else None


def _field_at(model: type[BaseModel], loc: tuple[str, ...]) -> FieldInfo | None:
    if not loc:
        return None
    parent = _model_at(model, loc[:-1])
    return parent.model_fields.get(loc[-1]) if parent is not None else None
