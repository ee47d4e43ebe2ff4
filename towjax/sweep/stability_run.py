"""``towjax stability`` through the sweep engine: a stability diagram as an in-memory sweep.

A system with a diagram (``SystemEntry.stability_diagram``, a ``towjax.core.registry.
StabilityDiagram``; e.g. Figs. 11 and 12 of Fitriadhy & Yasukawa (2011) for the
tug-towline-barge system) is swept by ``sweep_text``: base the diagram's base options, axes the
variant path (its values in order), the plane's y path and its x path (``range``, n values each,
``numpy.linspace``, x fastest), ``[analysis] kind = "stability"`` with the diagram's analysis
settings. ``towjax.sweep.execute.run_sweep`` runs it into a results directory (chunks, parquet
parts, resume, Dask), and ``diagram_table`` turns the directory's cases into the one table
``towjax stability -o`` writes (the system's ``StabilityDiagram.table``) and the (n, n) margin map
of each variant.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from towjax.core.registry import DiagramAxis, StabilityDiagram

DEFAULT_CHUNK_SIZE = 10_000  # cases per chunk: 8 chunks for --n 200 with two variants


def axis_options(diagram: StabilityDiagram) -> tuple[str, str, str]:
    """The options that set the sweep's axes in order, for naming errors by them."""
    return (diagram.variant_flag, "--y-range", "--x-range")


def plane_ranges(
    diagram: StabilityDiagram,
    plane: str,
    x_range: tuple[float, float] | None,
    y_range: tuple[float, float] | None,
) -> tuple[tuple[DiagramAxis, tuple[float, float]], tuple[DiagramAxis, tuple[float, float]]]:
    """((x axis, (min, max)), (y axis, (min, max))) of ``plane``, the given ranges or its defaults."""
    xaxis, yaxis = diagram.planes[plane]
    return (xaxis, tuple(x_range or xaxis.default_range)), (yaxis, tuple(y_range or yaxis.default_range))


def option_value(text: str) -> Any:
    """The value of an option's text in the configuration: read as a TOML value (``1.0`` a
    number, ``true`` a boolean), else the text itself (``2B``), as ``--set`` reads it."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(float(v))  # round-trips exactly; TOML reads 1e-05 and -0.5 alike


def sweep_text(
    system: str,
    diagram: StabilityDiagram,
    choices: Mapping[str, str],
    variant: str,
    plane: str,
    n: int,
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
) -> str:
    """The sweep file (TOML) of a diagram of system ``system``: ``choices`` the values of the
    diagram's options by flag (missing ones take their defaults), ``variant`` a key of
    ``diagram.variants``, an ``n`` x ``n`` grid of ``plane`` over ``x_range``, ``y_range`` (in the
    axes' units; default the plane's)."""
    (xaxis, (x0, x1)), (yaxis, (y0, y1)) = plane_ranges(diagram, plane, x_range, y_range)
    values = {o.flag: option_value(choices.get(o.flag, o.default)) for o in diagram.options}
    base = [o for o in diagram.options if o.kind == "base"]
    settings = [o for o in diagram.options if o.kind == "setting"]
    described = " ".join(f"{o.flag} {choices.get(o.flag, o.default)}" for o in base)
    described += f" {diagram.variant_flag} {variant} --plane {plane} --n {n}"
    flags = ", ".join(_toml(v) for v in diagram.variants[variant])
    return (
        f'name = "stability"\n'
        f'description = "towjax stability {described.strip()}"\n'
        f"system = {_toml(system)}\n\n"
        "[base]\n" + "".join(f"{o.path} = {_toml(values[o.flag])}\n" for o in base) + "\n"
        f'[[axes]]\npath = "{diagram.variant_path}"\nvalues = [{flags}]\n\n'
        f'[[axes]]\npath = "{yaxis.path}"\nrange = {{start = {_toml(y0)}, stop = {_toml(y1)}, num = {int(n)}}}\n\n'
        f'[[axes]]\npath = "{xaxis.path}"\nrange = {{start = {_toml(x0)}, stop = {_toml(x1)}, num = {int(n)}}}\n\n'
        '[analysis]\nkind = "stability"\n' + "".join(f"{o.path} = {_toml(values[o.flag])}\n" for o in settings)
    )


def option_errors(diagram: StabilityDiagram, errors: list[tuple[str, str]]) -> list[str]:
    """The sweep's (path, message) errors named by the command's options (``axes[2].range.start``
    -> ``--x-range MIN``)."""
    out = []
    for path, msg in errors:
        for k, option in enumerate(axis_options(diagram)):
            prefix = f"axes[{k}]"
            if path.startswith(prefix):
                rest = path[len(prefix) :]
                path = option + {".range.start": " MIN", ".range.stop": " MAX"}.get(rest, "")
                break
        else:
            if path == "axes":  # the design as a whole: its size is --n squared
                path, msg = "--n", msg.replace("; split the sweep into several files", "; use a smaller --n")
        out.append(f"{path}: {msg}")
    return out


def diagram_table(
    results_dir: str | os.PathLike[str], diagram: StabilityDiagram, choices: Mapping[str, str], n: int
) -> tuple[pd.DataFrame, dict[Any, np.ndarray]]:
    """The diagram's rows from the engine's results in ``results_dir`` (``pyarrow.dataset`` of
    its case parts, in case order; ``diagram.table``), and per variant value the (n, n) margin
    (``diagram.margin_column``), [i_y, i_x] (x fastest)."""
    from towjax.sweep.store import read_cases

    values = {o.flag: choices.get(o.flag, o.default) for o in diagram.options}
    df = diagram.table(read_cases(results_dir), values)
    maps = {}
    for value in dict.fromkeys(df[diagram.variant_column].tolist()):
        rows = df[diagram.variant_column].to_numpy() == value
        key = bool(value) if isinstance(value, (bool, np.bool_)) else value
        maps[key] = df[diagram.margin_column].to_numpy()[rows].reshape(n, n)
    return df, maps
